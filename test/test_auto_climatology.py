# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""The climatological band, forecast and scenario paths against direct computations."""
import numpy as np
import pytest

from ship_dmd_forecast.auto_climatology import (
    climatological_forecast, climatological_half_width, effective_size, linear_quantile)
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


def looped_effective_size(column, lags):
    """Bayley and Hammersley's effective size of one column by direct sums of products."""
    count = len(column)
    centred = column - column.mean()
    zero = np.dot(centred, centred)
    total = 0.0
    for k in range(1, min(lags, count - 1) + 1):
        r = np.dot(centred[:-k], centred[k:]) / zero if zero > 0 else 0.0
        total += (1 - k / count) * r ** 2
    return count / (1 + 2 * total)


def looped_half_width(x, steps, drifting, level, window, stride):
    """Return the band lead by lead and column by column, np.quantile of explicit lists."""
    x = x[-window:]
    length, n = x.shape
    half = np.empty((steps, n))
    last_start = max(1, length - steps) - 1
    starts = list(range(last_start, -1, -stride))
    for column in range(n):
        size = looped_effective_size(x[:, column], steps)
        for h in range(1, steps + 1):
            if not drifting[column]:
                deviations = [abs(v - x[:, column].mean()) for v in x[:, column]]
                half[h - 1, column] = np.quantile(deviations, min(1, level * (1 + 1 / size)))
                continue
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
        # the same values, the same quantile rule: equal up to the summation order of the
        # mean and of the autocorrelation (FFT against direct sums)
        np.testing.assert_allclose(got, expected, rtol=1e-12, atol=0)
        assert np.array_equal(got[:, drifting], expected[:, drifting])


def test_effective_size_closed_forms():
    # (-1)^t of even length: mean 0 and r_k = (-1)^k (T - k) / T exactly
    count, lags = 64, 10
    alternating = (-1.0) ** np.arange(count)
    k = np.arange(1, lags + 1)
    expected = count / (1 + 2 * np.sum((1 - k / count) ** 3))
    x = np.column_stack([alternating, 3.0 * alternating + 2.0, np.full(count, 4.0)])
    got = effective_size(x, lags)
    np.testing.assert_allclose(got[:2], expected, rtol=1e-12)
    assert got[2] == count                                 # a constant column
    # long Gaussian series: white noise T, AR(1) T (1 - phi^2) / (1 + phi^2)
    rng = np.random.default_rng(3)
    count, phi = 200_000, 0.8
    noise = rng.standard_normal((count, 2))
    ar = np.empty(count)
    ar[0] = noise[0, 1] / np.sqrt(1 - phi ** 2)
    for t in range(1, count):
        ar[t] = phi * ar[t - 1] + noise[t, 1]
    got = effective_size(np.column_stack([noise[:, 0], ar]), 100)
    # the truncated sum of r_k^2 carries a bias of about lags / T
    np.testing.assert_allclose(got, [count, count * (1 - phi ** 2) / (1 + phi ** 2)],
                               rtol=0.03)


def ar1(rng, replicas, count, phi):
    """Return ``replicas`` stationary Gaussian AR(1) series of unit variance, (R, count)."""
    noise = rng.standard_normal((replicas, count)) * np.sqrt(1 - phi ** 2)
    x = np.empty_like(noise)
    x[:, 0] = noise[:, 0] / np.sqrt(1 - phi ** 2)
    for t in range(1, count):
        x[:, t] = phi * x[:, t - 1] + noise[:, t]
    return x


@pytest.mark.parametrize('count, phi', [(432, 0.9), (816, 0.97)])
def test_raised_rank_covers_a_new_observation_of_an_ar1_process(count, phi):
    # the histories of 12 and 24 waves (432, 816 samples); a new observation 200 samples
    # on, independent of the history to phi^200; the plain in-sample quantile under-covers
    rng = np.random.default_rng(count)
    replicas, level, steps = 2000, 0.9, 128
    series = ar1(rng, replicas, count + 200, phi)
    history, new = series[:, :count, None], series[:, -1]
    plain = np.empty(replicas)
    raised = np.empty(replicas)
    for r in range(replicas):
        mean = history[r, :, 0].mean()
        plain[r] = abs(new[r] - mean) <= np.quantile(np.abs(history[r, :, 0] - mean), level)
        half = climatological_half_width(history[r], steps, np.array([False]), level, count)
        raised[r] = abs(new[r] - mean) <= half[0, 0]
    # binomial standard error of a coverage of 0.9 over 2000 replicas: 0.0067
    assert plain.mean() < 0.885
    assert abs(raised.mean() - level) < 0.02
    assert raised.mean() > plain.mean() + 0.01


def test_raised_rank_tends_to_the_plain_quantile():
    rng = np.random.default_rng(8)
    x = rng.standard_normal((20_000, 1))
    plain = np.quantile(np.abs(x - x.mean()), 0.9)
    half = climatological_half_width(x, 128, np.array([False]), 0.9, 20_000)
    assert plain < half[0, 0] < plain * 1.005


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
