# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""ADMD options beyond the paper: stabilisation modes, rank rules, ridge and shift stride."""
import numpy as np
import pytest
from scipy import integrate, optimize

from ship_dmd_forecast.admd import ADMD, forecast_windows, gavish_donoho_omega
from ship_dmd_forecast.augmentation import (augment, backward_difference_stencil,
                                            history_length, lag_coefficients)


def _rotation_system(rng, radii, angles):
    """Return a real block-diagonal map with eigenvalues ``r exp(+-i theta)``, mixed."""
    size = 2 * len(radii)
    blocks = np.zeros((size, size))
    for i, (r, a) in enumerate(zip(radii, angles)):
        blocks[2 * i:2 * i + 2, 2 * i:2 * i + 2] = r * np.array([[np.cos(a), -np.sin(a)],
                                                                 [np.sin(a), np.cos(a)]])
    mixing = rng.standard_normal((size, size))
    return mixing @ blocks @ np.linalg.inv(mixing)


def _simulate(matrix, x0, length):
    x = np.empty((length, x0.size))
    x[0] = x0
    for k in range(1, length):
        x[k] = matrix @ x[k - 1]
    return x


def _noisy_waves(rng, length, n=4, dt=0.5, noise=0.05):
    t = np.arange(length) * dt
    columns = [sum(rng.uniform(0.3, 1.0) * np.sin(w * t + rng.uniform(0, 2 * np.pi))
                   for w in (0.4, 0.45, 1.1)) for _ in range(n)]
    x = np.column_stack(columns)
    return x + 0.1 * x ** 2 + noise * rng.standard_normal(x.shape)


def _standardised(window, history):
    training = window[history:]
    return (window - training.mean(axis=0)) / training.std(axis=0), training.mean(axis=0), \
        training.std(axis=0)


# --- stabilisation modes -----------------------------------------------------------------

def test_no_eigenvalue_moved_leaves_every_mode_bit_identical():
    rng = np.random.default_rng(1)
    x = _simulate(_rotation_system(rng, [0.99, 0.95], [0.3, 0.8]), rng.standard_normal(4), 300)
    none = ADMD(stabilize='none', standardize=False).fit(x, 0.2).forecast(256)
    for mode in (True, 'paper', 'clip'):
        forecast = ADMD(stabilize=mode, standardize=False).fit(x, 0.2).forecast(256)
        np.testing.assert_array_equal(forecast, none)


def test_clip_caps_growth_of_a_known_growing_oscillation():
    # x_{k+1} = r R(theta) x_k: |x_j| = r^j |x_0| exactly, so the capped norm is known
    radius, angle = 1.02, 0.3
    rotation = radius * np.array([[np.cos(angle), -np.sin(angle)],
                                  [np.sin(angle), np.cos(angle)]])
    x = _simulate(rotation, np.array([1.0, 0.5]), 120)
    steps = 400
    model = ADMD(stabilize='clip', standardize=False).fit(x, 0.1)
    np.testing.assert_allclose(np.abs(model.eigenvalues), radius, rtol=1e-10)   # as fitted
    forecast = model.forecast(steps)
    growth = np.minimum(radius ** np.arange(1, steps + 1), 2.0)
    expected = growth * np.linalg.norm(x[-1])
    np.testing.assert_allclose(np.linalg.norm(forecast, axis=1), expected, rtol=1e-9)
    # untouched (exactly the unstabilised forecast) until the growth reaches the cap
    free = int(np.log(2.0) / np.log(radius))
    plain = ADMD(stabilize=False, standardize=False).fit(x, 0.1).forecast(steps)
    np.testing.assert_allclose(forecast[:free], plain[:free], rtol=1e-12, atol=1e-12)
    assert np.abs(forecast[free + 5:] - plain[free + 5:]).max() > 0.1
    # phase kept: the capped forecast is the true trajectory rescaled
    truth = _simulate(rotation, x[-1], steps + 1)[1:]
    cosine = np.sum(forecast * truth, axis=1) / (np.linalg.norm(forecast, axis=1)
                                                 * np.linalg.norm(truth, axis=1))
    np.testing.assert_allclose(cosine, 1.0, atol=1e-9)


def test_clip_limits_are_paper_and_none():
    rng = np.random.default_rng(2)
    growing = np.exp(0.004 * np.arange(32 * 4 + 8))[:, None]     # an unstable fit
    window = _noisy_waves(rng, 32 * 4 + 8) * growing
    for nde, nts in ((0, 2), (2, 2), (0, 8)):
        paper = ADMD(nde, nts, stabilize='paper').fit(window, 0.5).forecast(300)
        none = ADMD(nde, nts, stabilize='none').fit(window, 0.5).forecast(300)
        assert np.abs(paper - none).max() > 1e-3           # something is stabilised
        at_one = ADMD(nde, nts, stabilize='clip', max_growth=1).fit(window, 0.5).forecast(300)
        np.testing.assert_allclose(at_one, paper, rtol=1e-9, atol=1e-9 * np.abs(paper).max())
        unbounded = ADMD(nde, nts, stabilize='clip', max_growth=np.inf).fit(window, 0.5)
        np.testing.assert_array_equal(unbounded.forecast(300), none)


def test_clip_survives_overflowing_powers():
    radius, angle = 1.5, 0.4
    rotation = radius * np.array([[np.cos(angle), -np.sin(angle)],
                                  [np.sin(angle), np.cos(angle)]])
    x = _simulate(rotation, np.array([0.2, -0.1]), 30)
    model = ADMD(stabilize='clip', standardize=False).fit(x, 0.1)
    with np.errstate(over='raise', invalid='raise'):
        forecast = model.forecast(3000)                    # 1.5^3000 overflows
    assert np.isfinite(forecast).all()
    np.testing.assert_allclose(np.linalg.norm(forecast[5:], axis=1),
                               2.0 * np.linalg.norm(x[-1]), rtol=1e-8)


# --- rank rules ------------------------------------------------------------------------

def _omega_closed_form(beta):
    """Gavish & Donoho's omega(beta) = lambda*(beta) / sqrt(mu_beta), mu the MP median."""
    low, high = (1 - np.sqrt(beta)) ** 2, (1 + np.sqrt(beta)) ** 2

    def density(t):
        return np.sqrt((high - t) * (t - low)) / (2 * np.pi * beta * t)

    median = optimize.brentq(lambda m: integrate.quad(density, low, m)[0] - 0.5, low, high)
    optimal = np.sqrt(2 * (beta + 1) + 8 * beta / (beta + 1 + np.sqrt(beta ** 2 + 14 * beta + 1)))
    return optimal / np.sqrt(median)


@pytest.mark.parametrize('beta', [0.05, 0.25, 0.5, 0.75, 1.0])
def test_gavish_donoho_coefficient_matches_closed_form(beta):
    # the cubic is their fit of the exact curve; its error is below 0.01 on (0, 1]
    assert gavish_donoho_omega(beta) == pytest.approx(_omega_closed_form(beta), abs=0.01)
    if beta == 1.0:
        assert _omega_closed_form(1.0) == pytest.approx(2.858, abs=1e-3)


def test_optimal_rank_recovers_low_rank_signal_in_noise():
    rng = np.random.default_rng(4)
    n, length, true_rank = 40, 400, 4
    signal = rng.standard_normal((length, true_rank)) @ rng.standard_normal((true_rank, n))
    x = 3.0 * signal + rng.standard_normal((length, n))
    model = ADMD(rank='optimal', standardize=False, stabilize=False).fit(x, 1.0)
    sigma = np.linalg.svd(x[:-1].T, compute_uv=False)            # the regressor X (n, m-1)
    beta = n / (length - 1)
    expected = np.count_nonzero(sigma > _omega_closed_form(beta) * np.median(sigma))
    assert expected == true_rank
    assert model.rank == expected
    assert ADMD(standardize=False).fit(x, 1.0).rank == n         # the pinv rule keeps all


def _truncated_dmd_eigenvalues(x, r):
    """Eigenvalues of the rank-r exact DMD of snapshots x (T, n), computed directly."""
    before, after = x[:-1].T, x[1:].T
    u, s, vh = np.linalg.svd(before, full_matrices=False)
    reduced = u[:, :r].T @ after @ vh[:r].T / s[:r]
    return np.linalg.eigvals(reduced)


def test_energy_fraction_and_fixed_rank_against_direct_truncation():
    rng = np.random.default_rng(5)
    x = _noisy_waves(rng, 300, n=8)
    sigma = np.linalg.svd(x[:-1].T, compute_uv=False)
    energy = np.cumsum(sigma ** 2) / np.sum(sigma ** 2)
    for fraction in (0.9, 0.99, 0.999):
        expected = int(np.argmax(energy >= fraction)) + 1
        model = ADMD(rank=fraction, standardize=False, stabilize=False).fit(x, 0.5)
        assert model.rank == expected
    for rank in (3, 5):
        model = ADMD(rank=rank, standardize=False, stabilize=False).fit(x, 0.5)
        assert model.rank == rank
        np.testing.assert_allclose(np.sort_complex(model.eigenvalues),
                                   np.sort_complex(_truncated_dmd_eigenvalues(x, rank)),
                                   rtol=1e-9, atol=1e-12)
    assert ADMD(rank=50, standardize=False).fit(x, 0.5).rank == 8   # capped at the pinv rank


# --- ridge ---------------------------------------------------------------------------

def test_ridge_against_normal_equations():
    rng = np.random.default_rng(6)
    x = _noisy_waves(rng, 200, n=6, noise=0.2)
    before, after = x[:-1].T, x[1:].T
    ridge = 1e-3
    alpha = ridge * np.linalg.norm(before, 2) ** 2
    operator = after @ before.T @ np.linalg.inv(before @ before.T + alpha * np.eye(6))
    model = ADMD(ridge=ridge, standardize=False, stabilize=False).fit(x, 0.5)
    np.testing.assert_allclose(np.sort_complex(model.eigenvalues),
                               np.sort_complex(np.linalg.eigvals(operator)), rtol=1e-9)
    expected = np.empty((50, 6))
    state = x[-1]
    for j in range(50):
        state = operator @ state
        expected[j] = state
    forecast = model.forecast(50)
    np.testing.assert_allclose(forecast, expected, rtol=1e-8, atol=1e-8 * np.abs(x).max())
    plain = ADMD(standardize=False, stabilize=False).fit(x, 0.5).forecast(50)
    assert np.abs(plain - forecast).max() > 1e-3          # the ridge did change the fit


def test_ridge_with_derivatives_regresses_the_augmented_matrix():
    rng = np.random.default_rng(7)
    window = _noisy_waves(rng, 32 * 3 + 3)
    nde, nts, ridge = 2, 2, 1e-4
    history = history_length(nde, nts)
    z, mean, scale = _standardised(window, history)
    state = augment(z, 0.5, nde, nts)
    n = window.shape[1]
    derivatives = state[:, n:n * (nde + 1)]
    derivatives /= np.sqrt(np.mean(derivatives ** 2, axis=0))
    before, after = state[:-1].T, state[1:].T
    alpha = ridge * np.linalg.norm(before, 2) ** 2
    operator = after @ before.T @ np.linalg.inv(before @ before.T + alpha * np.eye(len(before)))
    model = ADMD(nde, nts, stabilize=False, ridge=ridge).fit(window, 0.5)
    # [X; D; S] has rank n (p + 1) = 16 of 20 rows (derivatives are lag combinations): the
    # normal equations add 4 zero eigenvalues, which the SVD basis never forms
    direct = np.linalg.eigvals(operator)
    direct = direct[np.argsort(np.abs(direct))]
    assert model.rank == 16 and np.abs(direct[:4]).max() < 1e-8
    np.testing.assert_allclose(np.sort_complex(model.eigenvalues), np.sort_complex(direct[4:]),
                               rtol=1e-7, atol=1e-9)
    future = [state[-1]]
    for _ in range(40):
        future.append(operator @ future[-1])
    expected = np.array(future[1:])[:, :n] * scale + mean
    np.testing.assert_allclose(model.forecast(40), expected, rtol=1e-7, atol=1e-7)


# --- shift stride ----------------------------------------------------------------------

def test_strided_augmentation_against_explicit_lag_matrix():
    rng = np.random.default_rng(8)
    x = rng.standard_normal((60, 3))
    nde, nts, stride, dt = 2, 3, 4, 0.25
    p = history_length(nde, nts, stride)
    assert p == 12
    assert history_length(4, 1, 3) == 5                  # derivatives need more history
    rows = []
    for k in range(p, 60):
        blocks = [x[k]]
        for order in (1, 2):
            stencil = backward_difference_stencil(order)
            blocks.append(sum(c * x[k - j] for j, c in enumerate(stencil)) / dt ** order)
        blocks += [x[k - j * stride] for j in range(1, nts + 1)]
        rows.append(np.concatenate(blocks))
    np.testing.assert_allclose(augment(x, dt, nde, nts, stride), np.array(rows), rtol=1e-12,
                               atol=1e-12)
    assert lag_coefficients(nde, nts, dt, stride).shape == (1 + nde + nts, p + 1)


def _least_squares_var(window, lags, steps):
    """Independent LS VAR on standardised data with the given lags, forecast recursively."""
    history = lags[-1]
    z, mean, scale = _standardised(window, history)
    rows = np.array([np.concatenate([z[k - lag] for lag in lags])
                     for k in range(history, len(z) - 1)])
    coefficients = np.linalg.lstsq(rows, z[history + 1:], rcond=None)[0]
    series = list(z)
    for _ in range(steps):
        k = len(series) - 1
        series.append(np.concatenate([series[k - lag] for lag in lags]) @ coefficients)
    return np.array(series[len(z):]) * scale + mean


@pytest.mark.parametrize('stride', [1, 2, 3])
def test_strided_delay_dmd_against_least_squares_var(stride):
    rng = np.random.default_rng(9)
    window = _noisy_waves(rng, 32 * 6 + 4 * stride, n=3)
    lags = np.arange(5) * stride
    model = ADMD(0, 4, stabilize=False, shift_stride=stride).fit(window, 0.5)
    assert model.history == 4 * stride
    forecast = model.forecast(40)
    var = _least_squares_var(window, lags, 40)
    # the first step is the VAR's one-step regression for every stride
    np.testing.assert_allclose(forecast[0], var[0], rtol=1e-9, atol=1e-9)
    if stride == 1:
        # companion form: the shifted rows are regressed exactly, so every step agrees
        np.testing.assert_allclose(forecast, var, rtol=1e-8, atol=1e-8)
    else:
        # the state lacks x_{k+1-js}: DMD regresses it, the VAR uses the observed sample
        assert np.abs(forecast[1:] - var[1:]).max() > 1e-3


def test_stride_with_known_linear_system_recovers_eigenvalues_and_forecast():
    rng = np.random.default_rng(10)
    matrix = _rotation_system(rng, [0.99, 0.97], [0.2, 0.7])
    x = _simulate(matrix, rng.standard_normal(4), 200 + 100)
    model = ADMD(0, 3, stabilize=False, standardize=False, shift_stride=3).fit(x[:200], 0.1)
    assert model.rank == 4             # x_{k-3j} = A^{-3j} x_k: the delay rows add no rank
    np.testing.assert_allclose(np.sort_complex(model.eigenvalues),
                               np.sort_complex(np.linalg.eigvals(matrix)), atol=1e-9)
    np.testing.assert_allclose(model.forecast(100), x[200:], atol=1e-8 * np.abs(x).max())


def test_delay_equivalence_disabled_where_the_identity_fails():
    rng = np.random.default_rng(11)
    window = _noisy_waves(rng, 32 * 6 + 9)
    cases = ({'shift_stride': 3}, {'rank': 12}, {'ridge': 1e-6}, {'rank': 'optimal'})
    for options in cases:
        default = ADMD(2, 2, stabilize=False, **options).fit(window, 0.5).forecast(64)
        paper = ADMD(2, 2, stabilize=False, delay_equivalent=False, **options)
        np.testing.assert_array_equal(default, paper.fit(window, 0.5).forecast(64))
    # the identity really fails there: the strided pure-delay model is a different forecast
    augmented = ADMD(2, 2, stabilize=False, shift_stride=3).fit(window, 0.5).forecast(64)
    delay = ADMD(0, 2, stabilize=False, shift_stride=3).fit(window[3:], 0.5).forecast(64)
    assert np.abs(augmented - delay).max() > 1e-3


# --- batch, long windows and validation ------------------------------------------------

@pytest.mark.parametrize('options', [
    {'stabilize': 'clip'}, {'stabilize': 'clip', 'max_growth': 1.3}, {'stabilize': 'none'},
    {'rank': 'optimal'}, {'rank': 0.99}, {'rank': 7}, {'ridge': 1e-5},
    {'shift_stride': 2}, {'shift_stride': 3, 'stabilize': 'clip', 'ridge': 1e-6},
])
def test_batch_equals_single_window_fits_for_every_option(options):
    rng = np.random.default_rng(12)
    length = 32 * 3 + history_length(2, 2, options.get('shift_stride', 1))
    windows = np.stack([_noisy_waves(rng, length, n=5) for _ in range(5)])
    windows[2, :, 1] = 4.0                               # a constant channel in the batch
    for nde, nts in ((2, 2), (0, 2)):
        batch = forecast_windows(windows[:, -(32 * 3 + history_length(nde, nts, options.get(
            'shift_stride', 1))):], 0.5, 64, nde, nts, **options)
        for window, forecast in zip(windows, batch):
            model = ADMD(nde, nts, **options)
            single = model.fit(window[-(32 * 3 + model.history):], 0.5).forecast(64)
            np.testing.assert_allclose(forecast, single, rtol=1e-10, atol=1e-10)


def test_long_training_windows_of_64_waves():
    rng = np.random.default_rng(13)
    length = 32 * 64 + history_length(0, 16, 2)
    windows = np.stack([_noisy_waves(rng, length, n=11) for _ in range(3)])
    for nde, nts, stride in ((4, 2, 1), (0, 16, 2)):
        history = history_length(nde, nts, stride)
        batch = forecast_windows(windows[:, -(32 * 64 + history):], 0.5, 128, nde, nts,
                                 stabilize='clip', shift_stride=stride)
        assert batch.shape == (3, 128, 11) and np.isfinite(batch).all()
        single = ADMD(nde, nts, stabilize='clip', shift_stride=stride).fit(
            windows[0, -(32 * 64 + history):], 0.5).forecast(128)
        np.testing.assert_allclose(batch[0], single, rtol=1e-10, atol=1e-10)


@pytest.mark.parametrize('options,message', [
    ({'stabilize': 'damp'}, 'stabilize'),
    ({'stabilize': 1}, 'stabilize'),
    ({'max_growth': 2.0}, 'max_growth applies only'),
    ({'stabilize': False, 'max_growth': 2.0}, 'max_growth applies only'),
    ({'stabilize': 'clip', 'max_growth': 0.5}, 'max_growth must'),
    ({'stabilize': 'clip', 'max_growth': np.nan}, 'max_growth must'),
    ({'stabilize': 'clip', 'max_growth': '2'}, 'max_growth must'),
    ({'rank': 0}, 'positive integer'),
    ({'rank': 1.0}, 'energy fraction'),
    ({'rank': -0.5}, 'energy fraction'),
    ({'rank': True}, 'rank must be'),
    ({'rank': 'gavish'}, 'rank must be'),
    ({'ridge': -1e-3}, 'ridge'),
    ({'ridge': np.inf}, 'ridge'),
    ({'ridge': None}, 'ridge'),
    ({'shift_stride': 0}, 'shift_stride'),
    ({'shift_stride': 1.5}, 'shift_stride'),
    ({'shift_stride': True}, 'shift_stride'),
])
def test_bad_options_raise_in_the_constructor(options, message):
    with pytest.raises(ValueError, match=message):
        ADMD(2, 2, **options)
    with pytest.raises(ValueError, match=message):
        forecast_windows(np.zeros((1, 40, 2)), 0.5, 4, 2, 2, **options)


def test_stride_lengthens_the_required_window():
    model = ADMD(0, 8, shift_stride=4)
    assert model.history == 32
    with pytest.raises(ValueError, match='at least 34'):
        model.fit(np.random.default_rng(0).standard_normal((33, 2)), 0.5)
    assert 'shift_stride=4' in repr(model) and "stabilize='paper'" in repr(model)
