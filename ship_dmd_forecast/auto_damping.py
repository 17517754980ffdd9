# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
Bounded forecasts for :class:`ship_dmd_forecast.auto.AutoForecaster`: growing fits are damped.

A least-squares VAR is not stable by construction, and backtests cannot warn of an unstable
final fit when the data that make it unstable are the last waves of the history.
:func:`free_growth` measures the growth of a model's free response over the horizon (batched
over models and origins); :func:`damped` slows every mode of a forecast whose growth exceeds
:data:`MAX_GROWTH` by one factor; :func:`prefix_spread` gives the per-variable deviations of
history prefixes that the growth is measured in. Reasons and measurements:
``docs/decisions/auto.md#bounded-forecasts``.

Key decisions (each measured there):

* Growth is the mean square of the free response over the last half of the horizon over the
  first half, in units of each variable's deviation, drifting variables by their increments.
* Above :data:`MAX_GROWTH` every mode is scaled by one ``rho`` so the growth becomes
  :data:`MAX_GROWTH` (what eigenvalues ``rho lambda`` give), increments for drifting ones.
* Per-variable growth, damping drifting variables toward their last value, and a per-lead
  cap were tried and not used (``docs/decisions/auto.md#bounded-forecasts``).
"""
import numpy as np

from .baselines import recursive_forecast

#: Largest growth of a model's free response over the horizon that its forecast keeps
#: undamped (the cap of ``ADMD(stabilize='clip')``'s default ``max_growth``).
MAX_GROWTH = 2.0


def prefix_spread(x, origins, drifting):
    """
    Deviation of every prefix ``x[:o]`` per variable, (J, n), 1 where it is zero.

    Of the increments for ``drifting`` variables (n,), bool. Running sums of ``x - x[0]`` (of
    the increments for drifting variables) avoid cancellation against a large offset.
    """
    values = np.where(drifting, np.diff(x, axis=0, prepend=x[:1]), x - x[0])
    counts = np.maximum(np.where(drifting, origins[:, None] - 1.0, 1.0 * origins[:, None]),
                        1.0)
    first = np.cumsum(values, axis=0)[origins - 1]
    second = np.cumsum(values ** 2, axis=0)[origins - 1]
    spread = np.sqrt(np.maximum(second / counts - (first / counts) ** 2, 0.0))
    return np.where(spread > 0, spread, 1.0)


def free_growth(tails, coefficients, lags, steps, spread, drifting):
    """
    Return the growth of lagged models' free responses over a horizon, batched.

    Each model's recursion without intercept is run for ``steps`` samples from its centred
    tail. The response is taken as it is for a stationary variable and as its increments for
    a drifting one (whose naive forecast is the last value: an integrated velocity grows
    linearly, its increments do not), each divided by its ``spread``. The growth is the
    mean square of the response over the last half of the horizon divided by that over the
    first half, the square of the root-mean-square ratio over half the horizon: about 1 or
    less for a model whose slowest modes are nearly periodic or decaying,
    ``|lambda|^steps`` where an unstable eigenvalue ``lambda`` of the companion matrix
    dominates.

    Parameters
    ----------
    tails : ndarray, shape (B, max(lags) + 1, n)
        The last samples before each forecast minus the mean of the model's data.
    coefficients : ndarray, shape (B, 1 + n len(lags), n)
        As :func:`ship_dmd_forecast.baselines.solve_lagged`.
    lags : ndarray of int
        The models' lags.
    steps : int
        Forecast horizon [samples], at least 2.
    spread : ndarray, shape (B, n)
        Positive deviation per variable (of its increments for a drifting one).
    drifting : ndarray of bool, shape (n,)
        Variables measured by their increments.

    Returns
    -------
    ndarray, shape (B,)
        The growth factors (1 where a response is zero).

    """
    free = coefficients.copy()
    free[:, 0] = 0.0
    response = recursive_forecast(tails, free, lags, steps)
    increments = np.diff(np.concatenate([tails[:, -1:], response], axis=1), axis=1)
    response = np.where(drifting, increments, response) / spread[:, None, :]
    half = steps // 2
    first = np.mean(response[:, :half] ** 2, axis=(1, 2))
    last = np.mean(response[:, steps - half:] ** 2, axis=(1, 2))
    return np.where(first > 0, last / np.where(first > 0, first, 1.0), 1.0)


def damped(forecasts, anchors, growth, drifting):
    """
    Scale the modes of forecasts whose free response grows above MAX_GROWTH, batched.

    Where ``growth`` (:func:`free_growth`) exceeds :data:`MAX_GROWTH`, the deviation from
    the anchor (of a stationary variable) or the increments (of a drifting one, starting
    from its anchor, the last value) at lead ``j`` are multiplied by ``rho^j``,
    ``rho = (MAX_GROWTH / growth)^(1 / steps)``: what scaling every eigenvalue of the
    companion matrix by ``rho`` does to a free response, whose growth over the horizon then
    becomes :data:`MAX_GROWTH`.

    Parameters
    ----------
    forecasts : ndarray, shape (B, steps, n)
        The models' forecasts.
    anchors : ndarray, shape (B, n)
        The naive forecasts: window mean or, for drifting variables, last value.
    growth : ndarray, shape (B,)
        The models' growth over the horizon ``steps``.
    drifting : ndarray of bool, shape (n,)
        Variables whose increments are scaled.

    Returns
    -------
    ndarray, shape (B, steps, n)
        The damped forecasts (``forecasts`` itself if no growth exceeds the cap).

    """
    if not np.any(growth > MAX_GROWTH):
        return forecasts
    steps = forecasts.shape[1]
    ratio = np.minimum(1.0, MAX_GROWTH / growth)[:, None, None]
    factor = ratio ** (np.arange(1, steps + 1)[None, :, None] / steps)     # (B, steps, 1)
    anchors = anchors[:, None, :]
    increments = np.diff(np.concatenate([anchors, forecasts], axis=1), axis=1)
    return np.where(drifting, anchors + np.cumsum(factor * increments, axis=1),
                    anchors + factor * (forecasts - anchors))
