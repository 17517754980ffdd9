# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
The ``heave_compensator`` node: modes, faults, signals and the end-to-end pipeline.

In-process cases hand messages to the node's callbacks, set its clock and replace its
publishers by recorders (deterministic, no DDS traffic). Process cases start the installed
executables like ``ros2 run`` (``make build``); all run under scripts/isolated.sh.
"""
from pathlib import Path
import signal
import time

from builtin_interfaces.msg import Duration
from nav_msgs.msg import Odometry
import numpy as np
import pytest
import rclpy
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message, serialize_message
from ship_dmd_forecast.messages import euler_to_quaternion
from ship_dmd_forecast.ros.heave_compensator import HeaveCompensatorNode
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

pytestmark = pytest.mark.ros

NS = 1_000_000_000
ROOT = Path(__file__).resolve().parents[1]
POINT = (-50.0, -8.0)
NAMES = ['surge', 'sway', 'heave', 'roll', 'pitch', 'yaw', 'rudder']
PERIOD_S = 12.0


def motions(t):
    """Heave [m], roll and pitch [rad] of a test signal at times ``t`` [s]."""
    w = 2 * np.pi / PERIOD_S
    return (0.8 * np.sin(w * t), 0.12 * np.sin(w * t + 1.0), 0.03 * np.cos(1.3 * w * t))


#: Bound [m] of linear interpolation between forecast samples 0.25 s apart:
#: dt^2 / 8 max|z''|, |z''| bounded by the amplitudes times their w^2 (and x, y; cos <= 1.1)
INTERPOLATION = 0.25 ** 2 / 8 * (0.8 * (2 * np.pi / PERIOD_S) ** 2
                                 + 50 * 0.03 * (1.3 * 2 * np.pi / PERIOD_S) ** 2 * 1.1
                                 + 8 * 0.12 * (2 * np.pi / PERIOD_S) ** 2 * 1.1)


def point_motion(t):
    """Return the deck point's vertical motion of :func:`motions` (REP 103 closed form)."""
    heave, roll, pitch = motions(t)
    x, y = POINT
    return heave - x * np.sin(pitch) + y * np.cos(pitch) * np.sin(roll)


class Recorder:
    """Stands in for a publisher: keeps what would have gone on the wire."""

    def __init__(self):
        """Start empty."""
        self.messages = []

    def publish(self, msg):
        """Keep ``msg`` as serialized and deserialized again."""
        self.messages.append(deserialize_message(serialize_message(msg), type(msg)))


class StepSpy:
    """Wraps the node's MPC: keeps the arguments of every step."""

    def __init__(self, compensator):
        """Wrap ``compensator``."""
        self.compensator = compensator
        self.calls = []

    def step(self, z, preview=None, lower=None, upper=None):
        """Keep the arguments, then step the real MPC."""
        self.calls.append((z, preview, lower, upper))
        return self.compensator.step(z, preview=preview, lower=lower, upper=upper)

    def __getattr__(self, name):
        """Everything else is the MPC's."""
        return getattr(self.compensator, name)


def make_node(**params):
    """Return a node with ``params``, recording publishers, a settable clock, a step spy."""
    params.setdefault('point_x_m', POINT[0])
    params.setdefault('point_y_m', POINT[1])
    params.setdefault('horizon_s', 4.0)
    node = HeaveCompensatorNode(parameter_overrides=[Parameter(k, value=v)
                                                     for k, v in params.items()])
    node.pub_command, node.pub_diagnostics = Recorder(), Recorder()
    node.compensator = StepSpy(node.compensator)
    node.clock_ns = 0
    node.now_ns = lambda: node.clock_ns
    return node


def odometry(stamp_ns, heave, roll, pitch, frame='carriage'):
    """Return a serialized nav_msgs/Odometry with these motions."""
    msg = Odometry()
    msg.header.stamp.sec, msg.header.stamp.nanosec = stamp_ns // NS, stamp_ns % NS
    msg.header.frame_id, msg.child_frame_id = frame, 'base_link'
    msg.pose.pose.position.z = float(heave)
    q = euler_to_quaternion([roll], [pitch], [0.0])[0]
    o = msg.pose.pose.orientation
    o.x, o.y, o.z, o.w = (float(v) for v in q)
    return serialize_message(msg)


def trajectory(stamp_ns, offsets_s, values, names=NAMES):
    """Return a JointTrajectory of ``values`` (steps, len(names)) at ``offsets_s``."""
    msg = JointTrajectory()
    msg.header.stamp.sec, msg.header.stamp.nanosec = stamp_ns // NS, stamp_ns % NS
    msg.joint_names = list(names)
    for offset, row in zip(offsets_s, values):
        offset_ns = int(round(offset * NS))
        msg.points.append(JointTrajectoryPoint(
            positions=[float(v) for v in row],
            time_from_start=Duration(sec=offset_ns // NS, nanosec=offset_ns % NS)))
    return msg


def forecast_of(stamp_ns, span_s=20.0, dt_s=0.25, shift=0.0, names=NAMES):
    """Return the exact forecast of :func:`motions` from ``stamp_ns`` (plus ``shift``)."""
    offsets = dt_s * np.arange(1, int(round(span_s / dt_s)) + 1)
    heave, roll, pitch = motions(stamp_ns / NS + offsets)
    columns = {'heave': heave + shift, 'roll': roll, 'pitch': pitch}
    values = np.stack([columns.get(n, np.zeros_like(heave)) for n in names], axis=1)
    return trajectory(stamp_ns, offsets, values, names)


def measure(node, t_s):
    """Give the node the odometry of :func:`motions` at ``t_s`` [s] and set its clock."""
    node.clock_ns = int(round(t_s * NS))
    node.fed_s = t_s
    node.on_odometry(odometry(node.clock_ns, *motions(t_s)))


def tick(node, t_s):
    """
    Run the node up to ``t_s`` as the bag would; return the arguments of its last step.

    Odometry every 0.05 s from the last time fed (or 1 s before ``t_s``), each followed by
    a timer callback at the same clock time.
    """
    last = getattr(node, 'fed_s', None)
    start = t_s - 1.0 if last is None else last + 0.05
    steps = len(node.compensator.calls)
    for k in range(int(round(start * 20)), int(round(t_s * 20)) + 1):
        measure(node, k / 20)
        node.on_tick()
    assert len(node.compensator.calls) > steps, 'no control instant was due'
    return node.compensator.calls[-1]


def diagnostics(node):
    """Return the DiagnosticStatus and its values as a dict."""
    status = node.diagnostics()
    return status, {kv.key: kv.value for kv in status.values}


@pytest.fixture(scope='module')
def ros_context():
    """Provide an rclpy context for the module."""
    rclpy.init()
    yield
    rclpy.shutdown()


# -- in-process: preview, modes and faults -----------------------------------------------------

def test_preview_is_the_forecast_point_motion_at_the_control_instants(ros_context):
    """The preview is the forecast's deck-point motion at now + k dt; commands as documented."""
    node = make_node()
    try:
        assert tick(node, 100.0)[1] is None                 # no forecast yet: reactive
        node.on_forecast(forecast_of(int(99.5 * NS)))
        z, preview, lower, upper = tick(node, 101.2)
        leads = 101.2 + 0.1 * np.arange(1, 41)
        # the preview's shift toward the measurement is the same interpolation error
        np.testing.assert_allclose(preview, point_motion(leads), rtol=0, atol=2 * INTERPOLATION)
        # stepped on the odometry stamped at the instant, with its measurement
        assert z == pytest.approx(point_motion(101.2), abs=1e-9)
        assert lower is None and upper is None               # no band published
        command = node.pub_command.messages[-1]
        assert list(command.name) == ['compensator']
        # stamped with the instant its position is for: the next tick
        assert command.header.stamp.sec * NS + command.header.stamp.nanosec == 101_300_000_000
        position, velocity, acceleration = (command.position[0], command.velocity[0],
                                            command.effort[0])
        assert abs(position) <= 1.0 and abs(velocity) <= 1.0 and abs(acceleration) <= 1.0
        _, values = diagnostics(node)
        assert values['mode'] == 'preview'
        assert float(values['forecast_age_s']) == pytest.approx(1.7)
        # one step per 0.1 s instant from 98.9 s (the first timer callback, at 99 s, steps
        # the instant measurement_wait_s before it), none late, the last 12 with preview
        assert values['commands'] == str(len(node.compensator.calls)) == '24'
        assert values['preview_steps'] == '12' and values['late_steps'] == '0'
    finally:
        node.destroy_node()


def test_forecast_age_and_reach_switch_the_mode_at_once_both_ways(ros_context):
    """Too old, or too short for the horizon: reactive at the next tick; fresh: preview."""
    node = make_node(max_forecast_age_s=5.0)
    try:
        node.on_forecast(forecast_of(100 * NS, span_s=60.0))
        assert tick(node, 104.9)[1] is not None
        assert tick(node, 105.1)[1] is None                  # 5.1 s old
        status, values = diagnostics(node)
        assert values['mode'] == 'reactive' and 'too old' in status.message
        assert status.level == b'\x01'
        node.on_forecast(forecast_of(int(105.0 * NS), span_s=60.0))
        assert tick(node, 105.2)[1] is not None              # back at once
        # a forecast that ends before the horizon does: 6 s long, 4 s horizon
        node.on_forecast(forecast_of(int(103.3 * NS), span_s=6.0))
        assert tick(node, 105.3)[1] is not None              # reaches 9.3 s of 9.3 s
        assert tick(node, 105.4)[1] is None
        assert 'ends before the horizon' in node.diagnostics().message
        _, values = diagnostics(node)
        assert values['switches_to_reactive'] == '2'
        assert values['late_steps'] == '0' and values['missed_ticks'] == '0'
        # the runtime parameter is read at every tick
        node.set_parameters([Parameter('max_forecast_age_s', value=30.0)])
        node.on_forecast(forecast_of(int(90.0 * NS), span_s=60.0))
        assert tick(node, 105.5)[1] is not None              # 15.5 s old, allowed now
    finally:
        node.destroy_node()


def test_a_late_timer_is_caught_up_and_a_long_silence_counted(ros_context):
    """Without fresh odometry the timer steps each instant once, measurement_wait_s late."""
    node = make_node()
    try:
        measure(node, 10.0)
        node.on_tick()                            # steps 9.9 s, 0.1 s before the clock
        node.clock_ns = 10_450_000_000            # late: 10.0, 10.1, 10.2, 10.3 are due
        node.on_tick()
        node.clock_ns = 10_480_000_000            # nothing due
        node.on_tick()
        stamps = [m.header.stamp.sec * NS + m.header.stamp.nanosec
                  for m in node.pub_command.messages]
        assert stamps == [10_000_000_000 + k * 100_000_000 for k in range(5)]
        node.clock_ns = 12_000_000_000            # 1.5 s silent: the grid starts again
        node.on_tick()
        _, values = diagnostics(node)
        assert values['late_steps'] == '3' and values['missed_ticks'] == '15'
        assert values['commands'] == '6' and len(node.compensator.calls) == 6
        assert node.pub_command.messages[-1].header.stamp.sec == 12
    finally:
        node.destroy_node()


def test_forecast_without_heave_roll_pitch_switches_to_reactive_at_once(ros_context):
    """A fresh forecast lacking a motion replaces the good one: reactive until a good one."""
    node = make_node()
    try:
        node.on_forecast(forecast_of(100 * NS))
        assert tick(node, 100.5)[1] is not None
        names = ['surge', 'sway', 'heave', 'yaw']             # no roll, no pitch
        node.on_forecast(forecast_of(int(100.4 * NS), names=names))
        assert tick(node, 100.6)[1] is None
        status, values = diagnostics(node)
        assert 'forecast without roll, pitch' in status.message
        assert values['mode'] == 'reactive' and values['forecasts'] == '2'
        node.on_forecast(forecast_of(int(100.5 * NS)))
        assert tick(node, 100.7)[1] is not None
    finally:
        node.destroy_node()


def _bad_forecasts(stamp_ns):
    nan = forecast_of(stamp_ns)
    nan.points[3].positions[2] = float('nan')
    inf = forecast_of(stamp_ns)
    inf.points[0].positions[4] = float('-inf')
    disordered = forecast_of(stamp_ns)
    disordered.points[5].time_from_start = disordered.points[4].time_from_start
    backwards = forecast_of(stamp_ns)
    backwards.points[0].time_from_start = Duration(sec=0, nanosec=0)
    short = forecast_of(stamp_ns)
    short.points[7].positions = [0.0, 0.0]
    empty = forecast_of(stamp_ns)
    empty.points = []
    return {'nonfinite': [nan, inf], 'time_order': [disordered, backwards],
            'malformed': [short, empty]}


def test_nonfinite_and_disordered_forecasts_are_rejected_and_counted(ros_context):
    """Rejected forecasts and bands are counted; the accepted forecast stays in use."""
    node = make_node(max_forecast_age_s=30.0)
    try:
        node.on_forecast(forecast_of(100 * NS))
        for reason, messages in _bad_forecasts(int(101 * NS)).items():
            for msg in messages:
                node.on_forecast(msg)
        for edge in ('lower', 'upper'):
            node.on_band(edge, _bad_forecasts(100 * NS)['nonfinite'][0])
        z, preview, lower, upper = tick(node, 101.5)
        assert node.preview_source.forecast.issue_time_s == 100.0    # the good one, still fresh
        assert preview is not None and lower is None
        _, values = diagnostics(node)
        assert values['rejected_forecast_nonfinite'] == '4'   # two forecasts, two band edges
        assert values['rejected_forecast_time_order'] == '2'
        assert values['rejected_forecast_malformed'] == '2'
        assert values['forecasts'] == '1' and values['bands'] == '0'
        assert values['internal_errors'] == '0'
        assert all(np.all(np.isfinite([m.position[0], m.velocity[0], m.effort[0]]))
                   for m in node.pub_command.messages)
    finally:
        node.destroy_node()


def test_bad_odometry_is_rejected_and_counted(ros_context):
    """NaN, inf, absurd, repeated or older stamps: counted; the last good measurement stays."""
    node = make_node()
    try:
        measure(node, 50.0)
        good = node.measurement
        node.on_odometry(odometry(int(50.1 * NS), float('nan'), 0.0, 0.0))
        node.on_odometry(odometry(int(50.2 * NS), 0.0, float('inf'), 0.0))
        node.on_odometry(odometry(int(50.3 * NS), 5e4, 0.0, 0.0))      # 50 km up
        node.on_odometry(odometry(int(50.0 * NS), 0.1, 0.0, 0.0))      # repeated stamp
        node.on_odometry(odometry(int(49.9 * NS), 0.1, 0.0, 0.0))      # older
        node.on_odometry(b'\x00\x01\x00\x00\x01')                      # cut short
        assert node.measurement == good
        _, values = diagnostics(node)
        assert values['rejected_odometry_nonfinite'] == '2'
        assert values['rejected_odometry_absurd'] == '1'
        assert values['rejected_odometry_out_of_order'] == '2'
        assert values['rejected_odometry_malformed'] == '1'
        assert values['odometry'] == '1' and values['internal_errors'] == '0'
        # a jump back by more than stale_timeout_s is a replay starting over: taken, and the
        # forecast (of the other timeline) dropped
        node.on_forecast(forecast_of(int(49.0 * NS)))
        measure(node, 10.0)
        assert node.measurement[0] == 10 * NS and node.preview_source.forecast is None
    finally:
        node.destroy_node()


def test_band_edges_give_the_deck_point_band(ros_context):
    """The band reaches the MPC as the point's band; checked against the exact motion."""
    node = make_node()
    try:
        stamp = 100 * NS
        node.on_forecast(forecast_of(stamp))
        half = {'heave': 0.3, 'roll': 0.0, 'pitch': 0.0}
        shift = np.array([half.get(n, 0.0) for n in NAMES])
        forecast = forecast_of(stamp)
        values = np.array([p.positions for p in forecast.points])
        offsets = [p.time_from_start.sec + p.time_from_start.nanosec / NS
                   for p in forecast.points]
        node.on_band('lower', trajectory(stamp, offsets, values - shift))
        assert tick(node, 100.5)[2] is None                  # one edge is not a band
        node.on_band('upper', trajectory(stamp, offsets, values + shift))
        z, preview, lower, upper = tick(node, 100.6)
        # heave alone: the point's band is the heave band about the point motion
        np.testing.assert_allclose(upper - preview, 0.3, atol=1e-12)
        np.testing.assert_allclose(preview - lower, 0.3, atol=1e-12)
        _, values_ = diagnostics(node)
        assert values_['band_in_use'] == 'true' and values_['bands'] == '2'
        node.set_parameters([Parameter('use_band', value=False)])
        assert tick(node, 100.7)[2] is None
    finally:
        node.destroy_node()


def test_preview_is_anchored_to_the_measurement(ros_context):
    """A forecast off by a constant: the preview starts at the measurement and decays to it."""
    node = make_node(anchor_s=2.0)
    try:
        node.on_forecast(forecast_of(100 * NS, shift=0.25))   # heave 0.25 m too high
        measure(node, 100.0)
        z, preview, _, _ = tick(node, 100.5)
        leads = 0.1 * np.arange(1, 41)
        # shift = measured - forecast at the measurement (-0.25), decaying from 100.5 s
        expected = point_motion(100.5 + leads) + 0.25 - 0.25 * np.exp(-leads / 2.0)
        np.testing.assert_allclose(preview, expected, rtol=0, atol=2 * INTERPOLATION)
        node.set_parameters([Parameter('anchor_s', value=0.0)])
        z, preview, _, _ = tick(node, 100.6)
        np.testing.assert_allclose(preview, point_motion(100.6 + leads) + 0.25, rtol=0,
                                   atol=INTERPOLATION)
    finally:
        node.destroy_node()


def test_lifecycle_transitions(ros_context):
    """Unconfigured until configure; inactive keeps the MPC; cleanup drops it."""
    node = HeaveCompensatorNode(parameter_overrides=[Parameter('autostart', value=False)])
    try:
        assert node.compensator is None
        node.on_tick()                                   # nothing to step, no error
        node.trigger_configure()
        assert node.compensator is not None and not node._active_subscriptions
        node.trigger_activate()
        assert len(node._active_subscriptions) == 4 and len(node._active_timers) == 2
        compensator = node.compensator
        node.trigger_deactivate()
        assert not node._active_subscriptions and not node._active_timers
        assert node.compensator is compensator           # kept, with its state
        node.trigger_activate()
        node.trigger_deactivate()
        node.trigger_cleanup()
        assert node.compensator is None and node.counts['internal_errors'] == 0
    finally:
        node.destroy_node()


def test_parameters_are_checked_with_reasons(ros_context):
    """Invalid values raise or are refused with the contract's reason; read-only stay."""
    with pytest.raises(ValueError, match='rate_hz must be a finite number > 0'):
        HeaveCompensatorNode(parameter_overrides=[Parameter('rate_hz', value=0.0)])
    with pytest.raises(ValueError, match='forecast_topic: invalid topic name'):
        HeaveCompensatorNode(parameter_overrides=[Parameter('forecast_topic', value='a b')])
    node = make_node()
    try:
        result = node.set_parameters([Parameter('max_forecast_age_s', value=-1.0)])[0]
        assert not result.successful and 'max_forecast_age_s' in result.reason
        assert not node.set_parameters([Parameter('stroke_m', value=2.0)])[0].successful
        assert node.get_parameter('stroke_m').value == 1.0
        described = node.describe_parameter('qos_depth')
        assert (described.integer_range[0].from_value,
                described.integer_range[0].to_value) == (1, 10000)
        assert '[m]' in node.describe_parameter('point_x_m').description
        # the default no-preview model is the extrapolating one, and it reaches the MPC
        assert node.get_parameter('no_preview').value == 'extrapolate'
        assert node.compensator.no_preview == 'extrapolate'
        assert node.compensator.extrapolation_s == 1.0
    finally:
        node.destroy_node()
    node = make_node(no_preview='hold', extrapolation_s=2.0)
    try:
        assert node.compensator.no_preview == 'hold'
        assert node.compensator.extrapolation_s == 2.0
    finally:
        node.destroy_node()
    with pytest.raises(ValueError, match='no_preview'):
        HeaveCompensatorNode(parameter_overrides=[Parameter('no_preview', value='linear')])


# -- processes ---------------------------------------------------------------------------------

def _helpers():
    """Return the process helpers of test_node_processes (ros2_run, share, Processes)."""
    import importlib.util
    spec = importlib.util.spec_from_file_location('node_processes',
                                                  ROOT / 'test' / 'test_node_processes.py')
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.ros2_run, module.share, module.Processes


def _wait_for_log(procs, name, text, timeout_s=90.0):
    deadline = time.monotonic() + timeout_s
    while text not in procs.log(name) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert text in procs.log(name), procs.log(name)


def test_invalid_parameter_exits_2_with_the_reason(tmp_path):
    """A bad value on the command line: one line on stderr and exit code 2."""
    import subprocess
    ros2_run, _, _ = _helpers()
    result = subprocess.run(ros2_run('heave_compensator', '--ros-args', '-p', 'stroke_m:=-1.0'),
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 2, result.stderr
    assert 'heave_compensator: invalid parameter: stroke_m must be a finite number > 0' in \
        result.stderr


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_sigint_and_sigterm_exit_0(tmp_path, sig):
    """The node, started like ros2 run with the 5415M parameters, stops cleanly on a signal."""
    ros2_run, share, Processes = _helpers()
    with Processes(tmp_path) as procs:
        procs.start('compensator', ros2_run('heave_compensator', '--ros-args', '--params-file',
                                            share('config', 'heave_compensator.yaml')))
        _wait_for_log(procs, 'compensator', 'compensating point (-56.8, 5.718) m')
        time.sleep(0.5)
        assert procs.stop('compensator', sig) == 0, procs.log('compensator')
    assert 'Traceback' not in procs.log('compensator')


BAG_5415M = ROOT / 'bags' / '5415m_short'
DT = 0.1


def _yaml_settings():
    """Return the deck point and HeaveCompensator settings of config/heave_compensator.yaml."""
    import yaml
    text = (ROOT / 'config' / 'heave_compensator.yaml').read_text(encoding='utf-8')
    c = yaml.safe_load(text)['heave_compensator']['ros__parameters']
    assert c['rate_hz'] == 1 / DT
    return (c['point_x_m'], c['point_y_m']), {
        'horizon_s': c['horizon_s'], 'stroke': c['stroke_m'],
        'velocity': c['max_velocity_m_s'], 'acceleration': c['max_acceleration_m_s2'],
        'latency_s': c['latency_s'], 'actuator_lag_s': c['actuator_lag_s'],
        'no_preview': c['no_preview'], 'extrapolation_s': c['extrapolation_s']}


def _start_pipeline(procs, tmp_path, rate, duration, forecaster=(), compensator=(),
                    record=True):
    """Start forecaster (5415M), compensator, record and a --clock replay of 5415m_short."""
    ros2_run, share, _ = _helpers()
    sim = ('-p', 'use_sim_time:=true')
    procs.start('forecaster', ros2_run('forecaster', '--ros-args', '--params-file',
                                       share('config', '5415m.yaml'), *sim,
                                       '-p', 'input_qos:=reliable', '-p', 'qos_depth:=1000',
                                       *forecaster))
    procs.start('compensator', ros2_run('heave_compensator', '--ros-args', '--params-file',
                                        share('config', 'heave_compensator.yaml'), *sim,
                                        '-p', 'input_qos:=reliable', *compensator))
    if record:
        procs.start('record', ros2_run('record', str(tmp_path / 'out'), '--also',
                                       '/heave_compensator/command',
                                       'sensor_msgs/msg/JointState', '--ros-args', *sim))
    # /clock every 0.05 s of bag time: the 10 Hz ticks fall on it, at a fifth of the load
    return procs.start('replay', ros2_run('replay', str(BAG_5415M), '--rate', str(rate),
                                          '--clock', '--clock-period', '0.05', '--duration',
                                          str(duration), '--wait-subscribers', '30'))


def _recorded(path):
    """Return the recorded commands, forecasts (with arrival times) and bands of a run."""
    from rosbags.rosbag2 import Reader
    from sensor_msgs.msg import JointState
    with Reader(path) as reader:
        topics = {c.topic: c for c in reader.connections}

        def read(topic, cls):
            return [(t / NS, deserialize_message(bytes(raw), cls))
                    for _, t, raw in reader.messages([topics[topic]])]
        commands = [m for _, m in read('/heave_compensator/command', JointState)]
        forecasts = read('/forecaster/forecast/trajectory', JointTrajectory)
        bands = {edge: {_motion_arrays(m)[0]: _motion_arrays(m)[2] for _, m in
                        read(f'/forecaster/forecast/{edge}', JointTrajectory)}
                 for edge in ('lower', 'upper')}
    return commands, forecasts, bands


def _recorded_status(path):
    """Return the values of the compensator's last recorded /diagnostics status."""
    from diagnostic_msgs.msg import DiagnosticArray
    from ship_dmd_forecast.ros.record import read_messages
    statuses = [status for raw in read_messages(path, topic_suffix='/diagnostics')
                for status in deserialize_message(raw, DiagnosticArray).status
                if status.name.endswith('heave compensator')]
    return {kv.key: kv.value for kv in statuses[-1].values}


def _motion_arrays(msg):
    """Return (stamp [s], time_from_start [s], heave/roll/pitch (steps, 3)) of a forecast."""
    names = list(msg.joint_names)
    columns = [names.index(m) for m in ('heave', 'roll', 'pitch')]
    offsets = np.array([p.time_from_start.sec + p.time_from_start.nanosec / NS
                        for p in msg.points])
    values = np.array([p.positions for p in msg.points])[:, columns]
    return msg.header.stamp.sec + msg.header.stamp.nanosec / NS, offsets, values


def _plant(point):
    """Return the bag's odometry times [s] and the deck point's vertical motion [m]."""
    from ship_dmd_forecast.bagio.reader import read_bag
    from ship_dmd_forecast.control import point_vertical_motion
    from ship_dmd_forecast.variables import extract
    odometry = read_bag(BAG_5415M)['odometry']
    heave, roll, pitch = extract(['heave', 'roll', 'pitch'], 'odometry', odometry.values).T
    return odometry.stamps_ns / NS, point_vertical_motion(heave, roll, pitch, point)


def _rms(values):
    return float(np.sqrt(np.mean(np.square(values))))


def test_end_to_end_residual_matches_the_offline_closed_loop(tmp_path):
    """
    Replay, forecaster (auto), compensator, record: the residual of the recorded commands.

    Compared with :func:`ship_dmd_forecast.control.closed_loop.simulate` (mode ``band``)
    on the same bag, on the node's timeline (first tick on, 10 Hz) and with the forecasts
    and bands the recorder received, each available from its arrival (the recorder's sim
    clock): the ratio RMS(residual) / RMS(point motion) over the run and over the part after
    the first forecast, within 5 %; and the node's residual series is nearer to the offline
    preview run than to the offline run without preview.
    """
    from ship_dmd_forecast.control.closed_loop import (point_forecast, residual_from_commands,
                                                       simulate)
    _, _, Processes = _helpers()
    rate, duration = 3.0, 270.0
    with Processes(tmp_path) as procs:
        replay = _start_pipeline(procs, tmp_path, rate, duration)
        deadline = time.monotonic() + duration / rate + 120.0
        while replay.poll() is None and time.monotonic() < deadline:
            time.sleep(0.5)
        assert replay.returncode == 0, procs.log('replay')
        time.sleep(2.0)
        assert procs.stop('compensator', signal.SIGINT) == 0, procs.log('compensator')
        assert procs.stop('forecaster', signal.SIGINT) == 0, procs.log('forecaster')
        assert procs.stop('record', signal.SIGTERM) == 0, procs.log('record')
    for name in ('compensator', 'forecaster', 'record'):
        assert 'Traceback' not in procs.log(name), procs.log(name)
    commands, forecasts, bands = _recorded(tmp_path / 'out')
    times = np.array([c.header.stamp.sec + c.header.stamp.nanosec / NS for c in commands])
    position = np.array([c.position[0] for c in commands])
    command = np.array([(c.position[0], c.velocity[0], c.effort[0]) for c in commands])
    assert np.all(np.isfinite(command))
    point, settings = _yaml_settings()
    limits = [settings[name] for name in ('stroke', 'velocity', 'acceleration')]
    assert np.all(np.abs(command) <= np.array(limits) * (1 + 1e-9))
    # one command per control instant: late ticks are caught up, none lost
    np.testing.assert_allclose(np.diff(times), DT, atol=1e-6)
    assert len(forecasts) >= 4 and len(bands['lower']) >= 4, procs.log('forecaster')

    plant_t, plant_z = _plant(point)
    start = times[0] - DT                          # the first tick
    grid = start + DT * np.arange(int(round((times[-1] - start) / DT)) + 1)
    timeline = []
    for arrival, msg in forecasts:
        stamp, offsets, motions = _motion_arrays(msg)
        # available from its arrival; its leads re-counted from then (same instants)
        timeline.append(point_forecast(arrival - start, offsets + stamp - arrival, motions,
                                       point, lower=bands['lower'].get(stamp),
                                       upper=bands['upper'].get(stamp)))
    z = np.interp(grid, plant_t, plant_z)
    offline = {mode: simulate(z, DT, settings, mode, timeline, start=1)
               for mode in ('band', 'reactive')}
    node_residual, node_ratio = residual_from_commands(times, position, plant_t, plant_z)
    nearest = np.round((times - start) / DT).astype(int)
    preview = times >= start + timeline[0].issue_time_s
    for label, window in (('run', slice(None)), ('after the first forecast', preview)):
        ours = _rms(node_residual[window]) / _rms(np.interp(times[window], plant_t, plant_z))
        theirs, without = (_rms(offline[mode]['residual'][nearest][window])
                           / _rms(z[nearest][window]) for mode in ('band', 'reactive'))
        print(f'residual / motion RMS, {label}: node {ours:.4f}, offline band {theirs:.4f},'
              f' offline reactive {without:.4f}')
        assert abs(ours - theirs) <= 0.05 * theirs, (ours, theirs)
    assert node_ratio < 0.8                        # it compensates at all

    def distance(mode):
        other = offline[mode]['residual'][nearest][preview]
        return _rms(node_residual[preview] - other) / _rms(other)
    # the stroke binds, so the preview matters (offline, 17 % less residual than without):
    # the node's residual series follows the offline preview run, not the reactive one
    band, reactive = distance('band'), distance('reactive')
    print(f'RMS(node - offline) / RMS(offline) after the first forecast: band {band:.3f}, '
          f'reactive {reactive:.3f}; {len(commands)} commands, {len(forecasts)} forecasts')
    assert band < 0.5 * reactive, (band, reactive)
    # and its own account: in preview with the band at the end, never back to reactive
    status = _recorded_status(tmp_path / 'out')
    assert status['mode'] == 'preview' and status['band_in_use'] == 'true', status
    assert status['switches_to_reactive'] == '0' and int(status['preview_steps']) > 500
    assert status['limit_hits'] == status['internal_errors'] == '0', status
    assert offline['band']['limit_hits'] == 0


def test_forecaster_killed_the_node_goes_on_reactively(ros_context, tmp_path):
    """Kill -9 of the forecaster: reactive once the last forecast is too old, commands go on."""
    from diagnostic_msgs.msg import DiagnosticArray
    from sensor_msgs.msg import JointState
    _, _, Processes = _helpers()
    probe = rclpy.create_node('compensator_probe')
    commands, statuses = [], []
    probe.create_subscription(JointState, '/heave_compensator/command',
                              lambda m: commands.append(time.monotonic()), 100)
    probe.create_subscription(DiagnosticArray, '/diagnostics', lambda m: statuses.extend(
        s for s in m.status if s.name.endswith('heave compensator')), 10)

    def spin_until(condition, timeout_s):
        end = time.monotonic() + timeout_s
        while not condition() and time.monotonic() < end:
            rclpy.spin_once(probe, timeout_sec=0.05)
        return condition()

    def mode():
        return {kv.key: kv.value for kv in statuses[-1].values}['mode'] if statuses else None
    try:
        with Processes(tmp_path) as procs:
            # the paper's ADMD on 2 waves forecasts after 40 s of bag time
            replay = _start_pipeline(procs, tmp_path, 4.0, 400.0, record=False,
                                     forecaster=('-p', 'method:=paper', '-p', 'niw:=2'),
                                     compensator=('-p', 'max_forecast_age_s:=20.0'))
            assert spin_until(lambda: mode() == 'preview', 120.0), procs.log('compensator')
            forecaster = procs.procs['forecaster'][0]
            forecaster.send_signal(signal.SIGKILL)
            forecaster.wait(10)
            killed = time.monotonic()
            # 20 s of bag time at 4x: reactive after at most 5 s, plus a diagnostics period
            assert spin_until(lambda: mode() == 'reactive', 30.0), procs.log('compensator')
            switched = time.monotonic()
            assert 'too old' in statuses[-1].message
            spin_until(lambda: False, 3.0)
            assert replay.poll() is None, procs.log('replay')
            assert procs.stop('replay', signal.SIGTERM) == 0
            assert procs.stop('compensator', signal.SIGTERM) == 0, procs.log('compensator')
    finally:
        probe.destroy_node()
    assert 'Traceback' not in procs.log('compensator')
    # commanding went on through the switch, at about 10 Hz of bag time (40 per wall second)
    after = np.array([t for t in commands if t > killed])
    assert after.size > 0 and after[-1] > switched + 2.0
    assert np.max(np.diff(after)) < 1.0, np.max(np.diff(after))
    values = {kv.key: kv.value for kv in statuses[-1].values}
    assert int(values['switches_to_reactive']) >= 1 and values['limit_hits'] == '0'
