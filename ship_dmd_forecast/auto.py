# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
The recommended forecaster: ADMD-family models chosen per horizon wave by backtests.

:class:`AutoForecaster` fits a small set of linear delay models (the DMD family in companion
form) and a naive forecast on the given history, scores them by rolling-origin backtests
inside that history, and returns per horizon wave and variable the incumbent model (the
inverse-MSE combination of two long-memory VARs) unless another candidate is better by a
clear margin, with split-conformal prediction intervals calibrated on the same backtests.
:meth:`AutoForecaster.refit` refits the chosen models on a new history and keeps the
selection and calibration. Usage::

    model = AutoForecaster(samples_per_wave=32, now=4).fit(snapshots, dt)
    forecast = model.forecast(128)
    lo, hi = model.interval(128, level=0.9)
    paths = model.sample_paths(128, 200, seed=1)          # (200, 128, n) joint scenarios

The parts live in :mod:`ship_dmd_forecast.auto_selection` (candidates, backtests, selection
and combination), :mod:`ship_dmd_forecast.auto_calibration` (conformal intervals, recency
weights, Newey-West), :mod:`ship_dmd_forecast.auto_climatology` (blending, the climatological
forecast and band), :mod:`ship_dmd_forecast.auto_paths` (scenario paths) and
:mod:`ship_dmd_forecast.auto_damping` (bounded forecasts); :mod:`ship_dmd_forecast.auto_change`
detects a change of dynamics, after which the fit keeps only the history since it. Every
decision, with its measurement and command, is in ``docs/decisions/auto.md``, under the
anchor the code cites (``#candidates``, ``#incumbent``, ``#selection``, ``#ill-posed-fits``,
``#intervals``, ``#local-amplitude``, ``#short-history``, ``#scenario-paths``, ...). The same
history gives the same forecast bit for bit.
"""
import numpy as np

from .admd import ModalTable
from .auto_calibration import (CALIBRATION_FRACTION, calibration_origins,
                               conformal_calibration, conformal_factor,
                               EFFECTIVE_SCORE_LEADS, local_amplitude, local_calibration,
                               local_ratio, LOCAL_WAVES, newey_west_variance, pooled_factor,
                               RECENCY_HALF_LIFE, subset_ratio)
from .auto_change import change_origin, cut_wins, origin_losses
from .auto_climatology import (BLEND_LEADS, CLIMATE_STARTS_PER_WAVE, CLIMATE_WAVES,
                               climatological_centre, climatological_forecast,
                               climatological_half_width, largest_step, MAX_STEP_RATIO,
                               no_skill_weight, slew_limited, smooth_lead_weights)
from .auto_damping import damped, free_growth, MAX_GROWTH, prefix_spread
from .auto_paper import PaperSetup, with_paper
from .auto_paths import draw_paths, error_library, path_library, random_source
from .auto_selection import (backtest_origins, backtest_truth, Candidate, candidate_sets,
                             combination_weights, COMBINE_POOL_LEADS, DEFAULT_CANDIDATES,
                             DEFAULT_COMBINE, DEFAULT_MARGIN, LONG_HISTORY_WAVES,
                             MIN_TRAINING_WAVES, OVERFIT_RATIO, POOL_LEADS, pooled, prefix_means,
                             select_per_wave)
from .baselines import modal_table, recursive_forecast
from .validation import check_int, checked_steps, validated_snapshots

__all__ = [
    'AutoForecaster', 'Candidate', 'DEFAULT_CANDIDATES', 'DEFAULT_MARGIN', 'DEFAULT_COMBINE',
    'COMBINE_POOL_LEADS', 'POOL_LEADS', 'OVERFIT_RATIO', 'MIN_TRAINING_WAVES',
    'CALIBRATION_FRACTION', 'RECENCY_HALF_LIFE', 'MAX_GROWTH', 'free_growth', 'damped',
    'newey_west_variance',
]


class AutoForecaster:
    """
    Forecaster that selects ADMD-family models per horizon wave by backtests.

    Parameters
    ----------
    samples_per_wave : int, optional
        Samples per encounter wave on the grid (default 32).
    now : int, optional
        Longest forecast horizon in waves (default 4); backtests cover ``now`` waves.
    candidates : sequence of Candidate, optional
        Delay models to choose from (default: :data:`DEFAULT_CANDIDATES`, and from
        ``long_history`` waves of snapshots on ``LONG_HISTORY_CANDIDATES`` with
        ``combine=LONG_HISTORY_COMBINE``, ``docs/decisions/skill-v3.md#long-history-set``); the
        combination of the first ``combine`` (else the first) is the incumbent, and the naive
        forecast (window mean or last value per variable) is always a candidate too.
    level : float, optional
        Default coverage of :meth:`interval` (default 0.9).
    shrink : bool, optional
        Shrink every candidate toward the naive forecast per lead and variable by a factor
        fitted on the backtests (default False, ``docs/decisions/auto.md#shrinkage``).
    margin : float, optional
        Standard errors by which another candidate's mean backtest loss must undercut the
        incumbent's to replace it in a horizon wave (default :data:`DEFAULT_MARGIN`; 0 is
        plain selection by the lowest backtest error).
    combine : int, optional
        Number of leading candidates whose inverse-MSE combination is the incumbent
        (default :data:`DEFAULT_COMBINE`; 0 or 1: no combination, the first candidate is
        the incumbent).
    detect_changes : bool, optional
        After a change of dynamics detected on the backtests
        (:func:`ship_dmd_forecast.auto_change.change_origin`), fit on the history since it
        (default True).
    long_history : float, optional
        Waves of snapshots from which the default candidates are the long-history set
        (default ``LONG_HISTORY_WAVES``; ``math.inf``: never; ignored with ``candidates``).
    paper : PaperSetup or None, optional
        The paper's ADMD, blended into the forecast of the stationary variables on
        histories shorter than 64 waves
        (default :class:`ship_dmd_forecast.auto_paper.PaperSetup`, 5415M's; None: not used;
        ``docs/decisions/auto.md#short-history-paper``).

    Attributes
    ----------
    history : int
        Leading samples that only feed lags (the largest lag of the candidates used below
        ``long_history``); :attr:`minimum_samples` counts them.
    candidates : tuple of Candidate
        The candidates of the last fit (before one: those used below ``long_history``).
    steps : int
        Longest forecast, ``now * samples_per_wave``.
    choice : tuple of str
        After :meth:`fit`: per horizon wave, the model used, its shrinkage and its
        backtest error, in words.
    selected : ndarray of int, shape (now,)
        After :meth:`fit`: index of the candidate used per horizon wave
        (``len(candidates)`` is the naive forecast, ``len(candidates) + 1`` the
        combination).
    weights : ndarray, shape (combine, steps, n)
        After :meth:`fit` with a combination: its weights per member, lead and variable.
    shrinkage : ndarray, shape (steps, n)
        After :meth:`fit`: the factor ``alpha`` applied per lead step and variable (1 for
        a model without shrinkage, 0 for the naive forecast).
    backtest_error : ndarray, shape (M, now, n)
        After :meth:`fit`: backtest mean square error of every candidate per horizon wave
        relative to the naive forecast's (per variable; rows as :attr:`selected`, ``M`` of
        them; the naive forecast's is 1 by definition), geometric mean over the origins
        whose wave lies in the history.
    standard_error : ndarray, shape (M, now, n)
        After :meth:`fit`: Newey-West standard error of every candidate's backtest error
        minus the incumbent's (0 for the incumbent, the combination by default).
    naive_last : ndarray of bool, shape (n,)
        After :meth:`fit`: where the naive forecast is the last value (else the window
        mean).
    origins : ndarray of int
        After :meth:`fit`: the backtest origins (samples known to the model), ascending.
    growth : ndarray, shape (len(candidates),)
        After :meth:`fit` or :meth:`refit`: growth of each candidate's free response over
        the horizon (:func:`free_growth`) in its final fit (NaN for a candidate that the
        chosen forecaster does not use); a forecast whose growth exceeds
        :data:`MAX_GROWTH` is damped (:func:`damped`).
    error_paths : ndarray, shape (J, steps, n)
        After :meth:`fit`: the forecaster's backtest residuals (truth minus forecast) from
        the calibration origins, NaN where the truth lies beyond the history.
    error_origins : ndarray of int, shape (J,)
        After :meth:`fit`: those origins (samples known to the model), descending.
    local_exponent : ndarray, shape (now, n)
        After :meth:`fit`: per horizon wave and variable, the power of the local amplitude
        ratio (:func:`ship_dmd_forecast.auto_calibration.local_ratio`) that scales the band
        (0: the band does not follow the local amplitude; always so after the first wave).
    change : int or None
        After :meth:`fit`: the first backtest origin [samples] after a detected change of
        dynamics, else None.
    cut : int
        After :meth:`fit`: leading samples dropped at that change (0: none, also when fewer
        than :attr:`minimum_samples` follow it); the fit's other attributes (``origins``,
        ...) count from the cut, and :meth:`refit` drops as many.

    """

    def __init__(self, samples_per_wave=32, now=4, candidates=None, level=0.9, shrink=False,
                 margin=DEFAULT_MARGIN, combine=DEFAULT_COMBINE, detect_changes=True,
                 long_history=LONG_HISTORY_WAVES, paper=PaperSetup()):
        self.samples_per_wave = check_int('samples_per_wave', samples_per_wave, 2)
        self.now = check_int('now', now, 1)
        self.level = self._check_level(level)
        self.shrink = bool(shrink)
        self.detect_changes = bool(detect_changes)
        if paper is not None and not isinstance(paper, PaperSetup):
            raise ValueError(f'paper must be a PaperSetup or None, got {paper!r}')
        self.paper = paper
        if isinstance(margin, bool) or not np.isscalar(margin) or not margin >= 0:
            raise ValueError(f'margin must be a number >= 0, got {margin!r}')
        self.margin = float(margin)
        # (fewest samples, CandidateModels, combine) of each candidate set, ascending
        self._sets = candidate_sets(candidates, check_int('combine', combine, 0),
                                    long_history, self.samples_per_wave)
        self._use(0)
        self.history = self._models.history
        self.steps = self.now * self.samples_per_wave
        self._climate_window = CLIMATE_WAVES * self.samples_per_wave
        # the new forecast is one effective score: a quarter wave of leads
        # (docs/decisions/auto.md#effective-scores)
        self._block = EFFECTIVE_SCORE_LEADS * self.samples_per_wave / 32
        self.weights = None
        self.dt = None
        self.choice = None
        self.selected = None
        self.shrinkage = None
        self.backtest_error = None
        self.standard_error = None
        self.origins = None
        self.naive_last = None
        self.growth = None
        self.error_paths = None
        self.error_origins = None
        self.local_exponent = None
        self.change = None
        self.cut = 0
        self._local_reference = None
        self._path_scale = None
        self._alpha = None
        self._lead_weights = None
        self._climate_weight = None
        self._climate_cache = {}
        self._factor_cache = {}         # pooled_factor per level, of the fit's scores
        self._path_library = {}         # steps: (history, the paths' library)
        self._state = None

    def __repr__(self):
        """Return the configuration."""
        return (f'AutoForecaster(samples_per_wave={self.samples_per_wave}, now={self.now}, '
                f'candidates={self.candidates!r}, level={self.level}, margin={self.margin})')

    def _use(self, length):
        """Take the candidate set of a history of ``length`` samples."""
        _, self._models, self.combine = [s for s in self._sets if s[0] <= length][-1]
        self.candidates, self._lags = self._models.candidates, self._models.lags
        # the naive forecast is len(candidates), the combination (if any) the one after
        self._incumbent = len(self.candidates) + 1 if self.combine else 0

    @staticmethod
    def _check_level(level):
        if isinstance(level, bool) or not np.isscalar(level) or not 0 < level < 1:
            raise ValueError(f'level must be a number in (0, 1), got {level!r}')
        return float(level)

    @property
    def minimum_samples(self):
        """Fewest snapshots :meth:`fit` accepts: history, 8 waves of training and room."""
        spw = self.samples_per_wave
        return self.history + 1 + max(8 * spw, MIN_TRAINING_WAVES * spw + self.steps + spw)

    def fit(self, snapshots, dt):
        """
        Fit all candidates, backtest them, and calibrate selection, shrinkage and intervals.

        Parameters
        ----------
        snapshots : array_like, shape (T, n)
            Uniformly sampled variables, oldest first, SI units, ``T >= minimum_samples``
            (8 waves plus the lag history for the default ``now``; 64 waves is typical).
        dt : float
            Sample step [s].

        Returns
        -------
        AutoForecaster
            ``self``.

        Raises
        ------
        ValueError
            On a non-2-D, empty, too short or non-finite array, or a bad ``dt``.

        """
        x = self._validated(snapshots, dt)
        self._fit(x, dt)
        # after a change of dynamics, fit again on the history since it, if long enough
        # (docs/decisions/skill-v3.md#change-detector)
        change = self.change
        cut = 0 if change is None else change - self.history - 1
        cut = cut if 0 < cut <= x.shape[0] - self.minimum_samples else 0
        if cut:
            full = dict(self.__dict__)
            self._fit(x[cut:], dt)
            if not cut_wins(full['_losses'], self._losses, cut):
                self.__dict__.update(full)          # the whole history's fit stays
                cut = 0
        self.change, self.cut = change, cut
        return self

    def _fit(self, x, dt):
        """Fit, backtest and calibrate on the validated history ``x``; see :meth:`fit`."""
        self._climate_cache = {}
        length, n = x.shape
        spw, steps = self.samples_per_wave, self.steps
        self._use(length)
        origins = backtest_origins(length, self._models.history, steps, spw)
        coefficients = self._models.fit(x, origins)     # forgets the refits' Grams
        forecasts = self._models.forecast(x, origins, coefficients, steps)
        # Backtests: origins[1:], truth x[o + h - 1] for lead h where it exists.
        truth, valid = backtest_truth(x, origins[1:], steps)                  # (J-1, H, .)
        anchors = self._anchors(x, origins, truth, valid)                     # (J, n)
        truth = valid * (truth - anchors[1:, None])
        if self.combine:
            forecasts = self._combined(forecasts, truth + valid * anchors[1:, None], valid)
        anomaly = forecasts[:, 1:] - anchors[None, 1:, None]
        radius = POOL_LEADS * spw // 32
        with np.errstate(over='ignore'):       # a runaway candidate: alpha clips to 0 or 1
            alpha = pooled(np.sum(valid * truth * anomaly, axis=1), radius) / np.maximum(
                pooled(np.sum(valid * anomaly ** 2, axis=1), radius), np.finfo(float).tiny)
        alpha = np.clip(alpha, 0.0, 1.0) if self.shrink else np.ones_like(alpha)  # (C, H, n)
        # rows: the candidates, the naive forecast, the combination (if any)
        errors = self._with_naive(valid * (truth - alpha[:, None] * anomaly),
                                  truth[None])                                # (M, J-1, H, n)
        self._select(errors, origins[1:], length)
        choice, lead, variable = self._lead_choice()                         # (H, n) each
        # the selection and the combination weights judge the models as fitted; the
        # intervals and the forecast are those of the damped forecasts of the models in use,
        # from the final origin and the calibration origins (docs/decisions/auto.md)
        rows = np.concatenate([[0], 1 + np.flatnonzero(
            calibration_origins(origins[1:], length, self._models.history))])
        count = len(self.candidates)
        growth, damped_forecasts = self._damp(
            x, origins[rows], [c[rows] for c in coefficients], forecasts[:count, rows],
            anchors[rows], self._used())
        self.growth = growth[:, 0]
        if self.combine:
            damped_forecasts = np.concatenate(
                [damped_forecasts, self._combination(damped_forecasts)[None]])
        backtests = rows[1:] - 1
        used = origins[rows]
        models = (anchors[None, rows, None]
                  + alpha[:, None] * (damped_forecasts - anchors[None, rows, None]))
        self._alpha = alpha
        self.shrinkage = self._with_naive(alpha, np.zeros((1, steps, n)))[choice, lead, variable]
        self._lead_weights = smooth_lead_weights(choice, len(self.candidates) + 1
                                                 + bool(self.combine), BLEND_LEADS * spw // 32)
        composed, climate = self._compose(x, used, models)
        valid = valid[backtests]
        observed = truth[backtests] + valid * anchors[rows[1:], None]
        composed, self._paper_evidence = with_paper(
            self.paper, x, used, composed, self.naive_last, self.history, spw, dt,
            truth=(observed, valid))
        # the models have shown skill where the backtests calibrate a band; elsewhere the
        # forecast hands over to climatology (docs/decisions/auto.md#short-history)
        _, scores, cumulative = conformal_calibration(
            valid * (observed - composed[1:]), valid, used[1:], spw, self.now)
        calibrated = np.isfinite(conformal_factor(scores, cumulative, self.level))
        self._climate_weight = no_skill_weight(np.repeat(calibrated, spw, axis=0),
                                               BLEND_LEADS * spw // 32)
        final = self._finish(x, used, composed, climate)
        residuals = valid * (observed - final[1:])                             # (J', H, n)
        # the band follows the local amplitude (docs/decisions/auto.md#local-amplitude)
        amplitude = local_amplitude(x, used, LOCAL_WAVES * spw)
        self._local_reference = np.sqrt(np.mean(amplitude[1:] ** 2, axis=0))
        ratio = local_ratio(amplitude, self._local_reference)
        (self.local_exponent, self._scale, self._scores,
         self._cumulative) = local_calibration(residuals, valid, used[1:], ratio[1:], spw,
                                               self.now, self.level, self._block,
                                               self._climate_band(x, self.level))
        self._scale = self._scale * subset_ratio(residuals, valid, used[1:], spw)
        self._factor_cache = {}
        self._path_scale = ratio[1:, None] ** np.repeat(self.local_exponent, spw, axis=0)
        self.error_paths, self._path_library = np.where(valid, residuals, np.nan), {}
        self.error_origins = used[1:].copy()
        self.dt = float(dt)
        self.origins = origins[::-1].copy()
        self._state = {'forecast': final[0], 'climate': climate[0],
                       'coefficients': [coefficient[0] for coefficient in coefficients],
                       'x': x, 'local': self._local(x)}
        self.choice = tuple(self._describe(wave) for wave in range(self.now))
        return self

    def _compose(self, x, origins, models):
        """
        Blend the rows' forecasts from ``origins`` by the per-lead weights of the choice.

        ``models`` (C[+1], J, H, n) are the candidates' (damped, shrunk) forecasts and the
        combination's; the naive row is the climatological forecast, anchored on the last
        observation. Returns the composed forecasts and the climatological ones, (J, H, n).
        """
        climate = climatological_forecast(x, origins, self.steps, self.naive_last,
                                          self._climate_window)
        rows = self._with_naive(models, climate[None])
        composed = np.zeros_like(climate)
        for row, weight in enumerate(self._lead_weights):
            if np.any(weight > 0):        # rows not in use may hold runaway forecasts
                composed += np.where(weight > 0, weight * rows[row], 0.0)
        return composed, climate

    def _finish(self, x, origins, composed, climate):
        """Blend toward climatology where the models lack skill and bound the steps."""
        weight = self._climate_weight
        blended = (1.0 - weight) * composed + weight * climate
        cap = MAX_STEP_RATIO * largest_step(x, origins, self.samples_per_wave)
        return slew_limited(blended, x[origins - 1], cap)

    def _climate_band(self, x, level):
        """Return the climatological half-width (H, n) of the history ``x`` at ``level``."""
        # cached per level; fit and refit empty the cache, as they change the history
        if level not in self._climate_cache:
            self._climate_cache[level] = climatological_half_width(
                x, self.steps, self.naive_last, level, self._climate_window,
                max(1, self.samples_per_wave // CLIMATE_STARTS_PER_WAVE))
        return self._climate_cache[level]

    def _with_naive(self, models, naive):
        """Insert the naive row at index ``len(candidates)`` (before the combination)."""
        count = len(self.candidates)
        return np.concatenate([models[:count], naive, models[count:]])

    def _combined(self, forecasts, truth, valid):
        """Append the inverse-MSE combination (:attr:`weights`), (C+1, J, H, n)."""
        self.weights = combination_weights(forecasts[:self.combine], truth, valid,
                                           self.samples_per_wave)
        return np.concatenate([forecasts, self._combination(forecasts)[None]])

    def _combination(self, forecasts):
        """Combine the first ``combine`` rows of ``forecasts`` (C, J, H, n) by the weights."""
        return np.einsum('khn,kjhn->jhn', self.weights, forecasts[:self.combine])

    def refit(self, snapshots, dt):
        """
        Refit the models chosen by the last :meth:`fit` on new snapshots, without backtests.

        The selection per horizon wave, the naive forecast's kind per variable, the
        shrinkage and the interval calibration of the last :meth:`fit` are kept; only the
        chosen delay models are fitted again (one least-squares fit each, on the training
        rows :meth:`fit` would use for its final model) and the naive forecast is taken
        from the new snapshots. On the snapshots of the last :meth:`fit` the forecast is
        that fit's forecast (up to rounding). Meant for a node that runs :meth:`fit` every
        few waves and :meth:`refit` on every new wave in between.

        Parameters
        ----------
        snapshots : array_like, shape (T, n)
            As in :meth:`fit`, the same ``n`` variables.
        dt : float
            Sample step [s].

        Returns
        -------
        AutoForecaster
            ``self``.

        Raises
        ------
        ValueError
            Before a :meth:`fit`, on a different number of variables, or as :meth:`fit`.

        """
        x = self._continuing(snapshots, dt)
        coefficients = list(self._state['coefficients'])
        for c, solution in self._models.refit(x, self._used()).items():
            coefficients[c] = solution
        return self._issue(x, dt, coefficients)

    def reissue(self, snapshots, dt):
        """
        Forecast from new snapshots with the models of the last fit or refit, unchanged.

        What :meth:`refit` does but the least squares: the chosen models' coefficients,
        their damping, the selection, the calibration and the band's climatological cap
        stay; the forecasts start from the newest snapshots, and the naive and
        climatological forecasts are those of the new history. Meant for a node that issues
        the forecast at every new sample between refits, so that a controller's preview
        starts from the last observation. Parameters, return value and errors as
        :meth:`refit`.
        """
        x = self._continuing(snapshots, dt)
        return self._issue(x, dt, list(self._state['coefficients']), self.growth)

    def _continuing(self, snapshots, dt):
        """Validate snapshots that continue the fitted variables."""
        state = self._fitted()
        x = self._validated(snapshots, dt)
        x = x[min(self.cut, x.shape[0] - self.minimum_samples):]     # the fit's cut
        n = x.shape[1]
        if n != state['x'].shape[1]:
            raise ValueError(f'got {n} variables, the last fit had '
                             f'{state["x"].shape[1]}')
        return x

    def _issue(self, x, dt, coefficients, growth=None):
        """
        Forecast from the end of ``x`` with the chosen models' ``coefficients``.

        With the models' ``growth`` (C,) of an earlier issue, their damping and the band's
        climatological cap are kept; else both are those of ``x``.
        """
        kept = growth is not None
        n = x.shape[1]
        count = len(self.candidates)
        final = np.zeros((count + bool(self.combine), self.steps, n))
        chosen = self._used()
        for c in chosen:
            top = int(self._lags[c][-1])
            final[c] = recursive_forecast(x[None, -top - 1:], coefficients[c][None],
                                          self._lags[c], self.steps)[0]
        anchor = np.where(self.naive_last, x[-1], x.mean(axis=0))
        if not kept:
            self._climate_cache = {}
        growth, damped_final = self._damp(
            x, np.array([x.shape[0]]), [coefficients[c][None] for c in range(count)],
            final[:count, None], anchor[None], chosen,
            None if growth is None else growth[:, None])
        self.growth = growth[:, 0]
        final[:count] = damped_final[:, 0]
        if self.combine:
            final[count] = self._combination(final[:, None])[0]
        models = (anchor + self._alpha * (final - anchor))[:, None]
        last = np.array([x.shape[0]])
        composed, climate = self._compose(x, last, models)
        composed, _ = with_paper(self.paper, x, last, composed, self.naive_last, self.history,
                                 self.samples_per_wave, dt, self._paper_evidence)
        self.dt = float(dt)
        self._state = {'forecast': self._finish(x, last, composed, climate)[0],
                       'climate': climate[0], 'coefficients': coefficients,
                       'x': self._state['x'] if kept else x, 'local': self._local(x)}
        self.choice = tuple(self._describe(wave) for wave in range(self.now))
        return self

    def _local(self, x):
        """Return the band's local-amplitude factor (steps, n) at the end of history ``x``."""
        window = LOCAL_WAVES * self.samples_per_wave
        ratio = local_ratio(local_amplitude(x, [x.shape[0]], window), self._local_reference)[0]
        return ratio ** np.repeat(self.local_exponent, self.samples_per_wave, axis=0)

    def _used(self):
        """Return the candidates the chosen forecaster uses, ascending."""
        count = len(self.candidates)
        used = set(self.selected[self.selected < count].tolist())
        if np.any(self.selected == count + 1):
            used.update(range(self.combine))
        return sorted(used)

    def _damp(self, x, origins, coefficients, forecasts, anchors, wanted, growth=None):
        """
        Damp the forecasts of the candidates ``wanted`` whose fits grow too much.

        ``forecasts[c, j]`` is candidate ``c``'s forecast from origin ``origins[j]`` (the
        model knows ``x[:o]``) with coefficients ``coefficients[c][j]``, and ``anchors[j]``
        the naive forecast there. Returns the growth (:func:`free_growth`), (C, J), NaN for
        the candidates not wanted, and the forecasts with every one whose growth exceeds
        :data:`MAX_GROWTH` scaled by :func:`damped`. Means and deviations are those of
        ``x[:o]``. A given ``growth`` (C, J), an earlier issue's, is applied as it is.
        """
        drifting = self.naive_last
        out = forecasts.copy()
        if growth is None:
            spread = prefix_spread(x, origins, drifting)
            means = prefix_means(x, origins)
            growth = np.full((len(self.candidates), len(origins)), np.nan)
            for c in wanted:
                growth[c] = free_growth(self._models.tails(x, origins, c) - means[:, None],
                                        coefficients[c], self._lags[c], self.steps, spread,
                                        drifting)
        for c in wanted:
            out[c] = damped(forecasts[c], anchors, growth[c], drifting)
        return growth, out

    def _lead_choice(self):
        """Index arrays (candidate, lead, variable), each (steps, n), of the choice."""
        choice = np.repeat(self.selected, self.samples_per_wave, axis=0)
        lead, variable = np.indices(choice.shape)
        return choice, lead, variable

    def _validated(self, snapshots, dt):
        x = validated_snapshots(snapshots, dt, 0, batch=False)
        if x.shape[0] < self.minimum_samples:
            raise ValueError(f'snapshots have T = {x.shape[0]} samples; AutoForecaster(now='
                             f'{self.now}) needs at least {self.minimum_samples}')
        return x

    def _anchors(self, x, origins, truth, valid):
        """Choose per variable the naive forecast (window mean or last value) by backtest."""
        means = prefix_means(x, origins)                                       # (J, n)
        last = x[origins - 1]
        error_mean = np.sum(valid * (truth - means[1:, None]) ** 2, axis=(0, 1))
        error_last = np.sum(valid * (truth - last[1:, None]) ** 2, axis=(0, 1))
        self.naive_last = error_last < error_mean                              # (n,)
        return np.where(self.naive_last, last, means)

    def _select(self, errors, origins, length):
        """Choose per wave and variable the incumbent unless another wins by the margin."""
        count, n = errors.shape[0], errors.shape[-1]
        ill_posed = self._models.ill_posed(length, n, count, self.combine)
        self.selected, self.backtest_error, self.standard_error = select_per_wave(
            errors, origins, length, self.samples_per_wave, self.now, len(self.candidates),
            self._incumbent, self.margin, ill_posed)
        ours = errors[self._incumbent]                  # and its own loss, for cut_wins
        self._losses = (origins, origin_losses(ours, np.ones_like(ours), self.samples_per_wave))
        self.change = change_origin(origin_losses(ours, errors[len(self.candidates)],
                                                  self.samples_per_wave),
                                    origins) if self.detect_changes else None

    def _describe(self, wave):
        chosen = self.selected[wave]
        parts = []
        for c in np.unique(chosen):
            variables = np.flatnonzero(chosen == c)
            if c == len(self.candidates):
                name = 'naive forecast (window mean, or last value of drifting variables)'
            elif c == len(self.candidates) + 1:
                name = ('inverse-MSE combination of ' + ' and '.join(
                    m.describe(self.samples_per_wave) for m in self.candidates[:self.combine]))
            else:
                name = self.candidates[c].describe(self.samples_per_wave)
            alpha = self.shrinkage[wave * self.samples_per_wave:
                                   (wave + 1) * self.samples_per_wave, variables]
            if c != len(self.candidates) and not np.all(alpha == 1):
                name += (f', shrunk toward the naive forecast by factors {alpha.min():.2f}..'
                         f'{alpha.max():.2f}')
            combination = c == len(self.candidates) + 1
            for m in range(self.combine) if combination else [c]:
                if m < len(self.candidates) and self.growth[m] > MAX_GROWTH:
                    which = f'member {m + 1}' if combination else 'model'
                    name += (f' ({which} damped: its free response grows '
                             f'{self.growth[m]:.3g}x over the horizon)')
            error = self.backtest_error[c, wave, variables].mean()
            parts.append(f'{name} for variables {", ".join(map(str, variables))} (backtest '
                         f'mean square error {error:.3f} relative to the naive forecast)')
        leads = slice(wave * self.samples_per_wave, (wave + 1) * self.samples_per_wave)
        if np.any(self._climate_weight[leads] > 0):
            parts.append('handing over to the climatological forecast (no backtest '
                         'calibrates a band)')
        return f'wave {wave + 1}: ' + '; '.join(parts)

    def _fitted(self):
        if self._state is None:
            raise ValueError('call fit() before forecast(), interval() or modes()')
        return self._state

    def forecast(self, steps):
        """
        Forecast the ``steps`` samples after the last snapshot.

        Parameters
        ----------
        steps : int
            Number of future samples, at most ``now * samples_per_wave``.

        Returns
        -------
        ndarray, shape (steps, n)
            Forecast in the units of the fitted snapshots.

        """
        steps = checked_steps(steps, self.steps)
        return self._fitted()['forecast'][:steps].copy()

    def interval(self, steps, level=None):
        """
        Split-conformal prediction interval of every forecast sample.

        Parameters
        ----------
        steps : int
            Number of future samples, at most ``now * samples_per_wave``.
        level : float, optional
            Nominal coverage in (0, 1) (default: the constructor's ``level``).

        Returns
        -------
        lo, hi : ndarray, shape (steps, n)
            Bounds in the units of the snapshots, finite, ``lo <= forecast <= hi``. The
            half-width is at most the climatological one of the recent history; where it
            is that (:meth:`climatological`: also where the backtests are too few for
            ``level``, ``level (W + 1) > W`` for the total weight ``W`` of a horizon wave's
            scores), the band is centred on the climatological forecast, moved toward the
            forecast as far as needed to hold it.

        """
        steps = checked_steps(steps, self.steps)
        level = self.level if level is None else self._check_level(level)
        centre, half = self._band(steps, level)
        forecast = self._fitted()['forecast'][:steps]
        # a centre clipped to forecast +- half may miss the forecast by an ulp: hold it
        return np.minimum(centre - half, forecast), np.maximum(centre + half, forecast)

    def _band(self, steps, level):
        """Return the centre and half-width of the band, (steps, n) each."""
        state = self._fitted()
        half, capped = self._half_width(steps, level)
        return climatological_centre(state['forecast'][:steps], state['climate'][:steps],
                                     capped, half), half

    def _half_width(self, steps, level):
        """
        Return the conformal half-width capped by the climatological one, (steps, n).

        And where the cap binds (the band is the climatological one), (steps, n) of bool.
        """
        band = self._climate_band(self._fitted()['x'], level)[:steps]   # first: fitted?
        if level not in self._factor_cache:     # the scores change in fit() only
            self._factor_cache[level] = pooled_factor(self._scores, self._cumulative, level,
                                                      self._block)
        factor = np.repeat(self._factor_cache[level], self.samples_per_wave, axis=0)[:steps]
        scale = self._scale[:steps] * self._fitted()['local'][:steps]
        with np.errstate(invalid='ignore'):          # inf * 0 (a constant channel): inf
            half = np.where(np.isinf(factor), np.inf, factor * scale)
        return np.minimum(half, band), half >= band

    def climatological(self, steps, level=None):
        """
        Return where the band of :meth:`interval` is the climatological band.

        Parameters
        ----------
        steps : int
            Number of future samples, at most ``now * samples_per_wave``.
        level : float, optional
            Nominal coverage in (0, 1) (default: the constructor's ``level``).

        Returns
        -------
        ndarray of bool, shape (steps, n)
            True where the models' calibrated band would be at least as wide as the
            history's climatological band (or is not calibrated), so the band is the latter.

        """
        steps = checked_steps(steps, self.steps)
        level = self.level if level is None else self._check_level(level)
        return self._half_width(steps, level)[1]

    def sample_paths(self, steps, n, seed=None):
        """
        Draw joint forecast paths, calibrated over leads and variables.

        Each path is the point forecast plus a Gaussian multiplier bootstrap of the
        recency-weighted backtest error paths of the forecaster (all variables jointly, from
        the calibration origins whose errors cover ``steps`` leads; the history's own
        climatological error paths where fewer than 3 do), times the first-wave error scale
        of one of those origins (a Gaussian scale mixture), scaled per lead and variable so
        that the pointwise 5-95 % quantiles are ``interval(steps, level=0.9)``
        (``docs/decisions/auto.md#scenario-paths``).

        Parameters
        ----------
        steps : int
            Number of future samples, at most ``now * samples_per_wave``.
        n : int
            Number of paths, at least 1.
        seed : None, int or numpy.random.Generator, optional
            Random source; the same seed gives the same paths.

        Returns
        -------
        ndarray, shape (n, steps, variables)
            Paths in the units of the snapshots, finite.

        Raises
        ------
        ValueError
            Before a :meth:`fit`, or on a bad ``steps``, ``n`` or ``seed``.

        """
        steps = checked_steps(steps, self.steps)
        count = check_int('n', n, 1)
        rng = random_source(seed)
        centre, half = self._band(steps, 0.9)
        return draw_paths(centre, half, self._library(steps), count, rng)

    def _library(self, steps):
        """Return the paths' library over ``steps`` leads, kept while the history is."""
        x = self._fitted()['x']
        kept = self._path_library.get(steps)
        if kept is None or kept[0] is not x:        # fitted or refitted since
            kept = self._path_library[steps] = (x, path_library(*error_library(
                x, steps, self.error_paths, self._path_scale, self.error_origins,
                self.samples_per_wave, self.naive_last, self._climate_window),
                self.samples_per_wave))
        return kept[1]

    def modes(self, wave=1):
        """
        Return the modal table of the model used in horizon wave ``wave`` (1-based).

        The model is the one chosen for most variables in that wave. The table is the
        eigen-analysis of the VAR's companion matrix fitted on the whole
        history (:func:`ship_dmd_forecast.baselines.modal_table`), before shrinkage; it is
        empty when the window mean is used.

        Returns
        -------
        ModalTable
            As :class:`ship_dmd_forecast.admd.ModalTable`.

        """
        state = self._fitted()
        wave = check_int('wave', wave, 1)
        if wave > self.now:
            raise ValueError(f'wave must be in 1..{self.now}, got {wave}')
        counts = np.bincount(self.selected[wave - 1], minlength=len(self.candidates) + 1)
        chosen = int(np.argmax(counts))
        if chosen == len(self.candidates) + 1:      # the combination: its heaviest member
            leads = slice((wave - 1) * self.samples_per_wave, wave * self.samples_per_wave)
            chosen = int(np.argmax(self.weights[:, leads].mean(axis=(1, 2))))
        x = state['x']
        if chosen == len(self.candidates):
            empty = np.zeros(0)
            return ModalTable(eigenvalue=empty.astype(complex), frequency=empty,
                              growth_rate=empty, participation=empty,
                              shapes=np.zeros((0, x.shape[1]), dtype=complex))
        window = self._models.windows[chosen]
        top = int(self._lags[chosen][-1])
        training = x if window is None else x[-(window + top + 1):]
        return modal_table(state['coefficients'][chosen], self._lags[chosen], training,
                           self.dt)
