# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
The simulators' common output: one uniformly sampled record of a ship's response.

Bag writing (:mod:`ship_dmd_forecast.bagio`) consumes only this type, so a simulator is
free in how it integrates as long as it returns a :class:`ShipRecord`.
"""
from dataclasses import dataclass, field
from typing import Optional

import numpy as np


@dataclass(frozen=True)
class ShipRecord:
    """
    Time histories of one simulated run, SI units, radians, REP 103 axes.

    Attributes
    ----------
    case : str
        Case key, ``'5415m'`` or ``'kcs'``.
    time : ndarray, shape (K,)
        Simulated time [s], uniform step, starting at 0.
    position : ndarray, shape (K, 3)
        Reference-point position [m] in ``frame_id`` (x forward/north-like, y left, z up).
    euler : ndarray, shape (K, 3)
        Roll, pitch, yaw [rad] (intrinsic z-y'-x'' convention of REP 103).
    body_velocity : ndarray, shape (K, 6)
        u, v, w [m/s] and p, q, r [rad/s] in ``base_link`` (x forward, y left, z up).
    rudder : ndarray, shape (K,)
        Rudder angle [rad], positive turning the ship to port (REP 103 sign).
    wave_elevation : ndarray, shape (K,)
        Undisturbed wave elevation at the reference point [m] (auxiliary; the centre of
        gravity for 5415M, midship for KCS).
    frame_id : str
        Frame of ``position``: ``'carriage'`` (5415M) or ``'earth'`` (KCS).
    thrust, torque : ndarray, shape (K,), optional
        Propeller thrust [N] and torque [N m]; ``None`` when the case has no propeller data.
    metadata : dict
        Case, seed, simulator version, sea state, nominal speed [m/s], mean encounter
        period [s] and anything else a reader needs to interpret the run.

    """

    case: str
    time: np.ndarray
    position: np.ndarray
    euler: np.ndarray
    body_velocity: np.ndarray
    rudder: np.ndarray
    wave_elevation: np.ndarray
    frame_id: str
    thrust: Optional[np.ndarray] = None
    torque: Optional[np.ndarray] = None
    metadata: dict = field(default_factory=dict)
