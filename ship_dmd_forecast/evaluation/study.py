# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
The paper's statistical assessment of ADMD (sections 4 and 5) on uniform grid series.

:func:`run_study` draws the windows, plans the tasks, runs them on an executor and gathers
the scores, baselines, cross-correlations and modal analysis into a
:class:`.results.StudyResult`. The pieces are the modules of this package: :mod:`.design`
(records, levels, windows), :mod:`.tasks` (fits and scores), :mod:`.executors`,
:mod:`.modal`, :mod:`.results`, and the outputs :mod:`.summary`, :mod:`.table` and
:mod:`.figures`.

Design of the study (the full record: docs/decisions/study-design.md):

* **Windows.** ``--samples`` forecast origins per series, drawn without replacement with
  ``numpy.random.default_rng(seed)`` among the indices leaving room for the longest past any
  method needs (``W = 64`` waves, ``--history-waves``, plus the largest lag history) and the
  longest future; every method and setup uses the same origins (paired samples), which do
  not depend on ``--methods``.
* **One fit serves all NOW**: each model forecasts ``32 max(NOW)`` steps once.
* **Metrics** per window and variable on variables standardised with their whole series'
  mean and deviation (one transform per bag, as in the paper); a window's score is the mean
  over variables, medians and quartiles are over windows.
* **Baselines** on the same windows: persistence, the pure-delay DMD (16 shifts, fixed in
  advance), standard DMD, and on the ``W``-wave past periodic persistence, per-channel AR,
  VAR, climatology and ``auto`` with its 90 % intervals (:mod:`.comparison`).
* **Best setups** in-sample (as the paper) and held out (chosen on even windows, scored on
  odd ones); claims about improvements use the held-out numbers.
* **Past/future cross-correlation** (figure 5): :func:`.design.max_cross_correlation`.
* **Shared fits**: setups that are structurally the same model are fitted once per window
  (:func:`.tasks.fit_key`), which changes no score beyond rounding.

The work is split into tasks of one (bag, NIW, NDE, NTS, chunk of windows) or (bag,
method, chunk of windows) each. A task depends only on its inputs, and chunks have a fixed
size, so results do not depend on the number of workers or on the scheduler (in-process,
process pool or Dask).
"""
import time

import numpy as np
from tqdm import tqdm

from .design import draw_origins, max_cross_correlation, METRICS, standardisation
from .design import window_indices
from .executors import run_tasks, single_blas_thread
from .methods import history_waves, lag_history
from .modal import modal_analysis
from .results import AUTO, BagResult, DMD, HANKEL, PERSISTENCE, StudyResult
from .tasks import persistence_scores, plan_method_tasks, plan_tasks


def run_study(series, design, workers=1, scheduler=None, progress=None, modal=True,
              modal_waves=8, modal_setup=(0, 0), share_equivalent=True):
    """
    Run the full-factorial study on one or several series.

    Parameters
    ----------
    series : sequence of Series
        Records to evaluate (one combined result).
    design : StudyDesign
        Levels and sampling.
    workers : int, optional
        Processes of the local pool; 1 runs in this process (default).
    scheduler : str or dask.distributed.Client, optional
        Dask scheduler address (``tcp://host:port``) or client; overrides ``workers``.
    progress : bool or None, optional
        tqdm progress bar on stderr: ``None`` (default) shows it only when stderr is a
        terminal, ``False`` never, ``True`` always.
    modal : bool, optional
        Also run :func:`modal_analysis` on every series (default True).
    modal_waves : int, optional
        Waves per modal-analysis window (the paper's 8).
    modal_setup : tuple of int, optional
        (NDE, NTS) of the modal analysis; (0, 0) is standard DMD, as in the paper.
    share_equivalent : bool, optional
        Fit setups the core computes identically once (see :func:`plan_tasks`).

    Returns
    -------
    StudyResult
        Scores of every cell, baseline and window.

    Raises
    ------
    ValueError
        If a series is too short for the design.

    """
    with single_blas_thread():
        return _run_study(list(series), design, workers, scheduler, progress, modal,
                          modal_waves, modal_setup, share_equivalent)


def _run_study(series, design, workers, scheduler, progress, modal, modal_waves, modal_setup,
               share_equivalent):
    """Body of :func:`run_study`, with BLAS threads already limited."""
    start_time = time.monotonic()
    spw = design.samples_per_wave
    future = spw * max(design.now)
    payloads, bags = {}, []
    for index, record in enumerate(series):
        waves = history_waves(design, record.values.shape[0], record.label)
        past = max(spw * waves + lag_history(spw, design.now),
                   spw * max(design.niw) + design.max_history)
        origins = draw_origins(record.values.shape[0], past, future, design.samples,
                               design.seed, label=record.label)
        mean, scale = standardisation(record.values)
        payloads[index] = {'values': record.values, 'dt': float(record.dt),
                           'origins': origins, 'mean': mean, 'scale': scale,
                           'history_waves': waves}
        bags.append(BagResult(series=record, origins=origins, mean=mean, scale=scale,
                              history_waves=waves))
    tasks = plan_method_tasks(design, payloads) + plan_tasks(design, payloads, share_equivalent)
    # disable=None: tqdm draws only when stderr is a terminal
    bar = tqdm(total=len(tasks) + (len(series) if modal else 0), desc='study', unit='task',
               disable=None if progress is None else not progress, leave=True)
    args = (spw, design.now, design.stabilize)
    results, label = run_tasks(tasks, payloads, args, workers, scheduler, bar.update)
    _assemble(bags, design, tasks, results)
    for index, bag in enumerate(bags):
        if PERSISTENCE in design.methods:
            bag.scores[(PERSISTENCE, 0, 0, 0)] = persistence_scores(payloads[index],
                                                                    *args[:2])
        for niw in design.niw:
            for now in design.now:
                windows = payloads[index]['values'][window_indices(bag.origins, spw * niw)]
                truth = payloads[index]['values'][bag.origins[:, None]
                                                  + np.arange(spw * now)[None, :]]
                bag.xcorr[(niw, now)] = max_cross_correlation(windows, truth)
        if modal:
            bag.modal = modal_analysis(bag.series, waves=modal_waves, samples=design.samples,
                                       seed=design.seed, nde=modal_setup[0],
                                       nts=modal_setup[1], stabilize=design.stabilize,
                                       samples_per_wave=spw)
            bar.update()
    bar.close()
    return StudyResult(design=design, bags=bags, runtime_s=time.monotonic() - start_time,
                       workers=None if scheduler is not None else max(int(workers or 1), 1),
                       scheduler=label)


def _assemble(bags, design, tasks, results):
    """Stack task results into per-cell arrays (Hankel baseline aliased when in the design)."""
    for bag_index, bag in enumerate(bags):
        chunks, fitted = {}, {}
        for task in tasks:
            if task.bag == bag_index:
                if task.method != DMD:
                    fitted.setdefault(task.method, []).append(task)
                for cell in task.cells:
                    chunks.setdefault((task.niw,) + cell, []).append(task)
        for method, parts in fitted.items():
            parts.sort(key=lambda t: t.start)
            stacked = np.concatenate([results[t] for t in parts], axis=2)
            bag.scores[(method, 0, 0, 0)] = stacked[:, :len(METRICS)]
            if method == AUTO:
                bag.intervals[(method, 0, 0, 0)] = stacked[:, len(METRICS):]
        for (niw, nde, nts), parts in chunks.items():
            parts.sort(key=lambda t: t.start)
            stacked = np.concatenate([results[t] for t in parts], axis=2)
            if DMD in design.methods and nde in design.nde and nts in design.nts:
                bag.scores[(DMD, niw, nde, nts)] = stacked
            if HANKEL in design.methods and nde == 0 and nts == design.hankel_shifts:
                bag.scores[(HANKEL, niw, 0, nts)] = stacked
