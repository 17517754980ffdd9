# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""The variable registry against closed forms (quaternion products, rotations)."""
import numpy as np
import pytest
from ship_dmd_forecast.messages import FIELDS
from ship_dmd_forecast.variables import (extract, KindExtractor, REGISTRY, required_kinds,
                                         resolve)

ODO = FIELDS['odometry']


def _hamilton(a, b):
    """Hamilton product of quaternions stored as (w, x, y, z)."""
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return np.array([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
                     w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                     w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
                     w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2])


def _quaternion(roll, pitch, yaw):
    """Intrinsic z-y'-x'' rotation as the product q_z(yaw) q_y(pitch) q_x(roll)."""
    qz = np.array([np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)])
    qy = np.array([np.cos(pitch / 2), 0.0, np.sin(pitch / 2), 0.0])
    qx = np.array([np.cos(roll / 2), np.sin(roll / 2), 0.0, 0.0])
    return _hamilton(_hamilton(qz, qy), qx)


def _odometry(x=0.0, y=0.0, z=0.0, roll=0.0, pitch=0.0, yaw=0.0, u=0.0, v=0.0, w=0.0,
              scale=1.0):
    q = _quaternion(roll, pitch, yaw) * scale
    row = {'x': x, 'y': y, 'z': z, 'qw': q[0], 'qx': q[1], 'qy': q[2], 'qz': q[3], 'u': u,
           'v': v, 'w': w, 'p': 0.01, 'q': 0.02, 'r': 0.03}
    return np.array([row[f] for f in ODO])


def test_euler_angles_recover_the_quaternion_product():
    """Euler angles recover the quaternion product."""
    rng = np.random.default_rng(1)
    angles = np.column_stack([rng.uniform(-3.1, 3.1, 200), rng.uniform(-1.5, 1.5, 200),
                              rng.uniform(-3.1, 3.1, 200)])
    fields = np.array([_odometry(roll=a, pitch=b, yaw=c) for a, b, c in angles])
    got = extract(['roll', 'pitch', 'yaw'], 'odometry', fields)
    np.testing.assert_allclose(got, angles, atol=1e-12)
    # A quaternion of norm 1.05 (within tolerance) is normalised, same angles.
    scaled = np.array([_odometry(roll=a, pitch=b, yaw=c, scale=1.05) for a, b, c in angles])
    np.testing.assert_allclose(extract(['roll', 'pitch', 'yaw'], 'odometry', scaled),
                               angles, atol=1e-12)


def test_surge_and_sway_are_the_position_in_heading_axes():
    """Surge and sway are the position in heading axes."""
    yaw = np.deg2rad(30.0)
    # A point 100 m ahead along the heading: surge 100, sway 0.
    ahead = _odometry(x=100 * np.cos(yaw), y=100 * np.sin(yaw), z=-1.5, yaw=yaw)
    # A point 10 m to port of the heading axis: surge 0, sway +10.
    port = _odometry(x=-10 * np.sin(yaw), y=10 * np.cos(yaw), yaw=yaw)
    got = extract(['surge', 'sway', 'heave'], 'odometry', np.array([ahead, port]))
    np.testing.assert_allclose(got, [[100.0, 0.0, -1.5], [0.0, 10.0, 0.0]], atol=1e-12)


def test_drift_angle_sign_speed_and_velocities():
    """Drift angle sign speed and velocities."""
    # Sliding to port (v > 0, REP 103 y to port) at 5 deg: drift angle +5 deg.
    beta = np.deg2rad(5.0)
    fields = np.array([_odometry(u=np.cos(beta) * 2.0, v=np.sin(beta) * 2.0, w=0.1),
                       _odometry(u=1.0, v=-1.0)])
    got = extract(['drift_angle', 'speed', 'u', 'v', 'w', 'p', 'q', 'r'], 'odometry', fields)
    np.testing.assert_allclose(got[0], [beta, 2.0, 2 * np.cos(beta), 2 * np.sin(beta), 0.1,
                                        0.01, 0.02, 0.03], atol=1e-12)
    np.testing.assert_allclose(got[1, :2], [-np.pi / 4, np.sqrt(2.0)], atol=1e-12)


def test_rudder_thrust_torque():
    """Rudder thrust torque."""
    assert extract(['rudder'], 'rudder', np.array([[0.3]]))[0, 0] == 0.3
    np.testing.assert_array_equal(extract(['torque', 'thrust'], 'propeller',
                                          np.array([[12.0, 3.0]])), [[3.0, 12.0]])


def test_registry_declares_kinds_and_fields():
    """Registry declares kinds and fields."""
    assert {'x', 'y', 'z', 'surge', 'sway', 'heave', 'roll', 'pitch', 'yaw', 'u', 'v', 'w',
            'p', 'q', 'r', 'drift_angle', 'speed', 'rudder', 'thrust', 'torque'} <= set(REGISTRY)
    for var in REGISTRY.values():
        assert var.kind in FIELDS
        assert set(var.fields) <= set(FIELDS[var.kind])
    assert [v.name for v in REGISTRY.values() if v.wraps] == ['yaw']
    assert required_kinds(['surge', 'sway', 'heave', 'roll', 'pitch', 'yaw', 'rudder']) == \
        ['odometry', 'rudder']
    assert required_kinds(['x', 'y', 'z', 'u', 'v', 'w', 'pitch', 'roll', 'drift_angle',
                           'thrust', 'torque']) == ['odometry', 'propeller']


@pytest.mark.parametrize('names, message', [([], 'empty'), (['roll', 'heel'], 'unknown'),
                                            (['roll', 'roll'], 'duplicate')])
def test_resolve_rejects(names, message):
    """Resolve rejects."""
    with pytest.raises(ValueError, match=message):
        resolve(names)


def test_check_flags_only_the_fields_in_use():
    """Check flags only the fields in use."""
    pitch_only = KindExtractor('odometry', resolve(['pitch']))
    speed_only = KindExtractor('odometry', resolve(['u']))
    good = _odometry(u=3.0)
    assert pitch_only.check(good) is None
    bad_x = good.copy()
    bad_x[ODO.index('x')] = np.nan
    assert pitch_only.check(bad_x) is None   # x is not used by pitch
    assert KindExtractor('odometry', resolve(['surge'])).check(bad_x) == 'nonfinite'
    fast = good.copy()
    fast[ODO.index('u')] = 1e3
    assert speed_only.check(fast) == 'absurd'
    assert pitch_only.check(_odometry(scale=1.5)) == 'absurd'   # not a rotation
    assert speed_only.check(_odometry(scale=1.5)) is None
    with pytest.raises(ValueError, match='not computed from'):
        KindExtractor('rudder', resolve(['roll']))
