# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
The ROS-free online forecaster behind the ``forecaster`` node.

:class:`ForecastEngine` turns input messages' field vectors into grid samples
(:mod:`ship_dmd_forecast.grid`), refits the model every ``refit_every`` waves, tracks the
live skill (:mod:`ship_dmd_forecast.skill`) and owns its health: :meth:`ForecastEngine.status`
returns a :class:`~ship_dmd_forecast.health.HealthReport` (level, reasons, counters,
latencies, live skill, buffer fill; :mod:`ship_dmd_forecast.health`). The node only converts
messages, publishes results and turns the report into a ``DiagnosticArray``. The
configuration is the contract of :mod:`ship_dmd_forecast.config`.

Usage::

    engine = ForecastEngine({'variables': ['roll', 'pitch'], 'encounter_period': 8.0})
    reason = engine.push('odometry', stamp_ns, fields, on_forecast=publish)  # per message
    report = engine.status()                                                 # per second

Key decisions (the story and the measurements: docs/decisions/engine.md):

- ``method: auto``: every refit is a refit (:meth:`AutoForecaster.refit`); the full
  backtest (selection, interval calibration, the modal table when ``modes_cpu_share``
  allows) is a *selection job* on a copy of the window, started after a refit was
  published and adopted by the next refit, so the refit-to-publish latency is a refit's
  (a full backtest of KCS costs about ten refits, its modal table about a hundred).
- The first forecast of a grid segment waits for its first selection job, one wave.
- Between refits ``auto`` issues the forecast again every ``reissue_rows`` rows; live
  (``background=True``) a re-issue is skipped, and counted, until the last one took at
  most ``reissue_cpu_share`` of the (wall) time since it began, so a node behind its input
  catches up rather than losing messages.
- ``background=False`` (the default) runs the jobs at once in the caller, after the
  refit's callbacks, so offline use and the tests see the node's schedule and the same
  numbers, deterministically; ``background=True`` (the node) runs them in the
  :class:`~ship_dmd_forecast.selection_worker.SelectionWorker` that ``selection_worker``
  names, a niced process by default (docs/decisions/selection-worker.md).
- A job lost with its worker counts as a fit failure and a new worker takes the next one
  (``selection_workers_started`` in the diagnostics).
- The cyclic garbage collector is off from the start of a refit to the return of its
  ``on_forecast`` callback: a full collection of a ROS process (30-70 ms) would otherwise
  land inside a refit's latency.
"""
from concurrent.futures import BrokenExecutor, wait
import gc
import math
import time

import numpy as np
from ship_dmd_forecast.admd import ADMD
from ship_dmd_forecast.augmentation import history_length
from ship_dmd_forecast.auto import AutoForecaster
from ship_dmd_forecast.auto_paper import PaperSetup
from ship_dmd_forecast.auto_startup import StartupForecaster
from ship_dmd_forecast.config import complete, max_gap_s, restarts, validate
from ship_dmd_forecast.encounter import EncounterPeriodEstimator
from ship_dmd_forecast.grid import GridResampler
from ship_dmd_forecast.health import (climatological_leads, counter_values, ERROR,
                                      fault_problems, fmt, HealthReport, InputLog, LatencyLog,
                                      OK, WARN)
from ship_dmd_forecast.messages import NS
from ship_dmd_forecast.quiescence import report as quiescence_report
from ship_dmd_forecast.selection_worker import (finite_modes, PARENT_CHECK_S,
                                                SelectionWorker)
from ship_dmd_forecast.skill import ForecastSkill

__all__ = ['ERROR', 'ForecastEngine', 'ForecastResult', 'HealthReport', 'OK', 'PARENT_CHECK_S',
           'WARN']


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
    lower, upper : ndarray, shape (steps, n), or None
        Prediction interval at ``interval_level`` (``auto`` only; None when the backtests
        are too few for the level).
    reissued : bool
        True for a forecast issued again between refits (``reissue_rows``), with the last
        refit's models.

    """

    __slots__ = ('stamp_ns', 'first_stamp_ns', 'dt', 'values', 'fit_s', 'lower', 'upper',
                 'reissued')

    def __init__(self, stamp_ns, first_stamp_ns, dt, values, fit_s, lower=None, upper=None,
                 reissued=False):
        """Hold one refit's results."""
        self.stamp_ns = stamp_ns
        self.first_stamp_ns = first_stamp_ns
        self.dt = dt
        self.values = values
        self.fit_s = fit_s
        self.lower = lower
        self.upper = upper
        self.reissued = reissued


class ForecastEngine:
    """
    ROS-free online forecaster: grid resampler, refit schedule, ADMD, live skill, health.

    Parameters
    ----------
    config : dict, optional
        Parameter values of the contract (:data:`ship_dmd_forecast.config.PARAMETERS`);
        missing ones take their defaults.
    background : bool, optional
        Run ``method: auto`` selection jobs in the worker that ``selection_worker`` names
        (default False: in the caller, right after the refit that started them; see the
        module notes). Call :meth:`close` when done with a background engine.

    Raises
    ------
    ValueError
        If a name is not a parameter or a value is invalid.

    """

    def __init__(self, config=None, background=False):
        """Validate ``config``, build the grid, the model and the skill tracker."""
        self.config = complete(config)
        self._worker = self.config['selection_worker'] if background else None
        self._jobs = None                 # started by the first ``auto`` model
        self.fit_failures = 0
        self.modes_failures = 0
        self._selection_error = None
        self.nonfinite_forecasts = 0
        self.internal_errors = 0
        self.last_error = None
        self.published = 0
        self.reissued = 0                 # forecasts issued again between refits
        self.reissues_skipped = 0         # re-issues skipped by reissue_cpu_share
        self._paced = background          # live input: re-issues give way to keep up
        self._reissue_free_at = -math.inf  # monotonic time [s] the next re-issue may start
        self._start = time.monotonic()
        self._inputs = InputLog(self._start)
        self._latency = LatencyLog()
        self._last_status = self._start
        self._generation = 0              # grid and model builds: a job of an older one is void
        self._build_grid()
        self._build_model()
        self._reported = (dict(self.grid.rejected), dict(self.grid.resets))

    # -- configuration -------------------------------------------------------------------
    @property
    def window_length(self):
        """
        Rows held and fitted on (at most).

        ``paper``: the DMD window ``samples_per_wave * niw + history``; ``auto``: the history,
        ``samples_per_wave * history_waves`` plus the samples its longest lag needs.
        """
        return self._sizes()[0]

    @property
    def minimum_rows(self):
        """
        Rows needed before the first forecast.

        ``paper``: the whole window. ``auto``: the smaller of its start-up forecast's (the
        paper's window, :mod:`ship_dmd_forecast.auto_startup`), issued until the history's
        first selection is in, and its own (8 waves and the lags); it then fits on all the
        rows held, up to :attr:`window_length`, so a long history does not delay the first
        forecast (64 waves of 5415M are 17 minutes).
        """
        return self._sizes()[1]

    def _sizes(self):
        c = self.config
        if c['method'] == 'auto':
            sizing = self._make_model()     # cheap: candidates and lags only
            window = max(c['samples_per_wave'] * c['history_waves'] + sizing.history,
                         sizing.minimum_samples)
            return window, min(sizing.minimum_samples, self._make_startup().minimum_samples)
        window = c['samples_per_wave'] * c['niw'] + history_length(c['nde'], c['nts'])
        return window, window

    @property
    def steps(self):
        """Forecast length = now * samples_per_wave (rows)."""
        return self.config['now'] * self.config['samples_per_wave']

    @property
    def refit_period(self):
        """Grid rows between refits = refit_every * samples_per_wave."""
        return self.config['refit_every'] * self.config['samples_per_wave']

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
        # the calm-window record judges earlier issues on the rows of this grid
        self._quiescence_records, self._quiescence_resets = {}, 0
        self.grid = GridResampler(c['variables'], dt, capacity=self.window_length,
                                  max_gap_s=max_gap_s(c, dt or 1.0),
                                  te_variable=c['te_variable'], estimator=estimator,
                                  sampling=c['grid_sampling'])
        if counters is not None:
            self.grid.rejected.update(counters[0])
            self.grid.resets.update(counters[1])
        self._te_used = period
        self._generation += 1
        self._last_fit_row = None
        self._last_fit_segment = None
        self._last_issue_row = None

    def _make_model(self):
        c = self.config
        if c['method'] == 'auto':
            return AutoForecaster(samples_per_wave=c['samples_per_wave'], now=c['now'],
                                  level=c['interval_level'],
                                  paper=PaperSetup(c['niw'], c['nde'], c['nts'], c['stabilize']))
        return ADMD(nde=c['nde'], nts=c['nts'], stabilize=c['stabilize'])

    def _make_startup(self):
        c = self.config
        return StartupForecaster(samples_per_wave=c['samples_per_wave'], now=c['now'],
                                 level=c['interval_level'],
                                 paper=PaperSetup(c['niw'], c['nde'], c['nts'], c['stabilize']))

    def _build_model(self):
        c = self.config
        if c['method'] == 'auto' and self._jobs is None:
            self._jobs = SelectionWorker(self._worker, c['blas_threads'])
        self.model = self._make_model()
        # auto: the forecast until the segment's first selection is in; the model in use
        self._startup = self._make_startup() if c['method'] == 'auto' else None
        self._in_use = self.model
        self._generation += 1
        self._selected_on = None          # grid segment of the model's full (backtested) fit
        self._refits_since_selection = 0
        self._job = None                  # auto: the pending selection job
        self._due = None                  # auto: (segment, window) a new job should start on
        self._modes_table = None          # auto: the last modal table computed
        self._history_rows = 0            # grid rows the last published forecast rests on
        self._modes_fitted_at = None      # its model's fit time (monotonic) [s]
        self._modes_cost = 0.0            # CPU time it took [s]
        waves_pending = int(math.ceil(c['now'] / c['refit_every'])) + 1
        self.skill = ForecastSkill(self.steps, self.grid.n, c['samples_per_wave'],
                                   max_pending=waves_pending, window=c['skill_window'])
        self.grid.set_capacity(self.window_length)
        self._minimum_rows = self.minimum_rows

    def warm_up(self):
        """
        Fit and forecast once on synthetic data, so the first real refit is not slow.

        The first fit of a process loads the linear-algebra code paths (hundreds of ms);
        without this the first forecast would be late and input queues could overflow.
        """
        rng = np.random.default_rng(0)
        model = self._make_model()
        model.fit(rng.standard_normal((self.window_length, self.grid.n)), 1.0)
        model.forecast(self.steps)
        if self.config['method'] == 'auto':
            model.interval(self.steps)
            startup = self._make_startup().fit(rng.standard_normal((self.window_length,
                                                                    self.grid.n)), 1.0)
            startup.interval(self.steps)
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

    def push(self, kind, stamp, fields, on_forecast=None, on_modes=None, received=None):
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
        received : float, optional
            Arrival time of the message [s, ``time.monotonic``] for the input rates and the
            stale check; default now (a caller that queues messages passes their arrival).

        Returns
        -------
        str or None
            Rejection reason of the message, ``None`` if it was accepted.

        """
        self._inputs.arrive(kind, time.monotonic() if received is None else received)
        grid = self.grid
        reason = grid.push(kind, stamp, fields)
        if self.config['encounter_period'] <= 0.0:
            self._follow_estimate()
        period = self.refit_period
        while grid.step():
            index = grid.rows - 1
            self.skill.observe(index, grid.ring.last()[1], grid.segment)
            if grid.ring.count < self._minimum_rows:
                continue
            if (self._last_fit_segment == grid.segment
                    and index - self._last_fit_row < period):
                if self._reissuing() and index - self._last_issue_row \
                        >= self.config['reissue_rows']:
                    self._last_issue_row = index
                    began = time.monotonic()
                    if self._paced and began < self._reissue_free_at:
                        self.reissues_skipped += 1
                        continue
                    result = self._reissue()
                    if result is not None and on_forecast is not None:
                        on_forecast(result)
                    # the next one waits until this one took reissue_cpu_share of the time
                    # since it began (wall time: on a busy host the node's share shrinks)
                    self._reissue_free_at = began + (time.monotonic() - began) \
                        / self.config['reissue_cpu_share']
                continue
            self._last_fit_segment = grid.segment
            self._last_fit_row = self._last_issue_row = index
            collecting = gc.isenabled()
            gc.disable()            # a full collection is deferred past the publication
            try:
                result = self._refit()
                if result is not None and on_forecast is not None:
                    on_forecast(result)
            finally:
                if collecting:
                    gc.enable()
            if result is not None:
                if on_modes is not None:
                    table = self.modes()
                    if table is not None:
                        on_modes(table)
            self._start_selection()
        return reason

    def refit_bound_ns(self):
        """
        Return a stamp [ns] below which no message can bring on the next refit, or None.

        A grid row is made once every input has a message past the end of its step, so a
        message stamped more than one grid step before the stamp of the row that completes
        the next refit cannot complete it: a caller may queue such messages and push them
        later, in their order, with the same results. ``None`` when no bound is known: the
        grid has not started, or the encounter period (hence the step) is tracked online.
        """
        grid = self.grid
        start = grid.next_stamp()
        if start is None or self.config['encounter_period'] <= 0.0:
            return None
        ahead = max(0, self._minimum_rows - grid.ring.count - 1)
        if self._last_fit_segment == grid.segment:
            upcoming = self._last_fit_row + self.refit_period
            if self._reissuing():
                upcoming = min(upcoming, self._last_issue_row + self.config['reissue_rows'])
            ahead = max(ahead, upcoming - grid.rows)
        return start + int((ahead - 1) * grid.dt * NS)

    def wait_for_selection(self, timeout_s=None):
        """
        Block until the pending selection job, if any, is done (offline replays, tests).

        Parameters
        ----------
        timeout_s : float, optional
            Longest wait [s]; None waits as long as the job runs.

        Returns
        -------
        bool
            True if no job is pending or it is done; False after ``timeout_s``.

        """
        job = self._job
        if job is None:
            return True
        done, _ = wait([job.future], timeout=timeout_s)
        return bool(done)

    def close(self):
        """Stop the selection worker (a running job finishes; pending work is dropped)."""
        if self._jobs is not None:
            self._jobs.close()

    @property
    def resets(self):
        """Total grid resets so far (all reasons)."""
        return sum(self.grid.resets.values())

    def reset_summary(self):
        """Return the grid resets so far in words, e.g. ``'gap 2, time_jump 1'``."""
        return ', '.join(f'{k} {v}' for k, v in self.grid.resets.items() if v)

    def modes(self):
        """
        Return the finite rows of the modal table ``(k, 3)`` of the model in use, or None.

        ``paper``: the last fit's. ``auto``: the table computed by the last selection job
        that computed one, kept through the refits in between: the eigen-analysis of a
        long-memory VAR's companion matrix (``n (max lag + 1)`` square, 539 for KCS) costs
        about half a second, a hundred refits, so a job computes it only when its last cost
        is at most ``modes_cpu_share`` of the time since (its age is in the diagnostics).
        """
        if self.config['method'] == 'auto' and self._in_use is not self._startup:
            return self._modes_table
        table, error = finite_modes(self._in_use)
        if error is not None:
            self.modes_failures += 1
            self.last_error = error
        return table

    def quiescence(self):
        """
        Return the calm-window status of the last refit: ``(level, message, key_values)``.

        :func:`ship_dmd_forecast.quiescence.report` on the window just fitted (the scenario
        paths of ``auto``'s model in use, its start-up one's at first; ``paper`` has none
        and reports ``unavailable``), its probabilities
        recalibrated online against the outcomes of the earlier issues on this grid (a grid
        reset or rebuild starts that record afresh: its rows are no longer contiguous). Call
        it right after a forecast, as the node does.
        """
        stamps, window = self.grid.ring.window()
        if self.resets != self._quiescence_resets:
            self._quiescence_records, self._quiescence_resets = {}, self.resets
        model = self._in_use if self.config['method'] == 'auto' else None
        return quiescence_report(model, window, self.names, self.grid.dt, self.steps,
                                 self.config, self.encounter_period, seed=self.grid.rows,
                                 records=self._quiescence_records,
                                 stamp=float(stamps[-1]) / NS if len(stamps) else None)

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

    def _adopt_selection(self):
        """Take over a finished selection job of the current grid segment."""
        job = self._job
        if job is None or not job.future.done():
            return
        self._job = None
        try:
            model, table, cost, error = job.future.result()
        except (ValueError, np.linalg.LinAlgError) as failure:
            self.fit_failures += 1
            self.last_error = f'full backtest failed: {failure}'
            return
        except BrokenExecutor as failure:
            self._restart_worker(failure)
            return
        if job.segment != self.grid.segment or job.generation != self._generation:
            return                          # a grid reset or a new model since it started
        self.model, self._selected_on, self._refits_since_selection = model, job.segment, 0
        if table is not None:
            self._modes_table, self._modes_fitted_at, self._modes_cost = table, job.start, cost
        elif error is not None:
            self.modes_failures += 1
            self._selection_error = error

    def _start_selection(self):
        """Start the selection job a refit found due (after that refit's callbacks)."""
        if self._due is None:
            return
        segment, window = self._due
        self._due = None
        last = self._modes_fitted_at
        with_modes = (last is None or self._modes_cost
                      <= self.config['modes_cpu_share'] * (time.monotonic() - last))
        try:
            self._job = self._jobs.submit(self._make_model(), window, self.grid.dt, with_modes,
                                          segment, self._generation)
        except BrokenExecutor as failure:     # died between jobs: the next refit retries
            self._restart_worker(failure)

    def _restart_worker(self, failure):
        """Count a selection job lost with its worker and start a new worker."""
        self.fit_failures += 1
        self.last_error = self._selection_error = (f'selection worker died ({failure}); '
                                                   'started a new one')
        self._jobs.restart()

    @property
    def workers_started(self):
        """Return the selection worker processes started so far (0 without one)."""
        return 0 if self._jobs is None else self._jobs.processes_started

    def _refit(self):
        stamps, window = self.grid.ring.window()
        start = time.perf_counter()
        lower = upper = None
        auto = self.config['method'] == 'auto'
        if auto:
            self._adopt_selection()             # first: it may replace self.model
        model = self.model
        if auto:
            selected = self._selected_on == self.grid.segment
            if self._job is None and window.shape[0] >= self.model.minimum_samples and (
                    not selected or self._refits_since_selection
                    >= self.config['reselect_every'] - 1):
                self._due = (self.grid.segment, window.copy())
            if not selected:                # too short, or its first selection is running
                if window.shape[0] < self._startup.minimum_samples:
                    return None
                model = self._startup
        try:
            if model is self._startup:
                model.fit(window, self.grid.dt)
            elif auto:
                model.refit(window, self.grid.dt)
                self._refits_since_selection += 1
            else:
                model.fit(window, self.grid.dt)
            values = model.forecast(self.steps)
            if auto:
                lower, upper = model.interval(self.steps)
        except (ValueError, np.linalg.LinAlgError) as error:
            self.fit_failures += 1
            self.last_error = f'fit failed: {error}'
            return None
        result = self._result(stamps, values, lower, upper, start)
        if result is None:
            return None
        self.last_error, self._selection_error = self._selection_error, None
        self._history_rows, self._in_use = window.shape[0], model
        training = window[-self.config['samples_per_wave'] * self.config['niw']:] \
            if self.config['method'] == 'paper' else window
        self.skill.add(self.grid.rows, values, self.grid.segment, baseline=training.mean(axis=0),
                       lower=result.lower, upper=result.upper)
        self.published += 1
        return result

    def _reissuing(self):
        """Return whether forecasts are issued again between refits now."""
        return (self.config['reissue_rows'] > 0 and self.config['method'] == 'auto'
                and self._selected_on == self.grid.segment and self._last_issue_row is not None)

    def _reissue(self):
        """Issue the forecast again from the newest row with the last refit's models."""
        stamps, window = self.grid.ring.window()
        start = time.perf_counter()
        try:
            self.model.reissue(window, self.grid.dt)
            values = self.model.forecast(self.steps)
            lower, upper = self.model.interval(self.steps)
        except (ValueError, np.linalg.LinAlgError) as error:
            self.fit_failures += 1
            self.last_error = f'reissue failed: {error}'
            return None
        result = self._result(stamps, values, lower, upper, start, reissued=True)
        if result is not None:
            self.reissued += 1
            self._in_use = self.model
        return result

    def _result(self, stamps, values, lower, upper, start, reissued=False):
        """Return the ForecastResult of a finite forecast (None: counted, not published)."""
        fit_s = time.perf_counter() - start
        if not np.all(np.isfinite(values)):
            self.nonfinite_forecasts += 1
            self.last_error = 'forecast not finite (not published)'
            return None
        if lower is not None and not (np.all(np.isfinite(lower))
                                      and np.all(np.isfinite(upper))):
            # too few backtests for the level: the forecast goes out, the band does not
            lower = upper = None
        return ForecastResult(int(stamps[-1]), int(stamps[0]), self.grid.dt,
                              np.ascontiguousarray(values, dtype=float), fit_s,
                              lower=lower, upper=upper, reissued=reissued)

    @property
    def model_in_use(self):
        """Return the model of the last forecast (``auto``: its start-up one until selected)."""
        return self._in_use

    @property
    def choice(self):
        """Return what the model in use chose per horizon wave, in words (``paper``: its setup)."""
        if self.config['method'] == 'auto':
            return '; '.join(self._in_use.choice or ())
        c = self.config
        return f"ADMD(NIW {c['niw']}, NDE {c['nde']}, NTS {c['nts']})"

    # -- health ----------------------------------------------------------------------------
    def record_latency(self, refit_to_publish_s, fit_s):
        """Record one refit's refit-to-publish and fit times [s] (measured by the caller)."""
        self._latency.record(refit_to_publish_s, fit_s)

    def internal_error(self):
        """Count an unexpected error of the caller's message handling."""
        self.internal_errors += 1

    def latency_summary(self):
        """Return (median, p99) of refit-to-publish and of fit latency [s] (NaN if none)."""
        return self._latency.summary()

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
        problems = (self._inputs.problems(topics, now, self.config['stale_timeout_s'])
                    + fault_problems(self.grid, self._reported, self._minimum_rows,
                                     self.last_error, self.internal_errors))
        self._reported = (dict(self.grid.rejected), dict(self.grid.resets))
        values = self._inputs.values(topics, elapsed) + self._counters()
        return HealthReport.of(problems, values,
                               buffer_fill=self.grid.ring.count / self.grid.ring.capacity,
                               skill=self.skill.skill)

    def _counters(self):
        """Return the key-value pairs of the counters, latencies and live skill."""
        failures = [
            ('fit_failures', str(self.fit_failures)),
            ('modes_failures', str(self.modes_failures)),
            ('selection_workers_started', str(self.workers_started)),
            ('nonfinite_forecasts', str(self.nonfinite_forecasts)),
            ('internal_errors', str(self.internal_errors)),
            ('forecasts_reissued', str(self.reissued)),
            ('reissues_skipped', str(self.reissues_skipped)),
        ]
        values = counter_values(self.published, self.latency_summary(), self.grid,
                                self.encounter_period, failures, self.skill)
        waves = self._history_rows / self.config['samples_per_wave']
        values += [('method', self.config['method']), ('choice', self.choice),
                   ('history_waves', f'{waves:.1f}')]
        if self.config['method'] == 'auto':
            values.append(('band_climatological', climatological_leads(
                self._in_use, self.steps, self.names, self.grid.dt)))
            age = (None if self._modes_fitted_at is None
                   else time.monotonic() - self._modes_fitted_at)
            values += [('modes_age_s', fmt(age)),
                       ('modes_cpu_ms', fmt(self._modes_cost * 1e3))]
        return values
