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

``method: auto`` schedule. A full backtest (:meth:`AutoForecaster.fit`: selection and
interval calibration, with the modal table of the chosen model when ``modes_cpu_share``
allows) is a *selection job* on a copy of the window; it starts after a refit has been
published, and the next refit adopts it once it is done: it refits the newly chosen models
on the newest window (:meth:`AutoForecaster.refit`). Every refit is therefore a refit, and
the refit-to-publish latency is that of a refit. Reason: the full backtest of KCS costs
about ten refits and its modal table about a hundred, and both ran on the executor before,
which made the p99 latency the full backtest's (about 200 ms against a 12 ms median).
The first forecast of a grid segment waits for the first job, one wave. With the
default ``background=False`` the jobs run at once in the caller, after the refit's
callbacks, so offline use and the tests see the same schedule and the same numbers,
deterministically.

``background=True`` (the node) runs them in one worker *process*, or with
``selection_worker: thread`` in a worker thread of this process. Reason for the process:
numpy and LAPACK release the GIL, but the backtest's Python between their calls holds it,
and a refit that waits for the GIL at each return from LAPACK is delayed by it. KCS refit
+ forecast, 64 waves, one BLAS thread, 60 refits per case, median / 99th percentile /
maximum: 10.9 / 15.6 / 16.8 ms alone, 11.6 / 29.8 / 30.5 ms beside a thread running
selection jobs in a loop, 12.1 / 17.0 / 17.4 ms beside a process doing the same
(``bench/bench_contention.py --switch-intervals 0.005``). The worker is started with
``spawn`` (forking a process that runs DDS threads is unsafe) when the first ``auto``
model is built, so its imports (about a second of CPU) do not delay the first selection.
It runs at :data:`WORKER_NICENESS` above the node's niceness (the refit, on the executor,
comes first when both want a core; the job has a few waves to finish), limits its BLAS
threads to ``blas_threads``, ignores SIGINT (the node's shutdown stops it) and exits
within :data:`PARENT_CHECK_S` of its parent's death, also after a SIGKILL. A job sends the
window to the worker and the fitted model back: under 1 MB and 1 ms of pickling for KCS.
If the worker dies, its job counts as a fit failure and a new worker takes the next one
(``selection_workers_started`` in the diagnostics). In the node at nominal rates the jobs
are rare (a backtest every ``reselect_every`` waves, a modal table within
``modes_cpu_share``) and the two workers measured alike: KCS ``auto``, ``make bench-node``
with ``--bags KCS --methods auto``, thread and process in turn, 4 pairs (the process
niced in the last 2): CPU 10.1-11.1 %
against 10.3-12.2 % of a core, p99 refit-to-publish 2.1-3.0 against 2.0-3.0 times the
median fit. The process stays the default for its isolation; ``thread`` saves its memory
(about 90 MB resident).

The cyclic garbage collector is off from the start of a refit to the return of its
``on_forecast`` callback: a full collection walks every tracked object of a ROS process
(about 65 000, 30-70 ms measured) and, started by an allocation inside a refit, would add
that to its latency; the deferred collection runs at the next allocation after it.
"""
from concurrent.futures import (BrokenExecutor, Future, ProcessPoolExecutor, ThreadPoolExecutor,
                                wait)
from dataclasses import dataclass
import gc
import math
import multiprocessing
import os
import signal
import threading
import time

import numpy as np
from ship_dmd_forecast.admd import ADMD
from ship_dmd_forecast.augmentation import history_length
from ship_dmd_forecast.auto import AutoForecaster
from ship_dmd_forecast.blas import limit_blas_threads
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
    lower, upper : ndarray, shape (steps, n), or None
        Prediction interval at ``interval_level`` (``auto`` only; None when the backtests
        are too few for the level).

    """

    __slots__ = ('stamp_ns', 'first_stamp_ns', 'dt', 'values', 'fit_s', 'lower', 'upper')

    def __init__(self, stamp_ns, first_stamp_ns, dt, values, fit_s, lower=None, upper=None):
        """Hold one refit's results."""
        self.stamp_ns = stamp_ns
        self.first_stamp_ns = first_stamp_ns
        self.dt = dt
        self.values = values
        self.fit_s = fit_s
        self.lower = lower
        self.upper = upper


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


class _InlineJobs:
    """Run a job at once in the caller (the executor interface, for offline use)."""

    @staticmethod
    def submit(function, *args):
        future = Future()
        try:
            future.set_result(function(*args))
        except Exception as error:  # delivered to the caller as a thread's would be
            future.set_exception(error)
        return future

    @staticmethod
    def shutdown(wait=True, cancel_futures=False):
        """Nothing to stop."""


#: How often a selection worker process checks that its parent is alive [s].
PARENT_CHECK_S = 1.0
#: Niceness the selection worker process adds to its own (module notes).
WORKER_NICENESS = 10


def _exit_with_parent(parent_pid):
    while os.getppid() == parent_pid:
        time.sleep(PARENT_CHECK_S)
    os._exit(0)


def _start_worker(parent_pid, blas_threads):
    """Set up a selection worker process (module notes)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    os.nice(WORKER_NICENESS)
    limit_blas_threads(blas_threads)
    threading.Thread(target=_exit_with_parent, args=(parent_pid,), daemon=True).start()


def _worker_ready():
    """Do nothing: the first job of a new worker process, which starts it."""


def _selection_jobs(worker, blas_threads):
    """Return the executor of selection jobs: inline (None), thread or process worker."""
    if worker == 'process':
        jobs = ProcessPoolExecutor(max_workers=1,
                                   mp_context=multiprocessing.get_context('spawn'),
                                   initializer=_start_worker,
                                   initargs=(os.getpid(), blas_threads))
        jobs.submit(_worker_ready)
        return jobs
    if worker == 'thread':
        return ThreadPoolExecutor(max_workers=1, thread_name_prefix='selection')
    return _InlineJobs()


@dataclass(frozen=True)
class _Job:
    future: Future
    segment: int
    generation: int         # the model build it belongs to
    start: float            # monotonic time it started [s]


def _finite_modes(model):
    """Return ``(table, error)``: the finite rows ``(k, 3)`` of the modal table, or None, why."""
    try:
        table = np.asarray(model.modes().as_array(), dtype=float)
    except (ValueError, np.linalg.LinAlgError) as error:
        return None, f'modal table failed: {error}'
    return table[np.all(np.isfinite(table), axis=1)], None


def _selection_job(model, window, dt, with_modes):
    """
    Run a full backtest (and the modal table).

    Returns ``(model, table, CPU [s], error)``: ``table`` is None when not asked for or when
    it failed, and ``error`` then says why (the new selection is still adopted).
    """
    model.fit(window, dt)
    if not with_modes:
        return model, None, 0.0, None
    start = time.thread_time()
    table, error = _finite_modes(model)
    return model, table, time.thread_time() - start, error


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
        self.workers_started = 0
        self.fit_failures = 0
        self.modes_failures = 0
        self._selection_error = None
        self.nonfinite_forecasts = 0
        self.internal_errors = 0
        self.last_error = None
        self.published = 0
        self._inputs = _Inputs()
        self._latency = np.full((LATENCY_WINDOW, 2), np.nan)   # refit-to-publish, fit [s]
        self._latency_count = 0
        self._start = time.monotonic()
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

        ``paper``: the whole window. ``auto``: its minimum (8 waves and the lags); it then
        fits on all the rows held, up to :attr:`window_length`, so a long history does not
        delay the first forecast (64 waves of 5415M are 17 minutes).
        """
        return self._sizes()[1]

    def _sizes(self):
        c = self.config
        if c['method'] == 'auto':
            sizing = self._make_model()     # cheap: candidates and lags only
            window = max(c['samples_per_wave'] * c['history_waves'] + sizing.history,
                         sizing.minimum_samples)
            return window, sizing.minimum_samples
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

    def _make_model(self):
        c = self.config
        if c['method'] == 'auto':
            return AutoForecaster(samples_per_wave=c['samples_per_wave'], now=c['now'],
                                  level=c['interval_level'])
        return ADMD(nde=c['nde'], nts=c['nts'], stabilize=c['stabilize'])

    def _build_model(self):
        c = self.config
        if c['method'] == 'auto' and self._jobs is None:
            self._start_jobs()
        self.model = self._make_model()
        self._generation += 1
        self._selected_on = None          # grid segment of the model's full (backtested) fit
        self._refits_since_selection = 0
        self._job = None                  # auto: the pending selection job
        self._due = None                  # auto: (segment, window) a new job should start on
        self._modes_table = None          # auto: the last modal table computed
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
                continue
            self._last_fit_segment = grid.segment
            self._last_fit_row = index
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
            ahead = max(ahead, self._last_fit_row + self.refit_period - grid.rows)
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
            self._jobs.shutdown(wait=False, cancel_futures=True)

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
        if self.config['method'] == 'auto':
            return self._modes_table
        table, error = _finite_modes(self.model)
        if error is not None:
            self.modes_failures += 1
            self.last_error = error
        return table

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
        start = time.monotonic()
        last = self._modes_fitted_at
        with_modes = (last is None
                      or self._modes_cost <= self.config['modes_cpu_share'] * (start - last))
        try:
            future = self._jobs.submit(_selection_job, self._make_model(), window,
                                       self.grid.dt, with_modes)
        except BrokenExecutor as failure:     # died between jobs: the next refit retries
            self._restart_worker(failure)
            return
        self._job = _Job(future, segment, self._generation, start)

    def _restart_worker(self, failure):
        """Count a selection job lost with its worker and start a new worker."""
        self.fit_failures += 1
        self.last_error = self._selection_error = (f'selection worker died ({failure}); '
                                                   'started a new one')
        self._jobs.shutdown(wait=False, cancel_futures=True)
        self._start_jobs()

    def _start_jobs(self):
        self._jobs = _selection_jobs(self._worker, self.config['blas_threads'])
        self.workers_started += self._worker == 'process'

    def _refit(self):
        stamps, window = self.grid.ring.window()
        start = time.perf_counter()
        lower = upper = None
        auto = self.config['method'] == 'auto'
        if auto:
            self._adopt_selection()
            if self._job is None and (self._selected_on != self.grid.segment or
                                      self._refits_since_selection
                                      >= self.config['reselect_every'] - 1):
                self._due = (self.grid.segment, window.copy())
            if self._selected_on != self.grid.segment:
                return None                 # the segment's first selection is running
        try:
            if auto:
                self.model.refit(window, self.grid.dt)
                self._refits_since_selection += 1
            else:
                self.model.fit(window, self.grid.dt)
            values = self.model.forecast(self.steps)
            if auto:
                lower, upper = self.model.interval(self.steps)
        except (ValueError, np.linalg.LinAlgError) as error:
            self.fit_failures += 1
            self.last_error = f'fit failed: {error}'
            return None
        fit_s = time.perf_counter() - start
        if not np.all(np.isfinite(values)):
            self.nonfinite_forecasts += 1
            self.last_error = 'forecast not finite (not published)'
            return None
        if lower is not None and not (np.all(np.isfinite(lower))
                                      and np.all(np.isfinite(upper))):
            # too few backtests for the level: the forecast goes out, the band does not
            lower = upper = None
        self.last_error, self._selection_error = self._selection_error, None
        training = window[-self.config['samples_per_wave'] * self.config['niw']:] \
            if self.config['method'] == 'paper' else window
        self.skill.add(self.grid.rows, values, self.grid.segment, baseline=training.mean(axis=0),
                       lower=lower, upper=upper)
        self.published += 1
        return ForecastResult(int(stamps[-1]), int(stamps[0]), self.grid.dt,
                              np.ascontiguousarray(values, dtype=float), fit_s,
                              lower=lower, upper=upper)

    @property
    def choice(self):
        """Return what the model in use chose per horizon wave, in words (``paper``: its setup)."""
        if self.config['method'] == 'auto':
            return '; '.join(self.model.choice or ())
        c = self.config
        return f"ADMD(NIW {c['niw']}, NDE {c['nde']}, NTS {c['nts']})"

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
        problems = self._input_problems(topics, now) + self._fault_problems()
        level = max((at_least for at_least, _ in problems), default=OK)
        reasons = [reason for _, reason in problems] or ['forecasting']
        values = [pair for kind, topic in topics.items() for pair in (
            (f'input_rate_hz {topic}', f'{self._inputs.rate(kind, elapsed):.2f}'),
            (f'messages_received {topic}', str(self._inputs.arrivals.get(kind, 0))))]
        return HealthReport(level=level, reasons=reasons, values=values + self._counters(),
                            buffer_fill=self.grid.ring.count / self.grid.ring.capacity,
                            skill=self.skill.skill)

    def _input_problems(self, topics, now):
        """Return (level, reason) of every silent input."""
        problems = []
        timeout = self.config['stale_timeout_s']
        for kind, topic in topics.items():
            last = self._inputs.last.get(kind)
            if last is None:
                if now - self._start > timeout:
                    problems.append((WARN, f'no message yet on {topic}'))
            elif now - last > timeout:
                problems.append((WARN, f'stale input: {topic} silent for {now - last:.1f} s'))
        return problems

    def _fault_problems(self):
        """Return (level, reason) of new rejections and resets, warm-up and errors."""
        grid, problems = self.grid, []
        for label, counts, before in (('rejected samples', grid.rejected, self._reported[0]),
                                      ('grid reset', grid.resets, self._reported[1])):
            new = {k: v - before.get(k, 0) for k, v in counts.items() if v > before.get(k, 0)}
            if new:
                listed = ', '.join(f'{k} {v}' for k, v in new.items())
                problems.append((WARN, f'{label}: {listed}'))
        self._reported = (dict(grid.rejected), dict(grid.resets))
        if grid.dt is None:
            problems.append((WARN, 'warming up: estimating the encounter period'))
        elif grid.ring.count < self._minimum_rows:
            problems.append((WARN, 'warming up: buffer '
                             f'{100 * grid.ring.count / self._minimum_rows:.0f} % full'))
        if self.last_error:
            problems.append((ERROR, self.last_error))
        if self.internal_errors:
            problems.append((ERROR, f'{self.internal_errors} internal errors'))
        return problems

    def _counters(self):
        """Return the key-value pairs of the counters, latencies and live skill."""
        grid, skill = self.grid, self.skill
        median, p99, fit_median, fit_p99 = self.latency_summary()
        te_estimate = grid.estimator.period if grid.estimator is not None else None
        values = [
            ('forecasts_published', str(self.published)),
            ('fit_latency_ms_median', _fmt(fit_median * 1e3)),
            ('fit_latency_ms_p99', _fmt(fit_p99 * 1e3)),
            ('refit_to_publish_ms_median', _fmt(median * 1e3)),
            ('refit_to_publish_ms_p99', _fmt(p99 * 1e3)),
            ('buffer_fill', f'{grid.ring.count / grid.ring.capacity:.3f}'),
            ('buffer_rows', f'{grid.ring.count}/{grid.ring.capacity}'),
            ('encounter_period_s', _fmt(self.encounter_period)),
            ('encounter_period_estimate_s', _fmt(te_estimate)),
            ('dt_s', _fmt(grid.dt)),
            ('grid_rows_total', str(grid.rows_total)),
            ('gaps_bridged', str(grid.gaps_bridged)),
            ('fit_failures', str(self.fit_failures)),
            ('modes_failures', str(self.modes_failures)),
            ('selection_workers_started', str(self.workers_started)),
            ('nonfinite_forecasts', str(self.nonfinite_forecasts)),
            ('internal_errors', str(self.internal_errors)),
            ('skill_forecasts_scored', str(skill.completed)),
        ]
        values += [(f'rejected_{k}', str(v)) for k, v in grid.rejected.items()]
        values += [(f'reset_{k}', str(v)) for k, v in grid.resets.items()]
        for label, per_wave in (('skill_nrmse', skill.skill),
                                ('baseline_nrmse', skill.baseline_skill),
                                ('coverage', skill.coverage)):
            values += [(f'{label}_now_{i + 1}', _fmt(x)) for i, x in enumerate(per_wave)]
        values += [('method', self.config['method']), ('choice', self.choice)]
        if self.config['method'] == 'auto':
            age = (None if self._modes_fitted_at is None
                   else time.monotonic() - self._modes_fitted_at)
            values += [('modes_age_s', _fmt(age)),
                       ('modes_cpu_ms', _fmt(self._modes_cost * 1e3))]
        return values
