# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
Augmented dynamic mode decomposition (ADMD) for forecasting ships in waves.

The method of Serani, Dragone, Stern & Diez, "On the use of dynamic mode decomposition for
time-series forecasting of ships operating in waves" (sections 2 and 4):

1. Every variable is standardised (zero mean, unit variance) over the training window.
2. The state is augmented with ``nde`` backward-difference time derivatives and ``nts``
   time-shifted copies, ``X^ = [X; D; S]`` (:mod:`ship_dmd_forecast.augmentation`).
3. ``A = X^' pinv(X^)``, computed directly (no POD truncation); its eigenvalues ``lambda``
   give the continuous frequencies ``omega = ln(lambda) / dt``.
4. With stabilisation, a positive real part of ``omega`` is set to zero (``|lambda| > 1``
   becomes ``lambda / |lambda|``; amplitude and phase kept).
5. The forecast starts from the last snapshot with all modes,
   ``x_{last+j} = Re(Phi mu^j b)``, ``b`` the least-squares modal coordinates of the last
   snapshot; it is returned in the input's units.

Decisions, documented here because the paper leaves them open:

* Standardisation uses the ``m`` training samples (the history rows are scaled with the
  same mean and deviation). A channel whose deviation is zero (or below 1e-12 of its mean)
  keeps scale 1: after centring it is identically zero, its rows of ``A`` are zero, and its
  forecast is the constant it had.
* Derivative rows are computed from the standardised variables and then divided by their
  root mean square over the training window; they are not re-centred, which would break
  the exact linear relation between derivative rows and lagged rows used below. Shift rows
  are copies of standardised variables and need no scaling. Rescaling an input channel
  (a change of units) therefore leaves the forecast unchanged in that channel's units.
* Pseudo-inverse rank rule (MATLAB's ``pinv`` default): singular values of ``X^`` above
  ``max(N, m - 1) * eps * sigma_max`` are kept. The regression is solved in the rank-``r``
  basis, ``A~ = U_r* X^' V_r S_r^-1``, whose eigenvalues are the nonzero eigenvalues of
  ``A`` (exact modes ``Phi = X^' V_r S_r^-1 W``, Tu et al. 2014). The zero eigenvalues that
  rank deficiency creates in ``A`` are never formed, so ``ln(0)`` cannot reach a forecast;
  the modal table also drops any eigenvalue that is exactly zero.
* Structural identity: for ``nts >= 1`` every derivative row is a fixed combination of the
  lagged rows ``x_k .. x_{k-p}``, ``p = max(nts, nde + 1)``, and together with the shift
  rows they span all of them. Hence ``X^ = M H`` with ``H`` the pure-delay (Hankel)
  snapshots and ``M`` of full column rank, and when ``H`` has full row rank (a window of at
  least ``n (p + 1) + 1`` training samples with non-degenerate data)
  ``(M H)^+ = H^+ M^+``: ADMD(nde, nts) and the pure-delay DMD with ``p`` shifts give the
  same forecast and the same nonzero eigenvalues and physical mode shapes. ADMD uses the
  smaller delay model in that case (``delay_equivalent=True``), and the paper's augmented
  matrix otherwise.
* SVD: LAPACK ``gesdd`` through numpy; a window on which it fails to converge is redone
  with scipy's ``gesvd``.
"""
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from .augmentation import augment, check_orders, history_length, lagged_windows

#: Relative deviation below which a channel counts as constant.
CONSTANT_CHANNEL_TOLERANCE = 1e-12
#: Windows per batch chunk in :func:`forecast_windows` (bounds the memory of stacked SVDs).
BATCH_CHUNK = 256


@dataclass(frozen=True)
class ModalTable:
    """
    Modes of a fitted ADMD model, conjugate pairs merged, sorted by frequency.

    Attributes
    ----------
    eigenvalue : ndarray, shape (k,)
        Discrete-time eigenvalue used in the forecast (after stabilisation), one per row;
        for a merged pair the member with positive imaginary part.
    frequency : ndarray, shape (k,)
        Modal frequency ``|Im omega|`` [rad/s], ascending.
    growth_rate : ndarray, shape (k,)
        ``Re omega`` [1/s]; zero or negative with stabilisation.
    participation : ndarray, shape (k,)
        Mean square of the modal coordinate over the training window, ``<|q|^2>``, from
        projecting the standardised training snapshots on the modes (sum over a pair).
        Modes are scaled so that their physical part has unit norm.
    shapes : ndarray, shape (k, n)
        Mode shapes restricted to the ``n`` physical (standardised) variables.

    """

    eigenvalue: np.ndarray
    frequency: np.ndarray
    growth_rate: np.ndarray
    participation: np.ndarray
    shapes: np.ndarray

    def as_array(self):
        """Return ``[frequency, growth_rate, participation]`` as a (k, 3) float array."""
        return np.column_stack((self.frequency, self.growth_rate, self.participation))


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


def _validated(snapshots, dt, history, batch):
    """Return ``snapshots`` as float64 after checking shape, length and finiteness."""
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


def _is_constant(mean, scale):
    """Where a channel of training mean ``mean`` and deviation ``scale`` counts as constant."""
    return (scale <= CONSTANT_CHANNEL_TOLERANCE * np.abs(mean)) | (scale == 0)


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
    return _is_constant(x.mean(axis=-2), x.std(axis=-2))


def _standardise(x, history, standardize=True):
    """Centre and scale ``x`` (B, T, n) with its training-window mean and deviation."""
    if not standardize:
        ones = np.ones((x.shape[0], 1, x.shape[2]))
        return x, 0.0 * ones, ones
    mean = x[:, history:].mean(axis=1, keepdims=True)
    centred = x - mean
    scale = np.sqrt(np.mean(centred[:, history:] ** 2, axis=1, keepdims=True))
    scale = np.where(_is_constant(mean, scale), 1.0, scale)
    return centred / scale, mean, scale


def _state(xs, dt, nde, nts, delay_equivalent):
    """Return the standardised training state (B, m, N) and whether it stands in for [X; D; S]."""
    history = history_length(nde, nts)
    n = xs.shape[-1]
    training = xs.shape[1] - history
    delay = nde == 0 or (delay_equivalent and nts > 0 and training - 1 >= n * (history + 1))
    if delay:
        # Pure-delay layout [x_k, x_{k-1}, ..., x_{k-p}]: the paper's [X; S] when nde = 0.
        lagged = lagged_windows(xs, history)
        return lagged.reshape(xs.shape[0], training, n * (history + 1)), nde > 0
    state = augment(xs, dt, nde, nts)
    derivatives = state[..., n:n * (nde + 1)]
    rms = np.sqrt(np.mean(derivatives ** 2, axis=1, keepdims=True))
    derivatives /= np.where(rms > 0, rms, 1.0)
    return state, False


def _svd(matrices, compute_uv=True):
    """Thin SVD of a stack of matrices, falling back to ``gesvd`` where ``gesdd`` fails."""
    try:
        return np.linalg.svd(matrices, full_matrices=False, compute_uv=compute_uv)
    except np.linalg.LinAlgError:
        parts = [scipy.linalg.svd(matrix, full_matrices=False, compute_uv=compute_uv,
                                  lapack_driver='gesvd') for matrix in matrices]
        if not compute_uv:
            return np.stack(parts)
        return tuple(np.stack(arrays) for arrays in zip(*parts))


def _amplitudes(modes, last):
    """Least-squares modal coordinates of the last snapshots, ``modes (b, N, r)``."""
    if modes.shape[1] == modes.shape[2]:
        try:
            return np.linalg.solve(modes, last[..., None])[..., 0]
        except np.linalg.LinAlgError:
            pass
    return (np.linalg.pinv(modes) @ last[..., None])[..., 0]


def _unit_physical(modes, physical, basis_modes=None):
    """Scale mode columns to unit physical norm; replace vanished exact modes."""
    full = np.linalg.norm(modes, axis=1, keepdims=True)
    if basis_modes is not None:
        # An exact mode vanishes only for lambda = 0, where the projected mode is the
        # eigenvector.
        vanished = full < 1e-10 * full.max(axis=2, keepdims=True)
        modes = np.where(vanished, basis_modes, modes)
        full = np.linalg.norm(modes, axis=1, keepdims=True)
    scale = np.linalg.norm(modes[:, :physical], axis=1, keepdims=True)
    return modes / np.where(scale > 1e-12 * full, scale, full)


def _regress(state, physical, stabilize):
    """
    Fit ``A = X' X^+`` on each window's state (B, m, N) and return padded modal data.

    Windows of full rank ``N`` take the direct route: thin QR ``X^T = Q R``, so that
    ``X^+ = Q R^-T`` and ``A = (X' Q) R^-T``, then the eigenvectors of ``A`` are the modes.
    Rank-deficient windows are solved in the rank-``r`` SVD basis (exact DMD).
    """
    batch, _, size = state.shape
    before = state[:, :-1]                      # X^T (B, m - 1, N): snapshots as rows
    after = state[:, 1:]                        # X'^T
    tall = before.shape[1] >= size
    if tall:
        orthonormal, triangular = np.linalg.qr(before)
        sigma = _svd(triangular, compute_uv=False)
    else:
        # wide: every window takes the SVD route, so one full SVD serves rank and basis
        left, sigma, right_h = _svd(np.swapaxes(before, 1, 2))
    tolerance = max(before.shape[1:]) * np.finfo(float).eps * sigma[:, :1]
    rank = np.count_nonzero(sigma > tolerance, axis=1)
    eigenvalues = np.zeros((batch, size), dtype=complex)
    amplitudes = np.zeros((batch, size), dtype=complex)
    modes = np.zeros((batch, size, size), dtype=complex)
    for r in np.unique(rank):
        group = np.flatnonzero(rank == r)
        if group.size == batch:
            group = slice(None)           # the usual case: no gather copies
        if tall and r == size:
            gain = np.swapaxes(after[group], 1, 2) @ orthonormal[group]          # X' Q
            operator = np.swapaxes(
                np.linalg.solve(triangular[group], np.swapaxes(gain, 1, 2)), 1, 2)
            lam, vectors = np.linalg.eig(operator)
            vectors = _unit_physical(vectors, physical)
        else:
            if tall:
                group_left, group_sigma, group_right_h = _svd(np.swapaxes(before[group], 1, 2))
            else:
                group_left, group_sigma, group_right_h = left[group], sigma[group], right_h[group]
            basis = group_left[:, :, :r]
            projected = (np.swapaxes(after[group], 1, 2)
                         @ (np.swapaxes(group_right_h[:, :r], 1, 2) / group_sigma[:, None, :r]))
            lam, reduced_vectors = np.linalg.eig(np.swapaxes(basis, 1, 2) @ projected)
            vectors = _unit_physical(projected @ reduced_vectors, physical,
                                     basis @ reduced_vectors)
        eigenvalues[group, :r] = lam
        amplitudes[group, :r] = _amplitudes(vectors, state[group, -1])
        modes[group, :, :r] = vectors
    if stabilize:
        eigenvalues = eigenvalues / np.maximum(np.abs(eigenvalues), 1.0)   # Re(omega) <= 0
    return eigenvalues, amplitudes, modes, rank


def _fit(x, dt, nde, nts, stabilize, delay_equivalent, standardize):
    """Fit every window of ``x`` (B, T, n); the paper's augmented form where needed."""
    history = history_length(nde, nts)
    n = x.shape[-1]
    xs, mean, scale = _standardise(x, history, standardize)
    state, is_delay = _state(xs, dt, nde, nts, delay_equivalent)
    eigenvalues, amplitudes, modes, rank = _regress(state, n, stabilize)
    if is_delay and np.any(rank < state.shape[-1]):
        # The identity needs a full-row-rank delay matrix: fit the degenerate windows (only)
        # with the paper's matrix, zero-padding everyone to its size.
        redo = np.flatnonzero(rank < state.shape[-1])
        paper_state, _ = _state(xs[redo], dt, nde, nts, delay_equivalent=False)
        size = paper_state.shape[-1]
        grow = size - state.shape[-1]
        eigenvalues = np.pad(eigenvalues, ((0, 0), (0, grow)))
        amplitudes = np.pad(amplitudes, ((0, 0), (0, grow)))
        modes = np.pad(modes, ((0, 0), (0, grow), (0, grow)))
        state = np.pad(state, ((0, 0), (0, 0), (0, grow)))
        eigenvalues[redo], amplitudes[redo], modes[redo], rank[redo] = _regress(
            paper_state, n, stabilize)
        state[redo] = paper_state
    return _Fit(mean=mean, scale=scale, eigenvalues=eigenvalues, amplitudes=amplitudes,
                physical_modes=modes[:, :n], rank=rank, modes=modes, state=state)


def _forecast(fit, steps):
    """Forecast ``steps`` samples after each window's last snapshot, input units."""
    powers = np.cumprod(np.broadcast_to(fit.eigenvalues[:, None, :],
                                        (fit.eigenvalues.shape[0], steps,
                                         fit.eigenvalues.shape[1])), axis=1)
    coordinates = powers * fit.amplitudes[:, None, :]
    standardised = (coordinates @ np.swapaxes(fit.physical_modes, 1, 2)).real
    return standardised * fit.scale + fit.mean


def _check_steps(steps):
    if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)) or steps < 1:
        raise ValueError(f'steps must be a positive integer, got {steps!r}')


class ADMD:
    """
    Augmented DMD forecaster: configure once, fit and forecast every wave.

    Parameters
    ----------
    nde : int, optional
        Number of backward-difference time derivatives, 0..4 (default 0).
    nts : int, optional
        Number of time-shifted (Hankel) copies, 0..16 (default 0). ``nde = nts = 0`` is
        standard DMD; ``nde = 0, nts = q`` is the pure-delay (Hankel) DMD.
    stabilize : bool, optional
        Set positive continuous growth rates to zero (default True, as in the paper).
    delay_equivalent : bool, optional
        Fit the equivalent pure-delay model when the structural identity holds (default
        True; same forecast, fewer unknowns). False always uses the augmented matrix.
    standardize : bool, optional
        Standardise every variable over the training window (default True, as in the
        paper). False fits the raw data, which keeps an exactly linear system linear
        (centring turns ``x_{k+1} = A x_k`` into an affine map).

    Attributes
    ----------
    history : int
        Leading samples of a window that are history only, ``history_length(nde, nts)``.
    eigenvalues : ndarray
        After :meth:`fit`: the retained discrete-time eigenvalues (stabilised if enabled).
    rank : int
        After :meth:`fit`: the rank kept by the pseudo-inverse rule.

    Examples
    --------
    >>> model = ADMD(nde=2, nts=2)
    >>> model.fit(snapshots, dt)            # doctest: +SKIP
    >>> future = model.forecast(4 * 32)     # doctest: +SKIP

    """

    def __init__(self, nde=0, nts=0, stabilize=True, delay_equivalent=True, standardize=True):
        check_orders(nde, nts)
        self.standardize = bool(standardize)
        self.nde = int(nde)
        self.nts = int(nts)
        self.stabilize = bool(stabilize)
        self.delay_equivalent = bool(delay_equivalent)
        self.history = history_length(self.nde, self.nts)
        self.dt = None
        self.eigenvalues = None
        self.rank = None
        self._fit = None

    def __repr__(self):
        """Return the configuration."""
        return (f'ADMD(nde={self.nde}, nts={self.nts}, stabilize={self.stabilize}, '
                f'delay_equivalent={self.delay_equivalent}, standardize={self.standardize})')

    def fit(self, snapshots, dt):
        """
        Fit the model on one window.

        Parameters
        ----------
        snapshots : array_like, shape (T, n)
            Uniformly sampled variables, oldest first, any units. The first
            ``self.history`` rows are history only; the remaining ``m = T - history`` rows
            are the training snapshots (``T = 32 NIW + history`` for NIW waves).
        dt : float
            Sample step [s].

        Returns
        -------
        ADMD
            ``self``.

        Raises
        ------
        ValueError
            If the array is not 2-D, has no variables, is too short for the setup, holds
            NaN or inf, or ``dt`` is not positive.

        """
        x = _validated(snapshots, dt, self.history, batch=False)
        self._fit = _fit(x[None], float(dt), self.nde, self.nts, self.stabilize,
                         self.delay_equivalent, self.standardize)
        self.dt = float(dt)
        self.rank = int(self._fit.rank[0])
        self.eigenvalues = self._fit.eigenvalues[0, :self.rank]
        return self

    def _fitted(self):
        if self._fit is None:
            raise ValueError('call fit() before forecast() or modes()')
        return self._fit

    def forecast(self, steps):
        """
        Forecast the ``steps`` samples after the last snapshot.

        Parameters
        ----------
        steps : int
            Number of future samples (``32 NOW`` for NOW waves).

        Returns
        -------
        ndarray, shape (steps, n)
            Forecast in the units of the fitted snapshots.

        """
        _check_steps(steps)
        return _forecast(self._fitted(), int(steps))[0]

    def modes(self):
        """Return the modal table of the fitted window (see :class:`ModalTable`)."""
        fit = self._fitted()
        rank = self.rank
        lam = fit.eigenvalues[0, :rank]
        modes = fit.modes[0, :, :rank]
        coordinates = np.linalg.pinv(modes) @ fit.state[0].T          # q_k, (r, m)
        participation = np.mean(np.abs(coordinates) ** 2, axis=1)
        keep = (lam.imag >= 0) & (lam != 0)
        participation = np.where(lam.imag > 0, 2.0, 1.0) * participation
        omega = np.log(lam[keep]) / self.dt
        order = np.argsort(np.abs(omega.imag), kind='stable')
        n = fit.physical_modes.shape[1]
        return ModalTable(eigenvalue=lam[keep][order], frequency=np.abs(omega.imag)[order],
                          growth_rate=omega.real[order],
                          participation=participation[keep][order],
                          shapes=modes[:n, keep][:, order].T)


class Persistence:
    """Baseline forecaster holding the last observed value, with the ADMD fit/forecast API."""

    history = 0

    def __init__(self):
        self._last = None

    def fit(self, snapshots, dt):
        """Remember the last snapshot of ``snapshots`` (T, n); ``dt`` [s] is validated."""
        x = _validated(snapshots, dt, 0, batch=False)
        self._last = x[-1].copy()
        return self

    def forecast(self, steps):
        """Return the last snapshot repeated ``steps`` times, shape (steps, n)."""
        _check_steps(steps)
        if self._last is None:
            raise ValueError('call fit() before forecast()')
        return np.tile(self._last, (int(steps), 1))


def forecast_windows(windows, dt, steps, nde=0, nts=0, stabilize=True, delay_equivalent=True,
                     standardize=True):
    """
    Fit ADMD on every window of a batch and forecast each, with stacked linear algebra.

    The result equals ``ADMD(nde, nts, stabilize).fit(w, dt).forecast(steps)`` for every
    window ``w``; this is the fast path for statistical studies.

    Parameters
    ----------
    windows : array_like, shape (B, T, n)
        Windows, each laid out as in :meth:`ADMD.fit`.
    dt : float
        Sample step [s].
    steps : int
        Forecast length in samples.
    nde, nts, stabilize, delay_equivalent, standardize
        As in :class:`ADMD`.

    Returns
    -------
    ndarray, shape (B, steps, n)
        Forecasts in the input units.

    """
    check_orders(nde, nts)
    _check_steps(steps)
    x = _validated(windows, dt, history_length(nde, nts), batch=True)
    out = np.empty((x.shape[0], int(steps), x.shape[2]))
    for start in range(0, x.shape[0], BATCH_CHUNK):
        chunk = x[start:start + BATCH_CHUNK]
        fit = _fit(chunk, float(dt), nde, nts, stabilize, delay_equivalent, standardize)
        out[start:start + BATCH_CHUNK] = _forecast(fit, int(steps))
    return out
