# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
ROS-free closed-loop simulation of the heave compensator, and its metrics.

Used by ``bench/bench_control.py`` and by the ``heave_compensator`` node's end-to-end test
(which compares the residual of its recorded commands, :func:`residual_from_commands`, with
an offline :func:`simulate` run).

- :class:`PointForecast` is one forecast of the deck point's motion: issue time [s], leads
  [s] from it, values and an optional band [m]; :func:`point_forecast` makes one from a
  heave / roll / pitch forecast (the band's half-width is the sum of the three half-widths
  times the point's sensitivities, an upper bound for a linearised band).
- :func:`preview_at` turns the latest forecast into the compensator's preview at the control
  leads: interpolated in time from the forecast's own start (:func:`forecast_start`, its
  value at the issue time) on, shifted by the measured point motion minus the forecast at
  the measurement's time, the shift decaying over ``anchor_s`` (the forecast is up to a wave
  old), and past the forecast's end the band is infinite (``-inf`` to ``inf``: the
  compensator then uses its no-preview prediction there).
- :func:`simulate` runs one controller mode over a point-motion series at the control rate:
  at control time ``t_k`` it measures ``z(t_k - latency)``, uses the newest forecast issued
  at or before ``t_k - latency``, and the command's actual position acts at ``t_{k+1}``.
"""
from dataclasses import dataclass
import time

import numpy as np
from ship_dmd_forecast.control.compensator import HeaveCompensator
from ship_dmd_forecast.control.deck import point_sensitivities, point_vertical_motion

#: Controller modes of :func:`simulate`.
MODES = ('none', 'reactive', 'forecast', 'band', 'perfect')


@dataclass(frozen=True)
class PointForecast:
    """One forecast of the deck point's vertical motion (see the module notes)."""

    issue_time_s: float
    leads_s: np.ndarray
    values: np.ndarray
    lower: np.ndarray = None
    upper: np.ndarray = None


def point_forecast(issue_time_s, leads_s, heave_roll_pitch, point, lower=None, upper=None,
                   offset=0.0):
    """
    Return the :class:`PointForecast` of a deck point from a heave, roll, pitch forecast.

    Parameters
    ----------
    issue_time_s : float
        Time of the forecast's last observation [s].
    leads_s : array_like, shape (K,)
        Leads of the forecast samples from ``issue_time_s`` [s], increasing.
    heave_roll_pitch : array_like, shape (K, 3)
        Forecast heave [m], roll [rad], pitch [rad].
    point : (float, float)
        Deck point (x forward, y to port) [m].
    lower, upper : array_like, shape (K, 3), optional
        Band of the three variables.
    offset : float, optional
        Subtracted from the point motion [m] (the static mean the actuator is set at).

    Returns
    -------
    PointForecast

    """
    values = np.asarray(heave_roll_pitch, dtype=float)
    z = point_vertical_motion(values[:, 0], values[:, 1], values[:, 2], point) - offset
    if lower is None:
        return PointForecast(float(issue_time_s), np.asarray(leads_s, dtype=float), z)
    half = 0.5 * (np.asarray(upper, dtype=float) - np.asarray(lower, dtype=float))
    gains = np.abs(np.column_stack(point_sensitivities(values[:, 1], values[:, 2], point)))
    half_width = np.sum(gains * half, axis=1)
    return PointForecast(float(issue_time_s), np.asarray(leads_s, dtype=float), z,
                         z - half_width, z + half_width)


def forecast_start(forecast):
    """
    Return the forecast's value at its issue time [m], its own start.

    The forecast's first sample lies a lead after its issue (one grid step for the node's), so
    the motion between the last observation and that sample is not in ``values``; the
    parabola through the first three samples (two: the line; one: that sample) extends the
    forecast back to ``issue_time_s``. Its error for a sinusoid of frequency ``w`` sampled
    every ``h`` is about ``(w h)^3`` of the amplitude (0.8 % for 5415M's grid).

    Parameters
    ----------
    forecast : PointForecast
        A forecast with at least one sample.

    Returns
    -------
    float
        The point motion at ``issue_time_s`` [m].

    """
    leads = forecast.leads_s[:3]
    if leads[0] <= 0.0:
        return float(forecast.values[0])
    weights = [np.prod([-b / (a - b) for b in leads if b != a]) for a in leads]
    return float(np.dot(weights, forecast.values[:leads.size]))


def preview_at(forecast, now_s, leads_s, measured, measured_time_s, anchor_s=2.0):
    """
    Return the preview (and band) of ``forecast`` at ``now_s + leads_s``.

    The forecast is a piecewise-linear curve through its start at the issue time
    (:func:`forecast_start`) and its samples, held past its end. Anchored
    (``anchor_s > 0``), it is shifted by the measured point motion minus that curve at the
    measurement's time, the shift decaying as ``exp(-(t - measured_time_s) / anchor_s)``
    for a target time ``t``: the measurement tells the forecast's error now, and that error
    is correlated over about ``anchor_s``.

    Parameters
    ----------
    forecast : PointForecast
        The newest forecast available.
    now_s : float
        Control time [s].
    leads_s : ndarray, shape (N,)
        The compensator's leads [s].
    measured : float
        The newest point-motion measurement [m].
    measured_time_s : float
        Its time [s].
    anchor_s : float, optional
        Decay time [s] of the shift toward the measurement; 0: no shift.

    Returns
    -------
    preview, lower, upper : ndarray, shape (N,)
        ``lower`` and ``upper`` are None when the forecast has no band.

    """
    times = forecast.issue_time_s + forecast.leads_s
    curve_times = np.r_[forecast.issue_time_s, times]
    curve = np.r_[forecast_start(forecast), forecast.values]
    target = now_s + leads_s
    preview = np.interp(target, curve_times, curve)
    if anchor_s > 0.0:
        shift = measured - np.interp(measured_time_s, curve_times, curve)
        preview = preview + shift * np.exp(-(target - measured_time_s) / anchor_s)
    if forecast.lower is None:
        return preview, None, None
    half = 0.5 * np.interp(target, times, forecast.upper - forecast.lower)
    half[target > times[-1]] = np.inf
    return preview, preview - half, preview + half


def _rms(values):
    return float(np.sqrt(np.mean(np.square(values))))


def _p99(values):
    return float(np.percentile(np.abs(values), 99))


def simulate(z, dt, settings, mode, timeline=(), start=0, anchor_s=2.0):
    """
    Run the compensator in ``mode`` over the point motion ``z`` and return its metrics.

    Parameters
    ----------
    z : array_like, shape (K,)
        Point motion at ``t_k = k dt`` [m] (its static mean removed).
    dt : float
        Control step [s].
    settings : dict
        :class:`HeaveCompensator` keyword arguments besides ``dt`` (``horizon_s``,
        ``stroke``, ``velocity``, ``acceleration``, ``latency_s``, ...).
    mode : {'none', 'reactive', 'forecast', 'band', 'perfect'}
        Passive, no preview, forecast preview, forecast preview with its band, the true
        future as preview.
    timeline : sequence of PointForecast, optional
        Forecasts in issue order (times on the same clock as ``t_k``); before the first
        one is available the controller runs without preview.
    start : int, optional
        First sample of the scored window (all modes of one comparison use the same).
    anchor_s : float, optional
        See :func:`preview_at`.

    Returns
    -------
    dict
        ``rms_ratio``, ``p99_ratio`` (residual over uncompensated motion), ``cost`` (mean
        square residual [m^2]), ``limit_hits`` (commands beyond a limit by more than 1e-9
        relative), ``rms_velocity`` [m/s], ``rms_acceleration`` [m/s^2], ``step_p50_s``,
        ``step_p99_s``, ``counters``, ``commands`` (K, 3: position, velocity, acceleration
        commanded for ``t_k``), ``position`` (actual actuator position at ``t_k``) and
        ``residual`` (``z + position``).

    Raises
    ------
    ValueError
        On an unknown mode or a latency that is not a multiple of ``dt``.

    """
    if mode not in MODES:
        raise ValueError(f'mode must be one of {MODES}, got {mode!r}')
    z = np.asarray(z, dtype=float)
    comp = HeaveCompensator(dt, **settings)
    delay = comp.latency_s / dt
    if abs(delay - round(delay)) > 1e-9:
        raise ValueError('latency_s must be a multiple of dt')
    delay = int(round(delay))
    n = comp.steps
    position = np.zeros(z.size)
    commands = np.zeros((z.size, 3))
    times = []
    issue = np.array([f.issue_time_s for f in timeline])
    future = np.concatenate([z, np.full(n, z[-1])])
    for k in range(z.size - 1 if mode != 'none' else 0):
        now = k * dt
        measured_index = max(k - delay, 0)
        measured = z[measured_index]
        preview = lower = upper = None
        if mode == 'perfect':
            preview = future[k + 1:k + 1 + n]
        elif mode in ('forecast', 'band') and issue.size:
            newest = np.searchsorted(issue, measured_index * dt, side='right') - 1
            if newest >= 0:
                preview, lower, upper = preview_at(timeline[newest], now, comp.leads_s,
                                                   measured, measured_index * dt, anchor_s)
                if mode == 'forecast':
                    lower = upper = None
        begin = time.perf_counter()
        commands[k + 1] = comp.step(measured, preview, lower, upper)
        times.append(time.perf_counter() - begin)
        position[k + 1] = comp.actual_position
    residual = z + position
    scored = slice(start, None)
    limits = np.array([comp.stroke, comp.velocity, comp.acceleration])
    return {
        'rms_ratio': _rms(residual[scored]) / _rms(z[scored]),
        'p99_ratio': _p99(residual[scored]) / _p99(z[scored]),
        'cost': float(np.mean(np.square(residual[scored]))),
        'limit_hits': int(np.sum(np.abs(commands) > limits * (1.0 + 1e-9))),
        'rms_velocity': _rms(commands[scored, 1]),
        'rms_acceleration': _rms(commands[scored, 2]),
        'step_p50_s': float(np.median(times)) if times else 0.0,
        'step_p99_s': float(np.percentile(times, 99)) if times else 0.0,
        'counters': dict(comp.counters),
        'commands': commands,
        'position': position,
        'residual': residual,
    }


def value_captured(cost, cost_reactive, cost_perfect):
    """Return ``(J_reactive - J) / (J_reactive - J_perfect)`` (NaN if perfect gains nothing)."""
    gain = cost_reactive - cost_perfect
    return float((cost_reactive - cost) / gain) if gain > 0.0 else float('nan')


def residual_from_commands(command_times_s, positions, plant_times_s, plant_z,
                           actuator_lag_s=0.0):
    """
    Return the residual of recorded actuator commands against the plant's point motion.

    Parameters
    ----------
    command_times_s : array_like, shape (M,)
        Times [s] at which the commanded positions act, increasing (the node's command
        stamps; the clock of ``plant_times_s``).
    positions : array_like, shape (M,)
        Commanded actuator positions [m].
    plant_times_s, plant_z : array_like, shape (K,)
        The point's vertical motion [m] (static mean removed) and its times [s].
    actuator_lag_s : float, optional
        The first-order lag of :class:`HeaveCompensator`, applied to the commands (0: none).

    Returns
    -------
    residual : ndarray, shape (M,)
        ``z(t) + actual position(t)`` at the command times [m].
    rms_ratio : float
        RMS of the residual over the RMS of ``z`` at the same times.

    Raises
    ------
    ValueError
        If the arrays differ in length, hold NaN, or the times do not increase.

    """
    times = np.asarray(command_times_s, dtype=float)
    actual = np.asarray(positions, dtype=float).copy()
    plant_times_s = np.asarray(plant_times_s, dtype=float)
    plant_z = np.asarray(plant_z, dtype=float)
    if times.shape != actual.shape or plant_times_s.shape != plant_z.shape:
        raise ValueError('times and values must have the same length')
    if not (np.all(np.isfinite(times)) and np.all(np.isfinite(actual))
            and np.all(np.isfinite(plant_z)) and np.all(np.isfinite(plant_times_s))):
        raise ValueError('NaN or inf in the commands or the plant motion')
    if np.any(np.diff(times) <= 0) or np.any(np.diff(plant_times_s) <= 0):
        raise ValueError('times must increase')
    if actuator_lag_s > 0.0:
        for k in range(1, actual.size):
            decay = np.exp(-(times[k] - times[k - 1]) / actuator_lag_s)
            actual[k] = decay * actual[k - 1] + (1.0 - decay) * actual[k]
    z = np.interp(times, plant_times_s, plant_z)
    residual = z + actual
    return residual, _rms(residual) / _rms(z)
