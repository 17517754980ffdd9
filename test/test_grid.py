# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""The grid resampler against independent interpolation, and its fault handling."""
from pathlib import Path

import numpy as np
import pytest
from ship_dmd_forecast.bagio.resample import resample_bag
from ship_dmd_forecast.encounter import EncounterPeriodEstimator, estimate_encounter_period
from ship_dmd_forecast.grid import GridResampler, GridRing, resample_topics
from ship_dmd_forecast.messages import FIELDS
from ship_dmd_forecast.skill import ForecastSkill

NS = 1_000_000_000
ODO = FIELDS['odometry']
BAGS = Path(__file__).resolve().parents[1] / 'bags'


def _odometry(t, heave=0.0, yaw=0.0, u=1.0, roll=0.0):
    """Odometry fields at time t with the given heave, yaw and roll (pitch 0)."""
    cr, sr = np.cos(roll / 2), np.sin(roll / 2)
    cy, sy = np.cos(yaw / 2), np.sin(yaw / 2)
    # q_z(yaw) q_x(roll)
    row = {'x': u * t, 'y': 0.0, 'z': heave, 'u': u, 'v': 0.0, 'w': 0.0, 'p': 0.0, 'q': 0.0,
           'r': 0.0, 'qw': cy * cr, 'qx': cy * sr, 'qy': sy * sr, 'qz': sy * cr}
    return np.array([row[f] for f in ODO])


def _stamps(rng, start, stop, rate):
    """Jittered increasing stamps [ns] at about ``rate`` Hz."""
    base = np.arange(start, stop, 1.0 / rate)
    jitter = rng.uniform(0.0, 0.4 / rate, base.size)
    return np.round((base + jitter) * NS).astype(np.int64)


def _feed(resampler, messages):
    """Push (kind, stamp, fields) in stamp order; return the list of new rows."""
    rows = []
    for kind, stamp, fields in sorted(messages, key=lambda m: m[1]):
        resampler.push(kind, stamp, fields)
        while resampler.step():
            stamp_k, row = resampler.ring.last()
            rows.append((stamp_k, row.copy(), resampler.segment))
    return rows


def _two_topics(rng, heave, rudder, start=0.0, stop=20.0):
    odo = _stamps(rng, start, stop, 20.0)
    rud = _stamps(rng, start + 0.013, stop, 10.0)
    messages = [('odometry', s, _odometry(s / NS, heave=heave(s / NS))) for s in odo]
    messages += [('rudder', s, np.array([rudder(s / NS)])) for s in rud]
    return messages, odo, rud


@pytest.mark.parametrize('sampling', ['mean', 'interpolate'])
def test_linear_signals_are_reproduced_exactly(sampling):
    """Linear signals are reproduced exactly (a step mean of a line is its centre value)."""
    rng = np.random.default_rng(0)
    messages, _, _ = _two_topics(rng, lambda t: 0.5 - 0.2 * t, lambda t: 0.01 * t)
    grid = GridResampler(['heave', 'rudder'], dt=0.05, capacity=64, max_gap_s=0.5,
                         sampling=sampling)
    rows = _feed(grid, messages)
    assert len(rows) > 300
    stamps = np.array([r[0] for r in rows])
    values = np.array([r[1] for r in rows])
    np.testing.assert_array_equal(np.diff(stamps), 50_000_000)
    t = stamps / NS
    np.testing.assert_allclose(values[:, 0], 0.5 - 0.2 * t, atol=1e-12)
    np.testing.assert_allclose(values[:, 1], 0.01 * t, atol=1e-12)


def test_rows_match_independent_interpolation():
    """Rows match independent interpolation."""
    rng = np.random.default_rng(1)
    messages, odo, rud = _two_topics(rng, np.sin, lambda t: 0.3 * np.cos(0.7 * t))
    topics = {'odometry': (odo, np.array([m[2] for m in messages if m[0] == 'odometry'])),
              'rudder': (rud, np.array([m[2] for m in messages if m[0] == 'rudder']))}
    series = resample_topics(topics, ['heave', 'rudder'], dt=0.1, max_gap_s=0.5,
                             sampling='interpolate')
    t0 = max(odo[0], rud[0])
    k = np.arange(series.values.shape[0])
    expected_stamps = t0 + np.round(k * 0.1 * NS).astype(np.int64)
    np.testing.assert_array_equal(series.stamps_ns, expected_stamps)
    assert series.stamps_ns[-1] <= min(odo[-1], rud[-1])
    assert series.stamps_ns[-1] + 0.1 * NS > min(odo[-1], rud[-1])
    rel = (expected_stamps - t0).astype(float)
    heave = np.interp(rel, (odo - t0).astype(float), np.sin(odo / NS))
    rudder = np.interp(rel, (rud - t0).astype(float), 0.3 * np.cos(0.7 * rud / NS))
    np.testing.assert_allclose(series.values, np.column_stack([heave, rudder]), atol=1e-12)


def _step_means(stamps, values, centres, dt_ns):
    """
    Mean over ``[c - dt/2, c + dt/2]`` of the line joining (stamps, values), per centre.

    Independent of the resampler: the exact integral of the piecewise-linear interpolant,
    a cumulative trapezoid at the samples plus the partial segment, evaluated at each edge.
    """
    s = (stamps - stamps[0]).astype(float)
    h = np.diff(s)
    cumulative = np.concatenate([[0.0], np.cumsum(h * (values[1:] + values[:-1]) / 2.0)])

    def integral(t):
        i = np.clip(np.searchsorted(s, t, side='right') - 1, 0, len(s) - 2)
        tau = t - s[i]
        return cumulative[i] + values[i] * tau + (values[i + 1] - values[i]) * tau ** 2 / (
            2.0 * h[i])

    c = (centres - stamps[0]).astype(float)
    lo = c + np.round(-0.5 * dt_ns)
    hi = c + np.round(0.5 * dt_ns)
    return (integral(hi) - integral(lo)) / (hi - lo)


def test_step_means_match_an_independent_integral():
    """Mean rows equal the exact step integral of the interpolant, centred on the row."""
    rng = np.random.default_rng(1)
    messages, odo, rud = _two_topics(rng, np.sin, lambda t: 0.3 * np.cos(0.7 * t))
    topics = {'odometry': (odo, np.array([m[2] for m in messages if m[0] == 'odometry'])),
              'rudder': (rud, np.array([m[2] for m in messages if m[0] == 'rudder']))}
    dt_ns = 0.1 * NS
    series = resample_topics(topics, ['heave', 'rudder'], dt=0.1, max_gap_s=0.5)
    t0 = max(odo[0], rud[0]) + int(np.ceil(dt_ns / 2))
    k = np.arange(series.values.shape[0])
    np.testing.assert_array_equal(series.stamps_ns, t0 + np.round(k * dt_ns).astype(np.int64))
    # the last row's step ends within the data of both topics, the next one's would not
    last_end = series.stamps_ns[-1] + dt_ns / 2
    assert last_end <= min(odo[-1], rud[-1]) < last_end + dt_ns
    heave = _step_means(odo, np.sin(odo / NS), series.stamps_ns, dt_ns)
    rudder = _step_means(rud, 0.3 * np.cos(0.7 * rud / NS), series.stamps_ns, dt_ns)
    np.testing.assert_allclose(series.values, np.column_stack([heave, rudder]), atol=1e-12)


def test_step_mean_cuts_white_noise():
    """White noise at 20 Hz on a 0.5 s grid: the mean keeps ~sqrt(1 / 10) of its deviation."""
    rng = np.random.default_rng(3)
    odo = np.round(np.arange(0.0, 1000.0, 0.05) * NS).astype(np.int64)
    noise = rng.standard_normal(odo.size)
    fields = np.array([_odometry(s / NS, heave=v) for s, v in zip(odo, noise)])
    rows = {}
    for sampling in ('mean', 'interpolate'):
        rows[sampling] = resample_topics({'odometry': (odo, fields)}, ['heave'], dt=0.5,
                                         max_gap_s=0.5, sampling=sampling).values[:, 0]
    # a step spans 10 message intervals; the trapezoid weights of its mean give a variance
    # of (10 - 1/2) / 10^2 of the noise's
    assert rows['mean'].std() == pytest.approx(np.sqrt(9.5) / 10, rel=0.05)
    assert rows['interpolate'].std() == pytest.approx(1.0, rel=0.05)


@pytest.mark.parametrize('sampling, first_last, first_rows, last', [
    # a point row at t needs data at t; rudder has data up to 0.5 s only
    ('interpolate', NS // 2, 6, 29 * NS // 10),
    # a mean row at t needs data up to t + dt/2: rows at 0.05, ..., 0.45 s, then to 2.85 s
    ('mean', 45 * NS // 100, 5, 285 * NS // 100)])
def test_grid_waits_for_the_slowest_topic(sampling, first_last, first_rows, last):
    """Grid waits for the slowest topic (to the end of the row's step for a mean)."""
    grid = GridResampler(['heave', 'rudder'], dt=0.1, capacity=8,
                         max_gap_s=1.0, sampling=sampling)
    for i in range(101):
        grid.push('odometry', i * NS // 20, _odometry(i / 20))
    for i in range(6):
        grid.push('rudder', i * NS // 10, np.array([0.0]))
    while grid.step():
        pass
    assert grid.ring.last()[0] == first_last
    assert grid.rows == first_rows
    for i in range(6, 30):
        grid.push('rudder', i * NS // 10, np.array([0.0]))
    while grid.step():
        pass
    assert grid.ring.last()[0] == last


def test_yaw_is_unwrapped_over_many_turns():
    """Yaw is unwrapped over many turns."""
    rng = np.random.default_rng(2)
    odo = _stamps(rng, 0.0, 120.0, 20.0)
    rate = -0.4   # rad/s, a starboard turn: 7.6 circles in 120 s
    messages = [('odometry', s, _odometry(s / NS, yaw=rate * s / NS)) for s in odo]
    grid = GridResampler(['yaw', 'surge'], dt=0.25, capacity=16,
                         max_gap_s=0.5, sampling='interpolate')
    rows = _feed(grid, messages)
    t = np.array([r[0] for r in rows]) / NS
    yaw = np.array([r[1][0] for r in rows])
    np.testing.assert_allclose(yaw, rate * t, atol=1e-9)
    assert yaw[-1] < -40.0


def test_bad_samples_are_rejected_counted_and_never_reach_the_grid():
    """Bad samples are rejected counted and never reach the grid."""
    grid = GridResampler(['heave', 'roll'], dt=0.1, capacity=32,
                         max_gap_s=0.5, sampling='interpolate')
    good = [i * NS // 20 for i in range(200)]
    rejected = {}
    for i, s in enumerate(good):
        fields = _odometry(s / NS, heave=0.1, roll=0.05)
        if i % 17 == 5:
            fields[ODO.index('z')] = np.nan
        elif i % 17 == 9:
            fields[ODO.index('qw')] = np.inf
        elif i % 17 == 12:
            fields[ODO.index('z')] = 1e9
        reason = grid.push('odometry', s, fields)
        if reason:
            rejected[reason] = rejected.get(reason, 0) + 1
        if i % 23 == 7 and reason is None:
            assert grid.push('odometry', s, fields) == 'duplicate'
            assert grid.push('odometry', s - NS // 100, fields) == 'out_of_order'
        while grid.step():
            assert np.all(np.isfinite(grid.ring.last()[1]))
    assert grid.rejected['nonfinite'] == rejected['nonfinite'] == 24
    assert grid.rejected['absurd'] == rejected['absurd'] == 12
    assert grid.rejected['duplicate'] > 0 and grid.rejected['out_of_order'] > 0
    assert sum(grid.resets.values()) == 0
    stamps, values = grid.ring.window()
    np.testing.assert_allclose(values, [[0.1, 0.05]] * len(values), atol=1e-12)
    assert grid.push('odometry', good[-1] + NS, np.zeros(3)) == 'malformed'


def test_gap_resets_and_no_row_spans_it():
    """Gap resets and no row spans it."""
    rng = np.random.default_rng(3)
    before, _, _ = _two_topics(rng, np.sin, np.cos, 0.0, 10.0)
    after, _, _ = _two_topics(rng, np.sin, np.cos, 13.0, 25.0)
    # the rudder goes silent from 10 s to 13 s; odometry goes on
    odo_gap = [('odometry', s, _odometry(s / NS)) for s in _stamps(rng, 10.0, 13.0, 20.0)]
    grid = GridResampler(['heave', 'rudder'], dt=0.1, capacity=32,
                         max_gap_s=0.5, sampling='interpolate')
    rows = _feed(grid, before + odo_gap + [m for m in after if m[0] == 'rudder'] +
                 [m for m in after if m[0] == 'odometry'])
    assert grid.resets['gap'] == 1
    stamps = np.array([r[0] for r in rows]) / NS
    segments = np.array([r[2] for r in rows])
    assert not np.any((stamps > 10.0) & (stamps < 13.0))
    assert set(segments) == {0, 1}
    for seg in (0, 1):
        np.testing.assert_allclose(np.diff(stamps[segments == seg]), 0.1, atol=1e-9)
    assert stamps[-1] > 24.0   # resumed on its own


def test_time_jump_back_resets_like_a_looped_bag():
    """Time jump back resets like a looped bag."""
    rng = np.random.default_rng(4)
    first, _, _ = _two_topics(rng, np.sin, np.cos, 100.0, 110.0)
    second, _, _ = _two_topics(rng, np.sin, np.cos, 100.0, 110.0)
    grid = GridResampler(['heave', 'rudder'], dt=0.1, capacity=32,
                         max_gap_s=0.5, sampling='interpolate')
    rows = _feed(grid, first)
    rows += _feed(grid, second)
    assert grid.resets['time_jump'] == 1
    assert grid.ring.full
    assert rows[-1][0] > 109 * NS


def test_overflow_of_a_fast_topic_resets():
    """Overflow of a fast topic resets."""
    grid = GridResampler(['heave', 'rudder'], dt=0.1, capacity=8, max_gap_s=1.0,
                         sampling='interpolate',
                         queue_length=16)
    for i in range(21):
        if i % 2 == 0:
            grid.push('rudder', i * NS // 20, np.array([0.0]))
        grid.push('odometry', i * NS // 20, _odometry(i / 20))
        while grid.step():
            pass
    assert grid.ring.last()[0] == NS
    for i in range(21, 60):     # 2 s of odometry while the rudder is silent
        grid.push('odometry', i * NS // 20, _odometry(i / 20))
    grid.push('rudder', 3 * NS // 2, np.array([0.0]))
    assert not grid.step()      # the odometry samples around 1.1 s were dropped
    assert grid.resets['overflow'] == 1
    assert grid.ring.count == 0


def test_ring_window_is_contiguous_and_allocation_free():
    """Ring window is contiguous and allocation free."""
    ring = GridRing(5, 2)
    storage = ring._values.ctypes.data
    kept = []
    for i in range(1000):
        row = np.array([i, -i], dtype=float)
        ring.push(i, row)
        kept.append(row)
        stamps, window = ring.window()
        np.testing.assert_array_equal(window, kept[-5:])
        np.testing.assert_array_equal(stamps, np.arange(max(0, i - 4), i + 1))
        assert window.flags['C_CONTIGUOUS']
    assert ring._values.ctypes.data == storage
    resized = ring.resized(3)
    np.testing.assert_array_equal(resized.window()[1], kept[-3:])


def test_set_dt_reinterpolates_the_buffer():
    """Set dt reinterpolates the buffer."""
    grid = GridResampler(['heave'], dt=0.1, capacity=50,
                         max_gap_s=1.0, sampling='interpolate')
    for i in range(200):
        grid.push('odometry', i * NS // 20, _odometry(i / 20, heave=2.0 + 0.3 * i / 20))
        while grid.step():
            pass
    last = grid.ring.last()[0]
    grid.set_dt(0.13)
    stamps, values = grid.ring.window()
    assert stamps[-1] == last
    np.testing.assert_allclose(np.diff(stamps) / NS, 0.13, atol=1e-9)
    np.testing.assert_allclose(values[:, 0], 2.0 + 0.3 * stamps / NS, atol=1e-12)
    assert len(stamps) == int((4.9 / 0.13) + 1e-9) + 1
    assert grid.next_stamp() == last + 130_000_000


def test_encounter_period_estimate_of_a_noisy_sine():
    """Encounter period estimate of a noisy sine."""
    rng = np.random.default_rng(5)
    t = np.arange(0.0, 80.0, 0.01)
    x = 0.3 * np.sin(2 * np.pi * t / 1.3) + 0.05 + 0.03 * rng.standard_normal(t.size)
    est = EncounterPeriodEstimator(smoothing=16)
    for ti, xi in zip(t, x):
        est.update(ti, xi)
    assert est.period == pytest.approx(1.3, rel=0.01)
    # the period changes to 1.0 s: the median follows after `smoothing` crossings
    t2 = np.arange(80.0, 120.0, 0.01)
    for ti in t2:
        est.update(ti, 0.3 * np.sin(2 * np.pi * (ti - 80.0) / 1.0) + 0.05)
    assert est.period == pytest.approx(1.0, rel=0.01)


def test_whole_record_encounter_period():
    """Whole record encounter period."""
    stamps = np.arange(0, 60 * NS, NS // 40, dtype=np.int64)
    t = stamps / NS
    noise = np.random.default_rng(7).standard_normal(t.size)
    values = 2.0 + np.sin(2 * np.pi * t / 3.7) + 0.05 * noise
    assert estimate_encounter_period(stamps, values) == pytest.approx(3.7, rel=0.01)
    with pytest.raises(ValueError, match='up-crossings'):
        estimate_encounter_period(stamps[:40], values[:40])


def test_grid_feeds_the_estimator_from_raw_messages():
    """Grid feeds the estimator from raw messages."""
    grid = GridResampler(['heave'], dt=None, capacity=8, max_gap_s=1.0, te_variable='pitch',
                         sampling='interpolate')
    for i in range(2000):
        t = i / 50.0
        pitch = 0.05 * np.sin(2 * np.pi * t / 2.5)
        q = [0.0, np.sin(pitch / 2), 0.0, np.cos(pitch / 2)]
        fields = _odometry(t)
        fields[[ODO.index(f) for f in ('qx', 'qy', 'qz', 'qw')]] = q
        grid.push('odometry', i * NS // 50, fields)
        assert not grid.step()        # no grid step until dt is set
    assert grid.estimator.period == pytest.approx(2.5, rel=0.005)


class _Recorder:
    """An estimator that records what it is fed."""

    def __init__(self):
        self.fed = []

    def update(self, t_s, x):
        self.fed.append((t_s, x))

    def restart(self):
        self.fed.append('restart')


@pytest.mark.parametrize('state', [['heave'], ['heave', 'pitch', 'roll']])
def test_grid_feeds_the_estimator_the_pitch_of_every_usable_message(state):
    """T_e's variable is fed from usable messages, whether or not it is in the state."""
    from ship_dmd_forecast.messages import euler_from_quaternion
    recorder = _Recorder()
    grid = GridResampler(state, dt=0.1, capacity=64, max_gap_s=1.0, te_variable='pitch',
                         estimator=recorder)
    quaternion = [ODO.index(f) for f in ('qx', 'qy', 'qz', 'qw')]
    expected = []
    for i in range(300):
        t = i / 50.0
        pitch = 0.05 * np.sin(2 * np.pi * t / 2.5)
        fields = _odometry(t, heave=np.sin(t))
        fields[quaternion] = [0.0, np.sin(pitch / 2), 0.0, np.cos(pitch / 2)]
        if i % 37 == 5:
            fields[quaternion[0]] = 0.5                     # not a unit quaternion
        if i % 41 == 7:
            fields[ODO.index('z')] = np.nan
        stamp = i * NS // 50 - (3 * NS // 100 if i % 53 == 9 else 0)   # some out of order
        accepted = grid.push('odometry', stamp, fields) is None
        usable = abs(np.linalg.norm(fields[quaternion]) - 1.0) < 1e-3
        if accepted and usable:
            q = fields[quaternion] / np.linalg.norm(fields[quaternion])
            expected.append((stamp / NS, float(euler_from_quaternion(*q)[1])))
    fed = [entry for entry in recorder.fed if entry != 'restart']
    assert len(fed) == len(expected) > 250
    np.testing.assert_allclose(np.array(fed), np.array(expected), rtol=0, atol=1e-15)
    assert grid.rejected['out_of_order'] > 0


def test_skill_is_nrmse_per_horizon_of_earlier_forecasts():
    """Skill is nrmse per horizon of earlier forecasts."""
    from ship_dmd_forecast.metrics import nrmse
    rng = np.random.default_rng(6)
    skill = ForecastSkill(steps=8, n=2, samples_per_wave=4, max_pending=3, window=5)
    truth = rng.standard_normal((40, 2))
    forecast = truth[10:18] + 0.1 * rng.standard_normal((8, 2))
    skill.add(10, forecast, segment=0)
    for k in range(40):
        skill.observe(k, truth[k], segment=0)
    assert skill.completed == 1
    expected = [np.mean(nrmse(forecast[:4], truth[10:14])),
                np.mean(nrmse(forecast, truth[10:18]))]
    np.testing.assert_allclose(skill.skill, expected, rtol=1e-12)
    # a new segment drops pending forecasts
    skill.add(30, forecast, segment=0)
    skill.observe(31, truth[31], segment=1)
    assert skill.dropped == 1


def test_resample_bag_on_the_committed_bag():
    """Resample bag on the committed bag."""
    from ship_dmd_forecast.bagio.reader import read_bag
    names = ['surge', 'sway', 'heave', 'roll', 'pitch', 'yaw', 'rudder']
    series = resample_bag(BAGS / '5415m_short', names, samples_per_wave=32,
                          sampling='interpolate')
    bag = read_bag(BAGS / '5415m_short')
    assert series.names == tuple(names)
    assert series.encounter_period == bag.metadata['run']['mean_encounter_period_s']
    assert series.dt == pytest.approx(series.encounter_period / 32)
    assert np.all(np.isfinite(series.values))
    assert sum(series.resets.values()) == 0
    odo = bag['odometry']
    duration = (odo.stamps_ns[-1] - odo.stamps_ns[0]) / NS
    assert series.values.shape[0] == pytest.approx(duration / series.dt, abs=3)
    # heave is z interpolated linearly in stamp time
    heave = np.interp(series.stamps_ns.astype(float), odo.stamps_ns.astype(float),
                      odo.column('z'))
    np.testing.assert_allclose(series.values[:, 2], heave, atol=1e-9)
    # the default grid: heave is the step mean of z
    means = resample_bag(BAGS / '5415m_short', names, samples_per_wave=32)
    heave = _step_means(odo.stamps_ns, odo.column('z'), means.stamps_ns, means.dt * NS)
    np.testing.assert_allclose(means.values[:, 2], heave, atol=1e-9)
