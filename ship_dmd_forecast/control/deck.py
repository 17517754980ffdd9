# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
Vertical motion of a deck point from the ship's heave, roll and pitch (REP 103).

Axes are REP 103 body axes (x forward, y to port, z up); roll and pitch are the intrinsic
z-y'-x'' Euler angles of :mod:`ship_dmd_forecast.messages` (positive roll lowers starboard,
positive pitch lowers the bow) and heave is the vertical position of the reference point.
"""
import numpy as np


def point_vertical_motion(heave, roll, pitch, point):
    """
    Return the vertical displacement [m] of a deck point, exact rotation.

    With R = Rz(yaw) Ry(pitch) Rx(roll) (REP 103, intrinsic z-y'-x''), a point at body
    coordinates (x, y, 0) relative to the reference point is at height::

        z = heave + (R @ [x, y, 0])_z = heave - x sin(pitch) + y cos(pitch) sin(roll)

    Yaw does not enter the vertical. Signs: x forward, y to port, z up; positive pitch puts
    the bow down (a point forward, x > 0, goes down), positive roll puts the port side up
    (a point to port, y > 0, goes up).

    Parameters
    ----------
    heave : array_like
        Vertical position of the reference point [m], z up.
    roll, pitch : array_like
        Euler angles [rad]; broadcast with ``heave``.
    point : (float, float)
        Body coordinates (x forward, y to port) of the deck point from the reference
        point [m].

    Returns
    -------
    ndarray
        Vertical position of the point [m], the broadcast shape of the inputs.

    Raises
    ------
    ValueError
        If ``point`` is not two finite numbers.

    """
    x, y = deck_point(point)
    pitch = np.asarray(pitch, dtype=float)
    return (np.asarray(heave, dtype=float) - x * np.sin(pitch)
            + y * np.cos(pitch) * np.sin(np.asarray(roll, dtype=float)))


def point_sensitivities(roll, pitch, point):
    """
    Return dz/dheave, dz/droll [m/rad], dz/dpitch [m/rad] of :func:`point_vertical_motion`.

    Parameters
    ----------
    roll, pitch : array_like
        Euler angles [rad] at which the derivatives are taken.
    point : (float, float)
        Body coordinates (x forward, y to port) of the deck point [m].

    Returns
    -------
    tuple of ndarray
        The three partial derivatives, broadcast shape of ``roll`` and ``pitch``.

    """
    x, y = deck_point(point)
    roll = np.asarray(roll, dtype=float)
    pitch = np.asarray(pitch, dtype=float)
    d_roll = y * np.cos(pitch) * np.cos(roll)
    d_pitch = -x * np.cos(pitch) - y * np.sin(pitch) * np.sin(roll)
    return np.ones_like(d_roll), d_roll, d_pitch


def deck_point(point):
    """Return ``point`` as two floats (x, y) [m], or raise ValueError."""
    values = np.asarray(point, dtype=float)
    if values.shape != (2,) or not np.all(np.isfinite(values)):
        raise ValueError(f'point must be two finite numbers (x, y) [m], got {point!r}')
    return float(values[0]), float(values[1])
