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
* The band scales with the local amplitude at the origin, the root mean square deviation of
  the last :data:`LOCAL_WAVES` waves from their mean relative to its mean square over the
  calibration origins, raised per variable to the exponent of :data:`LOCAL_EXPONENTS` with
  the lowest backtest interval score, in the first horizon wave (``#local-amplitude``).
* The half-width factor of a variable is at least that of the normalised scores of all
  variables pooled (:func:`pooled_factor`): at short history a variable's own few scores
  understate the tail (``#short-history-pooled-factor``).
* The scale of a lead scored at only some calibration origins (the older ones) is corrected
  by the first wave's root mean square over all origins against over those
  (:func:`subset_ratio`, a ratio estimator) (``#short-history-pooled-factor``).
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
#: Waves before an origin whose deviation from their own mean is its local amplitude.
LOCAL_WAVES = 2
#: Exponents of the local amplitude ratio that scale the band, chosen per horizon wave and
#: variable by the backtests (0: the band does not follow the local amplitude).
LOCAL_EXPONENTS = (0.0, 0.25, 0.5, 0.75, 1.0)
#: Horizon waves whose band follows the local amplitude: from the second wave on the band is
#: mostly capped at the climatological one, so a local scale could only narrow it in a calm
#: spell, not widen it in a rough one (measured: coverage lost at NOW 2-4).
LOCAL_HORIZON_WAVES = 1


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


def _scales(residuals, valid, origins, samples_per_wave):
    """
    Recency weights (J, H, 1), the weighted RMS scale (H, n) and each origin's leave-out one.

    The residuals are zero where not valid; the last, (J, H, n), is the scale of the other
    origins, as a new residual is normalised by a scale that does not contain it
    (docs/decisions/auto.md#intervals).
    """
    tiny = np.finfo(float).tiny
    # the error scale drifts with the sea (docs/decisions/auto.md#recency-weights)
    weight = recency_weights(valid, origins, samples_per_wave)
    mass = np.sum(weight, axis=0)                                        # (H, 1)
    total = np.sum(weight * residuals ** 2, axis=0)                      # (H, n)
    others = np.sqrt(np.maximum(total - weight * residuals ** 2, 0.0)
                     / np.maximum(mass - weight, tiny))
    return weight, np.sqrt(total / np.maximum(mass, tiny)), others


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
    residuals = np.where(valid, residuals, 0.0)
    weight, scale, others = _scales(residuals, valid, origins, spw)
    scores = np.where(valid, np.abs(residuals) / np.where(others > 0, others, 1.0), np.inf)
    shape = (scores.shape[0], now, spw, -1)
    pooled = scores.reshape(shape).transpose(1, 3, 0, 2)
    pooled = pooled.reshape(now, pooled.shape[1], -1)                    # (now, n, N)
    weights = np.broadcast_to(weight, scores.shape).reshape(shape).transpose(1, 3, 0, 2)
    order = np.argsort(pooled, axis=-1, kind='stable')
    return (scale, np.take_along_axis(pooled, order, axis=-1),
            np.cumsum(np.take_along_axis(weights.reshape(pooled.shape), order, axis=-1),
                      axis=-1))


def local_amplitude(x, origins, window):
    """
    Root mean square deviation of the last ``window`` samples before each origin from their mean.

    ``x`` (T, n) is the history, ``origins`` (J,) the samples known at each origin; (J, n).
    """
    return np.stack([x[max(0, o - window):o].std(axis=0) for o in origins])


def local_ratio(amplitude, reference):
    """Return ``amplitude / reference`` (J, n), 1 where either is not positive (no scale)."""
    usable = (amplitude > 0) & (reference > 0)
    return np.where(usable, amplitude / np.where(usable, reference, 1.0), 1.0)


def local_calibration(residuals, valid, origins, ratio, samples_per_wave, now, level, block,
                      cap):
    """
    Calibrate the band on residuals divided by a power of the local amplitude ratio.

    For every exponent ``p`` of :data:`LOCAL_EXPONENTS` the residuals of origin ``j`` are
    divided by ``ratio[j] ** p`` and calibrated (:func:`conformal_calibration`). Each origin
    scores the band it would have had, from the scale of the other origins and capped at
    ``cap`` as the band is, by the interval score (Gneiting & Raftery 2007: width plus
    ``2 / (1 - level)`` times the miss). In the first :data:`LOCAL_HORIZON_WAVES` horizon
    waves, per wave and variable, the exponent of the lowest recency-weighted score is kept
    (the first, 0, where none gives a finite band); later waves keep exponent 0.

    Parameters
    ----------
    residuals, valid, origins, samples_per_wave, now
        As :func:`conformal_calibration`.
    ratio : ndarray, shape (J, n)
        Local amplitude ratio at every origin (:func:`local_ratio`).
    level, block : float
        Nominal coverage and the finite-sample block of :func:`conformal_factor`.
    cap : ndarray, shape (H, n)
        The largest half-width (the climatological one at ``level``).

    Returns
    -------
    exponent : ndarray, shape (now, n)
        The exponent chosen.
    scale, scores, cumulative
        As :func:`conformal_calibration`, of the chosen normalised residuals.

    """
    spw = samples_per_wave
    residuals = np.where(valid, residuals, 0.0)
    exponents = np.asarray(LOCAL_EXPONENTS)
    calibrations, losses = [], []
    for p in exponents:
        local = ratio[:, None] ** p                                      # (J, 1, n)
        normalised = residuals / local
        calibration = conformal_calibration(normalised, valid, origins, spw, now)
        factor = np.repeat(conformal_factor(*calibration[1:], level, block), spw, axis=0)
        weight, _, others = _scales(normalised, valid, origins, spw)
        with np.errstate(invalid='ignore'):          # inf * 0 (a constant channel)
            half = np.minimum(factor * others * local, cap)              # (J, H, n)
            loss = weight * (2.0 * half + 2.0 / (1.0 - level)
                             * np.maximum(np.abs(residuals) - half, 0.0))
        loss = np.sum(loss, axis=0).reshape(now, spw, -1).sum(axis=1)   # (now, n)
        calibrations.append(calibration)
        losses.append(np.where(np.isnan(loss), np.inf, loss))
    exponent = np.argmin(np.stack(losses), axis=0)                       # first if all inf
    exponent[LOCAL_HORIZON_WAVES:] = 0
    pick = exponent[None, ..., None]
    scale = np.stack([c[0] for c in calibrations])                       # (P, H, n)
    lead = np.repeat(exponent, spw, axis=0)[None]
    return (exponents[exponent], np.take_along_axis(scale, lead, axis=0)[0],
            *(np.take_along_axis(np.stack([c[k] for c in calibrations]),
                                 np.broadcast_to(pick, (1,) + calibrations[0][k].shape),
                                 axis=0)[0] for k in (1, 2)))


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


def pooled_factor(scores, cumulative, level, block=1.0):
    """
    Half-width factor per wave and variable, (now, n): at least the variables' pooled one.

    The larger of the variable's own :func:`conformal_factor` and that of the normalised
    scores of all variables with a scale pooled per wave (a constant channel, all scores 0,
    is left out), where the new forecast counts as ``block`` scores per pooled variable, as
    in each variable's own rank. The scores are normalised, so the pool shares their tail;
    at short history a variable's own few scores understate it
    (``docs/decisions/auto.md#short-history-pooled-factor``). Inf where the own factor is.

    Parameters
    ----------
    scores, cumulative : ndarray, shape (now, n, N)
        Sorted scores per wave and variable and their cumulative weights
        (:func:`conformal_calibration`).
    level : float
        Nominal coverage in (0, 1).
    block : float
        Scores of the newest origin's weight that the new forecast counts as, per variable.

    Returns
    -------
    ndarray, shape (now, n)
        The half-width factor, in units of the scale.

    """
    own = conformal_factor(scores, cumulative, level, block)
    now = scores.shape[0]
    scaled = np.any(np.isfinite(scores) & (scores > 0), axis=-1)        # (now, n)
    weights = np.diff(cumulative, axis=-1, prepend=0.0) * scaled[..., None]
    flat = scores.reshape(now, 1, -1)
    order = np.argsort(flat, axis=-1, kind='stable')
    pooled = conformal_factor(
        np.take_along_axis(flat, order, axis=-1),
        np.cumsum(np.take_along_axis(weights.reshape(now, 1, -1), order, axis=-1), axis=-1),
        level, block * np.maximum(np.sum(scaled, axis=-1), 1)[:, None])
    return np.maximum(own, pooled)


def subset_ratio(residuals, valid, origins, samples_per_wave):
    """
    Ratio estimator of the scale of each lead from the origins scored there, (H, n).

    A late lead is scored only at the older calibration origins, so its scale is that of a
    subset. Every origin is scored over the first horizon wave: the ratio of the
    recency-weighted mean square there over all origins to the same over the origins scored
    at lead ``h`` (with the weights of lead ``h``), square-rooted, corrects the scale of lead
    ``h`` for which origins it saw (1 in the first wave, where all are;
    ``docs/decisions/auto.md#short-history-pooled-factor``).

    Parameters
    ----------
    residuals : ndarray, shape (J, H, n)
        Backtest residuals of the calibration ``origins`` (zero where not valid).
    valid : ndarray of bool, shape (J, H, 1)
        Where a residual exists.
    origins : ndarray of int, shape (J,)
        The calibration origins, descending.
    samples_per_wave : int
        Samples per wave (the first wave's leads).

    Returns
    -------
    ndarray, shape (H, n)
        The factor of the scale; 1 where a mean square is not positive.

    """
    tiny = np.finfo(float).tiny
    spw = samples_per_wave
    weight = recency_weights(valid, origins, spw)[..., 0]                 # (J, H)
    square = np.mean(np.where(valid[:, :spw], residuals[:, :spw], 0.0) ** 2, axis=1)  # (J, n)
    first = weight[:, :spw].mean(axis=1)                                  # (J,)
    full = first @ square / max(first.sum(), tiny)                        # (n,)
    subset = weight.T @ square / np.maximum(weight.sum(axis=0), tiny)[:, None]      # (H, n)
    usable = (full > 0) & (subset > 0)
    return np.where(usable, np.sqrt(full / np.where(usable, subset, 1.0)), 1.0)
