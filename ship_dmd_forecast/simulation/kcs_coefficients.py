# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
KCS particulars and MMG coefficients used by :mod:`ship_dmd_forecast.simulation.kcs`.

Sources
-------
[SIMMAN08]
    SIMMAN 2008 workshop, KRISO Container Ship (KCS) geometry and conditions, FORCE
    Technology / NMRI (public workshop pages): Lpp 230 m, B 32.2 m, d 10.8 m, CB 0.651,
    CM 0.985, propeller KP505 D 7.9 m, kzz 0.25 Lpp, KP505 open-water curves measured by NMRI.
[YUT08]
    Yoshimura, Y., Ueno, M. and Tsukada, Y. (2008), Analysis of steady hydrodynamic force
    components and prediction of manoeuvring ship motion with KVLCC1, KVLCC2 and KCS,
    Proc. SIMMAN 2008 workshop, Copenhagen. Hull derivatives in the drift-angle / yaw-rate
    (beta, r') form, rudder and propeller interaction coefficients for KCS.
[YY15]
    Yasukawa, H. and Yoshimura, Y. (2015), Introduction of MMG standard method for ship
    maneuvering predictions, J. Mar. Sci. Technol. 20:37-52 (model structure; the wake
    change coefficients C1, C2 are its KVLCC2 values).
[SB98]
    Schneekluth, H. and Bertram, V. (1998), Ship Design for Efficiency and Economy,
    2nd ed., Butterworth-Heinemann, ch. 1 (waterplane coefficient estimate).
[IMO02]
    IMO Resolution MSC.137(76) (2002), Standards for ship manoeuvrability, and its explanatory
    notes MSC/Circ.1053: rudder rate (35 deg to 30 deg on the other side within 28 s, i.e.
    2.32 deg/s at full scale).
[DNV10]
    DNV-RP-C205 (2010), Environmental conditions and environmental loads, sect. 3.5.5:
    JONSWAP spectrum and its recommended peak-enhancement factor 3.3 when no site data exist.
[ITTC17]
    ITTC Recommended Procedures 7.5-02-06-01 (2017), Free running model tests, and
    7.5-02-07-02.1 (2017), Seakeeping experiments: instrumentation of a free-running model
    (optical or carriage-based position tracking, inertial attitude sensor, rudder angle
    transducer, propeller dynamometer) and the accuracy classes quoted for them.

Values marked GUESS are judgement, kept as documented inputs: the IIHR model loading (GM,
kxx) was not published with the paper, and no KCS-specific seakeeping or drift-force data
were available when this module was written.

The [YUT08] numbers are as quoted from that paper in public manoeuvring code; they were not
re-read in the original proceedings. The calm-water turning test checks that they give the
expected turning indices (about 3 L).

All non-dimensional hull force coefficients use ``0.5 rho L d U^2`` (forces) and
``0.5 rho L^2 d U^2`` (moment), with ``U`` the actual speed, ``beta = atan(-v/u)`` (MMG axes,
y to starboard) and ``r' = r L / U``.

"""

# --- Particulars [SIMMAN08] -------------------------------------------------------------
LPP_FULL_M = 230.0
"""Length between perpendiculars at full scale [m]."""
BREADTH_FULL_M = 32.2
"""Moulded breadth at full scale [m]."""
DRAUGHT_FULL_M = 10.8
"""Design draught at full scale [m]."""
BLOCK_COEFFICIENT = 0.651
"""Block coefficient CB [-]."""
MIDSHIP_COEFFICIENT = 0.985
"""Midship section coefficient CM [-]."""
PROPELLER_DIAMETER_FULL_M = 7.9
"""KP505 diameter at full scale [m]."""
KZZ_OVER_L = 0.25
"""Yaw radius of gyration over Lpp [-] [SIMMAN08]."""
XG_FULL_M = -3.404
"""Longitudinal centre of gravity from midship, forward positive, full scale [m] [YUT08]."""

MODEL_SCALE = 85.2
"""Scale of the 2.7 m IIHR model (paper: L = 2.7 m)."""
FROUDE_NUMBER = 0.157
"""Approach Froude number of the paper's KCS turning circle [-]."""
WATER_DENSITY = 998.2
"""Fresh-water density at 20 deg C [kg/m^3] (IIHR wave basin is fresh water)."""

WATERPLANE_COEFFICIENT = (1.0 + 2.0 * BLOCK_COEFFICIENT) / 3.0
"""Waterplane coefficient CWP [-] from the estimate CWP = (1 + 2 CB)/3 [SB98]."""
PRISMATIC_COEFFICIENT = BLOCK_COEFFICIENT / MIDSHIP_COEFFICIENT
"""Longitudinal prismatic coefficient CP = CB / CM [-] (0.661) [SIMMAN08]; it sets the
power-law sectional-area curve ``A(x) = CM B d (1 - |2x/L|^q)``, ``q = CP / (1 - CP)``, whose
integral is the displacement volume (first-order surge force)."""

# --- Loading: GUESS ------------------------------------------------------------------------
GM_FULL_M = 0.60
"""Transverse metacentric height at full scale [m]. GUESS (IIHR loading not found)."""
KXX_OVER_B = 0.40
"""Roll radius of gyration over breadth [-]. GUESS."""
ROLL_ADDED_INERTIA_RATIO = 0.10
"""Roll added inertia over the dry roll inertia [-]. GUESS."""
KG_FULL_M = 12.96
"""Height of G above the keel at full scale [m]. GUESS: KM = KB + BM with Morrish's
KB = d (5/6 - CB/(3 CWP)) = 5.94 m and BM = C_IT B^3 L / (12 V) = 7.62 m
(C_IT = 0.096 + 0.89 CWP^2), minus GM 0.60 m."""
LATERAL_FORCE_DEPTH_OVER_D = 0.5
"""Depth of the centre of the lateral hull and rudder forces below the waterline over d [-].
GUESS (half draught)."""

# --- Hull derivatives, beta-r' form [YUT08] -----------------------------------------------
X0 = -0.0167
"""X'_0 = -R'_0, calm-water resistance at the approach Froude number [-]."""
X_BB = -0.0549
X_BR_MINUS_MY = -0.1084
"""(X'_beta r - m'_y): the beta r' term including the added-mass part m_y v r."""
X_RR = -0.0120
X_BBBB = -0.0417
Y_B = 0.2252
Y_R_MINUS_MX = 0.0398
"""(Y'_r - m'_x): the r' term including the added-mass part m_x u r."""
Y_BBB = 1.7179
Y_BBR = -0.4832
Y_BRR = 0.8341
Y_RRR = -0.0050
N_B = 0.1111
N_R = -0.0465
N_BBB = 0.1752
N_BBR = -0.6168
N_BRR = 0.0512
N_RRR = -0.0387

MX_ND = 0.0063
"""Surge added mass m'_x = m_x / (0.5 rho L^2 d) [-] [YUT08]."""
MY_ND = 0.155
"""Sway added mass m'_y [-] [YUT08]."""
JZ_ND = 0.0093
"""Yaw added moment of inertia J'_z = J_z / (0.5 rho L^4 d) [-] [YUT08]."""

# --- Propeller [YUT08] -----------------------------------------------------------------------
WAKE_FRACTION_0 = 1.0 - 0.645
"""Effective wake fraction in straight motion w_P0 [-]."""
THRUST_DEDUCTION = 1.0 - 0.793
"""Thrust deduction t_P [-]."""
XP_ND = -0.4565
"""Propeller position x'_P = x_P / L [-] ([YUT08] value marked as assumed)."""
WAKE_C1 = 2.0
"""Wake-change coefficient C1 of [YY15] (KVLCC2 value). GUESS for KCS."""
WAKE_C2_POS = 1.6
"""Wake-change coefficient C2 for beta_P > 0 [YY15] (KVLCC2 value). GUESS for KCS."""
WAKE_C2_NEG = 1.1
"""Wake-change coefficient C2 for beta_P < 0 [YY15] (KVLCC2 value). GUESS for KCS."""
PROPELLER_AXIS_DEPTH_OVER_D = 0.60
"""Depth of the propeller axis below the still waterline over the draught [-]. GUESS (axis
0.4 d above the keel, tip clearance about 0.05 D)."""

KP505_OPEN_WATER = (
    # J, KT, 10 KQ  (NMRI open-water test for SIMMAN 2008 [SIMMAN08])
    (0.00, 0.5327, 0.7517), (0.10, 0.4937, 0.7058), (0.15, 0.4719, 0.6813),
    (0.20, 0.4469, 0.6538), (0.25, 0.4208, 0.6232), (0.30, 0.3922, 0.5895),
    (0.35, 0.3657, 0.5589), (0.40, 0.3425, 0.5314), (0.45, 0.3143, 0.5008),
    (0.50, 0.2895, 0.4702), (0.55, 0.2647, 0.4396), (0.60, 0.2407, 0.4090),
    (0.65, 0.2162, 0.3784), (0.70, 0.1937, 0.3478), (0.75, 0.1688, 0.3172),
    (0.80, 0.1414, 0.2805), (0.85, 0.1148, 0.2468), (0.90, 0.0870, 0.2132),
    (0.95, 0.0581, 0.1704), (1.00, 0.0293, 0.1275), (1.05, -0.0033, 0.0786),
)
"""KP505 open-water table: advance ratio J, thrust coefficient KT, ten times KQ."""

# --- Rudder [YUT08] ---------------------------------------------------------------------------
RUDDER_AREA_RATIO = 1.0 / 54.86
"""Rudder area over L d [-]."""
RUDDER_ASPECT_RATIO = 2.164
"""Rudder aspect ratio [-]; lift slope f_alpha = 6.13 AR / (2.25 + AR) (Fujii's formula, as
used in [YY15])."""
RUDDER_EPSILON = 0.956
"""Wake ratio at rudder over propeller, epsilon [-]."""
RUDDER_ETA = 0.7979
"""Propeller diameter over rudder span, eta [-]."""
RUDDER_KAPPA = 0.633
"""Propeller slipstream coefficient kappa [-]."""
XR_ND = -0.5
"""Rudder position x'_R [-]."""
GAMMA_R_POS = 0.492
"""Flow-straightening coefficient for beta_R > 0 (starboard turn) [-]."""
GAMMA_R_NEG = 0.338
"""Flow-straightening coefficient for beta_R < 0 (port turn) [-]."""
LR_ND = -0.755
"""Effective rudder position for the flow straightening l'_R [-]."""
RUDDER_DRAG_FACTOR = 0.742
"""Steering resistance deduction factor 1 - t_R [-]."""
A_H = 0.361
"""Rudder force increase factor a_H [-]."""
XH_ND = -0.436
"""Position of the additional lateral force x'_H [-]."""

RUDDER_RATE_FULL_DEG_S = 2.32
"""Rudder rate at full scale [deg/s] [IMO02]; Froude-scaled by sqrt(scale) for the model."""

# --- Seakeeping: first-order responses (GUESS where stated) -------------------------------
HEAVE_ADDED_MASS_RATIO = 1.0
"""Heave added mass over displacement mass [-]. GUESS (typical of ship sections at
omega_e sqrt(L/g) of 2 to 4)."""
HEAVE_DAMPING_RATIO = 0.30
"""Heave damping as a fraction of critical [-]. GUESS (radiation damping raised by the
forward speed)."""
KYY_OVER_L = 0.25
"""Pitch radius of gyration over Lpp [-]. GUESS (usual value for container ships)."""
PITCH_ADDED_INERTIA_RATIO = 1.0
"""Pitch added inertia over dry pitch inertia [-]. GUESS."""
PITCH_DAMPING_RATIO = 0.35
"""Pitch damping as a fraction of critical [-]. GUESS (the pitch natural frequency, about
6.4 rad/s, lies near the head-sea encounter frequency, so this value sets the head-sea pitch
amplitude, about 0.5 k a here)."""
ROLL_DAMPING_RATIO = 0.06
"""Linear roll damping as a fraction of critical [-]. GUESS (bare hull plus bilge keels)."""
ROLL_QUADRATIC_DAMPING = 0.3
"""Quadratic roll damping ``b2`` in ``b2 I |p| p`` [1/rad], I the virtual roll inertia. GUESS."""

# --- Second-order mean drift forces (GUESS) -------------------------------------------------
ADDED_RESISTANCE_HEAD = 3.0
"""Mean added resistance in head waves at lambda/L = 1, R_AW / (rho g a^2 B^2 / L) [-].
GUESS, within the range of published KCS model tests at low Froude number."""
DRIFT_FORCE_BEAM = 0.03
"""Mean lateral drift force in beam waves, Y_D / (rho g a^2 L) [-]. GUESS (partial reflection;
a fully reflecting wall gives 0.5)."""
DRIFT_MOMENT = 0.008
"""Amplitude of the mean drift yaw moment, N_D / (rho g a^2 L^2) [-], turning the ship towards
beam waves. GUESS."""

# --- Irregular-wave variant [DNV10] ---------------------------------------------------------
JONSWAP_GAMMA = 3.3
"""Peak-enhancement factor of the irregular KCS sea [-] (the [DNV10] default; the basin's own
spectrum is not published)."""
JONSWAP_COMPONENTS = 96
"""Number of wave components of the irregular KCS sea [-]; their frequencies are drawn inside
equal bins, so a 150 s record does not repeat."""

# --- Basin instrumentation noise (GUESS within [ITTC17] accuracy classes) -------------------
BASIN_NOISE_STD = {
    'x': 1.0e-3, 'y': 1.0e-3, 'z': 0.5e-3,
    'roll': 0.02, 'pitch': 0.02, 'yaw': 0.05,
    'u': 2.0e-3, 'v': 2.0e-3, 'w': 2.0e-3,
    'p': 0.1, 'q': 0.1, 'r': 0.1,
    'rudder': 0.1,
    'thrust': 0.02, 'torque': 3.0e-4,
}
"""Standard deviations of white sensor noise on a 2.7 m free-running model: position
(optical/carriage tracking) 1 mm horizontal and 0.5 mm vertical [m]; roll, pitch 0.02 deg and
yaw 0.05 deg [deg]; velocities 2 mm/s [m/s] (differentiated tracking at 100 Hz); angular rates
0.1 deg/s [deg/s] (MEMS gyro noise over a 50 Hz bandwidth); rudder 0.1 deg [deg];
thrust 0.02 N [N] and torque 3e-4 N m [N m] (about 0.7 % of their means, dynamometer
cross-talk and electrical noise). GUESS: chosen inside the [ITTC17] accuracy classes."""
