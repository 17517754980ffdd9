# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""Short-history calibration: the pooled factor and the subset ratio against direct loops."""
import numpy as np
from scipy.stats import norm

from ship_dmd_forecast.auto import AutoForecaster
from ship_dmd_forecast.auto_calibration import (conformal_calibration, conformal_factor,
                                                pooled_factor, subset_ratio)


def direct_pooled(scores, cumulative, level, block):
    """Direct loops: the weighted quantile of all non-constant variables' scores of a wave."""
    now, n, _ = scores.shape
    out = np.empty(now)
    for wave in range(now):
        merged, count = [], 0
        for v in range(n):
            finite = scores[wave, v][np.isfinite(scores[wave, v])]
            if not np.any(finite > 0):
                continue                                    # a constant channel
            count += 1
            previous = 0.0
            for s, c in zip(scores[wave, v], cumulative[wave, v]):
                merged.append((s, c - previous))
                previous = c
        merged.sort(key=lambda pair: pair[0])
        total = sum(w for _, w in merged)
        needed = level * (total + block * count)
        running, out[wave] = 0.0, np.inf
        for s, w in merged:
            running += w
            if running >= needed:
                out[wave] = s
                break
    return out


def test_pooled_factor_against_direct_loops():
    spw, now, n, level, block = 4, 3, 4, 0.9, 2.0
    length, count = 1000, 10
    origins = length - spw * np.arange(1, count + 1)
    rng = np.random.default_rng(51)
    # variables of different tails; the last one is constant (all residuals 0)
    residuals = rng.standard_t(3, (count, now * spw, n)) * np.array([1.0, 2.0, 0.5, 0.0])
    valid = (origins[:, None] + np.arange(now * spw) < length)[..., None]
    _, scores, cumulative = conformal_calibration(residuals, valid, origins, spw, now)
    got = pooled_factor(scores, cumulative, level, block)
    pooled = direct_pooled(scores, cumulative, level, block)
    own = conformal_factor(scores, cumulative, level, block)
    np.testing.assert_allclose(got, np.maximum(own, pooled[:, None]), rtol=1e-12)
    # the pool is at least the own factor everywhere, and above it somewhere
    assert np.all(got >= own) and np.any(got > own)
    # with all waves' scores too few for the level the factor stays infinite
    few = pooled_factor(scores, cumulative, 0.999, block)
    np.testing.assert_array_equal(np.isinf(few), np.isinf(conformal_factor(
        scores, cumulative, 0.999, block)))


def test_pooled_factor_is_the_gaussian_quantile_for_gaussian_errors(monkeypatch):
    # Gaussian errors, many origins of unit weight: the leave-one-out scores are |Z| (times
    # about 1 + 1 / 800), whose level quantile is the normal quantile of (1 + level) / 2
    import ship_dmd_forecast.auto_calibration as calibration
    monkeypatch.setattr(calibration, 'RECENCY_HALF_LIFE', np.inf)
    spw, now, n, level = 8, 1, 5, 0.9
    length, count = 20000, 400
    origins = length - spw * np.arange(1, count + 1)
    rng = np.random.default_rng(52)
    residuals = rng.standard_normal((count, now * spw, n)) * np.arange(1, n + 1)
    valid = np.ones((count, now * spw, 1), dtype=bool)
    _, scores, cumulative = conformal_calibration(residuals, valid, origins, spw, now)
    factor = pooled_factor(scores, cumulative, level, 1.0)
    # 3200 scores per variable: the sample quantile's relative error is about 2 %; the
    # pool of 16000 scores alone is within 1 %
    np.testing.assert_allclose(factor, norm.ppf((1 + level) / 2), rtol=0.05)
    pooled = direct_pooled(scores, cumulative, level, 1.0)
    np.testing.assert_allclose(pooled, norm.ppf((1 + level) / 2), rtol=0.02)


def test_interval_uses_the_pooled_factor():
    rng = np.random.default_rng(53)
    x = np.cumsum(rng.standard_normal((700, 3)), axis=0) * 0.1 + np.sin(
        np.arange(700)[:, None] * 2 * np.pi / 16 + np.arange(3))
    model = AutoForecaster(samples_per_wave=16, now=2).fit(x, 0.5)
    factor = np.repeat(pooled_factor(model._scores, model._cumulative, 0.9, model._block),
                       16, axis=0)
    band = model._climate_band(x, 0.9)
    lo, hi = model.interval(32, level=0.9)
    half = np.minimum(factor * model._scale * model._state['local'], band)
    # the band holds the forecast and its half-width is the pooled factor's, capped
    np.testing.assert_allclose((hi - lo) / 2, half, rtol=1e-9, atol=1e-12)


def test_band_factor_over_refits_and_levels_is_that_of_the_last_fit_scores():
    # the model keeps the pooled factor of a level from one fit to the next; every band
    # between is that of the fit's scores (direct loops), at any level asked in any order
    rng = np.random.default_rng(55)
    x = np.cumsum(rng.standard_normal((860, 3)), axis=0) * 0.1 + np.sin(
        np.arange(860)[:, None] * 2 * np.pi / 16 + np.arange(3))
    model = AutoForecaster(samples_per_wave=16, now=2)
    for fit_end in (700, 780):
        model.fit(x[:fit_end], 0.5)
        scores, cumulative = model._scores.copy(), model._cumulative.copy()
        for end in (fit_end, fit_end + 16, fit_end + 48):
            if end > fit_end:
                model.refit(x[:end], 0.5)
            np.testing.assert_array_equal(model._scores, scores)
            for level in (0.9, 0.8, 0.9):
                own = conformal_factor(scores, cumulative, level, model._block)
                pooled = direct_pooled(scores, cumulative, level, model._block)
                factor = np.repeat(np.maximum(own, pooled[:, None]), 16, axis=0)
                band = model._climate_band(model._state['x'], level)
                lo, hi = model.interval(32, level=level)
                half = np.minimum(factor * model._scale * model._state['local'], band)
                np.testing.assert_allclose((hi - lo) / 2, half, rtol=1e-9, atol=1e-12)


def test_subset_ratio_against_direct_loops_and_a_closed_form(monkeypatch):
    spw, now, n = 4, 3, 2
    length, count = 1000, 9
    origins = length - spw * np.arange(1, count + 1)
    valid = (origins[:, None] + np.arange(now * spw) < length)[..., None]
    rng = np.random.default_rng(54)
    residuals = valid * rng.standard_normal((count, now * spw, n))
    got = subset_ratio(residuals, valid, origins, spw)
    # direct loops: recency weights halving every 8 waves from the newest origin at a lead
    expected = np.empty((now * spw, n))
    for v in range(n):
        square = [np.mean(residuals[j, :spw, v] ** 2) for j in range(count)]
        first = [np.mean([0.5 ** ((origins[valid[:, h, 0]].max() - origins[j]) / spw / 8.0)
                          for h in range(spw)]) for j in range(count)]
        full = np.dot(first, square) / np.sum(first)
        for h in range(now * spw):
            rows = np.flatnonzero(valid[:, h, 0])
            w = 0.5 ** ((origins[rows].max() - origins[rows]) / spw / 8.0)
            expected[h, v] = np.sqrt(full / (np.dot(w, np.take(square, rows)) / w.sum()))
    np.testing.assert_allclose(got, expected, rtol=1e-12)
    np.testing.assert_allclose(got[:spw], 1.0, rtol=1e-12)       # all origins in wave 1
    # closed form, unit weights: errors of amplitude 2 at the newest 2 origins and 1 at the 7
    # older ones; the last lead is scored at the older ones only, so its scale is 1 and the
    # ratio is the root mean square over all origins
    import ship_dmd_forecast.auto_calibration as calibration
    amplitude = np.where(np.arange(count) < 2, 2.0, 1.0)
    flat = valid * amplitude[:, None, None] * np.ones((count, now * spw, n))
    monkeypatch.setattr(calibration, 'RECENCY_HALF_LIFE', np.inf)
    ratio = subset_ratio(flat, valid, origins, spw)
    rows = valid[:, -1, 0]
    assert not rows[:2].any() and rows[2:].all()
    np.testing.assert_allclose(ratio[-1], np.sqrt((2 * 4.0 + 7 * 1.0) / 9), rtol=1e-12)
