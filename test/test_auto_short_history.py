# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""AutoForecaster for a controller: joint scenario paths, continuity, climatological bands."""
import math

import numpy as np
import pytest

from ship_dmd_forecast.admd import ADMD
from ship_dmd_forecast.augmentation import history_length
from ship_dmd_forecast.auto import AutoForecaster
from ship_dmd_forecast.auto_climatology import CLIMATE_STARTS_PER_WAVE
from ship_dmd_forecast.auto_paper import paper_evidence, paper_weight, PaperSetup
from ship_dmd_forecast.auto_paths import error_library, mixture_quantile, scenario_paths
from test_auto_climatology import looped_effective_size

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
    # centred on the band (on the point forecast where the band is not climatological)
    np.testing.assert_allclose(np.median(paths, axis=0), (lo + hi) / 2, atol=0.05 * width.max())
    free = ~fitted.climatological(steps)
    assert free.any()
    np.testing.assert_allclose(((lo + hi) / 2)[free], fitted.forecast(steps)[free], atol=1e-12)


def test_sample_path_correlations_are_those_of_the_backtest_errors(fitted):
    steps = 2 * SPW
    # independent computation: recency-weighted second moments of the complete error paths,
    # each divided by its origin's local amplitude ratio (standard deviation of the 2 waves
    # before it over their root mean square) to the exponent of the band
    x = coupled(1400, seed=51)
    amplitude = np.array([x[o - 2 * SPW:o].std(axis=0) for o in fitted.error_origins])
    ratio = amplitude / np.sqrt(np.mean(amplitude ** 2, axis=0))
    errors = fitted.error_paths[:, :steps] / ratio[:, None] ** np.repeat(
        fitted.local_exponent, SPW, axis=0)[:steps]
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


def test_mixture_quantile_against_closed_form_and_monte_carlo():
    # one scale: the normal quantile, 1.6448536 s (closed form); columns are separate mixtures
    np.testing.assert_allclose(mixture_quantile(np.array([[2.0, 0.5]]), np.array([1.0]), 0.9),
                               [2 * 1.6448536269514722, 0.5 * 1.6448536269514722], rtol=1e-12)
    scales, weights = np.array([0.3, 1.0, 2.5]), np.array([0.5, 0.3, 0.2])
    q = mixture_quantile(scales[:, None], weights, 0.9)[0]
    # the defining equation, with math.erf: P(|X| <= q) = sum_j w_j erf(q / (s_j sqrt 2))
    assert sum(w * math.erf(q / (s * math.sqrt(2))) for s, w in zip(scales, weights)) == \
        pytest.approx(0.9, abs=1e-12)
    # a large Monte Carlo of the mixture
    rng = np.random.default_rng(5)
    x = scales[rng.choice(3, 2_000_000, p=weights)] * rng.standard_normal(2_000_000)
    assert q == pytest.approx(np.quantile(np.abs(x), 0.9), rel=0.01)
    # a point mass at 0 of 0.2: the remaining 0.8 must hold 0.7; of 0.9: no quantile
    q = mixture_quantile(np.array([[0.0, 0.0], [1.0, 1.0]]), np.array([0.2, 0.8]), 0.9)
    assert 0.8 * math.erf(q[0] / math.sqrt(2)) == pytest.approx(0.7, abs=1e-12)
    assert np.isnan(mixture_quantile(np.array([[0.0], [1.0]]), np.array([0.9, 0.1]), 0.9))


def test_scenario_paths_are_a_scale_mixture_of_calm_and_rough_windows():
    # error paths of one period (16 leads) at two amplitudes, 8 calm (0.3) and 4 rough (1.7)
    # origins, in sine/cosine pairs: their mean square is the same at every lead, each
    # origin's own first-wave scale is its amplitude over the root mean square amplitude
    leads = np.arange(48)
    phase = np.tile([0.0, np.pi / 2], 6) + np.repeat(np.arange(6), 2)
    amplitude = np.where(np.arange(12) < 8, 0.3, 1.7)
    errors = (amplitude[:, None] * np.sin(2 * np.pi * leads / 16 + phase[:, None]))[..., None]
    errors = np.concatenate([errors, np.zeros_like(errors)], axis=2)     # a variable exact
    forecast = np.zeros((48, 2)) + [1.0, -2.0]
    half = np.full((48, 2), 0.5)
    paths = scenario_paths(forecast, half, errors, np.ones(12), 40000,
                           np.random.default_rng(3), 16)
    assert paths.shape == (40000, 48, 2) and np.all(np.isfinite(paths))
    np.testing.assert_array_equal(paths[..., 1], -2.0)
    q05, q95 = np.quantile(paths[..., 0], [0.05, 0.95], axis=0)
    np.testing.assert_allclose(q95 - 1.0, 0.5, atol=0.03)
    np.testing.assert_allclose(q05 - 1.0, -0.5, atol=0.03)
    # closed form: a scenario is c s_J G, G a sinusoid of the period with standard normal
    # value at every lead, so its mean square over one period is (c s_J)^2 E, E ~ Exp(1), and
    # P(mean square < t) = sum_j (1 - exp(-t / (c s_j)^2)) / 12 with c = 0.5 / q
    scale = amplitude / np.sqrt(np.mean(amplitude ** 2))
    c = 0.5 / mixture_quantile(scale[:, None], np.full(12, 1 / 12), 0.9)[0]
    square = np.mean((paths[:, :16, 0] - 1.0) ** 2, axis=1)
    for t in [0.005, 0.02, 0.05, 0.2, 0.5]:
        expected = np.mean(1 - np.exp(-t / (c * scale) ** 2))
        assert np.mean(square < t) == pytest.approx(expected, abs=0.01), t


def with_drift(length, seed):
    """Return the coupled channels and a drifting one (a random walk with a drift)."""
    rng = np.random.default_rng(seed + 1)
    position = np.cumsum(0.05 + 0.2 * rng.standard_normal(length))
    return np.column_stack([coupled(length, seed), position])


def largest_recent_step(history):
    """Return the largest step of the last 8 waves, by a loop."""
    first = len(history) - 8 * SPW - 1
    steps = [np.abs(history[t + 1] - history[t]) for t in range(first, len(history) - 1)]
    return np.max(steps, axis=0)


def climatological_band(history, drifting, steps, level=0.9):
    """
    Return the climatological half-width of the last 64 waves, lead by lead.

    The level quantile of the h-step changes if drifting, else the quantile of |x - mean|
    at level (1 + 1 / m), m the effective size (autocorrelation to ``steps`` lags).
    """
    recent = history[-64 * SPW:]
    stride = SPW // CLIMATE_STARTS_PER_WAVE       # starts counted back from the newest
    band = np.empty((steps, history.shape[1]))
    for v in range(history.shape[1]):
        raised = min(1.0, level * (1 + 1 / looped_effective_size(recent[:, v], steps)))
        for h in range(1, steps + 1):
            if drifting[v]:
                starts = len(recent) - steps
                values = [abs(recent[t + h, v] - recent[t, v])
                          for t in range(starts - 1, -1, -stride)]
                band[h - 1, v] = np.quantile(values, level)
            else:
                band[h - 1, v] = np.quantile(np.abs(recent[:, v] - recent[:, v].mean()),
                                             raised)
    return band


@pytest.mark.parametrize('extra_waves', [0, 1, 3, 6, 14, 30, 70])
def test_steps_are_bounded_and_bands_are_finite_and_climatological_at_most(extra_waves):
    model = AutoForecaster(samples_per_wave=SPW, now=4)
    x = with_drift(4000, seed=60 + extra_waves)
    length = model.minimum_samples + extra_waves * SPW
    steps = model.steps
    drifting = []
    for end in (length, length + 700, length + 1900):
        history = x[end - length:end]
        model.fit(history, DT)
        for refit in (False, True):
            if refit:
                history = x[end - length + 5:end + 5]
                model.refit(history, DT)
            forecast = model.forecast(steps)
            path = np.concatenate([history[-1:], forecast])
            worst = np.abs(np.diff(path, axis=0)).max(axis=0)
            assert np.all(worst <= 3.0 * largest_recent_step(history) * (1 + 1e-9))
            lo, hi = model.interval(steps)
            assert np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))
            assert np.all(lo <= forecast + 1e-12) and np.all(forecast <= hi + 1e-12)
            band = climatological_band(history, model.naive_last, steps)
            assert np.all((hi - lo) / 2 <= band * (1 + 1e-9))
            drifting.append(model.naive_last.tolist())
    # the random walk is judged drifting at least once (both rules of the band are checked)
    assert [False, False, True] in drifting


def test_without_calibrated_band_the_forecast_is_the_climatological_one():
    # at the minimum history the last horizon wave has no backtest: the forecast there is
    # the history's mean plus its autocorrelation times the last deviation (the naive row:
    # without the paper's ADMD, which is the whole forecast at this history)
    model = AutoForecaster(samples_per_wave=SPW, now=4, paper=None)
    x = coupled(model.minimum_samples, seed=71)
    model.fit(x, DT)
    assert model.climatological(model.steps)[-SPW:].all()
    recent = x
    forecast = model.forecast(model.steps)
    for v in range(2):
        centred = recent[:, v] - recent[:, v].mean()
        full = np.correlate(centred, centred, mode='full')[len(centred) - 1:]
        lead = np.arange(3 * SPW + 4, 4 * SPW)       # past the smooth hand-over
        expected = recent[:, v].mean() + full[lead + 1] / full[0] * centred[-1]
        np.testing.assert_allclose(forecast[lead, v], expected, rtol=1e-9, atol=1e-9)
        # and the band there is the climatological one, centred on that forecast
        lo, hi = model.interval(model.steps)
        raised = 0.9 * (1 + 1 / looped_effective_size(recent[:, v], model.steps))
        half = np.quantile(np.abs(centred), raised)
        np.testing.assert_allclose(hi[lead, v] - lo[lead, v], 2 * half, rtol=1e-9)
        np.testing.assert_allclose((hi[lead, v] + lo[lead, v]) / 2, expected, rtol=1e-9,
                                   atol=1e-9)


def test_short_history_coverage_over_independent_replications():
    model = AutoForecaster(samples_per_wave=SPW, now=2)
    length = 12 * SPW + model.history
    inside = []
    for seed in range(60):
        x = coupled(length + model.steps, seed=100 + seed)
        model.fit(x[:length], DT)
        lo, hi = model.interval(model.steps)
        future = x[length:]
        inside.append(np.mean((future >= lo) & (future <= hi)))
    assert 0.84 <= np.mean(inside) <= 0.96


def test_sample_paths_over_refits_are_those_of_the_error_library_afresh():
    """Paths kept over refits and re-issues equal paths built from the error library anew."""
    x = coupled(1400, seed=52)
    model = AutoForecaster(samples_per_wave=SPW, now=6)
    steps, regimes = 6 * SPW, set()
    for length in (model.minimum_samples, model.minimum_samples + SPW, 900):
        model.fit(x[:length], DT)
        for end, how in ((length, None), (length + SPW, 'refit'), (length + SPW + 3, 'reissue'),
                         (length + 2 * SPW, 'refit')):
            if how is not None:
                getattr(model, how)(x[:end], DT)
            errors, weights = error_library(model._state['x'], steps, model.error_paths,
                                            model._path_scale, model.error_origins, SPW,
                                            model.naive_last, model._climate_window)
            complete = ~np.any(np.isnan(model.error_paths[:, :steps]), axis=(1, 2))
            regimes.add(bool(np.count_nonzero(complete) >= 3))
            centre, half = model._band(steps, 0.9)
            for seed in (5, 6):
                expected = scenario_paths(centre, half, errors, weights, 30,
                                          np.random.default_rng(seed), SPW)
                np.testing.assert_array_equal(model.sample_paths(steps, 30, seed=seed), expected)
    assert regimes == {True, False}     # the backtest library and the climatological one


def test_at_the_minimum_history_the_stationary_forecast_blends_in_the_papers_admd():
    # docs/decisions/auto.md#short-history-paper: at 8 waves the forecast of a stationary
    # variable is auto's blended with the paper's ADMD on the last niw waves (fitted here by
    # ADMD itself) by the backtests' evidence (the history's weight is 1); a drifting
    # variable (a random walk) keeps auto's own forecast
    rng = np.random.default_rng(83)
    setup = PaperSetup(niw=8, nde=2, nts=2)
    model = AutoForecaster(samples_per_wave=SPW, now=2, paper=setup)
    length = model.minimum_samples
    x = np.column_stack([coupled(length, seed=83), np.cumsum(rng.standard_normal(length))])
    model.fit(x, DT)
    assert model.naive_last.tolist() == [False, False, True]
    assert paper_weight(length, model.history, SPW) == 1.0
    window = setup.niw * SPW + history_length(setup.nde, setup.nts)
    admd = ADMD(nde=2, nts=2, stabilize=True).fit(x[-window:], DT).forecast(model.steps)
    alone = AutoForecaster(samples_per_wave=SPW, now=2, paper=None).fit(x, DT)
    own = alone.forecast(model.steps)
    forecast = model.forecast(model.steps)
    # the climatological hand-over and the step bound do not act on this history
    assert not any('handing over' in wave for wave in model.choice + alone.choice)
    path = np.concatenate([x[-1:], forecast])
    assert np.all(np.abs(np.diff(path, axis=0)) < 3.0 * largest_recent_step(x))
    weight = model._paper_evidence[:, :2]
    assert np.all((weight >= 0) & (weight <= 1)) and np.ptp(weight) > 0.01
    np.testing.assert_allclose(forecast[:, :2], (1 - weight) * own[:, :2] + weight * admd[:, :2],
                               rtol=1e-10, atol=1e-10)
    np.testing.assert_array_equal(forecast[:, 2], own[:, 2])
    # a refit on the same history gives the same forecast
    model.refit(x, DT)
    np.testing.assert_allclose(model.forecast(model.steps), forecast, rtol=1e-9, atol=1e-9)


def test_the_papers_evidence_is_the_pooled_inverse_mse_weight():
    # Bates-Granger weight of the second forecast, squared errors summed over the backtest
    # origins and over the leads within a quarter wave, written out as loops; 1 where no
    # backtest reaches a lead
    rng = np.random.default_rng(5)
    origins, steps, n = 6, 40, 2
    composed, paper = rng.standard_normal((2, origins, steps, n))
    observed = rng.standard_normal((origins - 1, steps, n))
    valid = np.ones((origins - 1, steps, 1), dtype=bool)
    valid[:, 30:] = False
    valid[2, 20:] = False
    weight = paper_evidence(composed, paper, observed * valid, valid, SPW)
    radius = SPW // 4
    for h in range(steps):
        near = range(max(0, h - radius), min(steps, h + radius + 1))
        for v in range(n):
            sums = [sum((observed[j, k, v] - f[j + 1, k, v]) ** 2
                        for j in range(origins - 1) for k in near if valid[j, k, 0])
                    for f in (composed, paper)]
            count = sum(valid[j, k, 0] for j in range(origins - 1) for k in near)
            expected = 1.0 if count == 0 else (1 / sums[1]) / (1 / sums[0] + 1 / sums[1])
            assert weight[h, v] == pytest.approx(expected, rel=1e-12)
    assert np.all(weight[30 + radius + 1:] == 1.0)


def test_the_papers_weight_falls_linearly_and_long_histories_are_unchanged():
    lags, full, end = 24, 24 + 1 + 8 * SPW, 24 + 64 * SPW
    assert paper_weight(full, lags, SPW) == 1.0 and paper_weight(full - 9, lags, SPW) == 1.0
    assert paper_weight((full + end) / 2, lags, SPW) == pytest.approx(0.5)
    assert paper_weight(end, lags, SPW) == 0.0
    # from 64 waves on auto is its own forecaster, bit for bit
    assert AutoForecaster(samples_per_wave=SPW).history == lags
    x = coupled(end, seed=89)
    with_admd = AutoForecaster(samples_per_wave=SPW, now=2).fit(x, DT)
    alone = AutoForecaster(samples_per_wave=SPW, now=2, paper=None).fit(x, DT)
    np.testing.assert_array_equal(with_admd.forecast(2 * SPW), alone.forecast(2 * SPW))
    np.testing.assert_array_equal(with_admd.interval(2 * SPW), alone.interval(2 * SPW))
    with pytest.raises(ValueError, match='PaperSetup'):
        AutoForecaster(paper=(8, 2, 2))
