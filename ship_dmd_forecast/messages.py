# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
The message contract shared by the node, the bags and the offline study.

Input topics and their ROS types, the flat field vector each message is reduced to, and the
quaternion / Euler-angle conversion (REP 103) that turns an odometry orientation into roll,
pitch and yaw. The same functions work on rclpy messages and on messages deserialized by
rosbags, because both expose the ROS field names as attributes; nothing here imports ROS.

:func:`fields_from_cdr` reads the same fields straight from a serialized message
(little-endian plain CDR, what the ROS 2 middlewares send): rclpy builds a Python object of
every nested message, about 230 us for one nav_msgs/Odometry on this project's machines,
while the node needs 13 numbers at known offsets (a few microseconds).
"""
import math
import struct

import numpy as np

#: Nanoseconds per second: stamps are integer nanoseconds throughout the package.
NS = 1_000_000_000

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

#: Encapsulation header of little-endian plain CDR (the serialization of ROS 2 messages).
CDR_LE = b'\x00\x01'


def stamp_ns(msg):
    """Return the header stamp of ``msg`` in integer nanoseconds."""
    stamp = msg.header.stamp
    return int(stamp.sec) * NS + int(stamp.nanosec)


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


def _align(pos, size):
    return (pos + size - 1) // size * size


def _cdr_string(body, pos):
    """Return (text, end) of the CDR string at ``pos`` (body offsets)."""
    pos = _align(pos, 4)
    (length,) = struct.unpack_from('<I', body, pos)
    end = pos + 4 + length
    if length == 0 or end > len(body):
        raise ValueError('bad CDR string')
    return bytes(body[pos + 4:end - 1]).decode('utf-8'), end


def cdr_layout(kind, body):
    """
    Return the layout of one little-endian CDR message body of ``kind``.

    Parameters
    ----------
    kind : {'odometry', 'rudder', 'propeller'}
        Input kind, see :data:`TOPICS`.
    body : bytes-like
        The message after its 4-byte encapsulation header.

    Returns
    -------
    frame_id : str
        The header's frame id.
    static_end : int
        Bytes ``[8, static_end)`` hold the strings and sequence lengths that fix the layout.
    offsets : list of int
        Offset of every field of ``FIELDS[kind]`` (a float64 each), from the body's start.
    end : int
        The least body length that holds every field.

    Raises
    ------
    ValueError
        If a string is malformed, or a JointState has no rudder position.
    struct.error
        If the body ends inside a string or sequence header.

    """
    frame_id, pos = _cdr_string(body, 8)
    if kind == 'odometry':
        _, pos = _cdr_string(body, pos)
        base = _align(pos, 8)
        twist = base + 7 * 8 + 36 * 8
        offsets = [base + 8 * i for i in range(7)] + [twist + 8 * i for i in range(6)]
        return frame_id, base, offsets, base + 2 * (36 * 8) + 13 * 8
    if kind == 'rudder':
        pos = _align(pos, 4)
        (count,) = struct.unpack_from('<I', body, pos)
        pos += 4
        names = []
        for _ in range(count):
            name, pos = _cdr_string(body, pos)
            names.append(name)
        pos = _align(pos, 4)
        (positions,) = struct.unpack_from('<I', body, pos)
        base = _align(pos + 4, 8)
        if RUDDER_JOINT not in names or names.index(RUDDER_JOINT) >= positions:
            raise ValueError(f'JointState has no position for a {RUDDER_JOINT!r} joint')
        return frame_id, base, [base + 8 * names.index(RUDDER_JOINT)], base + 8 * positions
    if kind == 'propeller':
        base = _align(pos, 8)
        return frame_id, base, [base, base + 24], base + 48
    raise ValueError(f'unknown input kind {kind!r}; expected one of {sorted(TOPICS)}')


#: The header stamp (sec, nanosec) that opens the body of every input message.
_CDR_STAMP = struct.Struct('<iI')


def stamp_from_cdr(raw):
    """
    Return the header stamp [ns] of one serialized input message, or None.

    None when the message is not little-endian plain CDR or too short to hold a stamp (the
    full reading, :func:`fields_from_cdr` or rclpy's, then decides what it is).
    """
    if bytes(raw[:2]) != CDR_LE:
        return None
    try:
        sec, nanosec = _CDR_STAMP.unpack_from(raw, 4)
    except struct.error:
        return None
    return sec * NS + nanosec


def fields_from_cdr(kind, raw):
    """
    Return the stamp and field vector of one serialized message, or None if not plain CDR LE.

    The result equals ``stamp_ns(msg), fields_from_message(kind, msg)`` of the deserialized
    message. Other encapsulations (big-endian, XCDR2) return None, for the caller to
    deserialize in full.

    Parameters
    ----------
    kind : {'odometry', 'rudder', 'propeller'}
        Input kind, see :data:`TOPICS`.
    raw : bytes-like
        The serialized message, encapsulation header included.

    Returns
    -------
    (int, ndarray of shape (len(FIELDS[kind]),)) or None
        Header stamp [ns] and fields; non-finite values are returned as they are.

    Raises
    ------
    ValueError
        If the message is truncated or malformed.

    """
    if bytes(raw[:2]) != CDR_LE:
        return None
    body = memoryview(raw)[4:]
    cached = _LAST_LAYOUT.get(kind)
    try:
        # the layout depends only on the body's bytes [8, static_end): reuse it while they
        # repeat (a topic's frame ids do not change), else work it out again
        if cached is None or body[8:8 + len(cached[0])] != cached[0]:
            _, static_end, offsets, end = cdr_layout(kind, body)
            cached = (bytes(body[8:static_end]), _stamp_and_fields(offsets), end)
            _LAST_LAYOUT[kind] = cached
        _, reader, end = cached
        if end > len(body):
            raise ValueError(f'{kind} message truncated: {len(body)} of {end} bytes')
        sec, nanosec, *fields = reader.unpack_from(body, 0)
    except (struct.error, UnicodeDecodeError) as error:
        raise ValueError(f'malformed {kind} message: {error}') from None
    return sec * NS + nanosec, np.array(fields)


#: Per input kind, the last layout read: (body bytes that fix it, reader, least body length).
_LAST_LAYOUT = {}


def _stamp_and_fields(offsets):
    """Return a Struct reading the header stamp and the float64 at each (increasing) offset."""
    layout, pos = ['<iI'], 8
    for offset in offsets:
        if offset < pos:
            raise ValueError(f'field offsets must increase, got {offsets}')
        layout.append(f'{offset - pos}xd')
        pos = offset + 8
    return struct.Struct(''.join(layout))


class ScalarMath:
    """Scalar functions (one message at a time, the node's hot path)."""

    sin = staticmethod(math.sin)
    cos = staticmethod(math.cos)
    atan2 = staticmethod(math.atan2)
    asin = staticmethod(math.asin)
    hypot = staticmethod(math.hypot)
    sqrt = staticmethod(math.sqrt)

    @staticmethod
    def clip(value, low, high):
        """Clip ``value`` to [low, high]."""
        return min(max(value, low), high)

    @staticmethod
    def positive_or_one(value):
        """Return ``value`` where positive, else 1."""
        return value if value > 0.0 else 1.0


class ArrayMath:
    """Vectorised functions (many messages at once, offline)."""

    sin = staticmethod(np.sin)
    cos = staticmethod(np.cos)
    atan2 = staticmethod(np.arctan2)
    asin = staticmethod(np.arcsin)
    hypot = staticmethod(np.hypot)
    sqrt = staticmethod(np.sqrt)
    clip = staticmethod(np.clip)

    @staticmethod
    def positive_or_one(value):
        """Return ``value`` where positive, else 1."""
        return np.where(value > 0.0, value, 1.0)


def euler_angles(qx, qy, qz, qw, xp):
    """Roll, pitch, yaw of a quaternion (normalised here), with function set ``xp``."""
    norm = xp.positive_or_one(xp.sqrt(qx * qx + qy * qy + qz * qz + qw * qw))
    qx, qy, qz, qw = qx / norm, qy / norm, qz / norm, qw / norm
    roll = xp.atan2(2.0 * (qw * qx + qy * qz), 1.0 - 2.0 * (qx * qx + qy * qy))
    pitch = xp.asin(xp.clip(2.0 * (qw * qy - qz * qx), -1.0, 1.0))
    yaw = xp.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
    return roll, pitch, yaw


def euler_from_quaternion(qx, qy, qz, qw):
    """
    Return roll, pitch, yaw [rad] of quaternions, REP 103 intrinsic z-y'-x''.

    Parameters
    ----------
    qx, qy, qz, qw : array_like
        Components of quaternions (vector part first); they are normalised first.

    Returns
    -------
    roll, pitch, yaw : ndarray
        Roll and yaw in (-pi, pi], pitch in [-pi/2, pi/2].

    """
    qx, qy, qz, qw = (np.asarray(a, dtype=float) for a in (qx, qy, qz, qw))
    return euler_angles(qx, qy, qz, qw, ArrayMath)


def euler_to_quaternion(roll, pitch, yaw):
    """
    Convert REP 103 roll, pitch, yaw (intrinsic z-y'-x'') to unit quaternions.

    Parameters
    ----------
    roll, pitch, yaw : array_like, shape (N,)
        Euler angles [rad].

    Returns
    -------
    ndarray, shape (N, 4)
        Quaternions (x, y, z, w). Yaw is wrapped to (-pi, pi] first, so the sign of the
        quaternion depends on the angles only, not on how many turns the yaw has made.

    """
    roll = np.asarray(roll, dtype=float)
    pitch = np.asarray(pitch, dtype=float)
    yaw = np.angle(np.exp(1j * np.asarray(yaw, dtype=float)))
    cr, sr = np.cos(roll / 2), np.sin(roll / 2)
    cp, sp = np.cos(pitch / 2), np.sin(pitch / 2)
    cy, sy = np.cos(yaw / 2), np.sin(yaw / 2)
    return np.stack((sr * cp * cy - cr * sp * sy,
                     cr * sp * cy + sr * cp * sy,
                     cr * cp * sy - sr * sp * cy,
                     cr * cp * cy + sr * sp * sy), axis=-1)


def quaternion_to_euler(quat):
    """
    Convert quaternions (x, y, z, w) to REP 103 roll, pitch, yaw.

    Parameters
    ----------
    quat : array_like, shape (N, 4)
        Quaternions (x, y, z, w), not necessarily normalised.

    Returns
    -------
    ndarray, shape (N, 3)
        Roll, pitch [rad] and yaw [rad] in (-pi, pi].

    """
    quat = np.asarray(quat, dtype=float)
    return np.stack(euler_from_quaternion(*np.moveaxis(quat, -1, 0)), axis=-1)
