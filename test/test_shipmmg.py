# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
KCS calm-water turning circle against an independent MMG implementation (``shipmmg``).

``shipmmg`` (PyPI, MIT licence, pinned in requirements-dev.txt) integrates the 3-DOF MMG
equations of Yasukawa & Yoshimura (2015) in their ``v' = v / U`` form. The project's KCS
coefficients (:mod:`ship_dmd_forecast.simulation.kcs_coefficients`, Yoshimura, Ueno &
Tsukada 2008, drift-angle form ``beta = atan(-v/u)``) map into that form as follows:

==========================  ===============================================================
shipmmg                     project
==========================  ===============================================================
``R_0_dash``                ``-X0``
``X_vv``, ``X_rr``          ``X_BB``, ``X_RR``
``X_vr``                    ``-(X_BR_MINUS_MY + MY_ND)`` (shipmmg adds ``(m + m_y) v r``)
``X_vvvv``                  ``X_BBBB``
``Y_v``, ``Y_vvv``          ``-Y_B``, ``-Y_BBB`` (``beta ~ -v'``)
``Y_r``                     ``Y_R_MINUS_MX + MX_ND`` (shipmmg adds ``-(m + m_x) u r``)
``Y_vvr``, ``Y_vrr``        ``Y_BBR``, ``-Y_BRR``
``Y_rrr``                   ``Y_RRR``
``N_v``, ``N_vvv``          ``-N_B``, ``-N_BBB``
``N_r``, ``N_rrr``          ``N_R``, ``N_RRR``
``N_vvr``, ``N_vrr``        ``N_BBR``, ``-N_BRR``
``k_0``, ``k_1``, ``k_2``   least-squares quadratic through the KP505 table, J 0 to 0.7
``t_R``                     ``1 - RUDDER_DRAG_FACTOR``
``x_R``, ``x_H``            ``XR_ND L``, ``XH_ND L`` (dimensional)
``l_R``, ``x_P``            ``LR_ND``, ``XP_ND`` (non-dimensional)
``w_P0``, ``t_P``           ``WAKE_FRACTION_0``, ``THRUST_DEDUCTION``
==========================  ===============================================================

The rest (rudder area, aspect-ratio lift slope, epsilon, eta, kappa, gamma_R, a_H, masses
and added masses, x_G, kzz) carries over unchanged. Four model choices still differ, so the
two agree only to a few per cent: shipmmg's wake change ``w_P0 exp(-4 beta_P^2)`` against
the C1/C2 form of Yasukawa & Yoshimura (2015); its quadratic KT against the KP505 table;
``v'`` against ``beta``; and its drift angle taken at G instead of midship.
"""
import math

import numpy as np
import pytest
from ship_dmd_forecast.simulation import kcs
from ship_dmd_forecast.simulation import kcs_coefficients as kc

shipmmg = pytest.importorskip('shipmmg', reason='shipmmg is a test dependency (requirements-dev)')
from shipmmg.mmg_3dof import (Mmg3DofBasicParams, Mmg3DofManeuveringParams,  # noqa: E402
                              simulate_mmg_3dof)


def shipmmg_parameters():
    """Return shipmmg's basic and manoeuvring parameters for the 2.7 m KCS model."""
    rho, lpp, d = kcs.RHO, kcs.L, kcs.D
    table = np.array(kc.KP505_OPEN_WATER)
    fit = table[:, 0] <= 0.7
    k2, k1, k0 = np.polyfit(table[fit, 0], table[fit, 1], 2)
    m = kcs.MASS
    aspect = kc.RUDDER_ASPECT_RATIO
    basic = Mmg3DofBasicParams(
        L_pp=lpp, B=kcs.B, d=d, x_G=kc.XG_FULL_M / kcs.SCALE, D_p=kcs.DP, m=m,
        I_zG=m * (kc.KZZ_OVER_L * lpp) ** 2, A_R=kc.RUDDER_AREA_RATIO * lpp * d,
        η=kc.RUDDER_ETA, m_x=kc.MX_ND * 0.5 * rho * lpp ** 2 * d,
        m_y=kc.MY_ND * 0.5 * rho * lpp ** 2 * d, J_z=kc.JZ_ND * 0.5 * rho * lpp ** 4 * d,
        f_α=6.13 * aspect / (2.25 + aspect), ϵ=kc.RUDDER_EPSILON,
        t_R=1.0 - kc.RUDDER_DRAG_FACTOR, x_R=kc.XR_ND * lpp, a_H=kc.A_H, x_H=kc.XH_ND * lpp,
        γ_R_minus=kc.GAMMA_R_NEG, γ_R_plus=kc.GAMMA_R_POS, l_R=kc.LR_ND, κ=kc.RUDDER_KAPPA,
        t_P=kc.THRUST_DEDUCTION, w_P0=kc.WAKE_FRACTION_0, x_P=kc.XP_ND)
    manoeuvring = Mmg3DofManeuveringParams(
        k_0=k0, k_1=k1, k_2=k2, R_0_dash=-kc.X0, X_vv_dash=kc.X_BB,
        X_vr_dash=-(kc.X_BR_MINUS_MY + kc.MY_ND), X_rr_dash=kc.X_RR, X_vvvv_dash=kc.X_BBBB,
        Y_v_dash=-kc.Y_B, Y_r_dash=kc.Y_R_MINUS_MX + kc.MX_ND, Y_vvv_dash=-kc.Y_BBB,
        Y_vvr_dash=kc.Y_BBR, Y_vrr_dash=-kc.Y_BRR, Y_rrr_dash=kc.Y_RRR,
        N_v_dash=-kc.N_B, N_r_dash=kc.N_R, N_vvv_dash=-kc.N_BBB, N_vvr_dash=kc.N_BBR,
        N_vrr_dash=-kc.N_BRR, N_rrr_dash=kc.N_RRR)
    return basic, manoeuvring


def shipmmg_turning_indices(u0, rps, duration_s=80.0, dt_s=0.01):
    """Advance / L and tactical diameter / L of shipmmg's 35 deg starboard turn from ``u0``."""
    basic, manoeuvring = shipmmg_parameters()
    t = dt_s * np.arange(int(round(duration_s / dt_s)) + 1)
    rate = math.radians(kc.RUDDER_RATE_FULL_DEG_S) * math.sqrt(kcs.SCALE)
    delta = np.minimum(rate * t, math.radians(35.0))
    sol = simulate_mmg_3dof(basic, manoeuvring, t, delta, np.full(t.size, rps), u0=u0,
                            ρ=kcs.RHO, rtol=1e-9, atol=1e-11, max_step=0.05)
    assert sol.success
    x, y, psi = sol.sol(t)[3:6]
    return (float(np.interp(0.5 * math.pi, psi, x)) / kcs.L,
            float(np.interp(math.pi, psi, y)) / kcs.L)


def test_shipmmg_parameters_are_the_project_coefficients():
    """The quadratic KT fit stays within 0.01 of the KP505 table where the turn operates."""
    _, manoeuvring = shipmmg_parameters()
    table = np.array(kc.KP505_OPEN_WATER)
    fit = table[:, 0] <= 0.7
    kt = np.polyval([manoeuvring.k_2, manoeuvring.k_1, manoeuvring.k_0], table[fit, 0])
    assert np.max(np.abs(kt - table[fit, 1])) < 0.01


def test_calm_turning_circle_matches_shipmmg():
    """Calm-water advance and tactical diameter within 3 % of shipmmg's."""
    record = kcs.simulate(80.0, seed=3, waves=False)
    advance, tactical = kcs.turning_indices(record)
    i0 = int(np.searchsorted(record.time, record.metadata['rudder_execute_s']))
    ref_advance, ref_tactical = shipmmg_turning_indices(float(record.body_velocity[i0, 0]),
                                                        record.metadata['propeller_rps'])
    print('calm turn: advance %.3f L (shipmmg %.3f L), tactical diameter %.3f L '
          '(shipmmg %.3f L)' % (advance, ref_advance, tactical, ref_tactical))
    # The references in test_sim_kcs: about 3.1 L and 3.3 L.
    assert 2.8 < ref_advance < 3.4 and 2.9 < ref_tactical < 3.6
    assert advance == pytest.approx(ref_advance, rel=0.03)
    assert tactical == pytest.approx(ref_tactical, rel=0.03)
