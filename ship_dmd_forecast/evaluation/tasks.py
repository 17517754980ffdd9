# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
Tasks of the study: one fit of a chunk of one series' windows, and its scores.

:func:`plan_tasks` splits a design into :class:`Task` items and fits setups that are the
same model (:func:`fit_key`) once, and :func:`plan_method_tasks` plans one task per chunk
for every method without a setup (:mod:`.methods`: baselines and ``auto``);
:func:`evaluate_chunk` is the pure function
that every executor runs on a task, and :func:`persistence_scores` scores the persistence
baseline. Scores are the metrics (:data:`.design.METRICS`) of the standardised forecast per
horizon, window and variable.
"""
from typing import NamedTuple

import numpy as np

from .design import METRICS, window_indices
from .limit import limit_forecasts
from .methods import FITTED, forecast_method, interval_statistics, window_length
from .results import AUTO, DMD, HANKEL, LIMIT, WINDOW_MEAN
from ..admd import constant_channels, forecast_windows
from ..augmentation import history_length
from ..config import SAMPLES_PER_WAVE
from ..metrics import all_metrics

#: Windows per task. Fixed, so that results never depend on how the work is distributed.
CHUNK_WINDOWS = 128


class Task(NamedTuple):
    """
    One unit of work: one fit of a chunk of one series' windows.

    ``(niw, nde, nts)`` is the setup passed to the core; ``cells`` lists every (NDE, NTS)
    of that NIW whose scores this fit provides (see :func:`plan_tasks`). A task of a method
    without a setup (:data:`.methods.FITTED`) has ``method`` set, ``niw = nde = nts = 0``
    and no cells.
    """

    bag: int
    niw: int
    nde: int
    nts: int
    start: int
    stop: int
    cells: tuple
    method: str = DMD


def fit_key(niw, nde, nts, n, samples_per_wave=SAMPLES_PER_WAVE):
    """
    Return the model a setup amounts to, as a hashable key; equal keys are fitted once.

    * ``nde = 0, nts = q``: the augmented matrix ``[X; S]`` is the pure-delay (Hankel)
      matrix with ``q`` lags, rows reordered, so it is that model exactly: key
      ``('delay', niw, q)``.
    * ``nde >= 1, nts >= 1``: every derivative row is a fixed combination of the lagged
      rows, and the core (:mod:`ship_dmd_forecast.admd`, structural identity) fits the
      pure-delay model with ``p = history_length(nde, nts)`` lags whenever the window has
      at least ``n (p + 1) + 1`` training samples: key ``('delay', niw, p)``.
    * Anything else (no shifts, or too short a window for the identity) is its own model.

    Setups sharing a key give the same forecast up to rounding (the tests check 1e-9);
    see :func:`plan_tasks` for the windows where the identity cannot be used.

    Parameters
    ----------
    niw, nde, nts : int
        The setup.
    n : int
        Number of variables.
    samples_per_wave : int, optional
        Grid samples per wave.

    Returns
    -------
    tuple
        ``('delay', niw, p)`` or ``('cell', niw, nde, nts)``.

    """
    p = history_length(nde, nts)
    if nts > 0 and (nde == 0 or samples_per_wave * niw - 1 >= n * (p + 1)):
        return ('delay', niw, p)
    return ('cell', niw, nde, nts)


def plan_tasks(design, payloads, share_equivalent=True):
    """
    All tasks of a design, most expensive first (the order never affects results).

    Parameters
    ----------
    design : StudyDesign
        The design.
    payloads : dict
        ``bag index -> payload`` (see :func:`evaluate_chunk`).
    share_equivalent : bool, optional
        Fit setups that amount to the same model (:func:`fit_key`) once per chunk, with
        the pure-delay member (NDE 0) as the representative when there is one. A chunk
        holding a window with a constant channel is fitted setup by setup: there the
        delay matrix is rank deficient and the core fits each setup's own augmented
        matrix, which the identity no longer equates. (Other exact rank deficiencies of
        the delay matrix, which noisy records do not produce, are not detected.)

    Returns
    -------
    list of Task
        Chunks of :data:`CHUNK_WINDOWS` windows; ADMD cells only if ``'admd'`` is in
        ``design.methods``, the Hankel cell only with ``'hankel'``.

    """
    spw = design.samples_per_wave
    cells = [(nde, nts) for nde in design.nde for nts in design.nts] \
        if DMD in design.methods else []
    if HANKEL in design.methods and (0, design.hankel_shifts) not in cells:
        cells.append((0, design.hankel_shifts))
    tasks = []
    for bag, payload in payloads.items():
        n = payload['values'].shape[1]
        for niw in design.niw if cells else ():
            groups = {}
            for nde, nts in cells:
                key = fit_key(niw, nde, nts, n, spw) if share_equivalent else (nde, nts)
                groups.setdefault(key, []).append((nde, nts))
            origins = payload['origins']
            training = payload['values'][window_indices(origins, spw * niw)]
            degenerate = constant_channels(training).any(axis=-1)
            for start in range(0, design.samples, CHUNK_WINDOWS):
                stop = min(start + CHUNK_WINDOWS, design.samples)
                split = degenerate[start:stop].any()
                for members in groups.values():
                    # the pure-delay member (NDE 0) first: it is the shared model itself
                    members = sorted(members, key=lambda cell: cell[0] != 0)
                    parts = [(member,) for member in members] if split else [tuple(members)]
                    for part in parts:
                        tasks.append(Task(bag, niw, part[0][0], part[0][1], start, stop,
                                          part))

    def cost(task):
        size = 1 + history_length(task.nde, task.nts)
        return -task.niw * size * size
    return sorted(tasks, key=cost)


def plan_method_tasks(design, payloads):
    """
    Tasks of the methods without a setup (:data:`.methods.FITTED` in ``design.methods``).

    One task per bag, method and chunk of :data:`CHUNK_WINDOWS` windows, ``auto`` (by far
    the most expensive) first; the limit (:data:`.results.LIMIT`) too, if in the design.

    Returns
    -------
    list of Task
        With ``niw = nde = nts = 0``, no cells and ``method`` set.

    """
    methods = sorted((m for m in FITTED + (LIMIT,) if m in design.methods),
                     key=lambda m: m != AUTO)
    return [Task(bag, 0, 0, 0, start, min(start + CHUNK_WINDOWS, design.samples), (), method)
            for method in methods for bag in payloads
            for start in range(0, design.samples, CHUNK_WINDOWS)]


def evaluate_chunk(payload, task, spw, nows, stabilize):
    """
    Fit and score one task; the pure function every executor runs.

    Parameters
    ----------
    payload : dict
        ``values`` (K, n), ``dt`` [s], ``origins`` (B,), ``mean`` and ``scale`` (n,) of
        the metric standardisation, and ``history_waves`` (the past of the methods without
        a setup, :func:`.methods.history_waves`).
    task : Task
        Setup and window range.
    spw : int
        Samples per wave.
    nows : tuple of int
        Horizons [waves] to score.
    stabilize : bool
        Stabilise positive growth rates.

    Returns
    -------
    ndarray, shape (len(nows), 4, stop - start, n)
        Metrics (order of :data:`METRICS`) per horizon, window and variable; for ``auto``
        shape (len(nows), 6, stop - start, n), the last two rows its interval coverage and
        width (:func:`.methods.interval_statistics`).

    """
    values = payload['values']
    origins = payload['origins'][task.start:task.stop]
    mean, scale = payload['mean'], payload['scale']
    steps = spw * max(nows)
    truth = values[origins[:, None] + np.arange(steps)[None, :]]
    if task.method == LIMIT:                      # NaN on first-half windows: not causal
        forecast = limit_forecasts(values, origins, steps, spw)
        return _score((forecast - mean) / scale, (truth - mean) / scale, spw, nows)
    if task.method != DMD:
        length = window_length(task.method, spw, nows, payload['history_waves'])
        windows = values[window_indices(origins, length)]
        forecast, interval = forecast_method(task.method, windows, payload['dt'], steps, spw,
                                             nows)
        scores = _score((forecast - mean) / scale, (truth - mean) / scale, spw, nows)
        if task.method == WINDOW_MEAN:                   # constant forecast: R undefined
            scores[:, METRICS.index('r')] = np.nan
        if interval is None:
            return scores
        statistics = interval_statistics(*interval, truth, scale, spw, nows)
        return np.concatenate([scores, statistics], axis=1)
    length = spw * task.niw + history_length(task.nde, task.nts)
    windows = values[window_indices(origins, length)]
    forecast = forecast_windows(windows, payload['dt'], steps, task.nde, task.nts,
                                stabilize=stabilize)
    return _score((forecast - mean) / scale, (truth - mean) / scale, spw, nows)


def _score(forecast, truth, spw, nows):
    """Metrics of standardised forecasts (B, steps, n) for every horizon."""
    out = np.empty((len(nows), len(METRICS)) + (forecast.shape[0], forecast.shape[2]))
    for i, now in enumerate(nows):
        with np.errstate(invalid='ignore', divide='ignore'):
            scores = all_metrics(forecast[:, :spw * now], truth[:, :spw * now])
        for j, name in enumerate(METRICS):
            out[i, j] = scores[name]
    return out


def persistence_scores(payload, spw, nows):
    """
    Score the persistence baseline (last value held) on every window of a payload.

    Pearson's R is undefined for a constant forecast and is stored as NaN (rounding in the
    standardisation would otherwise leave a meaningless coefficient on some windows).
    """
    values, origins = payload['values'], payload['origins']
    steps = spw * max(nows)
    last = values[origins - 1]
    forecast = np.repeat(last[:, None, :], steps, axis=1)
    truth = values[origins[:, None] + np.arange(steps)[None, :]]
    mean, scale = payload['mean'], payload['scale']
    scores = _score((forecast - mean) / scale, (truth - mean) / scale, spw, nows)
    scores[:, METRICS.index('r')] = np.nan
    return scores
