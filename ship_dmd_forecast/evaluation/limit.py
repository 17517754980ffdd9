# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
The linear limit of a record: one long-memory VAR fitted on its first half (NOT causal).

:func:`fit_limit` fits one least-squares VAR with lags 0..64 step 2 (two waves of memory at
32 samples per wave, :data:`LIMIT_MODEL`) on the whole first half of a stationary record;
:func:`limit_forecasts` forecasts with that one model from every origin of the second half.
It knows half the record, so it is a yardstick of what a linear predictor can reach on
that sea, not a forecaster a node could run: origins in the first half (in-sample) get NaN.
Measurements and the reasons: ``docs/decisions/skill-v3.md``.
"""
import numpy as np

from ..auto_selection import Candidate
from ..baselines import lag_rows, recursive_forecast, solve_lagged

#: The limit's lag layout: lags 0..64 step 2 at 32 samples per wave (scaled to the grid).
LIMIT_MODEL = Candidate(nts=32, lag_stride=2)
#: Fewest training rows per regressor for a limit: below it the fit itself is noisy and the
#: record counts as too short for one.
MIN_ROWS_PER_REGRESSOR = 10


def limit_lags(samples_per_wave):
    """Return the limit's lags [samples] on a grid of ``samples_per_wave``."""
    return np.arange(LIMIT_MODEL.nts + 1) * LIMIT_MODEL.stride(samples_per_wave)


def fit_limit(values, samples_per_wave):
    """
    Fit the limit VAR on the first half of a record.

    Parameters
    ----------
    values : ndarray, shape (K, n)
        The whole record on the grid, physical units.
    samples_per_wave : int
        Grid samples per encounter wave.

    Returns
    -------
    ndarray, shape (1 + n (nts + 1), n) or None
        Coefficients in the :func:`ship_dmd_forecast.baselines.solve_lagged` layout, or None
        if the first half has fewer than :data:`MIN_ROWS_PER_REGRESSOR` rows per regressor.

    """
    values = np.asarray(values, dtype=float)
    lags = limit_lags(samples_per_wave)
    n = values.shape[1]
    rows = lag_rows(values[:values.shape[0] // 2], lags)
    if rows.shape[0] < MIN_ROWS_PER_REGRESSOR * (1 + n * len(lags)):
        return None
    return solve_lagged(rows.T @ rows, n, LIMIT_MODEL.ridge)


def limit_forecasts(values, origins, steps, samples_per_wave, coefficients=None):
    """
    Forecast ``steps`` samples from every origin with the first-half limit VAR.

    Parameters
    ----------
    values : ndarray, shape (K, n)
        The whole record.
    origins : ndarray of int, shape (B,)
        Index of the first forecast sample of every window.
    steps : int
        Samples to forecast.
    samples_per_wave : int
        Grid samples per encounter wave.
    coefficients : ndarray, optional
        A fit from :func:`fit_limit` of the same record (default: fitted here).

    Returns
    -------
    ndarray, shape (B, steps, n)
        Forecasts; NaN from origins in the first half (the fit saw them) or everywhere if
        the record is too short (:func:`fit_limit` returns None).

    """
    values = np.asarray(values, dtype=float)
    origins = np.asarray(origins, dtype=int)
    if coefficients is None:
        coefficients = fit_limit(values, samples_per_wave)
    out = np.full((len(origins), steps, values.shape[1]), np.nan)
    held_out = origins >= values.shape[0] // 2
    if coefficients is None or not held_out.any():
        return out
    lags = limit_lags(samples_per_wave)
    tails = values[origins[held_out, None] + np.arange(-int(lags[-1]) - 1, 0)]
    batch = np.broadcast_to(coefficients, (len(tails),) + coefficients.shape)
    out[held_out] = recursive_forecast(tails, batch, lags, steps)
    return out
