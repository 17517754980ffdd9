# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""The ROS-free online forecaster: reconfiguration, re-gridding, faults and health (no rclpy)."""
import math
import multiprocessing
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from ship_dmd_forecast.admd import ADMD
from ship_dmd_forecast.engine import ERROR, ForecastEngine, OK, PARENT_CHECK_S, WARN

NS = 1_000_000_000
VARIABLES = ['heave', 'pitch', 'rudder']


def odometry(t, period):
    """Odometry fields at ``t`` [s]: heave and pitch oscillating with ``period`` [s]."""
    phase = 2.0 * math.pi * t / period
    pitch = 0.05 * math.sin(phase + 0.3)
    return [0.0, 0.0, math.sin(phase) + 0.2 * math.sin(2.0 * phase),
            0.0, math.sin(pitch / 2.0), 0.0, math.cos(pitch / 2.0),
            1.0, 0.0, 0.0, 0.0, 0.0, 0.0]


def messages(start_s, end_s, period, odometry_hz=20.0, rudder_hz=10.0):
    """Yield (kind, stamp [ns], fields) in stamp order for ``[start_s, end_s)``."""
    out = []
    for k in range(int(round((end_s - start_s) * odometry_hz))):
        t = start_s + k / odometry_hz
        out.append(('odometry', int(round(t * NS)), odometry(t, period)))
    for k in range(int(round((end_s - start_s) * rudder_hz))):
        t = start_s + k / rudder_hz
        out.append(('rudder', int(round(t * NS)), [0.1 * math.cos(2.0 * math.pi * t / period)]))
    out.sort(key=lambda m: (m[1], m[0]))
    return out


def feed(engine, items, results=None):
    """Push messages; collect the forecasts into ``results``."""
    for kind, stamp, fields in items:
        engine.push(kind, stamp, fields,
                    on_forecast=None if results is None else results.append)


def feed_queued(engine, items, results):
    """Push as the node does: queue while below the refit bound, at most 64 messages."""
    queue, bound = [], None
    for item in items:
        queue.append(item)
        if len(queue) >= 64 or bound is None or item[1] >= bound:
            feed(engine, queue, results)
            queue, bound = [], engine.refit_bound_ns()
    feed(engine, queue, results)


def make(**config):
    """Return a paper-mode engine for the synthetic record (T_e 2 s unless estimated)."""
    base = {'method': 'paper', 'variables': VARIABLES, 'niw': 2, 'nde': 0, 'nts': 2, 'now': 1,
            'encounter_period': 2.0, 'max_gap_s': 0.5}
    base.update(config)
    return ForecastEngine(base)


def values(report):
    """Return a health report's key-value pairs as a dict."""
    return dict(report.values)


def test_the_engine_imports_no_ros():
    """Config and engine import, and an engine runs, where rclpy cannot be imported."""
    code = ("import sys; sys.modules['rclpy'] = None; "
            'import ship_dmd_forecast.config, ship_dmd_forecast.engine; '
            "ship_dmd_forecast.engine.ForecastEngine({'niw': 1}).warm_up()")
    done = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0, done.stderr


def test_forecasts_equal_admd_on_the_held_window():
    """Each forecast is ADMD's on the ring window the engine held at that refit."""
    engine = make()
    windows = []
    model = engine.model
    fit = model.fit

    def keep(snapshots, dt):
        """Record the window, then fit."""
        windows.append((np.array(snapshots), dt))
        return fit(snapshots, dt)

    model.fit = keep
    results = []
    feed(engine, messages(0.0, 20.0, 2.0), results)
    assert len(results) >= 5
    for result, (window, dt) in zip(results, windows):
        assert window.shape == (2 * 32 + 2, 3) and dt == 2.0 / 32
        expected = ADMD(nde=0, nts=2).fit(window, dt).forecast(32)
        np.testing.assert_allclose(result.values, expected, rtol=0, atol=1e-12)
    stamps = [r.stamp_ns for r in results]
    np.testing.assert_allclose(np.diff(stamps), 32 * 2.0 / 32 * NS, atol=1)   # every wave


def test_reconfigure_rebuilds_only_what_a_change_needs():
    """Model changes keep the buffer; grid changes empty it; invalid ones change nothing."""
    engine = make()
    feed(engine, messages(0.0, 10.0, 2.0))
    rows = engine.grid.ring.count
    assert rows == engine.window_length
    assert engine.reconfigure({'now': 2, 'nts': 4}) == {'model'}
    assert engine.steps == 64 and engine.window_length == 2 * 32 + 4
    assert engine.grid.ring.count == rows     # kept (capacity grew; refills from new rows)
    assert engine.reconfigure({'odometry_topic': '/other/odometry'}) == {'inputs'}
    assert engine.reconfigure({'now': 2}) == set()          # unchanged value: nothing
    with pytest.raises(ValueError, match='nde must be an integer in 0..4'):
        engine.reconfigure({'nde': 9, 'now': 3})
    assert engine.config['nde'] == 0 and engine.config['now'] == 2
    engine.grid.rejected['duplicate'] = 7
    assert engine.reconfigure({'variables': ['heave', 'roll']}) == {'grid', 'model'}
    assert engine.grid.ring.count == 0 and engine.names == ('heave', 'roll')
    assert engine.grid.rejected['duplicate'] == 7      # counters survive a restart
    assert engine.kinds == ('odometry',)
    with pytest.raises(ValueError, match='unknown parameter'):
        ForecastEngine({'nwi': 8})


def test_regrids_when_the_encounter_period_estimate_moves():
    """An estimated T_e that moves beyond te_tolerance re-grids and forecasting continues."""
    engine = make(encounter_period=0.0, te_smoothing=4)
    results = []
    feed(engine, messages(0.0, 40.0, 2.0), results)
    assert engine.encounter_period == pytest.approx(2.0, rel=0.02)
    published = engine.published
    assert published > 0
    segment = engine.grid.segment
    feed(engine, messages(40.0, 90.0, 2.5), results)
    assert engine.encounter_period == pytest.approx(2.5, rel=0.02)
    assert engine.grid.dt == pytest.approx(engine.encounter_period / 32)
    assert engine.grid.segment > segment                 # re-gridded ...
    assert sum(engine.grid.resets.values()) == 0         # ... without a reset
    assert engine.published > published + 10
    assert results[-1].dt == engine.grid.dt
    report = engine.status()
    assert float(values(report)['encounter_period_s']) == pytest.approx(2.5, rel=0.02)


def test_faults_are_counted_and_reported():
    """Rejections, resets, fit failures and silence show in the health report."""
    engine = make()
    report = engine.status(now=0.0)
    assert report.level == WARN and 'warming up: buffer 0 % full' in report.message
    items = messages(0.0, 12.0, 2.0)
    feed(engine, items)
    report = engine.status()
    assert report.level == OK, report.message
    assert report.message == 'forecasting' and report.buffer_fill == 1.0
    assert values(report)['skill_nrmse_now_1'] != 'n/a'
    kind, stamp, fields = items[-1]
    assert engine.push('odometry', stamp + 1000, [math.nan] * 13) == 'nonfinite'
    assert engine.push(kind, stamp, fields) == 'duplicate'
    engine.reject_malformed('rudder')
    report = engine.status()
    v = values(report)
    assert report.level == WARN
    assert (v['rejected_nonfinite'], v['rejected_duplicate'], v['rejected_malformed']) == \
        ('1', '1', '1')
    assert 'rejected samples: malformed 1, nonfinite 1, duplicate 1' in report.message
    assert engine.status().level == OK          # counts are reported once
    feed(engine, messages(15.0, 30.0, 2.0))     # 3 s of silence: a gap reset, then resumes
    report = engine.status()
    assert values(report)['reset_gap'] == '1' and 'grid reset: gap 1' in report.message
    assert engine.published > 0

    def failing(snapshots, dt):
        """Stand in for a fit that fails."""
        raise ValueError('singular window')

    engine.model.fit = failing
    feed(engine, messages(30.0, 33.0, 2.0))
    report = engine.status()
    assert report.level == ERROR and 'fit failed: singular window' in report.message
    assert int(values(report)['fit_failures']) > 0
    report = engine.status({'odometry': '/ship/odometry'}, now=engine._last_status + 60.0)
    assert 'stale input: /ship/odometry silent for' in report.message
    assert 'input_rate_hz /ship/odometry' in values(report)


def test_latency_summary():
    """Median and 99th percentile of the recorded latencies."""
    engine = make()
    assert all(math.isnan(x) for x in engine.latency_summary())
    for k in range(100):
        engine.record_latency(0.002 + k * 1e-5, 0.001)
    total_median, total_p99, fit_median, _ = engine.latency_summary()
    assert total_median == pytest.approx(np.median(0.002 + np.arange(100) * 1e-5))
    assert total_p99 == pytest.approx(np.percentile(0.002 + np.arange(100) * 1e-5, 99))
    assert fit_median == 0.001


def test_auto_method_forecasts_with_a_band_and_reports_coverage():
    """``method: auto`` publishes its forecast with an interval and scores both live."""
    engine = make(method='auto', history_waves=16, now=1, interval_level=0.9)
    assert engine.window_length == 16 * 32 + engine.model.history
    results = []
    feed(engine, messages(0.0, 50.0, 2.0), results)
    assert len(results) >= 5
    for result in results:
        assert result.lower is not None
        assert np.all(result.lower <= result.values) and np.all(result.values <= result.upper)
    report = values(engine.status())
    assert report['method'] == 'auto' and report['choice']
    coverage = float(report['coverage_now_1'])
    assert 0.0 <= coverage <= 1.0
    # the synthetic record is a noise-free sum of two harmonics: the forecast must beat the
    # window mean it is compared with
    assert float(report['skill_nrmse_now_1']) < float(report['baseline_nrmse_now_1'])


def test_auto_bands_from_the_first_forecast_and_the_history_they_rest_on():
    """The first ``auto`` forecast (minimum history) has a finite band; diagnostics say why."""
    engine = make(method='auto', history_waves=16, now=4, interval_level=0.9)
    results = []
    items = messages(0.0, 60.0, 2.0)
    for k, item in enumerate(items):
        feed(engine, [item], results)
        if results:
            break
    first = results[0]
    assert first.lower is not None and first.upper is not None
    assert np.all(np.isfinite(first.lower)) and np.all(np.isfinite(first.upper))
    assert np.all(first.lower <= first.values) and np.all(first.values <= first.upper)
    report = values(engine.status())
    rows = round((first.stamp_ns - first.first_stamp_ns) / (first.dt * NS)) + 1
    assert float(report['history_waves']) == pytest.approx(rows / 32, abs=0.05)
    assert rows >= engine.minimum_rows and float(report['history_waves']) < 16
    # the first forecast comes with the paper's (its window: niw = 2 waves and nts = 2
    # samples), from the start-up forecaster, before auto's own minimum and first selection
    assert rows == 2 * 32 + 2 < engine.model.minimum_samples
    assert engine.model_in_use is not engine.model and 'start-up' in report['choice']
    assert engine.fit_failures == 0
    # where the model says its band is climatological, the report names those variables
    where = engine.model_in_use.climatological(engine.steps)
    assert where.all()
    named = report['band_climatological']
    for name, column in zip(engine.names, where.T):
        assert (name in named) == bool(column.any()), (name, named)
    feed(engine, items[k + 1:], results)
    assert len(results) >= 3
    for result in results:
        assert np.all(np.isfinite(result.lower)) and np.all(np.isfinite(result.upper))
    # the selected model takes over once its backtests fit
    assert engine.fit_failures == 0 and engine.model_in_use is engine.model
    assert 'start-up' not in values(engine.status())['choice']


def test_auto_starts_again_from_the_papers_window_after_a_gap_reset():
    """After a reset the first forecast again comes at the paper's window, from start-up."""
    engine = make(method='auto', history_waves=16, now=1, interval_level=0.9)
    results = []
    feed(engine, messages(0.0, 40.0, 2.0), results)
    assert engine.model_in_use is engine.model           # selected before the gap
    before = len(results)
    feed(engine, messages(43.0, 70.0, 2.0), results)     # 3 s of silence: a gap reset
    assert engine.resets == 1
    first = results[before]
    rows = round((first.stamp_ns - first.first_stamp_ns) / (first.dt * NS)) + 1
    assert rows == 2 * 32 + 2 and first.lower is not None   # niw 2 waves, nts 2 samples
    starts = [r for r in results[before:] if not r.reissued]
    assert len(starts) >= 2 and engine.fit_failures == 0
    assert engine.model_in_use is engine.model           # and selected again


def test_auto_band_climatological_report_follows_every_refit_and_reissue():
    """The ``band_climatological`` text is that of the model in use at every report."""
    from ship_dmd_forecast.health import climatological_leads
    engine = make(method='auto', history_waves=16, now=4, interval_level=0.9, reissue_rows=8)
    results, texts = [], set()
    items = messages(0.0, 70.0, 2.0)
    for start in range(0, len(items), 7):
        feed(engine, items[start:start + 7], results)
        for _ in range(2):              # a second report between two model changes
            named = values(engine.status())['band_climatological']
            assert named == climatological_leads(engine.model_in_use, engine.steps, engine.names,
                                                 engine.grid.dt)
            texts.add(named)
    assert engine.reissued > 0 and engine.published >= 3 and 'not fitted' in texts


def test_auto_modal_table_failure_is_counted_and_reported(monkeypatch):
    """A selection job whose modal table fails still adopts its selection and says why."""
    from ship_dmd_forecast.auto import AutoForecaster

    def failing(self, wave=1):
        """Stand in for a modal table that cannot be computed."""
        raise np.linalg.LinAlgError('eigenvalues did not converge')

    monkeypatch.setattr(AutoForecaster, 'modes', failing)
    engine = make(method='auto', history_waves=16, now=1, interval_level=0.9)
    results, errors = [], []
    for kind, stamp, fields in messages(0.0, 50.0, 2.0):
        engine.push(kind, stamp, fields, on_forecast=results.append)
        if engine.last_error:
            errors.append(engine.last_error)
    assert len(results) >= 5                   # forecasting goes on
    assert engine.modes() is None
    assert errors and all(e == 'modal table failed: eigenvalues did not converge'
                          for e in errors)
    assert int(values(engine.status())['modes_failures']) >= 1


@pytest.mark.parametrize('sampling', ['mean', 'interpolate'])
def test_messages_below_the_refit_bound_never_refit_and_queueing_changes_nothing(sampling):
    """No push of a message stamped below ``refit_bound_ns`` refits; queuing them is exact."""
    items = messages(0.0, 20.0, 2.0) + messages(23.0, 40.0, 2.0)   # a gap reset between
    items.insert(400, items[399])                                   # a duplicate
    one_by_one, checked, below = make(grid_sampling=sampling), 0, 0
    results = []
    for kind, stamp, fields in items:
        bound = one_by_one.refit_bound_ns()
        published = one_by_one.published
        one_by_one.push(kind, stamp, fields, on_forecast=results.append)
        if bound is not None:
            below += stamp < bound
            if one_by_one.published > published:
                assert stamp >= bound
                checked += 1
    assert checked >= 10 and below > 0.8 * len(items)
    queued, results_queued = make(grid_sampling=sampling), []
    feed_queued(queued, items, results_queued)
    assert [r.stamp_ns for r in results_queued] == [r.stamp_ns for r in results]
    for a, b in zip(results_queued, results):
        assert np.array_equal(a.values, b.values)
    assert queued.grid.rejected == one_by_one.grid.rejected
    assert queued.resets == one_by_one.resets == 1


def test_auto_reissues_between_refits_from_the_newest_row():
    """``reissue_rows``: forecasts from the newest rows between refits; refits unchanged."""
    items = messages(0.0, 60.0, 2.0)
    plain = make(method='auto', history_waves=16, now=1, reissue_rows=0)
    every = make(method='auto', history_waves=16, now=1, reissue_rows=4)
    at_refits, issued = [], []
    feed(plain, items, at_refits)
    feed(every, items, issued)
    refits = [r for r in issued if not r.reissued]
    reissued = [r for r in issued if r.reissued]
    # the start-up forecasts (before the first selection) are refitted every wave only
    first = next(k for k, r in enumerate(issued) if r.reissued) - 1
    assert len(refits) == len(at_refits) >= 5 and first >= 1
    assert len(reissued) >= 7 * (len(refits) - first - 1)
    for a, b in zip(refits, at_refits):
        assert a.stamp_ns == b.stamp_ns
        assert np.array_equal(a.values, b.values) and np.array_equal(a.upper, b.upper)
    # from the selection on, every 4 grid rows (the refit period, 32 rows, is 8 of them)
    rows = np.diff([r.stamp_ns for r in issued]) / (issued[0].dt * NS)
    np.testing.assert_allclose(rows[:first], 32.0, atol=1e-6)
    np.testing.assert_allclose(rows[first:], 4.0, atol=1e-6)
    for r in reissued:
        assert np.all(np.isfinite(r.values)) and r.lower is not None
        assert np.all(r.lower <= r.values) and np.all(r.values <= r.upper)
    assert not any(np.array_equal(a.values, b.values) for a, b in zip(issued, issued[1:]))
    report, plain_report = values(every.status()), values(plain.status())
    assert report['forecasts_reissued'] == str(len(reissued))
    assert report['skill_nrmse_now_1'] == plain_report['skill_nrmse_now_1']   # refits only
    # the node's queue (messages below refit_bound_ns) changes nothing with reissues either
    results = []
    feed_queued(make(method='auto', history_waves=16, now=1, reissue_rows=4), items, results)
    assert [r.stamp_ns for r in results] == [r.stamp_ns for r in issued]


def test_a_reissue_waits_until_the_last_one_is_its_share_of_the_time(monkeypatch):
    """``reissue_cpu_share`` 1/4: a re-issue as long as a row period runs every third row."""
    import ship_dmd_forecast.engine as engine_module
    items = messages(0.0, 60.0, 2.0)
    full = make(method='auto', history_waves=16, now=1)        # offline: never paced
    every_row = []
    feed(full, items, every_row)
    tick = 2.0 ** -6                          # [s], exact in binary: no rounding at the bound
    clock = [0.0]
    monkeypatch.setattr(engine_module.time, 'monotonic', lambda: clock[0])
    paced = make(method='auto', history_waves=16, now=1, reissue_cpu_share=0.25)
    paced._paced = True                       # as the node's engine (background=True) is
    step, reissue = paced.grid.step, paced._reissue

    def timed(function):
        def advanced():
            made = function()
            if made:
                clock[0] += tick              # a grid row's wait, or a re-issue's work
            return made
        return advanced
    paced.grid.step, paced._reissue = timed(step), timed(reissue)
    issued = []
    feed(paced, items, issued)
    refits = [r.stamp_ns for r in issued if not r.reissued]
    assert refits == [r.stamp_ns for r in every_row if not r.reissued]
    # one tick of work at 1/4: the next may begin 4 ticks after it began; a skipped row
    # costs one tick, so the third row after a re-issue is the first free one
    stamps = [r.stamp_ns for r in issued if r.reissued]
    rows = [round((b - a) / (issued[0].dt * NS)) for a, b in zip(stamps, stamps[1:])
            if not any(a < f < b for f in refits)]
    assert len(rows) >= 20 and set(rows) == {3}, rows
    skipped = sum(1 for r in every_row if r.reissued) - len(stamps)
    assert paced.reissues_skipped == skipped > 0
    assert values(paced.status())['reissues_skipped'] == str(skipped)
    for r in issued:                          # each one the full engine's at that row
        twin = next(t for t in every_row if t.stamp_ns == r.stamp_ns)
        np.testing.assert_array_equal(r.values, twin.values)


def worker_processes():
    """Return the live selection worker processes this process started."""
    return {p.pid for p in multiprocessing.active_children()}


def auto_engine(worker):
    """Return a ``method: auto`` engine of the synthetic record; jobs in ``worker`` or inline."""
    return ForecastEngine({'variables': VARIABLES, 'encounter_period': 2.0, 'max_gap_s': 0.5,
                           'method': 'auto', 'history_waves': 12, 'now': 1,
                           'reselect_every': 2, 'blas_threads': 0,
                           # fed faster than real time: no re-issue gives way
                           'reissue_cpu_share': 1.0,
                           'selection_worker': worker or 'process'},
                          background=worker is not None)


def feed_settled(engine, items, results):
    """Push messages, letting each selection job finish before the next message."""
    for kind, stamp, fields in items:
        engine.push(kind, stamp, fields, on_forecast=results.append)
        assert engine.wait_for_selection(timeout_s=120)


def test_selection_in_a_worker_process_gives_the_inline_forecasts():
    """Jobs in a worker process, each done before the next refit, change no forecast."""
    items = messages(0.0, 60.0, 2.0)
    inline, worker = [], []
    feed_settled(auto_engine(None), items, inline)
    engine = auto_engine('process')
    try:
        feed_settled(engine, items, worker)
        report = values(engine.status())
    finally:
        engine.close()
    assert len(inline) >= 5 and len(worker) == len(inline)
    for a, b in zip(inline, worker):
        assert a.stamp_ns == b.stamp_ns
        # one BLAS library in both processes; a last-bit tolerance for its threading
        np.testing.assert_allclose(b.values, a.values, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(b.upper, a.upper, rtol=1e-9, atol=1e-12)
    assert report['selection_workers_started'] == '1' and report['fit_failures'] == '0'


def test_a_dead_selection_worker_is_counted_and_replaced():
    """SIGINT leaves the worker alone; after SIGKILL a new worker takes over the jobs."""
    before = worker_processes()
    engine = auto_engine('process')
    try:
        items = messages(0.0, 80.0, 2.0)
        results = []
        feed_settled(engine, items[:len(items) // 2], results)
        published = len(results)
        (pid,) = worker_processes() - before
        os.kill(pid, signal.SIGINT)
        feed_settled(engine, items[len(items) // 2:len(items) * 5 // 8], results)
        assert values(engine.status())['selection_workers_started'] == '1'
        os.kill(pid, signal.SIGKILL)
        errors = []
        for kind, stamp, fields in items[len(items) * 5 // 8:]:
            engine.push(kind, stamp, fields, on_forecast=results.append)
            engine.wait_for_selection(timeout_s=120)
            errors.append(engine.last_error)
        report = values(engine.status())
    finally:
        engine.close()
    assert published >= 3 and len(results) > published + 10    # forecasting went on
    assert report['selection_workers_started'] == '2'
    assert int(report['fit_failures']) == 1
    assert any(e and e.startswith('selection worker died') for e in errors)
    assert results[-1].upper is not None


def test_the_selection_worker_exits_with_its_parent():
    """A worker whose parent is killed with SIGKILL exits within a few parent checks."""
    code = ('import multiprocessing, sys, time\n'
            'from ship_dmd_forecast.engine import ForecastEngine\n'
            "e = ForecastEngine({'method': 'auto'}, background=True)\n"
            'while not multiprocessing.active_children(): time.sleep(0.05)\n'
            'print(multiprocessing.active_children()[0].pid, flush=True)\n'
            'time.sleep(120)\n')
    parent = subprocess.Popen([sys.executable, '-c', code], stdout=subprocess.PIPE, text=True)
    try:
        pid = int(parent.stdout.readline())
    finally:
        parent.kill()
        parent.wait()
    deadline = time.monotonic() + 10 * PARENT_CHECK_S + 5.0
    while time.monotonic() < deadline and process_alive(pid):
        time.sleep(0.1)
    assert not process_alive(pid)


def process_alive(pid):
    """Return True if ``pid`` runs (a zombie, exited but not reaped, does not)."""
    try:
        with open(f'/proc/{pid}/stat', encoding='ascii') as stat:
            return stat.read().rsplit(')', 1)[1].split()[0] != 'Z'
    except FileNotFoundError:
        return False
