# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
5415M hull, hydrostatics and the committed BEM tables.

The tables are computed by ``make hydro`` (capytaine, a data-generation extra) and committed;
these tests only read them, so they run without capytaine. The closed-form check runs on the
committed hemisphere table that the same command computes with the same solver settings.
"""
import json
import math

import numpy as np
import pytest

from ship_dmd_forecast.simulation import bem, dtmb5415m
from ship_dmd_forecast.simulation import hydrostatics as hs
from ship_dmd_forecast.simulation.waves import G_STANDARD, jonswap_wave

RHO = 1025.0


@pytest.fixture(scope='module')
def table():
    """Return the committed 5415M table."""
    return bem.BemTable()


@pytest.fixture(scope='module')
def hemisphere():
    """Return the committed hemisphere table."""
    return json.loads(bem.HEMISPHERE_PATH.read_text())


def test_hull_hydrostatics_are_consistent():
    """KM = KB + BM from the hull puts GM = KM - KG at the SIMMAN 1.95 m (within 1 %)."""
    h = hs.hull()
    assert h['km'] == pytest.approx(h['kb'] + h['bm'], rel=1e-12)
    assert h['gm'] == pytest.approx(h['km'] - h['kg'], rel=1e-12)
    assert h['gm'] == pytest.approx(1.95, rel=0.01)
    assert h['volume'] == pytest.approx(0.507 * 142.0 * 19.06 * 6.15, rel=1e-3)
    # Morrish's KB = T (5/6 - CB / (3 CWP)) (e.g. Rawson & Tupper 2001) within 3 %.
    assert h['kb'] == pytest.approx(6.15 * (5.0 / 6.0 - 0.507 / (3.0 * h['cwp'])), rel=0.03)
    # A finer integration gives the same hydrostatics.
    fine = hs._form(h['nw'], 401)
    for key in ('volume', 'kb', 'bm'):
        assert fine[key] == pytest.approx(h[key], rel=2e-3)


def test_panel_mesh_matches_the_hull(table):
    """The panel mesh's volume and KB agree with the sections; the table used that mesh."""
    h = hs.hull()
    vertices, faces = hs.panel_mesh(**bem.MESH)
    mesh = hs.mesh_hydrostatics(vertices, faces)
    assert mesh['volume'] == pytest.approx(h['volume'], rel=0.005)
    assert mesh['kb'] == pytest.approx(h['kb'], rel=0.01)
    hyd = table.data['hydrostatics']
    # capytaine splits the slightly non-planar quads differently: 0.03 %
    assert hyd['mesh_volume_m3'] == pytest.approx(mesh['volume'], rel=1e-3)
    assert hyd['mesh_kb_m'] == pytest.approx(h['kb'], rel=0.01)
    assert hyd['mesh_bm_m'] == pytest.approx(h['bm'], rel=0.01)
    assert hyd['gm_m'] == pytest.approx(h['gm'], rel=1e-6)
    stiffness = np.asarray(hyd['stiffness'])
    assert stiffness[2, 2] == pytest.approx(h['c33'], rel=0.01)
    assert stiffness[3, 3] == pytest.approx(h['c44'], rel=0.01)
    assert stiffness[4, 4] == pytest.approx(h['c55'], rel=0.01)


def test_table_matches_the_code(table):
    """The committed table was computed with this module's frequencies, headings and mesh."""
    d = table.data
    assert d['capytaine_version'] == '3.0.0'
    np.testing.assert_allclose(d['omega_rad_s'], bem.OMEGAS, rtol=1e-6)
    np.testing.assert_allclose(d['heading_deg'], bem.HEADINGS_DEG)
    assert {k: d['mesh'][k] for k in bem.MESH} == bem.MESH
    assert d['rho'] == RHO
    cog = hs.KG - hs.DRAUGHT
    np.testing.assert_allclose(d['rotation_center_m'], [0.0, 0.0, cog], atol=1e-6)


def test_hemisphere_closed_forms(hemisphere):
    """
    Capytaine on a floating hemisphere against exact limits (the solver check).

    Infinite-frequency heave and zero-frequency surge added mass are both ``rho pi a^3 / 3``
    (half the added mass of a whole sphere, ``rho 2 pi a^3 / 3``, by the image method); the
    Haskind relation ties heave damping to heave excitation. 1600 hull panels give about
    2 % (the error falls with the panel size; 576 panels gave 2.6 to 3.5 %).
    """
    a, rho, g = hemisphere['radius_m'], hemisphere['rho'], hemisphere['g']
    exact = rho * math.pi * a ** 3 / 3.0
    assert hemisphere['a33_infinite'] == pytest.approx(exact, rel=0.025)
    assert hemisphere['a11_zero'] == pytest.approx(exact, rel=0.025)
    assert hemisphere['mesh_volume_m3'] == pytest.approx(2.0 / 3.0 * math.pi * a ** 3,
                                                         rel=0.005)
    for w, b33, x3 in zip(hemisphere['omega_rad_s'], hemisphere['b33'], hemisphere['x3']):
        k = w * w / g
        haskind = w * k * abs(complex(*x3)) ** 2 / (2.0 * rho * g * g)
        assert b33 == pytest.approx(haskind, rel=0.025)
    # Heave added mass falls over ka 0.1 to 1.5, dipping below its infinite-frequency value
    # (Hulme 1982, fig. 1), and damping is positive.
    a33 = np.asarray(hemisphere['a33'])
    assert np.all(np.diff(a33[:5]) < 0.0)
    assert np.all(np.asarray(hemisphere['b33']) > 0.0)


def test_5415m_table_haskind_and_long_wave_limit(table):
    """Heave and roll damping agree with the excitation (Haskind); X3 -> rho g A_wp."""
    beta = np.radians(np.arange(0.0, 360.0, 15.0))
    for i, w in enumerate(table.omegas):
        if not 0.3 <= w <= 1.2:
            continue
        k = w * w / G_STANDARD
        x = table.excitation(np.full(beta.size, w), beta)
        for dof in (2, 3):
            integral = np.sum(np.abs(x[:, dof]) ** 2) * (beta[1] - beta[0])
            haskind = w * k / (4.0 * math.pi * RHO * G_STANDARD ** 2) * integral
            assert table.damping[i, dof, dof] == pytest.approx(haskind, rel=0.06), (w, dof)
    x3 = table.excitation([table.omegas[0]], math.pi)[0, 2]
    awp = hs.hull()['awp']
    assert abs(x3) == pytest.approx(RHO * G_STANDARD * awp, rel=0.02)


def test_radiation_interpolation(table):
    """Table values are returned on the grid; beyond it the limits are approached."""
    a, b = table.radiation(table.omegas)
    np.testing.assert_allclose(a, table.added_mass)
    np.testing.assert_allclose(b, table.damping)
    a_inf, b_inf = table.radiation([1e6])
    np.testing.assert_allclose(a_inf[0], table.added_mass_inf, rtol=1e-4, atol=1.0)
    assert np.max(np.abs(b_inf)) < 1e-4 * np.max(np.abs(table.damping))
    # Port-starboard symmetry: sway, roll and yaw excitation change sign with the heading.
    w = np.array([0.6])
    np.testing.assert_allclose(table.excitation(w, math.radians(300.0))[0],
                               table.excitation(w, math.radians(60.0))[0] * bem.MIRROR)


def test_strip_theory_against_bem(table):
    """
    Strip theory's constant heave added mass lies inside the BEM's range, not on it.

    BEM heave added mass falls from about 3.9 to 1.0 displacement masses over 0.05 to
    2 rad/s; the semicircle strip value is one constant. In the bag's sea strip theory
    overpredicts heave by 5 to 20 % and pitch by 15 to 35 % (the review found 10 to 20 %).
    """
    h = hs.hull()
    a33 = table.added_mass[:, 2, 2] / h['mass']
    assert a33.max() > 3.0 and a33.min() < 1.1
    strip_a33 = float(np.sum(RHO * math.pi * h['breadth'] ** 2 / 8.0 * h['dx'])) / h['mass']
    assert a33.min() < strip_a33 < a33.max()
    u0 = 0.33 * math.sqrt(G_STANDARD * 142.0)
    wp = 2.0 * math.pi / 9.2
    wave = jonswap_wave(7.0, 9.2, 3.3, math.radians(300.0), 5415, n_components=320,
                        omega_min=0.5 * wp, omega_max=6.0 * wp)
    tf = dtmb5415m._transfer_functions(wave, u0)
    strip = dtmb5415m._strip_transfer_functions(wave, u0, math.radians(300.0))

    def std(c):
        return math.sqrt(0.5 * float(np.sum(np.abs(c) ** 2)))
    assert 1.05 < std(strip['heave']) / std(tf['heave']) < 1.2
    assert 1.15 < std(strip['pitch']) / std(tf['pitch']) < 1.35
