# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
A change of the sea's dynamics, detected on the backtest losses of the incumbent.

:func:`change_origin` looks for a rise of the incumbent's one-wave log loss relative to the
naive forecast over the newest backtest origins, against the older ones: a two-sample
statistic scanned over every split (the likelihood-ratio scan of a mean shift, e.g.
Basseville & Nikiforov 1993, sec. 2.2), with the pooled long-run (Newey-West) standard
deviation of the losses about their segments' means. Relative to the naive forecast, a
change of scale alone (Hs) leaves the loss where it was, and a change of dynamics (course,
period) raises it.
:class:`ship_dmd_forecast.auto.AutoForecaster` then fits again on the history since the change
and keeps that fit where its backtests beat the whole history's on the same origins
(:func:`cut_wins`; ``docs/decisions/skill-v3.md#change-detector``).
"""
import numpy as np

from .auto_calibration import newey_west_variance

#: Standardised rise of the recent origins' mean loss over the older ones' that raises an
#: alarm (``docs/decisions/skill-v3.md#change-detector``).
CHANGE_THRESHOLD = 6.0
#: Smallest rise of the mean log loss (natural log of the mean square error ratio to the
#: naive forecast) that counts: the recent one-wave error at least 1.5 times the older one.
MIN_RISE = float(np.log(1.5))
#: Fewest recent origins of a change (one outlying wave is not a change).
MIN_RECENT = 3
#: Fewest older origins that estimate the loss before a change.
MIN_OLDER = 16
#: Bandwidth of the Newey-West variance of the older losses [origins].
BANDWIDTH = 4


def origin_losses(incumbent, naive, samples_per_wave):
    """
    Return per backtest origin the incumbent's one-wave log loss relative to the naive one.

    Parameters
    ----------
    incumbent, naive : ndarray, shape (J, H, n)
        Backtest errors per origin, lead and variable (``H >= samples_per_wave``).
    samples_per_wave : int
        Samples per wave: the first wave of leads is scored.

    Returns
    -------
    ndarray, shape (J,)
        Mean over the variables of ``log(SSE_incumbent / SSE_naive)`` over the first wave.

    """
    tiny = np.finfo(float).tiny
    first = slice(0, samples_per_wave)
    ours = np.maximum(np.sum(incumbent[:, first] ** 2, axis=1), tiny)
    theirs = np.maximum(np.sum(naive[:, first] ** 2, axis=1), tiny)
    return np.mean(np.log(ours / theirs), axis=1)


def change_statistic(losses):
    """
    Scan every split of ``losses`` (newest first) for a rise of the newest ones.

    Parameters
    ----------
    losses : ndarray, shape (J,)
        Per-origin losses, newest first.

    Returns
    -------
    statistic, rise : ndarray, shape (J,)
        For ``k`` newest origins: ``(mean(newest k) - mean(older)) / (s sqrt(1/k + 1/(J-k)))``
        with ``s`` the long-run standard deviation of the losses about their segment's mean
        (pooled over both segments, Bartlett weights up to :data:`BANDWIDTH`), and the rise
        of the mean itself; ``-inf`` and 0 where ``k < MIN_RECENT`` or fewer than
        :data:`MIN_OLDER` older origins remain.

    """
    losses = np.asarray(losses, dtype=float)
    count = losses.shape[0]
    statistic = np.full(count, -np.inf)
    rise = np.zeros(count)
    for k in range(MIN_RECENT, count - MIN_OLDER + 1):
        recent, older = losses[:k].mean(), losses[k:].mean()
        # about each segment's own mean, in time order: the pooled long-run deviation
        residuals = np.concatenate([losses[:k] - recent, losses[k:] - older])[::-1]
        deviation = np.sqrt(newey_west_variance(residuals, BANDWIDTH) * count)
        rise[k] = recent - older
        if deviation > 0:
            statistic[k] = rise[k] / (deviation * np.sqrt(1.0 / k + 1.0 / (count - k)))
    return statistic, rise


def change_origin(losses, origins):
    """
    Return the oldest backtest origin after a detected change, else None.

    Parameters
    ----------
    losses : ndarray, shape (J,)
        Per-origin losses (:func:`origin_losses`), newest first.
    origins : ndarray of int, shape (J,)
        Their origins [samples], descending.

    Returns
    -------
    int or None
        The oldest origin of the split of the largest statistic, where that statistic
        exceeds :data:`CHANGE_THRESHOLD` and the rise :data:`MIN_RISE`; None without alarm.

    """
    statistic, rise = change_statistic(losses)
    alarm = (statistic > CHANGE_THRESHOLD) & (rise > MIN_RISE)
    if not np.any(alarm):
        return None
    k = int(np.argmax(np.where(alarm, statistic, -np.inf)))
    return int(origins[k - 1])


def cut_wins(full, cut_fit, cut):
    """
    Return whether the fit on the history since a change beats the whole history's fit.

    Parameters
    ----------
    full, cut_fit : tuple of ndarray
        Per fit its backtest origins [samples] (descending, in its own history) and the
        incumbent's one-wave log loss there (:func:`origin_losses` against 1: the log sum of
        squared errors).
    cut : int
        Leading samples the cut fit's history drops.

    Returns
    -------
    bool
        True where the cut fit's mean loss over its origins is below the whole fit's over
        the same origins.

    """
    origins, losses = full
    common = np.isin(origins, cut_fit[0] + cut)
    return bool(np.any(common)) and cut_fit[1].mean() < losses[common].mean()
