# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
The candidate models of :class:`ship_dmd_forecast.auto.AutoForecaster` and their selection.

:class:`Candidate` describes one least-squares VAR with Hankel delays (ADMD(NDE 0, NTS q) in
companion form); :class:`CandidateModels` fits a candidate set at every rolling backtest
origin at once and forecasts from each; :func:`select_per_wave` keeps the incumbent per
horizon wave and variable unless another candidate wins by a margin; :func:`combination_weights`
gives the inverse-MSE weights of the incumbent combination. Reasons and measurements:
``docs/decisions/auto.md``.

Key decisions (each measured there):

* Candidates :data:`DEFAULT_CANDIDATES`: the study's VAR baseline, a longer-memory VAR, the
  paper's 5415M ADMD setup in delay form and the study's VAR on the last 64 waves; the naive
  forecast is always added (``docs/decisions/auto.md#candidates``,
  ``docs/decisions/skill-v3.md#recency``). From :data:`LONG_HISTORY_WAVES` waves of history
  on, :data:`LONG_HISTORY_CANDIDATES`, whose incumbent has two waves of memory
  (:func:`candidate_sets`, ``docs/decisions/skill-v3.md#long-history-set``).
* The incumbent is the inverse-MSE combination of the two VARs, weights pooled over
  :data:`COMBINE_POOL_LEADS` leads so they are smooth in the lead (``#incumbent``).
* Backtests strictly from the past, origins one wave apart; every training window's Gram
  matrix is a difference of prefix sums of one-wave segment Grams, and nested candidates
  share one Cholesky factorisation (``#backtests``). A refit on the next wave's window
  updates the last refit's Gram matrix by the rows that left and entered the training span
  (``skill-v3.md#where-the-time-goes-on-a-long-history``).
* Selection by the mean log loss with a margin of :data:`DEFAULT_MARGIN` Newey-West standard
  errors (Diebold & Mariano 1995), per wave and variable (``#selection``); origins weighted
  by recency, half-life :data:`SELECTION_HALF_LIFE`, so the 64-wave VAR wins again after a
  change of sea state or course (``skill-v3.md#recency``).
* Ill-posed fits (fewer than :data:`OVERFIT_RATIO` rows per regressor) must also beat the
  naive forecast in plain mean square error, else the well-posed row of the lowest mean loss
  that does is used: on short histories :data:`SHORT_HISTORY_CANDIDATE`, the study's memory
  with half its regressors, or the naive forecast (``#ill-posed-fits``).
"""
from dataclasses import dataclass
import math

import numpy as np
from scipy.linalg import lapack

from .auto_calibration import newey_west_variance
from .baselines import lag_rows, penalised_normal_equations, recursive_forecast
from .validation import check_int, check_ridge

#: Leads pooled on either side, in 32nds of a wave, for shrinkage.
POOL_LEADS = 4
#: Training rows per regressor below which a least-squares fit counts as ill-posed: its
#: expected out-of-sample mean square error exceeds the noise by ``p / (m - p - 1)``, more
#: than half at fewer than 3 rows per regressor (e.g. Hastie, Tibshirani & Friedman 2009,
#: sec. 7.3).
OVERFIT_RATIO = 3.0
#: Refits in a row whose Gram matrix is updated from the previous one before it is computed
#: afresh, which bounds the rounding that the subtractions accumulate.
MAX_GRAM_UPDATES = 8
#: Fewest waves of training at the first backtest origin.
MIN_TRAINING_WAVES = 2
#: Default selection margin: another candidate replaces the incumbent (the combination)
#: in a horizon wave only if its mean backtest loss is lower by more than this many
#: standard errors of the loss difference (Diebold & Mariano 1995).
DEFAULT_MARGIN = 3.0
#: Default number of leading candidates combined by inverse backtest error into the
#: incumbent (Bates & Granger 1969).
DEFAULT_COMBINE = 2
#: Leads pooled on either side, in 32nds of a wave, for the combination weights.
COMBINE_POOL_LEADS = 8
#: Half-life [waves] of a backtest origin's weight in the selection, counted back from the
#: newest: with :data:`RECENT_CANDIDATE` the shorter history wins again within a few tens of
#: waves of a change of sea state or course, and a stationary record keeps its skill
#: (``docs/decisions/skill-v3.md#recency``; ``math.inf`` weighs all origins alike as before).
SELECTION_HALF_LIFE = 16.0


@dataclass(frozen=True)
class Candidate:
    """
    One delay model of the candidate set.

    Attributes
    ----------
    nts : int
        Lagged copies ``q`` beyond lag 0.
    lag_stride : int
        Lag stride in 32nds of a wave (scaled to ``samples_per_wave``).
    training_waves : float or None
        Training window in waves (most recent); None: all the past.
    ridge : float
        Relative ridge penalty (:func:`ship_dmd_forecast.baselines.solve_lagged`).

    """

    nts: int
    lag_stride: int
    training_waves: float = None
    ridge: float = 1e-6

    def describe(self, samples_per_wave):
        """Return the candidate in words."""
        stride = self.stride(samples_per_wave)
        training = ('all the past' if self.training_waves is None
                    else f'the last {self.training_waves:g} waves')
        return (f'VAR lags 0..{self.nts * stride} step {stride} on {training}, '
                f'ridge {self.ridge:g}')

    def stride(self, samples_per_wave):
        """Return the lag stride in samples."""
        return max(1, round(self.lag_stride * samples_per_wave / 32))


#: The study's VAR on the last 64 waves: the shorter history of the default set, which wins
#: after a change of sea state or course (``docs/decisions/skill-v3.md#recency``). On 64 waves
#: or fewer it is the all-history VAR, and shares its fit and forecast.
RECENT_CANDIDATE = Candidate(nts=16, lag_stride=2, training_waves=64)
#: The study's one wave of memory at half its lag resolution (lags 0, 4, ..., 32 in 32nds of
#: a wave): about half the regressors, so its fit is well-posed (at least
#: :data:`OVERFIT_RATIO` rows per regressor) from 9.4 waves of KCS's 11 variables on, where
#: the study's VAR needs 17.7 and the longer memory 26; the well-posed model a short history
#: falls back on when the incumbent runs away (``docs/decisions/auto.md#ill-posed-fits``).
SHORT_HISTORY_CANDIDATE = Candidate(nts=8, lag_stride=4)
#: The default candidate set (``docs/decisions/auto.md#candidates``); the combination of the
#: first two is the incumbent of the selection, and the naive forecast is always added.
DEFAULT_CANDIDATES = (
    Candidate(nts=16, lag_stride=2),
    Candidate(nts=24, lag_stride=2),
    Candidate(nts=3, lag_stride=1, training_waves=8),
    RECENT_CANDIDATE,
    SHORT_HISTORY_CANDIDATE,
)
#: The candidate set of long histories (``docs/decisions/skill-v3.md#long-history-set``), used
#: with ``combine=LONG_HISTORY_COMBINE``: the incumbent combines lags to 1.5 and 2 waves on all
#: the history; the default set's challengers and its one-wave VAR on all the history are the
#: challengers. ``AutoForecaster`` uses it from :data:`LONG_HISTORY_WAVES` waves on.
LONG_HISTORY_CANDIDATES = (
    Candidate(nts=24, lag_stride=2),
    Candidate(nts=32, lag_stride=2),
    Candidate(nts=3, lag_stride=1, training_waves=8),
    RECENT_CANDIDATE,
    SHORT_HISTORY_CANDIDATE,
    Candidate(nts=16, lag_stride=2),
)
#: Members of the incumbent combination of :data:`LONG_HISTORY_CANDIDATES`.
LONG_HISTORY_COMBINE = 2
#: Waves of history (snapshots given, lag history included) from which
#: ``AutoForecaster(candidates=None)`` uses :data:`LONG_HISTORY_CANDIDATES`: at 64 and 128
#: waves of 5415M the default set is as good or better (the two-wave memory has 8.8 and 18
#: training rows per regressor), at 256 the long set (35 rows) is better
#: (``docs/decisions/skill-v3.md#long-history-set``).
LONG_HISTORY_WAVES = 256


def candidate_sets(candidates, combine, long_history, samples_per_wave):
    """
    Return the candidate sets of ``AutoForecaster`` by history length, checked.

    Parameters
    ----------
    candidates : sequence of Candidate or None
        The delay models. None: :data:`DEFAULT_CANDIDATES`, and from ``long_history`` waves
        on :data:`LONG_HISTORY_CANDIDATES` with :data:`LONG_HISTORY_COMBINE` members.
    combine : int
        Members of the incumbent combination of ``candidates`` (0 or 1: none).
    long_history : float
        Waves of snapshots [waves] from which the long-history set is used, at least 8
        (``math.inf``: never); ignored with ``candidates``.
    samples_per_wave : int
        Samples per encounter wave.

    Returns
    -------
    list of tuple (int, CandidateModels, int)
        Per set, ascending: the fewest snapshots [samples] it is used from (the first: 0),
        its models, and its combination's members (0: none).

    """
    sets = [(DEFAULT_CANDIDATES if candidates is None else candidates, combine, 0)]
    if candidates is None:
        if isinstance(long_history, bool) or not isinstance(
                long_history, (int, float, np.integer, np.floating)) or not long_history >= 8:
            raise ValueError(f'long_history must be a number >= 8, got {long_history!r}')
        if long_history < math.inf:
            sets.append((LONG_HISTORY_CANDIDATES, LONG_HISTORY_COMBINE,
                         math.ceil(long_history * samples_per_wave)))
    out = []
    for members, count, first in sets:
        members = tuple(members)
        if not members or not all(isinstance(c, Candidate) for c in members):
            raise ValueError('candidates must be a non-empty sequence of Candidate')
        for candidate in members:
            check_int('nts', candidate.nts, 0)
            check_int('lag_stride', candidate.lag_stride, 1)
            check_ridge(candidate.ridge)
            if candidate.training_waves is not None and not candidate.training_waves > 0:
                raise ValueError(f'training_waves must be positive or None: {candidate}')
        if count > len(members):
            raise ValueError(f'combine = {count} exceeds the {len(members)} candidates')
        out.append((first, CandidateModels(members, samples_per_wave), 0 if count == 1 else count))
    return out


def prefix_means(x, origins):
    """Mean of ``x[:o]`` for every origin ``o``, (J, n)."""
    return np.cumsum(x, axis=0)[origins - 1] / origins[:, None]


def pooled(values, radius):
    """Sum ``values`` (..., H, n) over leads within ``radius`` of each lead."""
    cumulative = np.cumsum(values, axis=-2)
    cumulative = np.concatenate([np.zeros_like(cumulative[..., :1, :]), cumulative], axis=-2)
    leads = values.shape[-2]
    upper = np.minimum(np.arange(leads) + radius + 1, leads)
    lower = np.maximum(np.arange(leads) - radius, 0)
    return cumulative[..., upper, :] - cumulative[..., lower, :]


class CandidateModels:
    """
    A candidate set on a grid: lag layouts, training windows and batched least squares.

    Parameters
    ----------
    candidates : sequence of Candidate
        The delay models.
    samples_per_wave : int
        Samples per encounter wave; the backtest origins are one wave (``stride``) apart.

    Attributes
    ----------
    lags : list of ndarray of int
        Per candidate its lags [samples].
    windows : list of int or None
        Per candidate its training window [samples], a multiple of ``stride``; None: all.
    hosts : list of int
        Per candidate the candidate whose regression has its columns as leading ones.
    twins : list of int or None
        Per windowed candidate an earlier one with the same lags and ridge on all the past
        (its fit wherever the window holds all the past), else None.
    history : int
        Leading samples that only feed lags (the largest lag).

    """

    def __init__(self, candidates, samples_per_wave):
        self.candidates = tuple(candidates)
        spw = samples_per_wave
        self.stride = spw
        self.lags = [np.arange(c.nts + 1) * c.stride(spw) for c in self.candidates]
        self.history = int(max(lags[-1] for lags in self.lags))
        self.windows = [None if c.training_waves is None
                        else self.stride * max(1, round(c.training_waves * spw / self.stride))
                        for c in self.candidates]
        self.hosts = [self._host(c) for c in range(len(self.candidates))]
        self.twins = [self._twin(c) for c in range(len(self.candidates))]
        self._refit_grams = {}          # host: (x, Gram of its training rows, updates)

    def rows(self, x, c):
        """Lagged rows of candidate ``c``; row ``r`` has target ``x[history + 1 + r]``."""
        top = int(self.lags[c][-1])
        return lag_rows(x[self.history - top:], self.lags[c])

    def tails(self, x, origins, c):
        """Return the samples that candidate ``c``'s lags reach before every origin."""
        top = int(self.lags[c][-1])
        return np.stack([x[o - top - 1:o] for o in origins])

    def _prefix_grams(self, rows, counts):
        """Gram matrices of ``rows[:c]`` for every ``c`` in ``counts`` (descending by stride)."""
        lowest = int(counts[-1])
        width = rows.shape[1]
        segments = rows[lowest:int(counts[0])].reshape(len(counts) - 1, self.stride, width)
        grams = np.empty((len(counts), width, width))
        grams[0] = rows[:lowest].T @ rows[:lowest]
        grams[1:] = np.swapaxes(segments, 1, 2) @ segments
        for k in range(1, len(counts)):      # a running sum (np.cumsum on axis 0 is slower)
            grams[k] += grams[k - 1]
        return grams[::-1]

    def _host(self, c):
        """Return the candidate whose regression has ``c``'s as its leading columns."""
        best = c
        for d, other in enumerate(self.candidates):
            lags = self.lags[d]
            if (self.windows[d] == self.windows[c] and other.ridge == self.candidates[c].ridge
                    and len(lags) > len(self.lags[best])
                    and np.array_equal(lags[:len(self.lags[c])], self.lags[c])):
                best = d
        return best

    def _twin(self, c):
        """Return an earlier all-past candidate with ``c``'s lags and ridge, else None."""
        if self.windows[c] is None:
            return None
        for d in range(c):
            if (self.windows[d] is None and self.candidates[d].ridge == self.candidates[c].ridge
                    and np.array_equal(self.lags[d], self.lags[c])):
                return d
        return None

    def solve_hosted(self, gram, n, wanted):
        """
        Solve the candidates ``wanted`` that share the host Gram matrices ``gram`` (B, ...).

        One Cholesky factorisation per matrix: the leading block of the host's factor is the
        factor of a nested candidate's normal matrix (same penalty on shared columns).
        """
        host = self.hosts[wanted[0]]
        normal, cross = penalised_normal_equations(gram, n, self.candidates[host].ridge)
        sizes = [1 + n * len(self.lags[c]) for c in wanted]
        out = {c: np.empty((gram.shape[0], size, n)) for c, size in zip(wanted, sizes)}
        for b in range(gram.shape[0]):
            # normal[b] is symmetric: its transpose is the Fortran-ordered matrix, no copy
            factor, info = lapack.dpotrf(normal[b].T, lower=1, clean=0)
            for c, size in zip(wanted, sizes):
                if info == 0:
                    out[c][b] = lapack.dpotrs(factor[:size, :size], cross[b, :size],
                                              lower=1)[0]
                else:            # not numerically positive definite: LU as the baselines
                    out[c][b] = np.linalg.solve(normal[b, :size, :size], cross[b, :size])
        return out

    def fit(self, x, origins):
        """
        Fit every candidate at every origin (descending; the model knows ``x[0:o]``).

        Returns
        -------
        list of ndarray, shape (J, 1 + n (nts + 1), n)
            Per candidate the coefficients at every origin (:func:`solve_lagged` layout).

        """
        n = x.shape[1]
        self._refit_grams = {}      # the refits after a fit start afresh, as in a new model
        counts = origins - 1 - self.history            # one-step pairs known at each origin
        out = [None] * len(self.candidates)
        shared = self._shared(len(origins))
        for host in sorted(set(self.hosts)):
            wanted = [c for c, h in enumerate(self.hosts) if h == host and c not in shared]
            if not wanted:
                continue
            window = self.windows[host]
            gram = self._prefix_grams(self.rows(x, host), counts)
            if window is not None:        # training rows since ``window`` samples before o
                back = window // self.stride
                if back < len(origins):   # else every origin trains on all it knows
                    gram[:len(origins) - back] -= gram[back:].copy()
            for c, coefficients in self.solve_hosted(gram, n, wanted).items():
                out[c] = coefficients
        for c, twin in shared.items():    # the same array: forecast() shares it too
            out[c] = out[twin]
        return out

    def _shared(self, count):
        """Windowed candidates that train on all the past at all ``count`` origins: {c: twin}."""
        return {c: twin for c, twin in enumerate(self.twins) if twin is not None
                and self.windows[c] // self.stride >= count}

    def refit(self, x, chosen):
        """Fit the candidates ``chosen`` on all of ``x`` (their training rows): {c: coef}."""
        out = {}
        n = x.shape[1]
        for host in sorted({self.hosts[c] for c in chosen}):
            wanted = sorted(c for c in chosen if self.hosts[c] == host)
            gram = self._training_gram(x, host)
            for c, solution in self.solve_hosted(gram[None], n, wanted).items():
                out[c] = solution[0]
        return out

    def _training_span(self, length, host):
        """Return the samples ``[k0, k1)`` of the training rows of ``host`` in ``length``."""
        end = length - 1
        window = self.windows[host]
        return (self.history if window is None else max(self.history, end - window)), end

    def _span_rows(self, x, host, first, stop):
        """Return the rows of ``host`` of the samples ``first..stop-1`` of ``x``."""
        top = int(self.lags[host][-1])
        return lag_rows(x[first - top:stop + 1], self.lags[host])

    def _training_gram(self, x, host):
        """
        Gram matrix of the training rows of ``host`` on ``x``.

        Updated from the last refit's when ``x`` continues it (the rows that left the training
        span subtracted, the new ones added), at most :data:`MAX_GRAM_UPDATES` times in a row;
        computed afresh otherwise.
        """
        first, stop = self._training_span(x.shape[0], host)
        cached = self._refit_grams.get(host)
        shift = None if cached is None else window_shift(cached[0], x)
        if shift is not None and cached[2] < MAX_GRAM_UPDATES:
            old, gram, updates = cached
            old_first, old_stop = self._training_span(old.shape[0], host)
            # the spans in the old window's sample numbers: the new one starts ``shift`` later
            leaving = (old_first, min(first + shift, old_stop))
            entering = (max(old_stop, first + shift), stop + shift)
            changed = (leaving[1] - leaving[0]) + (entering[1] - entering[0])
            if first + shift <= old_stop and 2 * changed < stop - first:
                gram = gram.copy()
                if leaving[1] > leaving[0]:
                    rows = self._span_rows(old, host, *leaving)
                    gram -= rows.T @ rows
                if entering[1] > entering[0]:
                    rows = self._span_rows(x, host, entering[0] - shift, entering[1] - shift)
                    gram += rows.T @ rows
                self._refit_grams[host] = (x.copy(), gram, updates + 1)
                return gram
        rows = self._span_rows(x, host, first, stop)
        gram = rows.T @ rows
        self._refit_grams[host] = (x.copy(), gram, 0)
        return gram

    def forecast(self, x, origins, coefficients, steps):
        """Forecast every candidate from every origin, (C, J, steps, n)."""
        out = np.empty((len(self.candidates), len(origins), steps, x.shape[1]))
        for c, lags in enumerate(self.lags):
            twin = self.twins[c]
            if twin is not None and coefficients[c] is coefficients[twin]:
                out[c] = out[twin]
            else:
                out[c] = recursive_forecast(self.tails(x, origins, c), coefficients[c], lags,
                                            steps)
        return out

    def ill_posed(self, length, n, count, combine):
        """Return per row of the backtest errors whether its final fit has too few rows."""
        pairs = length - 1 - self.history
        ratio = [min(pairs, window or pairs) / (1.0 + n * len(lags))
                 for lags, window in zip(self.lags, self.windows)]
        rows = ratio + [np.inf]                                         # the naive forecast
        if count > len(rows):                                           # the combination
            rows.append(min(ratio[:combine]))
        return np.array(rows) < OVERFIT_RATIO


def window_shift(old, new):
    """
    Return ``s`` such that ``new`` continues ``old`` by ``s`` samples, else None.

    ``new[:len(old) - s]`` equals ``old[s:]`` exactly (the same grid rows, the newest ones
    added at the end), with ``0 <= s < len(old)`` and ``len(new) >= len(old) - s``.
    """
    if new.shape[1:] != old.shape[1:] or new.shape[0] == 0:
        return None
    for shift in np.flatnonzero(np.all(old == new[0], axis=1)):
        overlap = old.shape[0] - shift
        if new.shape[0] >= overlap and np.array_equal(old[shift:], new[:overlap]):
            return int(shift)
    return None


def backtest_origins(length, history, steps, samples_per_wave):
    """Origins from the middle of the usable history to its end, last one ``length``."""
    first = history + 1 + max(MIN_TRAINING_WAVES * samples_per_wave,
                              math.ceil((length - history - 1 - steps) / 2))
    return length - samples_per_wave * np.arange((length - first) // samples_per_wave + 1)


def backtest_truth(x, origins, steps):
    """
    Return the truth (J, H, n) from every origin ``o``, ``x[o + h]`` (0 past the end), and mask.

    The mask (J, H, 1) is true where ``o + h`` is inside ``x``.
    """
    index = origins[:, None] + np.arange(steps)
    valid = (index < x.shape[0])[..., None]
    return np.where(valid, x[np.minimum(index, x.shape[0] - 1)], 0.0), valid


def select_per_wave(errors, origins, length, samples_per_wave, now, naive, incumbent, margin,
                    ill_posed, half_life=None):
    """
    Choose per wave and variable the incumbent unless another wins by the margin.

    Parameters
    ----------
    errors : ndarray, shape (M, J, H, n)
        Backtest errors of every row (candidates, the naive forecast, the combination)
        from the origins ``origins`` (descending), ``H = now samples_per_wave``.
    origins : ndarray of int, shape (J,)
        The backtest origins.
    length : int
        Samples in the history.
    samples_per_wave, now : int
        The grid and the horizon in waves.
    naive, incumbent : int
        Rows of the naive forecast and of the incumbent.
    margin : float
        Newey-West standard errors by which another row must beat the incumbent.
    ill_posed : ndarray of bool, shape (M,)
        Rows that must also beat the naive forecast in plain mean square error; where the
        chosen one does not, the well-posed row of the lowest mean loss among those that
        do is chosen instead (the naive row must be well-posed).
    half_life : float, optional
        Waves over which an origin's weight in the mean losses halves (newest: 1; default
        :data:`SELECTION_HALF_LIFE`); the standard error is the Newey-West one scaled to the
        weights' effective count.

    Returns
    -------
    selected : ndarray of int, shape (now, n)
        The chosen row per wave and variable.
    backtest_error, standard_error : ndarray, shape (M, now, n)
        Geometric-mean backtest error relative to the naive forecast, and the Newey-West
        standard error of each row's log loss minus the incumbent's.

    """
    spw, count = samples_per_wave, errors.shape[0]
    half_life = SELECTION_HALF_LIFE if half_life is None else half_life
    squares = errors ** 2
    squares = squares.reshape(count, squares.shape[1], now, spw, -1).sum(axis=3)
    n = squares.shape[-1]
    backtest_error = np.zeros((count, now, n))
    standard_error = np.zeros((count, now, n))
    selected = np.zeros((now, n), dtype=int)
    for wave in range(now):
        inside = origins + (wave + 1) * spw <= length                     # whole wave seen
        per_origin = squares[:, inside, wave]                             # (M, J', n)
        age = (origins[inside].max() - origins[inside]) / spw
        weight = 0.5 ** (age / half_life)
        weight = weight / weight.sum()                                    # (J',)
        # log mean square error per origin: a geometric mean, robust to the few
        # origins where a model runs away (the study scores medians)
        loss = np.log(np.maximum(per_origin, np.finfo(float).tiny))
        loss = loss - loss[naive].T @ weight                              # naive: 0
        mean = np.einsum('mjn,j->mn', loss, weight)
        # origins (one wave apart) whose waves share targets or dynamics: up to wave + 1
        # apart; the weighted mean's variance is the plain mean's times J' sum(w^2) (Kish)
        error = np.sqrt(newey_west_variance(np.swapaxes(loss - loss[incumbent], 1, 2),
                                            wave + 1) * len(weight) * np.sum(weight ** 2))
        better = mean + np.where(error > 0, margin * error, 0.0) < mean[incumbent]
        better[incumbent] = True
        chosen = np.argmin(np.where(better, mean, np.inf), axis=0)
        # an ill-posed model (fewer than OVERFIT_RATIO training rows per regressor) must
        # also beat the naive forecast in plain mean square error: the log loss discounts
        # the runaway origins that such a fit makes common. Where it does not, the fits
        # at these origins run away: of the well-posed rows that beat the naive forecast in
        # plain mean square error too (the naive forecast among them) the one of the lowest
        # mean loss is used
        plain = np.einsum('mjn,j->mn', per_origin, weight)
        runaway = (plain[chosen, np.arange(n)] > plain[naive]) & ill_posed[chosen]
        eligible = ~ill_posed[:, None] & (plain <= plain[naive])
        fallback = np.argmin(np.where(eligible, mean, np.inf), axis=0)
        selected[wave] = np.where(runaway, fallback, chosen)
        backtest_error[:, wave] = np.exp(mean)
        standard_error[:, wave] = error
    return selected, backtest_error, standard_error


def combination_weights(members, truth, valid, samples_per_wave):
    """
    Inverse-MSE combination weights (Bates & Granger 1969), (k, H, n), summing to 1.

    ``members`` (k, J, H, n) are the members' forecasts from every origin (the first one is
    not scored), ``truth`` and ``valid`` (J-1, H, n / 1) the backtest truth. Weights per lead
    and variable, proportional to the inverse backtest mean square error pooled over
    :data:`COMBINE_POOL_LEADS` leads on either side (smooth in the lead, so the combined
    forecast has no jump at a wave boundary).
    """
    radius = COMBINE_POOL_LEADS * samples_per_wave // 32
    error = valid * (truth - members[:, 1:])                             # (k, J-1, H, n)
    square = pooled(np.sum(error ** 2, axis=1), radius)                  # (k, H, n)
    weights = 1.0 / np.maximum(square, np.finfo(float).tiny)
    return weights / weights.sum(axis=0)
