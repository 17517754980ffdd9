# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
State augmentation for ADMD: backward-difference derivatives and Hankel time shifts.

Pure functions on arrays of snapshots stored as rows, ``x[..., k, i]`` = variable ``i`` at
sample ``k`` (oldest first); any leading axes are batch axes.

Every augmented row is a fixed linear combination of the current and past samples
``x_k, x_{k-1}, ..., x_{k-p}`` with ``p = history_length(nde, nts, shift_stride)``:

* derivative of order ``d`` (1..4) by the second-order-accurate backward stencil on the
  ``d + 2`` samples ``x_k .. x_{k-d-1}`` (only past data, as in the paper);
* shift ``j`` (1..16) is ``x_{k-j s}`` for a shift stride ``s`` (1 in the paper, so the
  copies are the ``nts`` previous samples; ``s > 1`` spaces them by ``s`` samples, a memory
  of ``nts s`` samples for the same state size).

:func:`lag_coefficients` returns that combination as a small matrix, so the augmented state
is one contraction of a zero-copy lag view (:func:`lagged_windows`) with it.
"""
from math import factorial

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

#: Largest supported derivative order (the paper uses up to the fourth).
MAX_DERIVATIVE_ORDER = 4
#: Largest supported number of time shifts (the paper uses up to half a wave, 16 samples).
MAX_TIME_SHIFTS = 16
#: Order of accuracy of the backward-difference stencils (the paper's choice).
STENCIL_ACCURACY = 2


def check_orders(nde, nts, shift_stride=1):
    """
    Validate the augmentation orders.

    Raises
    ------
    ValueError
        If ``nde`` is not an integer in 0..4, ``nts`` not an integer in 0..16 or
        ``shift_stride`` not a positive integer.

    """
    for name, value, top in (('nde', nde, MAX_DERIVATIVE_ORDER), ('nts', nts, MAX_TIME_SHIFTS)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
            raise ValueError(f'{name} must be an integer, got {value!r}')
        if not 0 <= value <= top:
            raise ValueError(f'{name} must be in 0..{top}, got {value}')
    if isinstance(shift_stride, bool) or not isinstance(shift_stride, (int, np.integer)) or \
            shift_stride < 1:
        raise ValueError(f'shift_stride must be a positive integer (samples between time-shifted '
                         f'copies), got {shift_stride!r}')


def history_length(nde, nts, shift_stride=1):
    """
    Return the number of leading samples that are history only.

    The first training snapshot needs ``nts * shift_stride`` earlier samples for its shifts
    and ``nde + 1`` earlier samples for its highest backward derivative.

    Parameters
    ----------
    nde : int
        Number of time derivatives (0..4).
    nts : int
        Number of time-shifted copies (0..16).
    shift_stride : int, optional
        Samples between consecutive time-shifted copies (default 1, the paper's).

    Returns
    -------
    int
        ``max(nts * shift_stride, nde + 1 if nde > 0 else 0)`` [samples].

    """
    check_orders(nde, nts, shift_stride)
    return max(nts * shift_stride, nde + 1 if nde > 0 else 0)


def backward_difference_stencil(order, accuracy=STENCIL_ACCURACY):
    """
    Return the backward finite-difference weights of a derivative on a unit step.

    The weights ``c`` satisfy ``f^(order)(t_k) ~ sum_j c[j] f(t_k - j)`` for
    ``j = 0 .. order + accuracy - 1``, exact for polynomials of degree below
    ``order + accuracy``.

    Parameters
    ----------
    order : int
        Derivative order, at least 1.
    accuracy : int, optional
        Order of accuracy, at least 1 (default 2).

    Returns
    -------
    ndarray, shape (order + accuracy,)
        The weights; divide the sum by ``dt**order`` for a step ``dt``.

    """
    if order < 1 or accuracy < 1:
        raise ValueError('order and accuracy must be at least 1')
    size = order + accuracy
    offsets = -np.arange(size, dtype=float)
    # Taylor conditions: sum_j c_j offsets_j^m / m! = [m == order], m = 0 .. size - 1.
    taylor = np.array([offsets ** m / factorial(m) for m in range(size)])
    rhs = np.zeros(size)
    rhs[order] = 1.0
    return np.linalg.solve(taylor, rhs)


def lag_coefficients(nde, nts, dt, shift_stride=1):
    """
    Return how each augmented block combines the lagged samples.

    Parameters
    ----------
    nde, nts : int
        Numbers of derivatives and time shifts.
    dt : float
        Sample step [s].
    shift_stride : int, optional
        Samples between time-shifted copies, ``s`` (default 1).

    Returns
    -------
    ndarray, shape (1 + nde + nts, history_length(nde, nts, shift_stride) + 1)
        Row ``b`` gives block ``b`` of the augmented state as ``sum_j C[b, j] x_{k-j}``;
        blocks are ordered ``x, d x/dt, ..., d^nde x/dt^nde, x_{k-s}, ..., x_{k-nts s}``.

    """
    lags = history_length(nde, nts, shift_stride)
    coefficients = np.zeros((1 + nde + nts, lags + 1))
    coefficients[0, 0] = 1.0
    for order in range(1, nde + 1):
        stencil = backward_difference_stencil(order)
        coefficients[order, :stencil.size] = stencil / dt ** order
    for shift in range(1, nts + 1):
        coefficients[nde + shift, shift * shift_stride] = 1.0
    return coefficients


def lagged_windows(x, lags):
    """
    Return a zero-copy view of every sample with its ``lags`` predecessors.

    Parameters
    ----------
    x : ndarray, shape (..., T, n)
        Snapshots as rows, oldest first.
    lags : int
        Number of past samples attached to each row.

    Returns
    -------
    ndarray, shape (..., T - lags, lags + 1, n)
        ``out[..., k, j, :] = x[..., k + lags - j, :]`` (lag ``j`` of sample ``k + lags``).

    """
    view = sliding_window_view(x, lags + 1, axis=-2)  # (..., T - lags, n, lags + 1), oldest first
    return np.swapaxes(view, -1, -2)[..., ::-1, :]


def augment(x, dt, nde, nts, shift_stride=1):
    """
    Build the paper's augmented snapshots ``[x; D; S]`` for every training sample.

    Parameters
    ----------
    x : ndarray, shape (..., T, n)
        Snapshots as rows, oldest first, uniform step ``dt``.
    dt : float
        Sample step [s].
    nde, nts : int
        Numbers of backward derivatives and time-shifted copies.
    shift_stride : int, optional
        Samples between time-shifted copies (default 1).

    Returns
    -------
    ndarray, shape (..., T - p, n * (1 + nde + nts))
        Augmented snapshot of samples ``p .. T - 1`` with
        ``p = history_length(nde, nts, shift_stride)``, blocks of ``n`` columns ordered as in
        :func:`lag_coefficients`.

    """
    coefficients = lag_coefficients(nde, nts, dt, shift_stride)
    windows = lagged_windows(x, coefficients.shape[1] - 1)
    blocks = np.einsum('bj,...kjn->...kbn', coefficients, windows)
    return blocks.reshape(*blocks.shape[:-2], -1)
