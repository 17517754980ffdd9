# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
5415M course-keeping simulator: sea state, encounter spectrum, limits and determinism.

One 4000 s run (module fixture) serves the statistical checks; short runs serve the
determinism checks, so the file stays well under a minute on one core.
"""
import math

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.signal import welch

from ship_dmd_forecast.simulation import dtmb5415m
from ship_dmd_forecast.simulation.record import ShipRecord
from ship_dmd_forecast.simulation.waves import (
    encounter_frequency, G_STANDARD, jonswap_spectrum, jonswap_wave)

DURATION = 4000.0
SEED = 7
DT = 0.05
U0 = 0.33 * math.sqrt(G_STANDARD * 142.0)
MU = math.radians(300.0)   # wave direction relative to the course


@pytest.fixture(scope='module')
def run():
    """Return one 4000 s run in the paper's sea state."""
    return dtmb5415m.simulate(DURATION, SEED)


def _peak(sig, nperseg_s=1024.0):
    """Return the Welch spectral peak [rad/s] above 0.1 rad/s and the resolution [rad/s]."""
    f, p = welch(sig - np.mean(sig), fs=1.0 / DT, nperseg=int(nperseg_s / DT))
    w = 2.0 * math.pi * f
    sel = w > 0.1
    return float(w[sel][np.argmax(p[sel])]), float(w[1] - w[0])


def test_record_structure(run):
    """The record has the ShipRecord layout, case keys and no NaN."""
    assert isinstance(run, ShipRecord)
    n = int(round(DURATION / DT)) + 1
    assert run.case == '5415m' and run.frame_id == 'carriage'
    assert run.thrust is None and run.torque is None
    assert run.time.shape == (n,)
    np.testing.assert_allclose(np.diff(run.time), DT, rtol=0, atol=1e-9)
    for arr, shape in ((run.position, (n, 3)), (run.euler, (n, 3)),
                       (run.body_velocity, (n, 6)), (run.rudder, (n,)),
                       (run.wave_elevation, (n,))):
        assert arr.shape == shape
        assert np.all(np.isfinite(arr))
    m = run.metadata
    for key in ('case', 'seed', 'simulator_version', 'hs_m', 'tp_s', 'gamma', 'heading_deg',
                'froude', 'nominal_speed_m_s', 'mean_encounter_period_s', 'max_abs_roll_deg'):
        assert key in m
    assert m['seed'] == SEED and m['case'] == '5415m'
    assert m['nominal_speed_m_s'] == pytest.approx(U0, rel=1e-12)
    # Mean forward speed near nominal: fixed revolutions at the calm-water self-propulsion
    # point; first-order waves add no mean force, so only quadratic terms move it (< 3 %).
    assert np.mean(run.body_velocity[:, 0]) == pytest.approx(U0, rel=0.03)


def test_wave_at_the_ship_is_the_seeded_sea(run):
    """The recorded elevation is the seeded JONSWAP sea evaluated at the actual position."""
    wp = 2.0 * math.pi / 9.2
    wave = jonswap_wave(7.0, 9.2, 3.3, MU, SEED, n_components=320,
                        omega_min=dtmb5415m.OMEGA_MIN_WP * wp,
                        omega_max=dtmb5415m.OMEGA_MAX_WP * wp)
    # Exact Hs of the component set after rescaling (a realised record at the moving ship
    # has a folded, very narrow encounter spectrum, so its sample Hs scatters by about
    # +-15 % over an hour; the fixed-point 3 h check is in test_sim_waves.py).
    assert wave.significant_height() == pytest.approx(7.0, rel=1e-12)
    idx = np.arange(0, run.time.size, 997)
    # the carriage runs along the commanded course (earth x) on the mean track
    (x0, y0), (vx, vy) = run.metadata['carriage_origin_m'], run.metadata['carriage_velocity_m_s']
    x_earth = run.position[idx, 0] + x0 + vx * run.time[idx]
    y_earth = run.position[idx, 1] + y0 + vy * run.time[idx]
    eta = wave.elevation(run.time[idx], x_earth, y_earth)
    np.testing.assert_allclose(run.wave_elevation[idx], eta, rtol=0, atol=1e-9)
    # Evaluating at the carriage instead of the ship must make a difference (the ship
    # drifts by metres), so the check above is not vacuous.
    eta_c = wave.elevation(run.time[idx], U0 * run.time[idx], 0.0)
    assert np.max(np.abs(eta_c - run.wave_elevation[idx])) > 1e-3


def test_mean_encounter_period(run):
    """T_e = 2 pi m0 / m1(|w_e|) agrees with a quadrature of the closed-form spectrum."""
    wp = 2.0 * math.pi / 9.2
    lo, hi = 0.5 * wp, 6.0 * wp
    pts = [wp, G_STANDARD / (2.0 * U0 * math.cos(MU)), G_STANDARD / (U0 * math.cos(MU))]
    m0 = quad(lambda w: jonswap_spectrum(w, 7.0, 9.2, 3.3), lo, hi, points=pts, limit=400)[0]
    m1 = quad(lambda w: jonswap_spectrum(w, 7.0, 9.2, 3.3)
              * abs(encounter_frequency(w, U0, MU)), lo, hi, points=pts, limit=400)[0]
    te = 2.0 * math.pi * m0 / m1
    # 320 components with random in-bin frequencies estimate m1/m0 to well under 1 %.
    assert run.metadata['mean_encounter_period_s'] == pytest.approx(te, rel=0.01)
    # The reference figure of the project's physics notes (16.43 s).
    assert te == pytest.approx(16.43, rel=0.01)


def test_spectral_peaks_at_encounter_frequency(run):
    """
    Heave, pitch and roll peak where the JONSWAP peak and the fold map for this heading.

    The encounter map of the peak is very sensitive to the actual relative heading
    (d w_e / d mu = w^2 U sin(mu) / g = 0.19 rad/s per rad), so the admissible window is the
    closed-form map of ``w_p`` and of the fold ``g / (4 U cos mu)`` over the heading band
    mean +- 1 std of the recorded yaw, widened by two Welch bins (resolution 0.006 rad/s).
    """
    psi = run.euler[:, 2]
    mean, std = float(np.mean(psi)), float(np.std(psi))
    wp = 2.0 * math.pi / 9.2
    mus = np.abs(MU - 2.0 * math.pi - np.array([mean - std, mean + std]))
    cands = [encounter_frequency(wp, U0, m) for m in mus]
    cands += [G_STANDARD / (4.0 * U0 * math.cos(m)) for m in mus]
    for name, sig in (('heave', run.position[:, 2]), ('pitch', run.euler[:, 1]),
                      ('roll', run.euler[:, 0])):
        peak, res = _peak(sig)
        lo, hi = min(cands) - 2.0 * res, max(cands) + 2.0 * res
        assert lo <= peak <= hi, (name, peak, lo, hi)
        # The window itself must stay near the paper's 0.39 rad/s (a loose heading would
        # widen it without bound and make the check above empty).
        assert hi - lo < 0.12 and lo > 0.3


def test_roll_rudder_and_heading_limits(run):
    """Roll below 45 deg, rudder within +-35 deg and 9 deg/s, heading near the course."""
    roll = np.degrees(run.euler[:, 0])
    assert np.max(np.abs(roll)) < 45.0
    assert run.metadata['max_abs_roll_deg'] == pytest.approx(np.max(np.abs(roll)), rel=1e-12)
    # Nonlinear roll must be a real response, not a tiny linear ripple.
    assert np.std(roll) > 2.0
    rud = np.degrees(run.rudder)
    assert np.max(np.abs(rud)) <= 35.0 + 1e-9
    assert np.max(np.abs(np.diff(rud))) / DT <= 9.0 + 1e-6
    yaw = np.degrees(run.euler[:, 2])
    # First-order wave yaw at the encounter frequency is beyond a rate-limited rudder; the
    # autopilot keeps the one-minute mean heading within 6 deg and the yaw std within 5 deg.
    # The 25 deg bound on |yaw| is a sanity bound against a runaway heading (broaching):
    # with rudder saturation the wave yaw has heavier tails than a Gaussian.
    k = int(60.0 / DT)
    yaw_1min = np.convolve(yaw, np.ones(k) / k, mode='valid')
    assert np.max(np.abs(yaw_1min)) < 6.0
    assert np.std(yaw) < 5.0
    assert np.max(np.abs(yaw)) < 25.0


def test_energy_is_bounded(run):
    """
    Heave, pitch, roll and yaw variances of the two halves agree within a factor of 2.

    For a stationary response with ~120 encounter periods per half the sampling scatter of a
    variance is about +-25 %; a factor 2 only fails on drift or instability.
    """
    half = run.time.size // 2
    for sig in (run.position[:, 2], run.euler[:, 0], run.euler[:, 1], run.euler[:, 2]):
        v1, v2 = np.var(sig[:half]), np.var(sig[half:])
        assert 0.5 < v1 / v2 < 2.0


def test_heave_and_pitch_rates_are_consistent(run):
    """Body w and q are the time derivatives of heave and pitch (central differences)."""
    z, theta = run.position[:, 2], run.euler[:, 1]
    dz = (z[2:] - z[:-2]) / (2.0 * DT)
    dth = (theta[2:] - theta[:-2]) / (2.0 * DT)
    np.testing.assert_allclose(run.body_velocity[1:-1, 2], dz, atol=1e-6)
    np.testing.assert_allclose(run.body_velocity[1:-1, 4], dth, atol=1e-6)
    # Roll rate p integrates to roll (trapezoidal rule, error ~dt^2 p''' ~ 1e-5 rad).
    phi = run.euler[:, 0]
    p = run.body_velocity[:, 3]
    integ = phi[0] + np.concatenate([[0.0], np.cumsum(0.5 * (p[1:] + p[:-1]) * DT)])
    assert np.max(np.abs(integ[:4000] - phi[:4000])) < 1e-3


def test_determinism():
    """Same seed gives identical output; a different seed gives a different run."""
    a = dtmb5415m.simulate(150.0, 3)
    b = dtmb5415m.simulate(150.0, 3)
    c = dtmb5415m.simulate(150.0, 4)
    for x, y in ((a.position, b.position), (a.euler, b.euler), (a.rudder, b.rudder),
                 (a.body_velocity, b.body_velocity), (a.wave_elevation, b.wave_elevation)):
        np.testing.assert_array_equal(x, y)
    assert np.max(np.abs(a.euler[:, 0] - c.euler[:, 0])) > 1e-3
    assert np.max(np.abs(a.wave_elevation - c.wave_elevation)) > 0.1


def test_bad_input():
    """Non-physical arguments raise ValueError."""
    with pytest.raises(ValueError):
        dtmb5415m.simulate(-1.0, 1)
    with pytest.raises(ValueError):
        dtmb5415m.simulate(10.0, 1, dt_s=0.0)
    with pytest.raises(ValueError):
        dtmb5415m.simulate(10.0, 1, hs_m=-7.0)


@pytest.mark.parametrize('mu_deg', [300.0, 240.0, 30.0])
def test_long_wave_limit_of_the_responses(mu_deg):
    """
    In waves 20 Lpp long the hull follows the surface: heave -> a, pitch -> slope.

    Closed-form hydrostatic limit (k L -> 0): heave amplitude equals the wave amplitude,
    pitch equals the longitudinal slope ``k a cos(mu)`` and the roll excitation equals
    ``rho g V GM k a sin(mu)``. The residual at ``k L = 0.31`` is the length averaging
    ``1 - (k L cos mu)^2 / 40`` and the Smith and draught factors ``~ 1 - k T``, i.e. a few
    per cent, hence 5 %. Both the BEM transfer functions and the strip-theory reference obey
    it (the BEM mesh volume is 0.2 % below the hull's). For the BEM the roll check is on the
    Froude-Krylov part: diffraction adds a moment of the same order, ``-A42 g k a sin(mu)``
    (about 40 % here). The coupled roll response is no closed form at speed: at these low
    encounter frequencies the manoeuvring heel moments and the autopilot take part.
    """
    from ship_dmd_forecast.simulation.waves import IrregularWave
    k = 2.0 * math.pi / (20.0 * 142.0)
    mu = math.radians(mu_deg)
    wave = IrregularWave([1.0], [math.sqrt(G_STANDARD * k)], [0.0], mu)
    bem_tf = dtmb5415m._transfer_functions(wave, U0)
    strip = dtmb5415m._strip_transfer_functions(wave, U0, mu)
    h = dtmb5415m._hull()
    kroll = 1025.0 * G_STANDARD * h['volume'] * h['gm'] * 1j * k * math.sin(mu)
    pitch_ref = -1j * k * math.cos(mu)
    fk = dtmb5415m.bem.table().froude_krylov(wave.omegas, mu)[0, 3]
    for heave, pitch, roll_moment in ((bem_tf['heave'][0], bem_tf['pitch'][0], fk),
                                      (strip['heave'][0], strip['pitch'][0], strip['K'][0])):
        # Complex coefficients multiply exp(i theta): heave in phase with the elevation,
        # pitch (REP 103, bow down positive) = -d eta/dx_b, roll moment along +d eta/dy_b.
        assert abs(heave - 1.0) < 0.05
        assert abs(pitch - pitch_ref) < 0.05 * abs(pitch_ref) + 1e-12
        assert abs(roll_moment - kroll) < 0.05 * abs(kroll)


def test_one_gm_everywhere(run):
    """GM = KM - KG from the hull, the SIMMAN 1.95 m, in the metadata and in the dynamics."""
    m = run.metadata
    h = dtmb5415m._hull()
    assert m['km_m'] == pytest.approx(m['kb_m'] + m['bm_m'], rel=1e-12)
    assert m['gm_m'] == pytest.approx(m['km_m'] - m['kg_m'], rel=1e-12)
    assert m['gm_m'] == pytest.approx(1.95, rel=0.01)
    assert m['kg_m'] == pytest.approx(7.55, abs=0.01)
    assert m['displacement_m3'] == pytest.approx(8424.4, rel=0.005)
    # The roll natural frequency follows from that GM and the BEM added inertia.
    ixx = h['mass'] * (0.37 * 19.06) ** 2
    omega = math.sqrt(h['mass'] * G_STANDARD * m['gm_m']
                      / (ixx * (1.0 + m['roll_added_inertia_ratio'])))
    assert m['roll_natural_frequency_rad_s'] == pytest.approx(omega, rel=1e-9)


def test_linear_run_matches_the_frequency_domain_prediction():
    """
    A linear-only run reproduces the linear BEM prediction of the same sea within 10 %.

    The prediction sums ``|x_j|^2 / 2`` over the components with the frequency-dependent
    coefficients at each ``|w_e|``; the time-domain run carries fixed coefficients plus the
    per-component correction, the yaw wander and the rudder limits. The sea is the committed
    long bag's (seed 5415, 7000 s): near the encounter fold many components share one
    encounter frequency, so shorter records scatter by up to 20 % in heave (3000 s of seed 11
    gave +19 %) although heave is the frequency-domain response itself.
    """
    rec = dtmb5415m.simulate(7000.0, 5415, linear=True)
    pred = rec.metadata['linear_prediction_std']
    skip = int(200.0 / DT)
    assert np.std(rec.position[skip:, 2]) == pytest.approx(pred['heave_m'], rel=0.1)
    pitch, roll = np.degrees(np.std(rec.euler[skip:, 1])), np.degrees(np.std(rec.euler[skip:, 0]))
    assert pitch == pytest.approx(pred['pitch_deg'], rel=0.1)
    assert roll == pytest.approx(pred['roll_deg'], rel=0.1)


def test_short_crested_sea_decorrelates_roll_and_pitch():
    """With cos-2s spreading (s = 10) roll and pitch correlate below 0.8 at zero lag."""
    rec = dtmb5415m.simulate(1500.0, 5, spreading_s=10.0)
    assert rec.metadata['spreading_s'] == 10.0
    skip = int(200.0 / DT)
    corr = np.corrcoef(rec.euler[skip:, 0], rec.euler[skip:, 1])[0, 1]
    assert abs(corr) < 0.8
    assert rec.metadata['max_abs_roll_deg'] < 45.0
