# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
Checks of KCS records: turning indices and the share of a signal's variance in a band.

:func:`turning_indices` gives the advance and tactical diameter of a starboard turn;
:func:`band_fraction` the share of a signal's variance inside a frequency band, and
:func:`surge_encounter_fraction` that share of the steady-turn surge velocity at the
encounter frequency. ``python -m ship_dmd_forecast.simulation.kcs`` prints them for a run.
"""
import math

import numpy as np
from ship_dmd_forecast.simulation.kcs_model import L


def turning_indices(record):
    """
    Advance and tactical diameter of a starboard turn, over the model length.

    Parameters
    ----------
    record : ShipRecord
        A KCS record whose heading has turned through at least 180 deg after the rudder
        execute (``metadata['rudder_execute_s']``).

    Returns
    -------
    tuple of float
        ``(advance / L, tactical diameter / L)`` [-]: the distance along, and to starboard
        of, the approach heading at 90 deg and 180 deg of heading change, measured from the
        position at the rudder execute.

    """
    i0 = int(np.searchsorted(record.time, record.metadata['rudder_execute_s']))
    yaw = record.euler[:, 2]
    turn = -(yaw - yaw[i0])
    if turn.max() < math.pi:
        raise ValueError('the record does not turn through 180 deg')
    yaw0 = yaw[i0]
    rel = record.position[:, :2] - record.position[i0, :2]
    along = rel[:, 0] * math.cos(yaw0) + rel[:, 1] * math.sin(yaw0)
    starboard = rel[:, 0] * math.sin(yaw0) - rel[:, 1] * math.cos(yaw0)
    return (_crossing(turn, along, 0.5 * math.pi) / L, _crossing(turn, starboard, math.pi) / L)


def _crossing(turn, values, level):
    """Linear interpolation of ``values`` at the first up-crossing of ``level`` by ``turn``."""
    i = int(np.argmax(turn >= level))
    f = (level - turn[i - 1]) / (turn[i] - turn[i - 1])
    return float(values[i - 1] + f * (values[i] - values[i - 1]))


def band_fraction(time, values, band, t_from=0.0):
    """
    Fraction of the variance of a signal that lies in a frequency band.

    The samples from ``t_from`` on are detrended (least-squares line), Hann-windowed and
    transformed; the fraction is the periodogram's sum over ``band`` over its sum above zero
    frequency.

    Parameters
    ----------
    time : array_like
        Uniform sample times [s].
    values : array_like
        The signal (any unit).
    band : tuple of float
        Lower and upper angular frequency [rad/s].
    t_from : float, optional
        Start of the analysed part [s].

    Returns
    -------
    tuple of float
        ``(fraction [-], std in the band [unit of values])``.

    """
    time = np.asarray(time, dtype=float)
    keep = time >= t_from
    t, x = time[keep], np.asarray(values, dtype=float)[keep]
    x = x - np.polyval(np.polyfit(t, x, 1), t)
    spec = np.abs(np.fft.rfft(x * np.hanning(x.size))) ** 2
    freq = 2.0 * math.pi * np.fft.rfftfreq(x.size, t[1] - t[0])
    inside = (freq >= band[0]) & (freq <= band[1])
    fraction = float(spec[inside].sum() / spec[1:].sum())
    return fraction, math.sqrt(fraction) * float(x.std())


def surge_encounter_fraction(record):
    """
    Share of the steady-turn surge-velocity variance at the encounter frequency.

    The slow turn is removed by keeping only the record after the heading has turned through
    360 deg (the approach and the speed loss of the first circle) and a linear trend; what
    remains still holds the once-per-circle speed change of the turn in waves. The band is
    the record's encounter-frequency range widened by 15 % on either side.

    Parameters
    ----------
    record : ShipRecord
        A KCS record in waves that turns through more than 360 deg.

    Returns
    -------
    tuple of float
        ``(fraction [-], std of u in the band [m/s])``.

    """
    i0 = int(np.searchsorted(record.time, record.metadata['rudder_execute_s']))
    turn = -(record.euler[:, 2] - record.euler[i0, 2])
    if turn.max() < 2.5 * math.pi:
        raise ValueError('the record must turn through 450 deg')
    t_from = float(record.time[int(np.argmax(turn >= 2.0 * math.pi))])
    lo, hi = record.metadata['encounter_frequency_range_rad_s']
    return band_fraction(record.time, record.body_velocity[:, 0], (0.85 * lo, 1.15 * hi),
                         t_from)
