# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
The encounter period T_e of a ship in waves, estimated from one response signal.

:class:`EncounterPeriodEstimator` runs online (the node feeds it every message of
``te_variable``); :func:`estimate_encounter_period` applies the same definition to a whole
record, so online and offline estimates agree. T_e sets the DMD grid step,
``dt = T_e / samples_per_wave``.
"""
from collections import deque
import math

import numpy as np
from ship_dmd_forecast.messages import NS


class EncounterPeriodEstimator:
    """
    Online encounter period: median of recent up-crossing periods of one signal.

    The signal is centred on a running mean (cumulative until the first estimate, then an
    exponential mean with a time constant of four current periods) and an up-crossing of
    zero counts only after the centred signal went below ``-hysteresis`` times its running
    standard deviation, so noise around zero does not create spurious crossings. The
    crossing instant is interpolated linearly between samples. The estimate is the median
    of the last ``smoothing`` crossing intervals within ``[min_period_s, max_period_s]``.
    For irregular waves this is the mean up-crossing (zero-crossing) period of the
    response, which lies between the spectral-peak and the spectral-mean periods.

    Parameters
    ----------
    smoothing : int
        Crossing intervals in the median (>= 1).
    hysteresis : float
        Re-arming threshold in running standard deviations (>= 0).
    min_period_s, max_period_s : float
        Intervals outside this range [s] are ignored.

    """

    def __init__(self, smoothing=16, hysteresis=0.25, min_period_s=0.05, max_period_s=120.0):
        """Set up; see the class documentation for the parameters."""
        if smoothing < 1:
            raise ValueError(f'smoothing must be >= 1, got {smoothing}')
        if not 0.0 < min_period_s < max_period_s:
            raise ValueError('need 0 < min_period_s < max_period_s')
        self.smoothing = int(smoothing)
        self.hysteresis = float(hysteresis)
        self.min_period_s = float(min_period_s)
        self.max_period_s = float(max_period_s)
        self._intervals = deque(maxlen=self.smoothing)
        self.period = None
        self.restart()

    def restart(self):
        """Forget the signal's history (after a reset); keep the current estimate."""
        self._n = 0
        self._mean = 0.0
        self._var = 0.0
        self._prev = None
        self._armed = False
        self._last_crossing = None

    def update(self, t_s, x):
        """Feed one sample ``x`` at time ``t_s`` [s]; return the current estimate or None."""
        if self._n == 0 or self.period is None:
            self._n += 1
            delta = x - self._mean
            self._mean += delta / self._n
            self._var += (delta * (x - self._mean) - self._var) / self._n
        else:
            step = t_s - self._prev[0]
            alpha = 1.0 - math.exp(-max(step, 0.0) / (4.0 * self.period))
            delta = x - self._mean
            self._mean += alpha * delta
            self._var = (1.0 - alpha) * (self._var + alpha * delta * delta)
        centred = x - self._mean
        threshold = self.hysteresis * math.sqrt(max(self._var, 0.0))
        if centred < -threshold:
            self._armed = True
        if self._prev is not None:
            t_prev, c_prev = self._prev
            if self._armed and c_prev < 0.0 <= centred and t_s > t_prev:
                crossing = t_prev + (t_s - t_prev) * (-c_prev) / (centred - c_prev)
                if self._last_crossing is not None:
                    interval = crossing - self._last_crossing
                    if self.min_period_s <= interval <= self.max_period_s:
                        self._intervals.append(interval)
                        if len(self._intervals) >= min(3, self.smoothing):
                            self.period = float(np.median(self._intervals))
                self._last_crossing = crossing
                self._armed = False
        self._prev = (t_s, centred)
        return self.period


def estimate_encounter_period(stamps_ns, values, smoothing=None):
    """
    Encounter period [s] of a whole record: median up-crossing period of ``values``.

    Uses :class:`EncounterPeriodEstimator` with the median over all crossing intervals of
    the record (``smoothing=None``), so online and offline estimates share one definition.

    Raises
    ------
    ValueError
        If fewer than three up-crossing intervals are found.

    """
    values = np.asarray(values, dtype=float)
    keep = np.isfinite(values)
    count = max(int(keep.sum()), 1)
    estimator = EncounterPeriodEstimator(smoothing=smoothing or count)
    for t, x in zip(np.asarray(stamps_ns)[keep], values[keep]):
        estimator.update(int(t) / NS, float(x))
    if estimator.period is None:
        raise ValueError('fewer than three up-crossings: cannot estimate the encounter period')
    return estimator.period
