# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
Executors of the study's tasks: in this process, on a local process pool, or on Dask.

:func:`run_tasks` is the one entry. Every executor runs the same pure task function
(:func:`.tasks.evaluate_chunk`) on the same payloads, with one BLAS thread per process
(:func:`single_blas_thread`); tasks are deterministic and independent, so the results do not
depend on the executor or on the number of workers.

* in-process: the tasks in order, in this process;
* process pool: ``spawn``-started workers that receive the payloads once, at start-up;
* Dask (optional extra ``distributed``): every payload is sent once to every worker
  (``scatter(broadcast=True)``) and each task carries only its setup and window range.
"""
from concurrent.futures import as_completed, ProcessPoolExecutor
import contextlib
import multiprocessing
import os

from .tasks import evaluate_chunk
from ..blas import limit_blas_threads

#: Seconds to wait for a Dask scheduler before giving up.
CONNECT_TIMEOUT_S = 20.0
#: Environment variables that fix the thread count of the BLAS/LAPACK builds numpy uses.
_BLAS_THREAD_VARIABLES = ('OPENBLAS_NUM_THREADS', 'OMP_NUM_THREADS', 'MKL_NUM_THREADS')
#: Payloads of a pool worker, set once by :func:`_init_worker`.
_WORKER_PAYLOADS = {}


@contextlib.contextmanager
def single_blas_thread():
    """
    Run the block with one BLAS/LAPACK thread, and let child processes inherit that.

    The study runs many small factorisations; a multi-threaded BLAS gains nothing on them
    and, on a loaded machine, its spinning threads slowed stacked ``eig`` calls by two
    orders of magnitude. The environment variables reach processes started inside the
    block (pool workers); this process is limited with
    :func:`ship_dmd_forecast.blas.limit_blas_threads` (the limit stays after the block: the
    study's processes do nothing else).
    """
    saved = {name: os.environ.get(name) for name in _BLAS_THREAD_VARIABLES}
    limit_blas_threads(1)
    os.environ.update(dict.fromkeys(_BLAS_THREAD_VARIABLES, '1'))
    try:
        yield
    finally:
        for name, value in saved.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value


def run_tasks(tasks, payloads, args, workers=1, scheduler=None, progress=None):
    """
    Evaluate ``tasks`` in this process, on a local process pool or on a Dask cluster.

    Parameters
    ----------
    tasks : list of Task
        Work items (:func:`.tasks.plan_tasks`).
    payloads : dict
        ``bag index -> payload`` as for :func:`.tasks.evaluate_chunk`.
    args : tuple
        ``(samples_per_wave, nows, stabilize)``, the remaining arguments of
        :func:`.tasks.evaluate_chunk`.
    workers : int or None, optional
        Processes of the local pool; ``None`` or 1 runs in this process (default).
    scheduler : str or dask.distributed.Client, optional
        Dask scheduler address (``tcp://host:port``) or a connected client; overrides
        ``workers``.
    progress : callable, optional
        Called once per finished task.

    Returns
    -------
    results : dict
        ``task -> ndarray`` of metrics, the same whatever the executor.
    executor : str
        What ran the tasks: ``'in-process'``, ``'process pool (N)'``, the scheduler's
        address or ``'dask client'``.

    Raises
    ------
    ValueError
        If Dask is missing or the scheduler cannot be reached.

    """
    progress = progress or (lambda: None)
    if scheduler is not None:
        executor = str(scheduler) if isinstance(scheduler, str) else 'dask client'
        return _run_dask(tasks, payloads, args, scheduler, progress), executor
    if workers is None or workers <= 1:
        return _run_in_process(tasks, payloads, args, progress), 'in-process'
    return _run_pool(tasks, payloads, args, workers, progress), f'process pool ({workers})'


def _run_in_process(tasks, payloads, args, progress):
    """Evaluate the tasks one after the other in this process."""
    results = {}
    for task in tasks:
        results[task] = evaluate_chunk(payloads[task.bag], task, *args)
        progress()
    return results


def _init_worker(payloads):
    """Process-pool initialiser: keep the payloads (BLAS threads fixed by the environment)."""
    _WORKER_PAYLOADS.clear()
    _WORKER_PAYLOADS.update(payloads)


def _evaluate_in_pool(task, spw, nows, stabilize):
    """Run one task in a pool worker."""
    return evaluate_chunk(_WORKER_PAYLOADS[task.bag], task, spw, nows, stabilize)


def _run_pool(tasks, payloads, args, workers, progress):
    """Evaluate the tasks on ``workers`` fresh local processes."""
    results = {}
    context = multiprocessing.get_context('spawn')     # fresh workers, inherited env
    with ProcessPoolExecutor(workers, mp_context=context, initializer=_init_worker,
                             initargs=(payloads,)) as pool:
        futures = {pool.submit(_evaluate_in_pool, task, *args): task for task in tasks}
        for future in as_completed(futures):
            results[futures[future]] = future.result()
            progress()
    return results


def _evaluate_on_dask(payload, task, *args):
    """Run one task on a Dask worker with one BLAS thread."""
    with single_blas_thread():
        return evaluate_chunk(payload, task, *args)


def _dask_client(scheduler):
    """Return ``(client, owned)`` for an address or an existing client."""
    try:
        from dask.distributed import Client
    except ImportError as error:     # pragma: no cover - depends on the installation
        raise ValueError('--scheduler needs Dask: pip install "ship_dmd_forecast[distributed]" '
                         '(dask[distributed])') from error
    if isinstance(scheduler, Client):
        return scheduler, False
    if not isinstance(scheduler, str) or not scheduler:
        raise ValueError(f'scheduler must be an address like tcp://host:port or a '
                         f'dask.distributed.Client, got {scheduler!r}')
    try:
        return Client(scheduler, timeout=CONNECT_TIMEOUT_S), True
    except (OSError, TimeoutError) as error:
        raise ValueError(f'cannot connect to the Dask scheduler {scheduler}: {error}') \
            from error


def _run_dask(tasks, payloads, args, scheduler, progress):
    """Evaluate the tasks on a Dask cluster (a client made here is closed here)."""
    client, owned = _dask_client(scheduler)
    try:
        from dask.distributed import as_completed as dask_completed
        remote = {bag: client.scatter(payload, broadcast=True)
                  for bag, payload in payloads.items()}
        futures = {}
        for task in tasks:
            future = client.submit(_evaluate_on_dask, remote[task.bag], task, *args,
                                   pure=False, retries=1)
            futures[future] = task
        results = {}
        for future in dask_completed(futures):
            results[futures[future]] = future.result()
            progress()
        return results
    finally:
        if owned:
            client.close()
