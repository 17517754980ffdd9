# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
Fitting ADMD on windows: standardisation, the (augmented) state, and the fitted model.

:func:`_fit` takes a batch of windows ``(B, T, n)`` (the first ``history`` rows of each
are history only), standardises every variable over the training rows
(:func:`_standardise`), builds the state ``X^ = [X; D; S]`` or its pure-delay equivalent
(:func:`_state`, :mod:`ship_dmd_forecast.augmentation`), runs the regression
(:func:`ship_dmd_forecast.dmd_regression._regress`) and applies the paper's stabilisation;
the result is a :class:`_Fit` for :func:`ship_dmd_forecast.dmd_forecast._forecast`.
:func:`_fit_window` is the shortest exact route for one window, the node's refit.

Decisions (docs/decisions/admd-shortcuts.md):

* Standardisation uses the ``m`` training samples; a constant channel
  (:func:`constant_channels`, the package's one rule
  :func:`ship_dmd_forecast.metrics.is_constant`) keeps scale 1 and is forecast as the
  constant it had.
* Derivative rows are divided by their root mean square and not re-centred, so that they
  stay an exact linear combination of lagged rows and a change of units leaves the
  forecast unchanged.
* For ``nts >= 1`` and a window of at least ``n (p + 1) + 1`` training samples the
  augmented state is ``M H`` with ``H`` the pure-delay state, and ADMD(nde, nts) equals
  the pure-delay DMD with ``p = max(nts, nde + 1)`` shifts; the smaller delay model is
  fitted then (``delay_equivalent``), and windows where ``H`` is rank deficient are
  refitted with the paper's matrix.
* The node's refit uses a zero-copy strided view of the standardised window, the normal
  equations and ``geev`` without vectors, and falls back to :func:`_fit` otherwise.
"""
from dataclasses import dataclass

import numpy as np
from numpy.lib.stride_tricks import as_strided

from .augmentation import augment, history_length, lagged_windows
from .dmd_modes import _GEEV
from .dmd_regression import _POCON, _POTRF, _POTRS, _regress, GRAM_MIN_RCOND
from .dmd_stabilisation import _moved_modes, _paper_stabilised
from .metrics import is_constant


@dataclass(frozen=True)
class _Fit:
    """Fitted models of a batch of windows; modes zero-padded to a common count."""

    mean: np.ndarray            # (B, 1, n) training mean, input units
    scale: np.ndarray           # (B, 1, n) training deviation, input units
    eigenvalues: np.ndarray     # (B, N) stabilised discrete eigenvalues (0 where padded)
    amplitudes: np.ndarray      # (B, N) modal coordinates of the last snapshot
    physical_modes: np.ndarray  # (B, n, N) physical rows of the modes
    rank: np.ndarray            # (B,) retained rank
    modes: np.ndarray           # (B, N_state, N) full modes (for the modal table)
    state: np.ndarray           # (B, m, N_state) standardised training snapshots
    operator: np.ndarray        # (B, N_state, N_state) A where the forecast is by recursion
    direct: np.ndarray          # (B,) bool: forecast by recursion (no modal data)
    gram_share: float = 0.0     # fraction of windows solved by the normal equations
    stabilize: str = 'paper'    # the mode, for a modal form computed at forecast time
    corrections: tuple = None   # moved modes of recursion windows, see _moved_modes
    recurrences: tuple = None   # (windows, c (k, r)): wide windows, see _wide_recurrences
    well_conditioned: bool = False  # normal equations passed: doubling is accurate


def constant_channels(training):
    """
    Return which channels ADMD treats as constant (kept at scale 1, forecast as constant).

    Parameters
    ----------
    training : array_like, shape (..., m, n)
        Training snapshots of one or more windows.

    Returns
    -------
    ndarray of bool, shape (..., n)
        True where the deviation is zero or below 1e-12 of the mean's magnitude.

    """
    x = np.asarray(training, dtype=float)
    return is_constant(x.mean(axis=-2), x.std(axis=-2))


def _standardise(x, history, standardize=True):
    """Centre and scale ``x`` (B, T, n) with its training-window mean and deviation."""
    if not standardize:
        ones = np.ones((x.shape[0], 1, x.shape[2]))
        return x, 0.0 * ones, ones
    mean = x[:, history:].mean(axis=1, keepdims=True)
    centred = x - mean
    scale = np.sqrt(np.mean(centred[:, history:] ** 2, axis=1, keepdims=True))
    scale = np.where(is_constant(mean, scale), 1.0, scale)
    return centred / scale, mean, scale


def _state(xs, dt, nde, nts, delay_equivalent, shift_stride=1):
    """Return the standardised training state (B, m, N) and whether it stands in for [X; D; S]."""
    history = history_length(nde, nts, shift_stride)
    n = xs.shape[-1]
    training = xs.shape[1] - history
    delay = nde == 0 or (delay_equivalent and nts > 0 and training - 1 >= n * (history + 1))
    if delay:
        # Pure-delay layout [x_k, x_{k-1}, ..., x_{k-p}]: the paper's [X; S] when nde = 0
        # (lags 0, s, ..., nts s for a shift stride s; the identity is used only for s = 1).
        lagged = lagged_windows(xs, history)
        if shift_stride > 1:
            lagged = lagged[..., ::shift_stride, :]
        return lagged.reshape(xs.shape[0], training, -1), nde > 0
    state = augment(xs, dt, nde, nts, shift_stride)
    derivatives = state[..., n:n * (nde + 1)]
    rms = np.sqrt(np.mean(derivatives ** 2, axis=1, keepdims=True))
    derivatives /= np.where(rms > 0, rms, 1.0)
    return state, False


def _merged(first, second):
    """Concatenate two tuples of per-entry arrays (either may be None)."""
    if first is None:
        return second
    if second is None:
        return first
    return tuple(np.concatenate(pair) for pair in zip(first, second))


def _fit(x, dt, options, modal=False, gram=True):
    """
    Fit every window of ``x`` (B, T, n); the paper's augmented form where needed.

    ``modal`` computes the modes of every window (the modal table); otherwise windows
    whose forecast needs no modes keep only their operator
    (docs/decisions/admd-shortcuts.md).
    """
    nde, nts, stride = options.nde, options.nts, options.shift_stride
    n = x.shape[-1]
    xs, mean, scale = _standardise(x, options.history, options.standardize)
    state, is_delay = _state(xs, dt, nde, nts, options.uses_delay_model, stride)
    # a pure-delay layout (lags 0..p): the forecast state shifts by one block per step
    shift = n if (nde == 0 and stride == 1) or is_delay else 0
    (eigenvalues, amplitudes, modes, rank, operator, direct, gram_count, corrections,
     recurrences) = _regress(state, n, options, modal, gram, shift)
    if is_delay and np.any(rank < state.shape[-1]):
        # The identity needs a full-row-rank delay matrix: fit the degenerate windows (only)
        # with the paper's matrix, zero-padding everyone to its size.
        redo = np.flatnonzero(rank < state.shape[-1])
        paper_state, _ = _state(xs[redo], dt, nde, nts, False, stride)
        size = paper_state.shape[-1]
        grow = size - state.shape[-1]
        eigenvalues = np.pad(eigenvalues, ((0, 0), (0, grow)))
        amplitudes = np.pad(amplitudes, ((0, 0), (0, grow)))
        modes = np.pad(modes, ((0, 0), (0, grow), (0, grow)))
        operator = np.pad(operator, ((0, 0), (0, grow), (0, grow)))
        state = np.pad(state, ((0, 0), (0, 0), (0, grow)))
        # (a delay state is tall, and a window rank deficient there is rank deficient in the
        # paper's state too: neither pass makes recurrences, see _wide_recurrences)
        (eigenvalues[redo], amplitudes[redo], modes[redo], rank[redo], operator[redo],
         direct[redo], _, redone, _) = _regress(paper_state, n, options, modal, gram)
        state[redo] = paper_state
        if redone is not None:
            corrections = _merged(corrections, (redo[redone[0]],) + redone[1:])
    if options.stabilize == 'paper':
        eigenvalues = _paper_stabilised(eigenvalues)
    return _Fit(mean=mean, scale=scale, eigenvalues=eigenvalues, amplitudes=amplitudes,
                physical_modes=modes[:, :n], rank=rank, modes=modes, state=state,
                operator=operator, direct=direct, gram_share=gram_count / x.shape[0],
                stabilize=options.stabilize, corrections=corrections,
                recurrences=recurrences)


def _fit_window(x, dt, options):
    """
    Fit one validated window (T, n) by the shortest exact route, or return None.

    The route of the node's refit (docs/decisions/admd-shortcuts.md): a pure-delay state
    (lags ``0..p``, the paper's ``[X; S]`` or the delay-equivalent model), the exact
    pseudo-inverse, a tall well-conditioned training matrix (normal equations), and no
    eigenvalue that the stabilisation moves. The state is the zero-copy chronological view
    ``[x_{k-p}, ..., x_k]`` of the standardised window; only the ``n`` new-sample rows of the
    operator are solved. Every other window (None) takes :func:`_fit`.
    """
    nde, nts = options.nde, options.nts
    history = options.history
    length, n = x.shape
    training = length - history
    size = n * (history + 1)
    if not (options.exact_pinv and options.shift_stride == 1 and training - 1 >= size
            and (nde == 0 or (options.uses_delay_model and nts > 0))):
        return None
    if options.standardize:
        mean = x[history:].mean(axis=0)
        centred = x - mean
        scale = np.sqrt(np.mean(centred[history:] ** 2, axis=0))
        scale = np.where(is_constant(mean, scale), 1.0, scale)
        xs = centred / scale
    else:
        mean, scale, xs = np.zeros(n), np.ones(n), x
    step = xs.strides
    # row k: x_{k-p}, ..., x_k (oldest first); one copy, so that BLAS can take it
    chronological = np.array(as_strided(xs, shape=(training, size),
                                        strides=(step[0], step[1]), writeable=False))
    before = chronological[:-1]
    gram = before.T @ before
    factor, info = _POTRF(gram)
    if info != 0:
        return None
    rcond, info = _POCON(factor, np.abs(gram).sum(axis=0).max())
    if info != 0 or not rcond > GRAM_MIN_RCOND:
        return None
    solution, info = _POTRS(factor, before.T @ chronological[1:, -n:])     # (N, n)
    if info != 0:
        return None
    # the usual layout [x_k, ..., x_{k-p}]: the blocks reversed
    operator = np.eye(size, k=-n)
    operator[:n] = solution.T.reshape(n, history + 1, n)[:, ::-1].reshape(n, size)
    start = chronological[-1].reshape(history + 1, n)[::-1].reshape(1, size)
    eigenvalues, corrections = None, None
    if options.stabilize != 'none' and options.max_growth != np.inf:
        real, imaginary, _, _, info = _GEEV(operator, compute_vl=0, compute_vr=0)
        if info != 0:
            return None
        eigenvalues = (real + 1j * imaginary)[None]
        if np.any(real * real + imaginary * imaginary > 1.0):    # moved: their modes only
            corrections, bad = _moved_modes(operator[None], eigenvalues, start, n)
            if bad.size:
                return None
            if options.stabilize == 'paper':
                eigenvalues = _paper_stabilised(eigenvalues)
    return _Fit(mean=mean[None, None], scale=scale[None, None], eigenvalues=eigenvalues,
                amplitudes=None, physical_modes=None, rank=np.array([size]), modes=None,
                state=start[None], operator=operator[None], direct=np.ones(1, dtype=bool),
                gram_share=1.0, stabilize=options.stabilize, corrections=corrections,
                well_conditioned=True)
