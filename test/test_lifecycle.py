# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
The managed forecaster driven from another process through its lifecycle services.

The forecaster runs as its own process (``ros2 run``-like, ``autostart:=false``) while a
looping replay feeds it; this test process calls ``/forecaster/change_state`` and
``/forecaster/get_state`` (lifecycle_msgs) and subscribes to the forecast topics. Run under
scripts/isolated.sh (``make test`` does).
"""
import signal
import time

from diagnostic_msgs.msg import DiagnosticArray
from lifecycle_msgs.msg import State, Transition
from lifecycle_msgs.srv import ChangeState, GetState
import pytest
from rcl_interfaces.srv import DescribeParameters
import rclpy
from std_msgs.msg import Float64, Float64MultiArray
from test_node_processes import BAG, Processes, ros2_run, share
from trajectory_msgs.msg import JointTrajectory

pytestmark = pytest.mark.ros

FORECAST_TOPICS = {'/forecaster/forecast/trajectory': JointTrajectory,
                   '/forecaster/forecast': Float64MultiArray,
                   '/forecaster/modes': Float64MultiArray,
                   '/forecaster/encounter_period': Float64,
                   '/diagnostics': DiagnosticArray}


class Probe:
    """A node that counts what arrives on the forecaster's topics and calls its services."""

    def __init__(self):
        """Create the node, the subscriptions and the service clients."""
        self.node = rclpy.create_node('lifecycle_probe')
        self.counts = dict.fromkeys(FORECAST_TOPICS, 0)
        for topic, cls in FORECAST_TOPICS.items():
            self.node.create_subscription(cls, topic, self._counter(topic), 50)
        self.get_state = self.node.create_client(GetState, '/forecaster/get_state')
        self.change_state = self.node.create_client(ChangeState, '/forecaster/change_state')
        self.describe = self.node.create_client(DescribeParameters,
                                                '/forecaster/describe_parameters')

    def _counter(self, topic):
        def count(msg):
            """Count one message."""
            self.counts[topic] += 1
        return count

    def spin(self, seconds):
        """Process callbacks for ``seconds`` of wall time."""
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            rclpy.spin_once(self.node, timeout_sec=0.05)

    def call(self, client, request, timeout=20.0, log=''):
        """Call a service and return its response (the request is sent again if lost)."""
        assert client.wait_for_service(timeout_sec=timeout), \
            f'{client.srv_name} not available\n{log}'
        for _ in range(3):
            future = client.call_async(request)
            end = time.monotonic() + timeout / 3
            while not future.done() and time.monotonic() < end:
                rclpy.spin_once(self.node, timeout_sec=0.05)
            if future.done():
                return future.result()
        raise AssertionError(f'{client.srv_name} did not answer\n{log}')

    def state(self, timeout=20.0, log=''):
        """Return the forecaster's lifecycle state id."""
        return self.call(self.get_state, GetState.Request(), timeout, log).current_state.id

    def transition(self, transition_id):
        """Request a transition and return whether it succeeded."""
        request = ChangeState.Request()
        request.transition.id = transition_id
        return self.call(self.change_state, request).success

    def wait_for(self, topic, count, timeout):
        """Spin until ``topic`` has at least ``count`` messages; return its count."""
        end = time.monotonic() + timeout
        while self.counts[topic] < count and time.monotonic() < end:
            rclpy.spin_once(self.node, timeout_sec=0.05)
        return self.counts[topic]


@pytest.fixture(scope='module')
def ros_context():
    """Provide an rclpy context for the module."""
    rclpy.init()
    yield
    rclpy.shutdown()


def test_every_transition_from_another_process(ros_context, tmp_path):
    """Nothing is published unless active; forecasts resume after re-activation."""
    forecaster = ros2_run('forecaster', '--ros-args', '--params-file', share('config', 'kcs.yaml'),
                          '-p', 'autostart:=false', '-p', 'method:=paper', '-p', 'niw:=1',
                          '-p', 'nts:=0',
                          '-p', 'input_qos:=reliable', '-p', 'qos_depth:=1000')
    replay = ros2_run('replay', str(BAG), '--rate', '1', '--loop', '--topics',
                      '/ship/odometry', '/ship/propeller')
    trajectory = '/forecaster/forecast/trajectory'
    probe = Probe()
    try:
        with Processes(tmp_path) as procs:
            procs.start('forecaster', forecaster)
            procs.start('replay', replay)
            # the first answer waits for the process to start up (imports, on a loaded machine)
            time.sleep(2.0)
            assert probe.state(timeout=90.0, log=procs.log('forecaster')) == \
                State.PRIMARY_STATE_UNCONFIGURED
            # the contract's ranges are visible to `ros2 param describe`
            request = DescribeParameters.Request(names=['niw', 'te_tolerance'])
            niw, tolerance = probe.call(probe.describe, request).descriptors
            assert (niw.integer_range[0].from_value, niw.integer_range[0].to_value) == (1, 64)
            assert 'encounter waves' in niw.description
            assert tolerance.floating_point_range[0].to_value == 1.0
            probe.spin(3.0)
            assert sum(probe.counts.values()) == 0

            assert probe.transition(Transition.TRANSITION_CONFIGURE)
            assert probe.state() == State.PRIMARY_STATE_INACTIVE
            probe.spin(4.0)       # inactive: configured, not subscribed, silent
            assert sum(probe.counts.values()) == 0, probe.counts

            assert probe.transition(Transition.TRANSITION_ACTIVATE)
            assert probe.state() == State.PRIMARY_STATE_ACTIVE
            # one wave window (32 + history samples, about 1.4 s of bag time) then a
            # forecast every encounter period (1.32 s)
            assert probe.wait_for(trajectory, 3, timeout=30.0) >= 3, procs.log('forecaster')
            assert probe.wait_for('/forecaster/forecast', 3, timeout=5.0) >= 3
            assert probe.counts['/diagnostics'] >= 1

            assert probe.transition(Transition.TRANSITION_DEACTIVATE)
            assert probe.state() == State.PRIMARY_STATE_INACTIVE
            probe.spin(1.0)       # what was in flight
            before = dict(probe.counts)
            probe.spin(5.0)
            assert probe.counts == before, 'published while inactive'

            assert probe.transition(Transition.TRANSITION_ACTIVATE)
            target = before[trajectory] + 3
            assert probe.wait_for(trajectory, target, timeout=30.0) >= target, \
                procs.log('forecaster')

            assert probe.transition(Transition.TRANSITION_DEACTIVATE)
            assert probe.transition(Transition.TRANSITION_CLEANUP)
            assert probe.state() == State.PRIMARY_STATE_UNCONFIGURED
            probe.spin(1.0)
            before = dict(probe.counts)
            probe.spin(3.0)
            assert probe.counts == before, 'published while unconfigured'
            # configure again from scratch, then shut down: the process ends by itself
            assert probe.transition(Transition.TRANSITION_CONFIGURE)
            assert probe.transition(Transition.TRANSITION_INACTIVE_SHUTDOWN)
            process = procs.procs['forecaster'][0]
            assert process.wait(timeout=15.0) == 0, procs.log('forecaster')
            assert procs.stop('replay', signal.SIGTERM) == 0, procs.log('replay')
        log = procs.log('forecaster')
        assert 'Traceback' not in log
    finally:
        probe.node.destroy_node()
