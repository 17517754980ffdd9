# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
KCS 2.7 m model: starboard turning circle in waves (stand-in for the IIHR basin data).

:func:`simulate` runs the approach and the turn and returns a :class:`ShipRecord`;
``python -m ship_dmd_forecast.simulation.kcs`` runs it from the command line (:func:`main`).
The equations (MMG manoeuvring, two-time-scale wave effects) are those of
:mod:`ship_dmd_forecast.simulation.kcs_model`; the checks of a record (turning indices,
variance at the encounter frequency) are in :mod:`ship_dmd_forecast.simulation.kcs_analysis`.
Both keep their names importable from here.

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

Not modelled (besides the model's omissions, :mod:`~ship_dmd_forecast.simulation.kcs_model`):
sensor bias and drift.
"""
import math

import numpy as np
from ship_dmd_forecast.simulation import kcs_coefficients as kc
from ship_dmd_forecast.simulation.kcs_analysis import (band_fraction, surge_encounter_fraction,
                                                       turning_indices)
from ship_dmd_forecast.simulation.kcs_model import (B, D, DP, G, kp505_coefficients, L, MASS,
                                                    Model, RHO, SCALE, self_propulsion_rps, U0,
                                                    VOLUME)
from ship_dmd_forecast.simulation.record import ShipRecord
from ship_dmd_forecast.simulation.waves import jonswap_spectrum, jonswap_wave, RegularWave

__all__ = ['B', 'band_fraction', 'BASIN_SENSOR_NOISE', 'D', 'DP', 'G', 'jonswap_peak_period',
           'kp505_coefficients', 'L', 'main', 'MASS', 'RHO', 'SCALE', 'self_propulsion_rps',
           'SIMULATOR_VERSION', 'simulate', 'surge_encounter_fraction', 'turning_indices', 'U0',
           'VOLUME', 'WAVE_LENGTH_OVER_L', 'WAVE_STEEPNESS']

SIMULATOR_VERSION = 'kcs-mmg-2ts-2.0'
"""Version string stored in the record metadata."""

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
    model = Model(rps, wave)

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
