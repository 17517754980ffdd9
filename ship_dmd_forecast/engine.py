# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
The ROS-free online forecaster behind the ``forecaster`` node.

:class:`ForecastEngine` turns input messages' field vectors into grid samples
(:mod:`ship_dmd_forecast.grid`), refits ADMD every ``refit_every`` waves and tracks the live
skill; the node only converts messages and publishes its results.
"""
import math
import time

import numpy as np
from ship_dmd_forecast.admd import ADMD
from ship_dmd_forecast.augmentation import history_length
from ship_dmd_forecast.grid import EncounterPeriodEstimator, ForecastSkill, GridResampler

#: Nanoseconds per second (stamps are integer nanoseconds).
NS = 1_000_000_000

#: Parameters whose change restarts the grid (and the warm-up).
GRID_PARAMETERS = ('variables', 'samples_per_wave', 'encounter_period', 'te_variable',
                   'te_smoothing', 'max_gap_s')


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


class ForecastEngine:
    """
    ROS-free online forecaster: grid resampler, refit schedule, ADMD, live skill.

    Parameters
    ----------
    config : dict
        Values of the node parameters (:data:`ship_dmd_forecast.ros.forecaster_node.PARAMETERS`;
        only the numerical ones are read).

    """

    def __init__(self, config):
        """Build the grid, the model and the skill tracker from ``config``."""
        self.config = dict(config)
        self.fit_failures = 0
        self.nonfinite_forecasts = 0
        self.last_error = None
        self.published = 0
        self._build_grid()
        self._build_model()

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

    def _build_grid(self, counters=None):
        c = self.config
        estimator = EncounterPeriodEstimator(smoothing=c['te_smoothing'])
        period = c['encounter_period'] if c['encounter_period'] > 0 else None
        dt = period / c['samples_per_wave'] if period else None
        gap = c['max_gap_s'] if c['max_gap_s'] > 0 else None
        # with an estimated T_e the gap limit follows dt; start from a generous bound
        self.grid = GridResampler(c['variables'], dt, capacity=self.window_length,
                                  max_gap_s=gap or 4.0 * (dt or 1.0),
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
        Apply changed parameters; restart the grid only when it must.

        Parameters
        ----------
        changes : dict
            Parameter name to new value.

        Returns
        -------
        bool
            True if the grid was restarted (warm-up again).

        """
        changes = {k: v for k, v in changes.items() if self.config.get(k) != v}
        self.config.update(changes)
        restart = any(name in changes for name in GRID_PARAMETERS)
        if restart:
            self._build_grid(counters=(self.grid.rejected, self.grid.resets))
        if restart or any(name in changes for name in
                          ('niw', 'nde', 'nts', 'now', 'stabilize', 'refit_every',
                           'skill_window', 'samples_per_wave')):
            self._build_model()
        return restart

    # -- data ------------------------------------------------------------------------------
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
        if self.config['max_gap_s'] <= 0.0:
            self.grid.max_gap_ns = int(round(4.0 * dt * NS))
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
