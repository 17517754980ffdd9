# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
The topic contract shared by the bags, the node and the offline study.

Messages are reduced to flat float vectors with a fixed field layout per topic kind. The
same functions work on rclpy messages and on messages deserialized by rosbags, because both
expose the ROS field names as attributes.
"""
import numpy as np

#: Default topic name and ROS type of each input kind.
TOPICS = {
    'odometry': ('/ship/odometry', 'nav_msgs/msg/Odometry'),
    'rudder': ('/ship/rudder', 'sensor_msgs/msg/JointState'),
    'propeller': ('/ship/propeller', 'geometry_msgs/msg/WrenchStamped'),
}

#: Field layout of the flat vector of each kind (SI units, radians, REP 103 axes).
FIELDS = {
    # pose in header.frame_id, twist in child_frame_id (base_link)
    'odometry': ('x', 'y', 'z', 'qx', 'qy', 'qz', 'qw', 'u', 'v', 'w', 'p', 'q', 'r'),
    'rudder': ('rudder',),
    'propeller': ('thrust', 'torque'),
}

#: Joint name of the rudder in sensor_msgs/JointState.
RUDDER_JOINT = 'rudder'


def stamp_ns(msg):
    """Return the header stamp of ``msg`` in integer nanoseconds."""
    stamp = msg.header.stamp
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def fields_from_message(kind, msg):
    """
    Flatten one input message into the float vector of ``FIELDS[kind]``.

    Parameters
    ----------
    kind : {'odometry', 'rudder', 'propeller'}
        Input kind, see :data:`TOPICS`.
    msg : message
        An rclpy or rosbags message of the kind's type.

    Returns
    -------
    ndarray, shape (len(FIELDS[kind]),)
        The fields; non-finite values are returned as they are, for the caller to reject.

    Raises
    ------
    ValueError
        If ``kind`` is unknown, or a JointState has no ``rudder`` joint position.

    """
    if kind == 'odometry':
        pose = msg.pose.pose
        twist = msg.twist.twist
        return np.array((pose.position.x, pose.position.y, pose.position.z,
                         pose.orientation.x, pose.orientation.y, pose.orientation.z,
                         pose.orientation.w,
                         twist.linear.x, twist.linear.y, twist.linear.z,
                         twist.angular.x, twist.angular.y, twist.angular.z), dtype=float)
    if kind == 'rudder':
        names = list(msg.name)
        if RUDDER_JOINT not in names:
            raise ValueError(f'JointState has no {RUDDER_JOINT!r} joint (names: {names})')
        index = names.index(RUDDER_JOINT)
        if index >= len(msg.position):
            raise ValueError('JointState has no position for the rudder joint')
        return np.array((msg.position[index],), dtype=float)
    if kind == 'propeller':
        wrench = msg.wrench
        return np.array((wrench.force.x, wrench.torque.x), dtype=float)
    raise ValueError(f'unknown input kind {kind!r}; expected one of {sorted(TOPICS)}')
