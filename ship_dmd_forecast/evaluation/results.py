# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
Results of the study: the scores of every cell, baseline and window of each series.

Scores are stored by key ``(method, niw, nde, nts)``, the method one of :data:`DMD` (ADMD,
standard DMD included), :data:`HANKEL` (the pure-delay DMD baseline) and
:data:`PERSISTENCE`; :func:`window_scores` reads the per-window score of one cell.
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

    """

    series: Series
    origins: np.ndarray
    mean: np.ndarray
    scale: np.ndarray
    scores: dict = field(default_factory=dict)
    xcorr: dict = field(default_factory=dict)
    modal: object = None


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
