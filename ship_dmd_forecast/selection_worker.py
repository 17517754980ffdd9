# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
Where ``method: auto`` runs its selection jobs: inline, in a worker thread or a worker process.

A *selection job* is the full backtest of :meth:`AutoForecaster.fit` (selection and interval
calibration), with the modal table of the chosen model when asked, on a copy of the window;
:class:`ship_dmd_forecast.engine.ForecastEngine` starts one after a refit was published and
adopts its model at the next refit. :class:`SelectionWorker` runs the jobs:

- ``kind=None``: at once in the caller (offline use and tests: the same schedule, the same
  numbers, deterministically);
- ``'thread'``: in one worker thread of this process;
- ``'process'`` (the node's default): in one worker process, so the backtest's Python does
  not hold the GIL that the refit waits for at each return from LAPACK
  (docs/decisions/selection-worker.md has the latencies measured).

Key decisions (the story and the figures: docs/decisions/selection-worker.md):

- the process is started with ``spawn`` (forking a process that runs DDS threads is
  unsafe), at once, so its imports (about a second of CPU) do not delay the first job;
- it runs :data:`WORKER_NICENESS` above the parent's niceness, so the refit comes first
  when both want a core;
- it limits its BLAS threads, ignores SIGINT (the parent's shutdown stops it) and exits
  within :data:`PARENT_CHECK_S` of its parent's death, also after a SIGKILL;
- a worker that died is replaced by :meth:`SelectionWorker.restart` (the caller counts the
  lost job as a fit failure).
"""
from concurrent.futures import Future, ProcessPoolExecutor, ThreadPoolExecutor
from dataclasses import dataclass
import multiprocessing
import os
import signal
import threading
import time

import numpy as np
from ship_dmd_forecast.blas import limit_blas_threads

#: How often a selection worker process checks that its parent is alive [s].
PARENT_CHECK_S = 1.0
#: Niceness the selection worker process adds to its own (module notes).
WORKER_NICENESS = 10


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


def _executor(kind, blas_threads):
    """Return the executor of selection jobs: inline (None), thread or process worker."""
    if kind == 'process':
        jobs = ProcessPoolExecutor(max_workers=1,
                                   mp_context=multiprocessing.get_context('spawn'),
                                   initializer=_start_worker,
                                   initargs=(os.getpid(), blas_threads))
        jobs.submit(_worker_ready)
        return jobs
    if kind == 'thread':
        return ThreadPoolExecutor(max_workers=1, thread_name_prefix='selection')
    return _InlineJobs()


def finite_modes(model):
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
    table, error = finite_modes(model)
    return model, table, time.thread_time() - start, error


@dataclass(frozen=True)
class SelectionJob:
    """A selection job under way and what it belongs to."""

    future: Future
    segment: int            # the grid segment of its window
    generation: int         # the model build it belongs to
    start: float            # monotonic time it started [s]


class SelectionWorker:
    """
    Runs selection jobs one at a time: inline, in a worker thread or in a worker process.

    Parameters
    ----------
    kind : {None, 'thread', 'process'}
        Where the jobs run (None: at once in the caller of :meth:`submit`).
    blas_threads : int
        BLAS threads of a worker process (0 = the library's default).

    """

    def __init__(self, kind, blas_threads):
        """Start the worker (a process starts its imports at once)."""
        self.kind = kind
        self.blas_threads = blas_threads
        self.processes_started = 0
        self._start()

    def _start(self):
        self._executor = _executor(self.kind, self.blas_threads)
        self.processes_started += self.kind == 'process'

    def submit(self, model, window, dt, with_modes, segment, generation):
        """
        Start a full backtest of ``model`` on ``window`` (and its modal table if asked).

        Parameters
        ----------
        model : AutoForecaster
            An unfitted model; the job fits it (a worker process fits a copy).
        window : ndarray, shape (m, n)
            The history, a copy the caller does not change.
        dt : float
            Grid step [s].
        with_modes : bool
            Also compute the finite modal table of the chosen model.
        segment, generation : int
            The grid segment and model build the job belongs to.

        Returns
        -------
        SelectionJob
            Its future gives ``(model, table, CPU of the table [s], error)``.

        Raises
        ------
        concurrent.futures.BrokenExecutor
            If the worker process died between jobs (call :meth:`restart`).

        """
        start = time.monotonic()
        future = self._executor.submit(_selection_job, model, window, dt, with_modes)
        return SelectionJob(future, segment, generation, start)

    def restart(self):
        """Replace a worker that died (its job is lost)."""
        self.close()
        self._start()

    def close(self):
        """Stop the worker (a running job finishes; pending work is dropped)."""
        # wait: the pool's management thread must be gone before the interpreter's exit hook
        # wakes it, or CPython 3.12.1 can write to its closed wakeup pipe (EBADF traceback
        # from a forecaster stopped by SIGINT)
        self._executor.shutdown(wait=True, cancel_futures=True)
