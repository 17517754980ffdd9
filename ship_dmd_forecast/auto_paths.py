# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
Joint scenario paths of :class:`ship_dmd_forecast.auto.AutoForecaster`.

Scenario paths are the point forecast plus a Gaussian multiplier bootstrap of the
recency-weighted backtest error paths (joint over leads and variables), each multiplied by
the first-wave scale of one backtest origin's errors (a Gaussian scale mixture: calm and
rough windows), scaled per lead so their 5-95 % quantiles are the 90 % interval. Where too
few backtest paths cover the horizon, the history's own climatological error paths stand in.
Reasons and measurements: ``docs/decisions/auto.md#scenario-paths`` and ``#scale-mixture``.
"""
import numpy as np
from scipy.special import ndtr, ndtri

from .auto_calibration import RECENCY_HALF_LIFE
from .auto_climatology import climatological_forecast
from .auto_selection import MIN_TRAINING_WAVES
from .validation import check_int

#: Fewest complete backtest error paths for :func:`scenario_paths` to use them; fewer: the
#: history's own climatological error paths.
MIN_ERROR_PATHS = 3
#: The standard normal quantile of 0.95: a centred Gaussian's 5-95 % range is +-1.645 sd.
NORMAL_95 = 1.6448536269514722


def random_source(seed):
    """
    Return the generator of ``seed``, or raise ``ValueError`` for a bad one.

    ``seed`` is None, an int >= 0 or a :class:`numpy.random.Generator`.
    """
    if isinstance(seed, (bool, float)):
        raise ValueError(f'seed must be None, an int or a numpy Generator, got {seed!r}')
    try:
        return np.random.default_rng(seed)
    except (TypeError, ValueError) as error:
        raise ValueError(f'seed must be None, an int >= 0 or a numpy Generator, '
                         f'got {seed!r}') from error


def error_library(x, steps, error_paths, path_scale, error_origins, samples_per_wave,
                  drifting, climate_window):
    """
    Return the error paths over ``steps`` leads that scenarios draw on, and their weights.

    Parameters
    ----------
    x : ndarray, shape (T, n)
        The fitted history.
    steps : int
        Leads (samples).
    error_paths, path_scale : ndarray, shape (J, H, n)
        The backtest error paths (NaN where a lead is past the history) and their origins'
        local scale, which the band multiplies back.
    error_origins : ndarray of int, shape (J,)
        The paths' origins (samples).
    samples_per_wave : int
        Samples per encounter wave.
    drifting : ndarray of bool, shape (n,)
        The variables whose naive forecast is the last value.
    climate_window : int
        Samples of recent history that define the climatology.

    Returns
    -------
    errors : ndarray, shape (J', steps, n)
        The complete backtest paths divided by their local scale, with recency weights; or,
        with fewer than :data:`MIN_ERROR_PATHS` of them, the climatological forecast's
        errors over the history itself, with equal weights.
    weights : ndarray, shape (J',)

    """
    steps = check_int('steps', steps, 1)
    complete = ~np.any(np.isnan(error_paths[:, :steps]), axis=(1, 2))
    if np.count_nonzero(complete) >= MIN_ERROR_PATHS:
        origins = error_origins[complete]
        age = (origins.max() - origins) / samples_per_wave
        return (error_paths[complete, :steps] / path_scale[complete, :steps],
                0.5 ** (age / RECENCY_HALF_LIFE))
    stride = max(1, samples_per_wave // 4)
    starts = np.arange(x.shape[0] - steps, MIN_TRAINING_WAVES * samples_per_wave, -stride)
    truth = x[starts[:, None] + np.arange(steps)]
    return (truth - climatological_forecast(x, starts, steps, drifting, climate_window),
            np.ones(len(starts)))


def mixture_quantile(scales, weights, level):
    """
    Return the symmetric ``level`` quantiles of Gaussian scale mixtures.

    Parameters
    ----------
    scales : ndarray, shape (J, m)
        Non-negative standard deviations of the centred normal components of ``m`` mixtures.
    weights : ndarray, shape (J,)
        The components' probabilities (non-negative, summing to 1), shared by the mixtures.
    level : float
        Central probability in (0, 1).

    Returns
    -------
    ndarray, shape (m,)
        ``q`` with ``sum_j weights_j (2 Phi(q / scales_j) - 1) = level`` (a component of
        scale 0 is a point mass at 0), by bisection to double precision; ``nan`` where that
        mass is ``level`` or more.

    """
    positive = scales > 0
    safe = np.where(positive, scales, 1.0)
    # at the normal quantile times the largest scale every component holds at least level
    low, high = np.zeros(scales.shape[1]), ndtri((1 + level) / 2) * scales.max(axis=0)
    for _ in range(53):                 # halves the bracket to its double-precision spacing
        middle = (low + high) / 2
        inside = np.where(positive, 2 * ndtr(middle / safe) - 1, 1.0)
        below = weights @ inside < level
        low, high = np.where(below, middle, low), np.where(below, high, middle)
    return np.where(weights @ ~positive >= level, np.nan, (low + high) / 2)


def scenario_paths(forecast, half_width, errors, weights, count, rng, scale_leads):
    """
    Joint forecast paths: a Gaussian scale mixture from the error paths.

    Parameters
    ----------
    forecast, half_width : ndarray, shape (H, n)
        The point forecast and the half-width of its 90 % band (finite).
    errors : ndarray, shape (J, H, n)
        Complete error paths (backtest residuals, or climatological error paths).
    weights : ndarray, shape (J,)
        Non-negative weights of the paths (recency).
    count : int
        Number of paths.
    rng : numpy.random.Generator
        The random source.
    scale_leads : int
        Leads (samples) from the origin over which an error path's own scale is measured
        (the forecaster passes one wave).

    Returns
    -------
    ndarray, shape (count, H, n)
        ``forecast + half_width / q * s_J * sum_j g_j sqrt(w_j / W) z_j`` with ``z_j`` the
        error paths divided by their weighted root mean square per lead and variable, ``g``
        independent standard normal multipliers, ``J`` one path drawn with probability
        ``w_J / W`` per scenario and ``s_J`` its root mean square over the first
        ``scale_leads`` leads per variable (weighted mean square 1): a Gaussian process whose
        covariance over leads is the weighted second moment of the error paths, times the
        scale of one origin's errors. ``q`` is the 0.9 quantile of that scale mixture of
        normals (:func:`mixture_quantile`), so the 5-95 % quantiles are the band.

    """
    return draw_paths(forecast, half_width, path_library(errors, weights, scale_leads), count,
                      rng)


def path_library(errors, weights, scale_leads):
    """
    Return what :func:`scenario_paths` computes from the error paths alone.

    Parameters
    ----------
    errors, weights, scale_leads
        As :func:`scenario_paths`.

    Returns
    -------
    tuple
        The paths' probabilities (J,), the normalised paths (J, H * n), the scales of the
        mixture (J, n) and its 0.9 quantile (n,), for :func:`draw_paths`.

    """
    share = weights / weights.sum()
    rms = np.sqrt(np.einsum('j,jhn->hn', share, errors ** 2))
    normalised = errors / np.where(rms > 0, rms, 1.0)
    own = np.sqrt(np.mean(normalised[:, :scale_leads] ** 2, axis=1))
    scale = own / np.sqrt(share @ own ** 2).clip(min=np.finfo(float).tiny)
    quantile = mixture_quantile(scale, share, 0.9)
    # a variable without errors, or mostly without: the Gaussian of the band's width
    gaussian = ~np.isfinite(quantile)
    scale[:, gaussian], quantile[gaussian] = 1.0, NORMAL_95
    return share, normalised.reshape(len(share), -1), scale, quantile


def draw_paths(forecast, half_width, library, count, rng):
    """
    Draw ``count`` paths of :func:`scenario_paths` from its :func:`path_library`.

    Parameters
    ----------
    forecast, half_width : ndarray, shape (H, n)
        As :func:`scenario_paths`.
    library : tuple
        :func:`path_library` of the error paths.
    count : int
        Number of paths.
    rng : numpy.random.Generator
        The random source (the multipliers first, then the scale of each path).

    Returns
    -------
    ndarray, shape (count, H, n)

    """
    share, normalised, scale, quantile = library
    multipliers = rng.standard_normal((count, len(share))) * np.sqrt(share)
    # one matrix product (BLAS) over the paths j; in place: the paths are the largest array
    paths = (multipliers @ normalised).reshape((count,) + forecast.shape)
    drawn = scale[rng.choice(len(share), count, p=share)]
    paths *= drawn[:, None, :] * (half_width / quantile)
    paths += forecast
    return paths
