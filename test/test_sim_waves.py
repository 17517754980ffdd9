# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""Linear wave fields checked against closed forms and independent numerical derivatives."""
import math

import numpy as np
import pytest
from scipy.integrate import quad

from ship_dmd_forecast.simulation.waves import (
    encounter_frequency, G_STANDARD, IrregularWave, jonswap_spectrum, jonswap_wave,
    RegularWave)


def test_deep_water_dispersion_and_from_length():
    """Deep-water dispersion and the length constructor match closed forms."""
    w = RegularWave(2.0, 0.8, 0.3)
    # Deep water: omega^2 = g k, exact up to rounding.
    assert w.k == pytest.approx(0.8 ** 2 / G_STANDARD, rel=1e-14)
    assert w.amplitude == 1.0
    assert w.length == pytest.approx(2.0 * math.pi * G_STANDARD / 0.64, rel=1e-14)
    r = RegularWave.from_length(3.0, 142.0, 0.0)
    assert r.k == pytest.approx(2.0 * math.pi / 142.0, rel=1e-14)
    assert r.omega == pytest.approx(math.sqrt(G_STANDARD * 2.0 * math.pi / 142.0), rel=1e-14)


@pytest.mark.parametrize('depth', [2.0, 10.0, 60.0])
def test_finite_depth_dispersion(depth):
    """The finite-depth wave number satisfies the dispersion relation."""
    w = RegularWave(1.0, 1.0, 0.0, depth=depth)
    # Newton solution must satisfy omega^2 = g k tanh(k h) to rounding.
    assert G_STANDARD * w.k * math.tanh(w.k * depth) == pytest.approx(1.0, rel=1e-12)
    # Finite depth shortens the wave: k above the deep-water value.
    assert w.k > 1.0 / G_STANDARD
    back = RegularWave.from_length(1.0, w.length, 0.0, depth=depth)
    assert back.omega == pytest.approx(1.0, rel=1e-12)


def test_elevation_matches_closed_form_and_broadcasts():
    """Elevation equals the Airy closed form and broadcasts its inputs."""
    b = math.radians(300.0)
    w = RegularWave(4.0, 0.683, b, phase_rad=0.7)
    rng = np.random.default_rng(0)
    t = rng.uniform(0, 500, (5, 1))
    x = rng.uniform(-300, 300, (1, 4))
    y = rng.uniform(-300, 300, (5, 4))
    k = 0.683 ** 2 / G_STANDARD
    ref = 2.0 * np.cos(k * (x * math.cos(b) + y * math.sin(b)) - 0.683 * t + 0.7)
    eta = w.elevation(t, x, y)
    assert eta.shape == (5, 4)
    np.testing.assert_allclose(eta, ref, rtol=0, atol=1e-12)
    assert isinstance(w.elevation(0.0, 0.0, 0.0), float)


def test_slope_matches_finite_difference():
    """Slopes equal central differences of the elevation."""
    w = jonswap_wave(7.0, 9.2, 3.3, 1.1, seed=3, n_components=64)
    t, x, y, h = 12.3, 40.0, -25.0, 1e-3
    sx, sy = w.slope(t, x, y)
    fdx = (w.elevation(t, x + h, y) - w.elevation(t, x - h, y)) / (2 * h)
    fdy = (w.elevation(t, x, y + h) - w.elevation(t, x, y - h)) / (2 * h)
    # Central difference error ~ h^2 k^3 a ~ 1e-6 * 0.3 * 1: 1e-6 absolute is ample.
    assert sx == pytest.approx(fdx, abs=1e-6)
    assert sy == pytest.approx(fdy, abs=1e-6)


def test_orbital_velocity_decay_and_kinematics():
    """Orbital velocity decays as exp(kz) and meets the surface condition."""
    w = RegularWave(2.0, 0.9, 0.4, phase_rad=0.2)
    t, x, y = 3.0, 10.0, 5.0
    k = w.k
    # Exponential decay e^{kz} of the speed magnitude in deep water (closed form).
    u0 = np.array(w.orbital_velocity(t, x, y, 0.0))
    for z in (-1.0, -10.0, -40.0):
        uz = np.array(w.orbital_velocity(t, x, y, z))
        np.testing.assert_allclose(uz, u0 * math.exp(k * z), rtol=1e-12, atol=1e-15)
    # Kinematic surface condition: u_z(z=0) = d eta / dt (central difference, error ~1e-7).
    h = 1e-3
    deta = (w.elevation(t + h, x, y) - w.elevation(t - h, x, y)) / (2 * h)
    assert u0[2] == pytest.approx(deta, abs=1e-6)
    # Horizontal velocity points along the heading; amplitude a omega at the crest.
    assert u0[1] / u0[0] == pytest.approx(math.tan(0.4), rel=1e-12)
    crest_t = (k * (x * math.cos(0.4) + y * math.sin(0.4)) + 0.2) / 0.9
    uc = w.orbital_velocity(crest_t, x, y, 0.0)
    assert math.hypot(uc[0], uc[1]) == pytest.approx(1.0 * 0.9, rel=1e-12)


@pytest.mark.parametrize('depth', [math.inf, 15.0])
def test_orbital_velocity_is_divergence_free(depth):
    """The orbital velocity field is incompressible."""
    # Incompressibility du_x/dx + du_y/dy + du_z/dz = 0, checked by central differences.
    w = jonswap_wave(3.0, 7.0, 1.0, 2.0, seed=5, n_components=16, depth=depth)
    t, x, y, z, h = 4.0, 3.0, -2.0, -4.0, 1e-3
    dux = (w.orbital_velocity(t, x + h, y, z)[0] - w.orbital_velocity(t, x - h, y, z)[0])
    duy = (w.orbital_velocity(t, x, y + h, z)[1] - w.orbital_velocity(t, x, y - h, z)[1])
    duz = (w.orbital_velocity(t, x, y, z + h)[2] - w.orbital_velocity(t, x, y, z - h)[2])
    scale = abs(dux) + abs(duy) + abs(duz)
    assert abs(dux + duy + duz) <= 1e-5 * scale + 1e-12


def test_orbital_velocity_rejects_points_above_surface():
    """Points outside the water column raise ValueError."""
    with pytest.raises(ValueError):
        RegularWave(1.0, 1.0, 0.0).orbital_velocity(0.0, 0.0, 0.0, 0.5)
    with pytest.raises(ValueError):
        RegularWave(1.0, 1.0, 0.0, depth=5.0).orbital_velocity(0.0, 0.0, 0.0, -6.0)


def test_bad_inputs_raise():
    """Non-physical wave parameters raise ValueError."""
    for args in ((-1.0, 1.0, 0.0), (1.0, 0.0, 0.0), (1.0, math.nan, 0.0)):
        with pytest.raises(ValueError):
            RegularWave(*args)
    with pytest.raises(ValueError):
        jonswap_wave(0.0, 9.2, 3.3, 0.0, seed=1)
    with pytest.raises(ValueError):
        jonswap_wave(7.0, 9.2, 0.5, 0.0, seed=1)
    with pytest.raises(ValueError):
        IrregularWave([1.0, 2.0], [1.0], [0.0], 0.0)


@pytest.mark.parametrize('gamma', [1.0, 3.3, 7.0])
def test_jonswap_spectrum_shape(gamma):
    """JONSWAP integrates to Hs^2/16 and peaks at 2 pi / Tp."""
    hs, tp = 7.0, 9.2
    wp = 2.0 * math.pi / tp
    m0 = quad(lambda w: jonswap_spectrum(w, hs, tp, gamma), 0.05, 30.0, limit=400)[0]
    # DNV-RP-C205 states A_gamma = 1 - 0.287 ln(gamma) is approximate; the normalisation
    # holds to about 1 % over gamma 1..7 (exact Pierson-Moskowitz for gamma = 1).
    assert 4.0 * math.sqrt(m0) == pytest.approx(hs, rel=0.015)
    grid = np.linspace(0.3, 2.0, 17001)
    assert grid[np.argmax(jonswap_spectrum(grid, hs, tp, gamma))] == pytest.approx(wp, abs=2e-4)
    if gamma == 1.0:
        # Pierson-Moskowitz closed form at the peak: 5/16 Hs^2 / wp e^{-5/4}.
        assert jonswap_spectrum(wp, hs, tp, 1.0) == pytest.approx(
            5.0 / 16.0 * hs ** 2 / wp * math.exp(-1.25), rel=1e-12)


def test_jonswap_wave_components_and_realised_hs():
    """Drawn components have exact Hs and a 3 h record matches it."""
    w = jonswap_wave(7.0, 9.2, 3.3, math.radians(300.0), seed=11, n_components=200)
    wp = 2.0 * math.pi / 9.2
    # Exact rescaling: 4 sqrt(sum a^2/2) = Hs to rounding.
    assert w.significant_height() == pytest.approx(7.0, rel=1e-12)
    # One frequency per equal bin of [0.5 wp, 4 wp], not on a regular grid.
    edges = np.linspace(0.5 * wp, 4.0 * wp, 201)
    assert np.all((w.omegas >= edges[:-1]) & (w.omegas <= edges[1:]))
    assert np.std(np.diff(w.omegas)) > 0.1 * np.mean(np.diff(w.omegas))
    # A 3-hour record: sampling error of the variance of a Gaussian sea with ~1000 wave
    # groups is a few per cent on m0, so about 1.5 % on Hs; 3 % is the stated tolerance.
    t = np.arange(0.0, 10800.0, 0.25)
    eta = w.elevation(t, 30.0, -10.0)
    assert 4.0 * np.std(eta) == pytest.approx(7.0, rel=0.03)
    assert abs(np.mean(eta)) < 0.05 * 7.0


def test_jonswap_wave_determinism():
    """The same seed draws the same sea; another seed differs."""
    a = jonswap_wave(7.0, 9.2, 3.3, 0.5, seed=2, n_components=50)
    b = jonswap_wave(7.0, 9.2, 3.3, 0.5, seed=2, n_components=50)
    c = jonswap_wave(7.0, 9.2, 3.3, 0.5, seed=3, n_components=50)
    np.testing.assert_array_equal(a.omegas, b.omegas)
    np.testing.assert_array_equal(a.phases, b.phases)
    assert not np.array_equal(a.phases, c.phases)


def test_encounter_frequency_stern_quartering():
    """Encounter frequency matches closed forms at Fr 0.33, 60 deg off the stern."""
    # Fr 0.33 on Lpp 142 m, waves 60 deg off the stern (mu = 60 deg, 0 = following).
    u = 0.33 * math.sqrt(G_STANDARD * 142.0)
    mu = math.radians(60.0)
    wp = 2.0 * math.pi / 9.2
    we = encounter_frequency(wp, u, mu)
    assert we == pytest.approx(wp - wp ** 2 * u * math.cos(mu) / G_STANDARD, rel=1e-14)
    assert we == pytest.approx(0.390, abs=0.001)
    grid = np.linspace(0.1, 3.0, 29001)
    # Closed-form maximum g / (4 U cos mu) at omega = g / (2 U cos mu).
    assert encounter_frequency(grid, u, mu).max() == pytest.approx(
        G_STANDARD / (4.0 * u * math.cos(mu)), rel=1e-6)
    # Waves faster than g / (U cos mu) overtake the ship: negative encounter frequency.
    assert encounter_frequency(1.7, u, mu) < 0.0 < encounter_frequency(1.5, u, mu)
