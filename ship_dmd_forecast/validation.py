# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
Checks of the arguments that every forecaster takes (ADMD, the baselines, AutoForecaster).

Each raises ``ValueError`` with the offending value. Forecasters call them once, where the
argument enters (a constructor, ``fit``, ``forecast``), never inside the regression.
"""
import numpy as np


def check_int(name, value, lowest):
    """Return ``value`` as int; ``ValueError`` unless it is an integer >= ``lowest``."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < lowest:
        raise ValueError(f'{name} must be an integer >= {lowest}, got {value!r}')
    return int(value)


def check_ridge(ridge):
    """Return ``ridge`` as float; ``ValueError`` unless it is a finite number >= 0."""
    if isinstance(ridge, bool) or not np.isscalar(ridge) or not np.isfinite(ridge) or ridge < 0:
        raise ValueError(f'ridge must be a finite number >= 0, got {ridge!r}')
    return float(ridge)


def check_steps(steps):
    """``ValueError`` unless ``steps`` (a forecast length in samples) is a positive integer."""
    if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)) or steps < 1:
        raise ValueError(f'steps must be a positive integer, got {steps!r}')


def checked_steps(steps, most):
    """Return ``steps`` as int: positive (:func:`check_steps`) and at most ``most``."""
    check_steps(steps)
    if steps > most:
        raise ValueError(f'steps = {steps} exceeds now * samples_per_wave = {most}')
    return int(steps)


def validated_snapshots(snapshots, dt, history, batch):
    """
    Return ``snapshots`` as float64 after checking shape, length and finiteness.

    Parameters
    ----------
    snapshots : array_like
        ``(T, n)`` samples, oldest first, or ``(B, T, n)`` windows with ``batch``.
    dt : float
        Sample step [s], positive and finite.
    history : int
        Leading samples that are history only; at least 2 more are needed.
    batch : bool
        Whether a batch of windows is expected.

    Returns
    -------
    ndarray
        The snapshots as float64.

    Raises
    ------
    ValueError
        If the array has the wrong number of axes, no variables, too few samples, NaN or
        inf, or ``dt`` is not a positive finite number.

    """
    x = np.asarray(snapshots, dtype=float)
    axes = 3 if batch else 2
    if x.ndim != axes:
        shape = '(B, T, n)' if batch else '(T, n)'
        raise ValueError(f'snapshots must be a {shape} array, got shape {x.shape}')
    if x.shape[-1] == 0:
        raise ValueError('snapshots have no variables (n = 0)')
    if x.shape[-2] < history + 2:
        raise ValueError(
            f'snapshots have T = {x.shape[-2]} samples; this setup needs at least '
            f'{history + 2} ({history} history samples and 2 training snapshots)')
    if not np.isfinite(x).all():
        raise ValueError('snapshots contain NaN or inf')
    if not (np.isscalar(dt) and np.isfinite(dt) and dt > 0):
        raise ValueError(f'dt must be a positive finite number of seconds, got {dt!r}')
    return x
