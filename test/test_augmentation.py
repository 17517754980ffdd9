# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""Backward-difference stencils and the augmented state against independent constructions."""
from fractions import Fraction

import numpy as np
import pytest

from ship_dmd_forecast.augmentation import (augment, backward_difference_stencil,
                                            history_length, lag_coefficients, lagged_windows)

# Second-order backward stencils, Fornberg (1988), Math. Comp. 51(184), table 3 (unit step).
FORNBERG_BACKWARD = {
    1: [Fraction(3, 2), -2, Fraction(1, 2)],
    2: [2, -5, 4, -1],
    3: [Fraction(5, 2), -9, 12, -7, Fraction(3, 2)],
    4: [3, -14, 26, -24, 11, -2],
}


@pytest.mark.parametrize('order', [1, 2, 3, 4])
def test_stencil_matches_published_table(order):
    expected = np.array([float(c) for c in FORNBERG_BACKWARD[order]])
    np.testing.assert_allclose(backward_difference_stencil(order), expected, atol=1e-12)


@pytest.mark.parametrize('order', [1, 2, 3, 4])
def test_stencil_exact_on_polynomials_up_to_its_accuracy(order):
    rng = np.random.default_rng(order)
    dt = 0.37
    t0 = 1.9
    offsets = -dt * np.arange(order + 2)
    stencil = backward_difference_stencil(order) / dt ** order
    # Second-order accuracy: exact for every polynomial of degree <= order + 1.
    for degree in range(order + 2):
        poly = np.polynomial.Polynomial(rng.standard_normal(degree + 1))
        exact = poly.deriv(order)(t0) if degree >= order else 0.0
        approx = stencil @ poly(t0 + offsets)
        assert approx == pytest.approx(exact, rel=1e-9, abs=1e-9)
    # ... and not for degree order + 2 (the leading error term is then nonzero).
    poly = np.polynomial.Polynomial([0.0] * (order + 2) + [1.0])
    assert abs(stencil @ poly(t0 + offsets) - poly.deriv(order)(t0)) > 1e-6


def test_history_length_and_validation():
    assert history_length(0, 0) == 0
    assert history_length(2, 2) == 3
    assert history_length(4, 2) == 5
    assert history_length(0, 16) == 16
    assert history_length(1, 16) == 16
    for nde, nts in ((5, 0), (-1, 0), (0, 17), (1.5, 0), (True, 0)):
        with pytest.raises(ValueError):
            history_length(nde, nts)


def test_lagged_windows_layout():
    x = np.arange(24.0).reshape(8, 3)
    view = lagged_windows(x, 2)
    assert view.shape == (6, 3, 3)
    for k in range(6):
        for j in range(3):
            np.testing.assert_array_equal(view[k, j], x[k + 2 - j])


@pytest.mark.parametrize('nde,nts', [(0, 0), (2, 0), (0, 3), (2, 2), (4, 2), (3, 5)])
def test_augment_equals_naive_construction(nde, nts):
    rng = np.random.default_rng(10 * nde + nts)
    dt = 0.25
    x = rng.standard_normal((40, 3))
    p = history_length(nde, nts)
    z = augment(x, dt, nde, nts)
    assert z.shape == (40 - p, 3 * (1 + nde + nts))
    for row, k in enumerate(range(p, 40)):
        blocks = [x[k]]
        for order in range(1, nde + 1):
            c = [float(v) for v in FORNBERG_BACKWARD[order]]
            blocks.append(sum(c[j] * x[k - j] for j in range(order + 2)) / dt ** order)
        blocks.extend(x[k - s] for s in range(1, nts + 1))
        np.testing.assert_allclose(z[row], np.concatenate(blocks), rtol=1e-12, atol=1e-12)


def test_augment_batch_axes():
    rng = np.random.default_rng(3)
    x = rng.standard_normal((4, 30, 2))
    batch = augment(x, 0.1, 2, 3)
    for b in range(4):
        np.testing.assert_allclose(batch[b], augment(x[b], 0.1, 2, 3), rtol=0, atol=0)


def test_lag_coefficients_rows():
    c = lag_coefficients(1, 2, 0.5)
    np.testing.assert_allclose(c, [[1, 0, 0], [3.0, -4.0, 1.0], [0, 1, 0], [0, 0, 1]])
