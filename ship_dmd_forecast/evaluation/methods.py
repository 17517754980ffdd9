# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
The study's methods without a setup: the baselines and the auto forecaster, batched.

Every method sees the ``W = history_waves`` waves before an origin plus the lag history it
needs (``W spw + model.history`` samples; :func:`window_length`):

* ``periodic_persistence``: :class:`ship_dmd_forecast.baselines.PeriodicPersistence`, the
  last encounter period repeated;
* ``channel_ar`` and ``var``: :class:`ship_dmd_forecast.baselines.ChannelAR` and
  :class:`ship_dmd_forecast.baselines.VAR` with their documented defaults, fitted on the
  whole window (batched with the shared regression core of :mod:`ship_dmd_forecast.baselines`
  in blocks of :data:`BLOCK_WINDOWS` windows; the tests check the single-window API gives
  the same forecasts);
* ``window_mean``: the mean of the ``W`` waves, held (climatology);
* ``auto``: :class:`ship_dmd_forecast.auto.AutoForecaster` with ``now = max(NOW)``, fitted
  window by window (no batched API), with its 90 % interval (:data:`INTERVAL_LEVEL`).

:func:`history_waves` fixes ``W`` for a series and :func:`lag_history` the lag history
every origin must leave room for.
"""
import numpy as np

from .results import AUTO, CHANNEL_AR, PERIODIC, VAR as VAR_METHOD, WINDOW_MEAN
from ..auto import AutoForecaster
from ..baselines import ChannelAR, lag_rows, PeriodicPersistence, recursive_forecast
from ..baselines import solve_lagged, VAR

#: Methods scored by :func:`forecast_method` (persistence and Hankel DMD are scored elsewhere).
FITTED = (PERIODIC, CHANNEL_AR, VAR_METHOD, WINDOW_MEAN, AUTO)
#: Nominal coverage of the auto forecaster's intervals.
INTERVAL_LEVEL = 0.9
#: Windows per batched least-squares fit (bounds the lagged-row matrix to tens of MB).
BLOCK_WINDOWS = 16


def models(spw, nows):
    """
    Return a fresh model of every fitted method (window mean: ``None``).

    Parameters
    ----------
    spw : int
        Grid samples per encounter wave.
    nows : sequence of int
        Horizons [waves]; ``auto`` is built for the longest.

    Returns
    -------
    dict
        ``method -> model``.

    """
    return {PERIODIC: PeriodicPersistence(spw), CHANNEL_AR: ChannelAR(), VAR_METHOD: VAR(),
            WINDOW_MEAN: None,
            AUTO: AutoForecaster(spw, now=max(nows), level=INTERVAL_LEVEL)}


def lag_history(spw, nows):
    """Return the largest lag history of the fitted methods [samples]."""
    return max(getattr(model, 'history', 0) for model in models(spw, nows).values())


def window_length(method, spw, nows, waves):
    """Return the samples of a ``method`` window: ``waves`` waves plus its lag history."""
    return spw * waves + getattr(models(spw, nows)[method], 'history', 0)


def history_waves(design, length, label='series'):
    """
    Waves of past the long-history methods get on a series of ``length`` grid samples.

    ``design.history_waves``, or, if the series is too short to hold ``design.samples``
    distinct origins with that past (plus :func:`lag_history`) and the longest horizon,
    the longest whole number of waves that does, never less than the ADMD windows need.

    Returns
    -------
    int
        Waves ``W``.

    Raises
    ------
    ValueError
        If ``auto`` is scored and ``W`` waves are fewer than it needs (a series too short
        for the windows themselves is left to :func:`.design.draw_origins` to report).

    """
    spw = design.samples_per_wave
    future = spw * max(design.now)
    lag = lag_history(spw, design.now)
    fits = (length - future - design.samples + 1 - lag) // spw
    admd = -(-(spw * max(design.niw) + design.max_history - lag) // spw)
    waves = max(min(design.history_waves, fits), admd, 1)
    if AUTO in design.methods and fits >= admd:     # else the window draw reports it
        model = models(spw, design.now)[AUTO]
        if spw * waves + model.history < model.minimum_samples:
            raise ValueError(
                f'{label}: too short for the auto forecaster: {waves} waves of history fit '
                f'before {design.samples} windows, it needs '
                f'{model.minimum_samples - model.history} samples '
                f'({(model.minimum_samples - model.history) / spw:.1f} waves); lower '
                f'--samples or leave auto out with --methods')
    return int(waves)


def _lagged_least_squares(model, windows, steps):
    """Forecasts (B, steps, n) of a VAR-type model fitted on every window, in blocks."""
    out = np.empty((windows.shape[0], steps, windows.shape[2]))
    for start in range(0, windows.shape[0], BLOCK_WINDOWS):
        block = windows[start:start + BLOCK_WINDOWS]
        rows = lag_rows(block, model.lags)
        if model.training_samples is not None:
            rows = rows[:, -model.training_samples:]
        gram = np.swapaxes(rows, 1, 2) @ rows
        solution = solve_lagged(gram, block.shape[2], model.ridge)
        tail = block[:, -model.history - 1:]
        out[start:start + BLOCK_WINDOWS] = recursive_forecast(tail, solution, model.lags,
                                                              steps)
    return out


def forecast_method(method, windows, dt, steps, spw, nows):
    """
    Forecast every window with one method.

    Parameters
    ----------
    method : str
        One of :data:`FITTED`.
    windows : ndarray, shape (B, window_length, n)
        Past samples, oldest first, physical units (:func:`window_length`).
    dt : float
        Grid step [s].
    steps : int
        Samples to forecast.
    spw : int
        Samples per wave.
    nows : sequence of int
        Horizons [waves] of the design.

    Returns
    -------
    forecast : ndarray, shape (B, steps, n)
        Forecasts, physical units.
    interval : tuple of ndarray or None
        ``(lo, hi)``, each (B, steps, n), for ``auto``; ``None`` otherwise.

    """
    model = models(spw, nows)[method]
    if method == PERIODIC:
        return windows[:, -model.samples_per_wave:][:, np.arange(steps) % spw], None
    if method == WINDOW_MEAN:
        mean = windows.mean(axis=1, keepdims=True)
        return np.repeat(mean, steps, axis=1), None
    if method == VAR_METHOD:
        return _lagged_least_squares(model, windows, steps), None
    if method == CHANNEL_AR:
        batch, length, n = windows.shape
        single = np.swapaxes(windows, 1, 2).reshape(batch * n, length, 1)
        forecast = _lagged_least_squares(model, single, steps)
        return np.swapaxes(forecast.reshape(batch, n, steps), 1, 2), None
    if method == AUTO:
        forecast = np.empty((windows.shape[0], steps, windows.shape[2]))
        lo, hi = np.empty_like(forecast), np.empty_like(forecast)
        for w, window in enumerate(windows):
            model.fit(window, dt)
            forecast[w] = model.forecast(steps)
            lo[w], hi[w] = model.interval(steps, level=INTERVAL_LEVEL)
        return forecast, (lo, hi)
    raise ValueError(f'unknown method {method!r}; expected one of {list(FITTED)}')


def interval_statistics(lo, hi, truth, scale, spw, nows):
    """
    Coverage and width of intervals per horizon, window and variable.

    Parameters
    ----------
    lo, hi : ndarray, shape (B, steps, n)
        Interval bounds, physical units.
    truth : ndarray, shape (B, steps, n)
        Realised values, physical units.
    scale : ndarray, shape (n,)
        Deviation of every variable over the whole series (physical units).
    spw : int
        Samples per wave.
    nows : sequence of int
        Horizons [waves].

    Returns
    -------
    ndarray, shape (len(nows), 2, B, n)
        Fraction of the ``spw NOW`` truth samples inside ``[lo, hi]`` [-] and mean width
        ``(hi - lo) / scale`` over them [-], per NOW.

    """
    inside = (truth >= lo) & (truth <= hi)
    width = (hi - lo) / scale
    out = np.empty((len(nows), 2, truth.shape[0], truth.shape[2]))
    for i, now in enumerate(nows):
        out[i, 0] = inside[:, :spw * now].mean(axis=1)
        out[i, 1] = width[:, :spw * now].mean(axis=1)
    return out
