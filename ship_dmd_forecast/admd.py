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
  same mean and deviation). A channel whose deviation is zero (or below 1e-12 of its mean:
  the package's one rule, :func:`ship_dmd_forecast.metrics.is_constant`)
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

Shortcuts: the same forecast (in exact arithmetic) by less work. Each applies only where
its condition holds and is checked per window; every other window takes the route above.
Measured against the full route on the committed bags (fit + 128 steps, every setup
kind): largest relative differences 4e-8 with ``'paper'`` and ``'clip'`` and 1e-5 with
``'none'`` (unstabilised growing modes), in every window of the order of what the full
route itself moves when its input is perturbed by 1e-15 relative (these records have
``cond(X^)`` 1e5 to 1e9); on noisy data (``cond(X^) ~ 1e2``) 1e-12. Wide windows as
recurrences (below; KCS, 60 windows of each of nine wide setups): up to 2.4e-7 with
``'paper'`` and 1.1e-7 with ``'clip'``, where the full route moves by up to 2.3e-6 under
the same 1e-15 perturbation.

* *No eigenvalue moved: forecast by recursion.* With ``stabilize='none'``, ``'clip'`` with
  ``max_growth = inf``, or ``'paper'``/``'clip'`` when every ``|lambda| <= 1``, the modal
  forecast ``Phi mu^j b`` of a full-rank tall window is ``A^j x_last`` (``b`` solves
  ``Phi b = x_last`` exactly), so no eigenvectors are computed: ``eigvals`` decides (and
  ``'none'`` computes no eigenvalues at all until :attr:`ADMD.eigenvalues` is read), then
  ``A`` is applied step by step (batches) or by doubling, ``Z[L:2L] = Z[:L] (A^L)^T``
  (single small windows). Doubling loses ``eps ||A^L||``, so it is used only on
  well-conditioned windows (normal equations accepted, below); a single ill-conditioned
  window takes the modal form from a full ``eig`` instead, which is cheaper than stepping.
* *Moved eigenvalues of a pure-delay state: only their modes.* For a delay layout
  (``nde = 0`` with consecutive shifts, or the delay-equivalent model) ``A`` is a block
  companion, whose eigenvectors follow from ``n x n`` null vectors of its matrix
  polynomial (:func:`_moved_modes`). The forecast is the recursion plus, for each moved
  eigenvalue, ``v b (mu^j - lambda^j)`` (``'paper'``) or ``v b (capped lambda^j -
  lambda^j)`` (``'clip'``): the modal form with the moved terms replaced. Not used when a
  moved eigenvalue is ill-conditioned (``|w^H v| / (|w| |v|) <= 1e-4``,
  :data:`CORRECTION_MIN_COSINE`), or, at forecast time, when ``|lambda|^steps > 1e4``
  (:data:`CORRECTION_MAX_GROWTH`: the recursion would carry that growth with relative
  error ``eps``); those windows take the full ``eig``. Other states with a moved
  eigenvalue take the full ``eig`` of ``A``. A batch first probes 8 windows
  (:data:`PROBE_WINDOWS`): when most of them would need the full ``eig`` anyway (KCS,
  NTS 16), every window takes it directly, since eigenvalues first would only add to it.
* *Exact shift rows.* In a delay layout the columns ``n:`` of ``X'^T`` are columns of
  ``X^T``, so their least-squares rows of ``A`` are exactly the shift; only the ``n``
  new-sample rows are solved, and the shift rows are set exactly.
* *Normal equations instead of QR* for a tall window when LAPACK's 1-norm estimate
  (``pocon``) gives ``1 / cond(X X^T) > 1e-6`` (:data:`GRAM_MIN_RCOND`; the normal
  equations then lose at most ``~2e-10`` relative); otherwise the thin QR. A Gram matrix
  that is not positive definite also falls back. A batch probes its first window and
  forms no Gram matrices when it fails, and :func:`forecast_windows` stops trying after a
  chunk where fewer than half of the windows pass (smooth simulated records fail it:
  ``cond(X^) ~ 1e5-1e9``).
* *Rank without an SVD.* A tall window is full rank by the pseudo-inverse rule when the
  ``trcon`` estimate of ``cond_1(R)`` is below ``1 / (100 N max(N, m - 1) eps)``
  (``cond_2 <= N cond_1``, and a factor 100 for the estimate); otherwise the singular
  values of ``R`` decide, as before. Windows accepted by the normal equations are full
  rank by a wide margin.
* *Wide windows in the QR basis.* A window with fewer training snapshots than state rows
  (``m - 1 < N``, e.g. NIW 1-4 with many shifts) that is of full column rank is solved
  with a thin QR ``X^ = Q R`` instead of a full SVD: ``A~ = Q^T X' R^-1`` is the SVD-basis
  operator up to an orthogonal similarity, and ``b = W^-1 R e_r`` replaces the
  pseudo-inverse of the modes (:func:`_regress_wide`). Rank-deficient windows, vanishing
  exact modes (``lambda = 0``), and every window with ``rank`` or ``ridge`` keep the SVD.
* *Wide windows as scalar recurrences.* There, ``A~`` is similar to the companion matrix of
  ``c = X^+ x_m``, and the forecast ``A^j x_m`` is the recurrence
  ``x_t = sum_i c_i x_(t-r-1+i)`` of the physical rows (:func:`_wide_recurrences`): the
  eigenvalues of the companion without vectors decide which are moved, and only the moved
  modes are formed, in closed form, as corrections of the recurrence (as for a delay
  layout). The modal table, defective moved eigenvalues and, at forecast time,
  ``|lambda|^steps > 1e4`` take the QR basis. KCS, NIW 4, NTS 16 (127 snapshots, 187
  states, 60 windows, one BLAS thread): 16 ms per window against 23 ms.
* *The node's refit* (:meth:`ADMD.fit`, one window) takes the shortest route when it
  applies (:func:`_fit_window`): a delay layout built as one zero-copy strided view of
  the standardised window, the normal equations, ``geev`` without vectors called
  directly, and the options validated once in the constructor. The modal table
  (:meth:`ADMD.modes`) refits that window with every mode on first use.
* Not adopted: updating the Gram or QR factors as the window slides by one wave. A wave is
  32 of 256 rows, and the factors must be downdated by the 32 leaving rows: a Cholesky
  downdate loses ``cond^2`` accuracy on exactly the ill-conditioned records where the QR
  is needed, and where the normal equations are accepted forming ``X X^T`` anew is a
  single ``syrk`` of a few microseconds, far below the eigenvalue cost it would save
  nothing from.

Options beyond the paper (keywords of :class:`ADMD` and :func:`forecast_windows`; the
defaults are the paper's method, bit for bit). Measurements: ``bench/bench_stabilisation.py``
(median variable-averaged NRMSE over held-out random windows of the committed bags, at
NOW = 1/2/4; defaults were chosen by the reasons given, not from these windows):

* ``stabilize='clip'`` caps each modal coordinate's growth factor ``|lambda^j|`` at
  ``max_growth`` (default 2, the 95th-to-50th percentile ratio of a Rayleigh wave envelope:
  a mode may grow as much as a wave group does, no more), keeping the phase ``j arg lambda``.
  Reason: the fitted expansion is ill-conditioned (KCS: cond(Phi) ~ 1e6, large pairs
  cancelling), so moving any eigenvalue, as the paper does, breaks the cancellation from
  the first step; capping leaves every forecast sample untouched until some mode has grown
  by ``max_growth``, and bounds the forecast at all times. ``max_growth = 1`` is the
  paper's stabilisation, ``inf`` none. Measured (seed 0, 200 windows): KCS (8, 0, 16)
  0.010/0.060/0.31 against paper 0.32/0.45/0.68 and none 0.011/0.032/0.22 with 4 % of
  windows blowing up (NRMSE > 2 at NOW 4) against 0 % clipped; 5415M (8, 2, 2)
  0.30/0.56/0.86 against paper 0.33/0.59/0.83 and none 0.31/0.56/0.89 (blow-ups: clip 5 %,
  paper 1 %, none 10 %). Two other candidates were measured (seed 1, 60 windows) and
  dropped: stabilising only the eigenvalues with ``|lambda|^steps > 1.5`` or
  ``2`` over the horizon (KCS (8, 0, 16) 0.12-0.15 at NOW 1: the moved modes still break
  the cancellation) and re-fitting the amplitudes of the stabilised modes by (regularised)
  least squares over the last ``p + 2 .. 32`` snapshots (KCS NOW 1 0.4-4.7, worse than the
  paper: no amplitudes make moved eigenvalues reproduce the data).
* ``rank``: ``'optimal'`` is Gavish & Donoho's (2014) hard threshold for unknown noise,
  ``omega(beta) median(sigma)`` with their cubic ``omega``; a float the energy fraction;
  an int a fixed rank; all capped by the pinv rank. Gavish-Donoho assumes white noise in
  every entry, while the rows of a delay/augmented state repeat the same noise, so it is
  only a heuristic here. Measured: it raises NOW 1 NRMSE on every bag (noisy 5415M (8, 2, 2)
  0.44 to 0.57, KCS (8, 0, 16) 0.32 to 0.36 with paper stabilisation), as does 0.999 of
  the energy: the small singular values carry the cancelling modes and short-term skill.
* ``ridge``: Tikhonov ``A = X' X^T (X X^T + ridge sigma_max^2 I)^-1`` on the standardised
  (augmented) regressor, relative to ``sigma_max^2`` so that it does not depend on the
  window length or the number of variables (``sigma_max^2`` grows with both). Measured:
  ``1e-6`` helps 5415M at NOW 2/4 (clean (8, 0, 16) 0.66/0.92 to 0.59/0.86) and hurts KCS
  (NOW 1 0.32 to 0.44); ``1e-4`` hurts both.
* ``shift_stride = s`` spaces the ``nts`` shifts by ``s`` samples (memory ``nts s`` for the
  same state size). With ``nde = 0`` and ``s = 1`` the forecast is the least-squares VAR
  with lags ``0..nts`` in companion form; with ``s > 1`` the next state holds the samples
  ``x_{k+1-j s}``, which are not in the current state, so DMD regresses them and only the
  first forecast step equals the VAR with lags ``0, s, .., nts s`` (tested).
* The structural identity (delay-equivalent model) needs the exact pseudo-inverse and
  consecutive shifts: a truncated or regularised pseudo-inverse of ``M H`` is not
  ``H^+ M^+``, and with ``s > 1`` the derivative rows need lags that the strided delay
  state lacks. With ``rank``, ``ridge`` or ``shift_stride > 1`` the augmented matrix is
  always used.
"""
from dataclasses import dataclass

import numpy as np
from numpy.lib.stride_tricks import as_strided
import scipy.linalg
from scipy.linalg import lapack

from .augmentation import augment, check_orders, history_length, lagged_windows
from .metrics import is_constant
from .validation import check_steps, validated_snapshots

#: Windows per batch chunk in :func:`forecast_windows` (bounds the memory of stacked SVDs).
BATCH_CHUNK = 256
#: Smallest 1-norm estimate of ``1 / cond(X X^T)`` at which the normal equations replace the QR
#: (there they lose at most ``cond(X^)^2 eps ~ 2e-10`` relative).
GRAM_MIN_RCOND = 1e-6
#: Largest growth ``max |lambda|^steps`` of a moved mode for which the forecast is the
#: recursion plus a correction of the moved modes; beyond it the recursion would carry the
#: moved modes' growth with ``eps`` relative error, so the window takes the full modal form.
CORRECTION_MAX_GROWTH = 1e4
#: Smallest ``|w^H v| / (|w| |v|)`` of a moved mode (``w``, ``v`` its left and right
#: eigenvectors); below it the eigenvalue is (nearly) defective and the full ``eig`` is used.
CORRECTION_MIN_COSINE = 1e-4
#: Windows of a batch probed for whether eigenvalues first pay (see :func:`_regress`).
PROBE_WINDOWS = 8
#: Cost of one numpy call in flops, for choosing how :func:`_propagate` steps (~2 us).
DOUBLING_CALL_FLOPS = 8000
_POTRF, _POCON, _POTRS, _TRCON, _GEEV = lapack.get_lapack_funcs(
    ('potrf', 'pocon', 'potrs', 'trcon', 'geev'), dtype=np.float64)
#: Stabilisation modes (``True`` means ``'paper'``, ``False`` means ``'none'``).
STABILIZATION_MODES = ('paper', 'none', 'clip')
#: Default cap of a modal coordinate's growth factor ``|lambda^j|`` in the ``'clip'`` mode:
#: the ratio of the 95th to the 50th percentile of a Rayleigh wave envelope,
#: ``sqrt(ln 20 / ln 2) = 2.08``, rounded.
DEFAULT_MAX_GROWTH = 2.0
#: Gavish & Donoho (2014), eq. (5): ``omega(beta) ~ 0.56 beta^3 - 0.95 beta^2 + 1.82 beta +
#: 1.43`` for a matrix of aspect ratio ``beta`` and unknown noise level (highest power first).
GAVISH_DONOHO_OMEGA = (0.56, -0.95, 1.82, 1.43)


def gavish_donoho_omega(beta):
    """
    Return the optimal hard-threshold coefficient for singular values, unknown noise.

    Gavish & Donoho, "The optimal hard threshold for singular values is 4/sqrt(3)", IEEE
    Trans. Inf. Theory 60(8), 2014: singular values below ``omega(beta) * median(sigma)``
    are noise. This is their cubic approximation of ``lambda*(beta) / sqrt(mu_beta)``
    (``mu_beta`` the Marchenko-Pastur median).

    Parameters
    ----------
    beta : float
        Aspect ratio ``min(rows, columns) / max(rows, columns)``, in (0, 1].

    Returns
    -------
    float
        ``omega(beta)`` (dimensionless), 2.86 for a square matrix.

    """
    return float(np.polyval(GAVISH_DONOHO_OMEGA, beta))


@dataclass(frozen=True)
class _Options:
    """Validated configuration shared by :class:`ADMD` and :func:`forecast_windows`."""

    nde: int
    nts: int
    stabilize: str              # one of STABILIZATION_MODES
    delay_equivalent: bool      # requested; used only where the identity holds
    standardize: bool
    rank: object                # None, 'optimal', float in (0, 1) or int >= 1
    ridge: float                # Tikhonov weight relative to sigma_max^2
    shift_stride: int           # samples between time-shifted copies
    max_growth: float           # 'clip' only, else None
    history: int

    @property
    def exact_pinv(self):
        """Whether the regression is the paper's exact pseudo-inverse."""
        return self.rank is None and self.ridge == 0.0

    @property
    def uses_delay_model(self):
        """Whether the structural identity lets the pure-delay model stand in."""
        return self.delay_equivalent and self.exact_pinv and self.shift_stride == 1


_RANK_MESSAGE = "rank must be None, 'optimal', a float in (0, 1) or a positive integer, got "


def _options(nde, nts, stabilize, delay_equivalent, standardize, rank, ridge, shift_stride,
             max_growth):
    """Validate every option once and return them as :class:`_Options`."""
    check_orders(nde, nts, shift_stride)
    if stabilize is True or stabilize is False:
        mode = 'paper' if stabilize else 'none'
    elif isinstance(stabilize, str) and stabilize in STABILIZATION_MODES:
        mode = stabilize
    else:
        raise ValueError(f'stabilize must be True, False or one of {STABILIZATION_MODES}, '
                         f'got {stabilize!r}')
    if max_growth is None:
        growth = DEFAULT_MAX_GROWTH if mode == 'clip' else None
    elif mode != 'clip':
        raise ValueError(f"max_growth applies only to stabilize='clip', not {mode!r}")
    elif isinstance(max_growth, bool) or not isinstance(max_growth, (int, float, np.number)) \
            or not max_growth >= 1.0:
        raise ValueError(f'max_growth must be a number >= 1 (modal growth factor), '
                         f'got {max_growth!r}')
    else:
        growth = float(max_growth)
    if rank is None or (isinstance(rank, str) and rank == 'optimal'):
        pass
    elif isinstance(rank, (bool, np.bool_)):
        raise ValueError(_RANK_MESSAGE + repr(rank))
    elif isinstance(rank, (int, np.integer)):
        if rank < 1:
            raise ValueError(f'rank must be a positive integer, got {rank}')
        rank = int(rank)
    elif isinstance(rank, (float, np.floating)):
        if not 0.0 < rank < 1.0:
            raise ValueError(f'a float rank is an energy fraction in (0, 1), got {rank}')
        rank = float(rank)
    else:
        raise ValueError(_RANK_MESSAGE + repr(rank))
    if isinstance(ridge, bool) or not isinstance(ridge, (int, float, np.number)) or \
            not (np.isfinite(ridge) and ridge >= 0):
        raise ValueError(f'ridge must be a finite number >= 0 (relative to sigma_max^2), '
                         f'got {ridge!r}')
    return _Options(nde=int(nde), nts=int(nts), stabilize=mode,
                    delay_equivalent=bool(delay_equivalent), standardize=bool(standardize),
                    rank=rank, ridge=float(ridge), shift_stride=int(shift_stride),
                    max_growth=growth, history=history_length(nde, nts, shift_stride))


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


def _retained_rank(sigma, shape, rule):
    """
    Return the rank kept per window from singular values ``sigma`` (B, k), descending.

    ``shape`` is that of the regressor matrix ``X^`` (rows, columns). The pseudo-inverse
    rule's numerical rank is an upper bound of every rule.
    """
    tolerance = max(shape) * np.finfo(float).eps * sigma[:, :1]
    numerical = np.count_nonzero(sigma > tolerance, axis=1)
    if rule is None:
        return numerical
    if rule == 'optimal':
        beta = min(shape) / max(shape)
        threshold = gavish_donoho_omega(beta) * np.median(sigma, axis=1, keepdims=True)
        chosen = np.count_nonzero(sigma > threshold, axis=1)
    elif isinstance(rule, float):
        energy = np.cumsum(sigma ** 2, axis=1)
        # smallest r whose leading singular values hold the fraction of the energy
        chosen = 1 + np.count_nonzero(energy < rule * energy[:, -1:], axis=1)
    else:
        chosen = np.full(sigma.shape[0], rule)
    return np.minimum(np.maximum(chosen, 1), numerical)


def _gram_operators(before, after, shift=0):
    """
    Solve the normal equations of the windows whose Gram matrix is safely conditioned.

    ``G = X X^T`` (Cholesky) and ``A^T = G^-1 X X'^T``, only where LAPACK's 1-norm estimate
    of ``1 / cond(G)`` exceeds :data:`GRAM_MIN_RCOND` (the normal equations lose
    ``cond(X^)^2 eps``). With ``shift = n`` the state is a pure-delay layout: the columns
    ``n:`` of ``X'^T`` are the columns ``:-n`` of ``X^T``, whose least-squares operator
    rows are exactly the shift, so only the first ``n`` rows are solved. Returns the
    solved window indices and their operators.
    """
    batch, _, size = before.shape
    gram = np.swapaxes(before, 1, 2) @ before
    norms = np.abs(gram).sum(axis=1).max(axis=1)           # 1-norm of the symmetric G
    solved, operators = [], []
    for window in range(batch):
        factor, info = _POTRF(gram[window])
        if info != 0:
            continue
        rcond, info = _POCON(factor, norms[window])
        if info != 0 or not rcond > GRAM_MIN_RCOND:
            continue
        data = before[window]
        if shift:
            top, _ = _POTRS(factor, data.T @ after[window, :, :shift])
            operator = np.zeros((size, size))
            operator[:shift] = top.T
            operator[shift:, :-shift] = np.eye(size - shift)
        else:
            solution, _ = _POTRS(factor, data.T @ after[window])
            operator = solution.T
        solved.append(window)
        operators.append(operator)
    if not solved:
        return np.zeros(0, dtype=int), None
    return np.asarray(solved), np.stack(operators)


def _eigenvalues(matrices):
    """Eigenvalues only of real matrices (b, N, N), LAPACK ``geev`` without vectors."""
    if matrices.shape[0] == 1:               # the node's single window: skip numpy's wrapper
        real, imaginary, _, _, info = _GEEV(matrices[0], compute_vl=0, compute_vr=0)
        if info == 0:
            return (real + 1j * imaginary)[None]
    return np.linalg.eigvals(matrices)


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


def _surely_full_rank(triangular, rows):
    """
    Where the pseudo-inverse rule keeps every column of ``X^T = Q R``, without an SVD.

    LAPACK's 1-norm estimate of ``cond_1(R)`` (``trcon``) bounds ``cond_2 <= N cond_1``;
    estimates can be low, so a margin of 100 is kept below the rule's limit
    ``1 / (max(N, m - 1) eps)``. Windows not shown full rank get their singular values.
    """
    size = triangular.shape[-1]
    limit = 1.0 / (100.0 * size * max(size, rows) * np.finfo(float).eps)
    sure = np.zeros(triangular.shape[0], dtype=bool)
    for i, matrix in enumerate(triangular):
        rcond, info = _TRCON(matrix, norm='1', uplo='U', diag='N')
        sure[i] = info == 0 and rcond > 0 and 1.0 / rcond < limit
    return sure


def _regress(state, physical, options=None, modal=False, gram=True, shift=0):
    """
    Fit ``A = X' X^+`` on each window's state (B, m, N); see the module's Shortcuts.

    Full-rank tall windows with the exact pseudo-inverse get their operator ``A`` from the
    normal equations where the Gram matrix is well conditioned (``gram``), else from the
    thin QR ``X^T = Q R``: ``X^+ = Q R^-T``, ``A = (X' Q) R^-T``; with ``shift = n`` (a
    pure-delay layout) only the ``n`` new-sample rows are solved. Their eigenvalues come
    first (``eigvals``); eigenvectors are computed only where ``modal`` asks for them or a
    stabilisation moves an eigenvalue (for a delay layout, of the moved eigenvalues only,
    :func:`_moved_modes`), and the other windows keep ``A`` for the forecast by recursion.
    Wide full-rank windows become scalar recurrences (:func:`_wide_recurrences`), or, with
    ``modal`` or a defective moved eigenvalue, are solved in their QR basis
    (:func:`_regress_wide`). Rank-deficient windows, and every window with a rank rule or a
    ridge, are solved in the rank-``r`` SVD basis (exact DMD) with their modes:
    ``A = X' V_r F U_r*``, filter factors ``F = S_r / (S_r^2 + ridge sigma_max^2)``
    (``S_r^-1`` without ridge).

    Returns
    -------
    eigenvalues, amplitudes, modes, rank, operator, direct, gram_count, corrections, \
    recurrences
        Padded eigenvalues (B, N) as fitted, modal coordinates (B, N), modes (B, N, N),
        retained ranks (B,), operators (B, N, N), where the forecast is by recursion
        with the operator (B,; modal data are zero there), how many windows the normal
        equations solved, the moved modes of recursion windows (:func:`_moved_modes`,
        :func:`_wide_recurrences`) and the recurrence windows with their coefficients
        (``(windows, c)`` or None; neither direct nor modal).

    """
    if options is None:
        options = _options(0, 0, 'paper', True, True, None, 0.0, 1, None)
    exact = options.exact_pinv
    batch, _, size = state.shape
    before = state[:, :-1]                      # X^T (B, m - 1, N): snapshots as rows
    after = state[:, 1:]                        # X'^T
    tall = before.shape[1] >= size
    eigenvalues = np.zeros((batch, size), dtype=complex)
    amplitudes = np.zeros((batch, size), dtype=complex)
    modes = np.zeros((batch, size, size), dtype=complex)
    operator = np.zeros((batch, size, size))
    rank = np.zeros(batch, dtype=int)
    known = np.zeros(batch, dtype=bool)        # operator formed (full rank, exact)
    if tall and exact:
        if gram and batch > 1:
            # probe one window first: records that fail the test fail it everywhere
            gram = _gram_operators(before[:1], after[:1], shift)[0].size > 0
        solved, operators = _gram_operators(before, after, shift) if gram \
            else (np.zeros(0, dtype=int), None)
        if solved.size:
            operator[solved] = operators
            known[solved] = True
        rest = np.flatnonzero(~known)
        if rest.size:
            group = slice(None) if rest.size == batch else rest
            orthonormal, triangular = np.linalg.qr(before[group])
            sure = _surely_full_rank(triangular, before.shape[1])
            if not sure.all():
                sigma = _svd(triangular[~sure], compute_uv=False)
                tolerance = max(before.shape[1:]) * np.finfo(float).eps * sigma[:, :1]
                sure[~sure] = np.count_nonzero(sigma > tolerance, axis=1) == size
            full = rest[sure]
            if full.size:
                local = np.flatnonzero(sure)
                if full.size == rest.size:
                    local = slice(None)
                rows = slice(None, shift) if shift else slice(None)   # delay: new sample
                gain = np.swapaxes(after[full][:, :, rows], 1, 2) @ orthonormal[local]
                operator[full, rows] = np.swapaxes(
                    np.linalg.solve(triangular[local], np.swapaxes(gain, 1, 2)), 1, 2)
                if shift:                   # the shift rows of the least squares, exactly
                    operator[full, shift:] = np.eye(size)[:-shift]
                known[full] = True
    direct = known.copy()
    if known.any():
        fitted = np.flatnonzero(known)
        rank[fitted] = size
        group = slice(None) if fitted.size == batch else fitted
        moving = options.stabilize != 'none' and options.max_growth != np.inf
        if not modal and moving and fitted.size >= 4 * PROBE_WINDOWS:
            # probe a few windows: where most need a full eig anyway (ill-conditioned moved
            # eigenvalues), computing the eigenvalues first would only add to it
            probe = fitted[:PROBE_WINDOWS]
            lam = _eigenvalues(operator[probe])
            needs = np.any(np.abs(lam) > 1.0, axis=1)
            if shift and needs.any():
                bad = _moved_modes(operator[probe], lam, state[probe, -1], shift)[1]
                needs = np.isin(np.arange(PROBE_WINDOWS), bad)
            modal = needs.mean() > 0.5
        if modal:
            eigenvectors = np.ones(fitted.size, dtype=bool)
        else:
            lam = _eigenvalues(operator[group])
            eigenvalues[group] = lam
            if options.stabilize == 'none' or options.max_growth == np.inf:
                eigenvectors = np.zeros(fitted.size, dtype=bool)
            else:                                   # 'paper' or 'clip' would move one
                eigenvectors = np.any(np.abs(lam) > 1.0, axis=1)
        corrections = None
        if eigenvectors.any() and shift and not modal:
            moved = fitted[eigenvectors]
            corrections, bad = _moved_modes(operator[moved], eigenvalues[moved],
                                            state[moved, -1], shift)
            if corrections is not None:
                corrections = (moved[corrections[0]],) + corrections[1:]
            eigenvectors = np.isin(fitted, moved[bad])
        if eigenvectors.any():
            moved = fitted[eigenvectors]
            lam, vectors = np.linalg.eig(operator[moved])
            vectors = _unit_physical(vectors, physical)
            eigenvalues[moved] = lam
            amplitudes[moved] = _amplitudes(vectors, state[moved, -1])
            modes[moved] = vectors
            direct[moved] = False
    else:
        corrections = None
    recurrences = None
    if not tall and exact:
        columns = before.shape[1]
        wide = np.arange(batch)                     # windows for the modal QR route
        if not modal:
            moving = options.stabilize != 'none' and options.max_growth != np.inf
            taken, lam, coefficients, corrections, wide = _wide_recurrences(
                before, after, physical, moving)
            if taken.size:
                eigenvalues[taken, :columns], rank[taken] = lam, columns
                known[taken] = True
                recurrences = (taken, coefficients)
                if corrections is not None:
                    corrections = (taken[corrections[0]],) + corrections[1:]
        if wide.size:
            solved_wide = _regress_wide(before[wide], after[wide], physical)
            if solved_wide is not None:
                local, lam, amp, vectors = solved_wide
                taken = wide[local]
                eigenvalues[taken, :columns], amplitudes[taken, :columns] = lam, amp
                modes[taken, :, :columns], rank[taken] = vectors, columns
                known[taken] = True
    basis_route = np.flatnonzero(~known)
    if basis_route.size:
        sub = state[basis_route] if basis_route.size < batch else state
        lam, amp, vec, r = _regress_basis(sub, physical, options)
        eigenvalues[basis_route], amplitudes[basis_route] = lam, amp
        modes[basis_route], rank[basis_route] = vec, r
    gram_count = solved.size if tall and exact else 0
    return (eigenvalues, amplitudes, modes, rank, operator, direct, gram_count, corrections,
            recurrences)


def _merged(first, second):
    """Concatenate two tuples of per-entry arrays (either may be None)."""
    if first is None:
        return second
    if second is None:
        return first
    return tuple(np.concatenate(pair) for pair in zip(first, second))


def _wide_full_rank(before):
    """
    Thin QR ``X^ = Q R`` of wide windows (``m - 1 < N``), kept where of full column rank.

    Returns
    -------
    windows, orthonormal, triangular
        The windows of full column rank by the pseudo-inverse rule, and their ``Q`` (k, N, r)
        and ``R`` (k, r, r).

    """
    batch, columns, size = before.shape
    orthonormal, triangular = np.linalg.qr(np.swapaxes(before, 1, 2))    # (b, N, r), (b, r, r)
    sure = _surely_full_rank(triangular, size)
    if not sure.all():
        sigma = _svd(triangular[~sure], compute_uv=False)
        tolerance = max(size, columns) * np.finfo(float).eps * sigma[:, :1]
        sure[~sure] = np.count_nonzero(sigma > tolerance, axis=1) == columns
    windows = np.flatnonzero(sure)
    group = slice(None) if windows.size == batch else windows
    return windows, orthonormal[group], triangular[group]


def _wide_recurrences(before, after, physical, moving):
    """
    Wide full-rank windows as the scalar recurrence that exact DMD is there, without ``eig``.

    With ``X^ = Q R`` of full column rank ``r = m - 1``, ``X'`` is ``X^`` shifted by one
    snapshot, ``X' = X^ S + x_m e_r^T`` (``S``: ones below the diagonal), so
    ``R^-1 A~ R = X^+ X' = C = S + c e_r^T``, a companion matrix with ``c = X^+ x_m =
    R^-1 Q^T x_m`` (the companion form of DMD, Rowley et al. 2009). The forecast
    ``A^j x_m = X' C^(j-1) c`` is the order-``r`` recurrence
    ``x_t = sum_i c_i x_(t-r-1+i)`` of the states, and of their physical rows alone
    (:func:`_recurrence_forecast`). The eigenvalues are those of ``C`` (``geev`` without
    vectors, on a matrix already Hessenberg). For a moved one (``|lambda| > 1``, with
    ``moving``) the right eigenvector of ``C`` is ``w_r = 1``, ``w_i = (w_(i-1) + c_i) /
    lambda`` (the division damps rounding) and the left one ``v_i = lambda^(i-r)``; the mode's
    physical shape is ``X'_phys w`` and the coordinate of ``x_m`` is ``b = 1 / (v . w)``, so
    the stabilised forecast is the recurrence plus the moved terms, as for
    :func:`_moved_modes`. A window with a defective moved eigenvalue (``v . w = 0``: a
    coordinate that is not finite) is returned as ``bad``, for :func:`_regress_wide`. The
    cosine test of :func:`_moved_modes` does not carry over: in the basis of ``C`` the
    cosines shrink with ``cond(R)`` (below 1e-4 in 59 of 60 KCS windows of NIW 4, NTS 16)
    while the forecast stays accurate. Against evaluations in 40-60 digits (mpmath): the
    worst window without stabilisation (NIW 4, NDE 4, NTS 16) had relative error 4e-8 by
    this route and 0.17 by the modal form of :func:`_regress_wide`, whose modes cancel; the
    worst with ``'paper'`` (NIW 4, NDE 2, NTS 16) 1.0e-7 against 2.1e-8, both below the
    1.6e-7 that a 1e-15 relative perturbation of the input moves the full route there.

    Returns
    -------
    windows, eigenvalues, coefficients, corrections, bad
        The windows taken, their eigenvalues (k, r), ``c`` (k, r), the moved modes
        ``(window, lambda, shape, b)`` (None if none) and the full-rank windows left out.

    """
    windows, orthonormal, triangular = _wide_full_rank(before)
    if windows.size == 0:
        return windows, None, None, None, windows
    columns = before.shape[1]
    last = np.swapaxes(orthonormal, 1, 2) @ after[windows, -1, :, None]          # Q^T x_m
    coefficients = np.linalg.solve(triangular, last)[..., 0]                     # (k, r)
    companion = np.zeros((windows.size, columns, columns))
    companion[:, np.arange(1, columns), np.arange(columns - 1)] = 1.0
    companion[:, :, -1] = coefficients
    lam = _eigenvalues(companion)
    moved = np.abs(lam) > 1.0 if moving else np.zeros(lam.shape, dtype=bool)
    if not moved.any():
        return windows, lam, coefficients, None, windows[:0]
    local, column = np.nonzero(moved)
    mu = lam[local, column]
    right = np.empty((mu.size, columns), dtype=complex)
    right[:, -1] = 1.0
    previous = np.zeros(mu.size, dtype=complex)
    for i in range(columns - 1):
        previous = (previous + coefficients[local, i]) / mu
        right[:, i] = previous
    left = mu[:, None] ** (np.arange(1, columns + 1) - columns)
    with np.errstate(divide='ignore', invalid='ignore'):
        coordinates = 1.0 / np.einsum('mi,mi->m', left, right)
    shapes = np.einsum('mi,min->mn', right, after[windows[local], :, :physical])
    finite = np.isfinite(coordinates) & np.isfinite(shapes).all(axis=1)
    bad = np.unique(local[~finite])
    keep = ~np.isin(local, bad)
    taken = ~np.isin(np.arange(windows.size), bad)
    position = np.cumsum(taken) - 1                        # index among the windows taken
    corrections = (position[local[keep]], mu[keep], shapes[keep], coordinates[keep])
    return (windows[taken], lam[taken], coefficients[taken],
            corrections if keep.any() else None, windows[bad])


def _recurrence_forecast(coefficients, seeds, steps):
    """Return ``x_t = sum_i c_i x_(t-r-1+i)``, ``steps`` values after ``seeds`` (k, r, n)."""
    batch, columns, n = seeds.shape
    out = np.empty((batch, columns + steps, n))
    out[:, :columns] = seeds
    weights = coefficients[:, None, :]
    for j in range(steps):
        np.matmul(weights, out[:, j:j + columns], out=out[:, columns + j:columns + j + 1])
    return out[:, columns:]


def _regress_wide(before, after, physical):
    """
    Exact DMD of wide windows (``m - 1 < N``) of full column rank in the QR basis of ``X^``.

    ``X^ = Q R`` (``N x r``, ``r = m - 1``) spans the same space as the SVD's ``U_r``, so
    ``A~ = Q^T X' R^-1`` is the SVD-basis operator up to an orthogonal similarity: the same
    eigenvalues, and exact modes ``Phi = X' R^-1 W``. As ``x_m = X' e_r = (X' R^-1) R e_r``,
    the modal coordinates are ``b = W^-1 R e_r`` (scaled with the modes) instead of a
    pseudo-inverse of ``Phi``. Windows not of full rank (by the pseudo-inverse rule) or with
    a vanishing exact mode (``lambda = 0``) are left to the SVD basis. This is the route of
    the modal table, and of the forecasts that :func:`_wide_recurrences` leaves out (a
    defective moved eigenvalue; at forecast time a mode grown past
    :data:`CORRECTION_MAX_GROWTH`).

    Returns
    -------
    tuple or None
        ``(windows, eigenvalues, amplitudes, modes)`` of the windows taken.

    """
    windows, orthonormal, triangular = _wide_full_rank(before)
    if windows.size == 0:
        return None
    group = slice(None) if windows.size == before.shape[0] else windows
    projected = np.swapaxes(np.linalg.solve(np.swapaxes(triangular, 1, 2), after[group]),
                            1, 2)                                # X' R^-1 (k, N, r)
    lam, reduced_vectors = np.linalg.eig(np.swapaxes(orthonormal, 1, 2) @ projected)
    raw = projected @ reduced_vectors
    full = np.linalg.norm(raw, axis=1, keepdims=True)
    kept = ~np.any(full < 1e-10 * full.max(axis=2, keepdims=True), axis=(1, 2))
    if not kept.any():
        return None
    physical_norm = np.linalg.norm(raw[:, :physical], axis=1, keepdims=True)
    scale = np.where(physical_norm > 1e-12 * full, physical_norm, full)     # as _unit_physical
    coordinates = np.linalg.solve(reduced_vectors[kept], triangular[kept, :, -1:])[..., 0]
    amplitudes = coordinates * scale[kept, 0]
    return windows[kept], lam[kept], amplitudes, raw[kept] / scale[kept]


def _regress_basis(state, physical, options):
    """Exact DMD in the rank-``r`` SVD basis of each window (B, m, N), with its modes."""
    exact = options.exact_pinv
    batch, _, size = state.shape
    before = state[:, :-1]
    after = state[:, 1:]
    tall = before.shape[1] >= size
    if tall:
        left, sigma, right_h = None, _svd(np.linalg.qr(before, mode='r'), compute_uv=False), \
            None
    else:
        # wide: one full SVD serves rank and basis
        left, sigma, right_h = _svd(np.swapaxes(before, 1, 2))
    if exact:
        tolerance = max(before.shape[1:]) * np.finfo(float).eps * sigma[:, :1]
        rank = np.count_nonzero(sigma > tolerance, axis=1)
    else:
        rank = _retained_rank(sigma, before.shape[:0:-1], options.rank)
    eigenvalues = np.zeros((batch, size), dtype=complex)
    amplitudes = np.zeros((batch, size), dtype=complex)
    modes = np.zeros((batch, size, size), dtype=complex)
    for r in np.unique(rank):
        group = np.flatnonzero(rank == r)
        if group.size == batch:
            group = slice(None)           # the usual case: no gather copies
        if tall:
            group_left, group_sigma, group_right_h = _svd(np.swapaxes(before[group], 1, 2))
        else:
            group_left, group_sigma, group_right_h = left[group], sigma[group], right_h[group]
        basis = group_left[:, :, :r]
        if exact or options.ridge == 0.0:
            filtered = group_sigma[:, None, :r]
        else:   # Tikhonov: 1 / filter = (s^2 + ridge s_max^2) / s
            filtered = (group_sigma[:, None, :r]
                        + options.ridge * group_sigma[:, None, :1] ** 2
                        / group_sigma[:, None, :r])
        projected = (np.swapaxes(after[group], 1, 2)
                     @ (np.swapaxes(group_right_h[:, :r], 1, 2) / filtered))
        lam, reduced_vectors = np.linalg.eig(np.swapaxes(basis, 1, 2) @ projected)
        vectors = _unit_physical(projected @ reduced_vectors, physical,
                                 basis @ reduced_vectors)
        eigenvalues[group, :r] = lam
        amplitudes[group, :r] = _amplitudes(vectors, state[group, -1])
        modes[group, :, :r] = vectors
    return eigenvalues, amplitudes, modes, rank


def _fit(x, dt, options, modal=False, gram=True):
    """
    Fit every window of ``x`` (B, T, n); the paper's augmented form where needed.

    ``modal`` computes the modes of every window (the modal table); otherwise windows
    whose forecast needs no modes keep only their operator (see the module's Shortcuts).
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
        eigenvalues = eigenvalues / np.maximum(np.abs(eigenvalues), 1.0)   # Re(omega) <= 0
    return _Fit(mean=mean, scale=scale, eigenvalues=eigenvalues, amplitudes=amplitudes,
                physical_modes=modes[:, :n], rank=rank, modes=modes, state=state,
                operator=operator, direct=direct, gram_share=gram_count / x.shape[0],
                stabilize=options.stabilize, corrections=corrections,
                recurrences=recurrences)


def _fit_window(x, dt, options):
    """
    Fit one validated window (T, n) by the shortest exact route, or return None.

    The route of :class:`ADMD`'s refit (module docstring, Shortcuts): a pure-delay state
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
                eigenvalues = eigenvalues / np.maximum(np.abs(eigenvalues), 1.0)
    return _Fit(mean=mean[None, None], scale=scale[None, None], eigenvalues=eigenvalues,
                amplitudes=None, physical_modes=None, rank=np.array([size]), modes=None,
                state=start[None], operator=operator[None], direct=np.ones(1, dtype=bool),
                gram_share=1.0, stabilize=options.stabilize, corrections=corrections,
                well_conditioned=True)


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
        window, lam, shapes, coefficients = corrections
        fitted = np.cumprod(np.broadcast_to(lam[None, :], (steps, lam.size)), axis=0)
        if max_growth is not None:
            target = _saturated_powers(lam[None], steps, max_growth)[0]
        else:
            unit = lam / np.abs(lam)
            target = np.cumprod(np.broadcast_to(unit[None, :], (steps, lam.size)), axis=0)
        delta = ((target - fitted) * coefficients)[:, :, None] * shapes[None, :, :]
        np.add.at(standardised, window, np.swapaxes(delta.real, 0, 1))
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
        lam = lam / np.maximum(np.abs(lam), 1.0)
    return _modal_forecast(lam, amplitudes, vectors[:, :n], steps, max_growth)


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
    stabilize : bool or str, optional
        ``True`` or ``'paper'`` (default): every ``|lambda| > 1`` becomes
        ``lambda / |lambda|``, as in the paper. ``False`` or ``'none'``: eigenvalues as
        fitted. ``'clip'``: eigenvalues as fitted, but in the forecast each modal
        coordinate's growth factor ``|lambda^j|`` is capped at ``max_growth`` (phase
        kept), so the forecast stays bounded and is untouched until a mode has grown by
        that factor.
    delay_equivalent : bool, optional
        Fit the equivalent pure-delay model when the structural identity holds (default
        True; same forecast, fewer unknowns). False always uses the augmented matrix. The
        identity needs the exact pseudo-inverse and consecutive shifts, so with ``rank``,
        ``ridge`` or ``shift_stride > 1`` the augmented matrix is always used.
    standardize : bool, optional
        Standardise every variable over the training window (default True, as in the
        paper). False fits the raw data, which keeps an exactly linear system linear
        (centring turns ``x_{k+1} = A x_k`` into an affine map).
    rank : None, 'optimal', float or int, optional
        Truncation of the regressor's SVD. None (default): the pseudo-inverse rule
        (MATLAB's ``pinv``). ``'optimal'``: Gavish & Donoho's hard threshold for unknown
        noise, ``omega(beta) * median(sigma)``. A float in (0, 1): the smallest rank whose
        singular values hold that fraction of ``sum sigma^2``. An int: that rank. Every
        rule is capped by the pseudo-inverse rank.
    ridge : float, optional
        Tikhonov weight relative to the largest squared singular value of the standardised
        regressor, ``A = X' X^T (X X^T + ridge sigma_max^2 I)^-1`` (default 0.0, none).
    shift_stride : int, optional
        Samples between time-shifted copies: delays ``s, 2 s, ..., nts s`` (default 1, the
        paper's). Derivatives stay on consecutive samples.
    max_growth : float, optional
        Cap of the modal growth factor for ``stabilize='clip'`` (>= 1, default 2.0;
        1 reproduces ``'paper'``, ``inf`` reproduces ``'none'``). Only valid with
        ``'clip'``.

    Attributes
    ----------
    history : int
        Leading samples of a window that are history only,
        ``history_length(nde, nts, shift_stride)``.
    stabilize : str
        The stabilisation mode, one of :data:`STABILIZATION_MODES`.
    rank_rule, ridge, shift_stride, max_growth
        The options as validated (``max_growth`` is None unless ``'clip'``).
    eigenvalues : ndarray
        After :meth:`fit`: the retained discrete-time eigenvalues (stabilised with
        ``'paper'``; as fitted with ``'none'`` and ``'clip'``). With ``'none'`` the
        forecast does not need them, and they are computed on first access.
    rank : int
        After :meth:`fit`: the rank kept (by the pseudo-inverse rule or ``rank_rule``).

    Raises
    ------
    ValueError
        If an option is out of range or of the wrong type (checked here, once).

    Examples
    --------
    >>> model = ADMD(nde=2, nts=2)
    >>> model.fit(snapshots, dt)            # doctest: +SKIP
    >>> future = model.forecast(4 * 32)     # doctest: +SKIP

    """

    def __init__(self, nde=0, nts=0, stabilize=True, delay_equivalent=True, standardize=True, *,
                 rank=None, ridge=0.0, shift_stride=1, max_growth=None):
        self._options = _options(nde, nts, stabilize, delay_equivalent, standardize, rank,
                                 ridge, shift_stride, max_growth)
        self.standardize = self._options.standardize
        self.nde = self._options.nde
        self.nts = self._options.nts
        self.stabilize = self._options.stabilize
        self.delay_equivalent = self._options.delay_equivalent
        self.rank_rule = self._options.rank
        self.ridge = self._options.ridge
        self.shift_stride = self._options.shift_stride
        self.max_growth = self._options.max_growth
        self.history = self._options.history
        self.dt = None
        self._eigenvalues = None
        self.rank = None
        self._fit = None
        self._window = None
        self._modal = None

    def __repr__(self):
        """Return the configuration."""
        return (f'ADMD(nde={self.nde}, nts={self.nts}, stabilize={self.stabilize!r}, '
                f'delay_equivalent={self.delay_equivalent}, standardize={self.standardize}, '
                f'rank={self.rank_rule!r}, ridge={self.ridge!r}, '
                f'shift_stride={self.shift_stride}, max_growth={self.max_growth!r})')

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
        x = validated_snapshots(snapshots, dt, self.history, batch=False)
        fit = _fit_window(x, float(dt), self._options)
        self._fit = fit if fit is not None else _fit(x[None], float(dt), self._options)
        self._window = x
        self._modal = None
        self._eigenvalues = None
        self.dt = float(dt)
        self.rank = int(self._fit.rank[0])
        return self

    @property
    def eigenvalues(self):
        """Return the retained eigenvalues of the last fit (None before); see the class."""
        if self._fit is None:
            return None
        if self._eigenvalues is None:
            if self._fit.eigenvalues is None:      # 'none': not needed by the forecast
                self._eigenvalues = _eigenvalues(self._fit.operator)[0]
            else:
                self._eigenvalues = self._fit.eigenvalues[0, :self.rank]
        return self._eigenvalues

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
        check_steps(steps)
        return _forecast(self._fitted(), int(steps), self.max_growth)[0]

    def modes(self):
        """Return the modal table of the fitted window (see :class:`ModalTable`)."""
        self._fitted()
        if self._modal is None:        # the fit may have kept only the operator: add modes
            self._modal = _fit(self._window[None], self.dt, self._options, modal=True)
        fit = self._modal
        rank = int(fit.rank[0])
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
        x = validated_snapshots(snapshots, dt, 0, batch=False)
        self._last = x[-1].copy()
        return self

    def forecast(self, steps):
        """Return the last snapshot repeated ``steps`` times, shape (steps, n)."""
        check_steps(steps)
        if self._last is None:
            raise ValueError('call fit() before forecast()')
        return np.tile(self._last, (int(steps), 1))


def forecast_windows(windows, dt, steps, nde=0, nts=0, stabilize=True, delay_equivalent=True,
                     standardize=True, *, rank=None, ridge=0.0, shift_stride=1,
                     max_growth=None):
    """
    Fit ADMD on every window of a batch and forecast each, with stacked linear algebra.

    The result equals ``ADMD(nde, nts, stabilize, ...).fit(w, dt).forecast(steps)`` with
    the same options for every window ``w``, up to rounding (a single window may take a
    different exact route, module docstring, Shortcuts); this is the fast path for
    statistical studies.

    Parameters
    ----------
    windows : array_like, shape (B, T, n)
        Windows, each laid out as in :meth:`ADMD.fit`.
    dt : float
        Sample step [s].
    steps : int
        Forecast length in samples.
    nde, nts, stabilize, delay_equivalent, standardize, rank, ridge, shift_stride, max_growth
        As in :class:`ADMD` (validated once per call).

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
