# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
The ROS-free online forecaster behind the ``forecaster`` node.

:class:`ForecastEngine` turns input messages' field vectors into grid samples
(:mod:`ship_dmd_forecast.grid`), refits ADMD every ``refit_every`` waves, tracks the live
skill (:mod:`ship_dmd_forecast.skill`) and owns its health: :meth:`ForecastEngine.status`
returns a :class:`HealthReport` (level, reasons, counters, latencies, live skill, buffer
fill). The node only converts messages, publishes results and turns the report into a
``DiagnosticArray``. The configuration is the contract of :mod:`ship_dmd_forecast.config`.
"""
from dataclasses import dataclass
import math
import time

import numpy as np
from ship_dmd_forecast.admd import ADMD
from ship_dmd_forecast.augmentation import history_length
from ship_dmd_forecast.config import complete, max_gap_s, restarts, validate
from ship_dmd_forecast.encounter import EncounterPeriodEstimator
from ship_dmd_forecast.grid import GridResampler
from ship_dmd_forecast.messages import NS
from ship_dmd_forecast.skill import ForecastSkill

#: Health levels of :class:`HealthReport` (the values of diagnostic_msgs/DiagnosticStatus).
OK, WARN, ERROR = 0, 1, 2
#: Refits kept for the latency percentiles.
LATENCY_WINDOW = 1024


class ForecastResult:
    """
    One refit: the forecast and what the node publishes about it.

    Attributes
    ----------
    stamp_ns : int
        Stamp of the last observed grid sample [ns].
    first_stamp_ns : int
        Stamp of the oldest sample of the fitted window [ns].
    dt : float
        Grid step [s].
    values : ndarray, shape (steps, n)
        Forecast, SI units.
    fit_s : float
        Wall time of fit + forecast [s].

    """

    __slots__ = ('stamp_ns', 'first_stamp_ns', 'dt', 'values', 'fit_s')

    def __init__(self, stamp_ns, first_stamp_ns, dt, values, fit_s):
        """Hold one refit's results."""
        self.stamp_ns = stamp_ns
        self.first_stamp_ns = first_stamp_ns
        self.dt = dt
        self.values = values
        self.fit_s = fit_s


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
        Key-value pairs in publishing order: input rates [Hz], forecasts published, fit and
        refit-to-publish latency [ms] (median, p99), buffer fill and rows, T_e in use and
        estimated [s], grid step [s], failure, rejection and reset counters, live skill
        ``skill_nrmse_now_k``.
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


def _fmt(value, digits=4):
    if value is None or not math.isfinite(value):
        return 'n/a'
    return f'{value:.{digits}g}'


class _Inputs:
    """Arrival counts and times of each input kind (monotonic clock)."""

    def __init__(self):
        """Start with no arrivals."""
        self.arrivals = {}
        self.counted = {}
        self.last = {}

    def arrive(self, kind, now):
        self.arrivals[kind] = self.arrivals.get(kind, 0) + 1
        self.last[kind] = now

    def rate(self, kind, elapsed):
        """Return the arrival rate [Hz] since the previous call for ``kind``."""
        count = self.arrivals.get(kind, 0)
        rate = (count - self.counted.get(kind, 0)) / elapsed
        self.counted[kind] = count
        return rate


class ForecastEngine:
    """
    ROS-free online forecaster: grid resampler, refit schedule, ADMD, live skill, health.

    Parameters
    ----------
    config : dict, optional
        Parameter values of the contract (:data:`ship_dmd_forecast.config.PARAMETERS`);
        missing ones take their defaults.

    Raises
    ------
    ValueError
        If a name is not a parameter or a value is invalid.

    """

    def __init__(self, config=None):
        """Validate ``config``, build the grid, the model and the skill tracker."""
        self.config = complete(config)
        self.fit_failures = 0
        self.nonfinite_forecasts = 0
        self.internal_errors = 0
        self.last_error = None
        self.published = 0
        self._inputs = _Inputs()
        self._latency = np.full((LATENCY_WINDOW, 2), np.nan)   # refit-to-publish, fit [s]
        self._latency_count = 0
        self._start = time.monotonic()
        self._last_status = self._start
        self._build_grid()
        self._build_model()
        self._reported = (dict(self.grid.rejected), dict(self.grid.resets))

    # -- configuration -------------------------------------------------------------------
    @property
    def window_length(self):
        """DMD window T = samples_per_wave * niw + history (rows)."""
        c = self.config
        return c['samples_per_wave'] * c['niw'] + history_length(c['nde'], c['nts'])

    @property
    def steps(self):
        """Forecast length = now * samples_per_wave (rows)."""
        return self.config['now'] * self.config['samples_per_wave']

    @property
    def encounter_period(self):
        """Encounter period in use [s], or None while it is being estimated."""
        if self.grid.dt is None:
            return None
        return self.grid.dt * self.config['samples_per_wave']

    @property
    def names(self):
        """Variable names of the forecast columns, in order."""
        return self.grid.names

    @property
    def kinds(self):
        """Input kinds the engine needs: those of the variables, then ``te_variable``'s."""
        kinds = list(self.grid.kinds)
        te_kind = self.grid.te_kind
        if te_kind is not None and te_kind not in kinds:
            kinds.append(te_kind)
        return tuple(kinds)

    def _build_grid(self, counters=None):
        c = self.config
        estimator = EncounterPeriodEstimator(smoothing=c['te_smoothing'])
        period = c['encounter_period'] if c['encounter_period'] > 0 else None
        dt = period / c['samples_per_wave'] if period else None
        # with an estimated T_e the gap limit follows dt; start from a generous bound
        self.grid = GridResampler(c['variables'], dt, capacity=self.window_length,
                                  max_gap_s=max_gap_s(c, dt or 1.0),
                                  te_variable=c['te_variable'], estimator=estimator)
        if counters is not None:
            self.grid.rejected.update(counters[0])
            self.grid.resets.update(counters[1])
        self._te_used = period
        self._last_fit_row = None
        self._last_fit_segment = None

    def _build_model(self):
        c = self.config
        self.model = ADMD(nde=c['nde'], nts=c['nts'], stabilize=c['stabilize'])
        waves_pending = int(math.ceil(c['now'] / c['refit_every'])) + 1
        self.skill = ForecastSkill(self.steps, self.grid.n, c['samples_per_wave'],
                                   max_pending=waves_pending, window=c['skill_window'])
        self.grid.set_capacity(self.window_length)

    def warm_up(self):
        """
        Fit and forecast once on synthetic data, so the first real refit is not slow.

        The first fit of a process loads the linear-algebra code paths (hundreds of ms);
        without this the first forecast would be late and input queues could overflow.
        """
        rng = np.random.default_rng(0)
        model = ADMD(nde=self.config['nde'], nts=self.config['nts'],
                     stabilize=self.config['stabilize'])
        model.fit(rng.standard_normal((self.window_length, self.grid.n)), 1.0)
        model.forecast(self.steps)
        model.modes()

    def reconfigure(self, changes):
        """
        Apply changed parameters; rebuild only what they need.

        Parameters
        ----------
        changes : dict
            Parameter name to new value.

        Returns
        -------
        set of str
            What was rebuilt, a subset of ``{'grid', 'model', 'inputs'}``
            (:func:`ship_dmd_forecast.config.restarts`); ``'grid'`` means the buffer was
            emptied and the forecaster warms up again.

        Raises
        ------
        ValueError
            If a value is invalid; nothing is changed then.

        """
        changes = {k: (list(v) if k == 'variables' else v) for k, v in changes.items()
                   if self.config.get(k) != v}
        reason = validate({**self.config, **changes})
        if reason:
            raise ValueError(f'invalid parameter: {reason}')
        self.config.update(changes)
        rebuilt = restarts(changes)
        if 'grid' in rebuilt:
            self._build_grid(counters=(self.grid.rejected, self.grid.resets))
        if 'model' in rebuilt:
            self._build_model()
        return rebuilt

    # -- data ------------------------------------------------------------------------------
    def reject_malformed(self, kind):
        """Count a message of ``kind`` that could not be turned into fields."""
        self._inputs.arrive(kind, time.monotonic())
        self.grid.rejected['malformed'] += 1

    def push(self, kind, stamp, fields, on_forecast=None, on_modes=None):
        """
        Offer one message; refit and report when a wave completes the window.

        Parameters
        ----------
        kind : str
            Input kind.
        stamp : int
            Header stamp [ns].
        fields : sequence of float
            Flat field vector of the message.
        on_forecast : callable, optional
            ``on_forecast(result)`` with a :class:`ForecastResult`, right after each refit.
        on_modes : callable, optional
            ``on_modes(table)`` with the ``(k, 3)`` modal table of that refit, after
            ``on_forecast`` returned (the modal table is not on the latency path).

        Returns
        -------
        str or None
            Rejection reason of the message, ``None`` if it was accepted.

        """
        self._inputs.arrive(kind, time.monotonic())
        grid = self.grid
        reason = grid.push(kind, stamp, fields)
        if self.config['encounter_period'] <= 0.0:
            self._follow_estimate()
        period = self.config['refit_every'] * self.config['samples_per_wave']
        while grid.step():
            index = grid.rows - 1
            self.skill.observe(index, grid.ring.last()[1], grid.segment)
            if not grid.ring.full:
                continue
            if (self._last_fit_segment == grid.segment
                    and index - self._last_fit_row < period):
                continue
            self._last_fit_segment = grid.segment
            self._last_fit_row = index
            result = self._refit()
            if result is None:
                continue
            if on_forecast is not None:
                on_forecast(result)
            if on_modes is not None:
                table = self.modes()
                if table is not None:
                    on_modes(table)
        return reason

    @property
    def resets(self):
        """Total grid resets so far (all reasons)."""
        return sum(self.grid.resets.values())

    def reset_summary(self):
        """Return the grid resets so far in words, e.g. ``'gap 2, time_jump 1'``."""
        return ', '.join(f'{k} {v}' for k, v in self.grid.resets.items() if v)

    def modes(self):
        """Return the finite rows of the last fit's modal table ``(k, 3)``, or None."""
        try:
            table = np.asarray(self.model.modes().as_array(), dtype=float)
        except (ValueError, np.linalg.LinAlgError) as error:
            self.last_error = f'modal table failed: {error}'
            return None
        return table[np.all(np.isfinite(table), axis=1)]

    def _follow_estimate(self):
        estimate = self.grid.estimator.period
        if estimate is None:
            return
        used = self._te_used
        if used is not None and abs(estimate - used) <= self.config['te_tolerance'] * used:
            return
        self._te_used = estimate
        dt = estimate / self.config['samples_per_wave']
        self.grid.max_gap_ns = int(round(max_gap_s(self.config, dt) * NS))
        self.grid.set_dt(dt)

    def _refit(self):
        stamps, window = self.grid.ring.window()
        start = time.perf_counter()
        try:
            self.model.fit(window, self.grid.dt)
            values = self.model.forecast(self.steps)
        except (ValueError, np.linalg.LinAlgError) as error:
            self.fit_failures += 1
            self.last_error = f'fit failed: {error}'
            return None
        fit_s = time.perf_counter() - start
        if not np.all(np.isfinite(values)):
            self.nonfinite_forecasts += 1
            self.last_error = 'forecast not finite (not published)'
            return None
        self.last_error = None
        self.skill.add(self.grid.rows, values, self.grid.segment)
        self.published += 1
        return ForecastResult(int(stamps[-1]), int(stamps[0]), self.grid.dt,
                              np.ascontiguousarray(values, dtype=float), fit_s)

    # -- health ----------------------------------------------------------------------------
    def record_latency(self, refit_to_publish_s, fit_s):
        """Record one refit's refit-to-publish and fit times [s] (measured by the caller)."""
        self._latency[self._latency_count % LATENCY_WINDOW] = (refit_to_publish_s, fit_s)
        self._latency_count += 1

    def internal_error(self):
        """Count an unexpected error of the caller's message handling."""
        self.internal_errors += 1

    def latency_summary(self):
        """Return (median, p99) of refit-to-publish and of fit latency [s] (NaN if none)."""
        count = min(self._latency_count, LATENCY_WINDOW)
        if count == 0:
            return (math.nan,) * 4
        total, fit = self._latency[:count, 0], self._latency[:count, 1]
        return (float(np.median(total)), float(np.percentile(total, 99)),
                float(np.median(fit)), float(np.percentile(fit, 99)))

    def status(self, topics=None, now=None):
        """
        Return the health report; counts and rates are those since the previous call.

        Parameters
        ----------
        topics : dict, optional
            ``kind -> topic name`` of the inputs to report (rates, staleness); default every
            kind of :attr:`kinds`, labelled by kind.
        now : float, optional
            Monotonic time [s] (default :func:`time.monotonic`).

        Returns
        -------
        HealthReport

        """
        now = time.monotonic() if now is None else now
        topics = topics or {kind: kind for kind in self.kinds}
        elapsed = max(now - self._last_status, 1e-9)
        self._last_status = now
        config, grid = self.config, self.grid
        level, reasons, values = OK, [], []

        def flag(at_least, reason):
            nonlocal level
            level = max(level, at_least)
            reasons.append(reason)

        for kind, topic in topics.items():
            values.append((f'input_rate_hz {topic}', f'{self._inputs.rate(kind, elapsed):.2f}'))
            last = self._inputs.last.get(kind)
            if last is None:
                if now - self._start > config['stale_timeout_s']:
                    flag(WARN, f'no message yet on {topic}')
            elif now - last > config['stale_timeout_s']:
                flag(WARN, f'stale input: {topic} silent for {now - last:.1f} s')
        rejected_before, resets_before = self._reported
        new_rejections = {k: v - rejected_before.get(k, 0) for k, v in grid.rejected.items()
                          if v - rejected_before.get(k, 0) > 0}
        new_resets = {k: v - resets_before.get(k, 0) for k, v in grid.resets.items()
                      if v - resets_before.get(k, 0) > 0}
        self._reported = (dict(grid.rejected), dict(grid.resets))
        if new_rejections:
            flag(WARN, 'rejected samples: ' + ', '.join(
                f'{k} {v}' for k, v in new_rejections.items()))
        if new_resets:
            flag(WARN, 'grid reset: ' + ', '.join(f'{k} {v}' for k, v in new_resets.items()))
        fill = grid.ring.count / grid.ring.capacity
        if grid.dt is None:
            flag(WARN, 'warming up: estimating the encounter period')
        elif fill < 1.0:
            flag(WARN, f'warming up: buffer {100 * fill:.0f} % full')
        if self.last_error:
            flag(ERROR, self.last_error)
        if self.internal_errors:
            flag(ERROR, f'{self.internal_errors} internal errors')
        if not reasons:
            reasons.append('forecasting')
        median, p99, fit_median, fit_p99 = self.latency_summary()
        te_estimate = grid.estimator.period if grid.estimator is not None else None
        skill = self.skill.skill
        values += [
            ('forecasts_published', str(self.published)),
            ('fit_latency_ms_median', _fmt(fit_median * 1e3)),
            ('fit_latency_ms_p99', _fmt(fit_p99 * 1e3)),
            ('refit_to_publish_ms_median', _fmt(median * 1e3)),
            ('refit_to_publish_ms_p99', _fmt(p99 * 1e3)),
            ('buffer_fill', f'{fill:.3f}'),
            ('buffer_rows', f'{grid.ring.count}/{grid.ring.capacity}'),
            ('encounter_period_s', _fmt(self.encounter_period)),
            ('encounter_period_estimate_s', _fmt(te_estimate)),
            ('dt_s', _fmt(grid.dt)),
            ('grid_rows_total', str(grid.rows_total)),
            ('fit_failures', str(self.fit_failures)),
            ('nonfinite_forecasts', str(self.nonfinite_forecasts)),
            ('internal_errors', str(self.internal_errors)),
            ('skill_forecasts_scored', str(self.skill.completed)),
        ]
        values += [(f'rejected_{k}', str(v)) for k, v in grid.rejected.items()]
        values += [(f'reset_{k}', str(v)) for k, v in grid.resets.items()]
        values += [(f'skill_nrmse_now_{i + 1}', _fmt(s)) for i, s in enumerate(skill)]
        return HealthReport(level=level, reasons=reasons, values=values, buffer_fill=fill,
                            skill=skill)
