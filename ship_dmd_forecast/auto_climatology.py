# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
Forecasts fit for a controller: climatology, smooth hand-overs and bounded steps.

The helpers that make :class:`ship_dmd_forecast.auto.AutoForecaster` usable from the first
forecast on (issue 22): the climatological reference forecast and band of a history
(:func:`climatological_forecast`, :func:`climatological_half_width`), per-lead weights that
blend hand-overs smoothly (:func:`smooth_lead_weights`, :func:`no_skill_weight`), the step
bound (:func:`largest_step`, :func:`slew_limited`); the joint scenario paths are in
:mod:`ship_dmd_forecast.auto_paths`. Reasons and measurements:
``docs/decisions/auto.md#short-history``.

Key decisions (each measured there):

* The climatology is that of the last :data:`CLIMATE_WAVES` waves of the history. The
  climatological forecast of a stationary variable is their mean, anchored on the last
  observation by their autocorrelation, ``mu + r(h) (x_T - mu)`` (the best linear forecast
  from the last value alone); its band is a quantile of ``|x - mu|``, at ``level`` raised
  by the finite-sample rank of the window's effective size (:func:`effective_size`): a
  prediction interval for a new observation, not the in-sample quantile of a short,
  autocorrelated window (which under-covers).
* A drifting variable (a position: its naive forecast is the last value) has a random walk
  as its climatology: the last value, with the ``level`` quantile of the window's ``h``-step
  changes as band.
* Where no backtest calibrates a band, the models have shown no skill and the forecast hands
  over to the climatological one; the band never exceeds the climatological band, and where
  it is that band it is centred on the climatological forecast, moved to hold the forecast.
* Hand-overs between models at horizon-wave boundaries are blended over
  :data:`BLEND_LEADS` leads on either side; a final slew limit keeps every forecast step
  within :data:`MAX_STEP_RATIO` times the largest step of the last :data:`STEP_WAVES` waves.
"""
import numpy as np

#: Largest forecast step, in units of the largest step of the recent history.
MAX_STEP_RATIO = 3.0
#: Waves of history whose largest step bounds the forecast steps.
STEP_WAVES = 8
#: Leads on either side, in 32nds of a wave, over which a hand-over is blended.
BLEND_LEADS = 8
#: Waves of recent history that define the climatology (all of it if shorter): the node's
#: default history; a shorter window followed the sea faster but covered less.
CLIMATE_WAVES = 64
#: Starts per wave of the h-step changes that give a drifting variable's band: changes from
#: starts an eighth of a wave apart overlap almost wholly, so every start adds cost, not data.
CLIMATE_STARTS_PER_WAVE = 8


def largest_step(x, origins, samples_per_wave):
    """Largest ``|x[t+1] - x[t]|`` over the last STEP_WAVES waves before each origin, (J, n)."""
    window = STEP_WAVES * samples_per_wave
    steps = np.abs(np.diff(x, axis=0))
    return np.stack([steps[max(0, o - 1 - window):o - 1].max(axis=0) for o in origins])


def slew_limited(forecasts, last, cap):
    """
    Limit every step of ``forecasts`` (B, H, n), from ``last`` (B, n), to ``cap`` (B, n).

    A slew-rate limiter: the limited forecast follows the forecast as fast as the cap allows
    and coincides with it wherever no step of the forecast exceeds the cap.
    """
    if np.all(np.abs(np.diff(forecasts, axis=1, prepend=last[:, None])) <= cap[:, None]):
        return forecasts
    out = np.empty_like(forecasts)
    previous = last
    for lead in range(forecasts.shape[1]):
        previous = previous + np.clip(forecasts[:, lead] - previous, -cap, cap)
        out[:, lead] = previous
    return out


def smooth_lead_weights(choice, rows, radius):
    """
    Per-lead weights (rows, H, n) of a per-lead choice (H, n), averaged over ``radius`` leads.

    The moving average of the one-hot choice on either side (edges held): convex, exactly
    one-hot where the choice does not change within ``radius``, and linear across a change.
    """
    onehot = (np.arange(rows)[:, None, None] == choice[None]).astype(float)
    padded = np.concatenate([np.repeat(onehot[:, :1], radius, axis=1), onehot,
                             np.repeat(onehot[:, -1:], radius, axis=1)], axis=1)
    cumulative = np.cumsum(padded, axis=1)
    cumulative = np.concatenate([np.zeros_like(cumulative[:, :1]), cumulative], axis=1)
    width = 2 * radius + 1
    leads = choice.shape[0]
    return (cumulative[:, width:width + leads] - cumulative[:, :leads]) / width


def no_skill_weight(calibrated, radius):
    """
    Weight (H, n) of the climatological forecast: 1 where no backtest calibrates the band.

    ``calibrated`` (H, n) says where the backtests are enough for a conformal band: the
    models have shown skill only there. The weight is averaged over the ``2 radius`` leads
    before each lead, so that the hand-over to climatology is smooth in the lead.
    """
    raw = np.where(calibrated, 0.0, 1.0)
    width = 2 * radius + 1
    padded = np.concatenate([np.repeat(raw[:1], width - 1, axis=0), raw])
    cumulative = np.concatenate([np.zeros_like(raw[:1]), np.cumsum(padded, axis=0)])
    return (cumulative[width:] - cumulative[:-width]) / width


def _autocovariance(centred, lags, axis):
    """Return the sums of lagged products (T times the biased autocovariance), lags 0..lags."""
    count = centred.shape[axis]
    size = 1 << int(np.ceil(np.log2(2 * count)))          # zero-padded: no wrap-around
    spectrum = np.fft.rfft(centred, n=size, axis=axis)
    return np.fft.irfft(np.abs(spectrum) ** 2, n=size, axis=axis).take(
        np.arange(lags + 1), axis=axis)


def _recent(x, origins, window):
    """Return the last ``window`` samples before every origin (J, L, n), mask and counts."""
    counts = np.minimum(origins, window)
    index = (origins - counts)[:, None] + np.arange(int(counts.max()))
    inside = np.arange(int(counts.max()))[None, :] < counts[:, None]
    return (np.where(inside[..., None], x[np.minimum(index, x.shape[0] - 1)], 0.0),
            inside[..., None], counts)


def climatological_forecast(x, origins, steps, drifting, window):
    """
    Return the climatological forecast from every origin (the model knows ``x[:o]``).

    The climatology is that of the last ``window`` samples before the origin. Stationary
    variables: ``mu + r(h) (x[o-1] - mu)`` with their mean ``mu`` and (biased) sample
    autocorrelation ``r``; drifting ones: the last value ``x[o-1]`` (a random walk, as the
    naive forecast). Both start at the last observation and are smooth in the lead;
    (J, H, n).
    """
    last = x[origins - 1]
    walk = np.repeat(last[:, None], steps, axis=1)
    if np.all(drifting):
        return walk
    stationary = ~np.asarray(drifting, dtype=bool)    # the autocorrelation of these only
    segments, inside, counts = _recent(x[:, stationary], origins, window)
    means = segments.sum(axis=1) / counts[:, None]
    centred = np.where(inside, segments - means[:, None], 0.0)
    covariance = _autocovariance(centred, steps, axis=1)
    zero = covariance[:, :1]
    correlation = np.clip(covariance[:, 1:] / np.where(zero > 0, zero, 1.0), -1.0, 1.0)
    walk[..., stationary] = (means[:, None] + correlation
                             * (last[:, stationary] - means)[:, None])
    return walk


def linear_quantile(values, level):
    """
    Return the ``level`` quantile of ``values`` along the last axis, as ``np.quantile``.

    The default (``'linear'``, Hyndman and Fan's definition 7) quantile: the order
    statistics ``k = floor((S - 1) level)`` and ``k + 1`` of the ``S`` values, interpolated
    with weight ``g = (S - 1) level - k`` as ``a + (b - a) g`` (from the upper one,
    ``b - (b - a) (1 - g)``, where ``g >= 0.5``), so that the result is the one of
    ``np.quantile(values, level, axis=-1)`` bit for bit for finite values. One selection
    (``np.partition``) per lane, contiguous along the last axis, instead of
    ``np.quantile``'s move of the axis to the front and selection of four order statistics.
    """
    values = np.ascontiguousarray(values)
    count = values.shape[-1]
    virtual = (count - 1) * level
    lower = min(int(np.floor(virtual)), count - 1)
    weight = virtual - lower
    ordered = np.partition(values, lower, axis=-1)
    below = ordered[..., lower]
    above = ordered[..., lower + 1:].min(axis=-1) if lower + 1 < count else below
    difference = above - below
    if weight >= 0.5:
        return above - difference * (1 - weight)
    return below + difference * weight


def effective_size(x, lags):
    """
    Return the effective number of independent samples (n,) of ``x`` (T, n) for its spread.

    Bayley and Hammersley's (1946) effective size for the variance: the number of
    independent samples whose sample variance is as precise as that of the autocorrelated
    series, ``T / (1 + 2 sum_{k=1}^{K} (1 - k / T) r_k^2)``, with the (biased) sample
    autocorrelation ``r_k`` of each column truncated at ``K = min(lags, T - 1)`` (a
    truncated lag window). ``T`` for white noise, near ``T (1 - phi^2) / (1 + phi^2)`` for
    an AR(1) process; ``T`` for a constant column.

    Parameters
    ----------
    x : ndarray, shape (T, n)
        The series, a sample per row, in any units.
    lags : int
        Largest lag of the sum, in samples.

    Returns
    -------
    ndarray, shape (n,)
        Effective size, in samples, in ``[T / (1 + 2 K), T]``.

    """
    count = x.shape[0]
    lags = min(int(lags), count - 1)
    covariance = _autocovariance(x - x.mean(axis=0), lags, axis=0)
    zero = covariance[:1]
    correlation = covariance[1:] / np.where(zero > 0, zero, np.inf)
    taper = 1.0 - np.arange(1, lags + 1)[:, None] / count
    return count / (1.0 + 2.0 * np.sum(taper * correlation ** 2, axis=0))


def climatological_half_width(x, steps, drifting, level, window, start_stride=1):
    """
    Half-width (H, n) of the climatological band of the last ``window`` samples of ``x``.

    Stationary variables: the same at every lead, the quantile of ``|x - mean|`` at ``level
    (1 + 1 / m)`` (at most 1), with the window's effective size ``m``
    (:func:`effective_size` with the autocorrelation to ``steps`` lags): the finite-sample
    rank of a prediction interval, the new observation counted as one of ``m + 1``
    exchangeable effective samples (Vovk, Gammerman & Shafer 2005; Barber, Candes, Ramdas &
    Tibshirani 2023 with the new point at its effective size), where the plain in-sample
    quantile of a short, autocorrelated window under-covers a new observation; it tends to
    the ``level`` quantile as the window grows (docs/decisions/auto.md#climatological-rank).
    Drifting ones: the ``level`` quantile of the ``h``-step changes ``|x[t+h] - x[t]|`` per
    lead ``h``, from the same starts ``t`` for every lead: every ``start_stride``-th of all
    the window allows, counted back from the newest.

    Parameters
    ----------
    x : ndarray, shape (T, n)
        History, a sample per row, in the units of the variables.
    steps : int
        Leads H, in samples.
    drifting : ndarray of bool, shape (n,)
        The variables whose climatology is a random walk.
    level : float
        Nominal coverage in (0, 1).
    window : int
        Samples of recent history that define the climatology.
    start_stride : int, optional
        Samples between the starts of the ``h``-step changes.

    Returns
    -------
    ndarray, shape (H, n)
        Half-width, in the units of the variables.

    """
    x = x[-window:]
    deviations = np.abs(x - x.mean(axis=0)).T
    raised = np.minimum(1.0, level * (1.0 + 1.0 / effective_size(x, steps)))
    half = np.broadcast_to([linear_quantile(deviation, rank)
                            for deviation, rank in zip(deviations, raised)],
                           (steps, x.shape[1])).copy()
    if np.any(drifting):
        starts = np.arange(max(1, x.shape[0] - steps) - 1, -1, -start_stride)[::-1]
        reach = min(steps, x.shape[0] - 1)         # longer leads: the change over the window
        # the drifting columns only, each contiguous over time; moved[d, h - 1, j] is
        # positions[d, starts[j] + h], h = 1..reach, a strided view, not a gather
        positions = np.ascontiguousarray(x[:, drifting].T)                      # (d, T)
        windows = np.lib.stride_tricks.sliding_window_view(
            positions[:, starts[0]:], starts[-1] - starts[0] + 1, axis=1)
        moved = windows[:, 1:reach + 1, ::start_stride]                         # (d, L, S)
        changes = np.empty(moved.shape)
        np.abs(np.subtract(moved, positions[:, None, starts], out=changes), out=changes)
        lead = np.minimum(np.arange(steps), reach - 1)
        half[:, drifting] = linear_quantile(changes, level)[:, lead].T
    return half


def climatological_centre(forecast, climate, capped, half_width):
    """
    Return the centre (H, n) of the band.

    The forecast, or where ``capped`` the climatological forecast moved toward the forecast
    until it is at most ``half_width`` away (so that the band still holds the forecast).
    """
    return np.where(capped, np.clip(climate, forecast - half_width, forecast + half_width),
                    forecast)
