# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""AutoForecaster: known AR processes, interval coverage, no look-ahead, validation."""
import numpy as np
import pytest

from ship_dmd_forecast import auto, auto_calibration
from ship_dmd_forecast.auto import AutoForecaster, damped, free_growth, MAX_GROWTH
from ship_dmd_forecast.auto_calibration import conformal_calibration, conformal_factor
from ship_dmd_forecast.auto_selection import backtest_origins

DT = 0.5
SPW = 16


def ar2(length, seed, channels=2, a1=1.6, a2=-0.8):
    """Independent Gaussian AR(2) channels (length, channels) with unit innovations."""
    rng = np.random.default_rng(seed)
    x = np.zeros((length + 300, channels))
    noise = rng.standard_normal(x.shape)
    for k in range(2, x.shape[0]):
        x[k] = a1 * x[k - 1] + a2 * x[k - 2] + noise[k]
    return x[300:]


def psi_weights(steps, a1=1.6, a2=-0.8):
    """MA(infinity) weights of the AR(2): the h-step error variance is the cumsum of psi^2."""
    psi = np.zeros(steps)
    psi[0] = 1.0
    for j in range(1, steps):
        psi[j] = a1 * psi[j - 1] + (a2 * psi[j - 2] if j > 1 else 0.0)
    return psi


def test_shapes_bounds_choice_and_determinism():
    x = ar2(1200, seed=21)
    model = AutoForecaster(samples_per_wave=SPW, now=2)
    y = model.fit(x, DT).forecast(2 * SPW)
    lo, hi = model.interval(2 * SPW, level=0.8)
    assert y.shape == lo.shape == hi.shape == (2 * SPW, 2)
    assert np.all(lo <= y) and np.all(y <= hi)
    assert len(model.choice) == 2 and all(isinstance(c, str) for c in model.choice)
    again = AutoForecaster(samples_per_wave=SPW, now=2).fit(x, DT)
    np.testing.assert_array_equal(again.forecast(2 * SPW), y)
    np.testing.assert_array_equal(again.interval(2 * SPW, level=0.8)[1], hi)
    wide = model.interval(5, level=0.95)
    assert np.all(wide[1] >= hi[:5]) and np.all(wide[0] <= lo[:5])
    assert model.modes(1).frequency.ndim == 1


def test_optimal_predictor_and_gaussian_interval_width():
    x = ar2(6000, seed=22, channels=1)
    model = AutoForecaster(samples_per_wave=SPW, now=1).fit(x, DT)
    steps = np.arange(1, SPW + 1)
    # optimal h-step predictor of the AR(2) from the last two samples
    state = np.array([x[-1, 0], x[-2, 0]])
    optimal = []
    for _ in steps:
        state = np.array([1.6 * state[0] - 0.8 * state[1], state[0]])
        optimal.append(state[0])
    sigma_h = np.sqrt(np.cumsum(psi_weights(SPW) ** 2))
    np.testing.assert_allclose(model.forecast(SPW)[:, 0], optimal, atol=0.1 * sigma_h[-1])
    lo, hi = model.interval(SPW, level=0.9)
    half = (hi - lo)[:, 0] / 2
    # ~80 backtests per lead: the conformal quantile has a relative error of about 15 %
    np.testing.assert_allclose(half, 1.645 * sigma_h, rtol=0.3)
    assert model.modes(1).eigenvalue.size >= 1


def test_interval_coverage_near_nominal_over_independent_replications():
    level, replications = 0.9, 120
    inside = []
    for seed in range(100, 100 + replications):
        series = ar2(700 + 2 * SPW, seed=seed)
        history, future = series[:700], series[700:]
        model = AutoForecaster(samples_per_wave=SPW, now=2).fit(history, DT)
        lo, hi = model.interval(2 * SPW, level=level)
        inside.append(((future >= lo) & (future <= hi))[[0, SPW - 1, 2 * SPW - 1]])
    inside = np.array(inside, dtype=float)          # (replications, 3 leads, 2 channels)
    # per lead and channel one independent Bernoulli per replication; the mean over the
    # 6 columns has a standard error of at most sqrt(0.09 / 120) = 0.027 (less: averaged)
    assert abs(inside.mean() - level) < 3 * np.sqrt(level * (1 - level) / replications)
    assert np.all(np.abs(inside.mean(axis=0) - level) < 0.12)


def test_backtest_fits_do_not_look_ahead():
    x = ar2(1000, seed=23)
    model = AutoForecaster(samples_per_wave=SPW, now=2)
    origins = backtest_origins(x.shape[0], model.history, model.steps, model.samples_per_wave)
    j = len(origins) // 2
    origin = origins[j]
    perturbed = x.copy()
    perturbed[origin:] += 100.0 * np.random.default_rng(0).standard_normal(
        perturbed[origin:].shape)
    a = [c[j] for c in model._models.fit(x, origins)]
    b = [c[j] for c in model._models.fit(perturbed, origins)]
    for before, after in zip(a, b):
        np.testing.assert_array_equal(before, after)
    # and that backtest model is the final model of a fit on the data up to the origin
    alone = AutoForecaster(samples_per_wave=SPW, now=2).fit(x[:origin], DT)
    for final, backtest in zip(alone._state['coefficients'], a):
        np.testing.assert_allclose(final, backtest, rtol=1e-7, atol=1e-9)
    assert not np.allclose(model._models.fit(perturbed, origins)[0][0], a[0])


def test_conservative_selection_on_white_noise():
    rng = np.random.default_rng(24)
    x = rng.standard_normal((1200, 2))              # white noise: nothing has skill
    model = AutoForecaster(samples_per_wave=SPW, now=2).fit(x, DT)
    wave, variable = np.indices(model.selected.shape)
    kept = np.log(model.backtest_error[model.selected, wave, variable])
    # the incumbent stays unless another wins by the margin; nothing loses by more
    bound = np.log(model.backtest_error[-1]) + model.margin * model.standard_error[-1]
    assert np.all(kept <= bound + 1e-12)
    # on white noise no model has skill: the forecast is close to the mean, within the
    # sampling error of a least-squares predictor (about sqrt(unknowns / pairs) = 0.2)
    assert np.sqrt(np.mean(model.forecast(2 * SPW) ** 2)) < 0.3
    greedy = AutoForecaster(samples_per_wave=SPW, now=2, margin=0.0).fit(x, DT)
    best = np.min(greedy.backtest_error, axis=0)
    np.testing.assert_allclose(greedy.backtest_error[greedy.selected, wave, variable], best)


def test_validation():
    x = ar2(1200, seed=25)
    model = AutoForecaster(samples_per_wave=SPW, now=2)
    with pytest.raises(ValueError, match='fit'):
        model.forecast(3)
    with pytest.raises(ValueError, match='needs at least'):
        model.fit(x[:model.minimum_samples - 1], DT)
    model.fit(x, DT)
    with pytest.raises(ValueError, match='exceeds'):
        model.forecast(2 * SPW + 1)
    with pytest.raises(ValueError, match='level'):
        model.interval(3, level=1.5)
    with pytest.raises(ValueError, match='wave'):
        model.modes(3)
    with pytest.raises(ValueError, match='NaN'):
        model.fit(np.full_like(x, np.nan), DT)
    with pytest.raises(ValueError, match='candidates'):
        AutoForecaster(candidates=[])
    with pytest.raises(ValueError, match='margin'):
        AutoForecaster(margin=-1.0)


def test_refit_keeps_the_calibration_and_matches_fit(monkeypatch):
    x = ar2(1300, seed=26)
    model = AutoForecaster(samples_per_wave=SPW, now=2).fit(x[:1200], DT)
    y = model.forecast(2 * SPW)
    lo, hi = model.interval(2 * SPW)
    climatological = model.climatological(2 * SPW)
    selected, scale = model.selected.copy(), model._scale.copy()
    # on the same history the refit reproduces the fit's forecast and interval
    model.refit(x[:1200], DT)
    np.testing.assert_allclose(model.forecast(2 * SPW), y, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(model.interval(2 * SPW)[1], hi, rtol=1e-9, atol=1e-9)
    # one more wave: the selection and calibration stay, the forecast moves on and equals
    # the chosen models fitted afresh (here: the incumbent VAR on every variable)
    model.refit(x[SPW:1200 + SPW], DT)
    np.testing.assert_array_equal(model.selected, selected)
    np.testing.assert_array_equal(model._scale, scale)
    moved = model.forecast(2 * SPW)
    assert not np.allclose(moved, y)
    new_lo, new_hi = model.interval(2 * SPW)
    # the calibrated half-width is kept, times the change of the local amplitude (the
    # standard deviation of the last 2 waves) to the exponent, wherever neither history's
    # climatological band caps it
    kept = ~climatological & ~model.climatological(2 * SPW)
    assert kept.sum() >= SPW
    change = (x[1200 + SPW - 2 * SPW:1200 + SPW].std(axis=0)
              / x[1200 - 2 * SPW:1200].std(axis=0)) ** np.repeat(model.local_exponent, SPW, 0)
    np.testing.assert_allclose((new_hi - moved)[kept], ((hi - y) * change)[kept], rtol=1e-9,
                               atol=1e-12)
    fresh = AutoForecaster(samples_per_wave=SPW, now=2).fit(x[SPW:1200 + SPW], DT)
    for c in model._used():
        np.testing.assert_allclose(model._state['coefficients'][c],
                                   fresh._state['coefficients'][c], rtol=1e-9, atol=1e-12)
    # the refit keeps the combination weights too (a fresh fit's differ by a few 1e-3): a
    # fresh fit given them selects as the last fit did and forecasts as the refit
    weights = model.weights.copy()
    monkeypatch.setattr(auto, 'combination_weights', lambda *args: weights)
    given = AutoForecaster(samples_per_wave=SPW, now=2).fit(x[SPW:1200 + SPW], DT)
    np.testing.assert_array_equal(given.selected, selected)
    np.testing.assert_array_equal(given._climate_weight, model._climate_weight)
    np.testing.assert_allclose(moved, given.forecast(2 * SPW), rtol=1e-8, atol=1e-8)
    with pytest.raises(ValueError, match='variables'):
        model.refit(x[:1200, :1], DT)
    with pytest.raises(ValueError, match='fit'):
        AutoForecaster(samples_per_wave=SPW, now=2).refit(x, DT)


def ar2_predictor(last, previous, steps, a1=1.6, a2=-0.8):
    """Return the optimal h-step predictor of the AR(2) from its last two samples."""
    state, out = np.array([last, previous]), []
    for _ in range(steps):
        state = np.array([a1 * state[0] + a2 * state[1], state[0]])
        out.append(state[0])
    return np.array(out)


def test_reissue_forecasts_from_the_newest_samples_with_the_kept_models():
    x = ar2(6000, seed=22, channels=1)
    model = AutoForecaster(samples_per_wave=SPW, now=1).fit(x[:5000], DT)
    y = model.forecast(SPW)
    lo, hi = model.interval(SPW)
    coefficients = [c.copy() for c in model._state['coefficients']]
    # on the fitted snapshots a reissue is the fit's forecast and band (up to rounding: the
    # fit forecasts from every origin in one batch)
    model.reissue(x[:5000], DT)
    np.testing.assert_allclose(model.forecast(SPW), y, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(model.interval(SPW)[1], hi, rtol=1e-10, atol=1e-12)
    sigma_h = np.sqrt(np.cumsum(psi_weights(SPW) ** 2))
    for k in range(1, SPW):
        model.reissue(x[k:5000 + k], DT)
        # no least squares: the same coefficients; the forecast starts from the newest two
        # samples: near the AR(2)'s optimal predictor (closed form; a fit on 5000 samples
        # is within 0.12 sigma of it here) and within 0.02 sigma of a fresh fit there
        for kept, before in zip(model._state['coefficients'], coefficients):
            np.testing.assert_array_equal(kept, before)
        reissued = model.forecast(SPW)[:, 0]
        optimal = ar2_predictor(x[4999 + k, 0], x[4998 + k, 0], SPW)
        np.testing.assert_allclose(reissued, optimal, atol=0.15 * sigma_h[-1])
        fresh = AutoForecaster(samples_per_wave=SPW, now=1).fit(x[k:5000 + k], DT)
        np.testing.assert_allclose(reissued, fresh.forecast(SPW)[:, 0], atol=0.02 * sigma_h[-1])
        new_lo, new_hi = model.interval(SPW)
        assert np.all(np.isfinite(new_lo)) and np.all(new_lo <= new_hi)
    # a refit after reissues is the refit without them
    model.refit(x[SPW:5000 + SPW], DT)
    direct = AutoForecaster(samples_per_wave=SPW, now=1).fit(x[:5000], DT).refit(
        x[SPW:5000 + SPW], DT)
    np.testing.assert_allclose(model.forecast(SPW), direct.forecast(SPW), rtol=1e-9,
                               atol=1e-9)
    np.testing.assert_allclose(model.interval(SPW)[0], direct.interval(SPW)[0], rtol=1e-9,
                               atol=1e-9)
    with pytest.raises(ValueError, match='variables'):
        model.reissue(np.hstack([x[:5000], x[:5000]]), DT)
    with pytest.raises(ValueError, match='fit'):
        AutoForecaster(samples_per_wave=SPW, now=1).reissue(x, DT)


@pytest.mark.parametrize('now', [1, 2, 4])
def test_every_history_length_from_the_minimum_fits(now):
    """Short histories, where a windowed candidate trains on all it knows, fit and forecast."""
    f = AutoForecaster(samples_per_wave=32, now=now)
    rng = np.random.default_rng(now)
    for length in range(f.minimum_samples, f.minimum_samples + 160, 16):
        f.fit(rng.standard_normal((length, 3)), 0.1)
        y = f.forecast(now * 32)
        lo, hi = f.interval(now * 32)
        assert np.all(np.isfinite(y))
        assert np.all(lo <= y) and np.all(y <= hi)


def test_nested_candidates_share_one_factorisation_and_match_least_squares():
    """The one-wave VAR solved from the long VAR's Cholesky factor is its own LU solution."""
    from ship_dmd_forecast.baselines import VAR
    x = ar2(900, seed=27, channels=3)
    model = AutoForecaster(samples_per_wave=SPW, now=1)
    assert model._models.hosts[0] == model._models.hosts[1] == 1    # lags 0..16 nest in 0..24
    model.fit(x, DT)
    for c, candidate in enumerate(model.candidates[:2]):
        # the final model trains on every pair after the auto model's lag history
        reference = VAR(nts=candidate.nts, lag_stride=candidate.stride(SPW), ridge=1e-6)
        reference.fit(x[model.history - int(model._lags[c][-1]):], DT)
        np.testing.assert_allclose(model._state['coefficients'][c], reference._solution[0],
                                   rtol=1e-6, atol=1e-9)


def test_combination_weights_are_convex_and_smooth_in_the_lead():
    x = ar2(1200, seed=28)
    model = AutoForecaster(samples_per_wave=SPW, now=2).fit(x, DT)
    weights = model.weights
    assert weights.shape == (2, 2 * SPW, 2)
    assert np.all(weights >= 0)
    np.testing.assert_allclose(weights.sum(axis=0), 1.0)
    # pooled over leads: no step at the wave boundary larger than elsewhere
    steps = np.abs(np.diff(weights, axis=1))
    assert steps[:, SPW - 1].max() <= steps.max() + 1e-12
    # where the combination is used, the forecast is the weighted sum of its members'
    from ship_dmd_forecast.baselines import recursive_forecast
    members = [recursive_forecast(x[None, -int(lags[-1]) - 1:], coefficients[None], lags,
                                  2 * SPW)[0]
               for coefficients, lags in zip(model._state['coefficients'][:2], model._lags)]
    combined = weights[0] * members[0] + weights[1] * members[1]
    used = np.repeat(model.selected == len(model.candidates) + 1, SPW, axis=0)
    used &= model._climate_weight == 0              # where the models show skill
    assert used.any()
    np.testing.assert_allclose(model.forecast(2 * SPW)[used], combined[used], rtol=1e-9,
                               atol=1e-9)
    with pytest.raises(ValueError, match='combine'):
        AutoForecaster(combine=len(auto.DEFAULT_CANDIDATES) + 1)


def test_short_history_is_never_worse_than_the_window_mean():
    """On 9 waves of 7 noisy channels the long VARs overfit; the guard keeps the window mean."""
    spw, now = 32, 4
    rng = np.random.default_rng(11)
    ratios = []
    for _ in range(12):
        f = AutoForecaster(samples_per_wave=spw, now=now)
        length = f.minimum_samples + spw
        # a weakly predictable AR(1) per channel: little for a 175-regressor VAR to learn
        x = np.zeros((length + now * spw, 7))
        for k in range(1, len(x)):
            x[k] = 0.3 * x[k - 1] + rng.standard_normal(7)
        history, future = x[:length], x[length:]
        y = f.fit(history, 0.1).forecast(now * spw)
        mean = history.mean(axis=0)
        ratios.append(np.mean((y - future) ** 2) / np.mean((mean - future) ** 2))
    # the mean square error of the window mean itself over a horizon of this length varies
    # by about 10 % between replications; allow that, not a runaway model
    assert np.median(ratios) < 1.1, ratios
    assert max(ratios) < 1.5, ratios


def test_free_growth_is_the_spectral_radius_to_the_horizon():
    steps = 40
    one = np.ones((1, 1))
    # a scalar AR(1) with coefficient a: the free response is a^j times its start
    for a in (0.97, -1.01, 1.03):
        coefficients = np.array([[[0.0], [a]]])
        growth = free_growth(0.7 * np.ones((1, 1, 1)), coefficients, np.array([0]), steps, one,
                             np.array([False]))
        np.testing.assert_allclose(growth, [abs(a) ** steps], rtol=1e-12)
    # a rotation scaled by r in the coordinates scaled by the spreads: every norm scales by
    # r^j, and so do the increments of a variable counted as drifting
    r, theta = 1.01, 0.3
    rotation = r * np.array([[np.cos(theta), -np.sin(theta)], [np.sin(theta), np.cos(theta)]])
    spread = np.array([[2.0, 0.5]])
    coefficients = np.zeros((1, 3, 2))
    coefficients[0, 1:] = (np.diag(spread[0]) @ rotation @ np.diag(1 / spread[0])).T
    for drifting in (False, True):
        growth = free_growth(np.array([[[1.0, -0.3]]]), coefficients, np.array([0]), steps,
                             spread, np.full(2, drifting))
        np.testing.assert_allclose(growth, [r ** steps], rtol=1e-9)
    # x_{k+1} = 2 x_k - x_{k-1}, a double unit root: the level drifts at constant speed, so
    # it grows, and its increments do not
    coefficients = np.zeros((1, 3, 1))
    coefficients[0, 1], coefficients[0, 2] = 2.0, -1.0
    tail = np.array([[[1.0], [2.0]]])
    assert free_growth(tail, coefficients, np.array([0, 1]), steps, one, np.array([False])) > 2
    np.testing.assert_allclose(
        free_growth(tail, coefficients, np.array([0, 1]), steps, one, np.array([True])), 1.0,
        rtol=1e-12)


def test_damping_scales_the_modes_by_the_capped_growth():
    steps, a = 40, 1.03
    anchor = np.array([[0.5, 2.0]])
    start = np.array([1.0, -1.0])
    lead = np.arange(1, steps + 1)
    # stationary variable: deviation a^j from the anchor; drifting: increments a^j
    forecast = np.column_stack([anchor[0, 0] + start[0] * a ** lead,
                                anchor[0, 1] + np.cumsum(start[1] * a ** lead)])[None]
    out = damped(forecast, anchor, np.array([a ** steps]), np.array([False, True]))[0]
    # the same recursion with the eigenvalue a scaled by rho, rho^steps = MAX_GROWTH / growth
    slower = a * (MAX_GROWTH / a ** steps) ** (1 / steps)
    np.testing.assert_allclose(out[:, 0], anchor[0, 0] + start[0] * slower ** lead)
    np.testing.assert_allclose(out[:, 1], anchor[0, 1] + np.cumsum(start[1] * slower ** lead))
    # nothing changes where the growth stays within MAX_GROWTH
    assert damped(forecast, anchor, np.array([MAX_GROWTH]), np.array([False, True])) is forecast


def test_runaway_fit_is_damped_and_stays_bounded():
    # an oscillation growing by a per sample: every candidate fits it, and its free response
    # grows a^steps (3.6) over the horizon; the forecast keeps the growth to MAX_GROWTH
    a, omega, now = 1.02, 2 * np.pi / SPW, 4
    samples = np.arange(1100)
    rng = np.random.default_rng(32)
    x = (a ** (samples - 1000.0) * np.cos(omega * samples)
         + 1e-3 * rng.standard_normal(samples.size))[:, None]
    model = AutoForecaster(samples_per_wave=SPW, now=now).fit(x, DT)
    steps = now * SPW
    assert model.selected[:, 0].max() != len(model.candidates)       # not the naive forecast
    used = np.arange(len(model.candidates)) < 2
    np.testing.assert_allclose(model.growth[used], a ** steps, rtol=0.05)
    future = np.arange(1100, 1100 + steps)
    truth = a ** (future - 1000.0) * np.cos(omega * future)
    mean = x[:, 0].mean()
    rho = (MAX_GROWTH / a ** steps) ** (1 / steps)
    expected = mean + rho ** np.arange(1, steps + 1) * (truth - mean)
    # within the fit's error of the growth rate (5 % over the horizon)
    tolerance = 0.08 * np.abs(expected - mean) + 0.05
    # where the models keep their skill (the leads without climatological blending)
    skill = model._climate_weight[:, 0] == 0
    assert skill[:SPW].all()
    assert np.all(np.abs(model.forecast(steps)[skill, 0] - expected[skill]) <= tolerance[skill])
    assert 'damped' in model.choice[-1]
    # the refit damps the same way
    model.refit(x, DT)
    assert np.all(np.abs(model.forecast(steps)[skill, 0] - expected[skill]) <= tolerance[skill])


def weighted_conformal_half_width(residuals, valid, origins, spw, now, level, half_life):
    """Direct loops: recency-weighted leave-one-out scores and their weighted quantile."""
    horizon, n = residuals.shape[1:]
    half = np.empty((horizon, n))
    for wave in range(now):
        leads = range(wave * spw, (wave + 1) * spw)
        for v in range(n):
            scores, weights, scales = [], [], {}
            for h in leads:
                rows = np.flatnonzero(valid[:, h, 0])
                w = 0.5 ** ((origins[rows].max() - origins[rows]) / spw / half_life)
                r = residuals[rows, h, v]
                scales[h] = np.sqrt(np.sum(w * r ** 2) / np.sum(w))
                for k in range(len(rows)):
                    rest = np.arange(len(rows)) != k
                    scores.append(abs(r[k]) / np.sqrt(np.sum(w[rest] * r[rest] ** 2)
                                                      / np.sum(w[rest])))
                    weights.append(w[k])
            order = np.argsort(scores)
            cumulative = np.cumsum(np.array(weights)[order])
            index = np.searchsorted(cumulative, level * (cumulative[-1] + 1.0))
            factor = np.array(scores)[order][index] if index < len(scores) else np.inf
            for h in leads:
                half[h, v] = factor * scales[h]
    return half


@pytest.mark.parametrize('half_life', [8.0, np.inf])
def test_weighted_conformal_calibration_against_direct_loops(monkeypatch, half_life):
    import ship_dmd_forecast.auto_calibration as calibration
    monkeypatch.setattr(calibration, 'RECENCY_HALF_LIFE', half_life)
    spw, now, n, level = 4, 2, 2, 0.8
    length = 1000
    origins = length - spw * np.arange(1, 13)                # backtest origins, descending
    rng = np.random.default_rng(41)
    residuals = rng.standard_normal((12, now * spw, n)) * np.linspace(1, 3, 12)[:, None, None]
    valid = (origins[:, None] + np.arange(now * spw) < length)[..., None]   # as in fit
    scale, scores, cumulative = conformal_calibration(residuals, valid, origins, spw, now)
    hi = np.repeat(conformal_factor(scores, cumulative, level), spw, axis=0) * scale
    lo = -hi
    expected = weighted_conformal_half_width(residuals, valid, origins, spw, now, level,
                                             half_life)
    np.testing.assert_allclose(hi, expected, rtol=1e-12)
    np.testing.assert_allclose(lo, -expected, rtol=1e-12)
    if half_life == np.inf:
        # unit weights: the ceil((N + 1) level)-th smallest leave-one-out score
        wave = slice(0, spw)
        rows = valid[:, 0, 0]
        r = residuals[rows][:, wave, 0]
        total = np.sum(r ** 2, axis=0)
        scores = np.sort((np.abs(r) / np.sqrt((total - r ** 2) / (len(r) - 1))).ravel())
        rank = int(np.ceil((scores.size + 1) * level))
        np.testing.assert_allclose(hi[0, 0], scores[rank - 1] * np.sqrt(total[0] / len(r)),
                                   rtol=1e-12)


def local_interval_scores(residuals, valid, origins, ratio, spw, now, level, cap):
    """Direct loops: recency-weighted mean interval score per exponent, wave and variable."""
    exponents = auto_calibration.LOCAL_EXPONENTS
    loss = np.zeros((len(exponents), now, residuals.shape[-1]))
    for e, p in enumerate(exponents):
        normalised = residuals / ratio[:, None] ** p
        half = weighted_conformal_half_width(normalised, valid, origins, spw, now, level, 8.0)
        for wave in range(now):
            # origins whose whole wave is in the history, weighted from the newest of them
            whole = [j for j in range(len(origins)) if valid[j, (wave + 1) * spw - 1, 0]]
            age = (origins[whole].max() - origins[whole]) / spw
            share = dict(zip(whole, 0.5 ** (age / 8.0) / np.sum(0.5 ** (age / 8.0))))
            for h in range(wave * spw, (wave + 1) * spw):
                rows = np.flatnonzero(valid[:, h, 0])
                w = 0.5 ** ((origins[rows].max() - origins[rows]) / spw / 8.0)
                for v in range(residuals.shape[-1]):
                    r = normalised[rows, h, v]
                    factor = half[h, v] / np.sqrt(np.sum(w * r ** 2) / np.sum(w))
                    for k in range(len(rows)):
                        if rows[k] not in share:
                            continue
                        rest = np.arange(len(rows)) != k
                        band = factor * np.sqrt(np.sum(w[rest] * r[rest] ** 2)
                                                / np.sum(w[rest]))
                        band = min(band * ratio[rows[k], v] ** p, cap[h, v])
                        miss = max(abs(residuals[rows[k], h, v]) - band, 0.0)
                        loss[e, wave, v] += share[rows[k]] * (2 * band + 2 / (1 - level) * miss)
    return loss


def test_local_calibration_chooses_the_exponent_of_the_lowest_interval_score():
    spw, now, n, level = 4, 2, 2, 0.8
    length, count = 1000, 14
    origins = length - spw * np.arange(1, count + 1)
    rng = np.random.default_rng(43)
    ratio = np.exp(rng.normal(0.0, 0.5, (count, n)))
    # variable 0: the error scale is the local amplitude; variable 1: unrelated to it
    residuals = rng.standard_normal((count, now * spw, n)) * np.stack(
        [ratio[:, 0], np.ones(count)], axis=1)[:, None]
    valid = (origins[:, None] + np.arange(now * spw) < length)[..., None]
    # a cap that binds in the second half of the first wave of variable 0
    cap = np.full((now * spw, n), np.inf)
    cap[spw // 2:spw, 0] = 1.2
    exponent, scale, scores, cumulative = auto_calibration.local_calibration(
        residuals, valid, origins, ratio, spw, now, level, 1.0, cap)
    loss = local_interval_scores(residuals, valid, origins, ratio, spw, now, level, cap)
    chosen = np.asarray(auto_calibration.LOCAL_EXPONENTS)[np.argmin(loss, axis=0)]
    # the first wave follows the local amplitude, the later ones do not
    np.testing.assert_array_equal(exponent[:1], chosen[:1])
    np.testing.assert_array_equal(exponent[1:], 0.0)
    assert exponent[0, 0] > 0
    # the returned calibration is that of the residuals divided by ratio ** exponent
    local = ratio[:, None] ** np.repeat(exponent, spw, axis=0)
    expected = conformal_calibration(residuals / local, valid, origins, spw, now)
    for got, want in zip((scale, scores, cumulative), expected):
        np.testing.assert_allclose(got, want, rtol=1e-12)


def test_local_calibration_follows_a_planted_scale_and_ignores_an_unrelated_one():
    spw, now, level = 4, 1, 0.9
    length, count = 2000, 120
    origins = length - spw * np.arange(1, count + 1)
    rng = np.random.default_rng(44)
    ratio = np.repeat(np.exp(rng.normal(0.0, 0.6, (count, 1))), 2, axis=1)
    z = rng.standard_normal((count, spw, 2))
    residuals = z * np.stack([ratio[:, 0], np.ones(count)], axis=1)[:, None]
    valid = np.ones((count, spw, 1), dtype=bool)
    exponent = auto_calibration.local_calibration(residuals, valid, origins, ratio, spw, now,
                                                  level, 1.0, np.full((spw, 2), np.inf))[0]
    assert exponent[0, 0] >= 0.75 and exponent[0, 1] <= 0.25


def test_local_amplitude_of_a_sinusoid_is_its_amplitude_over_root_two():
    spw = 16
    t = np.arange(400)
    x = np.column_stack([3.0 * np.sin(2 * np.pi * t / spw) + 5.0, np.full(t.size, 2.0)])
    amplitude = auto_calibration.local_amplitude(x, np.array([400, 100, 2 * spw]), 2 * spw)
    np.testing.assert_allclose(amplitude[:, 0], 3.0 / np.sqrt(2.0), rtol=1e-12)
    np.testing.assert_allclose(amplitude[:, 1], 0.0, atol=1e-12)
    # a constant channel has no local scale: the ratio is 1, never 0 or NaN
    ratio = auto_calibration.local_ratio(amplitude, np.array([1.5, 0.0]))
    np.testing.assert_allclose(ratio, [[3.0 / np.sqrt(2.0) / 1.5, 1.0]] * 3, rtol=1e-12)


def test_band_follows_the_local_amplitude_on_refit():
    x = ar2(1300, seed=26)
    model = AutoForecaster(samples_per_wave=SPW, now=2).fit(x[:1200], DT)
    exponent = model.local_exponent
    assert np.all(exponent[0] > 0) and np.all(exponent[1] == 0)
    y = model.forecast(2 * SPW)
    half = model.interval(2 * SPW)[1] - y
    capped = model.climatological(2 * SPW)
    # the same history with its last 2 waves louder (about their mean) by 1.2: the local
    # amplitude grows by 1.2, and every uncapped half-width of the first wave by 1.2 to the
    # exponent
    louder = x[:1200].copy()
    recent = louder[-2 * SPW:]
    louder[-2 * SPW:] = recent.mean(axis=0) + 1.2 * (recent - recent.mean(axis=0))
    model.refit(louder, DT)
    new_half = model.interval(2 * SPW)[1] - model.forecast(2 * SPW)
    kept = ~capped & ~model.climatological(2 * SPW)
    kept[SPW:] = False
    assert kept.sum() >= SPW // 4          # enough uncapped leads to check (7 of 32 here)
    growth = np.broadcast_to(1.2 ** exponent[0], half.shape)
    np.testing.assert_allclose(new_half[kept], (growth * half)[kept], rtol=1e-9)
    # paths still match the band: their 5-95 % quantiles are the 90 % interval
    paths = model.sample_paths(2 * SPW, 4000, seed=3)
    lo, hi = model.interval(2 * SPW)
    width = hi - lo
    assert np.all(np.abs(np.quantile(paths, 0.95, axis=0) - hi) <= 0.15 * width)
    assert np.all(np.abs(np.quantile(paths, 0.05, axis=0) - lo) <= 0.15 * width)
