# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
The forecaster node driven through its callbacks by bag messages (no DDS traffic).

The node is created in an rclpy context (run under scripts/isolated.sh), but messages are
handed to its subscription callbacks directly and its publishers are replaced by recorders,
so the results are deterministic. Forecasts are compared with the offline path:
:func:`ship_dmd_forecast.bagio.resample.resample_bag` and :class:`ship_dmd_forecast.admd.ADMD`.
"""
from pathlib import Path
import time

import numpy as np
import pytest
import rclpy
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.rosbag2 import Reader, StoragePlugin, Writer
from rosbags.typesys import get_typestore, Stores
from ship_dmd_forecast.admd import ADMD
from ship_dmd_forecast.augmentation import history_length
from ship_dmd_forecast.bagio.resample import resample_bag
from ship_dmd_forecast.ros.forecaster_node import ForecasterNode, INPUT_BATCH
from ship_dmd_forecast.ros.forecaster_node import limit_blas_threads
from ship_dmd_forecast.ros.node_support import EventLog

pytestmark = pytest.mark.ros

NS = 1_000_000_000
TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
BAGS = Path(__file__).resolve().parents[1] / 'bags'
CONFIG = Path(__file__).resolve().parents[1] / 'config'
VARIABLES = ['surge', 'sway', 'heave', 'roll', 'pitch', 'yaw', 'rudder']


# -- a small synthetic bag written with rosbags ------------------------------------------------

def _motions(t, period):
    """Deterministic multi-frequency motions (not a ship model; a test signal)."""
    w = 2 * np.pi / period
    heave = 0.8 * np.sin(w * t) + 0.2 * np.sin(1.37 * w * t + 0.3)
    roll = 0.15 * np.sin(w * t + 1.0) + 0.05 * np.sin(0.71 * w * t)
    pitch = 0.04 * np.sin(w * t - 0.4) + 0.01 * np.sin(2.1 * w * t)
    yaw = 0.05 * np.sin(0.5 * w * t) + 0.02 * np.sin(w * t + 2.0)
    x = 3.0 * t + 0.5 * np.sin(w * t)
    y = 0.4 * np.sin(0.5 * w * t + 0.2)
    rudder = -2.0 * yaw - 0.1 * np.cos(0.5 * w * t)
    return x, y, heave, roll, pitch, yaw, rudder


def _quaternion(roll, pitch, yaw):
    cr, sr = np.cos(roll / 2), np.sin(roll / 2)
    cp, sp = np.cos(pitch / 2), np.sin(pitch / 2)
    cy, sy = np.cos(yaw / 2), np.sin(yaw / 2)
    return (sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy, cr * cp * cy + sr * sp * sy)


def _header(stamp, frame):
    types = TYPESTORE.types
    return types['std_msgs/msg/Header'](
        stamp=types['builtin_interfaces/msg/Time'](sec=stamp // NS, nanosec=stamp % NS),
        frame_id=frame)


def _odometry(stamp, x, y, z, roll, pitch, yaw, u=3.0):
    t = TYPESTORE.types
    qx, qy, qz, qw = _quaternion(roll, pitch, yaw)
    vec = t['geometry_msgs/msg/Vector3']
    return t['nav_msgs/msg/Odometry'](
        header=_header(stamp, 'carriage'), child_frame_id='base_link',
        pose=t['geometry_msgs/msg/PoseWithCovariance'](
            pose=t['geometry_msgs/msg/Pose'](
                position=t['geometry_msgs/msg/Point'](x=x, y=y, z=z),
                orientation=t['geometry_msgs/msg/Quaternion'](x=qx, y=qy, z=qz, w=qw)),
            covariance=np.zeros(36)),
        twist=t['geometry_msgs/msg/TwistWithCovariance'](
            twist=t['geometry_msgs/msg/Twist'](
                linear=vec(x=u, y=0.0, z=0.0), angular=vec(x=0.0, y=0.0, z=0.0)),
            covariance=np.zeros(36)))


def _joint_state(stamp, angle, name='rudder'):
    return TYPESTORE.types['sensor_msgs/msg/JointState'](
        header=_header(stamp, 'base_link'), name=[name], position=np.array([angle]),
        velocity=np.zeros(0), effort=np.zeros(0))


def write_test_bag(path, duration_s=60.0, period_s=2.0, odometry_hz=50.0, rudder_hz=20.0,
                   start_s=100.0):
    """Write a two-topic 5415M-like bag; return the list of (topic, stamp, rosbags msg)."""
    messages = []
    for stamp in np.arange(0, duration_s * NS, NS / odometry_hz).astype(np.int64):
        t = stamp / NS
        x, y, z, roll, pitch, yaw, _ = _motions(t, period_s)
        messages.append(('/ship/odometry', int(stamp + start_s * NS),
                         _odometry(int(stamp + start_s * NS), x, y, z, roll, pitch, yaw)))
    offset = int(0.013 * NS)
    for stamp in np.arange(offset, duration_s * NS, NS / rudder_hz).astype(np.int64):
        rudder = _motions(stamp / NS, period_s)[-1]
        messages.append(('/ship/rudder', int(stamp + start_s * NS),
                         _joint_state(int(stamp + start_s * NS), rudder)))
    messages.sort(key=lambda m: m[1])
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        connections = {
            '/ship/odometry': writer.add_connection('/ship/odometry', 'nav_msgs/msg/Odometry',
                                                    typestore=TYPESTORE),
            '/ship/rudder': writer.add_connection('/ship/rudder', 'sensor_msgs/msg/JointState',
                                                  typestore=TYPESTORE)}
        for topic, stamp, msg in messages:
            raw = TYPESTORE.serialize_cdr(msg, connections[topic].msgtype)
            writer.write(connections[topic], stamp, raw)
    return messages


def bag_messages(path):
    """Yield (kind, rclpy message) of a bag in log-time order, deserialized by rclpy."""
    from geometry_msgs.msg import WrenchStamped
    from nav_msgs.msg import Odometry
    from sensor_msgs.msg import JointState
    classes = {'nav_msgs/msg/Odometry': ('odometry', Odometry),
               'sensor_msgs/msg/JointState': ('rudder', JointState),
               'geometry_msgs/msg/WrenchStamped': ('propeller', WrenchStamped)}
    with Reader(path) as reader:
        for connection, _, raw in reader.messages():
            kind, cls = classes[connection.msgtype]
            yield kind, deserialize_message(bytes(raw), cls)


class Recorder:
    """Stands in for a publisher: keeps a copy of what would have gone on the wire."""

    def __init__(self):
        """Start empty."""
        self.messages = []

    def publish(self, msg):
        """Keep ``msg`` as serialized and deserialized again."""
        self.messages.append(deserialize_message(serialize_message(msg), type(msg)))


def refit_trajectories(trajectories, period_rows=32):
    """
    Return the trajectories of refits among those published (``auto`` re-issues between).

    A segment's first forecast is a refit (the grid restarts when the stamps jump back), and
    so is every one ``period_rows`` grid rows after it.
    """
    out, start, last = [], None, None
    for traj in trajectories:
        stamp = traj.header.stamp.sec * NS + traj.header.stamp.nanosec
        step = traj.points[0].time_from_start
        dt_ns = step.sec * NS + step.nanosec
        if start is None or stamp <= last:
            start = stamp
        if round((stamp - start) / dt_ns) % period_rows == 0:
            out.append(traj)
        last = stamp
    return out


def make_node(background_selection=False, **params):
    """
    Create a ForecasterNode with parameter overrides and recording publishers.

    The method is ``paper`` unless asked (most tests compare with the offline ADMD).
    Selection jobs run in the caller by default, so ``method: auto`` is deterministic.
    """
    params.setdefault('method', 'paper')
    overrides = [Parameter(k, value=v) for k, v in params.items()]
    node = ForecasterNode(background_selection=background_selection,
                          parameter_overrides=overrides)
    for name in ('pub_forecast', 'pub_trajectory', 'pub_modes', 'pub_period',
                 'pub_diagnostics'):
        setattr(node, name, Recorder())
    return node


def feed(node, messages, offer=True):
    """
    Hand (kind, message) pairs to the node's raw input callbacks, serialized by rclpy.

    With ``offer``, the messages the node still holds in its input queue are then offered to
    the engine, as its next diagnostics report would, so the engine can be inspected.
    """
    for kind, msg in messages:
        getattr(node, f'on_{kind}')(msg if isinstance(msg, bytes) else serialize_message(msg))
    if offer:
        node.offer_queued()


def diagnostics_values(node):
    """Return the node's DiagnosticStatus and its values as a dict."""
    status = node.diagnostics()
    return status, {kv.key: kv.value for kv in status.values}


@pytest.fixture(scope='module')
def ros_context():
    """Provide an rclpy context for the module (and one BLAS thread, as the node's main)."""
    limit_blas_threads(1)
    rclpy.init()
    yield
    rclpy.shutdown()


@pytest.fixture(scope='module')
def synthetic_bag(tmp_path_factory):
    """Write the synthetic bag once per module."""
    path = tmp_path_factory.mktemp('bags') / 'synthetic'
    write_test_bag(path)
    return path


# -- forecasts equal the offline core ----------------------------------------------------------

def _check_against_offline(node, bag, period, niw, nde, nts, now, spw=32, max_gap_s=0.25,
                           variables=VARIABLES):
    dt = period / spw
    series = resample_bag(bag, variables, samples_per_wave=spw, encounter_period_s=period,
                          max_gap_s=max_gap_s)
    length = spw * niw + history_length(nde, nts)
    steps = now * spw
    trajectories = node.pub_trajectory.messages
    forecasts = node.pub_forecast.messages
    modes = node.pub_modes.messages
    assert len(trajectories) == len(forecasts) == len(modes) >= 5
    index = {int(s): i for i, s in enumerate(series.stamps_ns)}
    previous = None
    for traj, fc, md in zip(trajectories, forecasts, modes):
        stamp = traj.header.stamp.sec * NS + traj.header.stamp.nanosec
        last = index[stamp]
        window = series.values[last - length + 1:last + 1]
        assert window.shape == (length, len(variables))
        model = ADMD(nde=nde, nts=nts, stabilize=True).fit(window, dt)
        expected = model.forecast(steps)
        got = np.frombuffer(fc.data, dtype=float).reshape(steps, len(variables))
        np.testing.assert_allclose(got, expected, rtol=0, atol=1e-9)
        positions = np.array([p.positions for p in traj.points])
        np.testing.assert_array_equal(positions, got)
        np.testing.assert_allclose(np.frombuffer(md.data).reshape(-1, 3),
                                   model.modes().as_array(), rtol=0, atol=1e-9)
        assert [d.label for d in fc.layout.dim] == ['step', 'variable']
        assert [d.size for d in fc.layout.dim] == [steps, len(variables)]
        assert [d.label for d in md.layout.dim] == ['mode', 'quantity']
        assert list(traj.joint_names) == list(variables)
        offsets = [p.time_from_start.sec * NS + p.time_from_start.nanosec for p in traj.points]
        np.testing.assert_allclose(offsets, (np.arange(steps) + 1) * dt * NS, atol=1)
        if previous is not None:   # refit every wave: 32 grid rows apart
            assert last - previous == spw
        previous = last
    return series


def test_queued_input_delays_no_refit_and_loses_no_message(ros_context, synthetic_bag):
    """A queuing node publishes each forecast at the same message as one that does not queue."""
    messages = [(kind, serialize_message(msg)) for kind, msg in bag_messages(synthetic_bag)]
    queuing = make_node(encounter_period=2.0, max_gap_s=0.25)
    direct = make_node(encounter_period=2.0, max_gap_s=0.25)
    direct._input_batch = 1
    try:
        held = 0
        for message in messages:
            feed(queuing, [message], offer=False)
            feed(direct, [message], offer=False)
            assert direct._queue == []
            assert len(queuing.pub_forecast.messages) == len(direct.pub_forecast.messages)
            held = max(held, len(queuing._queue))
        assert len(direct.pub_forecast.messages) >= 5
        assert held == INPUT_BATCH - 1      # the queue was used
        for a, b in zip(queuing.pub_forecast.messages, direct.pub_forecast.messages):
            assert a.data == b.data
        # the report offers what is still queued first: every message is counted
        _, values = diagnostics_values(queuing)
        assert queuing._queue == []
        for topic, kind in (('/ship/odometry', 'odometry'), ('/ship/rudder', 'rudder')):
            assert int(values[f'messages_received {topic}']) == \
                sum(k == kind for k, _ in messages)
        counters = ('messages_received', 'rejected_', 'reset_', 'forecasts_published')
        direct_values = diagnostics_values(direct)[1]
        assert {k: v for k, v in values.items() if k.startswith(counters)} == \
            {k: v for k, v in direct_values.items() if k.startswith(counters)}
    finally:
        queuing.destroy_node()
        direct.destroy_node()


def test_forecasts_equal_the_offline_core(ros_context, synthetic_bag):
    """Forecasts equal the offline core."""
    node = make_node(encounter_period=2.0, max_gap_s=0.25)
    try:
        ring = node.engine.grid.ring
        storage = ring._values.ctypes.data
        feed(node, bag_messages(synthetic_bag))
        _check_against_offline(node, synthetic_bag, 2.0, niw=8, nde=2, nts=2, now=4)
        # the window buffer was allocated once and the topic queues stay short
        assert node.engine.grid.ring is ring and ring._values.ctypes.data == storage
        # (a step mean keeps the messages of one grid step, 50 Hz x 1/16 s, plus the one
        # before it and those that arrived while another topic was awaited)
        bound = int(np.ceil(50.0 * 2.0 / 32)) + 3
        assert all(len(t.samples) <= bound for t in node.engine.grid.topics.values())
        status, values = diagnostics_values(node)
        assert status.level == b'\x00', status.message
        assert int(values['forecasts_published']) == len(node.pub_forecast.messages)
        assert values['skill_nrmse_now_1'] != 'n/a'
        assert float(values['skill_nrmse_now_1']) < float(values['skill_nrmse_now_4'])
        assert float(values['encounter_period_s']) == 2.0
        assert abs(float(values['encounter_period_estimate_s']) - 2.0) < 0.2
    finally:
        node.destroy_node()


@pytest.mark.parametrize('bag, params', [('5415m_short', '5415m.yaml'),
                                         ('kcs_short', 'kcs.yaml')])
def test_forecasts_equal_the_offline_core_on_the_committed_bags(ros_context, bag, params):
    """Forecasts equal the offline core on the committed bags, with the shipped configs."""
    import yaml
    config = yaml.safe_load((CONFIG / params).read_text())['forecaster']['ros__parameters']
    config['method'] = 'paper'      # the shipped setup, fitted as the paper does
    node = make_node(**config)
    try:
        feed(node, bag_messages(BAGS / bag))
        _check_against_offline(node, BAGS / bag, config['encounter_period'], config['niw'],
                               config['nde'], config['nts'], config['now'],
                               max_gap_s=config['max_gap_s'], variables=config['variables'])
    finally:
        node.destroy_node()


def test_auto_method_equals_the_offline_auto_forecaster(ros_context, synthetic_bag):
    """With method auto the node publishes AutoForecaster's forecast and band, on schedule."""
    from ship_dmd_forecast.auto import AutoForecaster
    from ship_dmd_forecast.auto_paper import PaperSetup
    from ship_dmd_forecast.auto_startup import StartupForecaster
    # fed faster than real time: reissue_cpu_share 1 keeps every re-issue
    node = make_node(encounter_period=2.0, max_gap_s=0.25, method='auto', history_waves=12,
                     now=2, reselect_every=3, reissue_cpu_share=1.0)
    lower, upper = Recorder(), Recorder()
    node.pub_lower, node.pub_upper = lower, upper
    try:
        feed(node, bag_messages(synthetic_bag))
        series = resample_bag(synthetic_bag, VARIABLES, samples_per_wave=32,
                              encounter_period_s=2.0, max_gap_s=0.25)
        index = {int(s): i for i, s in enumerate(series.stamps_ns)}
        capacity = node.engine.window_length
        trajectories = node.pub_trajectory.messages
        refits = refit_trajectories(trajectories)
        assert len(refits) >= 5 and len(lower.messages) == len(trajectories)
        # first the start-up forecasts, one per wave, until the first selection is in; from
        # then on, between refits, the forecast goes out at every grid row (reissue_rows 1)
        startups = next(k for k, t in enumerate(trajectories) if t is not refits[k]) - 1
        assert startups >= 1
        assert len(trajectories) - startups >= 31 * (len(refits) - startups)
        c = node.engine.config
        startup = StartupForecaster(samples_per_wave=32, now=2, level=0.9,
                                    paper=PaperSetup(c['niw'], c['nde'], c['nts'],
                                                     c['stabilize']))
        model = AutoForecaster(samples_per_wave=32, now=2, level=0.9)
        k = -1
        issued = zip(trajectories, lower.messages, upper.messages)
        for n, (traj, low, high) in enumerate(issued):
            last = index[traj.header.stamp.sec * NS + traj.header.stamp.nanosec]
            window = series.values[max(0, last + 1 - capacity):last + 1]
            if n < startups:
                startup.fit(window, 2.0 / 32)
                np.testing.assert_allclose([p.positions for p in traj.points],
                                           startup.forecast(64), rtol=0, atol=1e-9)
                np.testing.assert_allclose([p.positions for p in low.points],
                                           startup.interval(64)[0], rtol=0, atol=1e-9)
                continue
            if any(traj is refit for refit in refits):
                k += 1
                # every third refit uses a full backtest run on the window of the refit
                # before (one wave earlier) and refits its chosen models; others only refit
                if k % 3 == 0:
                    model.fit(series.values[max(0, last + 1 - 32 - capacity):last + 1 - 32],
                              2.0 / 32)
                model.refit(window, 2.0 / 32)
            else:           # re-issued from the newest row with the refit's models
                model.reissue(window, 2.0 / 32)
            expected_lo, expected_hi = model.interval(64)
            np.testing.assert_allclose([p.positions for p in traj.points], model.forecast(64),
                                       rtol=0, atol=1e-9)
            np.testing.assert_allclose([p.positions for p in low.points], expected_lo,
                                       rtol=0, atol=1e-9)
            np.testing.assert_allclose([p.positions for p in high.points], expected_hi,
                                       rtol=0, atol=1e-9)
            assert low.header.stamp == traj.header.stamp == high.header.stamp
        status, values = diagnostics_values(node)
        assert values['method'] == 'auto' and values['choice'].startswith('wave 1:')
        assert values['coverage_now_1'] != 'n/a'
    finally:
        node.destroy_node()


@pytest.mark.parametrize('background', ['process', 'thread'])
def test_auto_method_with_background_selection(ros_context, synthetic_bag, background):
    """The full backtests run in a worker; forecasts, bands and modes still go out."""
    node = make_node(background_selection=True, selection_worker=background,
                     encounter_period=2.0, max_gap_s=0.25, method='auto', history_waves=12,
                     now=2, reselect_every=2)
    lower, upper = Recorder(), Recorder()
    node.pub_lower, node.pub_upper = lower, upper
    try:
        messages = list(bag_messages(synthetic_bag))
        for start in range(0, len(messages), 200):
            feed(node, messages[start:start + 200])
            # messages arrive over time and the worker catches up; waiting for its job keeps
            # the count of forecasts independent of the host's load
            assert node.engine.wait_for_selection(timeout_s=120)
        trajectories = node.pub_trajectory.messages
        assert len(refit_trajectories(trajectories)) >= 5
        assert len(upper.messages) == len(trajectories)
        for traj, low, high in zip(trajectories, lower.messages, upper.messages):
            mid = np.array([p.positions for p in traj.points])
            assert np.all(np.isfinite(mid))
            assert np.all(np.array([p.positions for p in low.points]) <= mid)
            assert np.all(mid <= np.array([p.positions for p in high.points]))
        assert len(node.pub_modes.messages) == len(refit_trajectories(trajectories))
        _, values = diagnostics_values(node)
        assert values['fit_failures'] == '0' and values['modes_age_s'] != 'n/a'
    finally:
        node.destroy_node()


def test_encounter_period_estimated_online(ros_context, synthetic_bag):
    """Encounter period estimated online."""
    node = make_node(encounter_period=0.0, te_variable='heave', niw=4)
    try:
        feed(node, bag_messages(synthetic_bag))
        status, values = diagnostics_values(node)
        estimate = float(values['encounter_period_s'])
        # the up-crossing period of heave, whose main component has a 2 s period
        assert abs(estimate - 2.0) < 0.1
        assert len(node.pub_forecast.messages) > 5
        traj = node.pub_trajectory.messages[-1]
        dt = (traj.points[0].time_from_start.nanosec
              + traj.points[0].time_from_start.sec * NS) / NS
        period = node.pub_period.messages[-1].data
        assert dt == pytest.approx(period / 32, rel=1e-6)
        assert period == pytest.approx(estimate, rel=1e-3)
    finally:
        node.destroy_node()


# -- bad input -----------------------------------------------------------------------------------

def _all_finite(node):
    for msg in node.pub_forecast.messages + node.pub_modes.messages:
        assert np.all(np.isfinite(np.frombuffer(msg.data)))
    for traj in node.pub_trajectory.messages:
        assert np.all(np.isfinite([p.positions for p in traj.points]))


def test_bad_input_is_rejected_counted_and_the_node_resumes(ros_context, synthetic_bag):
    """Bad input is rejected counted and the node resumes."""
    messages = list(bag_messages(synthetic_bag))
    node = make_node(encounter_period=2.0, max_gap_s=0.25, niw=2, now=1)
    published = []
    try:
        first = messages[:len(messages) // 3]
        feed(node, first)
        published.append(len(node.pub_forecast.messages))
        assert published[-1] > 0
        # NaN, inf and absurd values, a quaternion that is not a rotation
        odometry = [m for k, m in first if k == 'odometry'][-1]
        bad = []
        for field, value in (('z', float('nan')), ('x', float('inf')), ('z', 1e9)):
            msg = deserialize_copy(odometry)
            setattr(msg.pose.pose.position, field, value)
            msg.header.stamp.nanosec = (msg.header.stamp.nanosec + 1000) % NS
            bad.append(('odometry', msg))
        msg = deserialize_copy(odometry)
        msg.pose.pose.orientation.w = 3.0
        bad.append(('odometry', msg))
        # duplicate and out-of-order stamps, a JointState without the rudder joint
        bad.append(('odometry', odometry))
        bad.append(('odometry', [m for k, m in first if k == 'odometry'][-3]))
        from sensor_msgs.msg import JointState
        bad.append(('rudder', JointState(name=['flap'], position=[0.1])))
        # a truncated message
        bad.append(('odometry', serialize_message(odometry)[:100]))
        feed(node, bad)
        status, values = diagnostics_values(node)
        assert status.level == b'\x01'
        assert 'rejected samples' in status.message
        for key, count in (('rejected_nonfinite', 2), ('rejected_absurd', 2),
                           ('rejected_duplicate', 1), ('rejected_out_of_order', 1),
                           ('rejected_malformed', 2)):
            assert int(values[key]) == count, key
        # a gap of 2 s on both topics: reset, warm-up, forecasts again; none across the gap
        second = messages[len(messages) // 3:]
        stamps = [stamp_of(m) for _, m in second]
        gap_start, gap_end = stamps[0], stamps[0] + 2 * NS
        after_gap = [(k, m) for (k, m), s in zip(second, stamps) if s >= gap_end]
        count_before = len(node.pub_forecast.messages)
        feed(node, after_gap[:len(after_gap) // 2])
        status, values = diagnostics_values(node)
        assert int(values['reset_gap']) == 1
        assert 'grid reset: gap 1' in status.message
        assert len(node.pub_forecast.messages) > count_before
        # then the bag loops: a jump back in time resets and it resumes again
        count_before = len(node.pub_forecast.messages)
        feed(node, messages[:len(messages) // 3])
        status, values = diagnostics_values(node)
        assert int(values['reset_time_jump']) == 1
        assert len(node.pub_forecast.messages) > count_before
        for traj in node.pub_trajectory.messages:
            last = traj.header.stamp.sec * NS + traj.header.stamp.nanosec
            first_stamp = last - (2 * 32 + history_length(2, 2) - 1) * (2.0 / 32) * NS
            assert last < gap_start or first_stamp >= gap_end - 1
        _all_finite(node)
        assert node.internal_errors == 0
    finally:
        node.destroy_node()


def deserialize_copy(msg):
    """Return an independent copy of a message."""
    return deserialize_message(serialize_message(msg), type(msg))


def stamp_of(msg):
    """Return the header stamp of a message [ns]."""
    return msg.header.stamp.sec * NS + msg.header.stamp.nanosec


def test_each_kind_of_event_is_logged_once_then_throttled():
    """Each kind of event is logged once, then at most once per period with a count."""
    class Logger:
        def __init__(self):
            self.lines = []

        def warning(self, text):
            self.lines.append(text)

    logger = Logger()
    events = EventLog(logger, period_s=0.2)
    for _ in range(50):
        events.warn('nonfinite', 'rejected: nonfinite')
        events.warn('gap', 'reset: gap')
    assert logger.lines == ['rejected: nonfinite', 'reset: gap']
    time.sleep(0.25)
    events.warn('nonfinite', 'rejected: nonfinite')
    assert logger.lines[-1] == 'rejected: nonfinite (49 more since the last report)'


def test_silent_topic_is_reported_stale(ros_context, synthetic_bag):
    """Silent topic is reported stale."""
    node = make_node(encounter_period=2.0, stale_timeout_s=0.2)
    try:
        messages = list(bag_messages(synthetic_bag))[:500]
        feed(node, messages)
        feed(node, [(k, m) for k, m in messages[500:800] if k == 'odometry'])
        time.sleep(0.25)
        feed(node, [m for m in list(bag_messages(synthetic_bag))[500:900]
                    if m[0] == 'odometry'][-5:])
        status, _ = diagnostics_values(node)
        assert status.level == b'\x01'
        assert 'stale input: /ship/rudder' in status.message
        assert '/ship/odometry' not in status.message
    finally:
        node.destroy_node()


def test_a_fit_failure_is_reported_not_published(ros_context, synthetic_bag):
    """A fit failure is reported not published."""
    node = make_node(encounter_period=2.0, niw=2, now=1)
    try:
        def failing_fit(snapshots, dt):
            """Stand in for a fit that fails."""
            raise ValueError('singular window')
        node.engine.model.fit = failing_fit
        feed(node, list(bag_messages(synthetic_bag))[:1500])
        status, values = diagnostics_values(node)
        assert status.level == b'\x02'
        assert 'fit failed: singular window' in status.message
        assert int(values['fit_failures']) > 0
        assert node.pub_forecast.messages == []
    finally:
        node.destroy_node()


# -- parameters ----------------------------------------------------------------------------------

@pytest.mark.parametrize('name, value, reason', [
    ('niw', 0, 'niw must be an integer in 1..64'),
    ('nde', 5, 'nde must be an integer in 0..4'),
    ('nts', 17, 'nts must be an integer in 0..16'),
    ('now', 0, 'now must be an integer in 1..16'),
    ('samples_per_wave', 2, 'samples_per_wave must be an integer in 4..256'),
    ('encounter_period', -1.0, 'encounter_period must be a finite number >= 0'),
    ('encounter_period', float('nan'), 'encounter_period must be a finite number >= 0'),
    ('variables', ['roll', 'heel'], "unknown variable(s) ['heel']"),
    ('variables', ['roll', 'roll'], "duplicate variable(s) ['roll']"),
    ('te_variable', 'wave', "unknown variable 'wave'"),
    ('te_tolerance', 1.5, 'te_tolerance must be in (0, 1)'),
    ('modes_cpu_share', 0.0, 'modes_cpu_share must be in (0, 1]'),
    ('modes_cpu_share', 1.5, 'modes_cpu_share must be in (0, 1]'),
    ('max_gap_s', -0.1, 'max_gap_s must be a finite number >= 0'),
    ('odometry_topic', 'not a topic', 'invalid topic name'),
    ('input_qos', 'fast', "input_qos must be one of ['sensor_data', 'reliable'"),
    ('refit_every', 0, 'refit_every must be an integer in 1..64'),
])
def test_invalid_parameters_are_rejected_with_a_reason(ros_context, name, value, reason):
    """Invalid parameters are rejected with a reason."""
    node = make_node(encounter_period=2.0)
    try:
        before = node.get_parameter(name).value
        (result,) = node.set_parameters([Parameter(name, value=value)])
        assert not result.successful
        assert reason in result.reason
        assert node.get_parameter(name).value == before
    finally:
        node.destroy_node()


def test_wrong_types_and_read_only_parameters_are_rejected(ros_context):
    """Wrong types and read only parameters are rejected."""
    node = make_node(encounter_period=2.0)
    try:
        (result,) = node.set_parameters([Parameter('niw', value='eight')])
        assert not result.successful and 'type' in result.reason.lower()
        (result,) = node.set_parameters([Parameter('executor', value='single_threaded')])
        assert not result.successful and 'read-only' in result.reason
    finally:
        node.destroy_node()


def test_the_default_method_is_auto(ros_context):
    """Without a parameter file the node runs the recommended forecaster with bands."""
    node = ForecasterNode(background_selection=False)
    try:
        assert node.get_parameter('method').value == 'auto'
        assert node.engine.config['method'] == 'auto'
    finally:
        node.destroy_node()


def test_invalid_initial_parameters_raise(ros_context):
    """Invalid initial parameters raise."""
    with pytest.raises(ValueError, match='nde must be an integer in 0..4'):
        ForecasterNode(parameter_overrides=[Parameter('nde', value=7)])


def test_runtime_changes_take_effect(ros_context, synthetic_bag):
    """Runtime changes take effect."""
    messages = list(bag_messages(synthetic_bag))
    node = make_node(encounter_period=2.0, niw=2, now=2)
    try:
        feed(node, messages[:1500])
        assert len(node.pub_forecast.messages[-1].data) == 2 * 32 * 7
        # horizon and model orders: no restart, next refit uses them
        results = node.set_parameters([Parameter('now', value=1), Parameter('nts', value=4)])
        assert all(r.successful for r in results)
        count = len(node.pub_forecast.messages)
        feed(node, messages[1500:2000])
        assert len(node.pub_forecast.messages) > count
        assert len(node.pub_forecast.messages[-1].data) == 1 * 32 * 7
        assert node.engine.window_length == 2 * 32 + 4
        # the state: restarts the grid with the new variables
        (result,) = node.set_parameters([Parameter('variables', value=['heave', 'roll'])])
        assert result.successful
        assert node.engine.grid.ring.count == 0
        feed(node, messages[2000:])
        last = node.pub_trajectory.messages[-1]
        assert list(last.joint_names) == ['heave', 'roll']
        # topic names: the subscription moves
        (result,) = node.set_parameters([Parameter('odometry_topic', value='/other/odom')])
        assert result.successful
        assert '/other/odom' in [t for t, _, _ in node._inputs.values()]
    finally:
        node.destroy_node()


def test_roll_monitor_peak_reads_by_name_and_timing():
    """The roll monitor finds the variable by name and times the peak from the header."""
    from builtin_interfaces.msg import Duration, Time
    from ship_dmd_forecast.ros.roll_monitor import peak
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
    msg = JointTrajectory()
    msg.header.stamp = Time(sec=100, nanosec=500_000_000)
    msg.joint_names = ['pitch', 'roll']
    rolls = [0.1, -0.3, 0.25]
    msg.points = [JointTrajectoryPoint(positions=[0.9, r],
                                       time_from_start=Duration(sec=k + 1))
                  for k, r in enumerate(rolls)]
    assert peak(msg, 'roll') == (0.3, -0.3, 2.0, 102.5)
    assert peak(msg, 'yaw') is None


def test_roll_exceedance_probability_against_monte_carlo():
    """The closed form equals a Monte Carlo of its error model and bounds every step's."""
    from scipy.stats import norm
    from ship_dmd_forecast.ros.roll_monitor import exceedance_probability
    rng = np.random.default_rng(3)
    steps = 64
    forecast = 0.25 * np.sin(np.linspace(0.0, 3.0 * np.pi, steps))
    sigma = np.linspace(0.02, 0.12, steps)
    z = norm.ppf(0.95)
    lower, upper = forecast - z * sigma, forecast + z * sigma
    p = exceedance_probability(forecast, lower, upper, limit=0.3, level=0.9)
    draws = forecast + sigma * rng.standard_normal((200_000, 1))       # one Z per forecast
    simulated = np.mean(np.any(np.abs(draws) > 0.3, axis=1))
    assert p == pytest.approx(simulated, abs=4 * np.sqrt(p * (1 - p) / 200_000) + 1e-4)
    single = norm.sf((0.3 - forecast) / sigma) + norm.cdf((-0.3 - forecast) / sigma)
    assert p >= single.max() - 1e-12
    assert exceedance_probability(forecast, lower, upper, limit=5.0, level=0.9) < 1e-12
    assert exceedance_probability(forecast + 1.0, lower + 1.0, upper + 1.0, 0.3, 0.9) == 1.0


def test_roll_monitor_words_follow_the_exceedance_probability():
    """A peak under the limit with a likely exceedance is not 'ok': words come from P."""
    from scipy.optimize import brentq
    from scipy.stats import norm
    from ship_dmd_forecast.ros.roll_monitor import exceedance_probability, verdict
    limit, level = 0.35, 0.9
    forecast = np.full(32, 0.3)                      # every step 0.05 under the limit

    def one_step(sigma):                             # P(|0.3 + sigma Z| > limit)
        return norm.sf((limit - 0.3) / sigma) + norm.cdf((-limit - 0.3) / sigma)

    sigma = brentq(lambda s: one_step(s) - 0.59, 0.01, 10.0, xtol=1e-14)
    half_width = norm.ppf(0.95) * sigma
    p = exceedance_probability(forecast, forecast - half_width, forecast + half_width,
                               limit, level)
    assert p == pytest.approx(0.59, abs=1e-9)        # a constant forecast: one step's P
    assert verdict(forecast.max(), limit, p) == 'WARNING'
    assert [verdict(0.3, limit, q) for q in (0.0, 0.099, 0.1, 0.499, 0.5, 1.0)] == \
        ['ok', 'ok', 'caution', 'caution', 'WARNING', 'WARNING']
    assert verdict(0.3, limit) == 'below limit' and verdict(0.4, limit) == 'ABOVE LIMIT'
    # a point forecast above the limit is always a warning
    above = forecast + 0.1
    assert verdict(above.max(), limit, exceedance_probability(
        above, above - 0.01, above + 0.01, limit, level)) == 'WARNING'
