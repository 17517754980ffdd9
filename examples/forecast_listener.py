# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
Minimal consumer of ``/forecaster/forecast/trajectory`` (the README's subscriber example).

Prints, for every forecast, the predicted roll [deg] one encounter period ahead. Run it
beside the forecaster (same ROS_DOMAIN_ID; through scripts/isolated.sh on this machine)::

    .venv/bin/python examples/forecast_listener.py
"""
import math

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from trajectory_msgs.msg import JointTrajectory


class ForecastListener(Node):
    """Reads one variable of the forecast by name, with its timing."""

    def __init__(self):
        """Subscribe to the trajectory (reliable, depth 10, as the forecaster publishes)."""
        super().__init__('forecast_listener')
        self.create_subscription(JointTrajectory, '/forecaster/forecast/trajectory',
                                 self.on_forecast, 10)

    def on_forecast(self, msg):
        """Print the roll predicted about one encounter period after the last sample."""
        if 'roll' not in msg.joint_names:
            return
        j = list(msg.joint_names).index('roll')      # by name, never by position
        step = min(31, len(msg.points) - 1)          # 32 steps per wave: one T_e ahead
        point = msg.points[step]
        lead = point.time_from_start.sec + point.time_from_start.nanosec * 1e-9
        issued = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        self.get_logger().info(f'roll at t = {issued + lead:.2f} s (in {lead:.2f} s): '
                               f'{math.degrees(point.positions[j]):+.2f} deg')


def main():
    """Spin until Ctrl-C."""
    rclpy.init()
    node = ForecastListener()
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    main()
