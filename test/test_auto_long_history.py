# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""The candidate set by history length: the default set below LONG_HISTORY_WAVES, then the long."""
import numpy as np
import pytest

from ship_dmd_forecast.auto import AutoForecaster
from ship_dmd_forecast.auto_selection import (Candidate, DEFAULT_CANDIDATES,
                                              LONG_HISTORY_CANDIDATES, LONG_HISTORY_WAVES)

SPW = 32
DT = 0.5


def long_memory(count, seed):
    """
    Two variables of a known AR process with memory of 64 samples (two waves).

    ``a[t+1] = 0.5 a[t] + 0.4 a[t-64] + e``, ``b[t+1] = 0.3 b[t] + 0.3 a[t-64] + e'``, unit
    white noise; stable (``0.5 + 0.4 < 1``).
    """
    rng = np.random.default_rng(seed)
    noise = rng.standard_normal((count + 1000, 2))
    x = np.zeros_like(noise)
    for t in range(64, len(x) - 1):
        x[t + 1, 0] = 0.5 * x[t, 0] + 0.4 * x[t - 64, 0] + noise[t + 1, 0]
        x[t + 1, 1] = 0.3 * x[t, 1] + 0.3 * x[t - 64, 0] + noise[t + 1, 1]
    return x[1000:]


def outputs(model, steps=128):
    """Everything the node publishes of a fitted model."""
    lo, hi = model.interval(steps)
    return (model.forecast(steps), lo, hi, model.sample_paths(steps, 8, seed=1),
            model.selected, model.choice)


def assert_same(first, second):
    for a, b in zip(outputs(first), outputs(second)):
        if isinstance(a, tuple):
            assert a == b
        else:
            np.testing.assert_array_equal(a, b)


def test_the_set_switches_at_the_stated_history_and_is_the_default_below():
    x = long_memory(LONG_HISTORY_WAVES * SPW + 3 * SPW, seed=1)
    switch = LONG_HISTORY_WAVES * SPW
    model = AutoForecaster(SPW, now=4)
    default = AutoForecaster(SPW, now=4, candidates=DEFAULT_CANDIDATES)
    # the sizing is the default set's: the engine's buffers and first forecast do not move
    assert (model.history, model.minimum_samples) == (default.history, default.minimum_samples)
    assert model.candidates == DEFAULT_CANDIDATES
    for length in (64 * SPW + model.history, switch - 1):         # below: bit for bit
        assert_same(model.fit(x[:length], DT), default.fit(x[:length], DT))
        assert model.candidates == DEFAULT_CANDIDATES
    # the node's path: the window grows past the switch between two selections; the refits
    # and re-issues keep the last fit's set, as a model fitted on the default set does
    for length in (switch, switch + SPW):
        assert_same(model.refit(x[:length], DT), default.refit(x[:length], DT))
        assert_same(model.reissue(x[:length + 5], DT), default.reissue(x[:length + 5], DT))
    assert model.candidates == DEFAULT_CANDIDATES
    # the next selection, on a window at the switch, takes the long set
    model.fit(x[:switch], DT)
    assert model.candidates == LONG_HISTORY_CANDIDATES and model.combine == 2
    assert not np.array_equal(model.forecast(128), default.fit(x[:switch], DT).forecast(128))
    forecast = model.forecast(128)
    np.testing.assert_allclose(model.refit(x[:switch], DT).forecast(128), forecast,
                               rtol=1e-8, atol=1e-10)
    # a longer window refits with the long set's models, which need 64 samples of lags
    model.refit(x[-switch:], DT)
    assert model.candidates == LONG_HISTORY_CANDIDATES
    assert np.all(np.isfinite(model.forecast(128)))


def test_long_set_recovers_a_known_two_wave_memory():
    """
    An AR process with a two-wave lag: the long set's two-wave VAR recovers it.

    Against the generating coefficients (estimation error about ``1 / sqrt(8000)``), and
    against ordinary least squares on lag rows built here (``numpy.linalg.lstsq``; the
    candidate's relative ridge 1e-6 moves the coefficients by less than 1e-4).
    """
    x = long_memory(LONG_HISTORY_WAVES * SPW, seed=2)
    model = AutoForecaster(SPW, now=4).fit(x, DT)
    assert model.candidates == LONG_HISTORY_CANDIDATES
    two_waves = LONG_HISTORY_CANDIDATES.index(Candidate(nts=32, lag_stride=2))
    coefficients = model._state['coefficients'][two_waves]          # (1 + 2 * 33, 2)
    lags = np.arange(0, 65, 2)
    truth = np.zeros((len(lags), 2, 2))                  # (lag, regressor, target)
    truth[0] = [[0.5, 0.0], [0.0, 0.3]]
    truth[-1] = [[0.4, 0.3], [0.0, 0.0]]
    np.testing.assert_allclose(coefficients[1:].reshape(truth.shape), truth, atol=0.05)
    assert np.all(np.abs(coefficients[0]) < 0.05)                      # no intercept
    samples = np.arange(64, x.shape[0] - 1)
    rows = np.column_stack([np.ones(len(samples))] + [x[samples - lag] for lag in lags])
    reference = np.linalg.lstsq(rows, x[samples + 1], rcond=None)[0]
    np.testing.assert_allclose(coefficients, reference, atol=1e-4)
    # the default set sees 48 samples back at most: its incumbent forecasts worse
    default = AutoForecaster(SPW, now=4, candidates=DEFAULT_CANDIDATES).fit(x, DT)
    wave = 0
    ours = model.backtest_error[len(model.candidates) + 1, wave]
    theirs = default.backtest_error[len(default.candidates) + 1, wave]
    assert np.all(ours < theirs)


def test_long_history_is_checked_and_can_be_turned_off():
    x = long_memory(LONG_HISTORY_WAVES * SPW, seed=3)
    never = AutoForecaster(SPW, now=4, long_history=np.inf).fit(x, DT)
    assert never.candidates == DEFAULT_CANDIDATES
    earlier = AutoForecaster(SPW, now=4, long_history=64).fit(x[:64 * SPW], DT)
    assert earlier.candidates == LONG_HISTORY_CANDIDATES
    given = AutoForecaster(SPW, now=4, candidates=DEFAULT_CANDIDATES[:2]).fit(x, DT)
    assert given.candidates == DEFAULT_CANDIDATES[:2]
    for bad in (7, True, 'long', np.nan):
        with pytest.raises(ValueError, match='long_history'):
            AutoForecaster(SPW, now=4, long_history=bad)
