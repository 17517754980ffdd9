# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
Results of the study: the scores of every cell, baseline and window of each series.

Scores are stored by key ``(method, niw, nde, nts)``, the method one of :data:`DMD` (ADMD,
standard DMD included), :data:`HANKEL` (the pure-delay DMD baseline), or one of the
methods without a setup, stored with NIW = NDE = NTS = 0: :data:`PERSISTENCE`,
:data:`PERIODIC`, :data:`CHANNEL_AR`, :data:`VAR`, :data:`WINDOW_MEAN` and :data:`AUTO`
(see :mod:`.methods`); :func:`window_scores` reads the per-window score of one cell.
"""
from dataclasses import dataclass, field

import numpy as np

from .design import METRICS, Series, StudyDesign

#: Method of the ADMD cells (standard DMD is the cell NDE = NTS = 0).
DMD = 'admd'
#: Method of the pure-delay (Hankel) DMD baseline.
HANKEL = 'hankel'
#: Method of the persistence baseline (stored with NIW = NDE = NTS = 0).
PERSISTENCE = 'persistence'
#: Periodic persistence: the last encounter period repeated.
PERIODIC = 'periodic_persistence'
#: One autoregression per channel (:class:`ship_dmd_forecast.baselines.ChannelAR`).
CHANNEL_AR = 'channel_ar'
#: Vector autoregression with its defaults (:class:`ship_dmd_forecast.baselines.VAR`).
VAR = 'var'
#: The mean of the history window, held (climatology).
WINDOW_MEAN = 'window_mean'
#: :class:`ship_dmd_forecast.auto.AutoForecaster`.
AUTO = 'auto'
#: The linear limit: one VAR fitted on the first half of the series, NOT causal
#: (:mod:`.limit`; NaN on windows of the first half).
LIMIT = 'limit'
#: Baselines (methods that are neither the ADMD grid nor ``auto``).
BASELINES = (PERSISTENCE, HANKEL, PERIODIC, CHANNEL_AR, VAR, WINDOW_MEAN)
#: Interval statistics of ``auto``, in the order of the stored arrays.
INTERVAL_STATISTICS = ('coverage', 'width')


@dataclass
class BagResult:
    """
    Scores of one series.

    Attributes
    ----------
    series : Series
        The record.
    origins : ndarray of int, shape (B,)
        Forecast origins (grid indices), in draw order; window ``w`` is ``origins[w]``.
    mean, scale : ndarray, shape (n,)
        Metric standardisation (physical units).
    scores : dict
        ``(method, niw, nde, nts) -> ndarray (len(now), 4, B, n)``, metrics per horizon,
        metric (:data:`METRICS`), window and variable, standardised variables.
    xcorr : dict
        ``(niw, now) -> ndarray (B, n)``, :func:`.design.max_cross_correlation` of the
        NIW-wave past and NOW-wave future.
    modal : .modal.ModalResult or None
        Modal analysis, when requested.
    intervals : dict
        ``(method, 0, 0, 0) -> ndarray (len(now), 2, B, n)``: per horizon, window and
        variable, the fraction of truth samples inside the method's 90 % interval and the
        mean interval width ``hi - lo`` in units of ``scale`` (:data:`INTERVAL_STATISTICS`).
    history_waves : int
        Waves of past given to the long-history methods on this series.

    """

    series: Series
    origins: np.ndarray
    mean: np.ndarray
    scale: np.ndarray
    scores: dict = field(default_factory=dict)
    xcorr: dict = field(default_factory=dict)
    modal: object = None
    intervals: dict = field(default_factory=dict)
    history_waves: int = 0


@dataclass
class StudyResult:
    """Scores of every series of a study, with the design and the run's timing."""

    design: StudyDesign
    bags: list
    runtime_s: float = 0.0
    workers: int = 1
    scheduler: str = 'in-process'


def window_scores(bag, key, now, design, metric='nrmse'):
    """Per-window score (mean over variables) of one cell at horizon ``now``, shape (B,)."""
    values = bag.scores[key][design.now.index(now), METRICS.index(metric)]
    return values.mean(axis=-1)
