# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
The health of the online forecaster: levels, reasons, counters and latencies (ROS-free).

:meth:`ship_dmd_forecast.engine.ForecastEngine.status` assembles a :class:`HealthReport`
from the pieces here: :class:`InputLog` (arrivals per input kind: rates, silence),
:class:`LatencyLog` (the last :data:`LATENCY_WINDOW` refits' latencies),
:func:`fault_problems` (new rejections and resets, warm-up, errors) and
:func:`counter_values` (the key-value pairs in publishing order). The node turns the report
into a ``DiagnosticArray``; the levels are those of diagnostic_msgs/DiagnosticStatus.
"""
from dataclasses import dataclass
import math

import numpy as np

#: Health levels of :class:`HealthReport` (the values of diagnostic_msgs/DiagnosticStatus).
OK, WARN, ERROR = 0, 1, 2
#: Refits kept for the latency percentiles.
LATENCY_WINDOW = 1024


@dataclass
class HealthReport:
    """
    The engine's health at one moment (ROS-free; the node publishes it as diagnostics).

    Attributes
    ----------
    level : int
        :data:`OK`, :data:`WARN` or :data:`ERROR`.
    reasons : list of str
        Why the level is what it is (``['forecasting']`` when all is well).
    values : list of (str, str)
        Key-value pairs in publishing order: input rates [Hz], forecasts published, fit
        (fit + forecast) and refit-to-publish latency [ms] (median and p99 over the last
        :data:`LATENCY_WINDOW` refits), buffer fill and rows, T_e in use and estimated [s],
        grid step [s], failure, rejection and reset counters, live skill
        ``skill_nrmse_now_k`` (the paper's NRMSE for NOW = k over the last ``skill_window``
        forecasts).
    buffer_fill : float
        Fraction of the DMD window held, 0..1.
    skill : ndarray
        Live NRMSE per horizon wave (NaN before the first forecast is scored).

    """

    level: int
    reasons: list
    values: list
    buffer_fill: float
    skill: np.ndarray

    @property
    def message(self):
        """Return the reasons joined in one line."""
        return '; '.join(self.reasons)

    @classmethod
    def of(cls, problems, values, buffer_fill, skill):
        """Return the report of ``(level, reason)`` problems: the worst level, every reason."""
        level = max((at_least for at_least, _ in problems), default=OK)
        reasons = [reason for _, reason in problems] or ['forecasting']
        return cls(level=level, reasons=reasons, values=values, buffer_fill=buffer_fill,
                   skill=skill)


def fmt(value, digits=4):
    """Return ``value`` to ``digits`` significant digits, ``'n/a'`` if None or not finite."""
    if value is None or not math.isfinite(value):
        return 'n/a'
    return f'{value:.{digits}g}'


class InputLog:
    """Arrival counts and times of each input kind (monotonic clock)."""

    def __init__(self, start):
        """Start with no arrivals at monotonic time ``start`` [s]."""
        self.start = start
        self.arrivals = {}
        self.counted = {}
        self.last = {}

    def arrive(self, kind, now):
        """Count one message of ``kind`` arrived at ``now`` [s]."""
        self.arrivals[kind] = self.arrivals.get(kind, 0) + 1
        self.last[kind] = now

    def rate(self, kind, elapsed):
        """Return the arrival rate [Hz] since the previous call for ``kind``."""
        count = self.arrivals.get(kind, 0)
        rate = (count - self.counted.get(kind, 0)) / elapsed
        self.counted[kind] = count
        return rate

    def values(self, topics, elapsed):
        """Return the rate and count pairs of each ``kind -> topic`` over ``elapsed`` [s]."""
        return [pair for kind, topic in topics.items() for pair in (
            (f'input_rate_hz {topic}', f'{self.rate(kind, elapsed):.2f}'),
            (f'messages_received {topic}', str(self.arrivals.get(kind, 0))))]

    def problems(self, topics, now, timeout_s):
        """Return (level, reason) of every input silent for over ``timeout_s`` [s]."""
        problems = []
        for kind, topic in topics.items():
            last = self.last.get(kind)
            if last is None:
                if now - self.start > timeout_s:
                    problems.append((WARN, f'no message yet on {topic}'))
            elif now - last > timeout_s:
                problems.append((WARN, f'stale input: {topic} silent for {now - last:.1f} s'))
        return problems


class LatencyLog:
    """The refit-to-publish and fit times [s] of the last :data:`LATENCY_WINDOW` refits."""

    def __init__(self):
        """Start with none."""
        self._latency = np.full((LATENCY_WINDOW, 2), np.nan)   # refit-to-publish, fit [s]
        self._count = 0

    def record(self, refit_to_publish_s, fit_s):
        """Record one refit's refit-to-publish and fit times [s]."""
        self._latency[self._count % LATENCY_WINDOW] = (refit_to_publish_s, fit_s)
        self._count += 1

    def summary(self):
        """Return (median, p99) of refit-to-publish and of fit latency [s] (NaN if none)."""
        count = min(self._count, LATENCY_WINDOW)
        if count == 0:
            return (math.nan,) * 4
        total, fit = self._latency[:count, 0], self._latency[:count, 1]
        return (float(np.median(total)), float(np.percentile(total, 99)),
                float(np.median(fit)), float(np.percentile(fit, 99)))


def fault_problems(grid, reported, minimum_rows, last_error, internal_errors):
    """
    Return (level, reason) of new rejections and resets, warm-up and errors.

    Parameters
    ----------
    grid : GridResampler
        The engine's grid (its rejection and reset counters, buffer and step).
    reported : tuple of (dict, dict)
        The rejection and reset counts at the previous report; only increases are reported.
    minimum_rows : int
        Rows needed before the first forecast.
    last_error : str or None
        The last refit's error.
    internal_errors : int
        Unexpected errors of the caller's message handling so far.

    Returns
    -------
    list of (int, str)

    """
    problems = []
    for label, counts, before in (('rejected samples', grid.rejected, reported[0]),
                                  ('grid reset', grid.resets, reported[1])):
        new = {k: v - before.get(k, 0) for k, v in counts.items() if v > before.get(k, 0)}
        if new:
            listed = ', '.join(f'{k} {v}' for k, v in new.items())
            problems.append((WARN, f'{label}: {listed}'))
    if grid.dt is None:
        problems.append((WARN, 'warming up: estimating the encounter period'))
    elif grid.ring.count < minimum_rows:
        problems.append((WARN, 'warming up: buffer '
                         f'{100 * grid.ring.count / minimum_rows:.0f} % full'))
    if last_error:
        problems.append((ERROR, last_error))
    if internal_errors:
        problems.append((ERROR, f'{internal_errors} internal errors'))
    return problems


def climatological_leads(model, steps, names, dt):
    """
    Say where the band of an ``auto`` model is the climatological band, per variable.

    Parameters
    ----------
    model : AutoForecaster or StartupForecaster
        The model in use (``'not fitted'`` before its first fit).
    steps : int
        Forecast samples.
    names : sequence of str
        Variable names of the forecast columns.
    dt : float
        Sample step [s].

    Returns
    -------
    str
        ``'none'``, or ``'name from L s'`` per variable whose band is climatological from
        lead ``L`` [s] on (or at some leads only: ``'name at k of steps leads'``).

    """
    try:
        climatological = model.climatological(steps)
    except ValueError:
        return 'not fitted'
    parts = []
    for name, where in zip(names, climatological.T):
        if where.all() or (where.any() and where[np.argmax(where):].all()):
            parts.append(f'{name} from {(np.argmax(where) + 1) * dt:.1f} s')
        elif where.any():
            parts.append(f'{name} at {np.count_nonzero(where)} of {steps} leads')
    return ', '.join(parts) or 'none'


def counter_values(published, latency, grid, encounter_period, failures, skill):
    """
    Return the key-value pairs of the counters, latencies and live skill, in publishing order.

    Parameters
    ----------
    published : int
        Forecasts published.
    latency : tuple of float
        :meth:`LatencyLog.summary` [s].
    grid : GridResampler
        The engine's grid.
    encounter_period : float or None
        T_e in use [s].
    failures : list of (str, str)
        The engine's failure counters, published after the grid's.
    skill : ForecastSkill
        The live skill tracker.

    Returns
    -------
    list of (str, str)

    """
    median, p99, fit_median, fit_p99 = latency
    te_estimate = grid.estimator.period if grid.estimator is not None else None
    values = [
        ('forecasts_published', str(published)),
        ('fit_latency_ms_median', fmt(fit_median * 1e3)),
        ('fit_latency_ms_p99', fmt(fit_p99 * 1e3)),
        ('refit_to_publish_ms_median', fmt(median * 1e3)),
        ('refit_to_publish_ms_p99', fmt(p99 * 1e3)),
        ('buffer_fill', f'{grid.ring.count / grid.ring.capacity:.3f}'),
        ('buffer_rows', f'{grid.ring.count}/{grid.ring.capacity}'),
        ('encounter_period_s', fmt(encounter_period)),
        ('encounter_period_estimate_s', fmt(te_estimate)),
        ('dt_s', fmt(grid.dt)),
        ('grid_rows_total', str(grid.rows_total)),
        ('gaps_bridged', str(grid.gaps_bridged)),
    ]
    values += failures
    values.append(('skill_forecasts_scored', str(skill.completed)))
    values += [(f'rejected_{k}', str(v)) for k, v in grid.rejected.items()]
    values += [(f'reset_{k}', str(v)) for k, v in grid.resets.items()]
    for label, per_wave in (('skill_nrmse', skill.skill),
                            ('baseline_nrmse', skill.baseline_skill),
                            ('coverage', skill.coverage)):
        values += [(f'{label}_now_{i + 1}', fmt(x)) for i, x in enumerate(per_wave)]
    return values
