# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
Full-scale 5415M course keeping in stern-quartering JONSWAP seas (long- or short-crested).

A physically motivated stand-in for the paper's URANS series (which is not public). The ship
is the US Navy combatant 5415M with the SIMMAN 2014 particulars (Lpp 142 m, B 19.06 m,
T 6.15 m, volume 8424.4 m^3, CB 0.507, CM 0.821, GM 1.95 m, kxx 0.37 B, kzz 0.25 Lpp,
twin spade rudders of 30.8 m^2 in total, rudder rate 9 deg/s), at Fr 0.33.

Model (each part in one line; the equations, sources and judgement inputs are in
docs/decisions/dtmb5415m-model.md):

* **Hull and loading** (:mod:`.hydrostatics`): a parametric Lame-section hull meeting Lpp,
  B, T, CB, CM and GM 1.95 m at KG 7.55 m; its hydrostatics are used everywhere.
* **Hydrodynamics** (:mod:`.bem`): a committed zero-speed capytaine BEM table (added mass,
  radiation damping, excitation per heading), excitation at each component's absolute
  frequency and relative heading, radiation at its encounter frequency ``|w_e|``.
* **Heave and pitch**: coupled, linear, per component in the frequency domain, with each
  component's phase at the ship's actual position.
* **Sway, roll and yaw**: coupled in the time domain, with per-component corrections for the
  frequency dependence of added mass and damping; roll keeps the wall-sided GZ (valid to
  deck-edge immersion, about 25 deg) and Ikeda-Himeno viscous damping with bilge keels;
  ``linear=True`` gives the linear run whose statistics match ``linear_prediction_std``.
* **Sea**: long-crested, or short-crested with cos-2s spreading (``spreading_s``,
  :mod:`.waves`).
* **Manoeuvring**: Clarke, Gedling & Hine (1983) damping derivatives, ITTC-1957 resistance,
  fixed-revolution propeller; first-order wave forces from the BEM at the actual position.
* **Rudder and autopilot**: Fujii's rudder lift at ``x_R = -L/2``; a digital PD autopilot
  (kp 2, kd 3 s) within +-35 deg and 9 deg/s, which settles with a heading offset of about a
  degree and a mean rudder of one or two degrees.

Frames and output
-----------------
Earth frame REP 103 (x along the commanded course, y to port, z up). ``heading_deg`` is the
direction the waves travel to, counter-clockwise from the ship's course (0 = following,
180 = head seas; 300 deg: waves 60 deg off the stern coming from the port quarter, a side
the paper does not state). ``position`` is the centre of gravity's displacement from a
carriage moving with the run's mean velocity made good, in carriage axes along the commanded
course, so surge and sway are motions about the mean track. Heave is positive up; ``w`` and
``q`` in ``body_velocity`` are the time derivatives of heave and pitch (small angles). The
5415M bag carries no propeller topic: ``thrust`` and ``torque`` are ``None``.

Numerics: fixed-step classical Runge-Kutta at the output step (default 0.05 s, far below
``T_e / 32 = 0.51 s``); wave forces once per step at the ship's predicted end-of-step
position, interpolated linearly inside the step. Everything is deterministic from the seed.
"""
import math

import numpy as np

from . import bem
from . import hydrostatics as hs
from .hydrostatics import (BWL, CB, CM, DRAUGHT, GM, KG, KXX_B, KZZ_L, LPP,  # noqa: F401
                           RHO)
from .record import ShipRecord
from .waves import encounter_frequency, G_STANDARD, jonswap_wave

SIMULATOR_VERSION = '2.0'

NU = 1.19e-6
"""Sea-water kinematic viscosity at 15 deg C [m^2/s] (ITTC procedure 7.5-02-01-03, 2011)."""

VOLUME = hs.hull()['volume']
"""Displaced volume of the parametric hull [m^3] (SIMMAN: 8424.4 m^3)."""
RUDDER_AREA = 30.8
RUDDER_RATE = math.radians(9.0)
RUDDER_MAX = math.radians(35.0)

# Judgement inputs (documented in the module docstring).
KYY_L = 0.25            # pitch radius of gyration / Lpp, assumed equal to kzz/Lpp
RESIDUAL_ROLL_ZETA = 0.02
BILGE_KEEL_SPAN = 0.6   # [m], GUESS
BILGE_KEEL_LENGTH = 0.3 * LPP  # [m] each, GUESS
RUDDER_ASPECT = 1.5
RUDDER_Z_ABOVE_KEEL = 3.0  # rudder centre of pressure above keel [m], GUESS
THRUST_SLOPE = -1.5
CW_WAVE = 1.5e-3
FORM_FACTOR = 1.1
# Wave band [0.5, 6] wp: waves shorter than about 3.6 m (lambda/L < 0.026) are cut; their
# loads average out over the hull, but they carry a visible part of the first encounter
# moment (overtaking waves), hence the wide band (judgement).
OMEGA_MIN_WP = 0.5
OMEGA_MAX_WP = 6.0
#: Indices of (sway, roll, yaw) and (heave, pitch) in the BEM's 6 DOFs.
SRY = [1, 3, 5]
HP = [2, 4]


def _hull():
    """Return the parametric hull's stations, sectional properties and hydrostatics."""
    return hs.hull()


def _clarke_derivatives(u0):
    """
    Dimensional linear sway/yaw derivatives (REP 103 body axes) of Clarke et al. (1983).

    Parameters
    ----------
    u0 : float
        Reference speed [m/s].

    Returns
    -------
    dict
        ``Yv, Yr, Nv, Nr`` [N s/m, N s, N s, N m s] and ``Yvd, Yrd, Nvd, Nrd``
        [kg, kg m, kg m, kg m^2]. The prime values of Clarke, Gedling & Hine (1983) are
        unchanged by the REP 103 axes (y and z both reversed).

    """
    t_l, b_l, b_t = DRAUGHT / LPP, BWL / LPP, BWL / DRAUGHT
    c = -math.pi * t_l ** 2
    p = {
        'Yv': c * (1.0 + 0.40 * CB * b_t),
        'Yr': c * (-0.5 + 2.2 * b_l - 0.080 * b_t),
        'Nv': c * (0.5 + 2.4 * t_l),
        'Nr': c * (0.25 + 0.039 * b_t - 0.56 * b_l),
        'Yvd': c * (1.0 + 0.16 * CB * b_t - 5.1 * b_l ** 2),
        'Yrd': c * (0.67 * b_l - 0.0033 * b_t ** 2),
        'Nvd': c * (1.1 * b_l - 0.041 * b_t),
        'Nrd': c * (1.0 / 12.0 + 0.017 * CB * b_t - 0.33 * b_l),
    }
    h = 0.5 * RHO
    return {
        'Yv': p['Yv'] * h * LPP ** 2 * u0, 'Yr': p['Yr'] * h * LPP ** 3 * u0,
        'Nv': p['Nv'] * h * LPP ** 3 * u0, 'Nr': p['Nr'] * h * LPP ** 4 * u0,
        'Yvd': p['Yvd'] * h * LPP ** 3, 'Yrd': p['Yrd'] * h * LPP ** 4,
        'Nvd': p['Nvd'] * h * LPP ** 4, 'Nrd': p['Nrd'] * h * LPP ** 5,
        'prime': p,
    }


def _roll_damping(u0, omega_roll):
    """
    Roll damping coefficients ``B1`` [N m s] and ``B2`` [N m s^2] (Ikeda components).

    Parameters
    ----------
    u0 : float
        Ship speed [m/s].
    omega_roll : float
        Roll response frequency at which frequency-dependent parts are evaluated [rad/s].

    Returns
    -------
    dict
        ``B1``, ``B2`` and the components.

    """
    # Lift damping, Ikeda, Himeno & Tanaka (1978) as given by Himeno (1981), eq. for B_L:
    # B_L = 0.5 rho S_L U k_N l_o l_R (1 - 1.4 OG/l_R + 0.7 OG^2 / (l_o l_R)),
    # k_N = 2 pi T/L + kappa (4.1 B/L - 0.045), kappa = 0 for CM < 0.92,
    # l_o = 0.3 T, l_R = 0.5 T, OG = distance from waterline down to G (negative: G above).
    og = DRAUGHT - KG
    l_o, l_r = 0.3 * DRAUGHT, 0.5 * DRAUGHT
    k_n = 2.0 * math.pi * DRAUGHT / LPP
    b_lift = (0.5 * RHO * LPP * DRAUGHT * u0 * k_n * l_o * l_r
              * (1.0 - 1.4 * og / l_r + 0.7 * og ** 2 / (l_o * l_r)))
    # Bilge-keel normal force (Ikeda 1978 via Himeno 1981): the equivalent linear damping
    # B_eq = 8/(3 pi) rho r_b^3 l_BK b_BK omega phi_a f^3 C_D with
    # C_D = 22.5 b_BK / (pi r_b phi_a f) + 2.4; f = 1 + 0.3 exp(-160 (1 - CM)) ~ 1.
    # The 22.5 term gives a linear damping, the 2.4 term a quadratic p|p| damping
    # (equivalence B_eq = 8/(3 pi) omega phi_a B2).
    f = 1.0 + 0.3 * math.exp(-160.0 * (1.0 - CM))
    r_b = math.hypot(0.5 * BWL, KG - 0.25 * DRAUGHT)  # bilge radius from G, judgement
    lb = 2.0 * BILGE_KEEL_LENGTH                       # two keels
    b1_bk = (8.0 / (3.0 * math.pi)) * RHO * r_b ** 2 * lb * BILGE_KEEL_SPAN ** 2 * f ** 2 \
        * omega_roll * 22.5 / math.pi
    b2_bk = RHO * r_b ** 3 * lb * BILGE_KEEL_SPAN * f ** 3 * 2.4
    return {'B_lift': b_lift, 'B_bk_linear': b1_bk, 'B2': b2_bk}


def _encounter_moments(amps, omegas, u0, mu):
    """Mean encounter period ``2 pi m0 / m1(|w_e|)`` [s] of a component set."""
    we = np.abs(encounter_frequency(omegas, u0, mu))
    e = 0.5 * amps ** 2
    return 2.0 * math.pi * float(np.sum(e)) / float(np.sum(e * we))


def _strip_transfer_functions(wave, u0, mu):
    """
    Strip-theory loads and heave/pitch responses (the reference the BEM replaced).

    Strip integration of the Froude-Krylov force with the Smith correction ``exp(-k A/b)``
    (e.g. Lloyd 1989, *Seakeeping: Ship Behaviour in Rough Weather*), constant sectional
    added mass of a semicircle ``rho pi b^2 / 8``, radiation damping ``rho g^2 Abar^2 /
    |w_e|^3`` with the box-section amplitude ratio ``Abar = 2 sin(k_e b / 2) exp(-k_e T_m)``
    of Jensen, Mansour & Olsen (2004, Ocean Engineering 31:61-85); roll excitation
    ``rho g V GM`` times the ``b^3``-weighted transverse slope; horizontal loads
    Froude-Krylov plus G.I. Taylor long-wave diffraction (sway added mass of a flat plate of
    the local draught). Kept for the strip-versus-BEM comparison (``make hydro``).

    Parameters
    ----------
    wave : IrregularWave
        The sea.
    u0 : float
        Nominal speed [m/s].
    mu : float
        Mean relative heading (wave direction minus ship heading) [rad].

    Returns
    -------
    dict
        Complex arrays (per component, including the amplitude) ``X, Y, N, K`` [N, N m]
        and ``heave, pitch`` [m, rad]; ``Re(c exp(i theta_CG))`` gives the time value.

    """
    h = _hull()
    x, area, b, tm, dx = h['x'], h['area'], h['breadth'], h['tm'], h['dx']
    k = wave.wavenumbers[:, None]
    w = wave.omegas[:, None]
    a = wave.amplitudes[:, None]
    we = encounter_frequency(wave.omegas, u0, mu)[:, None]
    cmu, smu = math.cos(mu), math.sin(mu)
    phase = np.exp(1j * k * cmu * x[None, :])
    # Transverse averaging of the elevation over the local breadth (Froude-Krylov).
    kb = k * smu * b[None, :] / 2.0
    sinc_b = np.sinc(kb / math.pi)
    smith = np.exp(-k * tm[None, :])
    kt = k * DRAUGHT
    depth_avg = (1.0 - np.exp(-kt)) / kt

    # Heave and pitch: strip Froude-Krylov with Smith correction.
    f3 = RHO * G_STANDARD * a * np.sum(b * sinc_b * smith * phase * dx, axis=1)[:, None]
    f5 = -RHO * G_STANDARD * a * np.sum(x * b * sinc_b * smith * phase * dx,
                                        axis=1)[:, None]
    mass = RHO * VOLUME
    c33 = RHO * G_STANDARD * np.sum(b * dx)
    c55 = RHO * G_STANDARD * np.sum(x ** 2 * b * dx)
    a33_x = RHO * math.pi * b ** 2 / 8.0
    ke = we ** 2 / G_STANDARD
    abar = 2.0 * np.sin(0.5 * ke * b[None, :]) * np.exp(-ke * tm[None, :])
    with np.errstate(divide='ignore', invalid='ignore'):
        b33_x = np.where(np.abs(we) > 1e-6,
                         RHO * G_STANDARD ** 2 * abar ** 2 / np.abs(we) ** 3, 0.0)
    a33 = np.sum(a33_x * dx)
    a55 = np.sum(x ** 2 * a33_x * dx)
    b33 = np.sum(b33_x * dx, axis=1)[:, None]
    b55 = np.sum(x ** 2 * b33_x * dx, axis=1)[:, None]
    i55 = mass * (KYY_L * LPP) ** 2
    heave = f3 / (c33 - (mass + a33) * we ** 2 - 1j * b33 * we)
    pitch = f5 / (c55 - (i55 + a55) * we ** 2 - 1j * b55 * we)

    # Horizontal loads: Froude-Krylov plus long-wave diffraction (G.I. Taylor), fluid
    # acceleration -i w^2 a exp(kz) along the wave direction, averaged over the draught.
    # The Froude-Krylov part follows the fixed-point acceleration -i w^2 a; the diffraction
    # (added-mass) part follows the acceleration seen along the ship's path, -i w_e w a, as
    # in the strip theory of Salvesen, Tuck & Faltinsen (1970, Trans SNAME 78).
    a22_x = RHO * math.pi * DRAUGHT ** 2 / 2.0 * (b > 1e-9)
    acc_fk = -1j * w ** 2 * a * depth_avg
    acc_dif = -1j * w * we * a * depth_avg
    fk_x = (RHO * area)[None, :] * sinc_b * phase * dx
    dif_x = a22_x[None, :] * sinc_b * phase * dx
    fy = smu * (acc_fk * np.sum(fk_x, axis=1)[:, None]
                + acc_dif * np.sum(dif_x, axis=1)[:, None])
    fn = smu * (acc_fk * np.sum(x * fk_x, axis=1)[:, None]
                + acc_dif * np.sum(x * dif_x, axis=1)[:, None])
    fx = acc_fk * cmu * np.sum(fk_x, axis=1)[:, None]

    # Roll: rho g V GM times the transverse slope i k sin(mu) a, averaged along the hull with
    # weights b^3 (local roll restoring) and over the draught.
    wb = b ** 3 * dx
    wb = wb / np.sum(wb)
    slope_avg = np.sum(wb * sinc_b * phase, axis=1)[:, None]
    kroll = RHO * G_STANDARD * VOLUME * h['gm'] * 1j * k * smu * a * depth_avg * slope_avg
    return {'X': fx[:, 0], 'Y': fy[:, 0], 'N': fn[:, 0], 'K': kroll[:, 0],
            'heave': heave[:, 0], 'pitch': pitch[:, 0],
            'omega_e': we[:, 0], 'c33': c33, 'a33': a33, 'c55': c55, 'a55': a55}


def _roll_reference_frequency(table, c44, i44_rigid):
    """Roll natural frequency [rad/s] with the added inertia at that frequency (fixed point)."""
    w = math.sqrt(c44 / i44_rigid)
    for _ in range(50):
        a, _ = table.radiation([w])
        w_new = math.sqrt(c44 / (i44_rigid + a[0, 3, 3]))
        if abs(w_new - w) < 1e-10:
            break
        w = w_new
    return w_new


def _ship_parameters(u0, kp, kd):
    """Return the mass, stiffness and linear manoeuvring coefficients of the ship at ``u0``."""
    table = bem.table()
    h = _hull()
    mass = h['mass']
    dg = mass * G_STANDARD
    ixx = mass * (KXX_B * BWL) ** 2
    iyy = mass * (KYY_L * LPP) ** 2
    izz = mass * (KZZ_L * LPP) ** 2
    c44 = dg * h['gm']
    w_roll = _roll_reference_frequency(table, c44, ixx)
    a_lo, _ = table.radiation([table.omegas[0]])
    a_n, b_n = table.radiation([w_roll])
    # Reference (time-domain) added mass of (v, p, r): sway/yaw at the lowest frequency,
    # roll and its couplings at the roll natural frequency; damping: roll only.
    a_ref = a_lo[0][np.ix_(SRY, SRY)].copy()
    a_ref[1, :] = a_n[0][3, SRY]
    a_ref[:, 1] = a_n[0][SRY, 3]
    b_ref = np.zeros((3, 3))
    b_ref[1, 1] = b_n[0][3, 3]
    d = _clarke_derivatives(u0)
    c_la = 6.13 * RUDDER_ASPECT / (RUDDER_ASPECT + 2.25)
    y_d = 0.5 * RHO * RUDDER_AREA * c_la      # times u^2 delta: lateral force magnitude
    s_wet = 1.7 * LPP * DRAUGHT + VOLUME / DRAUGHT
    re = u0 * LPP / NU
    cf = 0.075 / (math.log10(re) - 2.0) ** 2
    r0 = 0.5 * RHO * s_wet * u0 ** 2 * (FORM_FACTOR * cf + CW_WAVE)
    return {
        'table': table, 'hull': h, 'mass': mass, 'dg': dg, 'ixx': ixx, 'iyy': iyy,
        'izz': izz, 'c44': c44, 'w_roll': w_roll, 'a_ref': a_ref, 'b_ref': b_ref,
        'a11_ref': float(a_lo[0][0, 0]), 'd': d, 'y_d': y_d, 'r0': r0,
        'x_r': -0.5 * LPP, 'z_r': RUDDER_Z_ABOVE_KEEL - KG, 'z_h': 0.5 * DRAUGHT - KG,
        'kp': kp, 'kd': kd, 'u0': u0,
        'rigid_sry': np.diag([mass, ixx, izz]),
        'c_hp': np.array([[h['c33'], 0.0], [0.0, h['c55']]]),
        'rigid_hp': np.diag([mass, iyy]),
    }


def _transfer_functions(wave, u0, psi_c=0.0, roll_b_linear=None, kp=2.0, kd=3.0, prm=None):
    """
    BEM transfer functions of every wave component (frequency domain, linear).

    Parameters
    ----------
    wave : IrregularWave
        The sea (per-component directions allowed).
    u0 : float
        Nominal speed [m/s].
    psi_c : float, optional
        Commanded course [rad]; relative headings are ``directions - psi_c``.
    roll_b_linear : float, optional
        Linear roll damping [N m s] of the linearised ship (default: the radiation damping
        alone).
    kp, kd : float, optional
        Autopilot gains [-], [s].
    prm : dict, optional
        Output of :func:`_ship_parameters` (computed if omitted).

    Returns
    -------
    dict
        Complex arrays per component (amplitude included; ``Re(c exp(i theta))`` at the CG):
        ``exc`` (n, 6) excitation [N, N m]; ``heave`` [m], ``pitch`` [rad]; linear responses
        ``u, v, p, r`` [m/s, rad/s], ``roll`` [rad]; the time-domain loads ``X, Y, K, N``
        (excitation plus the radiation correction) [N, N m]; ``omega_e`` [rad/s].

    """
    prm = prm or _ship_parameters(u0, kp, kd)
    table = prm['table']
    mu = wave.directions - psi_c
    w = wave.omegas
    we = encounter_frequency(w, u0, mu)
    we_safe = np.where(np.abs(we) < 1e-6, np.where(we < 0.0, -1e-6, 1e-6), we)
    exc = table.excitation(w, mu) * wave.amplitudes[:, None]
    a, b = table.radiation(we)
    s = -1j * we_safe
    # Heave and pitch: [C - we^2 (M + A) - i we B] x = X.
    lhs = (prm['c_hp'][None] - (we_safe ** 2)[:, None, None]
           * (prm['rigid_hp'][None] + a[:, HP][:, :, HP])
           + s[:, None, None] * b[:, HP][:, :, HP])
    hp = np.linalg.solve(lhs, exc[:, HP][:, :, None])[:, :, 0]
    # Sway, roll, yaw velocities V = (v, p, r): s (M + A) V + (B + D) V + C V / s = X.
    d = prm['d']
    b_lin = 0.0 if roll_b_linear is None else roll_b_linear
    m_u = prm['mass'] * u0
    damp = np.array([[-d['Yv'], 0.0, -(d['Yr'] - m_u)],
                     [prm['z_h'] * d['Yv'], b_lin, prm['z_h'] * d['Yr']],
                     [-d['Nv'], 0.0, -d['Nr']]])
    y_delta = -prm['y_d'] * u0 ** 2
    rud = np.array([y_delta, -prm['z_r'] * y_delta, prm['x_r'] * y_delta])
    a3 = a[:, SRY][:, :, SRY]
    b3 = b[:, SRY][:, :, SRY]
    lhs = (s[:, None, None] * (prm['rigid_sry'][None] + a3) + b3 + damp[None])
    lhs[:, 1, 1] += prm['c44'] / s
    lhs[:, :, 2] += (prm['kp'] * (1.0 / s + prm['kd']))[:, None] * rud[None, :]
    vel = np.linalg.solve(lhs, exc[:, SRY][:, :, None])[:, :, 0]
    corr = -np.einsum('nij,nj->ni', s[:, None, None] * (a3 - prm['a_ref'][None])
                      + (b3 - prm['b_ref'][None]), vel)
    # Surge: s (m + A11) u + (B11 + d_u) u = X1, d_u the slope of resistance minus thrust.
    d_u = prm['r0'] * (2.0 - THRUST_SLOPE) / u0
    vu = exc[:, 0] / (s * (prm['mass'] + a[:, 0, 0]) + b[:, 0, 0] + d_u)
    corr_u = -(s * (a[:, 0, 0] - prm['a11_ref']) + b[:, 0, 0]) * vu
    return {'exc': exc, 'heave': hp[:, 0], 'pitch': hp[:, 1], 'u': vu, 'v': vel[:, 0],
            'p': vel[:, 1], 'r': vel[:, 2], 'roll': vel[:, 1] / s,
            'X': exc[:, 0] + corr_u, 'Y': exc[:, 1] + corr[:, 0],
            'K': exc[:, 3] + corr[:, 1], 'N': exc[:, 5] + corr[:, 2], 'omega_e': we}


def _linear_prediction(wave, u0, psi_c, b1, b2, prm):
    """
    Frequency-domain (linear BEM) prediction of the response statistics.

    The quadratic roll damping is replaced by ``B1 + sqrt(8/pi) sigma_p B2`` (Gaussian
    stochastic linearisation), iterated to a fixed point in ``sigma_p``.

    Returns
    -------
    tf : dict
        :func:`_transfer_functions` at the converged linear damping.
    stats : dict
        Standard deviations ``heave_m``, ``pitch_deg``, ``roll_deg``, ``roll_rate_deg_s``
        and the equivalent linear roll damping ``roll_b_linear_N_m_s`` [N m s] (viscous
        part, radiation excluded).

    """
    sigma_p = 0.05
    for _ in range(30):
        b_lin = b1 + math.sqrt(8.0 / math.pi) * sigma_p * b2
        tf = _transfer_functions(wave, u0, psi_c, b_lin, prm=prm)
        new = math.sqrt(0.5 * float(np.sum(np.abs(tf['p']) ** 2)))
        if abs(new - sigma_p) < 1e-9:
            break
        sigma_p = new

    def std(c):
        return math.sqrt(0.5 * float(np.sum(np.abs(c) ** 2)))
    return tf, {'heave_m': std(tf['heave']), 'pitch_deg': math.degrees(std(tf['pitch'])),
                'roll_deg': math.degrees(std(tf['roll'])),
                'roll_rate_deg_s': math.degrees(sigma_p), 'roll_b_linear_N_m_s': b_lin}


def _response_series(wave, coeffs, t, x, y, chunk=4096):
    """Evaluate ``Re(c_j exp(i theta))`` summed over components along a trajectory."""
    cre = np.stack([c.real for c in coeffs])
    cim = np.stack([c.imag for c in coeffs])
    out = np.empty((len(coeffs), t.size))
    for i in range(0, t.size, chunk):
        th = wave.phase(t[i:i + chunk], x[i:i + chunk], y[i:i + chunk])
        out[:, i:i + chunk] = cre @ np.cos(th).T - cim @ np.sin(th).T
    return out


def simulate(duration_s, seed, dt_s=0.05, hs_m=7.0, tp_s=9.2, gamma=3.3, heading_deg=300.0,
             froude=0.33, n_components=320, autopilot_kp=2.0, autopilot_kd_s=3.0,
             spreading_s=None, linear=False):
    """
    Simulate 5415M course keeping in JONSWAP waves.

    Parameters
    ----------
    duration_s : float
        Simulated duration [s].
    seed : int
        Seed of the wave realisation (the only random input).
    dt_s : float, optional
        Output and integration step [s].
    hs_m : float, optional
        Significant wave height [m].
    tp_s : float, optional
        Peak period [s].
    gamma : float, optional
        JONSWAP peak-enhancement factor [-] (3.3 is judgement; the paper does not state it).
    heading_deg : float, optional
        (Principal) wave direction of travel relative to the course [deg],
        counter-clockwise, 0 = following seas.
    froude : float, optional
        Froude number ``U / sqrt(g Lpp)`` [-].
    n_components : int, optional
        Number of wave components.
    autopilot_kp : float, optional
        Proportional gain [rad rudder / rad heading error] (judgement).
    autopilot_kd_s : float, optional
        Derivative time [s] (rudder ``-kp (psi_err + kd r)``; judgement).
    spreading_s : float, optional
        cos-2s spreading parameter [-] of a short-crested sea; ``None`` (default) for a
        long-crested sea.
    linear : bool, optional
        Linear-only run: ``GZ = GM phi`` and the quadratic roll damping replaced by its
        stochastic linearisation (the check against the frequency-domain prediction).

    Returns
    -------
    ShipRecord
        The run (``case='5415m'``, ``frame_id='carriage'``, no thrust or torque).

    Raises
    ------
    ValueError
        For a non-positive duration, a step outside ``(0, 0.25]`` s, a Froude number outside
        ``(0, 0.6)`` or an invalid sea state.

    """
    if not (math.isfinite(duration_s) and duration_s > 0.0):
        raise ValueError('duration_s must be positive')
    if not (math.isfinite(dt_s) and 0.0 < dt_s <= 0.25):
        raise ValueError('dt_s must be in (0, 0.25] s')
    if not (math.isfinite(froude) and 0.0 < froude < 0.6):
        raise ValueError('froude must be in (0, 0.6)')
    n_steps = int(round(duration_s / dt_s))
    t = np.arange(n_steps + 1) * dt_s
    u0 = froude * math.sqrt(G_STANDARD * LPP)
    psi_c = 0.0
    b_wave = psi_c + math.radians(heading_deg)
    wp = 2.0 * math.pi / tp_s
    wave = jonswap_wave(hs_m, tp_s, gamma, b_wave, seed, n_components=n_components,
                        omega_min=OMEGA_MIN_WP * wp, omega_max=OMEGA_MAX_WP * wp,
                        spreading_s=spreading_s)
    mu = wave.directions - psi_c

    kp, kd = autopilot_kp, autopilot_kd_s
    prm = _ship_parameters(u0, kp, kd)
    h = prm['hull']
    mass, dg, c44 = prm['mass'], prm['dg'], prm['c44']
    gm, bm = h['gm'], h['bm']
    i44 = prm['ixx'] + prm['a_ref'][1, 1]
    omega_n = prm['w_roll']
    omega_roll_design = 0.42
    damp = _roll_damping(u0, omega_roll_design)
    b_res = 2.0 * RESIDUAL_ROLL_ZETA * math.sqrt(c44 * i44)
    b1 = damp['B_lift'] + damp['B_bk_linear'] + b_res
    b2 = damp['B2']
    tf, prediction = _linear_prediction(wave, u0, psi_c, b1, b2, prm)
    if linear:
        b1, b2 = prediction['roll_b_linear_N_m_s'], 0.0
    b1_total = b1 + prm['b_ref'][1, 1]   # viscous plus radiation at the reference
    fc = np.stack([tf['X'], tf['Y'], tf['N'], tf['K']])
    fre, fim = fc.real.copy(), fc.imag.copy()
    kx, ky, om, eps = wave.kx, wave.ky, wave.omegas, wave.phases

    # Manoeuvring model with the coupled (v, p, r) mass matrix.
    d = prm['d']
    m11 = mass + prm['a11_ref']
    inv = np.linalg.inv(prm['rigid_sry'] + prm['a_ref'])
    inv = tuple(tuple(float(v) for v in row) for row in inv)
    (i11, i12, i13), (i21, i22, i23), (i31, i32, i33) = inv
    yv, yr, nv, nr = d['Yv'], d['Yr'], d['Nv'], d['Nr']
    r0, y_d, x_r, z_r, z_h = prm['r0'], prm['y_d'], prm['x_r'], prm['z_r'], prm['z_h']
    inv_u0 = 1.0 / u0

    def deriv(st, fx, fy, fn, fk, dl):
        u, v, r, psi, _, _, phi, p = st
        cps, sps = math.cos(psi), math.sin(psi)
        ur = u * inv_u0
        x_force = r0 * (1.0 + THRUST_SLOPE * (ur - 1.0)) - r0 * ur * ur + fx + mass * v * r
        yrud = -y_d * u * u * dl                      # positive rudder -> force to starboard
        yh = yv * v + yr * r
        ysum = yh - mass * u * r + yrud + fy
        nsum = nv * v + nr * r + x_r * yrud + fn
        if linear:
            gz = gm * phi
        else:
            tphi = math.tan(phi)
            gz = math.sin(phi) * (gm + 0.5 * bm * tphi * tphi)
        k_sum = fk - b1_total * p - b2 * p * abs(p) - dg * gz - z_h * yh - z_r * yrud
        return (x_force / m11, i11 * ysum + i12 * k_sum + i13 * nsum,
                i31 * ysum + i32 * k_sum + i33 * nsum, r,
                u * cps - v * sps, u * sps + v * cps, p,
                i21 * ysum + i22 * k_sum + i23 * nsum)

    def forces(tt, xx, yy):
        th = kx * xx + ky * yy - om * tt + eps
        c, s = np.cos(th), np.sin(th)
        f = fre @ c - fim @ s
        return float(f[0]), float(f[1]), float(f[2]), float(f[3])

    out = np.empty((n_steps + 1, 8))
    rud = np.empty(n_steps + 1)
    state = (u0, 0.0, 0.0, psi_c, 0.0, 0.0, 0.0, 0.0)
    out[0] = state
    delta = 0.0
    rud[0] = delta
    f_now = forces(0.0, 0.0, 0.0)
    max_step = RUDDER_RATE * dt_s
    hdt = 0.5 * dt_s
    for n in range(n_steps):
        u, v, r, psi, xe, ye, phi, p = state
        err = math.remainder(psi - psi_c, 2.0 * math.pi)
        cmd = min(max(-kp * (err + kd * r), -RUDDER_MAX), RUDDER_MAX)
        d_new = delta + min(max(cmd - delta, -max_step), max_step)
        d_new = min(max(d_new, -RUDDER_MAX), RUDDER_MAX)
        t1 = t[n + 1]
        f_next = forces(t1, xe + dt_s * (u * math.cos(psi) - v * math.sin(psi)),
                        ye + dt_s * (u * math.sin(psi) + v * math.cos(psi)))
        f_mid = tuple(0.5 * (a + b) for a, b in zip(f_now, f_next))
        d_mid = 0.5 * (delta + d_new)
        k1 = deriv(state, *f_now, delta)
        s2 = tuple(si + hdt * ki for si, ki in zip(state, k1))
        k2 = deriv(s2, *f_mid, d_mid)
        s3 = tuple(si + hdt * ki for si, ki in zip(state, k2))
        k3 = deriv(s3, *f_mid, d_mid)
        s4 = tuple(si + dt_s * ki for si, ki in zip(state, k3))
        k4 = deriv(s4, *f_next, d_new)
        state = tuple(si + dt_s / 6.0 * (a + 2.0 * b + 2.0 * c + e)
                      for si, a, b, c, e in zip(state, k1, k2, k3, k4))
        out[n + 1] = state
        delta = d_new
        rud[n + 1] = delta
        f_now = f_next

    u, v, r, psi, xe, ye, phi, p = out.T
    heave, pitch, eta = _response_series(
        wave, [tf['heave'], tf['pitch'], wave.amplitudes.astype(complex)], t, xe, ye)
    w_rate = np.gradient(heave, dt_s, edge_order=2)
    q_rate = np.gradient(pitch, dt_s, edge_order=2)
    # The carriage moves with the mean velocity made good (see the module docstring).
    carriage_vx, carriage_x0 = np.polyfit(t, xe, 1)
    carriage_vy, carriage_y0 = np.polyfit(t, ye, 1)
    dxe = xe - (carriage_x0 + carriage_vx * t)
    dye = ye - (carriage_y0 + carriage_vy * t)
    position = np.column_stack([dxe * math.cos(psi_c) + dye * math.sin(psi_c),
                                -dxe * math.sin(psi_c) + dye * math.cos(psi_c), heave])
    euler = np.column_stack([phi, pitch, psi])
    body_velocity = np.column_stack([u, v, w_rate, p, q_rate, r])
    max_roll = float(np.degrees(np.max(np.abs(phi))))
    finite = bool(np.all(np.isfinite(out)) and np.all(np.isfinite(heave)))
    zeta_eq = (b1_total + 8.0 / (3.0 * math.pi) * omega_roll_design * math.radians(15.0)
               * b2) / (2.0 * math.sqrt(c44 * i44))
    metadata = {
        'case': '5415m', 'seed': seed, 'simulator_version': SIMULATOR_VERSION,
        'hs_m': float(hs_m), 'tp_s': float(tp_s), 'gamma': float(gamma),
        'heading_deg': float(heading_deg), 'froude': float(froude),
        'spreading_s': None if spreading_s is None else float(spreading_s),
        'crests': 'long' if spreading_s is None else 'short (cos-2s)',
        'linear_only': bool(linear),
        'nominal_speed_m_s': u0, 'dt_s': float(dt_s), 'duration_s': float(t[-1]),
        'mean_encounter_period_s': _encounter_moments(wave.amplitudes, wave.omegas, u0, mu),
        'max_abs_roll_deg': max_roll, 'roll_exceeds_45_deg': max_roll > 45.0,
        'finite': finite,
        'mean_speed_m_s': float(np.mean(u)),
        'yaw_std_deg': float(np.degrees(np.std(psi))),
        'max_abs_yaw_deg': float(np.degrees(np.max(np.abs(psi)))),
        'max_abs_rudder_deg': float(np.degrees(np.max(np.abs(rud)))),
        'final_surge_sway_m': [float(position[-1, 0]), float(position[-1, 1])],
        'carriage_origin_m': [float(carriage_x0), float(carriage_y0)],
        'carriage_velocity_m_s': [float(carriage_vx), float(carriage_vy)],
        'n_wave_components': int(wave.n_components),
        'wave_hs_components_m': wave.significant_height(),
        'roll_natural_frequency_rad_s': omega_n,
        'roll_damping_B1_N_m_s': b1_total, 'roll_damping_B2_N_m_s2': b2,
        'roll_equivalent_damping_ratio_at_15deg': zeta_eq,
        'displacement_m3': h['volume'], 'kb_m': h['kb'], 'bm_m': bm, 'km_m': h['km'],
        'kg_m': h['kg'], 'gm_m': gm, 'kxx_m': KXX_B * BWL, 'cwp': h['cwp'],
        'roll_added_inertia_ratio': prm['a_ref'][1, 1] / prm['ixx'],
        'linear_prediction_std': dict(prediction),
        'hydrodynamics': 'zero-speed linear BEM table (capytaine %s, %d hull + %d lid panels); '
                         'excitation at w, radiation at |w_e|'
                         % (prm['table'].data['capytaine_version'],
                            prm['table'].data['mesh']['hull_panels'],
                            prm['table'].data['mesh']['lid_panels']),
        'autopilot_kp': kp, 'autopilot_kd_s': kd,
        'rudder_limit_deg': 35.0, 'rudder_rate_limit_deg_s': 9.0,
        'wave_heading_convention': 'direction of travel, CCW from course, 0 = following',
        'lpp_m': LPP, 'particulars_source': 'SIMMAN 2014 5415M; KG of DTMB 5512 (Tokyo 2015)',
        'model': 'BEM heave/pitch (frequency domain), coupled sway-roll-yaw with nonlinear '
                 'roll (GZ, Ikeda damping), Clarke 1983 manoeuvring damping, PD autopilot',
    }
    return ShipRecord(case='5415m', time=t, position=position, euler=euler,
                      body_velocity=body_velocity, rudder=rud, wave_elevation=eta,
                      frame_id='carriage', thrust=None, torque=None, metadata=metadata)


def _summary(rec):
    """Return printable validation figures of a run (peaks from Welch, 1024 s segments)."""
    from scipy.signal import welch
    lines = []
    m = rec.metadata
    dt = float(rec.time[1] - rec.time[0])
    for key in ('seed', 'duration_s', 'wave_hs_components_m', 'mean_encounter_period_s',
                'max_abs_roll_deg', 'roll_exceeds_45_deg', 'roll_natural_frequency_rad_s',
                'roll_equivalent_damping_ratio_at_15deg', 'mean_speed_m_s', 'yaw_std_deg',
                'max_abs_yaw_deg', 'max_abs_rudder_deg', 'final_surge_sway_m',
                'carriage_velocity_m_s'):
        lines.append('%s: %s' % (key, m[key]))
    lines.append('record Hs at CG [m]: %.3f' % (4.0 * np.std(rec.wave_elevation)))
    lines.append('max rudder rate [deg/s]: %.3f'
                 % float(np.degrees(np.max(np.abs(np.diff(rec.rudder)))) / dt))
    seg = min(rec.time.size, int(1024.0 / dt))
    for name, sig in (('heave', rec.position[:, 2]), ('pitch', rec.euler[:, 1]),
                      ('roll', rec.euler[:, 0]), ('yaw', rec.euler[:, 2])):
        f, p = welch(sig - np.mean(sig), fs=1.0 / dt, nperseg=seg)
        w = 2.0 * math.pi * f
        sel = w > 0.1
        lines.append('%s: std %.4g, spectral peak %.4f rad/s' % (
            name, float(np.std(sig)), float(w[sel][np.argmax(p[sel])])))
    return '\n'.join(lines)


if __name__ == '__main__':
    import argparse
    parser = argparse.ArgumentParser(description='Run the 5415M simulator and print checks.')
    parser.add_argument('--duration', type=float, default=7000.0)
    parser.add_argument('--seed', type=int, default=1)
    args = parser.parse_args()
    print(_summary(simulate(args.duration, args.seed)))
