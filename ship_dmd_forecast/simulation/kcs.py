# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
KCS 2.7 m model: starboard turning circle in waves (stand-in for the IIHR basin data).

Model
-----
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

Seas
----
``sea='regular'`` (the paper's lambda/L = 1, H/lambda = 1/60) or ``sea='jonswap'``: a
long-crested JONSWAP sea (DNV-RP-C205, gamma 3.3, 96 components drawn inside frequency bins)
with Hs equal to the regular H and the same mean period T1 = 2 pi m0/m1. Every first-order
term is summed over the components at the ship's position; the mean drift forces use
``sum a_i^2`` in place of ``a^2`` (slowly varying second-order drift is not modelled).

Basin-like runs
---------------
:data:`BASIN_SENSOR_NOISE` is the instrumentation noise of a free-running basin model (white
Gaussian, independent per channel and sample; values and rationale in
:data:`~ship_dmd_forecast.simulation.kcs_coefficients.BASIN_NOISE_STD`), applied by the bag
writer. The model is released at U0 (no acceleration phase) and the rudder executed after
``approach_s``.

Frames
------
Integration uses the MMG axes; outputs follow REP 103 (earth x, y left, z up; body x forward,
y left, z up). Roll keeps its sign, pitch, yaw, v, w, q, r, earth y and the rudder angle change
sign: a starboard turn has a negative yaw rate and a negative rudder angle in the record.
Yaw is continuous (not wrapped). Position, velocities and the recorded wave elevation refer
to midship at the still waterline (G lies 0.04 m aft of it).

Not modelled: first-order sway/yaw wave forces, surge diffraction, heave-pitch coupling,
wave effects on the hull manoeuvring derivatives, slowly varying drift, propeller
ventilation, nonlinear roll restoring, sensor bias and drift.

"""
import bisect
import math

import numpy as np
from scipy.optimize import brentq
from ship_dmd_forecast.simulation import kcs_coefficients as kc
from ship_dmd_forecast.simulation.record import ShipRecord
from ship_dmd_forecast.simulation.waves import (G_STANDARD, jonswap_spectrum, jonswap_wave,
                                                RegularWave)

SIMULATOR_VERSION = 'kcs-mmg-2ts-2.0'
"""Version string stored in the record metadata."""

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

WAVE_LENGTH_OVER_L = 1.0
WAVE_STEEPNESS = 1.0 / 60.0

BASIN_SENSOR_NOISE = {
    'model': 'white Gaussian, independent per channel and sample: instrumentation of a '
             'free-running basin model (GUESS within the ITTC 7.5-02-06-01 accuracy classes; '
             'kcs_coefficients.BASIN_NOISE_STD)',
    'std': {name: (math.radians(value) if name in ('roll', 'pitch', 'yaw', 'p', 'q', 'r',
                                                   'rudder') else value)
            for name, value in kc.BASIN_NOISE_STD.items()},
    'units': 'm, rad, m/s, rad/s, rad; thrust N, torque N m',
}
"""Sensor noise model of the basin-like KCS bags (writer format, SI units and radians)."""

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


def _hull_shape(n_strips=60):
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
    x, dx, b, area = _hull_shape()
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


class _Model:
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
        x, dx, b, _ = _hull_shape()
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


def _rudder_angle(t, t_exec, target, rate):
    """Rate-limited rudder angle [rad] (MMG sign) at time ``t`` [s]."""
    if t <= t_exec:
        return 0.0
    mag = min(abs(target), rate * (t - t_exec))
    return math.copysign(mag, target)


def jonswap_peak_period(mean_period_s, gamma=kc.JONSWAP_GAMMA):
    """
    Peak period [s] of the JONSWAP spectrum whose mean period ``T1 = 2 pi m0 / m1`` is given.

    The moments are integrated over the band ``0.5 wp`` to ``4 wp`` that
    :func:`~ship_dmd_forecast.simulation.waves.jonswap_wave` draws from (T1 / Tp = 0.83 for
    gamma 3.3).

    Parameters
    ----------
    mean_period_s : float
        Mean wave period T1 [s].
    gamma : float, optional
        Peak-enhancement factor [-].

    Returns
    -------
    float
        Peak period Tp [s].

    """
    wp = 1.0
    w = np.linspace(0.5 * wp, 4.0 * wp, 20001)
    spec = jonswap_spectrum(w, 1.0, 2.0 * math.pi / wp, gamma)
    ratio = (2.0 * math.pi * np.trapezoid(spec, w) / np.trapezoid(w * spec, w)) / (2.0 * math.pi)
    return float(mean_period_s) / ratio


def simulate(duration_s, seed, dt_s=0.01, waves=True, rudder_deg=35.0, approach_s=10.0,
             wave_heading_deg=180.0, wave_length_over_l=WAVE_LENGTH_OVER_L,
             wave_steepness=WAVE_STEEPNESS, propeller_rps=None, sea='regular',
             gamma=kc.JONSWAP_GAMMA, n_components=kc.JONSWAP_COMPONENTS):
    """
    Simulate the KCS model's turning circle in regular or irregular waves (or calm water).

    The model approaches straight ahead at ``U0`` (Fr 0.157) along earth +x for
    ``approach_s``, then the rudder moves at the Froude-scaled IMO rate (2.32 deg/s full scale,
    21.4 deg/s model scale) to ``rudder_deg`` and is held there for the rest of the run.

    Parameters
    ----------
    duration_s : float
        Simulated time [s].
    seed : int
        Seed of :func:`numpy.random.default_rng`. It draws the wave phase (uniform in
        ``[0, 2 pi)``), an initial heading offset (uniform, +-0.5 deg), an initial speed
        offset (uniform, +-0.5 % of U0) and, for ``sea='jonswap'``, the seed of the wave
        components.
    dt_s : float, optional
        Fixed integration and output step [s] (classical 4th-order Runge-Kutta).
    waves : bool, optional
        Regular waves on (default) or calm water.
    rudder_deg : float, optional
        Rudder angle [deg], positive to starboard (turning the ship to starboard); the record
        stores the REP 103 sign (negative for a starboard rudder).
    approach_s : float, optional
        Straight approach before the rudder is executed [s].
    wave_heading_deg : float, optional
        Direction the waves travel to [deg], counter-clockwise from earth x; the default 180
        gives head waves during the approach.
    wave_length_over_l : float, optional
        Wave length over ship length [-] (paper: 1).
    wave_steepness : float, optional
        Wave height over wave length [-] (paper: 1/60).
    propeller_rps : float, optional
        Propeller rate [rev/s]; default the calm-water self-propulsion point at U0.
    sea : {'regular', 'jonswap'}, optional
        ``'regular'``: one wave of length ``wave_length_over_l L`` and height
        ``wave_steepness`` times that length. ``'jonswap'``: a long-crested JONSWAP sea with
        the same significant height (Hs = H) and the same mean period
        ``T1 = 2 pi m0 / m1`` as that regular wave (:func:`jonswap_peak_period`).
    gamma : float, optional
        JONSWAP peak-enhancement factor [-] (``sea='jonswap'``).
    n_components : int, optional
        Number of JONSWAP components [-] (``sea='jonswap'``).

    Returns
    -------
    ShipRecord
        ``case='kcs'``, ``frame_id='earth'``, thrust [N] and torque [N m] filled; the
        reference point is midship at the waterline.

    """
    if not (math.isfinite(duration_s) and duration_s > 0.0):
        raise ValueError('duration_s must be positive')
    if not (math.isfinite(dt_s) and 0.0 < dt_s <= 0.05):
        raise ValueError('dt_s must be in (0, 0.05] s')
    if not (math.isfinite(approach_s) and approach_s >= 0.0):
        raise ValueError('approach_s must be non-negative')
    if not (math.isfinite(rudder_deg) and abs(rudder_deg) <= 45.0):
        raise ValueError('rudder_deg must be within +-45 deg')
    if not math.isfinite(wave_heading_deg):
        raise ValueError('wave_heading_deg must be finite')
    if not (wave_length_over_l > 0.0 and 0.0 < wave_steepness < 1.0 / 7.0):
        raise ValueError('need wave_length_over_l > 0 and 0 < wave_steepness < 1/7')
    if sea not in ('regular', 'jonswap'):
        raise ValueError("sea must be 'regular' or 'jonswap'")
    if sea == 'jonswap' and not (int(n_components) >= 2 and gamma >= 1.0):
        raise ValueError('a JONSWAP sea needs n_components >= 2 and gamma >= 1')
    rng = np.random.default_rng(seed)
    wave_phase = float(rng.uniform(0.0, 2.0 * math.pi))
    dpsi0 = math.radians(float(rng.uniform(-0.5, 0.5)))
    du0 = float(rng.uniform(-0.005, 0.005)) * U0
    sea_seed = int(rng.integers(2 ** 31))
    rps = self_propulsion_rps() if propeller_rps is None else float(propeller_rps)
    if not (rps > 0.0 and math.isfinite(rps)):
        raise ValueError('propeller_rps must be positive')
    wave_length = wave_length_over_l * L
    wave_height = wave_steepness * wave_length
    wave = None
    sea_meta = {'sea_state': 'calm' if not waves else sea}
    if waves and sea == 'regular':
        wave = RegularWave.from_length(wave_height, wave_length,
                                       math.radians(wave_heading_deg), phase_rad=wave_phase)
    elif waves:
        period = 2.0 * math.pi / RegularWave.from_length(
            wave_height, wave_length, 0.0).omega
        tp = jonswap_peak_period(period, gamma)
        wave = jonswap_wave(wave_height, tp, gamma, math.radians(wave_heading_deg), sea_seed,
                            n_components=int(n_components))
        m0 = float(np.sum(wave.amplitudes ** 2))
        sea_meta.update({
            'spectrum': wave.metadata['spectrum'], 'hs_m': wave_height, 'tp_s': float(tp),
            'gamma': float(gamma), 'n_wave_components': int(n_components),
            'wave_seed': sea_seed, 'target_mean_period_s': period,
            'mean_wave_period_s': float(2.0 * math.pi * m0
                                        / np.sum(wave.amplitudes ** 2 * wave.omegas)),
            'wave_components': {'amplitudes_m': wave.amplitudes.tolist(),
                                'omegas_rad_s': wave.omegas.tolist(),
                                'phases_rad': wave.phases.tolist()}})
    model = _Model(rps, wave)

    n_steps = int(round(duration_s / dt_s))
    t = dt_s * np.arange(n_steps + 1)
    u0 = U0 + du0
    psi0_m = -dpsi0                         # MMG yaw of the REP heading offset
    state = [u0, 0.0, 0.0, 0.0, 0.0, psi0_m, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    if wave is not None:
        (z3, z3d), (th5, th5d), (ph, phd) = model.steady_wave_state(0.0, 0.0, dpsi0, u0)
        state[6:12] = [ph, phd, z3, z3d, th5, th5d]
    target = math.radians(rudder_deg)
    rate = math.radians(kc.RUDDER_RATE_FULL_DEG_S) * math.sqrt(SCALE)
    states = np.empty((n_steps + 1, 12))
    diag = np.empty((n_steps + 1, 6))
    rudder = np.empty(n_steps + 1)
    rhs = model.rhs
    h = dt_s
    y = tuple(state)
    for i in range(n_steps + 1):
        ti = i * h
        d0 = _rudder_angle(ti, approach_s, target, rate)
        k1, dg = rhs(ti, y, d0, True)
        states[i] = y
        diag[i] = dg
        rudder[i] = d0
        if i == n_steps:
            break
        dm = _rudder_angle(ti + 0.5 * h, approach_s, target, rate)
        d1 = _rudder_angle(ti + h, approach_s, target, rate)
        y2 = tuple(a + 0.5 * h * b for a, b in zip(y, k1))
        k2 = rhs(ti + 0.5 * h, y2, dm)
        y3 = tuple(a + 0.5 * h * b for a, b in zip(y, k2))
        k3 = rhs(ti + 0.5 * h, y3, dm)
        y4 = tuple(a + h * b for a, b in zip(y, k3))
        k4 = rhs(ti + h, y4, d1)
        y = tuple(a + h / 6.0 * (b1 + 2.0 * b2 + 2.0 * b3 + b4)
                  for a, b1, b2, b3, b4 in zip(y, k1, k2, k3, k4))
        if not all(math.isfinite(c) for c in y):
            raise RuntimeError('KCS integration diverged at t = %.2f s' % (ti + h))
    return _assemble(t, states, diag, rudder, wave, run={
        'seed': seed, 'rps': rps, 'approach_s': approach_s, 'rudder_deg': rudder_deg,
        'wave_height': wave_height, 'wave_length': wave_length, 'wave_phase': wave_phase,
        'wave_heading_deg': wave_heading_deg, 'dpsi0': dpsi0, 'du0': du0, 'dt_s': dt_s,
        'sea': sea_meta})


def _assemble(t, s, diag, rudder_m, wave, run):
    """Convert the MMG-axes history to a REP 103 :class:`ShipRecord`."""
    u, v, r, x0, y0, psi = (s[:, j] for j in range(6))
    phi, phid, zh, zhd, th, thd = (s[:, j] for j in range(6, 12))
    xe, ye, yaw = x0, -y0, -psi
    cps, sps = np.cos(psi), np.sin(psi)
    vx = u * cps - v * sps
    vy = -(u * sps + v * cps)
    vz = zhd
    # body velocity: R^T v_earth with R = Rz(yaw) Ry(pitch) Rx(roll)
    cy, sy = np.cos(yaw), np.sin(yaw)
    cth, sth = np.cos(th), np.sin(th)
    cph, sph = np.cos(phi), np.sin(phi)
    r11, r12, r13 = cy * cth, cy * sth * sph - sy * cph, cy * sth * cph + sy * sph
    r21, r22, r23 = sy * cth, sy * sth * sph + cy * cph, sy * sth * cph - cy * sph
    r31, r32, r33 = -sth, cth * sph, cth * cph
    ub = r11 * vx + r21 * vy + r31 * vz
    vb = r12 * vx + r22 * vy + r32 * vz
    wb = r13 * vx + r23 * vy + r33 * vz
    yawd = -r
    pb = phid - yawd * sth
    qb = thd * cph + yawd * cth * sph
    rb = -thd * sph + yawd * cth * cph
    position = np.column_stack([xe, ye, zh])
    euler = np.column_stack([phi, th, yaw])
    body = np.column_stack([ub, vb, wb, pb, qb, rb])
    meta_in = run
    t_exec = meta_in['approach_s']
    turning = t >= t_exec
    if not np.any(turning):
        turning = np.ones_like(t, dtype=bool)
    meta = {
        'case': 'kcs', 'seed': meta_in['seed'], 'simulator_version': SIMULATOR_VERSION,
        'model_scale': SCALE, 'lpp_m': L, 'breadth_m': B, 'draught_m': D,
        'froude': kc.FROUDE_NUMBER, 'nominal_speed_m_s': U0,
        'propeller_rps': meta_in['rps'], 'rudder_deg_starboard': meta_in['rudder_deg'],
        'rudder_execute_s': t_exec, 'dt_s': meta_in['dt_s'],
        'initial_heading_offset_rad': meta_in['dpsi0'],
        'initial_speed_offset_m_s': meta_in['du0'],
        'reference_point': 'midship, still waterline', 'yaw_continuous': True,
        'waves': wave is not None,
        'model': 'MMG 3-DOF (Yasukawa & Yoshimura 2015) + 1-DOF roll, KCS coefficients of '
                 'Yoshimura, Ueno & Tsukada (2008); two-time-scale wave effects (Yasukawa '
                 '2023; Zhang, Zou & Deng 2017); first-order Froude-Krylov surge force',
        'guess_inputs': {'gm_full_m': kc.GM_FULL_M, 'kxx_over_b': kc.KXX_OVER_B,
                         'kg_full_m': kc.KG_FULL_M,
                         'heave_damping_ratio': kc.HEAVE_DAMPING_RATIO,
                         'pitch_damping_ratio': kc.PITCH_DAMPING_RATIO,
                         'roll_damping_ratio': kc.ROLL_DAMPING_RATIO,
                         'added_resistance_head': kc.ADDED_RESISTANCE_HEAD,
                         'drift_force_beam': kc.DRIFT_FORCE_BEAM,
                         'drift_moment': kc.DRIFT_MOMENT},
    }
    meta.update(meta_in['sea'])
    if wave is not None and wave.n_components > 1:
        elevation = np.asarray(wave.elevation(t, xe, ye), dtype=float)
        uxw, uyw, _ = wave.orbital_velocity(t, diag[:, 3], diag[:, 4], diag[:, 5])
        along = np.asarray(uxw) * np.cos(yaw) + np.asarray(uyw) * np.sin(yaw)
        if not np.allclose(along, diag[:, 2], rtol=1e-9, atol=1e-12):
            raise RuntimeError('propeller orbital velocity disagrees with the wave field')
        # encounter frequency of each component over the turn; its variance-weighted mean
        # of |w_e| gives the mean encounter period 2 pi m0 / m1(|w_e|)
        along_waves = (vx * math.cos(wave.heading) + vy * math.sin(wave.heading))[turning]
        var = wave.amplitudes ** 2
        we_abs = np.abs(wave.omegas[None, :] - wave.wavenumbers[None, :] * along_waves[:, None])
        m1 = float(np.mean(we_abs @ var))
        speed_range = (float(along_waves.min()), float(along_waves.max()))
        k_mean = float(np.sum(var * wave.wavenumbers) / np.sum(var))
        w_mean = float(np.sum(var * wave.omegas) / np.sum(var))
        meta.update({
            'wave_height_m': meta_in['wave_height'], 'wave_length_m': meta_in['wave_length'],
            'wave_heading_deg': float(meta_in['wave_heading_deg']),
            'mean_encounter_period_s': float(2.0 * math.pi * np.sum(var) / m1),
            'encounter_frequency_range_rad_s': [w_mean - k_mean * speed_range[1],
                                                w_mean - k_mean * speed_range[0]],
            'encounter_frequency_note': 'range at the variance-weighted mean wave number',
        })
    elif wave is not None:
        k = wave.k
        we = wave.omega - k * (vx * math.cos(wave.heading) + vy * math.sin(wave.heading))
        elevation = np.asarray(wave.elevation(t, xe, ye), dtype=float)
        # consistency of the closed-form propeller inflow with the wave field's kinematics
        uxw, uyw, _ = wave.orbital_velocity(t, diag[:, 3], diag[:, 4], diag[:, 5])
        along = np.asarray(uxw) * np.cos(yaw) + np.asarray(uyw) * np.sin(yaw)
        if not np.allclose(along, diag[:, 2], rtol=1e-9, atol=1e-12):
            raise RuntimeError('propeller orbital velocity disagrees with the wave field')
        wt = np.abs(we[turning])
        meta.update({
            'wave_height_m': meta_in['wave_height'], 'wave_length_m': meta_in['wave_length'],
            'wave_omega_rad_s': wave.omega, 'wave_number_rad_m': k,
            'wave_heading_deg': float(meta_in['wave_heading_deg']),
            'wave_phase_rad': meta_in['wave_phase'],
            'mean_encounter_period_s': float(2.0 * math.pi / np.mean(wt)),
            'encounter_frequency_min_rad_s': float(np.min(we[turning])),
            'encounter_frequency_max_rad_s': float(np.max(we[turning])),
            'encounter_frequency_range_rad_s': [float(np.min(we[turning])),
                                                float(np.max(we[turning]))],
        })
    else:
        elevation = np.zeros_like(t)
        meta.update({'wave_height_m': 0.0, 'wave_length_m': None, 'wave_omega_rad_s': None,
                     'wave_heading_deg': None, 'mean_encounter_period_s': None,
                     'encounter_frequency_range_rad_s': None})
    return ShipRecord(case='kcs', time=t, position=position, euler=euler, body_velocity=body,
                      rudder=-rudder_m, wave_elevation=elevation, frame_id='earth',
                      thrust=diag[:, 0].copy(), torque=diag[:, 1].copy(), metadata=meta)


def turning_indices(record):
    """
    Advance and tactical diameter of a starboard turn, over the model length.

    Parameters
    ----------
    record : ShipRecord
        A KCS record whose heading has turned through at least 180 deg after the rudder
        execute (``metadata['rudder_execute_s']``).

    Returns
    -------
    tuple of float
        ``(advance / L, tactical diameter / L)`` [-]: the distance along, and to starboard
        of, the approach heading at 90 deg and 180 deg of heading change, measured from the
        position at the rudder execute.

    """
    i0 = int(np.searchsorted(record.time, record.metadata['rudder_execute_s']))
    yaw = record.euler[:, 2]
    turn = -(yaw - yaw[i0])
    if turn.max() < math.pi:
        raise ValueError('the record does not turn through 180 deg')
    yaw0 = yaw[i0]
    rel = record.position[:, :2] - record.position[i0, :2]
    along = rel[:, 0] * math.cos(yaw0) + rel[:, 1] * math.sin(yaw0)
    starboard = rel[:, 0] * math.sin(yaw0) - rel[:, 1] * math.cos(yaw0)
    return (_crossing(turn, along, 0.5 * math.pi) / L, _crossing(turn, starboard, math.pi) / L)


def _crossing(turn, values, level):
    """Linear interpolation of ``values`` at the first up-crossing of ``level`` by ``turn``."""
    i = int(np.argmax(turn >= level))
    f = (level - turn[i - 1]) / (turn[i] - turn[i - 1])
    return float(values[i - 1] + f * (values[i] - values[i - 1]))


def band_fraction(time, values, band, t_from=0.0):
    """
    Fraction of the variance of a signal that lies in a frequency band.

    The samples from ``t_from`` on are detrended (least-squares line), Hann-windowed and
    transformed; the fraction is the periodogram's sum over ``band`` over its sum above zero
    frequency.

    Parameters
    ----------
    time : array_like
        Uniform sample times [s].
    values : array_like
        The signal (any unit).
    band : tuple of float
        Lower and upper angular frequency [rad/s].
    t_from : float, optional
        Start of the analysed part [s].

    Returns
    -------
    tuple of float
        ``(fraction [-], std in the band [unit of values])``.

    """
    time = np.asarray(time, dtype=float)
    keep = time >= t_from
    t, x = time[keep], np.asarray(values, dtype=float)[keep]
    x = x - np.polyval(np.polyfit(t, x, 1), t)
    spec = np.abs(np.fft.rfft(x * np.hanning(x.size))) ** 2
    freq = 2.0 * math.pi * np.fft.rfftfreq(x.size, t[1] - t[0])
    inside = (freq >= band[0]) & (freq <= band[1])
    fraction = float(spec[inside].sum() / spec[1:].sum())
    return fraction, math.sqrt(fraction) * float(x.std())


def surge_encounter_fraction(record):
    """
    Share of the steady-turn surge-velocity variance at the encounter frequency.

    The slow turn is removed by keeping only the record after the heading has turned through
    360 deg (the approach and the speed loss of the first circle) and a linear trend; what
    remains still holds the once-per-circle speed change of the turn in waves. The band is
    the record's encounter-frequency range widened by 15 % on either side.

    Parameters
    ----------
    record : ShipRecord
        A KCS record in waves that turns through more than 360 deg.

    Returns
    -------
    tuple of float
        ``(fraction [-], std of u in the band [m/s])``.

    """
    i0 = int(np.searchsorted(record.time, record.metadata['rudder_execute_s']))
    turn = -(record.euler[:, 2] - record.euler[i0, 2])
    if turn.max() < 2.5 * math.pi:
        raise ValueError('the record must turn through 450 deg')
    t_from = float(record.time[int(np.argmax(turn >= 2.0 * math.pi))])
    lo, hi = record.metadata['encounter_frequency_range_rad_s']
    return band_fraction(record.time, record.body_velocity[:, 0], (0.85 * lo, 1.15 * hi),
                         t_from)


def main(argv=None):
    """
    Run the KCS simulator from the command line, print its checks, optionally write a bag.

    ``python -m ship_dmd_forecast.simulation.kcs --duration 150 --seed 2307 [--sea jonswap]
    [--calm] [--approach 10] [--noise basin --noise-seed 1] [--out BAG]``.

    Parameters
    ----------
    argv : list of str, optional
        Arguments; default ``sys.argv[1:]``.

    Returns
    -------
    int
        Exit status 0.

    """
    import argparse
    parser = argparse.ArgumentParser(
        prog='python -m ship_dmd_forecast.simulation.kcs',
        description='Run the KCS turning-circle simulator and print its checks.')
    parser.add_argument('--duration', type=float, default=150.0, help='simulated time [s]')
    parser.add_argument('--seed', type=int, default=0, help='simulator seed')
    parser.add_argument('--sea', choices=('regular', 'jonswap'), default='regular')
    parser.add_argument('--calm', action='store_true', help='calm water')
    parser.add_argument('--approach', type=float, default=10.0, help='approach time [s]')
    parser.add_argument('--rudder', type=float, default=35.0, help='rudder angle [deg]')
    parser.add_argument('--noise', choices=('none', 'basin'), default='none',
                        help='sensor noise of the written bag')
    parser.add_argument('--noise-seed', type=int, default=0, help='seed of the sensor noise')
    parser.add_argument('--out', help='write the run as a bag directory (replaced)')
    args = parser.parse_args(argv)
    record = simulate(args.duration, args.seed, waves=not args.calm, sea=args.sea,
                      approach_s=args.approach, rudder_deg=args.rudder)
    md = record.metadata
    print(f'KCS {md["sea_state"]}, seed {args.seed}, {args.duration:g} s, '
          f'{record.time.size} samples')
    i0 = int(np.searchsorted(record.time, md['rudder_execute_s']))
    turns = abs(record.euler[-1, 2] - record.euler[i0, 2]) / (2.0 * math.pi)
    print(f'circles after the execute: {turns:.2f}')
    try:
        advance, tactical = turning_indices(record)
        print(f'advance {advance:.3f} L, tactical diameter {tactical:.3f} L')
    except ValueError:
        pass
    if not args.calm:
        lo, hi = md['encounter_frequency_range_rad_s']
        print(f'mean encounter period {md["mean_encounter_period_s"]:.3f} s, '
              f'encounter frequency {lo:.2f}-{hi:.2f} rad/s')
        try:
            fraction, std = surge_encounter_fraction(record)
            print(f'u at the encounter frequency: {100.0 * fraction:.1f} % of the steady-turn '
                  f'variance, std {1000.0 * std:.1f} mm/s')
        except ValueError:
            pass
    if args.out:
        from ship_dmd_forecast.bagio.writer import write_bag
        noise = BASIN_SENSOR_NOISE if args.noise == 'basin' else None
        write_bag(record, args.out, noise=noise, seed=args.noise_seed, overwrite=True)
        print(f'wrote {args.out}')
    return 0


if __name__ == '__main__':
    import sys
    sys.exit(main())
