# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""Calm-window probabilities against closed forms (ship_dmd_forecast.quiescence)."""
import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from scipy.special import erf
from scipy.stats import norm
from ship_dmd_forecast.control import point_vertical_motion
from ship_dmd_forecast.messages import euler_to_quaternion
from ship_dmd_forecast.quiescence import (assess, climatology, key_values, LEVELS, observed,
                                          parse_limit, parse_limits, PRESETS, unavailable)

DT = 0.5
NAMES = ['heave', 'roll', 'pitch']
ROLL = parse_limits(['roll abs 2.5 deg'])


def _roll_paths(roll_rad):
    """Paths (n, steps, 3) with the given roll and zero heave and pitch."""
    roll_rad = np.atleast_2d(roll_rad)
    paths = np.zeros(roll_rad.shape + (3,))
    paths[..., 1] = roll_rad
    return paths


HISTORY = np.zeros((10, 3))


def _no_run(p, n_op, length):
    """P(no n_op consecutive successes among `length` Bernoulli(p) trials), by recursion."""
    state = np.zeros(n_op)            # state[j]: probability the current run has length j
    state[0] = 1.0
    for _ in range(length):
        new = np.zeros(n_op)
        new[0] = (1 - p) * state.sum()
        new[1:] = p * state[:-1]      # a run reaching n_op leaves the no-run set
        state = new
    return state.sum()


def test_independent_gaussian_leads():
    rng = np.random.default_rng(4)
    n, steps, sigma, n_op = 40000, 12, 0.04, 3
    paths = _roll_paths(sigma * rng.standard_normal((n, steps)))
    q = assess(paths, NAMES, DT, HISTORY, ROLL, t_op_s=n_op * DT, confidence=0.5)
    p = erf(math.radians(2.5) / (sigma * math.sqrt(2)))
    se = lambda x: 5 * math.sqrt(x * (1 - x) / n)  # noqa: E731
    assert q.n_op == n_op
    np.testing.assert_allclose(q.p_within, p, atol=se(p))
    np.testing.assert_allclose(q.p_complete, p ** n_op, atol=se(p ** n_op))
    p_window = 1 - _no_run(p, n_op, steps)
    assert abs(q.p_window - p_window) < se(p_window)
    # first window at s: no run before s - 1, lead s - 1 out (s > 0), then n_op in
    first = [p ** n_op] + [_no_run(p, n_op, s - 1) * (1 - p) * p ** n_op
                           for s in range(1, steps - n_op + 1)]
    assert abs(sum(first) - p_window) < 1e-12       # the two closed forms agree
    expected = DT * sum((s + 1) * f for s, f in enumerate(first)) / p_window
    assert abs(q.expected_start_s - expected) < 0.02
    assert q.state == ('go' if p ** n_op >= 0.5 else 'no-go')


@pytest.mark.parametrize('sigma_order', ['increasing', 'decreasing'])
def test_perfectly_correlated_leads(sigma_order):
    n, steps, n_op = 20000, 10, 2
    sigma = np.linspace(0.02, 0.08, steps)
    if sigma_order == 'decreasing':
        sigma = sigma[::-1]
    z = norm.ppf((np.arange(n) + 0.5) / n)          # stratified: errors O(1/n)
    paths = _roll_paths(z[:, None] * sigma[None, :])
    p_lead = erf(math.radians(2.5) / (sigma * math.sqrt(2)))
    starts = steps - n_op + 1
    p_complete = np.array([p_lead[s:s + n_op].min() for s in range(starts)])
    confidence = 0.5 * (p_complete.min() + p_complete.max())
    q = assess(paths, NAMES, DT, HISTORY, ROLL, t_op_s=n_op * DT, confidence=confidence)
    np.testing.assert_allclose(q.p_within, p_lead, atol=3 / n)
    np.testing.assert_allclose(q.p_complete, p_complete, atol=3 / n)
    assert abs(q.p_window - p_complete.max()) < 3 / n
    first_confident = np.flatnonzero(p_complete >= confidence)[0]
    assert q.seconds_to_window == pytest.approx((first_confident + 1) * DT)
    if sigma_order == 'increasing':       # a path has a window iff its first start is one
        assert q.expected_start_s == pytest.approx(DT)
        assert q.state == 'go'
    else:                                 # first window at s when |z| in (thr/s_{s-1}, thr/s_s]
        first = np.diff(np.concatenate([[0.0], p_complete]))
        expected = DT * np.sum((np.arange(starts) + 1) * first) / p_complete.max()
        assert q.expected_start_s == pytest.approx(expected, abs=0.01)
        assert q.state == 'amber'


def test_deterministic_paths():
    roll = np.radians([0, 0, 3, 0, 0, 0, 3, 0, 0, 0])
    paths = np.repeat(_roll_paths(roll), 5, axis=0)
    q = assess(paths, NAMES, DT, HISTORY, ROLL, t_op_s=1.2, confidence=0.9)   # 3 leads
    assert q.n_op == 3
    np.testing.assert_array_equal(q.p_within, [1, 1, 0, 1, 1, 1, 0, 1, 1, 1])
    np.testing.assert_array_equal(q.p_complete, [0, 0, 0, 1, 0, 0, 0, 1])
    assert (q.p_window, q.state) == (1.0, 'amber')
    assert q.seconds_to_window == q.expected_start_s == 4 * DT
    assert q.p_next_window == 1.0
    assert q.p_window_by(3.5 * DT) == 0.0 and q.p_window_by(4 * DT) == 1.0
    assert observed(paths[0], NAMES, DT, HISTORY, ROLL, 1.2) == 3
    go = assess(paths, NAMES, DT, HISTORY, ROLL, t_op_s=1.0, confidence=0.9)  # 2 leads
    assert (go.state, go.seconds_to_window) == ('go', DT)
    never = assess(paths, NAMES, DT, HISTORY, ROLL, t_op_s=2.0, confidence=0.9)
    assert (never.state, never.p_window, never.expected_start_s) == ('no-go', 0.0, None)
    assert never.seconds_to_window is None and never.p_next_window is None
    assert observed(paths[0], NAMES, DT, HISTORY, ROLL, 2.0) == -1


def test_deviation_from_the_recent_mean():
    history = np.zeros((20, 3))
    history[:, 0] = np.where(np.arange(20) < 12, 0.0, 10.0)     # the last 8 rows at 10 m
    paths = np.zeros((1, 4, 3))
    paths[0, :, 0] = [10.2, 10.4, 9.7, 10.0]
    dev = parse_limits(['heave dev 0.35 m'])
    q = assess(paths, NAMES, DT, history, dev, 0.5, 0.5, mean_samples=8)
    np.testing.assert_array_equal(q.p_within, [1, 0, 1, 1])
    everything = assess(paths, NAMES, DT, history, dev, 0.5, 0.5)         # mean 4 m
    np.testing.assert_array_equal(everything.p_within, 0)
    absolute = assess(paths, NAMES, DT, history, parse_limits(['heave abs 10.3 m']), 0.5, 0.5)
    np.testing.assert_array_equal(absolute.p_within, [1, 0, 1, 1])


def test_deck_point_matches_a_rotation_of_the_hull():
    """The sign convention the deck limits rely on (REP 103 z-y-x, variables.py)."""
    roll, pitch, yaw = np.radians([3.0, -2.0, 7.0]), np.radians([1.5, 2.0, -1.0]), [0.4] * 3
    point = np.array([-40.0, 6.0, 0.0])
    rotated = Rotation.from_quat(euler_to_quaternion(roll, pitch, yaw)).apply(point)
    np.testing.assert_allclose(point_vertical_motion(0.5, roll, pitch, point[:2]),
                               0.5 + rotated[:, 2], atol=1e-12)


def test_deck_vertical_velocity_limits():
    steps, point = 6, (-50.0, 0.0)
    pitch = np.radians(0.2) * np.arange(1, steps + 1) ** 2         # accelerating bow-up/down
    paths = np.zeros((1, steps, 3))
    paths[0, :, 2] = pitch
    vertical = 50.0 * np.sin(np.concatenate([[0.0], pitch]))      # -x sin(pitch), x = -50
    speed = np.abs(np.diff(vertical)) / DT
    limit = parse_limits(['deck_vertical_velocity abs 1.5 m/s'])
    q = assess(paths, NAMES, DT, HISTORY, limit, DT, 0.5, deck_point=point)
    np.testing.assert_array_equal(q.p_within, speed <= 1.5)
    assert 0 < (speed <= 1.5).sum() < steps                       # the test separates
    position = parse_limits(['deck_vertical abs 1.0 m'])
    q = assess(paths, NAMES, DT, HISTORY, position, DT, 0.5, deck_point=point)
    np.testing.assert_array_equal(q.p_within, np.abs(vertical[1:]) <= 1.0)


def test_stanag_preset_binds_the_limit_violated_most():
    limits = parse_limits(PRESETS['stanag4154'])
    assert [limit.threshold for limit in limits] == pytest.approx(
        [math.radians(2.5), math.radians(1.5), 1.0])
    paths = np.zeros((3, 4, 3))
    paths[:, :, 2] = math.radians(2.0)          # pitch out everywhere, roll never
    paths[0, :2, 1] = math.radians(3.0)
    q = assess(paths, NAMES, DT, HISTORY, limits, DT, 0.5)
    assert q.binding_limit == 'pitch abs 1.5 deg' and q.state == 'no-go'


def test_climatology_counts_the_history_record():
    roll = np.radians([0, 0, 3, 0, 0, 3, 3, 0, 0, 0, 3, 0])
    history = _roll_paths(roll)[0]
    # windows of 2 leads start at rows 0 (0-1), 3 (3-4), 7 (7-8), 8 (8-9);
    # origin o sees leads o+1 .. and asks for a start among its first 2 leads
    starts = {0, 3, 7, 8}
    origins = range(len(roll) - 1 - 2 - 1 + 1)
    hits = [any(o + 1 + j in starts for j in range(2)) for o in origins]
    assert climatology(history, NAMES, DT, ROLL, 2 * DT, 2 * DT) == pytest.approx(np.mean(hits))
    assert climatology(history[:3], NAMES, DT, ROLL, 2 * DT, 2 * DT) is None


def test_key_values_are_finite_numbers_or_none():
    roll = np.radians([0, 0, 3, 0, 0, 0, 3, 0, 0, 0])
    for t_op in (1.0, 1.2, 2.0):
        q = assess(_roll_paths(roll), NAMES, DT, HISTORY, ROLL, t_op, 0.9)
        values = dict(key_values(q, t_op, 0.9, ['roll abs 2.5 deg'], 1))
        assert values['state'] == q.state
        for key in ('p_window', 'expected_start_s', 'seconds_to_window', 'p_next_window',
                    'p_go_now', 'dt_s', 'horizon_s', 't_op_s', 'confidence'):
            assert values[key] == 'none' or math.isfinite(float(values[key]))
        assert len(values['p_within'].split(',')) == 10
        assert len(values['p_complete'].split(',')) == 10 - q.n_op + 1
    assert dict(unavailable('method paper', 1.0, 0.9, []))['state'] == 'unavailable'


@pytest.mark.parametrize('text', ['roll abs', 'bow abs 1', 'roll max 1 deg', 'roll abs x deg',
                                  'roll abs 1 m', 'roll abs -1 deg', 'roll abs nan',
                                  'heave dev 0 m', 'heave abs inf m'])
def test_bad_limits(text):
    with pytest.raises(ValueError):
        parse_limit(text)


def test_bad_input():
    paths = _roll_paths(np.zeros((2, 4)))
    ok = {'names': NAMES, 'dt': DT, 'history': HISTORY, 'limits': ROLL, 't_op_s': DT,
          'confidence': 0.5}
    assess(paths, **ok)
    bad = [{'names': ['heave', 'roll']}, {'names': ['roll', 'roll', 'pitch']},
           {'dt': 0.0}, {'dt': float('nan')}, {'history': np.zeros((0, 3))},
           {'history': np.full((4, 3), np.inf)}, {'limits': ()}, {'t_op_s': 0.0},
           {'t_op_s': 5 * DT}, {'confidence': 1.0}, {'confidence': 0.0},
           {'names': ['heave', 'sway', 'pitch']}]           # roll missing
    for change in bad:
        with pytest.raises(ValueError):
            assess(paths, **{**ok, **change})
    for wrong in (np.zeros((4, 3)), np.full((2, 4, 3), np.nan), np.zeros((2, 0, 3))):
        with pytest.raises(ValueError):
            assess(wrong, **ok)
    with pytest.raises(ValueError):
        parse_limits(['roll abs 1 deg', 'roll dev 2 deg'])
    with pytest.raises(ValueError):
        parse_limits('roll abs 1 deg')
    with pytest.raises(ValueError):
        climatology(HISTORY, NAMES, DT, ROLL, DT, 0.1 * DT)


def test_report_is_the_assessment_of_the_forecasters_paths():
    from ship_dmd_forecast.auto import AutoForecaster
    from ship_dmd_forecast.config import complete
    from ship_dmd_forecast.quiescence import report
    t = np.arange(400) * 0.25
    history = np.stack([0.5 * np.sin(1.1 * t),
                        0.03 * np.sin(1.1 * t + 1.0) + 0.01 * np.sin(0.4 * t),
                        0.01 * np.sin(1.1 * t - 0.5)], axis=1)
    names = ['z', 'roll', 'pitch']          # deck limits take heave from z when it is absent
    forecaster = AutoForecaster(samples_per_wave=8, now=2).fit(history, 0.25)
    config = complete({'quiescence_t_op_s': 1.0, 'quiescence_paths': 50, 'samples_per_wave': 8,
                       'quiescence_mean_waves': 4, 'quiescence_deck_x': -20.0})
    level, message, values = report(forecaster, history, names, 0.25, 16, config, 2.0, seed=3)
    limits = parse_limits(config['quiescence_limits'])
    q = assess(forecaster.sample_paths(16, 50, seed=3), names, 0.25, history, limits, 1.0,
               0.9, deck_point=(-20.0, 0.0), mean_samples=32)
    assert (level, message) == ({'go': 0, 'amber': 1, 'no-go': 2}[q.state], q.state)
    assert dict(values) == dict(key_values(q, 1.0, 0.9, config['quiescence_limits'], 50))
    level, message, values = report(None, history, names, 0.25, 16, config, 2.0)
    assert level == 3 and message.startswith('unavailable: ') and 'paper' in message
    level, message, _ = report(forecaster, history, names, 0.25, 16,
                               {**config, 'quiescence_t_op_s': 0.0}, 8.0)   # T_op = T_e
    assert level == 3 and 'horizon' in message


def _expit(z):
    return 1.0 / (1.0 + np.exp(-z))


def _logit(p):
    return np.log(p / (1.0 - p))


def _source(n, seed, slope):
    """Return true probabilities q, issued p = expit(slope logit q), outcomes ~ Bernoulli(q)."""
    rng = np.random.default_rng(seed)
    q = rng.uniform(0.1, 0.9, n)
    return q, _expit(slope * _logit(q)), rng.uniform(size=n) < q


def test_recalibration_without_outcomes_is_the_identity():
    from ship_dmd_forecast.quiescence import fit_isotonic, OnlineRecalibration
    p = np.array([0.0, 0.2, 0.5, 0.93, 1.0])
    np.testing.assert_allclose(OnlineRecalibration(half_life=10.0)(p, now=0.0), p, atol=1e-12)
    np.testing.assert_allclose(np.interp(p, *fit_isotonic([], [])), p, atol=1e-12)


def test_isotonic_fit_is_the_weighted_isotonic_regression():
    from ship_dmd_forecast.quiescence import _pool_adjacent_violators, fit_isotonic
    optimize = pytest.importorskip('scipy.optimize')
    if not hasattr(optimize, 'isotonic_regression'):
        pytest.skip('scipy < 1.12')
    rng = np.random.default_rng(10)
    x, level, weight = np.arange(300.0), rng.uniform(size=300), rng.uniform(0.1, 2.0, 300)
    centres, values = _pool_adjacent_violators(x, level, weight)
    fitted = optimize.isotonic_regression(level, weights=weight).x
    blocks = np.split(np.arange(300), np.flatnonzero(np.diff(fitted) > 1e-12) + 1)
    np.testing.assert_allclose(values, [fitted[b[0]] for b in blocks], atol=1e-12)
    np.testing.assert_allclose(centres, [np.average(x[b], weights=weight[b]) for b in blocks])
    # one outcome at 0.3 (seen) and two at 0.7 (not): pooled with the identity's points
    knots = fit_isotonic([0.3, 0.7, 0.7], [True, False, False], prior=21.0)
    assert np.all(np.diff(knots[0]) > 0) and np.all(np.diff(knots[1]) > 0)
    with pytest.raises(ValueError):
        fit_isotonic([0.3, 0.7], [True])
    with pytest.raises(ValueError):
        fit_isotonic([0.3], [True], prior=0.0)


def test_calibrated_probabilities_keep_the_identity_map():
    from ship_dmd_forecast.quiescence import fit_isotonic
    q, p, seen = _source(40000, 1, slope=1.0)
    grid = np.linspace(0.15, 0.85, 15)
    np.testing.assert_allclose(np.interp(grid, *fit_isotonic(p, seen)), grid, atol=0.04)


def test_an_overconfident_source_is_recalibrated_to_reliability():
    from ship_dmd_forecast.quiescence import fit_isotonic
    q, p, seen = _source(40000, 2, slope=2.0)             # logit twice the true one
    knots = fit_isotonic(p, seen)
    fresh_q, fresh_p, fresh_seen = _source(40000, 3, slope=2.0)
    out = np.interp(fresh_p, *knots)                      # closed form: expit(logit(p) / 2)
    inside = (fresh_q > 0.15) & (fresh_q < 0.85)          # the regression steps at the ends
    assert np.max(np.abs(out - fresh_q)[inside]) < 0.04
    for low in np.arange(0.0, 1.0, 0.1):                  # reliability diagram, 10 bins
        new = (out >= low) & (out < low + 0.1)
        if new.sum() >= 500:
            assert abs(out[new].mean() - fresh_seen[new].mean()) < 0.03
    raw = fresh_p >= 0.9
    assert abs(fresh_p[raw].mean() - fresh_seen[raw].mean()) > 0.1   # before


def test_few_outcomes_are_shrunk_to_the_identity():
    from ship_dmd_forecast.quiescence import fit_isotonic
    q, p, seen = _source(4000, 6, slope=2.0)
    grid = np.linspace(0.05, 0.95, 19)
    truth = _expit(_logit(grid) / 2.0)                    # the inverse of the source's map
    away = [np.abs(np.interp(grid, *fit_isotonic(p[:n], seen[:n])) - grid).max()
            for n in (0, 30, 4000)]
    assert away[0] < 1e-12 and away[1] < away[2]
    assert np.abs(np.interp(grid, *fit_isotonic(p, seen)) - truth).max() < 0.1
    assert np.abs(np.interp(grid, *fit_isotonic(p, seen, prior=1e9)) - grid).max() < 1e-4


def test_online_recalibration_is_causal_and_forgets():
    from ship_dmd_forecast.quiescence import fit_isotonic, OnlineRecalibration
    q, p, seen = _source(400, 7, slope=2.0)
    online = OnlineRecalibration(half_life=50.0)
    for i in range(400):
        online.add(p[i], seen[i], known_at=float(i))
    assert len(online) == 400
    # at time 199 only the first 200 outcomes are known, weighted by their age
    knots = fit_isotonic(p[:200], seen[:200], 0.5 ** ((199.0 - np.arange(200)) / 50.0))
    np.testing.assert_allclose(online(p, 199.0), np.interp(p, *knots), rtol=1e-12)
    np.testing.assert_allclose(online(0.9, -1.0), 0.9)   # nothing known yet
    online(0.5, 1399.0)                                   # 20 half-lives on: 0..399 dropped
    assert len(online) == 0 and online(0.3, 1400.0) == pytest.approx(0.3)
    with pytest.raises(ValueError):
        OnlineRecalibration(half_life=0.0)


def test_overconfident_scenario_paths_recalibrated_online():
    """
    Paths narrower than the sea: assess over-trusts calm; the online map corrects it.

    At each origin the roll is i.i.d. N(0, sigma^2) over the leads, sigma varying between
    origins; the paths have 0.7 sigma. P(calm over 4 leads) is erf(thr / (sigma sqrt 2))^4.
    """
    from ship_dmd_forecast.quiescence import OnlineRecalibration
    rng = np.random.default_rng(8)
    thr, n_op = math.radians(2.5), 4
    online, raw, fixed, truth = OnlineRecalibration(half_life=1e9), [], [], []
    for origin in range(1500):
        sigma = thr * rng.uniform(0.4, 1.6)
        paths = _roll_paths(0.7 * sigma * rng.standard_normal((200, n_op)))
        p = assess(paths, NAMES, DT, HISTORY, ROLL, t_op_s=n_op * DT,
                   confidence=0.5).p_complete[0]
        seen = observed(_roll_paths(sigma * rng.standard_normal(n_op))[0], NAMES, DT,
                        HISTORY, ROLL, t_op_s=n_op * DT) == 0
        raw.append(p), fixed.append(float(online(p, origin))), truth.append(seen)
        online.add(p, seen, known_at=origin + n_op)
    raw, fixed, truth = (np.array(a[500:]) for a in (raw, fixed, truth))
    exact = np.mean(truth)                                  # skill against the base rate

    def gap(prob):                                          # worst bin of >= 50
        bins = np.minimum((prob * 10).astype(int), 9)
        return max(abs(prob[bins == b].mean() - truth[bins == b].mean())
                   for b in range(10) if np.sum(bins == b) >= 50)
    assert gap(raw) > 0.2 and gap(fixed) < 0.1
    assert np.mean((fixed - truth) ** 2) < np.mean((raw - truth) ** 2)
    assert np.mean((fixed - truth) ** 2) < np.mean((exact - truth) ** 2)


def test_issued_record_judges_each_issue_by_the_record_that_followed():
    from ship_dmd_forecast.quiescence import IssuedRecord
    rng = np.random.default_rng(9)
    series = np.zeros((400, 3))
    series[:, 1] = math.radians(2.5) * 1.2 * rng.standard_normal(400)
    record = IssuedRecord(NAMES, DT, ROLL, 2.0, (0.0, 0.0), 8, half_life_s=1e9)
    issued, expected = {}, []
    for end in range(40, 400, 3):                  # history rows end at stamp end * DT
        history, stamp = series[end - 30:end], end * DT
        record.resolve(history, stamp)
        p = rng.uniform()
        record.issue(stamp, p, history)
        issued[end] = p
        if end + 4 <= 400 - 3:                     # judged by a later resolve
            first = observed(series[end:end + 4], NAMES, DT, series[end - 9:end], ROLL, 2.0,
                             mean_samples=8)
            expected.append((p, first == 0, (end + 4) * DT))
    rows = record.recalibration._rows
    assert rows == expected[:len(rows)] and len(rows) >= len(expected) - 2
    record.resolve(series[:30], 30 * DT)                 # time went back: a new record
    assert len(record.recalibration) == 0 and record._pending == []


def test_report_recalibrates_with_the_callers_records():
    from ship_dmd_forecast.auto import AutoForecaster
    from ship_dmd_forecast.config import complete
    from ship_dmd_forecast.quiescence import report
    t = np.arange(600) * 0.25
    series = np.stack([0.5 * np.sin(1.1 * t), 0.03 * np.sin(1.1 * t + 1.0)
                       + 0.01 * np.sin(0.4 * t), 0.01 * np.sin(1.1 * t - 0.5)], axis=1)
    names = ['z', 'roll', 'pitch']
    config = complete({'quiescence_t_op_s': 1.0, 'quiescence_paths': 50, 'samples_per_wave': 8,
                       'quiescence_mean_waves': 4, 'quiescence_deck_x': -20.0})
    forecaster, records = AutoForecaster(samples_per_wave=8, now=2), {}
    for end in range(400, 600, 8):
        history = series[end - 400:end]
        forecaster.fit(history, 0.25)
        level, message, values = report(forecaster, history, names, 0.25, 16, config, 2.0,
                                        seed=3, records=records, stamp=end * 0.25)
        values = dict(values)
        assert level < 3 and len(records) == 1
    (record,) = records.values()
    assert int(values['recalibration_outcomes']) == len(record.recalibration) > 10
    raw = float(values['p_go_now_raw'])
    assert float(values['p_go_now']) == pytest.approx(
        float(record.recalibration(raw, end * 0.25)), abs=1e-3)
    report(forecaster, history, names, 0.25, 16, {**config, 'quiescence_t_op_s': 2.0}, 2.0,
           seed=3, records=records, stamp=end * 0.25)
    assert len(records) == 1 and record not in records.values()     # a new event


@pytest.mark.parametrize('t_op_s', [1.5, DT, 12 * DT])             # 3, 1 and all 12 leads
def test_recalibration_keeps_the_probabilities_coherent(t_op_s):
    """Raised completions raise the leads they hold and the window probability, no more."""
    from ship_dmd_forecast.quiescence import recalibrate
    rng = np.random.default_rng(8)
    paths = rng.normal(0.0, math.radians(2.0), (400, 12, 3))
    q = assess(paths, NAMES, DT, HISTORY, ROLL, t_op_s=t_op_s, confidence=0.8)
    lifted = recalibrate(q, lambda p: np.minimum(1.0, 2.0 * np.asarray(p)), 0.8)
    np.testing.assert_allclose(lifted.p_complete, np.minimum(1.0, 2.0 * q.p_complete))
    # by a direct loop: each lead at least every lifted window that holds it, else unchanged
    for lead in range(q.p_within.size):
        starts = range(max(0, lead - q.n_op + 1), min(lead + 1, q.p_complete.size))
        holding = [lifted.p_complete[s] for s in starts]
        assert lifted.p_within[lead] == max([q.p_within[lead]] + holding)
    assert lifted.p_window == max(q.p_window, lifted.p_complete.max())
    lowered = recalibrate(q, lambda p: 0.5 * np.asarray(p), 0.8)
    np.testing.assert_array_equal(lowered.p_within, q.p_within)
    assert lowered.p_window == q.p_window


def test_engine_first_forecast_at_start_up_has_a_consistent_assessment():
    """
    The engine's first calm-window report (its start-up forecaster) is finite and coherent.

    Checked against the start-up forecaster's own paths counted here: a start completes where
    every lead of its ``n_op`` is within every ``dev`` limit (deviation from the mean of the
    last 8 waves), and a longer operation never completes more often from the same start.
    """
    from ship_dmd_forecast.auto_startup import StartupForecaster
    from ship_dmd_forecast.engine import ForecastEngine
    from ship_dmd_forecast.quiescence import report
    from test_engine import messages, VARIABLES
    limits = ['heave dev 0.6 m', 'pitch dev 0.03 rad']
    config = {'method': 'auto', 'variables': VARIABLES, 'niw': 8, 'nde': 0, 'nts': 2,
              'now': 2, 'encounter_period': 2.0, 'max_gap_s': 0.5, 'history_waves': 16,
              'quiescence_limits': limits, 'quiescence_t_op_s': 1.0, 'quiescence_paths': 400}
    engine = ForecastEngine(config)
    first = []
    for kind, stamp, fields in messages(0.0, 40.0, 2.0):
        engine.push(kind, stamp, fields, on_forecast=first.append)
        if first:
            break
    assert isinstance(engine.model_in_use, StartupForecaster)      # no selection yet
    level, message, pairs = engine.quiescence()
    values = dict(pairs)
    assert message in ('go', 'amber', 'no-go') and level == LEVELS[message]
    within = np.array(values['p_within'].split(','), dtype=float)
    complete = np.array(values['p_complete'].split(','), dtype=float)
    steps, n_op = engine.steps, 16                                  # T_op 1 s, dt 1/16 s
    assert within.size == steps and complete.size == steps - n_op + 1
    assert np.all((within >= 0) & (within <= 1)) and np.all((complete >= 0) & (complete <= 1))
    # no outcome yet: the recalibration is the identity
    assert values['recalibration_outcomes'] == '0'
    assert values['p_go_now'] == values['p_go_now_raw'] == f'{complete[0]:.3f}'
    # the probabilities are those of the start-up forecaster's paths, counted here
    _, window = engine.grid.ring.window()
    paths = engine.model_in_use.sample_paths(steps, 400, seed=engine.grid.rows)
    inside = np.ones(paths.shape[:2], dtype=bool)
    for text in limits:
        name, _, threshold, _ = text.split()
        j = VARIABLES.index(name)
        mean = window[-8 * 32:, j].mean()
        inside &= np.abs(paths[:, :, j] - mean) <= float(threshold)
    counted = np.array([inside[:, s:s + n_op].all(axis=1).mean()
                        for s in range(steps - n_op + 1)])
    np.testing.assert_allclose(complete, counted, atol=6e-4)
    np.testing.assert_allclose(within, inside.mean(axis=0), atol=6e-4)
    assert 0.0 < counted.mean() < 1.0                               # not a trivial answer
    confident = np.flatnonzero(complete >= 0.9)
    assert message == ('no-go' if not confident.size else 'go' if confident[0] == 0
                       else 'amber')
    # the same paths for an operation twice as long: never more likely from any start
    _, _, longer = report(engine.model_in_use, window, engine.names, engine.grid.dt, steps,
                          {**engine.config, 'quiescence_t_op_s': 2.0}, 2.0, seed=engine.grid.rows)
    twice = np.array(dict(longer)['p_complete'].split(','), dtype=float)
    assert twice.size == complete.size - n_op
    assert np.all(twice <= complete[:twice.size] + 1e-9)
