# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
Stabilisation of DMD eigenvalues: the paper's, the growth cap, and moved-mode corrections.

A fitted eigenvalue ``|lambda| > 1`` makes a mode grow without bound. The modes of
:data:`STABILIZATION_MODES` (the ``stabilize`` keyword of
:class:`ship_dmd_forecast.admd.ADMD`):

- ``'paper'`` (``True``): ``lambda / |lambda|`` (:func:`_paper_stabilised`), ``Re omega``
  set to zero with amplitude and phase kept, as in the paper;
- ``'none'`` (``False``): eigenvalues as fitted;
- ``'clip'``: the power ``lambda^j`` of each modal coordinate keeps its phase and has its
  magnitude capped at ``max_growth`` (:func:`_saturated_powers`, default
  :data:`DEFAULT_MAX_GROWTH`).

Where the forecast is a recursion ``A^j z`` (no eigenvectors computed), only the moved
eigenvalues need modes: :func:`_moved_modes` forms them in closed form for a pure-delay
(block companion) operator, and :func:`_add_moved_mode_corrections` replaces their
fitted terms ``v b lambda^j`` by the stabilised ones.

Decisions:

* ``'clip'`` caps the growth at 2 by default, the 95th-to-50th percentile ratio of a
  Rayleigh wave envelope; moving eigenvalues as the paper does breaks the cancellation of
  an ill-conditioned expansion from the first step (docs/decisions/admd-options.md).
* A moved eigenvalue whose left and right eigenvectors are nearly orthogonal
  (:data:`CORRECTION_MIN_COSINE`), or that grows past :data:`CORRECTION_MAX_GROWTH` over
  the horizon, is left to the full ``eig`` (docs/decisions/admd-shortcuts.md).
"""
import numpy as np

from .dmd_modes import _svd

#: Largest growth ``max |lambda|^steps`` of a moved mode for which the forecast is the
#: recursion plus a correction of the moved modes; beyond it the recursion would carry the
#: moved modes' growth with ``eps`` relative error, so the window takes the full modal form.
CORRECTION_MAX_GROWTH = 1e4
#: Smallest ``|w^H v| / (|w| |v|)`` of a moved mode (``w``, ``v`` its left and right
#: eigenvectors); below it the eigenvalue is (nearly) defective and the full ``eig`` is used.
CORRECTION_MIN_COSINE = 1e-4
#: Stabilisation modes (``True`` means ``'paper'``, ``False`` means ``'none'``).
STABILIZATION_MODES = ('paper', 'none', 'clip')
#: Default cap of a modal coordinate's growth factor ``|lambda^j|`` in the ``'clip'`` mode:
#: the ratio of the 95th to the 50th percentile of a Rayleigh wave envelope,
#: ``sqrt(ln 20 / ln 2) = 2.08``, rounded.
DEFAULT_MAX_GROWTH = 2.0


def _paper_stabilised(eigenvalues):
    """Return the paper's stabilisation: each ``|lambda| > 1`` becomes ``lambda / |lambda|``."""
    return eigenvalues / np.maximum(np.abs(eigenvalues), 1.0)   # Re(omega) <= 0


def _saturated_powers(eigenvalues, steps, max_growth):
    """Return ``lambda^j``, j = 1..steps, magnitudes capped at ``max_growth``, (B, steps, N)."""
    with np.errstate(over='ignore', invalid='ignore'):
        powers = np.cumprod(np.broadcast_to(eigenvalues[:, None, :],
                                            (eigenvalues.shape[0], steps,
                                             eigenvalues.shape[1])), axis=1)
        over = ~(np.abs(powers) <= max_growth)          # also catches an overflow to inf/nan
    if over.any():
        # keep the phase j arg(lambda), cap the magnitude (exact where it is not capped)
        phase = np.arange(1, steps + 1)[None, :, None] * np.angle(eigenvalues)[:, None, :]
        powers = np.where(over, max_growth * np.exp(1j * phase), powers)
    return powers


def _moved_modes(operators, eigenvalues, starts, n):
    """
    Modes of the eigenvalues ``|lambda| > 1`` of pure-delay operators, from their structure.

    ``operators`` (b, N, N) are block companions in the layout ``[x_k, ..., x_{k-p}]``: top
    blocks ``K_l``, shifts below. For an eigenvalue ``lambda`` of
    ``P(lambda) = lambda^(p+1) I - sum_l K_l lambda^(p-l)`` (n x n) with right and left
    null vectors ``u`` and ``w_0``, the right eigenvector is ``v_l = lambda^(p-l) u`` and the
    left one ``w_l^H = sum_(i >= l) lambda^(l-i-1) w_0^H K_i`` (l >= 1), so the modal
    coordinate of the last state ``z`` is ``b = w^H z / w^H v``; ``O(n^3 + p n^2)`` per
    eigenvalue instead of a full ``eig``.

    Returns
    -------
    tuple or None
        ``(window, lam, shapes, coefficients)``, one entry per moved eigenvalue: its window
        (index into ``operators``), ``lambda`` as fitted, ``v_0`` (n,) and ``b``; None
        when nothing is moved.
    bad : ndarray of int
        Windows with a (nearly) defective moved eigenvalue, for the full ``eig``.

    """
    window, column = np.nonzero(np.abs(eigenvalues) > 1.0)
    if window.size == 0:
        return None, np.zeros(0, dtype=int)
    lam = eigenvalues[window, column]
    size = operators.shape[-1]
    lags = size // n
    blocks = operators[window, :n].reshape(-1, n, lags, n).transpose(0, 2, 1, 3)
    scalar = lam[:, None, None]
    polynomial = scalar * np.eye(n) - blocks[:, 0]
    for lag in range(1, lags):                                   # Horner
        polynomial = polynomial * scalar - blocks[:, lag]
    left, _, right_h = _svd(polynomial)
    u = right_h[:, -1].conj()                                    # P u = 0
    w0h = left[:, :, -1].conj()                                  # w_0^H P = 0
    products = np.einsum('mi,mlij->mlj', w0h, blocks)           # w_0^H K_l
    left_h = np.empty((lam.size, lags, n), dtype=complex)
    left_h[:, 0] = w0h
    tail = np.zeros((lam.size, n), dtype=complex)
    for lag in range(lags - 1, 0, -1):
        tail = (products[:, lag] + tail) / lam[:, None]
        left_h[:, lag] = tail
    right = (lam[:, None] ** np.arange(lags - 1, -1, -1))[:, :, None] * u[:, None, :]
    overlap = np.einsum('mlj,mlj->m', left_h, right)
    cosine = np.abs(overlap) / (np.linalg.norm(left_h, axis=(1, 2))
                                * np.linalg.norm(right, axis=(1, 2)))
    bad = np.unique(window[~(cosine > CORRECTION_MIN_COSINE)])
    last = starts[window].reshape(-1, lags, n)
    coefficients = np.einsum('mlj,mlj->m', left_h, last) / overlap
    keep = ~np.isin(window, bad)
    if not keep.any():
        return None, bad
    return (window[keep], lam[keep], right[keep, 0], coefficients[keep]), bad


def _add_moved_mode_corrections(standardised, corrections, steps, max_growth):
    """
    Replace the fitted terms of moved modes in recursion forecasts by stabilised ones.

    Adds ``v b (target^j - lambda^j)`` to ``standardised`` (B, steps, n) in place, the
    target power being the saturated one (``max_growth``, ``'clip'``) or ``(lambda /
    |lambda|)^j`` (``'paper'``); ``corrections`` as returned by :func:`_moved_modes`.
    """
    window, lam, shapes, coefficients = corrections
    fitted = np.cumprod(np.broadcast_to(lam[None, :], (steps, lam.size)), axis=0)
    if max_growth is not None:
        target = _saturated_powers(lam[None], steps, max_growth)[0]
    else:
        unit = lam / np.abs(lam)
        target = np.cumprod(np.broadcast_to(unit[None, :], (steps, lam.size)), axis=0)
    delta = ((target - fitted) * coefficients)[:, :, None] * shapes[None, :, :]
    np.add.at(standardised, window, np.swapaxes(delta.real, 0, 1))
