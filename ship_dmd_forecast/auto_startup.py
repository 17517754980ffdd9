# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
``auto``'s forecast before its own backtests can be fitted: the paper's ADMD, climatology's band.

:class:`ship_dmd_forecast.auto.AutoForecaster` needs 8 waves of training after its lags and
room for backtests (305 samples at 32 per wave), and the node then waits a refit for the
first selection; the paper's ADMD forecasts from its 8-wave window (259 samples). A
controller fed ``auto`` ran without preview for those 2.4 waves after every start and every
reset, and lost to one fed the paper's ADMD (``docs/control.md``, the start-up gap).
:class:`StartupForecaster` fills them: the paper's ADMD for every variable (on its 8-wave
window it also extrapolates the positions better than their last value), weighed against the
climatological forecast by its own backtests once the history holds some, ``auto``'s step
bound, and a climatological band, since ``auto``'s backtests are not in yet: a random walk's for
the drifting variables, the history's spread about the climatological forecast anchored on
the last value for the others (``docs/decisions/auto.md#start-up``).
"""
import numpy as np

from .admd import ADMD
from .augmentation import history_length
from .auto_climatology import (CLIMATE_STARTS_PER_WAVE, CLIMATE_WAVES, climatological_centre,
                               climatological_forecast, climatological_half_width,
                               effective_size, largest_step, linear_quantile, MAX_STEP_RATIO,
                               slew_limited)
from .auto_paper import paper_evidence, PaperSetup
from .auto_paths import draw_paths, error_library, path_library, random_source
from .auto_selection import backtest_truth, MIN_TRAINING_WAVES
from .validation import check_int, checked_steps, validated_snapshots

__all__ = ['StartupForecaster', 'persistent_variables']


def persistent_variables(x, steps, samples_per_wave):
    """
    Return the variables (n,) whose last value forecasts better than their past mean.

    From every quarter wave of the history's second half as origin ``o``, the last value
    ``x[o-1]`` and the mean of ``x[:o]`` forecast ``x[o:o+steps]``; a variable is persistent
    (drifting, a position) where the former's squared error summed over the origins and
    leads is the smaller: ``auto``'s rule for its naive forecast, on the history alone. Its
    climatology is then a random walk's.
    """
    length = x.shape[0]
    reach = min(steps, length // 2)
    origins = np.arange(length // 2, length - reach + 1, max(1, samples_per_wave // 4))
    means = np.cumsum(x, axis=0)[origins - 1] / origins[:, None]
    truth = x[origins[:, None] + np.arange(reach)]                         # (J, H, n)
    error_last = np.sum((truth - x[origins - 1][:, None]) ** 2, axis=(0, 1))
    error_mean = np.sum((truth - means[:, None]) ** 2, axis=(0, 1))
    return error_last < error_mean


def anchored_half_width(x, steps, level):
    """
    Half-width (H, n) of the band of the climatological forecast anchored on the last value.

    The ``level`` quantile, raised by the effective size as in
    :func:`~ship_dmd_forecast.auto_climatology.climatological_half_width`, of the errors
    ``|x[t+h] - mu - r(h) (x[t] - mu)|`` of that forecast over the history (its mean ``mu``
    and biased autocorrelation ``r``, leads ``h = 1..H``, from every start with all ``H``
    leads inside): narrow at the first leads, where the last value still says much, and the
    spread about the mean at the long ones. Leads past half the history have too few starts:
    inf there (no bound).
    """
    reach = min(steps, x.shape[0] // 2)
    centred = x - x.mean(axis=0)
    zero = np.sum(centred ** 2, axis=0)
    correlation = np.stack([np.sum(centred[h:] * centred[:-h], axis=0) for h in
                            range(1, reach + 1)]) / np.where(zero > 0, zero, 1.0)   # (R, n)
    windows = np.lib.stride_tricks.sliding_window_view(centred, reach + 1, axis=0)
    errors = np.abs(windows[..., 1:] - correlation.T * windows[..., :1])      # (S, n, R)
    raised = np.minimum(1.0, level * (1.0 + 1.0 / effective_size(x, steps)))
    half = np.full((steps, x.shape[1]), np.inf)
    for j, rank in enumerate(raised):
        half[:reach, j] = linear_quantile(errors[:, j].T, rank)
    return half


def admd_evidence(climate, admd, x, origins, samples_per_wave):
    """
    Weight (H, n) of the ADMD against the anchored climatological forecast, from backtests.

    ``climate`` and ``admd`` (J, H, n) are the two forecasts from ``origins`` (the final one
    first, then the backtest origins, whose truth is in ``x`` where the lead is inside it).
    :func:`~ship_dmd_forecast.auto_paper.paper_evidence`, the inverse-MSE weight pooled over
    leads; past the longest lead a backtest reaches, the weight of that lead (1 where no
    backtest is scored: the paper's forecast, untested).
    """
    observed, valid = backtest_truth(x, origins[1:], climate.shape[1])   # (J-1, H, .)
    if not valid.any():
        return np.ones(climate.shape[1:])
    weight = paper_evidence(climate, admd, observed, valid, samples_per_wave)
    reach = int(np.flatnonzero(valid.any(axis=(0, 2)))[-1])
    weight[reach + 1:] = weight[reach]
    return weight


class StartupForecaster:
    """
    The paper's ADMD with the climatological band, for the first waves of a history.

    Parameters
    ----------
    samples_per_wave : int
        Samples per encounter wave.
    now : int
        Forecast horizon [waves].
    level : float
        Nominal coverage of :meth:`interval`, in (0, 1).
    paper : PaperSetup, optional
        The paper's ADMD (``niw`` waves of training).

    Attributes
    ----------
    minimum_samples : int
        Samples :meth:`fit` needs: the ADMD's window, ``niw`` waves and its state's history.
    drifting : ndarray of bool, shape (n,)
        After a fit, the variables whose climatology is a random walk
        (:func:`persistent_variables`).
    weight : ndarray, shape (steps, n)
        After a fit, the ADMD's weight in the forecast (:func:`admd_evidence`), the
        anchored climatological forecast's being ``1 - weight``.
    choice : tuple of str
        What forecasts, in words (as ``AutoForecaster.choice``).

    """

    def __init__(self, samples_per_wave=32, now=4, level=0.9, paper=None):
        """Check the arguments; ``ValueError`` on a bad one."""
        self.samples_per_wave = check_int('samples_per_wave', samples_per_wave, 2)
        self.now = check_int('now', now, 1)
        self.steps = self.now * self.samples_per_wave
        if not 0.0 < level < 1.0:
            raise ValueError(f'level = {level} must be in (0, 1)')
        self.level = float(level)
        self.paper = PaperSetup() if paper is None else paper
        self.minimum_samples = (self.paper.niw * self.samples_per_wave
                                + history_length(self.paper.nde, self.paper.nts))
        self.choice = (f"start-up: the paper's ADMD (NIW {self.paper.niw}, NDE "
                       f'{self.paper.nde}, NTS {self.paper.nts}), climatological band',)
        self.drifting = self.weight = None
        self._admd = None
        self._state = None

    def fit(self, snapshots, dt):
        """
        Fit on ``snapshots`` (T, n), oldest first, sampled every ``dt`` [s]; return self.

        Raises
        ------
        ValueError
            On fewer than :attr:`minimum_samples` samples, NaN, inf, or a bad ``dt``.

        """
        x = validated_snapshots(snapshots, dt, 0, batch=False)
        if x.shape[0] < self.minimum_samples:
            raise ValueError(f'snapshots have T = {x.shape[0]} samples; the start-up forecast '
                             f'needs at least {self.minimum_samples}')
        spw, steps = self.samples_per_wave, self.steps
        x = x[-CLIMATE_WAVES * spw:]
        self._admd = ADMD(nde=self.paper.nde, nts=self.paper.nts,
                          stabilize=self.paper.stabilize).fit(x[-self.minimum_samples:], dt)
        self.drifting = persistent_variables(x, steps, spw)
        # the final origin first, then every quarter wave back to the ADMD's first window
        origins = np.arange(x.shape[0], self.minimum_samples - 1, -max(1, spw // 4))
        climate = climatological_forecast(x, origins, steps, self.drifting, x.shape[0])
        admd = self._admd.forecast(steps)[None]
        if origins.size > 1:
            admd = np.concatenate([admd, self.paper.forecasts(x, origins[1:], spw, steps, dt)])
        self.weight = admd_evidence(climate, admd, x, origins, spw)
        forecast = self.weight * admd[0] + (1.0 - self.weight) * climate[0]
        cap = MAX_STEP_RATIO * largest_step(x, origins[:1], spw)
        self._state = {
            'x': x,
            'forecast': slew_limited(forecast[None], x[-1:], cap)[0],
            'climate': climate[0],
            'half': {},
            'library': {},
        }
        return self

    def _fitted(self):
        if self._state is None:
            raise ValueError('the start-up forecaster is not fitted: call fit() first')
        return self._state

    def forecast(self, steps):
        """Forecast the ``steps`` (at most ``now * samples_per_wave``) next samples, (steps, n)."""
        steps = checked_steps(steps, self.steps)
        return self._fitted()['forecast'][:steps].copy()

    def _band(self, steps, level):
        """Return the centre and the climatological half-width, (steps, n) each."""
        state = self._fitted()
        if level not in state['half']:
            x = state['x']
            half = climatological_half_width(
                x, self.steps, self.drifting, level, x.shape[0],
                max(1, self.samples_per_wave // CLIMATE_STARTS_PER_WAVE))
            stationary = ~self.drifting
            half[:, stationary] = np.minimum(half[:, stationary], anchored_half_width(
                x[:, stationary], self.steps, level))
            state['half'][level] = half
        half = state['half'][level][:steps]
        forecast = state['forecast'][:steps]
        return climatological_centre(forecast, state['climate'][:steps], True, half), half

    def interval(self, steps, level=None):
        """
        Return the climatological band ``lo, hi`` (steps, n), moved to hold the forecast.

        Its half-width is the history's climatological one at ``level`` (default the
        constructor's), centred on the climatological forecast moved toward the forecast as
        far as needed to hold it, as ``AutoForecaster.interval`` where its band is capped.
        """
        steps = checked_steps(steps, self.steps)
        level = self.level if level is None else float(level)
        if not 0.0 < level < 1.0:
            raise ValueError(f'level = {level} must be in (0, 1)')
        centre, half = self._band(steps, level)
        forecast = self._fitted()['forecast'][:steps]
        return np.minimum(centre - half, forecast), np.maximum(centre + half, forecast)

    def climatological(self, steps, level=None):
        """Return where the band is climatological: everywhere, (steps, n) of True."""
        steps = checked_steps(steps, self.steps)
        return np.ones((steps, self._fitted()['x'].shape[1]), dtype=bool)

    def sample_paths(self, steps, n, seed=None):
        """
        Draw ``n`` joint paths (n, steps, variables) about the forecast.

        As ``AutoForecaster.sample_paths`` with no backtests: the history's own
        climatological error paths, scaled so that the pointwise 5-95 % quantiles are the
        band. ``ValueError`` where the history holds too few of them (under ``steps`` plus 2
        waves).
        """
        steps = checked_steps(steps, self.steps)
        count = check_int('n', n, 1)
        rng = random_source(seed)
        state = self._fitted()
        if steps not in state['library']:
            x, spw = state['x'], self.samples_per_wave
            if x.shape[0] - steps <= MIN_TRAINING_WAVES * spw:
                raise ValueError(f'{x.shape[0]} samples hold no climatological error path '
                                 f'of {steps} leads')
            none = np.empty((0, steps, x.shape[1]))
            errors, weights = error_library(x, steps, none, none, np.empty(0, dtype=int), spw,
                                            self.drifting, x.shape[0])
            state['library'][steps] = path_library(errors, weights, spw)
        centre, half = self._band(steps, 0.9)
        return draw_paths(centre, half, state['library'][steps], count, rng)

    def modes(self):
        """Return the modal table of the ADMD fitted (see ``ADMD.modes``)."""
        if self._admd is None:
            self._fitted()
        return self._admd.modes()
