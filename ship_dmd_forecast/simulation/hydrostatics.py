# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
The 5415M parametric hull: particulars, sections, hydrostatics and a panel mesh.

One hull serves the time-domain simulator (:mod:`.dtmb5415m`), its strip-theory reference
and the boundary-element table (:mod:`.bem`), so displacement, KB, BM, KM and GM are the same
numbers everywhere.

Particulars
-----------
SIMMAN 2014, 'US Navy combatant, 5415M' (full scale): Lpp 142 m, B 19.06 m, T 6.15 m,
volume 8424.4 m^3, CB 0.507, CM 0.821, GM 1.95 m, kxx 0.37 B, kzz 0.25 Lpp.

Loading
-------
* **KG = 7.55 m.** The vertical centre of gravity of the 5415 family's standard loading,
  KG = 0.162 m on the 1:46.6 model DTMB 5512 (Tokyo 2015 CFD workshop, test case 3;
  the same loading as the INSEAN 2340 model). 0.162 m x 46.6 = 7.55 m. The value is the
  one the simulator used before and the issue quotes; its primary document could not be
  consulted for this version (the SIMMAN 2008 DTMB 5512 page lists a COG-Z of 0.084 m
  without stating its datum), so treat KG as the least certain input of the loading.
* **GM = 1.95 m**, the SIMMAN 2014 value, so the metacentre must lie at KM = 9.50 m.
* **kxx = 0.37 B**, the SIMMAN value (INSEAN and IIHR quote 0.37 to 0.40 B for this family;
  the lower end is kept because it is the one stated for 5415M).

Hull form
---------
Sectional area ``A(x) = CM B T (1 - |2x/L|^na)``, ``na = CP / (1 - CP)``, ``CP = CB / CM``
(so the prismatic coefficient is met exactly), and waterline breadth
``b(x) = B (1 - |2x/L|^nw)``. Each section is a Lame curve (superellipse)
``|2y / b|^p + |z / T|^p = 1`` whose exponent ``p(x)`` gives the section area ``A(x)``; the
draught is ``T`` at every station (keel line straight, stem and stern post vertical).
The waterline exponent ``nw`` is **solved so that KM = KB + BM = KG + GM = 9.50 m** (the
choice of Section 'Loading'): it gives ``CWP = nw / (nw + 1)`` = 0.76, close to the real
5415's full waterline aft (the fore-aft symmetric parametric waterline cannot have a transom,
so the same fullness is spread over both ends). KB comes from the section centroids, BM from
the waterplane inertia ``int b^3 / 12 dx`` over the volume (e.g. Rawson & Tupper 2001, *Basic
Ship Theory*, 5th ed., ch. 4). The displaced volume ``CB L B T`` of the rounded particulars is
8439 m^3, 0.2 % above SIMMAN's 8424.4 m^3; the hull's own volume is used for the mass, so the
ship floats at its design draught.

"""
import math

import numpy as np
from scipy.optimize import brentq
from scipy.special import gammaln

from .waves import G_STANDARD

RHO = 1025.0
"""Sea-water density [kg/m^3]."""

# SIMMAN 2014, 'US Navy combatant, 5415M' (full scale).
LPP = 142.0
BWL = 19.06
DRAUGHT = 6.15
VOLUME_SIMMAN = 8424.4
CB = 0.507
CM = 0.821
GM = 1.95
KXX_B = 0.37
KZZ_L = 0.25
# Tokyo 2015 CFD workshop, DTMB 5512: KG 0.162 m at scale 1:46.6 (see the module docstring).
KG = 0.162 * 46.6
KM_TARGET = KG + GM

N_STATIONS = 81
_N_GAUSS = 48


def superellipse_area_coefficient(p):
    """
    Area coefficient ``A / (b T)`` of a Lame-curve section of exponent ``p``.

    Parameters
    ----------
    p : float
        Exponent [-], positive (2 is an ellipse, large values a rectangle).

    Returns
    -------
    float
        ``Gamma(1 + 1/p)^2 / Gamma(1 + 2/p)`` [-].

    """
    return math.exp(2.0 * gammaln(1.0 + 1.0 / p) - gammaln(1.0 + 2.0 / p))


def _section_exponent(sigma):
    """Return the Lame exponent whose area coefficient is ``sigma`` (0.05 < sigma < 0.999)."""
    sigma = min(max(float(sigma), 0.05), 0.999)
    return brentq(lambda p: superellipse_area_coefficient(p) - sigma, 0.05, 2000.0,
                  xtol=1e-12)


def _sections(x, nw, na):
    """Section area [m^2], waterline breadth [m], area coefficient, Lame exponent at ``x`` [m]."""
    s = np.abs(2.0 * x / LPP)
    area = CM * BWL * DRAUGHT * (1.0 - s ** na)
    breadth = BWL * (1.0 - s ** nw)
    with np.errstate(invalid='ignore', divide='ignore'):
        sigma = np.where(breadth > 1e-9, area / (np.maximum(breadth, 1e-12) * DRAUGHT),
                         CM * na / nw)
    return area, breadth, sigma, np.array([_section_exponent(v) for v in sigma])


def _form(nw, n_stations=N_STATIONS):
    """Sections and integrals of the hull with waterline exponent ``nw``."""
    cp = CB / CM
    na = cp / (1.0 - cp)
    x = np.linspace(-0.5 * LPP, 0.5 * LPP, n_stations)
    area, breadth, sigma, p = _sections(x, nw, na)
    # Section centroid depth below the waterline: int y(z) z dz / int y(z) dz on the Lame
    # curve y = (b/2)(1 - (z/T)^p)^(1/p), by Gauss-Legendre quadrature in z/T.
    zeta, wq = np.polynomial.legendre.leggauss(_N_GAUSS)
    zeta, wq = 0.5 * (zeta + 1.0), 0.5 * wq
    shape = (1.0 - zeta[None, :] ** p[:, None]) ** (1.0 / p[:, None])
    depth = DRAUGHT * (shape @ (wq * zeta)) / (shape @ wq)
    dx = np.full(n_stations, LPP / (n_stations - 1))
    dx[0] = dx[-1] = 0.5 * dx[0]
    volume = float(np.sum(area * dx))
    kb = DRAUGHT - float(np.sum(area * depth * dx)) / volume
    i_t = float(np.sum(breadth ** 3 / 12.0 * dx))
    i_l = float(np.sum(x ** 2 * breadth * dx))
    awp = float(np.sum(breadth * dx))
    with np.errstate(invalid='ignore', divide='ignore'):
        tm = np.where(breadth > 1e-9, area / np.maximum(breadth, 1e-12), CM * DRAUGHT * na / nw)
    return {'x': x, 'area': area, 'breadth': breadth, 'tm': tm, 'dx': dx, 'p': p,
            'sigma': sigma, 'na': na, 'nw': nw, 'cp': cp, 'cwp': nw / (nw + 1.0),
            'volume': volume, 'kb': kb, 'bm': i_t / volume, 'km': kb + i_t / volume,
            'bml': i_l / volume, 'awp': awp, 'i_t': i_t, 'i_l': i_l}


def _solve_waterline_exponent():
    """Return the waterline exponent ``nw`` that puts the metacentre at ``KM_TARGET``."""
    return brentq(lambda nw: _form(nw)['km'] - KM_TARGET, 1.2, 12.0, xtol=1e-10)


_CACHE = {}


def hull(n_stations=N_STATIONS):
    """
    Return the parametric 5415M hull and its hydrostatics.

    Parameters
    ----------
    n_stations : int, optional
        Number of stations (trapezoidal integration along the length).

    Returns
    -------
    dict
        Station arrays ``x`` [m], ``area`` [m^2], ``breadth`` [m], ``tm`` (mean sectional
        draught ``A / b``) [m], ``dx`` (trapezoidal weights) [m], ``p`` (Lame exponent) [-];
        scalars ``volume`` [m^3], ``kb``, ``bm``, ``km``, ``kg``, ``gm``, ``bml`` [m],
        ``awp`` [m^2], ``cwp``, ``cp``, ``na``, ``nw`` [-], ``mass`` [kg], ``c33`` [N/m],
        ``c44``, ``c55`` [N m/rad].

    """
    if n_stations not in _CACHE:
        if 'nw' not in _CACHE:
            _CACHE['nw'] = _solve_waterline_exponent()
        form = _form(_CACHE['nw'], n_stations)
        form['kg'] = KG
        form['gm'] = form['km'] - KG
        form['mass'] = RHO * form['volume']
        dg = form['mass'] * G_STANDARD
        form['c33'] = RHO * G_STANDARD * form['awp']
        form['c44'] = dg * form['gm']
        form['c55'] = dg * (form['kb'] + form['bml'] - KG)
        _CACHE[n_stations] = form
    return dict(_CACHE[n_stations])


def panel_mesh(n_length=56, n_girth=9):
    """
    Quadrilateral panels of the wetted hull (both sides), normals into the fluid.

    Stations are uniform along the length; along the girth the Lame curve is parametrised
    as ``y = (b/2) cos(t)^(2/p)``, ``z = -T sin(t)^(2/p)`` with ``t`` uniform in
    ``[0, pi/2]``.

    Parameters
    ----------
    n_length : int, optional
        Panels along the length.
    n_girth : int, optional
        Panels along the half girth (waterline to keel) of one side.

    Returns
    -------
    vertices : ndarray, shape (V, 3)
        Vertex coordinates [m], origin at midship on the waterline, z up.
    faces : ndarray, shape (F, 4)
        Vertex indices of each quadrilateral.

    """
    h = hull()
    nw, na = h['nw'], h['na']
    x = np.linspace(-0.5 * LPP, 0.5 * LPP, n_length + 1)
    area, breadth, _, p = _sections(x, nw, na)
    t = np.linspace(0.0, 0.5 * math.pi, n_girth + 1)
    c = np.clip(np.cos(t), 0.0, 1.0)
    sn = np.clip(np.sin(t), 0.0, 1.0)
    y = 0.5 * breadth[:, None] * c[None, :] ** (2.0 / p[:, None])
    z = -DRAUGHT * sn[None, :] ** (2.0 / p[:, None])
    xx = np.broadcast_to(x[:, None], y.shape)
    port = np.stack([xx, y, z], axis=-1).reshape(-1, 3)
    starboard = port * np.array([1.0, -1.0, 1.0])
    vertices = np.vstack([port, starboard])
    idx = np.arange((n_length + 1) * (n_girth + 1)).reshape(n_length + 1, n_girth + 1)
    quads = np.stack([idx[:-1, :-1], idx[1:, :-1], idx[1:, 1:], idx[:-1, 1:]],
                     axis=-1).reshape(-1, 4)
    offset = port.shape[0]
    faces = np.vstack([quads, quads[:, ::-1] + offset])
    return vertices, faces


def mesh_hydrostatics(vertices, faces):
    """
    Volume, centre of buoyancy and waterplane properties of a closed-at-the-waterline mesh.

    Uses the divergence theorem over the wetted panels (the waterplane contributes nothing to
    ``int z n_z dS`` at ``z = 0``), e.g. ``V = -int z n_z dS`` with normals into the fluid.

    Parameters
    ----------
    vertices : ndarray, shape (V, 3)
        Vertex coordinates [m].
    faces : ndarray, shape (F, 4)
        Quadrilateral vertex indices (normals into the fluid).

    Returns
    -------
    dict
        ``volume`` [m^3], ``kb`` (centre of buoyancy above the keel) [m] and ``wetted_area``
        [m^2].

    """
    v = vertices[faces]
    # Split each quad into two triangles (0, 1, 2) and (0, 2, 3).
    tris = np.concatenate([v[:, [0, 1, 2]], v[:, [0, 2, 3]]])
    cross = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    centre = tris.mean(axis=1)
    # Outward (into the fluid) area vectors; V = int z n_z dS and int z dV = int z^2/2 n_z dS
    # (the waterplane, at z = 0, adds nothing), both exact on flat triangles.
    n_area = 0.5 * cross
    volume = float(np.sum(centre[:, 2] * n_area[:, 2]))
    zt = tris[:, :, 2]
    z2 = (np.sum(zt ** 2, axis=1) + zt[:, 0] * zt[:, 1] + zt[:, 1] * zt[:, 2]
          + zt[:, 0] * zt[:, 2]) / 12.0
    zb = float(np.sum(z2 * n_area[:, 2])) / volume
    return {'volume': volume, 'kb': DRAUGHT + zb,
            'wetted_area': float(np.sum(np.linalg.norm(n_area, axis=1)))}
