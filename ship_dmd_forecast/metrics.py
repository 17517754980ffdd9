# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
Forecast accuracy metrics of the paper's section 4, per variable.

Every function takes a forecast ``x`` and the measured truth ``y`` of shape (..., m, n):
``m`` samples of ``n`` variables, any leading batch axes. It returns one value per variable,
shape (..., n); the paper's averaged metric is the mean over the last axis.

Conventions for degenerate windows: where the truth is constant (``sigma_y = 0``), NRMSE and
NAMMAE are 0 for an exact forecast and ``inf`` otherwise; Pearson R is NaN where either
series is constant (the coefficient is undefined). AAM is always defined.
"""
import numpy as np

#: Relative spread below which a series counts as constant (rounding of a constant).
CONSTANT_TOLERANCE = 1e-12


def is_constant(mean, spread):
    """
    Return where a series of mean ``mean`` and deviation ``spread`` counts as constant.

    The package's one rule (metrics, ADMD's standardisation, the study): the spread is zero
    or at most :data:`CONSTANT_TOLERANCE` of the mean's magnitude, so a rescaled constant
    still counts as constant.

    Parameters
    ----------
    mean, spread : array_like
        Mean and standard deviation of each series, same units.

    Returns
    -------
    ndarray of bool

    """
    return (spread <= CONSTANT_TOLERANCE * np.abs(mean)) | (spread == 0)


def _pair(forecast, truth):
    x = np.asarray(forecast, dtype=float)
    y = np.asarray(truth, dtype=float)
    if x.shape != y.shape:
        raise ValueError(f'forecast shape {x.shape} differs from truth shape {y.shape}')
    if x.ndim < 2 or x.shape[-2] < 2:
        raise ValueError('metrics need arrays of shape (..., m, n) with m >= 2 samples')
    return x, y


def _normalised(error, sigma):
    """Return ``error / sigma`` with 0/0 = 0 and e/0 = inf."""
    with np.errstate(divide='ignore', invalid='ignore'):
        ratio = error / sigma
    return np.where(sigma > 0, ratio, np.where(error == 0, 0.0, np.inf))


def nrmse(forecast, truth):
    """
    Normalised root mean square error, ``sqrt(mean((x - y)^2)) / sigma_y``.

    Parameters
    ----------
    forecast, truth : array_like, shape (..., m, n)
        Predicted and measured values, same units.

    Returns
    -------
    ndarray, shape (..., n)
        NRMSE per variable (0 is perfect), with the population deviation of the truth.

    """
    x, y = _pair(forecast, truth)
    rms = np.sqrt(np.mean((x - y) ** 2, axis=-2))
    return _normalised(rms, y.std(axis=-2))


def pearson_r(forecast, truth):
    """
    Pearson correlation coefficient between forecast and truth, per variable.

    The paper's printed formula squares the deviations, a typo (it would not be bounded by
    one nor change sign); this is the standard coefficient
    ``sum((x - x_mean)(y - y_mean)) / sqrt(sum((x - x_mean)^2) sum((y - y_mean)^2))``.

    Returns
    -------
    ndarray, shape (..., n)
        R in [-1, 1] (1 is perfect); NaN where either series is constant (spread at most
    1e-12 of its magnitude, so a rescaled constant counts as constant).

    """
    x, y = _pair(forecast, truth)
    mean_x = x.mean(axis=-2, keepdims=True)
    mean_y = y.mean(axis=-2, keepdims=True)
    dx = x - mean_x
    dy = y - mean_y
    sxx = np.sum(dx ** 2, axis=-2)
    syy = np.sum(dy ** 2, axis=-2)
    with np.errstate(divide='ignore', invalid='ignore'):
        r = np.sum(dx * dy, axis=-2) / np.sqrt(sxx * syy)
    count = x.shape[-2]
    constant = (is_constant(mean_x[..., 0, :], np.sqrt(sxx / count))
                | is_constant(mean_y[..., 0, :], np.sqrt(syy / count)))
    return np.where(constant, np.nan, np.clip(r, -1.0, 1.0))


def aam(forecast, truth):
    """
    Average angle measure (Hess et al., NSWCCD), per variable.

    ``1 - (4 / pi) sum(d |alpha|) / sum(d)`` with ``d = sqrt(x^2 + y^2)`` and
    ``alpha = arccos(|x + y| / (sqrt(2) d))``: 1 for a perfect forecast, 0 for a forecast
    of zeros, -1 for a sign-flipped one. Samples with ``d = 0`` carry no weight; a window
    where forecast and truth are both identically zero scores 1.

    Returns
    -------
    ndarray, shape (..., n)
        AAM in [-1, 1].

    """
    x, y = _pair(forecast, truth)
    d = np.hypot(x, y)
    # arccos(|x + y| / (sqrt(2) d)) = arctan2(|x - y|, |x + y|), without arccos' loss of
    # precision next to 1 (sin(alpha) = |x - y| / (sqrt(2) d)).
    alpha = np.arctan2(np.abs(x - y), np.abs(x + y))
    weight = np.sum(d, axis=-2)
    with np.errstate(divide='ignore', invalid='ignore'):
        mean_angle = np.where(weight > 0, np.sum(d * alpha, axis=-2) / weight, 0.0)
    return 1.0 - 4.0 / np.pi * mean_angle


def nammae(forecast, truth):
    """
    Normalised average minimum/maximum absolute error (Diez et al. 2022), per variable.

    ``(|min x - min y| + |max x - max y|) / (2 sigma_y)``; 0 is perfect.

    Returns
    -------
    ndarray, shape (..., n)
        NAMMAE per variable.

    """
    x, y = _pair(forecast, truth)
    error = (np.abs(x.min(axis=-2) - y.min(axis=-2))
             + np.abs(x.max(axis=-2) - y.max(axis=-2))) / 2.0
    return _normalised(error, y.std(axis=-2))


#: The four metrics by name; NRMSE and NAMMAE are minimised, R and AAM maximised.
METRICS = {'nrmse': nrmse, 'r': pearson_r, 'aam': aam, 'nammae': nammae}


def all_metrics(forecast, truth):
    """Return ``{'nrmse', 'r', 'aam', 'nammae'}``, each of shape (..., n), per variable."""
    return {name: metric(forecast, truth) for name, metric in METRICS.items()}
