# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
The DMD regression ``A = X' X^+`` of a stack of states, by the cheapest exact route.

:func:`_regress` fits every window of a batch of (augmented, standardised) states
``(B, m, N)`` and returns, per window, either the operator ``A`` (the forecast is then the
recursion ``A^j z``), a scalar recurrence (wide windows), or eigenvalues, modes and modal
coordinates. The routes, each taken only where its condition holds and checked per window:

- tall full-rank windows: normal equations (:func:`_gram_operators`) where the Gram
  matrix is well conditioned, else the thin QR; for a pure-delay layout only the ``n``
  new-sample rows are solved and the shift rows are set exactly;
- wide full-rank windows (``m - 1 < N``): the companion recurrence
  (:func:`_wide_recurrences`), or the QR basis with modes (:func:`_regress_wide`);
- rank-deficient windows and every rank rule or ridge: the rank-``r`` SVD basis (exact
  DMD, Tu et al. 2014; :func:`_regress_basis`, :func:`_retained_rank`).

Decisions (docs/decisions/admd-shortcuts.md; the rank rules and the ridge in
docs/decisions/admd-options.md):

* The pseudo-inverse keeps singular values above ``max(N, m - 1) eps sigma_max``
  (MATLAB's ``pinv``); the zero eigenvalues of rank deficiency are never formed.
* The normal equations replace the QR only where ``1 / cond(X X^T) > 1e-6``
  (:data:`GRAM_MIN_RCOND`), and a batch probes one window before forming Gram matrices.
* A tall window is full rank without an SVD when ``trcon`` bounds ``cond(R)`` 100 times
  below the pseudo-inverse rule's limit (:func:`_surely_full_rank`).
* Eigenvalues come first, eigenvectors only where a stabilisation moves an eigenvalue;
  a batch probes :data:`PROBE_WINDOWS` windows and, when most need a full ``eig``, skips
  the eigenvalues-first pass.
* ``rank='optimal'`` is Gavish & Donoho's hard threshold (:func:`gavish_donoho_omega`);
  the ridge is relative to ``sigma_max^2``.
* Not adopted: updating the Gram or QR factors as the window slides by a wave.
"""
import numpy as np
from scipy.linalg import lapack

from .dmd_modes import _amplitudes, _eigenvalues, _svd, _unit_physical
from .dmd_options import _options
from .dmd_stabilisation import _moved_modes

#: Smallest 1-norm estimate of ``1 / cond(X X^T)`` at which the normal equations replace the QR
#: (there they lose at most ``cond(X^)^2 eps ~ 2e-10`` relative).
GRAM_MIN_RCOND = 1e-6
#: Windows of a batch probed for whether eigenvalues first pay (see :func:`_regress`).
PROBE_WINDOWS = 8
_POTRF, _POCON, _POTRS, _TRCON = lapack.get_lapack_funcs(
    ('potrf', 'pocon', 'potrs', 'trcon'), dtype=np.float64)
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
    Fit ``A = X' X^+`` on each window's state (B, m, N); see docs/decisions/admd-shortcuts.md.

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
