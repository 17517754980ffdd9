# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
KCS turning-circle simulator: calm-water manoeuvre, wave effects, frames, determinism.

Reference figures used below (KCS, 35 deg starboard turn):
- Calm-water turning indices: about advance 3.1 L and tactical diameter 3.3 L (drift angle
  about 15 deg) for the KCS with the MMG coefficients of Yoshimura, Ueno & Tsukada (2008,
  SIMMAN 2008), the order (about 3 L) of the SIMMAN 2008 free-running KCS 35 deg turns; the
  IMO limits of MSC.137(76) (2002) are advance < 4.5 L and tactical diameter < 5 L.
- IIHR KCS turning circle in lambda/L = 1, H/lambda = 1/60 waves (Serani, Dragone, Stern &
  Diez, "On the use of dynamic mode decomposition for time-series forecasting of ships
  operating in waves"; experiments of Sanada et al. 2021): speed in the steady turn about
  0.4 U0, encounter frequency about 3.8 to 6.6 rad/s, mean encounter period about 1.30 s.
"""
import math

import numpy as np
import pytest
from ship_dmd_forecast.simulation import kcs
from ship_dmd_forecast.simulation import kcs_coefficients as kc
from ship_dmd_forecast.simulation import kcs_model
from ship_dmd_forecast.simulation.record import ShipRecord
from ship_dmd_forecast.simulation.waves import G_STANDARD, RegularWave


@pytest.fixture(scope='module')
def calm():
    """Simulate the calm-water 35 deg starboard turn, 240 s."""
    return kcs.simulate(240.0, seed=3, waves=False)


@pytest.fixture(scope='module')
def wavy():
    """Simulate the turning circle in the paper's regular waves (head-sea approach), 380 s."""
    return kcs.simulate(380.0, seed=3, waves=True)


def _turn_angle(rec):
    """Starboard heading change [rad] since the rudder execute and the execute index."""
    i0 = int(np.searchsorted(rec.time, rec.metadata['rudder_execute_s']))
    yaw = rec.euler[:, 2]
    return -(yaw - yaw[i0]), i0


def _circle_centres(rec):
    """Mean position over each complete revolution after the first (transient) one."""
    turn, _ = _turn_angle(rec)
    n = int(turn[-1] // (2.0 * math.pi))
    centres = []
    for c in range(1, n):
        m = (turn >= 2.0 * math.pi * c) & (turn < 2.0 * math.pi * (c + 1))
        centres.append(rec.position[m, :2].mean(axis=0))
    return np.array(centres)


def _steady(rec, t_from=120.0):
    return rec.time >= t_from


def test_kp505_interpolation_and_self_propulsion_point():
    """KP505 table lookup and the calm-water self-propulsion balance."""
    table = np.array(kc.KP505_OPEN_WATER)
    j = np.linspace(0.0, 1.05, 43)
    kt = [kcs.kp505_coefficients(x)[0] for x in j]
    kq = [kcs.kp505_coefficients(x)[1] for x in j]
    # Piecewise-linear interpolation must equal numpy's on the measured range (rounding).
    np.testing.assert_allclose(kt, np.interp(j, table[:, 0], table[:, 1]), atol=1e-14)
    np.testing.assert_allclose(kq, np.interp(j, table[:, 0], 0.1 * table[:, 2]), atol=1e-14)
    n = kcs.self_propulsion_rps()
    # Independent force balance: (1 - t) rho n^2 D^4 KT(J) against the MMG resistance.
    dp = 7.9 / 85.2
    jj = kcs.U0 * 0.645 / (n * dp)
    thrust = 998.2 * n ** 2 * dp ** 4 * np.interp(jj, table[:, 0], table[:, 1])
    resistance = 0.0167 * 0.5 * 998.2 * kcs.L * (10.8 / 85.2) * kcs.U0 ** 2
    assert 0.793 * thrust == pytest.approx(resistance, rel=1e-9)
    # The physics notes expect about 10.7 rps; 3 % covers the table interpolation choice.
    assert n == pytest.approx(10.7, rel=0.03)
    assert kcs.U0 == pytest.approx(0.808, abs=1e-3)
    assert kcs.L == pytest.approx(2.70, abs=1e-3)


def test_record_layout_units_and_metadata(wavy):
    """Record shapes, sampling, metadata and the lambda = L, H = lambda/60 sea state."""
    rec = wavy
    k = rec.time.size
    assert isinstance(rec, ShipRecord)
    assert rec.case == 'kcs' and rec.frame_id == 'earth'
    assert rec.position.shape == (k, 3) and rec.euler.shape == (k, 3)
    assert rec.body_velocity.shape == (k, 6)
    for a in (rec.rudder, rec.wave_elevation, rec.thrust, rec.torque):
        assert a.shape == (k,)
    np.testing.assert_allclose(np.diff(rec.time), 0.01, atol=1e-12)
    assert rec.time[0] == 0.0
    for key in ('case', 'seed', 'simulator_version', 'wave_height_m', 'wave_length_m',
                'wave_omega_rad_s', 'wave_heading_deg', 'froude', 'nominal_speed_m_s',
                'propeller_rps', 'mean_encounter_period_s', 'encounter_frequency_range_rad_s'):
        assert key in rec.metadata, key
    md = rec.metadata
    # lambda = L = 2.7 m, H = lambda / 60 = 45 mm, deep-water omega = sqrt(2 pi g / lambda).
    assert md['wave_length_m'] == pytest.approx(kcs.L, rel=1e-12)
    assert md['wave_height_m'] == pytest.approx(kcs.L / 60.0, rel=1e-12)
    assert md['wave_omega_rad_s'] == pytest.approx(
        math.sqrt(2.0 * math.pi * G_STANDARD / kcs.L), rel=1e-12)
    assert md['wave_omega_rad_s'] == pytest.approx(4.78, abs=0.01)
    for arr in (rec.position, rec.euler, rec.body_velocity, rec.rudder, rec.wave_elevation,
                rec.thrust, rec.torque):
        assert np.all(np.isfinite(arr))


def test_rudder_sign_and_rate_limit(calm):
    """REP 103 rudder sign, Froude-scaled rate limit and starboard turning."""
    rec = calm
    # REP 103: a starboard rudder is negative; the ship turns with negative yaw rate.
    assert rec.rudder[-1] == pytest.approx(-math.radians(35.0), abs=1e-12)
    assert np.all(rec.rudder[rec.time < rec.metadata['rudder_execute_s']] == 0.0)
    rate = np.max(np.abs(np.diff(rec.rudder))) / 0.01
    # Froude-scaled IMO rate: 2.32 deg/s * sqrt(85.2) = 21.4 deg/s.
    assert math.degrees(rate) == pytest.approx(2.32 * math.sqrt(85.2), rel=1e-6)
    st = _steady(rec)
    assert np.all(rec.body_velocity[st, 5] < 0.0)
    # Turning to starboard from heading +x moves the ship to -y (right of the track).
    assert rec.position[:, 1].min() < -2.0 * kcs.L
    assert rec.position[:, 1].max() < 0.01 * kcs.L


def test_calm_turning_indices(calm):
    """Advance and tactical diameter of the calm-water turn."""
    rec = calm
    turn, i0 = _turn_angle(rec)
    yaw0 = rec.euler[i0, 2]
    rel = rec.position[:, :2] - rec.position[i0, :2]
    # Coordinates along and to starboard of the approach heading (removes the seed offset).
    along = rel[:, 0] * math.cos(yaw0) + rel[:, 1] * math.sin(yaw0)
    starboard = rel[:, 0] * math.sin(yaw0) - rel[:, 1] * math.cos(yaw0)
    i90 = int(np.argmax(turn >= 0.5 * math.pi))
    i180 = int(np.argmax(turn >= math.pi))
    advance = along[i90] / kcs.L
    tactical = starboard[i180] / kcs.L
    print('calm: advance/L %.3f tactical/L %.3f' % (advance, tactical))
    # Reference about 3.1 L and 3.3 L (module docstring); +-15 % allows for the Froude
    # number (0.157 instead of the SIMMAN design speed) and the wake-change guess.
    assert 2.6 <= advance <= 3.6
    assert 2.8 <= tactical <= 3.8
    assert advance < 4.5 and tactical < 5.0      # IMO MSC.137(76)


def test_calm_steady_turn_kinematics_speed_and_heel(calm):
    """Steady calm turn: speed loss, circle radius, drift angle and outward heel."""
    rec = calm
    st = _steady(rec, 150.0)
    u, v = rec.body_velocity[st, 0], rec.body_velocity[st, 1]
    r = rec.body_velocity[st, 5]
    speed = np.hypot(u, v)
    ratio = speed.mean() / kcs.U0
    print('calm: steady speed / U0 %.3f' % ratio)
    # About 0.4 U0 expected; 0.33 to 0.50 spans published 35 deg turns of container ships.
    assert 0.33 <= ratio <= 0.50
    # Independent kinematics: algebraic least-squares circle through the track has radius
    # U / |r| (steady turn); 1 % allows for the small v, w of roll and the discretisation.
    x, y = rec.position[st, 0], rec.position[st, 1]
    a = np.column_stack([x, y, np.ones_like(x)])
    sol = np.linalg.lstsq(a, x ** 2 + y ** 2, rcond=None)[0]
    radius = math.sqrt(sol[2] + 0.25 * (sol[0] ** 2 + sol[1] ** 2))
    assert radius == pytest.approx(speed.mean() / np.abs(r).mean(), rel=0.01)
    # Calm water: the circle does not drift (centres equal to 1 mm).
    c = _circle_centres(rec)
    assert np.max(np.abs(np.diff(c, axis=0))) < 1e-3
    # Drift angle beta = atan(-v/u) in the REP sign: v > 0 (to port) in a starboard turn.
    drift = np.degrees(np.arctan2(v, u)).mean()
    assert 8.0 <= drift <= 22.0
    # Outward heel (port side down = negative REP roll) from the static balance of the heel
    # moment m u r h against the restoring m g GM sin(phi) (steady turn: lateral hydrodynamic
    # force = m u r exactly).
    h = kc.KG_FULL_M / 85.2 - (1.0 - kc.LATERAL_FORCE_DEPTH_OVER_D) * (10.8 / 85.2)
    gm = kc.GM_FULL_M / 85.2
    expected = np.arcsin(h * (u * r).mean() / (G_STANDARD * gm))
    roll = rec.euler[st, 0].mean()
    assert roll < 0.0
    assert roll == pytest.approx(expected, rel=0.02)


def test_body_velocity_consistent_with_position_derivative(wavy):
    """Body velocities rotate to the time derivative of the earth position."""
    rec = wavy
    dt = 0.01
    phi, th, psi = (rec.euler[1:-1, j] for j in range(3))
    u, v, w = (rec.body_velocity[1:-1, j] for j in range(3))
    # R = Rz(psi) Ry(theta) Rx(phi) (REP 103 z-y'-x''), earth velocity = R body velocity.
    cy, sy, ct, st, cp, sp = (np.cos(psi), np.sin(psi), np.cos(th), np.sin(th), np.cos(phi),
                              np.sin(phi))
    vx = cy * ct * u + (cy * st * sp - sy * cp) * v + (cy * st * cp + sy * sp) * w
    vy = sy * ct * u + (sy * st * sp + cy * cp) * v + (sy * st * cp - cy * sp) * w
    vz = -st * u + ct * sp * v + ct * cp * w
    fd = (rec.position[2:] - rec.position[:-2]) / (2 * dt)
    # Central differences: error ~ dt^2 / 6 * third derivative ~ 1e-4 * w_e^3 * 0.02 m.
    np.testing.assert_allclose(vx, fd[:, 0], atol=3e-4)
    np.testing.assert_allclose(vy, fd[:, 1], atol=3e-4)
    np.testing.assert_allclose(vz, fd[:, 2], atol=3e-4)
    # Euler rates from body rates: yaw rate = (q sin(phi) + r cos(phi)) / cos(theta).
    p, q, r = (rec.body_velocity[1:-1, j] for j in (3, 4, 5))
    yaw_rate = (q * sp + r * cp) / ct
    fd_yaw = (rec.euler[2:, 2] - rec.euler[:-2, 2]) / (2 * dt)
    np.testing.assert_allclose(yaw_rate, fd_yaw, atol=1e-4)


def test_wave_elevation_is_the_wave_field_at_the_ship(wavy):
    """Recorded elevation equals the wave field evaluated at the ship."""
    rec = wavy
    md = rec.metadata
    wave = RegularWave.from_length(md['wave_height_m'], md['wave_length_m'],
                                   math.radians(md['wave_heading_deg']),
                                   phase_rad=md['wave_phase_rad'])
    ref = wave.elevation(rec.time, rec.position[:, 0], rec.position[:, 1])
    np.testing.assert_allclose(rec.wave_elevation, ref, atol=1e-12)


def test_turning_circle_drifts_down_wave(wavy):
    """Successive circle centres move along the wave direction."""
    c = _circle_centres(wavy)
    assert len(c) >= 3
    step = np.diff(c, axis=0).mean(axis=0)
    b = math.radians(wavy.metadata['wave_heading_deg'])
    e = np.array([math.cos(b), math.sin(b)])
    along = step @ e / kcs.L
    print('waves: centre drift per circle %.3f L along the waves, %.3f L total'
          % (along, np.linalg.norm(step) / kcs.L))
    # Down-wave drift of at least 0.2 L per circle (calm water: < 1 mm, tested above), and
    # mostly along the wave direction (within 60 deg).
    assert along > 0.2
    assert step @ e > 0.5 * np.linalg.norm(step)


def test_drift_follows_the_wave_heading():
    """Changing the wave heading changes the drift direction accordingly."""
    rec = kcs.simulate(270.0, seed=5, waves=True, wave_heading_deg=90.0)
    step = np.diff(_circle_centres(rec), axis=0).mean(axis=0)
    # Waves travelling to +y: the centres move to +y.
    assert step[1] > 0.2 * kcs.L
    assert step[1] > 0.5 * np.linalg.norm(step)


def test_speed_and_encounter_frequency_in_waves(wavy):
    """Steady-turn speed, bounded motions and the encounter-frequency sweep."""
    rec = wavy
    md = rec.metadata
    st = _steady(rec, 150.0)
    speed = np.hypot(rec.body_velocity[:, 0], rec.body_velocity[:, 1])
    ratio = speed[st].mean() / kcs.U0
    print('waves: steady speed / U0 %.3f' % ratio)
    assert 0.30 <= ratio <= 0.50
    # Energy bounded: the speed never exceeds the approach speed by more than the wave
    # orbital velocity scale a omega (0.11 m/s) and the motions stay small.
    assert speed.max() < kcs.U0 * 1.01 + 0.11
    assert np.max(np.abs(rec.position[:, 2])) < md['wave_height_m']
    assert np.max(np.abs(np.degrees(rec.euler[:, :2]))) < 10.0
    # Encounter frequency recomputed from the record: omega - k V.e (V over ground).
    b = math.radians(md['wave_heading_deg'])
    k = 2.0 * math.pi / md['wave_length_m']
    yaw = rec.euler[:, 2]
    u, v = rec.body_velocity[:, 0], rec.body_velocity[:, 1]
    vx = u * np.cos(yaw) - v * np.sin(yaw)
    vy = u * np.sin(yaw) + v * np.cos(yaw)
    we = md['wave_omega_rad_s'] - k * (vx * math.cos(b) + vy * math.sin(b))
    turning = rec.time >= md['rudder_execute_s']
    lo, hi = md['encounter_frequency_range_rad_s']
    # 0.02 rad/s: the record's u, v include the small roll/pitch projections.
    assert lo == pytest.approx(we[turning].min(), abs=0.02)
    assert hi == pytest.approx(we[turning].max(), abs=0.02)
    print('waves: encounter %.2f-%.2f rad/s, mean period %.3f s'
          % (lo, hi, md['mean_encounter_period_s']))
    # Expected about 3.8-6.6 rad/s and 1.30 s; the bounds are omega -+ k U, so +-0.3 rad/s
    # reflects +-0.13 m/s on the speed (head-sea approach speed and steady-turn speed).
    assert 3.5 <= lo <= 4.2
    assert 6.3 <= hi <= 6.9
    assert 1.22 <= md['mean_encounter_period_s'] <= 1.38


def _dominant_frequency(x, dt):
    """Peak of the Hann-windowed, zero-padded periodogram [rad/s]."""
    x = (x - x.mean()) * np.hanning(x.size)
    nfft = 16 * x.size
    spec = np.abs(np.fft.rfft(x, nfft)) ** 2
    f = 2.0 * math.pi * np.fft.rfftfreq(nfft, dt)
    band = f > 1.0
    return f[band][np.argmax(spec[band])]


def test_thrust_and_torque_oscillate_at_encounter_frequency(wavy, calm):
    """Thrust, torque and heave oscillate at the local encounter frequency."""
    rec = wavy
    md = rec.metadata
    b = math.radians(md['wave_heading_deg'])
    k = 2.0 * math.pi / md['wave_length_m']
    yaw = rec.euler[:, 2]
    u, v, r = rec.body_velocity[:, 0], rec.body_velocity[:, 1], rec.body_velocity[:, 5]
    vx = u * np.cos(yaw) - v * np.sin(yaw)
    vy = u * np.sin(yaw) + v * np.cos(yaw)
    # The propeller (x_P = -0.4565 L) sweeps sideways in the turn (velocity r x x_P), so its
    # own encounter frequency omega - k V_P.e differs from midship's by up to ~0.3 rad/s.
    xp = kc.XP_ND * kcs.L
    vpx = vx - r * xp * np.sin(yaw)
    vpy = vy + r * xp * np.cos(yaw)
    we_p = md['wave_omega_rad_s'] - k * (vpx * math.cos(b) + vpy * math.sin(b))
    we_mid = md['wave_omega_rad_s'] - k * (vx * math.cos(b) + vy * math.sin(b))
    errors, heave_errors = [], []
    window = 1000                    # 10 s, 6 to 10 encounter periods
    for start in range(0, rec.time.size - window, 500):
        sl = slice(start, start + window)
        if np.ptp(we_p[sl]) <= 0.3:  # skip windows where the frequency sweeps fast
            for sig in (rec.thrust, rec.torque):
                errors.append(abs(_dominant_frequency(sig[sl], 0.01) / we_p[sl].mean() - 1))
        if np.ptp(we_mid[sl]) <= 0.3:
            heave_errors.append(abs(_dominant_frequency(rec.position[sl, 2], 0.01)
                                    / we_mid[sl].mean() - 1))
    assert len(errors) >= 20 and len(heave_errors) >= 10
    print('waves: thrust/torque peak vs propeller encounter frequency, max rel. error %.3f;'
          ' heave vs midship %.3f' % (max(errors), max(heave_errors)))
    # 10 s window, 16x zero padding: the peak of a steady tone is found to ~0.02 rad/s; the
    # frequency drifts by up to 0.3 rad/s inside a window: 3 % of w_e.
    assert max(errors) < 0.03
    assert max(heave_errors) < 0.03
    # Oscillation amplitude: thrust in waves varies by more than 10 % of its mean in the
    # steady turn; in calm water it is constant to 1e-6.
    st = _steady(rec, 150.0)
    assert np.std(rec.thrust[st]) > 0.05 * np.mean(rec.thrust[st])
    assert np.std(rec.torque[st]) > 0.02 * np.mean(rec.torque[st])
    stc = _steady(calm, 150.0)
    assert np.std(calm.thrust[stc]) < 1e-6 * np.mean(calm.thrust[stc])


def test_quasi_static_response_in_long_head_waves():
    """Long waves: heave and pitch contour the wave surface."""
    # lambda = 6 L: encounter frequency ~2.3 rad/s, a third of the heave and pitch natural
    # frequencies, so the hull nearly contours the wave: heave ~ Smith-reduced elevation,
    # REP pitch (bow down positive) ~ minus the wave slope along the ship.
    rec = kcs.simulate(40.0, seed=1, waves=True, rudder_deg=0.0, approach_s=40.0,
                       wave_length_over_l=6.0, wave_steepness=1.0 / 200.0)
    md = rec.metadata
    wave = RegularWave.from_length(md['wave_height_m'], md['wave_length_m'],
                                   math.radians(md['wave_heading_deg']),
                                   phase_rad=md['wave_phase_rad'])
    m = rec.time > 5.0
    x, y = rec.position[m, 0], rec.position[m, 1]
    eta = wave.elevation(rec.time[m], x, y)
    sx, sy = wave.slope(rec.time[m], x, y)
    yaw = rec.euler[m, 2]
    slope_along = sx * np.cos(yaw) + sy * np.sin(yaw)
    heave, pitch = rec.position[m, 2], rec.euler[m, 1]
    assert np.corrcoef(heave, eta)[0, 1] > 0.95
    # Amplitude ratio: Smith factor exp(-k V/Aw) = 0.96 times the dynamic amplification
    # 1/(1 - (w_e/w_n)^2) ~ 1.1: 0.8 to 1.25.
    assert 0.8 <= heave.std() / eta.std() <= 1.25
    assert np.corrcoef(pitch, -slope_along)[0, 1] > 0.9
    assert 0.6 <= pitch.std() / slope_along.std() <= 1.3


def test_roll_in_short_beam_waves_is_inertia_dominated():
    """Short beam waves: roll above resonance opposes the wave slope."""
    # Beam waves (travelling to +y while the ship heads +x), lambda = L: w_e = 4.78 rad/s is
    # 2.9 times the roll natural frequency (1.66 rad/s), so roll is in anti-phase with the
    # lateral wave slope (REP: positive slope to port would roll the ship starboard down).
    rec = kcs.simulate(40.0, seed=2, waves=True, rudder_deg=0.0, approach_s=40.0,
                       wave_heading_deg=90.0)
    md = rec.metadata
    wave = RegularWave.from_length(md['wave_height_m'], md['wave_length_m'],
                                   math.radians(md['wave_heading_deg']),
                                   phase_rad=md['wave_phase_rad'])
    m = rec.time > 25.0              # roll transient (damping ratio 0.06) decayed
    sx, sy = wave.slope(rec.time[m], rec.position[m, 0], rec.position[m, 1])
    yaw = rec.euler[m, 2]
    slope_left = -sx * np.sin(yaw) + sy * np.cos(yaw)
    roll = rec.euler[m, 0]
    assert np.corrcoef(roll - roll.mean(), slope_left)[0, 1] < -0.8
    # Amplitude: effective slope (~0.8) over (w_e/w_n)^2 - 1 = 7.3 gives ~0.1 of the slope.
    assert 0.03 <= roll.std() / slope_left.std() <= 0.3


def test_determinism_and_seed_dependence():
    """Same seed gives identical records; another seed changes the wave phase."""
    a = kcs.simulate(20.0, seed=11)
    b = kcs.simulate(20.0, seed=11)
    c = kcs.simulate(20.0, seed=12)
    for name in ('position', 'euler', 'body_velocity', 'rudder', 'wave_elevation', 'thrust',
                 'torque'):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    assert a.metadata == b.metadata
    assert a.metadata['wave_phase_rad'] != c.metadata['wave_phase_rad']
    assert np.max(np.abs(a.wave_elevation - c.wave_elevation)) > 0.005
    assert np.max(np.abs(a.position[:, 2] - c.position[:, 2])) > 0.001


@pytest.mark.parametrize('kwargs', [
    {'duration_s': 0.0}, {'duration_s': float('nan')}, {'dt_s': 0.0}, {'dt_s': 0.5},
    {'approach_s': -1.0}, {'rudder_deg': 60.0}, {'wave_steepness': 0.2},
    {'propeller_rps': -3.0}, {'wave_heading_deg': float('inf')},
    {'wave_length_over_l': 0.0},
])
def test_bad_input_raises(kwargs):
    """Invalid arguments raise ValueError."""
    args = {'duration_s': 5.0, 'seed': 0}
    args.update(kwargs)
    with pytest.raises(ValueError):
        kcs.simulate(**args)


# --- first-order surge force, irregular sea, basin-like runs ----------------------------------

def test_surge_froude_krylov_force_long_wave_limit():
    """In long waves the surge force tends to -rho g V D_v times the wave slope along x."""
    # lambda = 20 L: kappa L = 0.31, so the sectional-area sum is within 1 % of the volume and
    # X -> -int dp/dx dV = -rho g D_v V d(eta)/dx (p = rho g eta e^{kz} at the hull).
    wave = RegularWave.from_length(0.02, 20.0 * kcs.L, math.radians(150.0), phase_rad=0.3)
    model = kcs_model.Model(kcs.self_propulsion_rps(), wave)
    x, dx, b, _ = kcs_model.hull_shape()
    draught = kcs.VOLUME / float(np.sum(b * dx))
    depth = (1.0 - math.exp(-wave.k * draught)) / (wave.k * draught)
    for t, xe, ye, yaw in ((0.0, 0.0, 0.0, 0.0), (1.3, 2.0, -1.0, 0.7), (4.1, -3.0, 5.0, 2.5)):
        x1 = model.wave_terms(t, xe, ye, yaw, 0.0, 0.0)[-1]
        sx, sy = wave.slope(t, xe, ye)
        slope_along = float(sx) * math.cos(yaw) + float(sy) * math.sin(yaw)
        expected = -kcs.RHO * G_STANDARD * depth * kcs.VOLUME * slope_along
        assert x1 == pytest.approx(expected, rel=0.02, abs=1e-3 * abs(expected) + 1e-9)


def test_multi_component_path_equals_single_component_path():
    """The vectorised sea path equals the single-wave path (second component of height 0)."""
    from ship_dmd_forecast.simulation.waves import IrregularWave
    regular = RegularWave.from_length(0.045, kcs.L, math.pi, phase_rad=1.1)
    pair = IrregularWave([regular.amplitude, 0.0], [regular.omega, 3.0], [1.1, 0.0], math.pi)
    one = kcs_model.Model(10.7, regular)
    two = kcs_model.Model(10.7, pair)
    assert not one.multi and two.multi
    rng = np.random.default_rng(4)
    for _ in range(20):
        args = (rng.uniform(0, 50), rng.uniform(-5, 5), rng.uniform(-5, 5),
                rng.uniform(-math.pi, math.pi), rng.uniform(-0.02, 0.02), rng.uniform(-0.03, 0.03))
        np.testing.assert_allclose(two.wave_terms(*args), one.wave_terms(*args),
                                   rtol=1e-9, atol=1e-12)


def test_surge_oscillates_at_the_encounter_frequency(wavy, calm):
    """Surge velocity carries over 2 % of its steady-turn variance in the encounter band."""
    fraction, std = kcs.surge_encounter_fraction(wavy)
    print('waves: u at the encounter frequency %.1f %% of the steady-turn variance, '
          'std %.1f mm/s' % (100.0 * fraction, 1000.0 * std))
    assert fraction >= 0.02
    # Order of magnitude: FK amplitude rho g a k V |SA| D_v ~ 5-15 N on 87 kg at w_e ~ 5 rad/s
    # gives 10-35 mm/s; calm water has no such content.
    assert 0.005 < std < 0.05
    i0 = int(np.searchsorted(calm.time, calm.metadata['rudder_execute_s']))
    turn = -(calm.euler[:, 2] - calm.euler[i0, 2])
    t_from = calm.time[int(np.argmax(turn >= 2.0 * math.pi))]
    calm_fraction, _ = kcs.band_fraction(calm.time, calm.body_velocity[:, 0], (3.2, 7.6),
                                         t_from)
    assert calm_fraction < 1e-4


@pytest.fixture(scope='module')
def irregular():
    """Basin-like run in the JONSWAP sea: 10 s approach, then about two circles, 150 s."""
    return kcs.simulate(150.0, seed=9, sea='jonswap')


def test_jonswap_sea_has_the_regular_wave_height_and_mean_period(irregular):
    """Hs equals the regular H, the drawn mean period T1 the regular period (2 %)."""
    md = irregular.metadata
    period = 2.0 * math.pi / math.sqrt(2.0 * math.pi * G_STANDARD / kcs.L)
    assert md['sea_state'] == 'jonswap'
    assert md['hs_m'] == pytest.approx(kcs.L / 60.0, rel=1e-12)
    assert md['target_mean_period_s'] == pytest.approx(period, rel=1e-12)
    assert md['mean_wave_period_s'] == pytest.approx(period, rel=0.02)
    # DNV-RP-C205 (2010) 3.5.5: T1 = (0.7303 + 0.04936 g - 0.006556 g^2 + 0.000361 g^3) Tp.
    g = md['gamma']
    ratio = 0.7303 + 0.04936 * g - 0.006556 * g ** 2 + 0.000361 * g ** 3
    # 2 %: the drawn band stops at 4 wp, which lowers m1 and raises T1 / Tp by 1 %.
    assert md['tp_s'] == pytest.approx(period / ratio, rel=0.02)
    comp = md['wave_components']
    amps = np.array(comp['amplitudes_m'])
    assert 4.0 * math.sqrt(0.5 * np.sum(amps ** 2)) == pytest.approx(md['hs_m'], rel=1e-9)
    # The recorded elevation is the documented component sum at the ship.
    from ship_dmd_forecast.simulation.waves import IrregularWave
    wave = IrregularWave(amps, comp['omegas_rad_s'], comp['phases_rad'],
                         math.radians(md['wave_heading_deg']))
    ref = wave.elevation(irregular.time, irregular.position[:, 0], irregular.position[:, 1])
    np.testing.assert_allclose(irregular.wave_elevation, ref, atol=1e-12)
    assert 1.2 <= md['mean_encounter_period_s'] <= 1.4


def test_jonswap_run_turns_and_oscillates(irregular):
    """Two circles in 150 s, broadband motions and u at the encounter frequency."""
    i0 = int(np.searchsorted(irregular.time, irregular.metadata['rudder_execute_s']))
    turns = abs(irregular.euler[-1, 2] - irregular.euler[i0, 2]) / (2.0 * math.pi)
    assert 2.0 <= turns <= 3.0
    fraction, _ = kcs.surge_encounter_fraction(irregular)
    assert fraction >= 0.02
    assert np.max(np.abs(np.degrees(irregular.euler[:, :2]))) < 10.0
    assert np.max(np.abs(irregular.position[:, 2])) < irregular.metadata['hs_m']


def test_basin_noise_model_units():
    """The basin noise model is the documented table in SI units and radians."""
    std = kcs.BASIN_SENSOR_NOISE['std']
    assert set(std) == set(kc.BASIN_NOISE_STD)
    assert std['roll'] == pytest.approx(math.radians(0.02))
    assert std['x'] == pytest.approx(1e-3) and std['thrust'] == pytest.approx(0.02)


def test_command_line_writes_a_bag(tmp_path, capsys):
    """--seed and --duration reach the simulator; --out writes a readable bag."""
    from ship_dmd_forecast.bagio.reader import read_bag
    assert kcs.main(['--duration', '12', '--seed', '5', '--noise', 'basin',
                     '--out', str(tmp_path / 'run')]) == 0
    out = capsys.readouterr().out
    assert 'seed 5, 12 s' in out
    data = read_bag(tmp_path / 'run')
    assert data.metadata['run']['seed'] == 5
    assert data.metadata['duration_s'] == pytest.approx(12.0)
    assert data.metadata['noise']['std']['u'] == kc.BASIN_NOISE_STD['u']


def test_bad_sea_raises():
    """An unknown sea type is refused."""
    with pytest.raises(ValueError):
        kcs.simulate(5.0, seed=0, sea='bretschneider')
