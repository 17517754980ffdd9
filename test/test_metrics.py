# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""The four metrics on hand-computed cases and limiting cases."""
import numpy as np
import pytest

from ship_dmd_forecast.metrics import aam, all_metrics, nammae, nrmse, pearson_r

# Hand-computed case: forecast x = [1, 2, 3], truth y = [1, 2, 4].
X = np.array([[1.0], [2.0], [3.0]])
Y = np.array([[1.0], [2.0], [4.0]])
SIGMA_Y = np.sqrt(42.0 / 27.0)       # population deviation: mean 7/3, squares 16/9, 1/9, 25/9


def test_nrmse_hand_computed():
    # errors 0, 0, 1 -> rms sqrt(1/3)
    assert nrmse(X, Y)[0] == pytest.approx(np.sqrt(1.0 / 3.0) / SIGMA_Y, rel=1e-12)


def test_pearson_hand_computed():
    # dx = -1, 0, 1; dy = -4/3, -1/3, 5/3: sum dx dy = 3, sum dx^2 = 2, sum dy^2 = 42/9
    assert pearson_r(X, Y)[0] == pytest.approx(3.0 / np.sqrt(2.0 * 42.0 / 9.0), rel=1e-12)


def test_nammae_hand_computed():
    # |min x - min y| = 0, |max x - max y| = 1
    assert nammae(X, Y)[0] == pytest.approx(1.0 / (2.0 * SIGMA_Y), rel=1e-12)


def test_aam_hand_computed():
    # samples 1 and 2 have x = y (alpha = 0); sample 3: d = 5, |x + y| = 7
    alpha3 = np.arccos(7.0 / (np.sqrt(2.0) * 5.0))
    weights = np.sqrt(2.0) + np.sqrt(8.0) + 5.0
    assert aam(X, Y)[0] == pytest.approx(1.0 - 4.0 / np.pi * 5.0 * alpha3 / weights, rel=1e-12)


def test_perfect_forecast():
    truth = np.random.default_rng(0).standard_normal((3, 50, 4))
    scores = all_metrics(truth, truth)
    np.testing.assert_allclose(scores['nrmse'], 0.0, atol=1e-15)
    np.testing.assert_allclose(scores['r'], 1.0, rtol=1e-12)
    np.testing.assert_allclose(scores['aam'], 1.0, rtol=1e-7)
    np.testing.assert_allclose(scores['nammae'], 0.0, atol=1e-15)
    assert scores['nrmse'].shape == (3, 4)


def test_sign_flipped_forecast():
    t = np.linspace(0, 4 * np.pi, 200, endpoint=False)
    truth = np.column_stack([np.sin(t), np.cos(2 * t)])     # zero mean over whole periods
    flipped = -truth
    np.testing.assert_allclose(pearson_r(flipped, truth), -1.0, rtol=1e-12)
    np.testing.assert_allclose(aam(flipped, truth), -1.0, rtol=1e-7)
    np.testing.assert_allclose(nrmse(flipped, truth), 2.0, rtol=1e-12)
    # min and max swap: |(-1) - (-1)| ... symmetric signals give zero NAMMAE
    np.testing.assert_allclose(nammae(flipped, truth), 0.0, atol=1e-12)


def test_zero_forecast_has_zero_aam():
    truth = np.random.default_rng(1).standard_normal((40, 3))
    np.testing.assert_allclose(aam(np.zeros_like(truth), truth), 0.0, atol=1e-12)


def test_constant_truth_conventions():
    truth = np.full((10, 2), 3.0)
    forecast = truth.copy()
    forecast[:, 1] += np.linspace(0, 1, 10)
    np.testing.assert_array_equal(nrmse(forecast, truth), [0.0, np.inf])
    np.testing.assert_array_equal(nammae(forecast, truth), [0.0, np.inf])
    assert np.all(np.isnan(pearson_r(forecast, truth)))
    assert np.all(np.isfinite(aam(forecast, truth)))


def test_rescaled_constant_forecast_has_undefined_r():
    truth = np.random.default_rng(2).standard_normal((30, 1))
    # a constant of 270 carrying spread at the level of its rounding (1e-15 relative)
    constant = 270.0 + 270.0 * 1e-15 * np.sin(np.arange(30.0))[:, None]
    assert np.ptp(constant) > 0
    assert np.isnan(pearson_r(constant, truth)[0])
    assert np.isfinite(pearson_r(truth + 1e-9, truth)[0])


def test_shape_errors():
    with pytest.raises(ValueError, match='differs'):
        nrmse(np.zeros((5, 2)), np.zeros((5, 3)))
    with pytest.raises(ValueError, match='m >= 2'):
        aam(np.zeros((1, 2)), np.zeros((1, 2)))
