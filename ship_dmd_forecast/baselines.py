# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
Baseline forecasters a practitioner would write, with the ``fit`` / ``forecast`` API of ADMD.

* :class:`PeriodicPersistence`: the last encounter period repeated.
* :class:`ChannelAR`: one autoregression per channel, by least squares.
* :class:`VAR`: a multichannel vector autoregression, by least squares.

All take snapshots ``(T, n)``, oldest first, in SI units, and forecast ``(steps, n)`` samples
after the last snapshot. The regression core (:func:`lag_rows`, :func:`solve_lagged`,
:func:`recursive_forecast`) is shared with :mod:`ship_dmd_forecast.auto`, which runs it
batched over many training windows.

Decisions and their reasons:

* **Lag set.** ``0, s, 2 s, ..., q s`` (``q = nts`` lagged copies, stride ``s``): a strided
  delay covers a long memory (a whole encounter wave with 17 lags at ``s = 2``) with few
  unknowns. With ``s = 1`` this is the Hankel state of ``ADMD(nde=0, nts=q)``; without
  intercept, ridge and stabilisation the VAR is that DMD in companion form.
* **Intercept, no standardisation of the data.** The one-step model is
  ``x_{k+1} = c + sum_j A_j x_{k - j s}``, fitted by least squares with a free intercept
  ``c``. Centring the data with the training mean (as ADMD does) would force the model's
  fixed point onto that mean; a free intercept is the textbook VAR and costs one unknown.
  Forecasts are recursive (the one-step model iterated), so the VAR is a dynamical model
  with a companion matrix and modes.
* **Ridge relative to each regressor's spread.** The penalty on the coefficient of a lagged
  regressor is ``ridge`` times that regressor's centred sum of squares over the training
  rows, and the intercept is not penalised. This is ridge regression on standardised
  regressors (each centred and scaled by its training deviation) expressed in the input
  units, so the forecast does not depend on the units of any channel, and the scales are
  taken from the training rows only (a fit never sees data after its window). ``ridge = 0``
  is ordinary least squares. A regressor without spread (a constant channel, collinear with
  the intercept) gets the penalty ``1e-12`` times its raw sum of squares (or 1 if that is
  zero), which makes the normal equations solvable and sends its coefficient to zero.
* **Normal equations.** The fit accumulates the Gram matrix ``W^T W`` of the rows
  ``W_k = [1, lagged regressors, target x_{k+1}]`` and solves the penalised normal equations
  by LU. With a penalty the system is well conditioned; this form lets
  :mod:`ship_dmd_forecast.auto` obtain the fit of any training window as a difference of
  prefix sums of Gram matrices.
* **Training rows.** The most recent ``training_samples`` one-step pairs (targets), or all
  the window allows by default; ``history`` leading samples only feed the lags of the first
  row.
* **Periodic persistence** repeats the last ``samples_per_wave`` samples (one encounter
  period on the DMD grid): the forecast a mariner makes by eye. Plain persistence (the
  last value held) is :class:`ship_dmd_forecast.admd.Persistence`.
"""
import numpy as np

from .admd import ModalTable
from .augmentation import lagged_windows
from .validation import check_int, check_ridge, check_steps, validated_snapshots

#: Relative penalty that keeps a regressor without spread solvable (see module notes).
DEGENERATE_PENALTY = 1e-12


#: Largest batch that :func:`recursive_forecast` iterates on a zero-padded contiguous state
#: (measured: 2.5x faster for one 25-lag forecast, 25 % slower for 128 at once).
SMALL_BATCH = 4


def lag_rows(x, lags):
    """
    Return the regression rows ``[1, x_{k - l} for l in lags, x_{k+1}]`` of every sample.

    Parameters
    ----------
    x : ndarray, shape (..., T, n)
        Snapshots, oldest first.
    lags : sequence of int
        Non-negative lags, ascending, starting at 0.

    Returns
    -------
    ndarray, shape (..., T - 1 - max(lags), 1 + n len(lags) + n)
        Row ``r`` belongs to sample ``k = max(lags) + r``: the intercept column, the lagged
        blocks in the order of ``lags`` (``n`` columns each) and the one-step target.

    """
    lags = np.asarray(lags)
    top = int(lags.max())
    count = x.shape[-2] - 1 - top
    blocks = [x[..., top - lag:top - lag + count, :] for lag in lags]
    ones = np.ones(x.shape[:-2] + (count, 1))
    return np.concatenate([ones] + blocks + [x[..., top + 1:top + 1 + count, :]], axis=-1)


def solve_lagged(gram, n, ridge):
    """
    Solve the penalised normal equations of a lagged regression, batched.

    Parameters
    ----------
    gram : ndarray, shape (..., 1 + p + n, 1 + p + n)
        Gram matrices of rows laid out as in :func:`lag_rows` (``p`` regressors).
    n : int
        Number of target variables (the last ``n`` columns).
    ridge : float or ndarray, shape (...)
        Relative ridge penalty (see the module notes).

    Returns
    -------
    ndarray, shape (..., 1 + p, n)
        Coefficients: the intercept row, then one row per regressor.

    """
    normal, cross = penalised_normal_equations(gram, n, ridge)
    return np.linalg.solve(normal, cross)


def penalised_normal_equations(gram, n, ridge):
    """
    Return the penalised normal equations that :func:`solve_lagged` solves, batched.

    Parameters
    ----------
    gram, n, ridge
        As in :func:`solve_lagged`.

    Returns
    -------
    normal : ndarray, shape (..., 1 + p, 1 + p)
        Symmetric positive definite matrix (the penalty on its diagonal).
    cross : ndarray, shape (..., 1 + p, n)
        Right-hand sides (a view of ``gram``).

    """
    size = gram.shape[-1] - n
    normal = gram[..., :size, :size].copy()
    cross = gram[..., :size, size:]
    count = gram[..., :1, 0]                                   # (..., 1)
    raw = np.diagonal(gram, axis1=-2, axis2=-1)[..., 1:size]   # (..., p)
    centred = raw - gram[..., 0, 1:size] ** 2 / count
    penalty = np.asarray(ridge, dtype=float)[..., None] * centred
    floor = np.where(raw > 0, DEGENERATE_PENALTY * raw, 1.0)
    penalty = np.maximum(penalty, floor)
    index = np.arange(1, size)
    normal[..., index, index] += penalty
    return normal, cross


def recursive_forecast(tail, coefficients, lags, steps):
    """
    Iterate a lagged one-step model, batched.

    Parameters
    ----------
    tail : ndarray, shape (B, max(lags) + 1, n)
        The last samples before the forecast, oldest first.
    coefficients : ndarray, shape (B, 1 + n len(lags), n)
        As returned by :func:`solve_lagged`.
    lags : sequence of int
        The lags of the regressors, as in :func:`lag_rows`.
    steps : int
        Number of future samples.

    Returns
    -------
    ndarray, shape (B, steps, n)
        The forecasts.

    """
    lags = np.asarray(lags)
    batch, top, n = tail.shape[0], int(lags.max()), tail.shape[2]
    buffer = np.empty((batch, top + 1 + steps, n))
    buffer[:, :top + 1] = tail
    intercept = coefficients[:, :1, :]                                # (B, 1, n)
    gain = coefficients[:, 1:, :]                                     # (B, n L, n)
    window = len(lags) == top + 1 or batch <= SMALL_BATCH
    if window:
        # the gain on every lag 0..top (zero where a lag is not a regressor): the state is
        # then a slice of the buffer, a view, instead of a gather and copy of the lagged
        # rows; that gather dominates one forecast, the extra zero products a large batch
        full = np.zeros((batch, top + 1, n, n))
        full[:, top - lags] = gain.reshape(batch, len(lags), n, n)
        gain = full.reshape(batch, (top + 1) * n, n)
    for step in range(steps):
        now = top + step
        state = buffer[:, step:now + 1] if window else buffer[:, now - lags, :]
        buffer[:, now + 1:now + 2] = state.reshape(batch, 1, -1) @ gain + intercept
    return buffer[:, top + 1:]


def companion(coefficients, lags):
    """
    Return the companion form ``z_{k+1} = F z_k + g`` of a lagged one-step model.

    Parameters
    ----------
    coefficients : ndarray, shape (1 + n len(lags), n)
        As returned by :func:`solve_lagged` (one model).
    lags : sequence of int
        The regressor lags.

    Returns
    -------
    F : ndarray, shape (n (max(lags) + 1), n (max(lags) + 1))
        Companion matrix on the state ``[x_k, x_{k-1}, ..., x_{k - max(lags)}]``.
    g : ndarray, shape (n (max(lags) + 1),)
        The intercept in the first block, zero elsewhere.

    """
    lags = np.asarray(lags)
    n = coefficients.shape[1]
    size = n * (int(lags.max()) + 1)
    matrix = np.zeros((size, size))
    for j, lag in enumerate(lags):
        matrix[:n, lag * n:(lag + 1) * n] = coefficients[1 + j * n:1 + (j + 1) * n].T
    matrix[n:, :-n] = np.eye(size - n)
    offset = np.zeros(size)
    offset[:n] = coefficients[0]
    return matrix, offset


class PeriodicPersistence:
    """
    Forecast the last encounter period repeated.

    Parameters
    ----------
    samples_per_wave : int, optional
        Samples per encounter period on the grid (default 32).

    Attributes
    ----------
    history : int
        Samples a window needs, ``samples_per_wave``.

    """

    def __init__(self, samples_per_wave=32):
        self.samples_per_wave = check_int('samples_per_wave', samples_per_wave, 1)
        self.history = self.samples_per_wave
        self._period = None

    def __repr__(self):
        """Return the configuration."""
        return f'PeriodicPersistence(samples_per_wave={self.samples_per_wave})'

    def fit(self, snapshots, dt):
        """
        Remember the last ``samples_per_wave`` snapshots.

        Parameters
        ----------
        snapshots : array_like, shape (T, n)
            Uniformly sampled variables, oldest first, SI units; ``T >= samples_per_wave``.
        dt : float
            Sample step [s] (validated only).

        Returns
        -------
        PeriodicPersistence
            ``self``.

        Raises
        ------
        ValueError
            On a non-2-D, empty, too short or non-finite array, or a bad ``dt``.

        """
        x = validated_snapshots(snapshots, dt, self.history - 2, batch=False)
        self._period = x[-self.samples_per_wave:].copy()
        return self

    def forecast(self, steps):
        """
        Return the last period repeated.

        Parameters
        ----------
        steps : int
            Number of future samples.

        Returns
        -------
        ndarray, shape (steps, n)
            ``y[j] = x[T - P + (j mod P)]`` with ``P = samples_per_wave``.

        """
        check_steps(steps)
        if self._period is None:
            raise ValueError('call fit() before forecast()')
        return self._period[np.arange(int(steps)) % self.samples_per_wave]


def _mean_square_coordinates(vectors, states):
    """
    Return ``mean_j |(V^-1 s_j)_i|^2`` over the rows ``s_j`` of ``states`` (m, N), per mode i.

    With ``m > N`` states, ``S^T = Q R`` and ``V^-1 S^T = (V^-1 R^T) Q^T`` has the row norms of
    ``V^-1 R^T`` (``Q`` has orthonormal columns): a solve with N right-hand sides instead of
    m (for KCS's 539-square companion and about 2000 states, a third of the modal table's
    cost) and no squaring of the conditioning, as a Gram matrix would.
    """
    count, size = states.shape
    right = (np.linalg.qr(states, mode='r').T if count > size else states.T)
    coordinates = np.linalg.solve(vectors, right)
    return np.sum(np.abs(coordinates) ** 2, axis=1) / count


def modal_table(coefficients, lags, training, dt):
    """
    Return the eigen-analysis of a lagged model's companion matrix as a ModalTable.

    The companion matrix is taken in standardised variables (each divided by its deviation
    over ``training``), so that mode shapes compare with ADMD's. The state is centred on the
    model's fixed point ``(I - sum_j A_j)^-1 c`` (the training mean if that matrix is
    singular, a unit root). Participation is the mean square of the modal coordinates of
    the training states, a conjugate pair counted once with twice the value.

    Parameters
    ----------
    coefficients : ndarray, shape (1 + n len(lags), n)
        One model, as returned by :func:`solve_lagged`.
    lags : sequence of int
        The regressor lags.
    training : ndarray, shape (m, n)
        Snapshots the model was fitted on (input units).
    dt : float
        Sample step [s].

    Returns
    -------
    ModalTable
        Eigenvalues with non-negative imaginary part (zero eigenvalues dropped), sorted by
        frequency [rad/s]; growth rates [1/s]; shapes on the ``n`` standardised variables.

    """
    lags = np.asarray(lags)
    n = coefficients.shape[1]
    top = int(lags.max())
    matrix, offset = companion(coefficients, lags)
    gain = matrix[:n].reshape(n, top + 1, n).sum(axis=1)
    try:
        fixed = np.linalg.solve(np.eye(n) - gain, offset[:n])
    except np.linalg.LinAlgError:
        fixed = training.mean(axis=0)
    deviation = training.std(axis=0)
    deviation = np.where(deviation > 0, deviation, 1.0)
    scale = np.tile(deviation, top + 1)
    lam, vectors = np.linalg.eig(matrix * scale[None, :] / scale[:, None])
    vectors = vectors / np.linalg.norm(vectors[:n], axis=0)
    states = lagged_windows((training - fixed) / deviation, top)
    states = states.reshape(states.shape[0], -1)                       # (m, n (L + 1))
    participation = _mean_square_coordinates(vectors, states)
    keep = (lam.imag >= 0) & (lam != 0)
    participation = np.where(lam.imag > 0, 2.0, 1.0) * participation
    omega = np.log(lam[keep]) / dt
    order = np.argsort(np.abs(omega.imag), kind='stable')
    return ModalTable(eigenvalue=lam[keep][order], frequency=np.abs(omega.imag)[order],
                      growth_rate=omega.real[order], participation=participation[keep][order],
                      shapes=vectors[:n, keep][:, order].T)


class _LaggedLeastSquares:
    """Shared configuration, fit and forecast of the lagged least-squares models."""

    def __init__(self, nts, lag_stride, training_samples, training_waves, samples_per_wave,
                 ridge):
        self.nts = check_int('nts', nts, 0)
        self.lag_stride = check_int('lag_stride', lag_stride, 1)
        spw = check_int('samples_per_wave', samples_per_wave, 1)
        if training_samples is not None and training_waves is not None:
            raise ValueError('give training_samples or training_waves, not both')
        if training_waves is not None:
            if isinstance(training_waves, bool) or not np.isscalar(training_waves) \
                    or not training_waves > 0:
                raise ValueError(f'training_waves must be positive, got {training_waves!r}')
            training_samples = max(1, int(round(training_waves * spw)))
        if training_samples is not None:
            training_samples = check_int('training_samples', training_samples, 1)
        self.training_samples = training_samples
        self.ridge = check_ridge(ridge)
        self.lags = np.arange(self.nts + 1) * self.lag_stride
        self.history = int(self.lags[-1])
        self.dt = None
        self.intercept = None
        self.coefficients = None
        self._solution = None
        self._tail = None

    def _fit_batch(self, x):
        """Fit every window of ``x`` (B, T, n); keep coefficients and the lag tails."""
        rows = lag_rows(x, self.lags)
        if self.training_samples is not None:
            rows = rows[:, -self.training_samples:]
        gram = np.swapaxes(rows, 1, 2) @ rows
        self._solution = solve_lagged(gram, x.shape[2], self.ridge)
        self._tail = x[:, -self.history - 1:].copy()

    def _forecast_batch(self, steps):
        check_steps(steps)
        if self._solution is None:
            raise ValueError('call fit() before forecast()')
        return recursive_forecast(self._tail, self._solution, self.lags, int(steps))


class VAR(_LaggedLeastSquares):
    """
    Multichannel vector autoregression with intercept, by (ridge) least squares.

    ``x_{k+1} = c + sum_{j=0..q} A_j x_{k - j s}``, iterated for the forecast.

    Parameters
    ----------
    nts : int, optional
        Number of lagged copies ``q`` beyond lag 0 (default 16).
    lag_stride : int, optional
        Lag stride ``s`` in samples (default 2): lags ``0, s, ..., q s``.
    training_samples : int, optional
        Most recent one-step pairs used for training (default: all the window has).
    training_waves : float, optional
        Alternative to ``training_samples``: that many waves of ``samples_per_wave``.
    samples_per_wave : int, optional
        Samples per encounter wave (default 32), for ``training_waves``.
    ridge : float, optional
        Relative ridge penalty (default 1e-6; 0 is ordinary least squares).

    Attributes
    ----------
    history : int
        Leading samples that only feed lags, ``q s``.
    lags : ndarray of int
        The regressor lags.
    intercept : ndarray, shape (n,)
        After :meth:`fit`: ``c`` [input units].
    coefficients : ndarray, shape (q + 1, n, n)
        After :meth:`fit`: ``A_j`` (row: predicted variable, column: regressor variable).

    """

    def __init__(self, nts=16, lag_stride=2, training_samples=None, training_waves=None,
                 samples_per_wave=32, ridge=1e-6):
        super().__init__(nts, lag_stride, training_samples, training_waves, samples_per_wave,
                         ridge)
        self._training = None

    def __repr__(self):
        """Return the configuration."""
        return (f'VAR(nts={self.nts}, lag_stride={self.lag_stride}, '
                f'training_samples={self.training_samples}, ridge={self.ridge})')

    def fit(self, snapshots, dt):
        """
        Fit the model on one window.

        Parameters
        ----------
        snapshots : array_like, shape (T, n)
            Uniformly sampled variables, oldest first, SI units; at least ``history + 2``
            samples (a useful fit needs well over ``n (q + 1) + 1``).
        dt : float
            Sample step [s].

        Returns
        -------
        VAR
            ``self``.

        Raises
        ------
        ValueError
            On a non-2-D, empty, too short or non-finite array, or a bad ``dt``.

        """
        x = validated_snapshots(snapshots, dt, self.history, batch=False)
        self._fit_batch(x[None])
        n = x.shape[1]
        self.intercept = self._solution[0, 0].copy()
        self.coefficients = self._solution[0, 1:].reshape(self.nts + 1, n, n).transpose(0, 2, 1)
        used = x.shape[0] if self.training_samples is None else \
            self.training_samples + self.history + 1
        self._training = x[-used:]
        self.dt = float(dt)
        return self

    def forecast(self, steps):
        """
        Forecast the ``steps`` samples after the last snapshot by iterating the model.

        Returns
        -------
        ndarray, shape (steps, n)
            Forecast in the units of the fitted snapshots.

        """
        return self._forecast_batch(steps)[0]

    def modes(self):
        """Return the eigen-analysis of the companion matrix (:func:`modal_table`)."""
        if self._solution is None:
            raise ValueError('call fit() before modes()')
        return modal_table(self._solution[0], self.lags, self._training, self.dt)


class ChannelAR(_LaggedLeastSquares):
    """
    One autoregression per channel with intercept, by (ridge) least squares.

    ``x_{i,k+1} = c_i + sum_{j=0..q} a_{ij} x_{i,k - j s}``: the VAR without cross-channel
    coefficients, each channel fitted on its own.

    Parameters
    ----------
    order : int, optional
        Number of lagged copies ``q`` beyond lag 0 (default 16: an AR of order ``q + 1``
        on the lag set).
    lag_stride, training_samples, training_waves, samples_per_wave, ridge
        As in :class:`VAR`.

    Attributes
    ----------
    history : int
        Leading samples that only feed lags, ``q s``.
    lags : ndarray of int
        The regressor lags.
    intercept : ndarray, shape (n,)
        After :meth:`fit`: ``c_i``.
    coefficients : ndarray, shape (n, q + 1)
        After :meth:`fit`: ``a_{ij}``.

    """

    def __init__(self, order=16, lag_stride=2, training_samples=None, training_waves=None,
                 samples_per_wave=32, ridge=1e-6):
        super().__init__(order, lag_stride, training_samples, training_waves,
                         samples_per_wave, ridge)

    def __repr__(self):
        """Return the configuration."""
        return (f'ChannelAR(order={self.nts}, lag_stride={self.lag_stride}, '
                f'training_samples={self.training_samples}, ridge={self.ridge})')

    def fit(self, snapshots, dt):
        """Fit every channel of ``snapshots`` (T, n) on its own; as :meth:`VAR.fit`."""
        x = validated_snapshots(snapshots, dt, self.history, batch=False)
        self._fit_batch(x.T[:, :, None])                              # n windows of 1 channel
        self.intercept = self._solution[:, 0, 0].copy()
        self.coefficients = self._solution[:, 1:, 0].copy()
        self.dt = float(dt)
        return self

    def forecast(self, steps):
        """Forecast every channel by iterating its model; shape (steps, n)."""
        return self._forecast_batch(steps)[:, :, 0].T
