# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
The ADMD forecast of fitted windows, and the batched fit-and-forecast of a study.

:func:`_forecast` continues every window of a :class:`ship_dmd_forecast.dmd_fit._Fit`
``steps`` samples past its last snapshot, in the input's units, by one of:

- the recursion ``A^j z`` with the fitted operator (:func:`_propagate`: step by step, or
  by doubling for a single small window), plus the stabilised terms of the moved modes
  (:func:`ship_dmd_forecast.dmd_stabilisation._add_moved_mode_corrections`);
- the scalar recurrence of a wide window (:func:`_recurrence_forecast`);
- the paper's modal form ``Re(Phi mu^j b)`` (:func:`_modal_forecast`), also the fallback
  of the two above (:func:`_operator_modal_forecast`).

:func:`forecast_windows` fits and forecasts a batch with stacked linear algebra, in
chunks of :data:`BATCH_CHUNK` windows::

    from ship_dmd_forecast.admd import forecast_windows
    future = forecast_windows(windows, dt, 4 * 32, nde=2, nts=2)   # (B, 128, n)

Decisions (docs/decisions/admd-shortcuts.md):

* The recursion equals the modal form in exact arithmetic when no eigenvalue is moved
  (``b`` solves ``Phi b = x_last`` exactly), so no eigenvectors are computed there.
* Doubling loses ``eps ||A^L||``: it is used only on windows the normal equations
  accepted; an ill-conditioned single window takes the modal form from a full ``eig``.
* A moved mode that grows past ``1e4`` over the horizon takes the modal form.
* A batch stops forming Gram matrices after a chunk where fewer than half of the windows
  passed the normal-equations test.
"""
import numpy as np

from .dmd_fit import _fit
from .dmd_modes import _amplitudes, _unit_physical
from .dmd_options import _options
from .dmd_regression import _regress
from .dmd_stabilisation import (_add_moved_mode_corrections, _paper_stabilised,
                                _saturated_powers, CORRECTION_MAX_GROWTH)
from .validation import check_steps, validated_snapshots

#: Windows per batch chunk in :func:`forecast_windows` (bounds the memory of stacked SVDs).
BATCH_CHUNK = 256
#: Cost of one numpy call in flops, for choosing how :func:`_propagate` steps (~2 us).
DOUBLING_CALL_FLOPS = 8000


def _prefers_doubling(batch, size, steps):
    """Whether doubling beats stepping for ``batch`` operators of ``size`` (flops + calls)."""
    levels = max(int(np.ceil(np.log2(steps))), 1)
    doubling = levels * (2 * batch * size ** 3 + DOUBLING_CALL_FLOPS)
    stepping = steps * (2 * batch * size ** 2 + DOUBLING_CALL_FLOPS // 2)
    return doubling < stepping


def _propagate(operator, start, steps, outputs):
    """
    Return the first ``outputs`` rows of ``A^j z_0``, j = 1..steps, as (b, steps, outputs).

    Step by step, or by doubling (``Z[L:2L] = Z[:L] (A^L)^T``: ``log2(steps)`` products
    and squarings) where a flop-plus-call-overhead estimate says that is cheaper (a single
    small window).
    """
    batch, size = start.shape
    if _prefers_doubling(batch, size, steps):
        out = np.empty((batch, steps, size))
        transposed = np.swapaxes(operator, 1, 2)
        np.matmul(start[:, None, :], transposed, out=out[:, :1])
        power, length = transposed, 1                          # (A^L)^T
        while 2 * length < steps:
            np.matmul(out[:, :length], power, out=out[:, length:2 * length])
            length *= 2
            power = power @ power
        # the last level: only the rows that are output
        out[:, length:, :outputs] = out[:, :steps - length] @ power[:, :, :outputs]
        return out[:, :, :outputs]
    out = np.empty((batch, steps, outputs))
    z = start[:, :, None]
    for j in range(steps):
        z = operator @ z
        out[:, j] = z[:, :outputs, 0]
    return out


def _recurrence_forecast(coefficients, seeds, steps):
    """Return ``x_t = sum_i c_i x_(t-r-1+i)``, ``steps`` values after ``seeds`` (k, r, n)."""
    batch, columns, n = seeds.shape
    out = np.empty((batch, columns + steps, n))
    out[:, :columns] = seeds
    weights = coefficients[:, None, :]
    for j in range(steps):
        np.matmul(weights, out[:, j:j + columns], out=out[:, columns + j:columns + j + 1])
    return out[:, columns:]


def _modal_forecast(eigenvalues, amplitudes, physical_modes, steps, max_growth):
    """Standardised ``Re(Phi mu^j b)``, j = 1..steps, (b, steps, n): the paper's form."""
    if max_growth is not None:
        powers = _saturated_powers(eigenvalues, steps, max_growth)
    else:
        powers = np.cumprod(np.broadcast_to(eigenvalues[:, None, :],
                                            (eigenvalues.shape[0], steps,
                                             eigenvalues.shape[1])), axis=1)
    coordinates = powers * amplitudes[:, None, :]
    return (coordinates @ np.swapaxes(physical_modes, 1, 2)).real


def _forecast(fit, steps, max_growth=None):
    """Forecast ``steps`` samples after each window's last snapshot, input units."""
    direct = fit.direct.copy()
    batch, n = direct.size, fit.mean.shape[-1]
    standardised = np.empty((batch, steps, n))
    done = np.zeros(batch, dtype=bool)              # computed by a full modal fallback
    if direct.any() and not fit.well_conditioned and \
            _prefers_doubling(int(direct.sum()), fit.operator.shape[-1], steps):
        # doubling loses eps ||A^L|| on an ill-conditioned operator and stepping one small
        # window costs a call per step: the paper's modal form (full eig) is cheaper here
        index = np.flatnonzero(direct)
        standardised[index] = _operator_modal_forecast(fit, index, steps, max_growth)
        done[index] = True
    corrections = fit.corrections
    if corrections is not None:
        window = corrections[0]
        with np.errstate(over='ignore', invalid='ignore'):
            growth = np.abs(corrections[1]) ** steps
        # a mode growing too much for the recursion to carry it: the full modal form
        late = np.unique(window[~(growth <= CORRECTION_MAX_GROWTH) & ~done[window]])
        if late.size:
            standardised[late] = _operator_modal_forecast(fit, late, steps, max_growth)
        done[late] = True
        corrections = tuple(part[~done[window]] for part in corrections)
    recurse = direct & ~done
    if recurse.all():
        standardised[...] = _propagate(fit.operator, fit.state[:, -1], steps, n)
    elif recurse.any():
        index = np.flatnonzero(recurse)
        standardised[index] = _propagate(fit.operator[index], fit.state[index, -1], steps,
                                         n)
    wide = np.zeros(batch, dtype=bool)
    if fit.recurrences is not None:
        index, coefficients = fit.recurrences
        wide[index] = True
        pending = ~done[index]
        index = index[pending]
        standardised[index] = _recurrence_forecast(coefficients[pending],
                                                   fit.state[index, 1:, :n], steps)
    if corrections is not None and corrections[0].size:
        # the moved modes: replace lambda^j by the stabilised coordinate's power
        _add_moved_mode_corrections(standardised, corrections, steps, max_growth)
    modal = ~fit.direct & ~wide
    if modal.any():
        index = slice(None) if modal.all() else np.flatnonzero(modal)
        standardised[index] = _modal_forecast(fit.eigenvalues[index], fit.amplitudes[index],
                                              fit.physical_modes[index], steps, max_growth)
    return standardised * fit.scale + fit.mean


def _operator_modal_forecast(fit, windows, steps, max_growth):
    """
    Return the paper's modal forecast of recursion windows, from a full ``eig`` of ``A``.

    Recurrence windows (:func:`_wide_recurrences`) have no operator: they take their
    modes from the QR basis (:func:`_regress_wide`, or the SVD basis) of their state.
    """
    n = fit.mean.shape[-1]
    if fit.recurrences is not None:     # a wide batch: every moved mode is a recurrence's
        lam, amplitudes, vectors = _regress(fit.state[windows], n, modal=True)[:3]
    else:
        lam, vectors = np.linalg.eig(fit.operator[windows])
        vectors = _unit_physical(vectors, n)
        amplitudes = _amplitudes(vectors, fit.state[windows, -1])
    if fit.stabilize == 'paper':
        lam = _paper_stabilised(lam)
    return _modal_forecast(lam, amplitudes, vectors[:, :n], steps, max_growth)


def forecast_windows(windows, dt, steps, nde=0, nts=0, stabilize=True, delay_equivalent=True,
                     standardize=True, *, rank=None, ridge=0.0, shift_stride=1,
                     max_growth=None):
    """
    Fit ADMD on every window of a batch and forecast each, with stacked linear algebra.

    The result equals ``ADMD(nde, nts, stabilize, ...).fit(w, dt).forecast(steps)`` with
    the same options for every window ``w``, up to rounding (a single window may take a
    different exact route, docs/decisions/admd-shortcuts.md); this is the fast path for
    statistical studies.

    Parameters
    ----------
    windows : array_like, shape (B, T, n)
        Windows, each laid out as in :meth:`ship_dmd_forecast.admd.ADMD.fit`.
    dt : float
        Sample step [s].
    steps : int
        Forecast length in samples.
    nde, nts, stabilize, delay_equivalent, standardize, rank, ridge, shift_stride, max_growth
        As in :class:`ship_dmd_forecast.admd.ADMD` (validated once per call).

    Returns
    -------
    ndarray, shape (B, steps, n)
        Forecasts in the input units.

    """
    options = _options(nde, nts, stabilize, delay_equivalent, standardize, rank, ridge,
                       shift_stride, max_growth)
    check_steps(steps)
    x = validated_snapshots(windows, dt, options.history, batch=True)
    out = np.empty((x.shape[0], int(steps), x.shape[2]))
    gram = True
    for start in range(0, x.shape[0], BATCH_CHUNK):
        chunk = x[start:start + BATCH_CHUNK]
        fit = _fit(chunk, float(dt), options, gram=gram)
        out[start:start + BATCH_CHUNK] = _forecast(fit, int(steps), options.max_growth)
        # ill-conditioned records (smooth, finely sampled) fail the Gram test: stop paying
        # for Gram matrices after a chunk where most windows needed the QR
        gram = gram and fit.gram_share >= 0.5
    return out
