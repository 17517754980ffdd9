# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
Replay, forecaster and a subscriber as separate processes, started like ``ros2 run``.

The executables are found through the ament index (``get_package_prefix`` then
``PREFIX/lib/ship_dmd_forecast/EXE``) after ``colcon build``; run under scripts/isolated.sh
(``make test`` does both). The test process is the subscriber.
"""
import os
from pathlib import Path
import signal
import subprocess
import time

from diagnostic_msgs.msg import DiagnosticArray
import numpy as np
import pytest
import rclpy
from rclpy.parameter import Parameter
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory

pytestmark = pytest.mark.ros

ROOT = Path(__file__).resolve().parents[1]
BAG = ROOT / 'bags' / 'kcs_short'
PACKAGE = 'ship_dmd_forecast'
NS = 1_000_000_000
KCS = ['x', 'y', 'z', 'u', 'v', 'w', 'pitch', 'roll', 'drift_angle', 'thrust', 'torque']


def ros2_run(executable, *args):
    """Return the command line ``ros2 run ship_dmd_forecast EXECUTABLE ARGS`` would exec."""
    from ament_index_python.packages import get_package_prefix, PackageNotFoundError
    try:
        prefix = Path(get_package_prefix(PACKAGE))
    except PackageNotFoundError:
        pytest.fail(f'{PACKAGE} is not in the ament index: run `make build` and the tests '
                    'under scripts/isolated.sh (make test does both)')
    path = prefix / 'lib' / PACKAGE / executable
    assert os.access(path, os.X_OK), f'{path} is not an executable'
    return [str(path), *args]


def share(*parts):
    """Return a path in the installed package share directory."""
    from ament_index_python.packages import get_package_share_directory
    return str(Path(get_package_share_directory(PACKAGE), *parts))


class Processes:
    """Started processes with their logs; stops them on exit of the block."""

    def __init__(self, directory):
        """Keep logs in ``directory``."""
        self.directory = directory
        self.procs = {}

    def start(self, name, command):
        """Start process ``name`` with its output in a log file."""
        log = open(self.directory / f'{name}.log', 'w')
        self.procs[name] = (subprocess.Popen(command, stdout=log, stderr=subprocess.STDOUT,
                                             env=os.environ.copy()), log)
        return self.procs[name][0]

    def log(self, name):
        """Return the log of process ``name``."""
        return (self.directory / f'{name}.log').read_text()

    def stop(self, name, sig, timeout=10.0):
        """Send ``sig`` and return the exit code (None if it did not exit in time)."""
        proc, log = self.procs[name]
        if proc.poll() is None:
            proc.send_signal(sig)
        try:
            return proc.wait(timeout)
        except subprocess.TimeoutExpired:
            return None

    def __enter__(self):
        """Enter the block."""
        return self

    def __exit__(self, *exc):
        """Kill what is still running; close the logs."""
        for proc, log in self.procs.values():
            if proc.poll() is None:
                proc.kill()
                proc.wait()
            log.close()


@pytest.fixture(scope='module')
def ros_context():
    """Provide an rclpy context for the module."""
    rclpy.init()
    yield
    rclpy.shutdown()


def test_forecasts_arrive_at_the_wave_rate_with_layout_and_timing(ros_context, tmp_path):
    """Forecasts arrive once per wave, causal, with layout and finite values."""
    rate, duration = 3.0, 36.0
    period = 1.32     # config/kcs.yaml
    dt = period / 32
    forecaster = ros2_run('forecaster', '--ros-args', '--params-file', share('config', 'kcs.yaml'),
                          '-p', 'method:=paper', '-p', 'use_sim_time:=true',
                          '-p', 'input_qos:=reliable',
                          '-p', 'qos_depth:=1000')
    replay = ros2_run('replay', str(BAG), '--rate', str(rate), '--clock', '--duration',
                      str(duration), '--topics', '/ship/odometry', '/ship/propeller',
                      '--wait-subscribers', '15')
    node = rclpy.create_node('probe', parameter_overrides=[Parameter('use_sim_time',
                                                                     value=True)])
    received = {'trajectory': [], 'forecast': [], 'diagnostics': []}

    def keep(kind):
        """Return a callback keeping (wall time, ROS time, message)."""
        def callback(msg):
            """Keep one message with its arrival times."""
            received[kind].append((time.monotonic(), node.get_clock().now().nanoseconds, msg))
        return callback

    node.create_subscription(JointTrajectory, '/forecaster/forecast/trajectory',
                             keep('trajectory'), 10)
    node.create_subscription(Float64MultiArray, '/forecaster/forecast', keep('forecast'), 10)
    node.create_subscription(DiagnosticArray, '/diagnostics', keep('diagnostics'), 10)
    try:
        with Processes(tmp_path) as procs:
            procs.start('forecaster', forecaster)
            procs.start('record', ros2_run('record', str(tmp_path / 'outputs'), '--ros-args',
                                           '-p', 'use_sim_time:=true'))
            replayer = procs.start('replay', replay)
            deadline = time.monotonic() + duration / rate + 30.0
            while replayer.poll() is None and time.monotonic() < deadline:
                rclpy.spin_once(node, timeout_sec=0.05)
            end = time.monotonic() + 1.5
            while time.monotonic() < end:
                rclpy.spin_once(node, timeout_sec=0.05)
            assert replayer.returncode == 0, procs.log('replay')
            assert procs.stop('forecaster', signal.SIGINT) == 0, procs.log('forecaster')
            assert 'Traceback' not in procs.log('forecaster')
            assert procs.stop('record', signal.SIGTERM) == 0, procs.log('record')
    finally:
        node.destroy_node()

    trajectories = [m for _, _, m in received['trajectory']]
    # warm-up is one window (32 NIW + 5 samples = 10.8 s), then one forecast per wave
    expected = (duration - (32 * 8 + 5) * dt) / period
    assert len(trajectories) >= 0.9 * expected - 1, [m.header.stamp for m in trajectories]
    stamps = np.array([m.header.stamp.sec * NS + m.header.stamp.nanosec for m in trajectories])
    np.testing.assert_allclose(np.diff(stamps), 32 * dt * NS, atol=1e3)
    # causal: no forecast arrives before its last observed sample, in bag time (how soon
    # after it is a speed, measured by bench/bench_node.py, not asserted here)
    lag = np.array([now - s for (_, now, _), s in zip(received['trajectory'], stamps)]) / NS
    assert np.all(lag >= -0.02), lag
    for msg in trajectories:
        assert list(msg.joint_names) == KCS
        assert len(msg.points) == 128
        offsets = [p.time_from_start.sec * NS + p.time_from_start.nanosec for p in msg.points]
        np.testing.assert_allclose(offsets, (np.arange(128) + 1) * dt * NS, atol=1)
        assert np.all(np.isfinite([p.positions for p in msg.points]))
    forecasts = [m for _, _, m in received['forecast']]
    assert len(forecasts) == len(trajectories)
    for fc, traj in zip(forecasts, trajectories):
        assert [(d.label, d.size, d.stride) for d in fc.layout.dim] == \
            [('step', 128, 128 * 11), ('variable', 11, 11)]
        np.testing.assert_array_equal(np.frombuffer(fc.data).reshape(128, 11),
                                      [p.positions for p in traj.points])
    statuses = [s for _, _, m in received['diagnostics'] for s in m.status
                if s.name == 'forecaster: ADMD forecast']
    assert statuses, 'no diagnostics from the forecaster'
    last = {kv.key: kv.value for kv in statuses[-1].values}
    assert int(last['forecasts_published']) >= len(trajectories)
    assert float(last['encounter_period_s']) == pytest.approx(period)
    assert last['skill_nrmse_now_1'] != 'n/a'
    assert sum(int(v) for k, v in last.items() if k.startswith('reset_')) == 0
    # the recorder's MCAP bag holds the same forecasts, in order
    from rclpy.serialization import deserialize_message
    from rosbags.rosbag2 import Reader
    with Reader(tmp_path / 'outputs') as reader:
        assert reader.connections and 'mcap' in str(list((tmp_path / 'outputs').iterdir()))
        topics = {c.topic: c for c in reader.connections}
        assert {'/forecaster/forecast', '/forecaster/modes', '/diagnostics'} <= set(topics)
        recorded = [deserialize_message(bytes(raw), JointTrajectory) for _, _, raw in
                    reader.messages([topics['/forecaster/forecast/trajectory']])]
        assert reader.topics['/diagnostics'].msgcount > 0
        assert reader.topics['/forecaster/modes'].msgcount == len(recorded)
    assert [m.header.stamp for m in recorded] == [m.header.stamp for m in trajectories]


def test_sigterm_stops_looping_replay_and_forecaster_cleanly(tmp_path):
    """Sigterm stops looping replay and forecaster cleanly."""
    forecaster = ros2_run('forecaster', '--ros-args', '--params-file', share('config', 'kcs.yaml'),
                          '-p', 'executor:=single_threaded', '-p', 'niw:=1',
                          '-p', 'method:=paper')
    replay = ros2_run('replay', str(BAG), '--rate', '4', '--loop', '--duration', '2',
                      '--topics', '/ship/odometry', '/ship/propeller')
    with Processes(tmp_path) as procs:
        procs.start('forecaster', forecaster)
        procs.start('replay', replay)
        deadline = time.monotonic() + 30.0   # the 2 s excerpt loops every 0.5 s
        while 'time_jump' not in procs.log('forecaster') and time.monotonic() < deadline:
            time.sleep(0.2)
        time.sleep(1.0)
        assert procs.stop('replay', signal.SIGTERM) == 0, procs.log('replay')
        assert procs.stop('forecaster', signal.SIGTERM) == 0, procs.log('forecaster')
    log = procs.log('forecaster')
    assert 'Traceback' not in log
    assert 'time_jump' in log     # the loop was seen as a jump back in time, and survived


COUNTER = """
import sys, rclpy
from nav_msgs.msg import Odometry
from rclpy.qos import QoSProfile, ReliabilityPolicy
rclpy.init()
node = rclpy.create_node('counter')
count = [0]
def on(msg):
    count[0] += 1
    print(count[0], flush=True)
node.create_subscription(Odometry, '/ship/odometry', on,
                         QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE))
rclpy.spin(node)
"""


@pytest.mark.parametrize('linger', [0, 30])
def test_replay_lingers_until_a_stalled_subscriber_has_every_message(tmp_path, linger):
    """A subscriber stalled past the replay's end gets every message only with ``--linger``."""
    import sys
    replay = ros2_run('replay', str(BAG), '--rate', '4', '--duration', '10', '--topics',
                      '/ship/odometry', '--depth', '5000', '--wait-subscribers', '30',
                      '--linger', str(linger))
    with Processes(tmp_path) as procs:
        counter = procs.start('counter', [sys.executable, '-c', COUNTER])
        replayer = procs.start('replay', replay)
        deadline = time.monotonic() + 60
        while not procs.log('counter').strip() and time.monotonic() < deadline:
            time.sleep(0.05)
        counter.send_signal(signal.SIGSTOP)          # a host too busy to run the subscriber
        while 'published' not in procs.log('replay') and time.monotonic() < deadline:
            time.sleep(0.05)
        time.sleep(1.0)
        counter.send_signal(signal.SIGCONT)
        assert replayer.wait(60) == 0, procs.log('replay')
        time.sleep(2.0)
        received = int(procs.log('counter').split()[-1])
        published = int(procs.log('replay').split('published ')[1].split()[0])
        assert procs.stop('counter', signal.SIGINT) is not None
    if linger:
        assert 'replay: all acknowledged' in procs.log('replay')
        assert received == published == 1000
    else:
        assert received < published            # what it had not received died with replay
