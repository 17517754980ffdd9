# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
Run the study's tasks on a Dask distributed cluster (optional extra ``distributed``).

The same pure task function as the local paths (:func:`study.evaluate_chunk`) runs on the
workers; every series is sent once to every worker (``scatter(broadcast=True)``) and each
task receives only its setup and window range. Tasks are deterministic and independent,
so results equal the in-process and process-pool results whatever the cluster.
"""


#: Seconds to wait for a scheduler before giving up.
CONNECT_TIMEOUT_S = 20.0


def _evaluate(payload, task, *args):
    """Run one task on a worker with one BLAS thread (see ``study.single_blas_thread``)."""
    from .study import evaluate_chunk, single_blas_thread
    with single_blas_thread():
        return evaluate_chunk(payload, task, *args)


def _client(scheduler):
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


def run_tasks_dask(tasks, payloads, args, scheduler, progress=None):
    """
    Evaluate ``tasks`` on a Dask cluster.

    Parameters
    ----------
    tasks : list of study.Task
        Work items.
    payloads : dict
        ``bag index -> payload`` as for :func:`study.evaluate_chunk`.
    args : tuple
        ``(samples_per_wave, nows, stabilize)``.
    scheduler : str or dask.distributed.Client
        Scheduler address (``tcp://host:port``) or a connected client.
    progress : callable, optional
        Called once per finished task.

    Returns
    -------
    dict
        ``task -> ndarray`` of metrics, as in the local paths.

    Raises
    ------
    ValueError
        If Dask is missing or the scheduler cannot be reached.

    """
    from dask.distributed import as_completed

    client, owned = _client(scheduler)
    try:
        remote = {bag: client.scatter(payload, broadcast=True)
                  for bag, payload in payloads.items()}
        futures = {}
        for task in tasks:
            future = client.submit(_evaluate, remote[task.bag], task, *args,
                                   pure=False, retries=1)
            futures[future] = task
        results = {}
        for future in as_completed(futures):
            results[futures[future]] = future.result()
            if progress is not None:
                progress()
        return results
    finally:
        if owned:
            client.close()
