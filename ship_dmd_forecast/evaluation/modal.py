# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
Modal analysis of the study (the paper's section 5.3): mode tables over random windows.

:func:`modal_analysis` fits one setup (standard DMD by default) on random windows of a
series and gathers the modes of every window in a :class:`ModalResult`.
"""
from dataclasses import dataclass
import math

import numpy as np

from .design import DEFAULT_SAMPLES, draw_origins, window_indices
from ..admd import ADMD
from ..augmentation import history_length
from ..config import SAMPLES_PER_WAVE


@dataclass
class ModalResult:
    """
    Modal tables of many windows, padded to a common number of rows with NaN.

    Attributes
    ----------
    frequency, growth_rate, participation : ndarray, shape (B, k)
        Per window, modes sorted by frequency ascending [rad/s], [1/s], [-].
    shapes : ndarray, shape (B, k, n)
        Magnitudes of the physical mode-shape components (unit norm per mode).
    names : tuple of str
        Variable names.
    dt : float
        Grid step [s].
    waves, nde, nts : int
        Window length [waves] and setup.

    """

    frequency: np.ndarray
    growth_rate: np.ndarray
    participation: np.ndarray
    shapes: np.ndarray
    names: tuple
    dt: float
    waves: int
    nde: int
    nts: int

    @property
    def nyquist(self):
        """Nyquist frequency of the grid [rad/s]."""
        return math.pi / self.dt

    def oscillatory(self):
        """Mask (B, k) of modes with a frequency strictly between 0 and Nyquist."""
        f = self.frequency
        with np.errstate(invalid='ignore'):
            return (f > 1e-9 * self.nyquist) & (f < (1 - 1e-9) * self.nyquist)

    def dominant_oscillatory(self):
        """
        Per window, the oscillatory mode of largest participation.

        Returns
        -------
        frequency : ndarray, shape (B,)
            Its frequency [rad/s] (NaN if a window has no oscillatory mode).
        row : ndarray of int, shape (B,)
            Its row in the window's table (-1 if none).

        """
        weights = np.where(self.oscillatory(), self.participation, -np.inf)
        row = np.argmax(weights, axis=1)
        found = np.isfinite(weights[np.arange(len(row)), row])
        frequency = np.where(found, self.frequency[np.arange(len(row)), row], np.nan)
        return frequency, np.where(found, row, -1)

    def rank_summary(self):
        """
        Median and quartiles per mode rank (the paper's frequency-sorted index).

        Returns
        -------
        dict
            ``frequency``, ``growth_rate``, ``participation``: arrays (3, k) of the 25th,
            50th and 75th percentiles over windows; ``shapes`` (3, k, n); ``count`` (k,)
            windows that have a mode of that rank.

        """
        def q(a):
            with np.errstate(invalid='ignore'):
                return np.nanpercentile(a, (25, 50, 75), axis=0)
        count = np.isfinite(self.frequency).sum(axis=0)
        keep = count > 0
        return {'frequency': q(self.frequency[:, keep]),
                'growth_rate': q(self.growth_rate[:, keep]),
                'participation': q(self.participation[:, keep]),
                'shapes': q(self.shapes[:, keep]), 'count': count[keep]}


def modal_analysis(series, waves=8, samples=DEFAULT_SAMPLES, seed=0, nde=0, nts=0,
                   stabilize=True, samples_per_wave=SAMPLES_PER_WAVE):
    """
    Modal analysis over random windows, as in the paper's section 5.3.

    Parameters
    ----------
    series : Series
        The record.
    waves : int, optional
        Past waves per window (default 8).
    samples : int, optional
        Number of random windows (default 1001).
    seed : int, optional
        Seed of the window draw.
    nde, nts : int, optional
        Setup; (0, 0) is standard DMD, as in the paper.
    stabilize : bool, optional
        Stabilise positive growth rates before reporting them.
    samples_per_wave : int, optional
        Grid samples per encounter wave.

    Returns
    -------
    ModalResult
        Tables of every window.

    """
    length = samples_per_wave * waves + history_length(nde, nts)
    origins = draw_origins(series.values.shape[0], length, 0, samples, seed,
                           label=series.label)
    windows = series.values[window_indices(origins, length)]
    tables = [ADMD(nde=nde, nts=nts, stabilize=stabilize).fit(window, series.dt).modes()
              for window in windows]
    k = max(len(table.frequency) for table in tables)
    n = series.values.shape[1]
    out = {name: np.full((samples, k), np.nan)
           for name in ('frequency', 'growth_rate', 'participation')}
    shapes = np.full((samples, k, n), np.nan)
    for i, table in enumerate(tables):
        rows = len(table.frequency)
        out['frequency'][i, :rows] = table.frequency
        out['growth_rate'][i, :rows] = table.growth_rate
        out['participation'][i, :rows] = table.participation
        magnitude = np.abs(np.asarray(table.shapes))
        norm = np.linalg.norm(magnitude, axis=1, keepdims=True)
        shapes[i, :rows] = magnitude / np.where(norm > 0, norm, 1.0)
    return ModalResult(shapes=shapes, names=series.names, dt=series.dt, waves=waves,
                       nde=nde, nts=nts, **out)
