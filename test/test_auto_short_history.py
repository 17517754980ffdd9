# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""AutoForecaster for a controller: joint scenario paths, continuity, climatological bands."""
import numpy as np
import pytest

from ship_dmd_forecast.auto import AutoForecaster

DT = 0.5
SPW = 16


def coupled(length, seed):
    """Two coupled Gaussian channels: an AR(2) wave and a lagged, noisy copy of it."""
    rng = np.random.default_rng(seed)
    u = np.zeros(length + 300)
    noise = rng.standard_normal(u.size)
    for k in range(2, u.size):
        u[k] = 1.8 * u[k - 1] - 0.9 * u[k - 2] + noise[k]
    other = 0.8 * np.roll(u, 3) + 0.5 * rng.standard_normal(u.size)
    return np.stack([u, other], axis=1)[300:]


@pytest.fixture(scope='module')
def fitted():
    return AutoForecaster(samples_per_wave=SPW, now=2).fit(coupled(1400, seed=51), DT)


def test_sample_paths_shape_seed_and_arguments(fitted):
    steps = 2 * SPW
    paths = fitted.sample_paths(steps, 50, seed=3)
    assert paths.shape == (50, steps, 2)
    assert np.all(np.isfinite(paths))
    np.testing.assert_array_equal(paths, fitted.sample_paths(steps, 50, seed=3))
    np.testing.assert_array_equal(paths, fitted.sample_paths(steps, 50,
                                                             np.random.default_rng(3)))
    assert not np.allclose(paths, fitted.sample_paths(steps, 50, seed=4))
    assert fitted.sample_paths(5, 1).shape == (1, 5, 2)
    for steps, n, seed in [(0, 5, None), (steps + 1, 5, None), (5, 0, None), (5, 2.5, None),
                           (5, 5, -1), (5, 5, 'x'), (5, 5, 1.5)]:
        with pytest.raises(ValueError):
            fitted.sample_paths(steps, n, seed=seed)
    with pytest.raises(ValueError, match='fit'):
        AutoForecaster(samples_per_wave=SPW, now=2).sample_paths(4, 4)


def test_sample_path_quantiles_match_the_interval(fitted):
    steps = 2 * SPW
    paths = fitted.sample_paths(steps, 4000, seed=7)
    lo, hi = fitted.interval(steps, level=0.9)
    width = hi - lo
    q05, q95 = np.quantile(paths, [0.05, 0.95], axis=0)
    assert np.all(np.abs(q05 - lo) <= 0.15 * width)
    assert np.all(np.abs(q95 - hi) <= 0.15 * width)
    # centred on the point forecast
    np.testing.assert_allclose(np.median(paths, axis=0), fitted.forecast(steps),
                               atol=0.1 * width.max())


def test_sample_path_correlations_are_those_of_the_backtest_errors(fitted):
    steps = 2 * SPW
    # independent computation: recency-weighted second moments of the complete error paths
    errors = fitted.error_paths[:, :steps]
    complete = ~np.isnan(errors).any(axis=(1, 2))
    assert complete.sum() >= 3
    origins = fitted.error_origins[complete]
    weight = 0.5 ** ((origins.max() - origins) / SPW / 8.0)
    flat = errors[complete].reshape(complete.sum(), -1)
    moment = np.einsum('j,ja,jb->ab', weight, flat, flat) / weight.sum()
    expected = moment / np.sqrt(np.outer(np.diag(moment), np.diag(moment)))
    paths = fitted.sample_paths(steps, 6000, seed=11)
    deviation = (paths - fitted.forecast(steps)).reshape(len(paths), -1)
    second = deviation.T @ deviation / len(paths)
    observed = second / np.sqrt(np.outer(np.diag(second), np.diag(second)))
    # across leads of one variable and across the two variables at equal leads
    pairs = [(0, 2 * 10), (2 * 3, 2 * 20), (2 * 5, 2 * 5 + 1), (2 * 25, 2 * 25 + 1),
             (2 * 2, 2 * 30 + 1)]
    for a, b in pairs:
        assert abs(observed[a, b] - expected[a, b]) <= 0.06, (a, b)
    assert np.max(np.abs(observed - expected)) <= 0.1
    # the correlation across leads is far from independence: the paths are joint
    assert expected[2 * 10, 2 * 11] > 0.5
