# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""The ceiling bench's logic: the limit's forecasts, its errors, the known-future paths."""
import numpy as np
import pytest
from ship_dmd_forecast.evaluation.limit import limit_lags

SAMPLES_PER_WAVE = 32


@pytest.fixture(scope='module')
def bench(load_bench):
    return load_bench('bench_quiescence_limit')


def relaxation(lags, gain=0.5, level=2.0):
    """Coefficients of ``x[k+1] = level (1 - gain) + gain x[k]`` in the solve_lagged layout."""
    coefficients = np.zeros((1 + len(lags), 1))
    coefficients[0, 0] = level * (1.0 - gain)
    coefficients[1, 0] = gain                                    # lag 0
    return coefficients


def test_forecasts_start_at_the_origin_and_follow_the_recursion(bench):
    lags = limit_lags(SAMPLES_PER_WAVE)
    values = np.linspace(-3.0, 5.0, 200)[:, None]
    origins = np.array([70, 120, 199])
    out = bench.lagged_forecasts(values, origins, 6, relaxation(lags), lags)
    # closed form: x[o + j] = 2 + (x[o - 1] - 2) 0.5 ** (j + 1), from the last observed x[o - 1]
    expected = 2.0 + (values[origins - 1, 0, None] - 2.0) * 0.5 ** np.arange(1, 7)
    np.testing.assert_allclose(out[..., 0], expected, rtol=1e-12, atol=1e-12)


def test_errors_of_an_exact_model_vanish_and_use_only_the_samples_before_the_end(bench):
    lags = limit_lags(SAMPLES_PER_WAVE)
    values = np.empty((400, 1))
    values[0] = 7.0
    for k in range(399):
        values[k + 1] = 1.0 + 0.5 * values[k]
    steps, end = 16, 250
    errors = bench.fitted_errors(values, relaxation(lags), lags, steps, 50, end)
    assert errors.shape == (50, steps, 1)
    np.testing.assert_allclose(errors, 0.0, atol=1e-12)
    changed = values.copy()
    changed[end:] += 100.0                                       # nothing after `end` is used
    np.testing.assert_array_equal(
        bench.fitted_errors(changed, relaxation(lags), lags, steps, 50, end), errors)


def test_known_paths_hold_the_truth_then_the_forecast_plus_each_error(bench):
    rng = np.random.default_rng(3)
    known, forecast = rng.normal(size=(3, 2)), rng.normal(size=(5, 2))
    errors = rng.normal(size=(4, 8, 2))
    paths = bench.known_paths(known, forecast, errors)
    assert paths.shape == (4, 8, 2)
    for path, error in zip(paths, errors):
        np.testing.assert_array_equal(path[:3], known)
        np.testing.assert_allclose(path[3:], forecast + error[:5], rtol=0, atol=0)
    no_truth = bench.known_paths(known[:0], np.zeros((8, 2)), errors)
    np.testing.assert_array_equal(no_truth, errors)


def test_cross_validated_map_ignores_the_outcomes_it_scores(bench):
    rng = np.random.default_rng(5)
    p = rng.uniform(size=200)
    seen = rng.uniform(size=200) < p
    mapped = bench.cross_validated(p, seen)
    flipped = seen.copy()
    flipped[:100] = ~flipped[:100]
    again = bench.cross_validated(p, flipped)
    np.testing.assert_array_equal(again[:100], mapped[:100])     # fitted on the second half
    assert not np.array_equal(again[100:], mapped[100:])         # which used the first
    assert np.all(np.diff(mapped[:100][np.argsort(p[:100])]) >= -1e-12)      # monotone
