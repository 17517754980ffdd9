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

Use: ``ADMD(nde=2, nts=2).fit(window, dt).forecast(4 * 32)`` for one window (the node),
:func:`forecast_windows` for a batch (the study), :meth:`ADMD.modes` for the modal table.

This module is the public face; the algorithm lives in one module per step:
:mod:`~ship_dmd_forecast.dmd_options` (validated keywords),
:mod:`~ship_dmd_forecast.dmd_fit` (standardisation, state, fit),
:mod:`~ship_dmd_forecast.dmd_regression` (``A = X' X^+`` by Gram, QR or SVD),
:mod:`~ship_dmd_forecast.dmd_stabilisation` (paper, clip, moved modes),
:mod:`~ship_dmd_forecast.dmd_modes` (modes, amplitudes, :class:`ModalTable`) and
:mod:`~ship_dmd_forecast.dmd_forecast` (recursion, recurrence, modal form, batches).

Decisions the paper leaves open, each with its reason and measurement in
docs/decisions/admd-shortcuts.md:

* Standardisation over the ``m`` training samples; a constant channel keeps scale 1.
* Derivative rows divided by their RMS, not re-centred (a change of units leaves the
  forecast unchanged).
* The pseudo-inverse rank rule is MATLAB's ``pinv`` default, solved in the rank-``r``
  basis (exact modes, Tu et al. 2014); zero eigenvalues are never formed.
* ADMD(nde, nts) equals the pure-delay DMD with ``max(nts, nde + 1)`` shifts where the
  structural identity holds; the smaller model is fitted there (``delay_equivalent``).
* Shortcuts give the same forecast in exact arithmetic by less work, each checked per
  window (measured against the full route: largest relative differences 4e-8 with
  ``'paper'``/``'clip'``, 1e-5 with ``'none'``).

Options beyond the paper (``stabilize='clip'``, ``rank``, ``ridge``, ``shift_stride``;
the defaults are the paper's method, bit for bit), each with its measurement on the
committed bags in docs/decisions/admd-options.md.
"""
import numpy as np

from .dmd_fit import _fit, _fit_window, constant_channels
from .dmd_forecast import _forecast, forecast_windows
from .dmd_modes import _eigenvalues, _modal_table, ModalTable
from .dmd_options import _options
from .dmd_regression import gavish_donoho_omega
from .dmd_stabilisation import DEFAULT_MAX_GROWTH, STABILIZATION_MODES
from .validation import check_steps, validated_snapshots

__all__ = ['ADMD', 'Persistence', 'forecast_windows', 'ModalTable', 'constant_channels',
           'STABILIZATION_MODES', 'DEFAULT_MAX_GROWTH', 'gavish_donoho_omega']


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
        return _modal_table(self._modal, self.dt)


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
