# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""Baselines against explicit constructions, least squares and known AR processes."""
import numpy as np
import pytest

from ship_dmd_forecast.baselines import ChannelAR, PeriodicPersistence, VAR

DT = 0.5


def ar_process(coefficients, length, intercept, seed, channels=1):
    """Return ``channels`` independent AR(p) series (length, channels), unit noise."""
    rng = np.random.default_rng(seed)
    p = len(coefficients)
    x = np.zeros((length + 500, channels))
    noise = rng.standard_normal(x.shape)
    for k in range(p, x.shape[0]):
        x[k] = intercept + sum(a * x[k - 1 - j] for j, a in enumerate(coefficients)) + noise[k]
    return x[500:]


def test_periodic_persistence_repeats_last_period():
    x = np.random.default_rng(3).standard_normal((50, 2))
    forecast = PeriodicPersistence(samples_per_wave=8).fit(x, DT).forecast(20)
    expected = np.concatenate([x[-8:], x[-8:], x[-8:-4]])
    np.testing.assert_array_equal(forecast, expected)


def test_var_matches_lstsq_on_explicit_design():
    rng = np.random.default_rng(5)
    x = rng.standard_normal((300, 3)).cumsum(axis=0) * 0.1 + rng.standard_normal((300, 3))
    model = VAR(nts=3, lag_stride=2, training_samples=200, ridge=0.0).fit(x, DT)
    rows = range(x.shape[0] - 1 - 200, x.shape[0] - 1)
    design = np.array([np.concatenate([[1.0]] + [x[k - lag] for lag in (0, 2, 4, 6)])
                       for k in rows])
    target = np.array([x[k + 1] for k in rows])
    solution = np.linalg.lstsq(design, target, rcond=None)[0]
    np.testing.assert_allclose(model.intercept, solution[0], atol=1e-8)
    np.testing.assert_allclose(model.coefficients[2], solution[1 + 2 * 3:1 + 3 * 3].T, atol=1e-8)
    # the forecast is the model iterated by hand
    history = list(x)
    for _ in range(5):
        lagged = np.concatenate([[1.0]] + [history[-1 - lag] for lag in (0, 2, 4, 6)])
        history.append(lagged @ solution)
    np.testing.assert_allclose(model.forecast(5), np.array(history[-5:]), atol=1e-8)


def test_var_converges_to_ar1_and_its_optimal_predictor():
    phi, intercept, length = 0.8, 0.5, 20000
    x = ar_process([phi], length, intercept, seed=11)
    model = VAR(nts=0, lag_stride=1, ridge=0.0).fit(x, DT)
    standard_error = np.sqrt((1 - phi ** 2) / length)
    assert abs(model.coefficients[0, 0, 0] - phi) < 4 * standard_error
    mean = intercept / (1 - phi)
    steps = np.arange(1, 11)
    optimal = mean + phi ** steps * (x[-1, 0] - mean)
    # error of the estimated predictor is O(1/sqrt(length)) of the process scale
    np.testing.assert_allclose(model.forecast(10)[:, 0], optimal, atol=0.05)


def test_channel_ar_converges_to_ar2_per_channel_and_modes():
    a1, a2, length = 1.6, -0.8, 20000
    x = ar_process([a1, a2], length, 0.0, seed=12, channels=2)
    model = ChannelAR(order=1, lag_stride=1, ridge=0.0).fit(x, DT)
    # asymptotic standard error of AR(2) coefficients: sqrt((1 - a2^2) / length)
    tolerance = 4 * np.sqrt((1 - a2 ** 2) / length)
    np.testing.assert_allclose(model.coefficients, [[a1, a2], [a1, a2]], atol=tolerance)
    var = VAR(nts=1, lag_stride=1, ridge=0.0).fit(x[:, :1], DT)
    table = var.modes()
    root = np.roots([1.0, -a1, -a2])
    root = root[root.imag > 0][0]
    assert table.eigenvalue.shape == (1,)
    assert abs(table.eigenvalue[0] - root) < 0.02
    np.testing.assert_allclose(table.frequency[0], np.angle(root) / DT, rtol=0.05)


def test_ridge_is_unit_invariant():
    x = np.random.default_rng(2).standard_normal((400, 2))
    scaled = x * [1.0, 1000.0]
    a = VAR(nts=4, lag_stride=1, ridge=0.1).fit(x, DT).forecast(7)
    b = VAR(nts=4, lag_stride=1, ridge=0.1).fit(scaled, DT).forecast(7)
    np.testing.assert_allclose(b, a * [1.0, 1000.0], rtol=1e-9, atol=1e-9)


def test_constant_channel_is_forecast_as_constant():
    x = np.random.default_rng(4).standard_normal((300, 2))
    x[:, 1] = 3.0
    forecast = VAR(nts=2, lag_stride=2, ridge=0.0).fit(x, DT).forecast(6)
    np.testing.assert_allclose(forecast[:, 1], 3.0, atol=1e-9)


@pytest.mark.parametrize('make', [lambda: VAR(nts=2), lambda: ChannelAR(order=2),
                                  lambda: PeriodicPersistence(4)])
def test_shapes_and_validation(make):
    x = np.random.default_rng(1).standard_normal((100, 3))
    model = make()
    with pytest.raises(ValueError, match='fit'):
        model.forecast(3)
    assert model.fit(x, DT).forecast(9).shape == (9, 3)
    with pytest.raises(ValueError, match='steps'):
        model.forecast(0)
    with pytest.raises(ValueError, match='array'):
        model.fit(x[0], DT)
    with pytest.raises(ValueError, match='NaN'):
        model.fit(np.full((100, 3), np.nan), DT)
    with pytest.raises(ValueError, match='dt'):
        model.fit(x, -1.0)
    with pytest.raises(ValueError, match='samples'):
        model.fit(x[:2], DT)


def test_constructor_validation():
    with pytest.raises(ValueError, match='ridge'):
        VAR(ridge=-1.0)
    with pytest.raises(ValueError, match='not both'):
        VAR(training_samples=10, training_waves=2)
    with pytest.raises(ValueError, match='lag_stride'):
        ChannelAR(lag_stride=0)
    with pytest.raises(ValueError, match='samples_per_wave'):
        PeriodicPersistence(0)


def test_modal_participation_equals_the_direct_modal_coordinates():
    # VAR(2) on two channels: its modal table's participation against an independent
    # computation, the mean square of V^-1 s over every lagged training state
    rng = np.random.default_rng(21)
    x = ar_process([1.6, -0.8], 3000, 0.0, seed=13, channels=2)
    x = x + 0.1 * rng.standard_normal(x.shape)
    model = VAR(nts=3, lag_stride=1, ridge=0.0).fit(x, DT)
    table = model.modes()
    n, top = 2, 3
    blocks = model.coefficients                       # A_j of x_k+1 = c + sum_j A_j x_k-j
    matrix = np.zeros((n * (top + 1), n * (top + 1)))
    matrix[:n] = np.hstack(list(blocks))
    matrix[n:, :-n] = np.eye(n * top)
    fixed = np.linalg.solve(np.eye(n) - blocks.sum(axis=0), model.intercept)
    deviation = x.std(axis=0)
    scale = np.tile(deviation, top + 1)
    lam, vectors = np.linalg.eig(matrix * scale[None, :] / scale[:, None])
    vectors = vectors / np.linalg.norm(vectors[:n], axis=0)
    z = (x - fixed) / deviation
    states = np.stack([np.concatenate([z[t - k] for k in range(top + 1)])
                       for t in range(top, len(z))], axis=1)
    direct = np.mean(np.abs(np.linalg.solve(vectors, states)) ** 2, axis=1)
    direct = np.where(lam.imag > 0, 2.0, 1.0) * direct
    for value, weight in zip(table.eigenvalue, table.participation):
        match = np.argmin(np.abs(lam - value))
        np.testing.assert_allclose(weight, direct[match], rtol=1e-9)
