# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
Live skill of the online forecaster: its earlier forecasts scored against what followed.

Used by :class:`ship_dmd_forecast.engine.ForecastEngine`; the node reports it in
``/diagnostics``.
"""
import math

import numpy as np
from ship_dmd_forecast.metrics import nrmse


class ForecastSkill:
    """
    Live skill: NRMSE of earlier forecasts against what was then observed.

    Each forecast registered with :meth:`add` is compared, row by row, with the grid rows
    that arrive afterwards (:meth:`observe`). When all its steps have been observed, its
    NRMSE (:func:`ship_dmd_forecast.metrics.nrmse`, averaged over variables) is computed for
    every horizon of ``k = 1 .. waves`` encounter waves, over the first ``k`` waves of the
    forecast and normalised by the standard deviation of the observation over the same
    span: entry ``k - 1`` is the paper's NRMSE for ``NOW = k``. A variable constant over the
    span (infinite NRMSE unless forecast exactly) is left out of that average.
    :attr:`skill` is the mean over the last ``window`` completed forecasts. Storage is
    allocated once.

    Two companions are scored on the same rows: a baseline (the window mean the forecaster
    was fitted on, held constant: the climatology a forecast must beat), whose NRMSE is
    :attr:`baseline_skill`, and, when the forecast came with an interval, the fraction of
    observed samples inside it, :attr:`coverage` (per horizon wave, over all variables).

    Parameters
    ----------
    steps : int
        Forecast length in grid steps.
    n : int
        Variables.
    samples_per_wave : int
        Grid steps per encounter wave.
    max_pending : int
        Forecasts that can be awaiting observation at once.
    window : int
        Completed forecasts averaged in :attr:`skill`.

    """

    def __init__(self, steps, n, samples_per_wave, max_pending, window=10):
        """Set up; see the class documentation for the parameters."""
        self.steps = int(steps)
        self.n = int(n)
        self.samples_per_wave = int(samples_per_wave)
        self.waves = int(math.ceil(self.steps / self.samples_per_wave))
        self._forecast = np.zeros((max_pending, self.steps, self.n))
        self._observed = np.zeros((max_pending, self.steps, self.n))
        self._bounds = np.full((max_pending, 2, self.steps, self.n), np.nan)
        self._baseline = np.zeros((max_pending, self.n))
        self._first = np.full(max_pending, -1, dtype=np.int64)
        # per completed forecast and horizon wave: NRMSE, baseline NRMSE, coverage
        self._history = np.full((3, window, self.waves), np.nan)
        self._history_pos = 0
        self.completed = 0
        self.dropped = 0
        self.segment = None

    def reset(self):
        """Drop pending forecasts (after a grid reset or re-grid); keep the history."""
        self.dropped += int(np.count_nonzero(self._first >= 0))
        self._first[:] = -1

    def add(self, first_index, forecast, segment=None, baseline=None, lower=None, upper=None):
        """
        Register a forecast whose first row is grid row ``first_index``.

        Parameters
        ----------
        first_index : int
            Grid row of the first forecast step.
        forecast : ndarray, shape (steps, n)
            The forecast.
        segment : int, optional
            Grid segment of the forecast (a new segment drops the pending ones).
        baseline : ndarray, shape (n,), optional
            Constant baseline forecast (default: the forecast's first row).
        lower, upper : ndarray, shape (steps, n), optional
            Prediction interval of the forecast.

        """
        if segment != self.segment:
            self.reset()
            self.segment = segment
        free = np.flatnonzero(self._first < 0)
        if free.size == 0:
            oldest = int(np.argmin(self._first))
            self._first[oldest] = -1
            self.dropped += 1
            free = np.array([oldest])
        slot = int(free[0])
        self._forecast[slot] = forecast
        self._baseline[slot] = forecast[0] if baseline is None else baseline
        self._bounds[slot] = np.nan
        if lower is not None and upper is not None:
            self._bounds[slot, 0] = lower
            self._bounds[slot, 1] = upper
        self._first[slot] = first_index

    def observe(self, index, row, segment=None):
        """Compare grid row ``index`` with the pending forecasts covering it."""
        if segment != self.segment:
            self.reset()
            self.segment = segment
            return
        for slot in np.flatnonzero(self._first >= 0):
            offset = index - int(self._first[slot])
            if 0 <= offset < self.steps:
                self._observed[slot, offset] = row
                if offset == self.steps - 1:
                    self._complete(int(slot))

    def _complete(self, slot):
        spw = self.samples_per_wave
        scores = np.full((3, self.waves), np.nan)
        true_all = self._observed[slot]
        lower, upper = self._bounds[slot]
        for wave in range(self.waves):
            span = slice(0, (wave + 1) * spw)
            true = true_all[span]
            if len(true) < 2:
                continue
            baseline = np.broadcast_to(self._baseline[slot], true.shape)
            for row, pred in ((0, self._forecast[slot, span]), (1, baseline)):
                per_variable = nrmse(pred, true)
                finite = per_variable[np.isfinite(per_variable)]
                if finite.size:
                    scores[row, wave] = float(finite.mean())
            if not np.isnan(lower[0, 0]):
                inside = (lower[span] <= true) & (true <= upper[span])
                scores[2, wave] = float(inside.mean())
        self._history[:, self._history_pos] = scores
        self._history_pos = (self._history_pos + 1) % self._history.shape[1]
        self.completed += 1
        self._first[slot] = -1

    def _mean(self, row):
        done = self._history[row]
        out = np.full(self.waves, np.nan)
        for wave in range(self.waves):
            column = done[:, wave]
            column = column[np.isfinite(column)]
            if column.size:
                out[wave] = float(column.mean())
        return out

    @property
    def skill(self):
        """Mean NRMSE per horizon (1 .. waves waves) of the last forecasts (NaN if none)."""
        return self._mean(0)

    @property
    def baseline_skill(self):
        """Mean NRMSE per horizon of the window-mean baseline on the same rows."""
        return self._mean(1)

    @property
    def coverage(self):
        """Mean fraction of observations inside the forecasts' intervals, per horizon."""
        return self._mean(2)
