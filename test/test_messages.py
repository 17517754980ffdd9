# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""fields_from_cdr against rclpy's own serializer and deserializer."""
import math
import struct

from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState
from ship_dmd_forecast.messages import fields_from_cdr, fields_from_message, stamp_from_cdr
from ship_dmd_forecast.messages import stamp_ns


def _odometry(rng, frame_id, child):
    msg = Odometry()
    msg.header.stamp.sec = int(rng.integers(0, 2 ** 31 - 1))
    msg.header.stamp.nanosec = int(rng.integers(0, 10 ** 9))
    msg.header.frame_id = frame_id
    msg.child_frame_id = child
    p, o = msg.pose.pose.position, msg.pose.pose.orientation
    p.x, p.y, p.z, o.x, o.y, o.z, o.w = rng.standard_normal(7).tolist()
    msg.pose.covariance = rng.standard_normal(36).tolist()
    lin, ang = msg.twist.twist.linear, msg.twist.twist.angular
    lin.x, lin.y, lin.z, ang.x, ang.y, ang.z = rng.standard_normal(6).tolist()
    msg.twist.covariance = rng.standard_normal(36).tolist()
    return msg


def _joints(rng, names):
    msg = JointState()
    msg.header.stamp.sec = int(rng.integers(0, 1000))
    msg.header.frame_id = 'b' * int(rng.integers(0, 9))
    msg.name = names
    msg.position = rng.standard_normal(len(names)).tolist()
    msg.velocity = rng.standard_normal(len(names)).tolist()
    return msg


def _wrench(rng):
    msg = WrenchStamped()
    msg.header.stamp.nanosec = int(rng.integers(0, 10 ** 9))
    msg.header.frame_id = 'propeller'[:int(rng.integers(0, 10))]
    f, t = msg.wrench.force, msg.wrench.torque
    f.x, f.y, f.z, t.x, t.y, t.z = rng.standard_normal(6).tolist()
    return msg


def _cases():
    rng = np.random.default_rng(5)
    # frame ids of every length mod 8 move the doubles across alignment boundaries
    for length in range(9):
        yield 'odometry', _odometry(rng, 'w' * length, 'base_link'[:(length * 3) % 10])
        yield 'rudder', _joints(rng, ['a' * length, 'rudder', 'prop'][:2 + length % 2])
        yield 'propeller', _wrench(rng)


@pytest.mark.parametrize('kind, msg', list(_cases()))
def test_fields_from_cdr_equal_full_deserialization(kind, msg):
    raw = serialize_message(msg)
    stamp, fields = fields_from_cdr(kind, raw)
    full = deserialize_message(raw, type(msg))
    assert stamp == stamp_ns(full)
    np.testing.assert_array_equal(fields, fields_from_message(kind, full))


@pytest.mark.parametrize('kind, msg', list(_cases()))
def test_stamp_from_cdr_equals_full_deserialization(kind, msg):
    raw = serialize_message(msg)
    assert stamp_from_cdr(raw) == stamp_ns(deserialize_message(raw, type(msg)))
    assert stamp_from_cdr(raw[:11]) is None                      # too short for a stamp
    assert stamp_from_cdr(b'\x00\x00' + raw[2:]) is None         # CDR big-endian


def test_non_finite_fields_are_returned_for_the_grid_to_reject():
    msg = _wrench(np.random.default_rng(1))
    msg.wrench.force.x = math.nan
    msg.wrench.torque.x = math.inf
    _, fields = fields_from_cdr('propeller', serialize_message(msg))
    assert math.isnan(fields[0]) and fields[1] == math.inf


def test_other_encapsulations_are_left_to_full_deserialization():
    raw = bytearray(serialize_message(_wrench(np.random.default_rng(2))))
    raw[1] = 0x00                                   # CDR big-endian
    assert fields_from_cdr('propeller', bytes(raw)) is None


@pytest.mark.parametrize('kind, msg', [
    ('odometry', _odometry(np.random.default_rng(3), 'world', 'base_link')),
    ('rudder', _joints(np.random.default_rng(3), ['rudder'])),
    ('propeller', _wrench(np.random.default_rng(3))),
])
def test_truncated_messages_raise_value_error(kind, msg):
    raw = serialize_message(msg)
    # the end of the last field read, found by its bytes (independent of the layout code)
    last = fields_from_message(kind, msg)[-1]
    end = raw.rindex(struct.pack('<d', last)) + 8
    for cut in (3, 6, 14, end // 2, end - 1):
        with pytest.raises(ValueError):
            fields_from_cdr(kind, raw[:cut])


def test_joint_state_without_rudder_raises_value_error():
    raw = serialize_message(_joints(np.random.default_rng(4), ['propeller', 'fin']))
    with pytest.raises(ValueError, match='rudder'):
        fields_from_cdr('rudder', raw)


def test_layout_is_worked_out_again_when_the_frame_ids_change():
    # alternating frame ids of different lengths, and a truncated message after a layout was
    # kept: every answer equals full deserialization, the truncation is still caught
    rng = np.random.default_rng(6)
    msgs = [_odometry(rng, frame, child) for frame, child in
            (('w', 'base'), ('w', 'base'), ('world', 'b'), ('w', 'base'), ('', 'base_link'))]
    for msg in msgs:
        raw = serialize_message(msg)
        stamp, fields = fields_from_cdr('odometry', raw)
        full = deserialize_message(raw, Odometry)
        assert stamp == stamp_ns(full)
        np.testing.assert_array_equal(fields, fields_from_message('odometry', full))
    with pytest.raises(ValueError, match='truncated'):
        fields_from_cdr('odometry', serialize_message(msgs[-1])[:-8])
