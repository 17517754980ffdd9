# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""Long histories: recency-weighted selection, so a shorter history wins after a change."""
import numpy as np
from scipy.signal import lfilter

from ship_dmd_forecast import auto_selection
from ship_dmd_forecast.auto import AutoForecaster
from ship_dmd_forecast.auto_selection import DEFAULT_CANDIDATES, select_per_wave
from ship_dmd_forecast.baselines import solve_lagged

SPW = 32


def sea(waves, period, mix, seed):
    """Three motions of a narrow-band sea of peak ``period`` samples, coupled by ``mix``."""
    rng = np.random.default_rng(seed)
    count = waves * SPW
    omega = 2 * np.pi / period
    primary = lfilter([1.0], [1.0, -2 * 0.985 * np.cos(omega), 0.985 ** 2],
                      rng.standard_normal(count + 500))[500:]
    secondary = lfilter([1.0], [1.0, -2 * 0.9 * np.cos(1.3 * omega), 0.81], primary)
    motions = [primary, mix[0] * primary + mix[1] * np.roll(secondary, 3), secondary]
    return np.column_stack(motions) + 0.05 * rng.standard_normal((count, 3))


def test_selection_weights_recent_origins():
    """A row better only on the newest origins wins with recency weights, not without."""
    origins = 1000 - SPW * np.arange(64)                  # descending, one wave apart
    rng = np.random.default_rng(0)
    base = np.exp(0.1 * rng.standard_normal((64, SPW, 1)))
    errors = np.ones((3, 64, SPW, 1))                     # rows: incumbent, other, naive
    errors[0], errors[1], errors[2] = base, base * 1.2, base * 3.0
    errors[1, :12] = base[:12] * 0.6                      # the other row: better lately
    args = (origins, 1000 + SPW, SPW, 1, 2, 0, 3.0, np.zeros(3, dtype=bool))
    uniform = select_per_wave(errors, *args, half_life=np.inf)[0]
    recent = select_per_wave(errors, *args, half_life=4.0)[0]
    assert uniform[0, 0] == 0 and recent[0, 0] == 1
    # backtest error: exp of the weighted mean over origins of the log square error of the
    # wave relative to the naive row's (computed here in a loop, weights 2^(-age / 4))
    weight = 0.5 ** (np.arange(64) / 4.0)
    for row in range(3):
        relative = [np.log(np.sum(errors[row, j] ** 2) / np.sum(errors[2, j] ** 2))
                    for j in range(64)]
        expected = np.exp(np.dot(relative, weight) / weight.sum())
        got = select_per_wave(errors, *args, half_life=4.0)[1][row, 0, 0]
        np.testing.assert_allclose(got, expected, rtol=1e-10)


def test_shorter_history_wins_again_after_a_change_of_sea(monkeypatch):
    """
    256 waves of one sea: the long-history incumbent; 16 waves after a change: not, by default.

    16 waves is one selection half-life (``SELECTION_HALF_LIFE``): the origins after the
    change then carry half the weight of the mean backtest losses, where with uniform
    weights they carry 16 of 128 origins; on this record uniform weights give the shorter
    history none of the cells.
    """
    before = sea(300, 32.0, (0.5, 1.0), 1)
    after = sea(100, 22.0, (-1.0, 0.3), 2)           # another peak period and coupling
    model = AutoForecaster(SPW, now=4, detect_changes=False)     # recency alone
    short = [c for c, candidate in enumerate(model.candidates)
             if candidate.training_waves is not None]
    stationary = before[:256 * SPW + model.history]
    changed = np.concatenate([before[:240 * SPW + model.history], after[:16 * SPW]])
    assert auto_selection.SELECTION_HALF_LIFE == 16.0
    assert not np.isin(model.fit(stationary, 0.5).selected, short).any()
    default = np.isin(model.fit(changed, 0.5).selected, short).sum()
    monkeypatch.setattr(auto_selection, 'SELECTION_HALF_LIFE', np.inf)
    assert not np.isin(model.fit(stationary, 0.5).selected, short).any()
    uniform = np.isin(model.fit(changed, 0.5).selected, short).sum()
    # wave-variable cells on a shorter history, of 12: the recency weights bring them back
    assert default >= 2 and uniform == 0


def test_recent_candidate_shares_the_all_history_fit_on_short_histories():
    """On 64 waves the 64-wave VAR is the all-history VAR; on 256 its own fit, its window."""
    from ship_dmd_forecast.auto_selection import (backtest_origins, CandidateModels,
                                                  RECENT_CANDIDATE)
    from ship_dmd_forecast.baselines import solve_lagged
    models = CandidateModels(DEFAULT_CANDIDATES, SPW)
    recent = DEFAULT_CANDIDATES.index(RECENT_CANDIDATE)
    twin = models.twins[recent]
    assert DEFAULT_CANDIDATES[twin].training_waves is None
    x = sea(300, 32.0, (0.5, 1.0), 3)
    for waves in (64, 256):
        history = x[:waves * SPW + models.history]
        origins = backtest_origins(len(history), models.history, 4 * SPW, SPW)
        coefficients = models.fit(history, origins)
        forecasts = models.forecast(history, origins, coefficients, 4 * SPW)
        if waves == 64:
            assert coefficients[recent] is coefficients[twin]
            np.testing.assert_array_equal(forecasts[recent], forecasts[twin])
        else:        # the newest origin: least squares on the last 64 waves (differences of
            # prefix Gram matrices: a few 1e-6 relative)
            rows = models.rows(history, recent)[-64 * SPW:]
            reference = solve_lagged(rows.T @ rows, x.shape[1], RECENT_CANDIDATE.ridge)
            np.testing.assert_allclose(coefficients[recent][0], reference, rtol=1e-5,
                                       atol=1e-7)
            assert not np.allclose(coefficients[recent][0], coefficients[twin][0])


def test_window_shift_finds_the_continuation():
    old = np.arange(40.0).reshape(20, 2)
    assert auto_selection.window_shift(old, old.copy()) == 0
    assert auto_selection.window_shift(old, np.vstack([old[5:], [[99.0, 98.0]] * 5])) == 5
    assert auto_selection.window_shift(old, np.vstack([old, old[:3] + 100])) == 0   # grows
    changed = old[5:].copy()
    changed[7, 1] += 1e-12                       # one value differs: not a continuation
    assert auto_selection.window_shift(old, changed) is None
    assert auto_selection.window_shift(old, old[5:10]) is None      # shorter than the overlap
    assert auto_selection.window_shift(old, old[:, :1]) is None     # other variables


def test_refit_gram_updates_match_least_squares_on_the_training_rows():
    # each refit's coefficients against an independent fit: lag rows built here, solved by
    # the penalised normal equations of the baselines, on a node-like sequence of windows
    # (growing to 48 waves, sliding by a wave, a jump that is no continuation)
    x_all = sea(130, 12.0, (0.6, 0.3), seed=5)
    models = auto_selection.CandidateModels(DEFAULT_CANDIDATES, SPW)
    chosen = list(range(len(DEFAULT_CANDIDATES)))
    ends = list(range(20 * SPW, 48 * SPW, SPW)) + list(range(48 * SPW, 70 * SPW, SPW))
    ends += [100 * SPW, 100 * SPW + 7, 101 * SPW + 7]
    updated = 0
    for end in ends:
        x = x_all[max(0, end - 48 * SPW):end]
        fitted = models.refit(x, chosen)
        updated += sum(1 for cached in models._refit_grams.values() if cached[2] > 0)
        for c in chosen:
            lags = models.lags[c]
            top = int(lags[-1])
            samples = np.arange(models.history, x.shape[0] - 1)
            if models.windows[c] is not None:
                samples = samples[-models.windows[c]:]
            rows = np.column_stack([np.ones(len(samples))] + [x[samples - lag] for lag in lags]
                                   + [x[samples + 1]])
            assert top <= models.history
            expected = solve_lagged(rows.T @ rows, x.shape[1], models.candidates[c].ridge)
            np.testing.assert_allclose(fitted[c], expected, rtol=1e-7,
                                       atol=1e-9 * np.max(np.abs(expected)))
    assert updated > 0                                    # the updates were exercised
    assert max(cached[2] for cached in models._refit_grams.values()) \
        <= auto_selection.MAX_GRAM_UPDATES
