# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""Tests of ship_dmd_forecast.control: deck-point motion, the OSQP compensator, closed loop."""
import numpy as np
import pytest
from scipy.optimize import lsq_linear
from scipy.spatial.transform import Rotation
from ship_dmd_forecast.control import HeaveCompensator, point_sensitivities, point_vertical_motion
from ship_dmd_forecast.control.closed_loop import point_forecast, PointForecast, preview_at
from ship_dmd_forecast.control.closed_loop import residual_from_commands, simulate, value_captured

TIGHT = {'eps_abs': 1e-9, 'eps_rel': 1e-9, 'max_iter': 200000, 'polishing': True,
         'polish_refine_iter': 20}


def test_point_motion_matches_scipy_rotation():
    rng = np.random.default_rng(1)
    heave, roll, pitch, yaw = rng.normal(0, 1, 50), *rng.uniform(-1.2, 1.2, (3, 50))
    point = (-57.2, 6.1)
    rotation = Rotation.from_euler('ZYX', np.column_stack([yaw, pitch, roll]))  # intrinsic
    expected = heave + rotation.apply([point[0], point[1], 0.0])[:, 2]
    np.testing.assert_allclose(point_vertical_motion(heave, roll, pitch, point), expected,
                               rtol=0, atol=1e-12)


def test_point_motion_signs_and_broadcast():
    # REP 103: positive pitch puts the bow (x > 0) down, positive roll lifts port (y > 0)
    assert point_vertical_motion(0.0, 0.0, 0.1, (10.0, 0.0)) < 0.0
    assert point_vertical_motion(0.0, 0.1, 0.0, (0.0, 5.0)) > 0.0
    out = point_vertical_motion(np.zeros((3, 1)), np.zeros((1, 4)), 0.0, (1.0, 1.0))
    assert out.shape == (3, 4)
    with pytest.raises(ValueError):
        point_vertical_motion(0.0, 0.0, 0.0, (1.0, np.nan))
    with pytest.raises(ValueError):
        point_vertical_motion(0.0, 0.0, 0.0, (1.0, 2.0, 3.0))


def test_point_sensitivities_match_finite_differences():
    rng = np.random.default_rng(2)
    roll, pitch = rng.uniform(-0.5, 0.5, (2, 20))
    point, step = (-40.0, 8.0), 1e-6
    _, d_roll, d_pitch = point_sensitivities(roll, pitch, point)
    z = point_vertical_motion
    np.testing.assert_allclose(d_roll, (z(0, roll + step, pitch, point)
                                        - z(0, roll - step, pitch, point)) / (2 * step),
                               rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(d_pitch, (z(0, roll, pitch + step, point)
                                         - z(0, roll, pitch - step, point)) / (2 * step),
                               rtol=1e-6, atol=1e-6)


def _independent_plan(comp, preview, a_previous, bounds):
    """Solve the compensator's documented cost by bounded least squares on the inputs."""
    h = comp.dt * comp.node_steps
    n = len(h)
    # positions and velocities at the nodes as affine functions of the inputs a[0..n-1]
    gamma_p, gamma_v = np.zeros((n, n)), np.zeros((n, n))
    free_p, free_v = np.zeros(n), np.zeros(n)
    for j in range(n):
        p = v = 0.0
        for k in range(n):
            a = 1.0 if k == j else 0.0
            p, v = p + h[k] * v + 0.5 * h[k] ** 2 * a, v + h[k] * a
            gamma_p[k, j], gamma_v[k, j] = p, v
    # free response with the initial state included in the same recursion
    p, v = comp.position, comp.velocity_state
    for k in range(n):
        p, v = p + h[k] * v, v
        free_p[k], free_v[k] = p, v
    weight = np.sqrt(comp.node_steps.astype(float))
    index = np.minimum(np.cumsum(comp.node_steps), comp.steps) - 1
    scale = np.sqrt(comp.effort) * comp.stroke
    difference = np.eye(n) - np.eye(n, k=-1)
    rows = [weight[:, None] * gamma_p, scale / comp.acceleration * np.diag(weight),
            scale / comp.acceleration * difference, scale / comp.velocity * weight[:, None]
            * gamma_v]
    rhs = [-weight * (preview[index] + free_p), np.zeros(n),
           np.r_[scale / comp.acceleration * a_previous, np.zeros(n - 1)],
           -scale / comp.velocity * weight * free_v]
    return lsq_linear(np.vstack(rows), np.concatenate(rhs), bounds=bounds,
                      tol=1e-12, lsmr_tol='auto').x


@pytest.mark.parametrize('acceleration', [1e3, 0.3])
def test_qp_matches_independent_least_squares(acceleration):
    # stroke and velocity limits inactive; the acceleration limit inactive (closed form) or
    # binding (bounded least squares)
    comp = HeaveCompensator(0.1, 6.0, 50.0, 50.0, acceleration, effort=1e-6, fine_steps=10,
                            max_nodes=30, solver_settings=TIGHT)
    t = comp.leads_s
    preview = 1.5 * np.sin(2 * np.pi * t / 7.0) + 0.3 * np.cos(2 * np.pi * t / 3.0)
    for _ in range(3):     # a non-zero state and previous acceleration
        comp.step(0.2, preview)
    a_previous = comp.acceleration_state
    plan = _independent_plan(comp, preview, a_previous, (-acceleration, acceleration))
    expected_p = comp.position + comp.dt * comp.velocity_state + 0.5 * comp.dt ** 2 * plan[0]
    position, _, accel = comp.step(0.2, preview)
    assert accel == pytest.approx(plan[0], abs=1e-4 * max(1.0, abs(plan[0])))
    assert position == pytest.approx(expected_p, abs=1e-6)
    if acceleration < 1.0:
        assert np.max(np.abs(plan)) == pytest.approx(acceleration)    # the limit binds


def _check_limits(comp, commands):
    commands = np.asarray(commands)
    assert np.all(np.abs(commands[:, 0]) <= comp.stroke * (1 + 1e-12))
    assert np.all(np.abs(commands[:, 1]) <= comp.velocity * (1 + 1e-12))
    assert np.all(np.abs(commands[:, 2]) <= comp.acceleration * (1 + 1e-12))
    # the commands are one trajectory of the actuator model
    p, v, a = commands[:-1].T
    np.testing.assert_allclose(commands[1:, 0], p + comp.dt * v + 0.5 * comp.dt ** 2
                               * commands[1:, 2], atol=1e-9)
    np.testing.assert_allclose(commands[1:, 1], v + comp.dt * commands[1:, 2], atol=1e-9)


@pytest.mark.parametrize('settings', [None, {'max_iter': 3}])
def test_limits_hold_under_random_and_adversarial_inputs(settings):
    rng = np.random.default_rng(3)
    comp = HeaveCompensator(0.1, 8.0, 0.7, 0.5, 0.8, latency_s=0.3, actuator_lag_s=0.4,
                            solver_settings=settings)
    n = comp.steps
    commands = []
    for k in range(400):
        case = k % 4
        if case == 0:          # huge random preview and band
            preview = rng.normal(0, 100, n)
            low = preview - rng.uniform(0, 50, n)
            commands.append(comp.step(rng.normal(0, 30), preview, low, low + 100))
        elif case == 1:        # bang-bang preview, flipping every step
            commands.append(comp.step(1e3 * (-1) ** k, np.full(n, -1e4 * (-1) ** k)))
        elif case == 2:        # a step far outside the stroke, no preview
            commands.append(comp.step(50.0 * (-1) ** (k // 8)))
        else:
            commands.append(comp.step(rng.normal(0, 3), rng.normal(0, 3) * np.ones(n)))
    _check_limits(comp, commands)
    assert comp.counters['clipped'] == 0
    if settings is not None:
        assert comp.counters['solver_failures'] > 0


def test_solver_failure_returns_braking_command_and_counts():
    comp = HeaveCompensator(0.1, 4.0, 1.0, 1.0, 2.0, solver_settings={'max_iter': 1})
    comp.reset(position=0.2, velocity=0.8)
    commands = [comp.step(0.0, np.full(comp.steps, -5.0)) for _ in range(30)]
    assert comp.counters['solver_failures'] == 30
    _check_limits(comp, commands)
    speeds = np.abs([c[1] for c in commands])
    assert speeds[-1] < 1e-9 and np.all(np.diff(speeds) <= 1e-12)   # decelerates to rest


def _closed_loop_rms(comp, z, preview):
    residual = []
    for k in range(len(z) - comp.steps - 1):
        comp.step(z[k], z[k + 1:k + 1 + comp.steps] if preview else None)
        residual.append(z[k + 1] + comp.actual_position)
    return np.sqrt(np.mean(np.square(residual[100:])))


def test_perfect_preview_beats_no_preview_on_a_sinusoid():
    t = np.arange(0.0, 120.0, 0.1)
    z = 0.8 * np.sin(2 * np.pi * t / 8.0)      # within stroke 1 m, 1 m/s, 1 m/s^2
    make = {'dt': 0.1, 'horizon_s': 6.0, 'stroke': 1.0, 'velocity': 1.0, 'acceleration': 1.0,
            'latency_s': 0.3, 'actuator_lag_s': 0.5}
    perfect = _closed_loop_rms(HeaveCompensator(**make), z, True)
    reactive = _closed_loop_rms(HeaveCompensator(**make), z, False)
    assert perfect < 0.25 * reactive
    assert perfect < 0.05 * np.std(z)


@pytest.mark.parametrize('stroke_sd', [0.5, 3.0])
def test_perfect_preview_reaches_the_clipping_bound_at_any_froude_scale(stroke_sd):
    # no actuator within the stroke does better than p = clip(-z, -S, S) at every sample;
    # with slack velocity and acceleration limits the perfect-preview MPC should reach that
    # bound, at full scale as at model scale (lengths x s, times x sqrt(s)), where a solver
    # tolerance in metres once left a 1:85 model at 0.05 of the motion with a slack stroke
    ratios = []
    for scale in (1.0, 1.0 / 85.2, 1e-3):
        dt = 0.1 * np.sqrt(scale)
        t = dt * np.arange(800)
        z = scale * (1.5 * np.sin(2 * np.pi * t / (9.0 * np.sqrt(scale)))
                     + 0.6 * np.sin(2 * np.pi * t / (5.3 * np.sqrt(scale)) + 1.0))
        stroke = stroke_sd * np.std(z)
        settings = {'horizon_s': 4.0 * np.sqrt(scale), 'stroke': stroke,
                    'velocity': 10.0 * np.std(np.gradient(z, dt)),
                    'acceleration': 10.0 * np.std(np.gradient(np.gradient(z, dt), dt))}
        ratios.append(simulate(z, dt, settings, 'perfect', start=100)['rms_ratio'])
        scored = z[100:]
        bound = np.sqrt(np.mean(np.square(scored + np.clip(-scored, -stroke, stroke))))
        assert ratios[-1] <= bound / np.sqrt(np.mean(np.square(scored))) + 0.005
    np.testing.assert_allclose(ratios, ratios[0], rtol=1e-6)


def test_band_limits_blend_preview_toward_no_preview():
    make = {'dt': 0.1, 'horizon_s': 3.0, 'stroke': 1.0, 'velocity': 1.0, 'acceleration': 1.0,
            'solver_settings': TIGHT}
    preview = np.linspace(0.5, -0.5, 30)
    narrow, wide, plain, none = (HeaveCompensator(**make) for _ in range(4))
    assert narrow.step(0.1, preview, preview, preview) == pytest.approx(
        plain.step(0.1, preview), abs=1e-6)
    assert np.all(narrow.weights == 1.0)
    # an infinite band (no forecast at those leads) is the no-preview prediction
    infinite = np.full(30, np.inf)
    assert wide.step(0.1, preview, -infinite, infinite) == pytest.approx(
        none.step(0.1), abs=1e-6)
    assert np.all(wide.weights == 0.0)


def _blend_run(make, z, preview_error_sd, band_sd, rng, steps=4000, lead=1):
    """Step a compensator with previews of known error; return it after ``steps``."""
    comp = HeaveCompensator(**make)
    n = comp.steps
    for k in range(steps):
        future = z[k + 1:k + 1 + n]
        preview = future + rng.normal(0.0, preview_error_sd, n)
        comp.step(z[k], preview, preview - 1.6448536269514722 * band_sd,
                  preview + 1.6448536269514722 * band_sd)
    return comp


def test_band_blend_weight_is_the_minimum_variance_one():
    # white-noise motion held: the no-preview error variance is 2 s^2 at every lead; a
    # preview with independent error of sd f and a band of sd b (calibrated when b = f)
    rng = np.random.default_rng(7)
    z = rng.normal(0.0, 1.0, 4100)
    make = {'dt': 0.1, 'horizon_s': 2.0, 'stroke': 5.0, 'velocity': 50.0, 'acceleration': 500.0,
            'no_preview': 'hold', 'error_memory_s': 1e4}
    for error_sd, band_sd in ((1.0, 1.0), (2.0, 2.0), (1.0, 0.5), (0.5, 1.0)):
        comp = _blend_run(make, z, error_sd, band_sd, rng)
        # E[u^2] = (f / b)^2, so var_f = f^2 whatever the band claims; cov = 0
        expected = 2.0 / (2.0 + error_sd ** 2)
        np.testing.assert_allclose(comp.weights, expected, atol=0.06)
    # a band that is twice as wide today as usual halves the preview's weight in sd terms
    comp = _blend_run(make, z, 1.0, 1.0, rng)
    sd = np.full(comp.nodes, 2.0)
    np.testing.assert_allclose(comp.band_weights(sd), 2.0 / (2.0 + 4.0), atol=0.06)


def test_band_protects_against_a_wrong_forecast_with_a_narrow_band():
    # a forecast that is the motion's mirror image with a confident band: used as is it is
    # worse than no preview; with its band the blend learns its errors and drops it
    dt = 0.1
    z = _sinusoid(np.arange(0.0, 300.0, dt))
    leads = 0.5 * np.arange(1, 25)
    timeline = [PointForecast(t0, leads, -_sinusoid(t0 + leads), -_sinusoid(t0 + leads) - 0.01,
                              -_sinusoid(t0 + leads) + 0.01) for t0 in np.arange(0, 300, 8.0)]
    start = 1500
    runs = {mode: simulate(z, dt, SETTINGS, mode, timeline, start=start, anchor_s=0.0)
            for mode in ('reactive', 'forecast', 'band', 'perfect')}
    cost = {mode: run['cost'] for mode, run in runs.items()}
    assert cost['forecast'] > 2.0 * cost['reactive']
    assert value_captured(cost['band'], cost['reactive'], cost['perfect']) > -0.05


def _sine_prediction_errors(model, amplitude=1.0, period=9.0, dt=0.1, lead_s=1.0):
    """Return the RMS error of ``model``'s no-preview prediction of a sinusoid up to lead_s."""
    comp = HeaveCompensator(dt, lead_s, 10.0, 10.0, 10.0, no_preview=model)
    omega = 2 * np.pi / period
    errors = []
    for t in np.arange(0.0, 3 * period, dt):
        comp._observe(amplitude * np.sin(omega * t))
        truth = amplitude * np.sin(omega * (t + comp.leads_s))
        errors.append(comp.predict_without_preview() - truth)
    return np.sqrt(np.mean(np.square(errors[1:])))


def test_default_no_preview_extrapolates_and_beats_hold_on_a_sinusoid():
    comp = HeaveCompensator(0.1, 2.0, 1.0, 1.0, 1.0, latency_s=0.2)
    assert comp.no_preview == 'extrapolate'
    comp.step(0.3)
    comp.step(0.5)
    lead = comp.leads_s + 0.2
    # z + w tau (1 - exp(-lead / tau)), w the backward difference, tau 1 s
    np.testing.assert_allclose(comp.predict_without_preview(),
                               0.5 + 2.0 * (1.0 - np.exp(-lead)), rtol=1e-12)
    # on sin(w t) (T = 9 s), leads l = 0.1 ... 1 s, as phasors: the error of a prediction
    # with gain G(l) on the measurement is e^{iwl} - G(l), mean square over the phase
    # |e^{iwl} - G|^2 / 2. Held G = 1; extrapolated G = 1 + (1 - e^{-iw dt}) / dt g(l),
    # g(l) = tau (1 - e^{-l / tau}) with tau 1 s
    omega, leads, dt = 2 * np.pi / 9.0, 0.1 * np.arange(1, 11), 0.1
    rotation = np.exp(1j * omega * leads)
    gain = 1.0 + (1.0 - np.exp(-1j * omega * dt)) / dt * (1.0 - np.exp(-leads))
    held = np.sqrt(np.mean(np.abs(rotation - 1.0) ** 2 / 2.0))
    extrapolated = np.sqrt(np.mean(np.abs(rotation - gain) ** 2 / 2.0))
    assert _sine_prediction_errors('hold') == pytest.approx(held, rel=0.03)
    assert _sine_prediction_errors('extrapolate') == pytest.approx(extrapolated, rel=0.03)
    assert extrapolated < 0.5 * held
    # and in closed loop: the reactive MPC's residual with the default is below hold's
    t = np.arange(0.0, 120.0, 0.1)
    z = 0.8 * np.sin(2 * np.pi * t / 8.0)
    make = {'dt': 0.1, 'horizon_s': 6.0, 'stroke': 1.0, 'velocity': 1.0, 'acceleration': 1.0,
            'latency_s': 0.3}
    extrapolated = _closed_loop_rms(HeaveCompensator(**make), z, False)
    held_loop = _closed_loop_rms(HeaveCompensator(**make, no_preview='hold'), z, False)
    assert extrapolated < 0.5 * held_loop


def test_bad_input_raises():
    comp = HeaveCompensator(0.1, 2.0, 1.0, 1.0, 1.0)
    good = np.zeros(comp.steps)
    for args in [(np.nan,), (np.inf,), (0.0, np.zeros(comp.steps - 1)),
                 (0.0, np.r_[good[:-1], np.nan]), (0.0, good, good), (0.0, None, good, good),
                 (0.0, good, good + 1.0, good), (0.0, good, good + np.inf, good + np.inf),
                 (0.0, good, good - np.inf, good - np.inf), (0.0, np.r_[good[:-1], np.inf])]:
        with pytest.raises(ValueError):
            comp.step(*args)
    make = {'dt': 0.1, 'horizon_s': 2.0, 'stroke': 1.0, 'velocity': 1.0, 'acceleration': 1.0}
    for bad in [{'dt': 0.0}, {'stroke': -1.0}, {'velocity': np.nan}, {'horizon_s': 0.1},
                {'latency_s': -0.1}, {'no_preview': 'linear'}, {'fine_steps': 0}]:
        with pytest.raises(ValueError):
            HeaveCompensator(**{**make, **bad})
    with pytest.raises(ValueError):
        comp.reset(position=2.0)
    assert comp.counters['steps'] == 0


def _sinusoid(t):
    return 1.2 * np.sin(2 * np.pi * t / 9.0) + 0.4 * np.sin(2 * np.pi * t / 5.3 + 1.0)


SETTINGS = {'horizon_s': 6.0, 'stroke': 1.0, 'velocity': 0.8, 'acceleration': 0.8,
            'latency_s': 0.2, 'actuator_lag_s': 0.3}


def test_closed_loop_exact_forecasts_match_perfect_preview():
    dt = 0.1
    z = _sinusoid(np.arange(0.0, 150.0, dt))
    # exact forecasts every 8 s on a 0.5 s grid, 12 s long
    leads = 0.5 * np.arange(1, 25)
    timeline = [PointForecast(t0, leads, _sinusoid(t0 + leads)) for t0 in np.arange(0, 150, 8.0)]
    start = 200
    perfect = simulate(z, dt, SETTINGS, 'perfect', start=start)
    forecast = simulate(z, dt, SETTINGS, 'forecast', timeline, start=start, anchor_s=0.0)
    reactive = simulate(z, dt, SETTINGS, 'reactive', start=start)
    assert forecast['rms_ratio'] < perfect['rms_ratio'] + 0.1 * (reactive['rms_ratio']
                                                                 - perfect['rms_ratio'])
    assert value_captured(forecast['cost'], reactive['cost'], perfect['cost']) > 0.9
    assert all(r['limit_hits'] == 0 for r in (perfect, forecast, reactive))
    none = simulate(z, dt, SETTINGS, 'none', start=start)
    assert none['rms_ratio'] == pytest.approx(1.0)
    with pytest.raises(ValueError):
        simulate(z, dt, SETTINGS, 'psychic')
    with pytest.raises(ValueError):
        simulate(z, dt, {**SETTINGS, 'latency_s': 0.15}, 'reactive')


def test_residual_from_commands_reproduces_the_simulation():
    dt = 0.1
    t = np.arange(0.0, 60.0, dt)
    z = _sinusoid(t)
    run = simulate(z, dt, SETTINGS, 'reactive')
    residual, ratio = residual_from_commands(t, run['commands'][:, 0], t, z,
                                             SETTINGS['actuator_lag_s'])
    np.testing.assert_allclose(residual, run['residual'], atol=1e-9)
    assert ratio == pytest.approx(run['rms_ratio'], rel=1e-9)
    with pytest.raises(ValueError):
        residual_from_commands(t[::-1], run['commands'][:, 0], t, z)
    with pytest.raises(ValueError):
        residual_from_commands(t, np.r_[np.nan, run['commands'][1:, 0]], t, z)


def test_preview_and_point_forecast_band():
    leads = np.arange(1.0, 11.0)
    forecast = PointForecast(100.0, leads, 2.0 * leads, 2.0 * leads - 1.0, 2.0 * leads + 1.0)
    preview, lower, upper = preview_at(forecast, 103.0, np.array([0.5, 1.0, 9.0]), 0.0, 103.0,
                                       anchor_s=0.0)
    np.testing.assert_allclose(preview, [7.0, 8.0, 20.0])      # linear: 2 (3 + lead)
    np.testing.assert_allclose((upper - lower)[:2], 2.0)
    assert lower[2] == -np.inf and upper[2] == np.inf          # past the forecast's end
    shifted, _, _ = preview_at(forecast, 103.0, np.array([0.0]), 7.0, 103.0, anchor_s=1.0)
    np.testing.assert_allclose(shifted, 7.0)                   # anchored to the measurement
    # band of a deck point: heave band only -> the same half-width; pitch band -> |x| times
    hrp = np.zeros((2, 3))
    heave_only = point_forecast(0.0, [1.0, 2.0], hrp, (-50.0, 5.0), hrp - [0.3, 0, 0],
                                hrp + [0.3, 0, 0])
    np.testing.assert_allclose(heave_only.upper - heave_only.values, 0.3)
    pitch_only = point_forecast(0.0, [1.0, 2.0], hrp, (-50.0, 5.0), hrp - [0, 0, 0.01],
                                hrp + [0, 0, 0.01])
    np.testing.assert_allclose(pitch_only.upper - pitch_only.values, 0.5)
