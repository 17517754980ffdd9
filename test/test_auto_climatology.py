# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""The climatological band, forecast and scenario paths against direct computations."""
import numpy as np
import pytest

from ship_dmd_forecast.auto_climatology import (
    climatological_forecast, climatological_half_width, linear_quantile)
from ship_dmd_forecast.auto_paths import mixture_quantile, scenario_paths


@pytest.mark.parametrize('count', [1, 2, 3, 10, 469, 2048])
@pytest.mark.parametrize('level', [0.0, 0.05, 0.5, 0.9, 0.95, 0.999, 1.0])
def test_linear_quantile_is_np_quantile_bit_for_bit(count, level):
    rng = np.random.default_rng(count)
    values = rng.standard_normal((3, 4, count)) * 10.0 ** rng.integers(-3, 4, (3, 4, 1))
    values[0, 0] = np.round(values[0, 0])                  # ties
    values[1, 1] = 2.5                                     # a constant lane
    expected = np.quantile(values, level, axis=-1)
    got = linear_quantile(values, level)
    assert got.shape == expected.shape
    assert got.tobytes() == expected.tobytes()
    # a non-contiguous input is not modified and gives the same result
    strided = np.swapaxes(np.ascontiguousarray(np.swapaxes(values, 1, 2)), 1, 2)
    before = strided.copy()
    assert linear_quantile(strided, level).tobytes() == expected.tobytes()
    assert np.array_equal(strided, before)


def looped_half_width(x, steps, drifting, level, window, stride):
    """Return the band lead by lead and column by column, np.quantile of explicit lists."""
    x = x[-window:]
    length, n = x.shape
    half = np.empty((steps, n))
    last_start = max(1, length - steps) - 1
    starts = list(range(last_start, -1, -stride))
    for column in range(n):
        for h in range(1, steps + 1):
            if not drifting[column]:
                deviations = [abs(v - x[:, column].mean()) for v in x[:, column]]
            else:
                lead = min(h, length - 1)
                deviations = [abs(x[t + lead, column] - x[t, column]) for t in starts]
            half[h - 1, column] = np.quantile(deviations, level)
    return half


@pytest.mark.parametrize('length, steps, stride', [
    (300, 32, 4), (61, 16, 3), (40, 64, 4), (17, 16, 1), (2, 8, 2), (129, 128, 5)])
def test_half_width_is_the_per_lead_quantile_of_the_changes(length, steps, stride):
    rng = np.random.default_rng(length + steps)
    walk = np.cumsum(rng.standard_normal((length + 50, 2)), axis=0)
    x = np.column_stack([walk[:, 0], rng.standard_normal(length + 50), walk[:, 1]])
    drifting = np.array([True, False, True])
    window = length
    for level in (0.5, 0.9):
        got = climatological_half_width(x, steps, drifting, level, window, stride)
        expected = looped_half_width(x, steps, drifting, level, window, stride)
        # the same values, the same quantile rule: equal up to the mean's summation order
        np.testing.assert_allclose(got, expected, rtol=1e-12, atol=0)
        assert np.array_equal(got[:, drifting], expected[:, drifting])


def test_climatological_forecast_is_the_autocorrelation_forecast():
    rng = np.random.default_rng(5)
    x = np.column_stack([np.cumsum(rng.standard_normal(400)), rng.standard_normal(400),
                         np.sin(0.3 * np.arange(400)) + 0.1 * rng.standard_normal(400)])
    drifting = np.array([True, False, False])
    origins = np.array([50, 233, 400])
    steps, window = 24, 180
    got = climatological_forecast(x, origins, steps, drifting, window)
    for j, origin in enumerate(origins):
        assert np.array_equal(got[j, :, 0], np.full(steps, x[origin - 1, 0]))   # the walk
        for column in (1, 2):
            segment = x[max(0, origin - window):origin, column]
            mean = segment.mean()
            centred = segment - mean
            # biased sample autocorrelation by direct sums of products
            r = np.array([np.dot(centred[:-h], centred[h:]) for h in range(1, steps + 1)])
            r = np.clip(r / np.dot(centred, centred), -1.0, 1.0)
            np.testing.assert_allclose(got[j, :, column],
                                       mean + r * (x[origin - 1, column] - mean),
                                       rtol=1e-12, atol=1e-12 * np.abs(segment).max())
    walk = climatological_forecast(x, origins, steps, np.ones(3, dtype=bool), window)
    assert np.array_equal(walk, np.repeat(x[origins - 1][:, None], steps, axis=1))


def test_scenario_paths_are_the_weighted_sum_of_normalised_error_paths():
    rng = np.random.default_rng(9)
    errors = rng.standard_normal((7, 5, 3)) * np.array([1.0, 0.01, 100.0])
    errors[:, 0, 1] = 0.0                                  # a lead without error: rms 0
    weights = 0.5 ** np.arange(7)
    forecast = rng.standard_normal((5, 3))
    half = rng.uniform(0.1, 2.0, (5, 3))
    got = scenario_paths(forecast, half, errors, weights, 4, np.random.default_rng(2), 3)
    share = weights / weights.sum()
    source = np.random.default_rng(2)
    multipliers = source.standard_normal((4, 7)) * np.sqrt(share)
    drawn = source.choice(7, 4, p=share)                   # one origin's scale per scenario
    z = np.empty_like(errors)
    for h in range(5):
        for v in range(3):
            rms = np.sqrt(sum(share[j] * errors[j, h, v] ** 2 for j in range(7)))
            z[:, h, v] = errors[:, h, v] / (rms if rms > 0 else 1.0)
    own = np.array([[np.sqrt(np.mean([z[j, h, v] ** 2 for h in range(3)])) for v in range(3)]
                    for j in range(7)])
    scale = own / np.sqrt(sum(share[j] * own[j] ** 2 for j in range(7)))
    quantile = mixture_quantile(scale, share, 0.9)
    expected = np.empty((4, 5, 3))
    for k in range(4):
        for h in range(5):
            for v in range(3):
                expected[k, h, v] = forecast[h, v] + half[h, v] / quantile[v] * \
                    scale[drawn[k], v] * sum(multipliers[k, j] * z[j, h, v] for j in range(7))
    # the sum over the error paths is a matrix product: equal up to its summation order
    np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-12 * np.abs(expected).max())
