# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
The KCS 2.7 m model's equations: MMG manoeuvring with two-time-scale wave effects.

:class:`Model` holds the constants and the right-hand side :meth:`Model.rhs` that
:func:`ship_dmd_forecast.simulation.kcs.simulate` integrates; :func:`kp505_coefficients` and
:func:`self_propulsion_rps` are the propeller; :func:`hull_shape` the power-law hull of the
wave excitation. Particulars and coefficients:
:mod:`ship_dmd_forecast.simulation.kcs_coefficients`. The integration uses the MMG axes
(x forward, y starboard, z down); the record converts to REP 103.

Manoeuvring (slow time scale)
    The MMG standard method of Yasukawa & Yoshimura (2015), J. Mar. Sci. Technol. 20:37-52:
    3-DOF surge-sway-yaw about midship in the MMG axes (x forward, y starboard, z down),
    hull forces from the KCS drift-angle / yaw-rate derivatives of Yoshimura, Ueno & Tsukada
    (2008, SIMMAN 2008), rudder and propeller models and interaction coefficients from the
    same source (see :mod:`ship_dmd_forecast.simulation.kcs_coefficients`). Forces are made
    non-dimensional with the *actual* speed ``U = sqrt(u^2 + v^2)``, so the hull model stays
    valid when the speed drops to about 0.4 U0 in the turn. The KP505 propeller runs at a
    fixed rate, the calm-water self-propulsion point at Fr 0.157 (:func:`self_propulsion_rps`).
    Roll is a 1-DOF equation driven by the heel moment of the lateral hull and rudder forces
    acting below G (GM, kxx, KG and damping are GUESS inputs), so the ship heels outwards.

Waves (fast time scale), after the two-time-scale approach of Yasukawa (2023, J. Mar. Sci.
Technol.) and Zhang, Zou & Deng (2017, Ocean Eng. 137)
    * First-order heave, pitch and roll are linear oscillators (added mass, damping ratio:
      GUESS) driven by the strip-integrated Froude-Krylov excitation of the undisturbed wave,
      with the Smith depth factor ``exp(-k V / A_w)`` and the waterplane and sectional shapes
      of a power-law hull matching CB, CM and CWP. The excitation is evaluated from the ship's
      actual position and heading, so its phase is the phase of the wave field at the ship and
      its frequency is the instantaneous encounter frequency. In steady state each oscillator
      is the RAO ``F(chi) / (C - M w_e^2 - i B w_e)`` at the relative heading ``chi`` and
      encounter frequency ``w_e``; roll uses the effective (length- and beam-averaged) lateral
      wave slope. Heave-pitch coupling and diffraction are neglected.
    * A first-order Froude-Krylov surge force ``X = -int dp/dx dV`` of the undisturbed
      pressure on the power-law sectional-area curve (prismatic coefficient CB / CM), with
      the depth factor of the pressure gradient averaged over the mean draught ``V / A_w``,
      enters the MMG surge equation, so u oscillates at the encounter frequency (in the
      paper's sea about 20-30 mm/s, 40-50 % of the steady-turn variance of u). Diffraction
      and the surge added mass at the wave frequency are neglected.
    * Second-order mean drift forces and yaw moment (GUESS coefficients versus relative
      heading, :mod:`ship_dmd_forecast.simulation.kcs_coefficients`) enter the MMG equations,
      so the turning circle drifts down-wave.
    * The wave orbital velocity at the propeller (depth, heave and pitch included) changes the
      propeller inflow ``u_P = (1 - w_P) u - u_wave``, so thrust, torque and the rudder inflow
      oscillate at the propeller's own encounter frequency (the stern sweeps sideways in the
      turn, so it differs from midship's by up to about 0.3 rad/s).

Not modelled: first-order sway/yaw wave forces, surge diffraction, heave-pitch coupling,
wave effects on the hull manoeuvring derivatives, slowly varying drift, propeller
ventilation, nonlinear roll restoring.
"""
import bisect
import math

import numpy as np
from scipy.optimize import brentq
from ship_dmd_forecast.simulation import kcs_coefficients as kc
from ship_dmd_forecast.simulation.waves import G_STANDARD

SCALE = kc.MODEL_SCALE
L = kc.LPP_FULL_M / SCALE
"""Model length between perpendiculars [m] (2.70 m)."""
B = kc.BREADTH_FULL_M / SCALE
"""Model breadth [m]."""
D = kc.DRAUGHT_FULL_M / SCALE
"""Model draught [m]."""
DP = kc.PROPELLER_DIAMETER_FULL_M / SCALE
"""Model propeller diameter [m]."""
RHO = kc.WATER_DENSITY
G = G_STANDARD
VOLUME = kc.BLOCK_COEFFICIENT * L * B * D
"""Model displacement volume [m^3]."""
MASS = RHO * VOLUME
"""Model mass [kg]."""
U0 = kc.FROUDE_NUMBER * math.sqrt(G * L)
"""Nominal (approach) speed [m/s], 0.808 m/s."""

_KP_J = [row[0] for row in kc.KP505_OPEN_WATER]
_KP_KT = [row[1] for row in kc.KP505_OPEN_WATER]
_KP_KQ = [0.1 * row[2] for row in kc.KP505_OPEN_WATER]


def kp505_coefficients(j):
    """
    KP505 open-water thrust and torque coefficients by linear interpolation of the table.

    Parameters
    ----------
    j : float
        Advance ratio ``u_P / (n D)`` [-]; outside the measured 0 to 1.05 the end segments are
        extrapolated linearly (J is clipped to [-0.2, 1.2]).

    Returns
    -------
    tuple of float
        ``(KT, KQ)`` [-].

    """
    j = min(max(j, -0.2), 1.2)
    i = bisect.bisect_right(_KP_J, j) - 1
    i = min(max(i, 0), len(_KP_J) - 2)
    f = (j - _KP_J[i]) / (_KP_J[i + 1] - _KP_J[i])
    kt = _KP_KT[i] + f * (_KP_KT[i + 1] - _KP_KT[i])
    kq = _KP_KQ[i] + f * (_KP_KQ[i + 1] - _KP_KQ[i])
    return kt, kq


def self_propulsion_rps(speed=U0):
    """
    Propeller rate [1/s] that balances the calm-water resistance in straight motion.

    Solves ``(1 - t_P) rho n^2 D^4 KT(J) = -X'_0 0.5 rho L d U^2`` with
    ``J = U (1 - w_P0) / (n D)`` (MMG straight-ahead balance, rudder amidships).

    Parameters
    ----------
    speed : float, optional
        Straight-ahead speed [m/s]; default the nominal speed at Fr 0.157.

    Returns
    -------
    float
        Propeller rate [rev/s].

    """
    if not (speed > 0.0 and math.isfinite(speed)):
        raise ValueError('speed must be positive')
    resistance = -kc.X0 * 0.5 * RHO * L * D * speed ** 2
    u_p = speed * (1.0 - kc.WAKE_FRACTION_0)

    def balance(n):
        kt, _ = kp505_coefficients(u_p / (n * DP))
        return (1.0 - kc.THRUST_DEDUCTION) * RHO * n * n * DP ** 4 * kt - resistance
    return brentq(balance, 0.5 * u_p / DP, 200.0, xtol=1e-12)


def hull_shape(n_strips=60):
    """
    Strip positions [m], widths [m], waterplane breadths [m] and section areas [m^2].

    The waterplane breadth is ``B (1 - |2x/L|^p)`` with ``p = CWP / (1 - CWP)``, which has the
    waterplane coefficient CWP; the sectional area is ``CM B d (1 - |2x/L|^q)`` with
    ``q = CP / (1 - CP)``, which has the prismatic coefficient CP = CB / CM and integrates to
    the displacement volume.
    """
    dx = L / n_strips
    x = -0.5 * L + dx * (np.arange(n_strips) + 0.5)
    cwp = kc.WATERPLANE_COEFFICIENT
    b = B * (1.0 - np.abs(2.0 * x / L) ** (cwp / (1.0 - cwp)))
    cp = kc.PRISMATIC_COEFFICIENT
    area = kc.MIDSHIP_COEFFICIENT * B * D * (1.0 - np.abs(2.0 * x / L) ** (cp / (1.0 - cp)))
    return x, dx, b, area


def _excitation_tables(ks, n_c=401):
    """
    Tabulate the strip sums of the Froude-Krylov excitation against ``c = cos chi``.

    For each wave number ``k`` of ``ks`` and ``kappa = k c``: ``S0 = sum b e^{i kappa x} dx``,
    ``S1 = sum b x e^{i kappa x} dx``, ``S3 = sum b^3 e^{i kappa x} dx / sum b^3 dx`` and
    ``SA = sum A e^{i kappa x} dx / V`` (A the section area). Returns the grid of ``c`` and
    an array of shape (4, len(ks), n_c).
    """
    x, dx, b, area = hull_shape()
    c = np.linspace(-1.0, 1.0, n_c)
    kappa = np.atleast_1d(np.asarray(ks, dtype=float))[:, None] * c[None, :]
    ph = np.exp(1j * kappa[:, :, None] * x[None, None, :])
    s0 = ph @ (b * dx)
    s1 = ph @ (b * x * dx)
    s3 = ph @ (b ** 3 * dx) / np.sum(b ** 3 * dx)
    sa = ph @ (area * dx) / np.sum(area * dx)
    return c, np.stack([s0, s1, s3, sa])


def _roll_beam_factors(s):
    """Vector form of :func:`_roll_beam_factor` for an array ``s``."""
    s = np.asarray(s, dtype=float)
    small = np.abs(s) < 1e-3
    safe = np.where(small, 1.0, s)
    out = 3.0 * (np.sin(safe) - safe * np.cos(safe)) / safe ** 3
    return np.where(small, 1.0 - s * s / 10.0, out)


def _volume_depth_factor(k, depth):
    """Return ``(1 - exp(-k T)) / (k T)``: mean of ``exp(k z)`` over a draught ``T`` [-]."""
    kt = np.asarray(k, dtype=float) * depth
    return np.where(kt < 1e-9, 1.0, -np.expm1(-kt) / np.where(kt < 1e-9, 1.0, kt))


def _sinc(s):
    """Return ``sin(s)/s`` with the limit 1 at 0."""
    if abs(s) < 1e-6:
        return 1.0 - s * s / 6.0
    return math.sin(s) / s


def _roll_beam_factor(s):
    """Return ``3 (sin s - s cos s) / s^3``: beam average of the lateral slope (1 at s = 0)."""
    if abs(s) < 1e-3:
        return 1.0 - s * s / 10.0
    return 3.0 * (math.sin(s) - s * math.cos(s)) / s ** 3


class Model:
    """Constants and the right-hand side of the coupled manoeuvring / seakeeping model."""

    def __init__(self, rps, wave):
        """Precompute dimensional constants for propeller rate ``rps`` and ``wave``."""
        self.n = rps
        self.wave = wave
        q = 0.5 * RHO * L * D
        self.qf = q                       # force scale / U^2
        self.qm = q * L                   # moment scale / U^2
        m = MASS
        mx = kc.MX_ND * 0.5 * RHO * L ** 2 * D
        my = kc.MY_ND * 0.5 * RHO * L ** 2 * D
        jz = kc.JZ_ND * 0.5 * RHO * L ** 4 * D
        xg = kc.XG_FULL_M / SCALE
        izg = m * (kc.KZZ_OVER_L * L) ** 2
        self.m, self.mx, self.my, self.xg = m, mx, my, xg
        # sway-yaw mass matrix [[m + my, xg m], [xg m, izg + xg^2 m + jz]] and its inverse
        a11, a12, a22 = m + my, xg * m, izg + xg * xg * m + jz
        det = a11 * a22 - a12 * a12
        self.inv = (a22 / det, -a12 / det, a11 / det)
        self.m_surge = m + mx
        # pure hull derivatives (added-mass parts removed from the combined YUT08 values)
        self.x_br = kc.X_BR_MINUS_MY + kc.MY_ND
        self.y_r = kc.Y_R_MINUS_MX + kc.MX_ND
        # rudder
        self.a_r = kc.RUDDER_AREA_RATIO * L * D
        ar = kc.RUDDER_ASPECT_RATIO
        self.f_alpha = 6.13 * ar / (2.25 + ar)
        self.x_r = kc.XR_ND * L
        self.x_h = kc.XH_ND * L
        self.x_p = kc.XP_ND * L
        self.z_p = kc.PROPELLER_AXIS_DEPTH_OVER_D * D
        # roll
        self.gm = kc.GM_FULL_M / SCALE
        kxx = kc.KXX_OVER_B * B
        self.i_roll = (1.0 + kc.ROLL_ADDED_INERTIA_RATIO) * m * kxx ** 2
        self.c_roll = m * G * self.gm
        self.w_roll = math.sqrt(self.c_roll / self.i_roll)
        self.b_roll = 2.0 * kc.ROLL_DAMPING_RATIO * self.w_roll * self.i_roll
        self.h_lat = kc.KG_FULL_M / SCALE - (1.0 - kc.LATERAL_FORCE_DEPTH_OVER_D) * D
        # heave and pitch of the power-law hull
        x, dx, b, _ = hull_shape()
        self.c33 = RHO * G * float(np.sum(b * dx))
        self.m33 = (1.0 + kc.HEAVE_ADDED_MASS_RATIO) * m
        self.w3 = math.sqrt(self.c33 / self.m33)
        self.b33 = 2.0 * kc.HEAVE_DAMPING_RATIO * self.w3 * self.m33
        self.c55 = RHO * G * float(np.sum(b * x * x * dx))
        self.i55 = (1.0 + kc.PITCH_ADDED_INERTIA_RATIO) * m * (kc.KYY_OVER_L * L) ** 2
        self.w5 = math.sqrt(self.c55 / self.i55)
        self.b55 = 2.0 * kc.PITCH_DAMPING_RATIO * self.w5 * self.i55
        if wave is not None:
            if not math.isinf(wave.depth):
                raise ValueError('the KCS simulator assumes deep water (wave.depth = inf)')
            self.hw = wave.heading
            self.chw, self.shw = math.cos(wave.heading), math.sin(wave.heading)
            area = float(np.sum(b * dx))
            mean_draught = VOLUME / area
            # component arrays (one component for a regular wave)
            self.ks = np.asarray(wave.wavenumbers, dtype=float)
            self.oms = np.asarray(wave.omegas, dtype=float)
            self.amps = np.asarray(wave.amplitudes, dtype=float)
            self.epss = np.asarray(wave.phases, dtype=float)
            self.smiths = np.exp(-self.ks * mean_draught)
            self.vol_depth = _volume_depth_factor(self.ks, mean_draught)
            c, tables = _excitation_tables(self.ks)
            self.c0 = float(c[0])
            self.dc = float(c[1] - c[0])
            self.nc = c.size
            self.tabs = tables
            self.multi = self.ks.size > 1
            # scalar copies for the fast single-component path
            self.k = float(self.ks[0])
            self.omega = float(self.oms[0])
            self.amp = float(self.amps[0])
            self.eps = float(self.epss[0])
            self.smith = float(self.smiths[0])
            self.vdf = float(self.vol_depth[0])
            t0 = tables[:, 0, :]
            self.tab = [list(t0[0].real), list(t0[0].imag), list(t0[1].real),
                        list(t0[1].imag), list(t0[2].real), list(t0[2].imag),
                        list(t0[3].real), list(t0[3].imag)]
            qd = RHO * G * float(np.sum(self.amps ** 2))
            self.xd = qd * B * B / L * kc.ADDED_RESISTANCE_HEAD
            self.yd = qd * L * kc.DRIFT_FORCE_BEAM
            self.nd = qd * L * L * kc.DRIFT_MOMENT

    def _tables(self, cchi):
        """Interpolate the eight single-component tables at ``cos chi`` [-]."""
        f = (cchi - self.c0) / self.dc
        i = int(f)
        i = min(max(i, 0), self.nc - 2)
        f -= i
        return [t[i] + f * (t[i + 1] - t[i]) for t in self.tab]

    def _tables_multi(self, cchi):
        """Interpolate the complex tables of every component at ``cos chi`` [-]."""
        f = (cchi - self.c0) / self.dc
        i = int(f)
        i = min(max(i, 0), self.nc - 2)
        f -= i
        lo = self.tabs[:, :, i]
        return lo + f * (self.tabs[:, :, i + 1] - lo)

    def wave_terms(self, t, xe, ye, psi_rep, heave, pitch):
        """
        First-order excitations and propeller orbital velocity at the ship's position.

        Parameters are time [s], REP earth position [m], REP yaw [rad], heave [m] and REP
        pitch [rad]. Returns heave force [N], REP pitch moment [N m], roll moment [N m], the
        orbital velocity along the body x axis at the propeller [m/s], the mean drift surge,
        sway (REP, left) forces [N] and REP yaw moment [N m], the propeller's REP earth
        position and z [m] (for the consistency check) and the first-order Froude-Krylov
        surge force [N].

        The surge force is ``-int dp/dx dV`` of the undisturbed pressure
        ``p = rho g a e^{kz} cos(theta)``: ``rho g a kappa D_v f_y sum A sin(theta) dx``, with
        ``A(x)`` the section area, ``f_y`` the beam factor ``sinc(k_y B / 2)`` and ``D_v`` the
        mean of ``e^{kz}`` over the mean draught ``V / A_w``.
        """
        if self.multi:
            return self._wave_terms_multi(t, xe, ye, psi_rep, heave, pitch)
        k = self.k
        th0 = k * (xe * self.chw + ye * self.shw) - self.omega * t + self.eps
        chi = self.hw - psi_rep
        cchi, schi = math.cos(chi), math.sin(chi)
        kx, ky = k * cchi, k * schi
        s0r, s0i, s1r, s1i, s3r, s3i, sar, sai = self._tables(cchi)
        c0, s0 = math.cos(th0), math.sin(th0)
        a = self.amp
        fy = _sinc(0.5 * ky * B)
        base = RHO * G * a * self.smith * fy
        f3 = base * (c0 * s0r - s0 * s0i)
        m5 = -base * (c0 * s1r - s0 * s1i)
        k4 = (-self.c_roll * a * ky * self.smith * _roll_beam_factor(0.5 * ky * B)
              * (s0 * s3r + c0 * s3i))
        x1 = RHO * G * a * kx * self.vdf * fy * VOLUME * (s0 * sar + c0 * sai)
        # orbital velocity at the propeller (deep water)
        cp, sp = math.cos(psi_rep), math.sin(psi_rep)
        xp = xe + self.x_p * cp
        yp = ye + self.x_p * sp
        zp = min(heave - self.x_p * math.sin(pitch) - self.z_p, 0.0)
        thp = th0 + kx * self.x_p
        uw = a * self.omega * math.exp(k * zp) * math.cos(thp) * cchi
        # mean drift (GUESS coefficients), REP body axes
        xd = self.xd * cchi * 0.5 * (1.0 - cchi)
        yd = self.yd * schi
        nd = -self.nd * math.sin(2.0 * chi)
        return f3, m5, k4, uw, xd, yd, nd, xp, yp, zp, x1

    def _wave_terms_multi(self, t, xe, ye, psi_rep, heave, pitch):
        """:meth:`wave_terms` summed over several components (long-crested sea)."""
        ks = self.ks
        th0 = ks * (xe * self.chw + ye * self.shw) - self.oms * t + self.epss
        chi = self.hw - psi_rep
        cchi, schi = math.cos(chi), math.sin(chi)
        kx, ky = ks * cchi, ks * schi
        s0, s1, s3, sa = self._tables_multi(cchi)
        e = np.exp(1j * th0)
        fy = np.sinc(0.5 * ky * B / math.pi)
        amps = self.amps
        base = RHO * G * amps * self.smiths * fy
        f3 = float(np.dot(base, (e * s0).real))
        m5 = -float(np.dot(base, (e * s1).real))
        k4 = -self.c_roll * float(np.dot(amps * ky * self.smiths
                                         * _roll_beam_factors(0.5 * ky * B), (e * s3).imag))
        x1 = RHO * G * VOLUME * float(np.dot(amps * kx * self.vol_depth * fy, (e * sa).imag))
        cp, sp = math.cos(psi_rep), math.sin(psi_rep)
        xp = xe + self.x_p * cp
        yp = ye + self.x_p * sp
        zp = min(heave - self.x_p * math.sin(pitch) - self.z_p, 0.0)
        thp = th0 + kx * self.x_p
        uw = float(np.dot(amps * self.oms * np.exp(ks * zp), np.cos(thp))) * cchi
        xd = self.xd * cchi * 0.5 * (1.0 - cchi)
        yd = self.yd * schi
        nd = -self.nd * math.sin(2.0 * chi)
        return f3, m5, k4, uw, xd, yd, nd, xp, yp, zp, x1

    def rhs(self, t, y, delta, want_diag=False):
        """
        Time derivative of the state at time ``t`` [s] with rudder angle ``delta`` [rad].

        State (MMG axes unless noted): u, v [m/s], r [rad/s], x0, y0 [m] (earth, y to
        starboard), psi [rad], roll [rad], roll rate [rad/s], heave [m, up], heave rate,
        pitch [rad, REP], pitch rate.
        """
        u, v, r, x0, y0, psi, phi, pr, zh, zhd, th, thd = y
        uu = math.hypot(u, v)
        if uu < 1e-6:
            uu = 1e-6
        beta = math.atan2(-v, u)
        rp = r * L / uu
        b2 = beta * beta
        # hull (YUT08 beta-r' polynomial)
        qu = self.qf * uu * uu
        xh = qu * (kc.X0 + kc.X_BB * b2 + self.x_br * beta * rp + kc.X_RR * rp * rp
                   + kc.X_BBBB * b2 * b2)
        yh = qu * (kc.Y_B * beta + self.y_r * rp + kc.Y_BBB * b2 * beta + kc.Y_BBR * b2 * rp
                   + kc.Y_BRR * beta * rp * rp + kc.Y_RRR * rp ** 3)
        nh = self.qm * uu * uu * (kc.N_B * beta + kc.N_R * rp + kc.N_BBB * b2 * beta
                                  + kc.N_BBR * b2 * rp + kc.N_BRR * beta * rp * rp
                                  + kc.N_RRR * rp ** 3)
        # waves
        if self.wave is not None:
            f3, m5, k4, uw, xd, yd, nd, xp, yp, zp, x1 = self.wave_terms(
                t, x0, -y0, -psi, zh, th)
        else:
            f3 = m5 = k4 = uw = xd = yd = nd = xp = yp = zp = x1 = 0.0
        # propeller (YY15 wake change, KP505)
        beta_p = beta - kc.XP_ND * rp
        c2 = kc.WAKE_C2_POS if beta_p > 0.0 else kc.WAKE_C2_NEG
        one_w = (1.0 - kc.WAKE_FRACTION_0) * (
            1.0 + (1.0 - math.exp(-kc.WAKE_C1 * abs(beta_p))) * (c2 - 1.0))
        n = self.n
        u_p = u * one_w - uw
        jp = u_p / (n * DP)
        kt, kq = kp505_coefficients(jp)
        thrust = RHO * n * n * DP ** 4 * kt
        torque = RHO * n * n * DP ** 5 * kq
        xp_force = (1.0 - kc.THRUST_DEDUCTION) * thrust
        # rudder
        kap, eta = kc.RUDDER_KAPPA, kc.RUDDER_ETA
        slip = u_p * (1.0 - kap) + kap * math.sqrt(
            u_p * u_p + 8.0 * max(kt, 0.0) * (n * DP) ** 2 / math.pi)
        u_r = kc.RUDDER_EPSILON * math.sqrt(eta * slip * slip + (1.0 - eta) * u_p * u_p)
        beta_r = beta - kc.LR_ND * rp
        gam = kc.GAMMA_R_POS if beta_r > 0.0 else kc.GAMMA_R_NEG
        v_r = uu * gam * beta_r
        alpha_r = delta - math.atan2(v_r, u_r)
        f_n = 0.5 * RHO * self.a_r * self.f_alpha * (u_r * u_r + v_r * v_r) * math.sin(alpha_r)
        sd, cd = math.sin(delta), math.cos(delta)
        xr = -kc.RUDDER_DRAG_FACTOR * f_n * sd
        yr = -(1.0 + kc.A_H) * f_n * cd
        nr = -(self.x_r + kc.A_H * self.x_h) * f_n * cd
        # MMG equations (YY15 eq. 4), drift forces converted from REP to MMG axes
        m, mx, my, xg = self.m, self.mx, self.my, self.xg
        fx = xh + xr + xp_force + xd + x1 + (m + my) * v * r + xg * m * r * r
        fy = yh + yr - yd - (m + mx) * u * r
        fn = nh + nr - nd - xg * m * u * r
        ud = fx / self.m_surge
        i11, i12, i22 = self.inv
        vd = i11 * fy + i12 * fn
        rd = i12 * fy + i22 * fn
        cps, sps = math.cos(psi), math.sin(psi)
        # roll: heel moment of the hydrodynamic lateral force acting h_lat below G
        y_hyd = yh + yr - my * vd - mx * u * r
        k_heel = -self.h_lat * y_hyd
        pd = (k_heel + k4 - self.b_roll * pr
              - kc.ROLL_QUADRATIC_DAMPING * self.i_roll * abs(pr) * pr
              - self.c_roll * math.sin(phi)) / self.i_roll
        zdd = (f3 - self.b33 * zhd - self.c33 * zh) / self.m33
        thdd = (m5 - self.b55 * thd - self.c55 * th) / self.i55
        dy = (ud, vd, rd, u * cps - v * sps, u * sps + v * cps, r, pr, pd, zhd, zdd, thd, thdd)
        if want_diag:
            return dy, (thrust, torque, uw, xp, yp, zp)
        return dy

    def steady_wave_state(self, xe, ye, psi_rep, speed):
        """Steady-state heave, pitch and roll (values and rates) at time 0 (linear RAOs)."""
        ks = self.ks
        th0 = ks * (xe * self.chw + ye * self.shw) + self.epss
        chi = self.hw - psi_rep
        ky = ks * math.sin(chi)
        s0, s1, s3, _ = self._tables_multi(math.cos(chi))
        we = self.oms - ks * speed * math.cos(chi)
        base = RHO * G * self.amps * self.smiths * np.sinc(0.5 * ky * B / math.pi)
        e = np.exp(1j * th0)
        out = []
        coeffs = (
            (base * s0, self.c33, self.m33, self.b33),
            (-base * s1, self.c55, self.i55, self.b55),
            (1j * self.c_roll * self.amps * ky * self.smiths
             * _roll_beam_factors(0.5 * ky * B) * s3,
             self.c_roll, self.i_roll, self.b_roll),
        )
        for fc, c, mm, bb in coeffs:
            xc = fc / (c - mm * we * we - 1j * bb * we) * e
            out.append((float(np.sum(xc.real)), float(np.sum((-1j * we * xc).real))))
        return out
