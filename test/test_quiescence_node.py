# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""The forecaster node's ~/quiescence topic: layout, consistency, run-time parameters."""
import math

import numpy as np
import pytest
from rclpy.parameter import Parameter
# the fixtures ros_context and synthetic_bag are the node tests' (arguments below shadow them)
from test_forecaster_node import (bag_messages, feed, make_node, Recorder,  # noqa: F401
                                  refit_trajectories, ros_context, synthetic_bag)

pytestmark = pytest.mark.ros

#: Keys of an assessment (docs/quiescence.md), and of an unavailable one.
KEYS = ['state', 'reason', 't_op_s', 'confidence', 'limits', 'dt_s', 'horizon_s', 'paths',
        'p_window', 'expected_start_s', 'seconds_to_window', 'p_next_window', 'p_go_now',
        'binding_limit', 'p_within', 'p_complete', 'p_go_now_raw', 'recalibration_outcomes']
UNAVAILABLE_KEYS = ['state', 'reason', 't_op_s', 'confidence', 'limits']
LIMITS = ['roll dev 0.12 rad', 'heave dev 0.9 m']


def _auto_node(**params):
    params = {'encounter_period': 2.0, 'max_gap_s': 0.25, 'method': 'auto',
              'history_waves': 12, 'now': 2, 'quiescence_limits': LIMITS,
              'quiescence_t_op_s': 1.0, 'quiescence_paths': 100, **params}
    node = make_node(**params)
    node.pub_quiescence = Recorder()
    return node


def _values(msg):
    (status,) = msg.status
    return status, {kv.key: kv.value for kv in status.values}


def _check_consistent(msg, trajectory):
    """Check one assessment against the documented layout and the go/amber/no-go rule."""
    status, v = _values(msg)
    assert list(v) == KEYS and status.name == 'quiescence'
    assert msg.header.stamp == trajectory.header.stamp
    for key in ('t_op_s', 'confidence', 'dt_s', 'horizon_s', 'p_window', 'p_go_now'):
        assert math.isfinite(float(v[key])), key
    within = np.array(v['p_within'].split(','), dtype=float)
    complete = np.array(v['p_complete'].split(','), dtype=float)
    dt, t_op, confidence = float(v['dt_s']), float(v['t_op_s']), float(v['confidence'])
    n_op = max(1, math.ceil(t_op / dt - 1e-9))
    assert within.size == len(trajectory.points) and complete.size == within.size - n_op + 1
    assert np.all((0 <= within) & (within <= 1)) and np.all((0 <= complete) & (complete <= 1))
    # a window needs every lead of it within limits: never more likely than its leads
    for s, p in enumerate(complete):
        assert p <= within[s:s + n_op].min() + 1e-3
    assert float(v['p_go_now']) == pytest.approx(complete[0], abs=1e-3)
    assert complete.max() - 1e-3 <= float(v['p_window'])
    confident = np.flatnonzero(complete >= confidence)
    state = 'no-go' if not confident.size else 'go' if confident[0] == 0 else 'amber'
    assert v['state'] == status.message == state
    assert status.level == bytes([{'go': 0, 'amber': 1, 'no-go': 2}[state]])
    if confident.size:
        expected = (confident[0] + 1) * dt
        assert float(v['seconds_to_window']) == pytest.approx(expected, abs=1e-3)
    else:
        assert v['seconds_to_window'] == v['p_next_window'] == 'none'
    if v['expected_start_s'] != 'none':
        assert dt - 1e-3 <= float(v['expected_start_s']) <= float(v['horizon_s'])
    return v


def test_every_forecast_has_a_consistent_assessment(ros_context, synthetic_bag):  # noqa: F811
    node = _auto_node()
    try:
        feed(node, bag_messages(synthetic_bag))
        # one assessment a refit; none for the forecasts re-issued between refits
        trajectories = refit_trajectories(node.pub_trajectory.messages)
        published = node.pub_quiescence.messages
        assert len(trajectories) >= 5 and len(published) == len(trajectories)
        assert len(node.pub_trajectory.messages) > 2 * len(trajectories)
        states = [_check_consistent(msg, traj)['state']
                  for msg, traj in zip(published, trajectories)]
        values = _values(published[-1])[1]
        assert values['limits'] == ';'.join(LIMITS) and values['paths'] == '100'
        # the issues recalibrate against their own outcomes: each refit's is judged once
        # T_op (1 s) has passed, so the record grows by one outcome a wave (2 s) from the
        # second assessment on
        outcomes = [int(_values(msg)[1]['recalibration_outcomes']) for msg in published]
        assert outcomes == list(range(len(published))), outcomes
        assert all(0.0 <= float(_values(msg)[1]['p_go_now_raw']) <= 1.0 for msg in published)
        assert float(values['t_op_s']) == 1.0
        assert set(states) <= {'go', 'amber', 'no-go'}
    finally:
        node.destroy_node()


def test_parameters_change_at_run_time(ros_context, synthetic_bag):  # noqa: F811
    messages = list(bag_messages(synthetic_bag))
    half = len(messages) // 2
    node = _auto_node()
    try:
        feed(node, messages[:half])
        count = len(node.pub_quiescence.messages)
        assert count >= 1
        results = node.set_parameters([
            Parameter('quiescence_limits', value=['roll abs 20 deg']),
            Parameter('quiescence_t_op_s', value=0.0),         # one encounter period
            Parameter('quiescence_confidence', value=0.6)])
        assert all(r.successful for r in results)
        for bad in (Parameter('quiescence_limits', value=['roll abs 2.5 m']),
                    Parameter('quiescence_confidence', value=1.0),
                    Parameter('quiescence_t_op_s', value=-1.0)):
            (result,) = node.set_parameters([bad])
            assert not result.successful and bad.name in result.reason
        feed(node, messages[half:])
        assert len(node.pub_quiescence.messages) > count
        last = node.pub_quiescence.messages[-1]
        refits = refit_trajectories(node.pub_trajectory.messages)
        values = _check_consistent(last, refits[-1])
        assert values['limits'] == 'roll abs 20 deg'
        assert (float(values['t_op_s']), float(values['confidence'])) == (2.0, 0.6)
        assert values['state'] == 'go'         # roll 0.2 rad at most: 20 deg always holds
        (result,) = node.set_parameters([Parameter('quiescence_t_op_s', value=100.0)])
        assert result.successful                # valid, but longer than the 4 s horizon
        feed(node, bag_messages(synthetic_bag))  # a jump back in time: the grid restarts
        status, values = _values(node.pub_quiescence.messages[-1])
        assert status.level == bytes([3]) and values['state'] == 'unavailable'
        assert 'horizon' in values['reason']
    finally:
        node.destroy_node()


@pytest.mark.parametrize('change, reason', [
    ({'method': 'paper'}, 'method paper'),
    ({'quiescence_limits': ['drift_angle abs 5 deg']}, 'not in the state'),
    (None, 'no limits')])
def test_unavailable_says_why(ros_context, synthetic_bag, change, reason):  # noqa: F811
    """An assessment that cannot be made is STALE with the reason, and no number."""
    node = _auto_node(**(change or {}))
    try:
        if change is None:      # rclpy types an untyped [] as a byte array
            (result,) = node.set_parameters([Parameter(
                'quiescence_limits', Parameter.Type.STRING_ARRAY, [])])
            assert result.successful
        feed(node, bag_messages(synthetic_bag))
        assert node.pub_quiescence.messages
        for msg in node.pub_quiescence.messages:
            status, values = _values(msg)
            assert status.level == bytes([3]) and list(values) == UNAVAILABLE_KEYS
            assert status.message.startswith('unavailable: ') and reason in values['reason']
            assert all(value != 'nan' for value in values.values())
    finally:
        node.destroy_node()
