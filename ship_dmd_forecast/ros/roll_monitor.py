# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
MPC-side example: watch the predicted roll in ``~/forecast/trajectory``.

``roll_monitor`` subscribes to the forecaster's JointTrajectory and, for every forecast,
logs the largest predicted absolute value of one variable (default ``roll``) over the
horizon, when it is predicted to happen (bag/ROS time = ``header.stamp`` +
``time_from_start``) and whether it exceeds a limit. It is the reference for writing a
consumer: find the variable by name in ``joint_names`` (never by position), take timing
from ``header.stamp`` and ``time_from_start`` (never from the arrival time).

Parameters: ``trajectory_topic`` (default ``/forecaster/forecast/trajectory``),
``variable`` (``roll``), ``limit`` (0.35 rad, about 20 deg; in the variable's SI unit),
``degrees`` (print angles in degrees, default true).
"""
import math
import sys

import numpy as np
import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from trajectory_msgs.msg import JointTrajectory

_NS = 1_000_000_000


def peak(msg, variable):
    """
    Return (peak |value|, signed value, lead time [s], absolute time [s]) or None.

    Parameters
    ----------
    msg : trajectory_msgs.msg.JointTrajectory
        One forecast.
    variable : str
        Joint name to inspect.

    """
    names = list(msg.joint_names)
    if variable not in names or not msg.points:
        return None
    j = names.index(variable)
    values = np.array([p.positions[j] for p in msg.points])
    k = int(np.argmax(np.abs(values)))
    lead = msg.points[k].time_from_start.sec + msg.points[k].time_from_start.nanosec / _NS
    issued = msg.header.stamp.sec + msg.header.stamp.nanosec / _NS
    return abs(values[k]), float(values[k]), lead, issued + lead


class RollMonitor(Node):
    """Logs the predicted peak of one variable for every forecast."""

    def __init__(self):
        """Declare parameters and subscribe."""
        super().__init__('roll_monitor')
        topic = self.declare_parameter('trajectory_topic',
                                       '/forecaster/forecast/trajectory').value
        self.variable = self.declare_parameter('variable', 'roll').value
        self.limit = self.declare_parameter('limit', 0.35).value
        self.degrees = self.declare_parameter('degrees', True).value
        self.received = 0
        self.last = None
        self._warned = False
        self.create_subscription(JointTrajectory, topic, self.on_trajectory,
                                 QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))

    def on_trajectory(self, msg):
        """Log the predicted peak of ``variable`` in one forecast."""
        self.received += 1
        result = peak(msg, self.variable)
        if result is None:
            if not self._warned:
                self.get_logger().warning(f'no {self.variable!r} in joint_names '
                                          f'{list(msg.joint_names)}')
                self._warned = True
            return
        self.last = result
        magnitude, value, lead, when = result
        scale, unit = (180.0 / math.pi, 'deg') if self.degrees else (1.0, '')
        verdict = 'ABOVE LIMIT' if magnitude > self.limit else 'ok'
        self.get_logger().info(
            f'predicted max |{self.variable}| {magnitude * scale:.2f} {unit} '
            f'({value * scale:+.2f}) in {lead:.1f} s (t = {when:.1f} s), '
            f'limit {self.limit * scale:.1f} {unit}: {verdict}')


def main(args=None):
    """Run the monitor until SIGINT or SIGTERM; return 0."""
    rclpy.init(args=args)
    node = None
    try:
        node = RollMonitor()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
