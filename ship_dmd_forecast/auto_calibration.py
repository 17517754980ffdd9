# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
Calibration of :class:`ship_dmd_forecast.auto.AutoForecaster`: intervals and error statistics.

:func:`conformal_calibration` turns the backtest residuals of the chosen forecaster into
per-lead scales and sorted, recency-weighted conformal scores per horizon wave;
:func:`conformal_factor` reads the half-width factor of a nominal level from them;
:func:`newey_west_variance` is the long-run variance of a mean of dependent backtest losses,
used by the selection. Reasons and measurements: ``docs/decisions/auto.md``.

Key decisions (each measured there):

* Normalised split conformal intervals (Vovk et al. 2005; Lei et al. 2018) on the backtest
  residuals from origins whose training has at least :data:`CALIBRATION_FRACTION` of the final
  fit's one-step pairs (``docs/decisions/auto.md#intervals``).
* Each score is normalised by the scale of the other origins (leave one origin out), as a
  new residual is by a scale that does not contain it (``#intervals``).
* Origins are weighted by recency, the weight halving every :data:`RECENCY_HALF_LIFE` waves
  (weighted conformal prediction, Barber et al. 2023) (``#recency-weights``).
* The finite-sample rank counts the new forecast as one effective score, a quarter wave of
  leads (:data:`EFFECTIVE_SCORE_LEADS`), not one lead (``#effective-scores``).
* Block-out scales (h-block) were tried and not used (``#block-out-scales``).
"""
import numpy as np

#: Backtest origins calibrate the intervals if their training is at least this fraction of
#: the final fit's.
CALIBRATION_FRACTION = 0.75
#: Fewest backtest origins that calibrate the intervals (the newest ones).
MIN_CALIBRATION_ORIGINS = 8
#: Waves back from the newest calibration origin over which an origin's weight halves.
RECENCY_HALF_LIFE = 8.0
#: Leads, in 32nds of a wave, of one origin's errors that count as one effective score in
#: the finite-sample rank of the intervals (errors of a wave-like signal decorrelate within
#: about a quarter period).
EFFECTIVE_SCORE_LEADS = 8


def newey_west_variance(differences, bandwidth):
    """
    Return the variance of the mean of a dependent series (Newey & West 1987).

    Parameters
    ----------
    differences : ndarray, shape (..., J)
        The series (here: loss differences per backtest origin), in time order.
    bandwidth : int
        Autocovariances up to this lag enter with Bartlett weights ``1 - k / (L + 1)``.

    Returns
    -------
    ndarray, shape (...)
        Long-run variance divided by ``J`` (non-negative by construction).

    """
    count = differences.shape[-1]
    centred = differences - differences.mean(axis=-1, keepdims=True)
    total = np.sum(centred ** 2, axis=-1) / count
    for lag in range(1, min(bandwidth, count - 1) + 1):
        weight = 1.0 - lag / (bandwidth + 1.0)
        total = total + 2.0 * weight * np.sum(centred[..., lag:] * centred[..., :-lag],
                                              axis=-1) / count
    return np.maximum(total, 0.0) / count


def calibration_origins(origins, length, history):
    """
    Return which backtest ``origins`` (descending) calibrate the intervals.

    Those whose training has at least CALIBRATION_FRACTION of the final fit's one-step pairs,
    and at least the newest MIN_CALIBRATION_ORIGINS (a short history has few of the former).
    """
    # training pairs of the all-the-past models at each origin, relative to the final fit
    late = (origins - 1.0 - history) / (length - 1.0 - history) >= CALIBRATION_FRACTION
    return late | (np.arange(len(origins)) < MIN_CALIBRATION_ORIGINS)


def recency_weights(valid, origins, samples_per_wave):
    """
    Weights of backtest origins, halving every RECENCY_HALF_LIFE waves before the newest.

    ``valid`` (J, H, 1) says where origin ``origins[j]`` (descending) is scored at lead ``h``;
    the age counts back from the newest origin scored at that lead. Zero where not valid.
    """
    newest = origins[np.argmax(valid, axis=0)]                           # (H, 1)
    age = (newest[None] - origins[:, None, None]) / samples_per_wave
    return np.where(valid, 0.5 ** (age / RECENCY_HALF_LIFE), 0.0)       # (J, H, 1)


def conformal_calibration(residuals, valid, origins, samples_per_wave, now):
    """
    Per-lead scales and sorted, weighted conformal scores per horizon wave.

    Parameters
    ----------
    residuals : ndarray, shape (J, H, n)
        Backtest residuals of the chosen forecaster from the calibration ``origins``.
    valid : ndarray of bool, shape (J, H, 1)
        Where a residual exists.
    origins : ndarray of int, shape (J,)
        The calibration origins, descending.
    samples_per_wave, now : int
        The grid and the horizon in waves (``H = now samples_per_wave``).

    Returns
    -------
    scale : ndarray, shape (H, n)
        Recency-weighted root mean square residual per lead and variable.
    scores : ndarray, shape (now, n, N)
        Sorted normalised scores per wave and variable (inf where not valid).
    cumulative : ndarray, shape (now, n, N)
        Cumulative weight of the sorted scores.

    """
    spw = samples_per_wave
    tiny = np.finfo(float).tiny
    # the error scale drifts with the sea (docs/decisions/auto.md#recency-weights)
    weight = recency_weights(valid, origins, spw)
    residuals = np.where(valid, residuals, 0.0)
    mass = np.sum(weight, axis=0)                                        # (H, 1)
    total = np.sum(weight * residuals ** 2, axis=0)                      # (H, n)
    scale = np.sqrt(total / np.maximum(mass, tiny))
    # each origin's score is normalised by the scale of the other origins, as a new
    # residual is by a scale that does not contain it (docs/decisions/auto.md#intervals)
    others = np.sqrt(np.maximum(total - weight * residuals ** 2, 0.0)
                     / np.maximum(mass - weight, tiny))
    scores = np.where(valid, np.abs(residuals) / np.where(others > 0, others, 1.0), np.inf)
    shape = (scores.shape[0], now, spw, -1)
    pooled = scores.reshape(shape).transpose(1, 3, 0, 2)
    pooled = pooled.reshape(now, pooled.shape[1], -1)                    # (now, n, N)
    weights = np.broadcast_to(weight, scores.shape).reshape(shape).transpose(1, 3, 0, 2)
    order = np.argsort(pooled, axis=-1, kind='stable')
    return (scale, np.take_along_axis(pooled, order, axis=-1),
            np.cumsum(np.take_along_axis(weights.reshape(pooled.shape), order, axis=-1),
                      axis=-1))


def conformal_factor(scores, cumulative, level, block=1.0):
    """
    Half-width factor per wave and variable, (now, n): the weighted conformal quantile.

    The smallest score whose cumulative weight reaches ``level (W + block)``: the new
    forecast counts as ``block`` more scores with the newest origin's weight, 1 (the
    finite-sample rank of Barber et al. 2023; ``block`` > 1 when neighbouring leads of one
    origin are one effective score); inf where there is none.
    """
    needed = level * (cumulative[..., -1] + block)                       # (now, n)
    index = np.sum(cumulative < needed[..., None], axis=-1)
    usable = index < scores.shape[-1]
    return np.where(usable, np.take_along_axis(
        scores, np.minimum(index, scores.shape[-1] - 1)[..., None], axis=-1)[..., 0], np.inf)
