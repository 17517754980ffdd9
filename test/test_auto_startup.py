# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""auto's start-up forecast: the paper's ADMD with the climatological band, from its window."""
import numpy as np
import pytest
from scipy.special import ndtri
from ship_dmd_forecast.admd import ADMD
from ship_dmd_forecast.augmentation import history_length
from ship_dmd_forecast.auto import AutoForecaster
from ship_dmd_forecast.auto_paper import PaperSetup
from ship_dmd_forecast.auto_startup import (anchored_half_width, persistent_variables,
                                            StartupForecaster)

DT = 0.25
SPW = 32


def ship_like(length, seed, period_s=8.0):
    """Heave (a narrow-band wave), roll (its lagged response, noisy) and a position x [m]."""
    rng = np.random.default_rng(seed)
    t = np.arange(length) * DT
    w = 2 * np.pi / period_s
    heave = np.cos(w * t) + 0.4 * np.sin(1.3 * w * t + 0.5) + 0.05 * rng.standard_normal(length)
    roll = 0.1 * np.roll(heave, 4) + 0.01 * rng.standard_normal(length)
    x = 5.0 * t + 0.3 * np.sin(w * t)                       # 5 m/s forward, surging
    return np.stack([heave, roll, x], axis=1)


def test_its_window_is_the_papers_and_shorter_than_autos():
    """It needs the ADMD's window only; bad input is a clear error."""
    setup = PaperSetup(niw=8, nde=2, nts=2)
    startup = StartupForecaster(samples_per_wave=SPW, now=4, paper=setup)
    assert startup.minimum_samples == 8 * SPW + history_length(2, 2)
    assert startup.minimum_samples < AutoForecaster(samples_per_wave=SPW, now=4).minimum_samples
    x = ship_like(startup.minimum_samples, seed=1)
    startup.fit(x, DT)
    with pytest.raises(ValueError, match='needs at least'):
        startup.fit(x[1:], DT)
    for bad in (np.full_like(x, np.nan), x[:, 0]):
        with pytest.raises(ValueError):
            startup.fit(bad, DT)
    with pytest.raises(ValueError, match='fit'):
        StartupForecaster(samples_per_wave=SPW).forecast(4)
    with pytest.raises(ValueError):
        startup.forecast(4 * SPW + 1)
    with pytest.raises(ValueError):
        startup.interval(4, level=1.0)


def test_forecast_is_the_papers_admd():
    """Every variable, the position too: the ADMD on the last niw waves (fitted here)."""
    setup = PaperSetup(niw=8, nde=2, nts=2)
    startup = StartupForecaster(samples_per_wave=SPW, now=2, paper=setup)
    x = ship_like(startup.minimum_samples, seed=2)      # no backtest yet: the ADMD alone
    startup.fit(x, DT)
    np.testing.assert_array_equal(startup.weight, 1.0)
    np.testing.assert_array_equal(startup.drifting, [False, False, True])
    admd = ADMD(nde=2, nts=2, stabilize=True).fit(x[-startup.minimum_samples:], DT)
    expected = admd.forecast(2 * SPW)
    forecast = startup.forecast(2 * SPW)
    # the step bound does not bind on this smooth record
    np.testing.assert_allclose(forecast, expected, rtol=0, atol=1e-12)
    assert 'start-up' in startup.choice[0]
    assert startup.modes().as_array().shape[1] == 3


def test_persistent_variables_tell_a_position_from_a_wave():
    """A position is forecast by its last value, a wave and its response by the ADMD."""
    x = ship_like(20 * SPW, seed=3)
    np.testing.assert_array_equal(persistent_variables(x, 4 * SPW, SPW), [False, False, True])
    # a random walk persists, white noise does not
    rng = np.random.default_rng(4)
    walk = np.cumsum(rng.standard_normal((600, 1)), axis=0)
    noise = rng.standard_normal((600, 1))
    assert persistent_variables(np.hstack([walk, noise]), 64, SPW).tolist() == [True, False]


def test_every_step_is_bounded_by_the_history():
    """No forecast step exceeds 3x the largest step of the last 8 waves, on rough records."""
    rng = np.random.default_rng(5)
    for seed in range(5):
        x = ship_like(9 * SPW, seed=seed) + 0.3 * rng.standard_normal((9 * SPW, 3))
        x[-SPW:] *= 0.1                     # a calm last wave: the ADMD overshoots it
        startup = StartupForecaster(samples_per_wave=SPW, now=4).fit(x, DT)
        forecast = startup.forecast(4 * SPW)
        steps = np.abs(np.diff(np.vstack([x[-1:], forecast]), axis=0))
        largest = np.abs(np.diff(x[-8 * SPW - 1:], axis=0)).max(axis=0)
        assert np.all(steps <= 3.0 * largest * (1 + 1e-12))


def test_the_band_is_climatologys_and_covers_a_gaussian_sea():
    """On white Gaussian noise the band tends to +-1.645 sd about the mean and covers 0.9."""
    rng = np.random.default_rng(6)
    sd, covered, width = 2.0, [], []
    for _ in range(60):
        x = sd * rng.standard_normal((12 * SPW, 2))
        future = sd * rng.standard_normal((SPW, 2))
        startup = StartupForecaster(samples_per_wave=SPW, now=1).fit(x, DT)
        lo, hi = startup.interval(SPW)
        assert np.all(lo <= startup.forecast(SPW)) and np.all(startup.forecast(SPW) <= hi)
        assert startup.climatological(SPW).all()
        covered.append(np.mean((lo <= future) & (future <= hi)))
        width.append(np.median(hi - lo))
    assert 0.87 <= np.mean(covered) <= 0.95
    assert np.median(width) == pytest.approx(2 * ndtri(0.95) * sd, rel=0.1)


def test_sample_paths_match_the_band():
    """Scenario paths: pointwise 5-95 % quantiles within 15 % of the band's width."""
    startup = StartupForecaster(samples_per_wave=SPW, now=2).fit(ship_like(12 * SPW, seed=7), DT)
    steps = 2 * SPW
    paths = startup.sample_paths(steps, 4000, seed=8)
    assert paths.shape == (4000, steps, 3) and np.all(np.isfinite(paths))
    np.testing.assert_array_equal(paths, startup.sample_paths(steps, 4000, seed=8))
    lo, hi = startup.interval(steps, level=0.9)
    q05, q95 = np.quantile(paths, [0.05, 0.95], axis=0)
    width = hi - lo
    assert np.all(np.abs(q05 - lo) <= 0.15 * width) and np.all(np.abs(q95 - hi) <= 0.15 * width)
    # 9 waves hold no climatological error path of 8 waves after 2 of history: a clear error
    short = StartupForecaster(samples_per_wave=SPW, now=8).fit(ship_like(9 * SPW, seed=9), DT)
    with pytest.raises(ValueError, match='error path'):
        short.sample_paths(8 * SPW, 10)


def test_anchored_band_is_the_ar1_forecast_error_quantile():
    """AR(1), phi 0.9: the h-step error of phi^h x has sd s sqrt(1 - phi^2h), s its sd."""
    rng = np.random.default_rng(10)
    phi, count = 0.9, 40000
    noise = rng.standard_normal(count)
    x = np.zeros(count)
    for k in range(1, count):
        x[k] = phi * x[k - 1] + noise[k]
    sd = 1.0 / np.sqrt(1.0 - phi ** 2)
    leads = np.arange(1, 41)
    expected = ndtri(0.95) * sd * np.sqrt(1.0 - phi ** (2 * leads))
    half = anchored_half_width(x[:, None], 40, 0.9)[:, 0]
    np.testing.assert_allclose(half, expected, rtol=0.05)
    # leads past half the history: no bound
    assert np.isinf(anchored_half_width(x[:30, None], 40, 0.9)[15:]).all()


def test_backtests_weigh_the_admd_against_climatology():
    """Past its window the ADMD is scored: trusted on a clean wave, not on white noise."""
    startup = StartupForecaster(samples_per_wave=SPW, now=2)
    wave = ship_like(startup.minimum_samples + 2 * SPW, seed=11)
    startup.fit(wave, DT)
    assert np.all(startup.weight[:, :2] > 0.9)          # heave, roll: the ADMD is near exact
    noise = np.random.default_rng(12).standard_normal(wave.shape)
    startup.fit(noise, DT)
    assert np.median(startup.weight) < 0.5
    # the forecast is the blend of the two; past the longest lead scored, that lead's weight
    admd = ADMD(nde=2, nts=2, stabilize=True).fit(noise[-startup.minimum_samples:], DT)
    # the climatological forecast mu + r(h) (x_T - mu), computed here
    centred = noise - noise.mean(axis=0)
    r = np.array([np.sum(centred[h:] * centred[:-h], axis=0) for h in range(1, 2 * SPW + 1)])
    climate = noise.mean(axis=0) + r / np.sum(centred ** 2, axis=0) * centred[-1]
    expected = startup.weight * admd.forecast(2 * SPW) + (1 - startup.weight) * climate
    np.testing.assert_allclose(startup.forecast(2 * SPW), expected, rtol=0, atol=1e-9)
    short = StartupForecaster(samples_per_wave=SPW, now=4)
    short.fit(ship_like(short.minimum_samples + SPW, seed=13), DT)    # one wave of backtests
    np.testing.assert_array_equal(short.weight[SPW:], np.broadcast_to(
        short.weight[SPW - 1], short.weight[SPW:].shape))
