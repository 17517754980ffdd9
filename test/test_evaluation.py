# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
The offline study on synthetic series: sampling, scoring, baselines, schedulers, output.

Every scored number is checked against an independent computation (the single-window core
API, a direct cross-correlation loop, hand-planted scores), never against printed values.
"""
import csv
import json
import pathlib
import shutil

import numpy as np
import pytest

from ship_dmd_forecast import evaluation as study
from ship_dmd_forecast.admd import ADMD, Persistence
from ship_dmd_forecast.evaluation import cli
from ship_dmd_forecast.metrics import all_metrics

ROOT = pathlib.Path(__file__).resolve().parents[1]


def synthetic_series(length=3000, n=4, seed=3, label='synthetic'):
    """Narrow-band irregular 'wave response' with a quadratic term, a slow drift and noise."""
    rng = np.random.default_rng(seed)
    te = 8.0
    dt = te / 32
    t = dt * np.arange(length)
    omega = 2 * np.pi / te * (1 + 0.12 * rng.standard_normal(24))
    amplitude = rng.rayleigh(1.0, 24) / 4
    phase = rng.uniform(0, 2 * np.pi, 24)
    eta = (amplitude[:, None] * np.cos(omega[:, None] * t + phase[:, None])).sum(axis=0)
    columns = []
    for i in range(n):
        lagged = np.interp(t - rng.uniform(0, te / 2), t, eta)
        columns.append((1 + 0.5 * i) * lagged + 0.3 * (i % 2) * lagged ** 2
                       + 0.2 * np.sin(0.01 * t + i) + 0.03 * rng.standard_normal(length))
    return study.Series(label=label, values=np.column_stack(columns),
                        names=[f'v{i}' for i in range(n)], dt=dt, encounter_period=te)


SMALL = study.StudyDesign(niw=(1, 4), now=(1, 2), nde=(0, 2), nts=(0, 2, 8), samples=24,
                          seed=5, hankel_shifts=8)


@pytest.fixture(scope='module')
def series():
    return synthetic_series()


@pytest.fixture(scope='module')
def result(series):
    return study.run_study([series], SMALL, workers=1, progress=False)


def test_draw_origins_are_distinct_in_range_and_seeded():
    a = study.draw_origins(1000, 300, 128, 200, seed=1)
    b = study.draw_origins(1000, 300, 128, 200, seed=1)
    c = study.draw_origins(1000, 300, 128, 200, seed=2)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    assert len(set(a.tolist())) == 200
    assert a.min() >= 300 and a.max() <= 1000 - 128


def test_draw_origins_rejects_short_series():
    with pytest.raises(ValueError, match='too short for the requested windows'):
        study.draw_origins(400, 300, 128, 1, seed=0)
    with pytest.raises(ValueError, match='too short for 1001 distinct windows'):
        study.draw_origins(1000, 300, 128, 1001, seed=0)


def test_design_validates_levels():
    with pytest.raises(ValueError, match='nde must be in 0..4'):
        study.StudyDesign(nde=(0, 5))
    with pytest.raises(ValueError, match='positive'):
        study.StudyDesign(niw=(0, 1))
    assert study.StudyDesign(niw=(8, 1, 8)).niw == (1, 8)


def _direct_max_xcorr(a, b):
    """Loop over every lag of the zero-padded centred segments."""
    a = a - a.mean()
    b = b - b.mean()
    best = -np.inf
    for lag in range(-(len(b) - 1), len(a)):
        total = sum(a[k + lag] * b[k] for k in range(len(b)) if 0 <= k + lag < len(a))
        best = max(best, total)
    return best / np.sqrt((a ** 2).sum() * (b ** 2).sum())


def test_max_cross_correlation_matches_direct_loop_and_limits():
    rng = np.random.default_rng(0)
    past = rng.standard_normal((3, 40, 2))
    future = rng.standard_normal((3, 17, 2))
    ours = study.max_cross_correlation(past, future)
    for i in range(3):
        for j in range(2):
            assert ours[i, j] == pytest.approx(_direct_max_xcorr(past[i, :, j],
                                                                 future[i, :, j]), abs=1e-12)
    same = rng.standard_normal((50, 1))
    assert study.max_cross_correlation(same, same)[0] == pytest.approx(1.0, abs=1e-12)
    assert study.max_cross_correlation(same, np.ones((20, 1)))[0] == 0.0
    assert np.all(np.abs(ours) <= 1 + 1e-12)


def test_cells_equal_the_single_window_core(series, result):
    """Batched, chunked, shared fits equal ADMD.fit/forecast on windows cut by time."""
    bag = result.bags[0]
    spw = SMALL.samples_per_wave
    for niw, nde, nts in ((4, 2, 2), (1, 0, 8), (4, 2, 8), (1, 2, 0)):
        history = max(nts, nde + 1 if nde > 0 else 0)
        for window in (0, 7, 23):
            t0 = series.time[bag.origins[window]]
            past = series.values[(series.time < t0 - 1e-9)][-(spw * niw + history):]
            truth = series.values[series.time >= t0 - 1e-9][:spw * 2]
            forecast = ADMD(nde, nts).fit(past, series.dt).forecast(spw * 2)
            z = [(x - series.values.mean(0)) / series.values.std(0) for x in (forecast, truth)]
            expected = all_metrics(z[0], z[1])
            got = bag.scores[('admd', niw, nde, nts)][SMALL.now.index(2), :, window]
            for j, name in enumerate(study.METRICS):
                np.testing.assert_allclose(got[j], expected[name], rtol=1e-8, atol=1e-10)


def test_persistence_and_hankel_baselines(series, result):
    bag = result.bags[0]
    spw = SMALL.samples_per_wave
    mean, scale = series.values.mean(0), series.values.std(0)
    for window in (0, 11):
        origin = bag.origins[window]
        past = series.values[origin - 40:origin]
        truth = series.values[origin:origin + spw]
        held = Persistence().fit(past, series.dt).forecast(spw)
        expected = all_metrics((held - mean) / scale, (truth - mean) / scale)
        got = bag.scores[('persistence', 0, 0, 0)][0, :, window]
        np.testing.assert_allclose(got[0], expected['nrmse'], rtol=1e-10)
        np.testing.assert_allclose(got[3], expected['nammae'], rtol=1e-10)
        assert np.isnan(got[1]).all()        # R is undefined for a constant forecast
    # with q = 8 in the design the Hankel baseline is the (NDE 0, NTS 8) cell
    np.testing.assert_array_equal(bag.scores[('hankel', 4, 0, 8)],
                                  bag.scores[('admd', 4, 0, 8)])


def test_sharing_equivalent_fits_changes_nothing(series, result):
    """Setups fitted once per fit_key give the core's own per-setup results."""
    design = study.StudyDesign(niw=(1, 4), now=(1,), nde=(0, 1, 3, 4), nts=(0, 2, 4, 8),
                               samples=12, seed=2)
    shared = study.run_study([series], design, modal=False, progress=False)
    separate = study.run_study([series], design, modal=False, progress=False,
                               share_equivalent=False)
    assert shared.bags[0].scores.keys() == separate.bags[0].scores.keys()
    for key, value in separate.bags[0].scores.items():
        np.testing.assert_allclose(shared.bags[0].scores[key], value, rtol=1e-9, atol=1e-9)


def test_progress_bar_only_on_a_terminal_or_on_request(series, capsys):
    """The tqdm bar draws on stderr when asked; by default only on a terminal."""
    design = study.StudyDesign(niw=(1,), now=(1,), nde=(0,), nts=(0, 2), samples=6, seed=1,
                               methods=('admd',))
    tasks = len(study.plan_tasks(design, {0: {'values': series.values, 'origins':
                                              study.draw_origins(3000, 140, 32, 6, 1)}}))
    for progress in (None, False):              # pytest's captured stderr is no terminal
        study.run_study([series], design, modal=False, progress=progress)
        assert capsys.readouterr().err == ''
    study.run_study([series], design, modal=False, progress=True)
    err = capsys.readouterr().err
    assert 'study' in err and '100%' in err and f'{tasks}/{tasks}' in err


def test_constant_channel_chunks_are_fitted_cell_by_cell():
    base = synthetic_series(length=1500, n=3)
    values = base.values.copy()
    values[:, 2] = 0.35           # e.g. a rudder resting on its stop: constant channel
    flat = study.Series('flat', values, base.names, base.dt, base.encounter_period)
    design = study.StudyDesign(niw=(4,), now=(1,), nde=(1, 3), nts=(2, 4), samples=6, seed=1)
    tasks = study.plan_tasks(design, {0: {'values': values, 'origins':
                                          study.draw_origins(1500, 140, 32, 6, 1)}})
    assert all(len(task.cells) == 1 for task in tasks)
    shared = study.run_study([flat], design, modal=False, progress=False)
    separate = study.run_study([flat], design, modal=False, progress=False,
                               share_equivalent=False)
    for key, value in separate.bags[0].scores.items():
        np.testing.assert_array_equal(shared.bags[0].scores[key], value)


def test_identical_for_seed_and_independent_of_workers(series, result):
    again = study.run_study([series], SMALL, workers=2, progress=False)
    for key, value in result.bags[0].scores.items():
        np.testing.assert_array_equal(again.bags[0].scores[key], value)
    for key, value in result.bags[0].xcorr.items():
        np.testing.assert_array_equal(again.bags[0].xcorr[key], value)
    np.testing.assert_array_equal(again.bags[0].modal.frequency,
                                  result.bags[0].modal.frequency)
    other = study.run_study([series], study.StudyDesign(**dict(SMALL.as_dict(), seed=6)),
                            progress=False, modal=False)
    assert not np.array_equal(other.bags[0].origins, result.bags[0].origins)


def test_dask_local_cluster_gives_identical_results(series, result):
    from dask import distributed
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  host='127.0.0.1', dashboard_address=None,
                                  protocol='tcp') as cluster, \
            distributed.Client(cluster) as client:
        assert cluster.scheduler_address.startswith('tcp://127.0.0.1:')
        remote = study.run_study([series], SMALL, scheduler=client, progress=False)
        by_address = study.run_study([series], SMALL, scheduler=cluster.scheduler_address,
                                     progress=False, modal=False)
    for key, value in result.bags[0].scores.items():
        np.testing.assert_array_equal(remote.bags[0].scores[key], value)
        np.testing.assert_array_equal(by_address.bags[0].scores[key], value)


def test_unreachable_scheduler_is_a_clear_error(series, monkeypatch):
    from ship_dmd_forecast.evaluation import executors as distributed
    monkeypatch.setattr(distributed, 'CONNECT_TIMEOUT_S', 1.0)
    with pytest.raises(ValueError, match='cannot connect to the Dask scheduler'):
        study.run_study([series], SMALL, scheduler='tcp://127.0.0.1:9', progress=False)


def _planted_bag(design, medians):
    """Return a BagResult whose NRMSE of every window equals a planted value per cell."""
    count = 40
    series = synthetic_series(length=600, n=2)
    bag = study.BagResult(series=series, origins=np.arange(count) + 300,
                          mean=np.zeros(2), scale=np.ones(2))
    rng = np.random.default_rng(0)
    for key, value in medians.items():
        scores = np.ones((len(design.now), 4, count, 2))
        noise = rng.uniform(-0.01, 0.01, (len(design.now), count, 1))
        scores[:, 0] = value + noise
        bag.scores[key] = scores
    return bag


def test_headline_picks_best_setups_and_states_improvement():
    design = study.StudyDesign(niw=(2, 8), now=(1,), nde=(0, 2), nts=(0, 4), samples=40,
                               hankel_shifts=4)
    planted = {('admd', niw, nde, nts): 1.0 for niw in (2, 8) for nde in (0, 2)
               for nts in (0, 4)}
    planted[('admd', 2, 0, 0)] = 0.9      # best standard DMD
    planted[('admd', 8, 2, 4)] = 0.45     # best ADMD
    planted[('admd', 8, 0, 4)] = 0.6      # best Hankel
    for niw in (2, 8):
        planted[('hankel', niw, 0, 4)] = planted[('admd', niw, 0, 4)]
    planted[('persistence', 0, 0, 0)] = 1.5
    bag = _planted_bag(design, planted)
    for rows in (study.headline(bag, design),
                 study.headline(bag, design, np.arange(0, 40, 2), np.arange(1, 40, 2))):
        row = rows[0]
        assert (row['best_admd']['niw'], row['best_admd']['nde'], row['best_admd']['nts']) \
            == (8, 2, 4)
        assert row['dmd']['niw'] == 2 and row['hankel']['niw'] == 8
        # medians of the planted values, independent of the code's aggregation
        assert row['improvement_pct']['dmd'] == pytest.approx(100 * (1 - 0.45 / 0.9), abs=2)
        assert row['improvement_pct']['persistence'] == pytest.approx(70, abs=1.5)
        assert row['paired_tests']['dmd']['fraction_windows_better'] == 1.0


def test_metric_consistency_sign_on_planted_medians():
    design = study.StudyDesign(niw=(1, 2), now=(1,), nde=(0, 1), nts=(0, 2), samples=40)
    bag = _planted_bag(design, {('admd', niw, nde, nts): 0.2 * niw + 0.1 * nde + 0.05 * nts
                                for niw in (1, 2) for nde in (0, 1) for nts in (0, 2)})
    for key, scores in bag.scores.items():    # R and AAM decrease as NRMSE grows
        scores[:, 1] = 1 - scores[:, 0]
        scores[:, 2] = 1 - 0.5 * scores[:, 0]
        scores[:, 3] = 2 * scores[:, 0]
    row = study.metric_consistency(bag, design)[1]
    assert row['nrmse~r'] == pytest.approx(-1.0)
    assert row['nammae~aam'] == pytest.approx(-1.0)
    assert row['nrmse~nammae'] == pytest.approx(1.0)


def test_tidy_table_has_one_row_per_window_and_setup(tmp_path, result):
    path = tmp_path / 'study.csv'
    rows = study.write_table(result, path)
    with open(path, newline='') as stream:
        table = list(csv.DictReader(stream))
    cells = len(SMALL.niw) * len(SMALL.nde) * len(SMALL.nts)
    hankel = len(SMALL.niw)
    # the ADMD grid, the Hankel DMD per NIW, persistence, the setup-free methods, the limit
    expected = SMALL.samples * len(SMALL.now) * (cells + hankel + 2 + len(study.FITTED))
    assert rows == len(table) == expected == study.table_rows(result)
    bag = result.bags[0]
    row = next(r for r in table if r['method'] == 'admd' and r['niw'] == '4' and
               r['now'] == '2' and r['nde'] == '2' and r['nts'] == '8' and r['window'] == '3')
    per = bag.scores[('admd', 4, 2, 8)][1, :, 3]
    assert float(row['nrmse:v1']) == pytest.approx(per[0, 1], rel=1e-5)
    assert float(row['aam']) == pytest.approx(per[2].mean(), rel=1e-5)
    assert float(row['max_xcorr:v0']) == pytest.approx(bag.xcorr[(4, 2)][3, 0], rel=1e-5)
    assert int(row['origin_index']) == bag.origins[3]
    persistence = next(r for r in table if r['method'] == 'persistence')
    assert persistence['max_xcorr:v0'] == '' and persistence['niw'] == '0'


def test_summary_is_json_and_names_the_best_setups(result):
    summary = study.summarize(result)
    text = json.dumps(summary)
    bag = json.loads(text)['bags']['synthetic']
    assert len(bag['best_setup_per_niw_now']) == len(SMALL.niw) * len(SMALL.now)
    cell = next(c for c in bag['cells'] if c['method'] == 'admd' and c['niw'] == 4 and
                c['now'] == 1 and c['nde'] == 0 and c['nts'] == 0)
    expected = np.median(result.bags[0].scores[('admd', 4, 0, 0)][0, 0].mean(axis=-1))
    assert cell['nrmse']['median'] == pytest.approx(expected, rel=1e-12)


def test_modal_analysis_finds_a_known_linear_system():
    """
    Two oscillators seen through 4 mixed channels: DMD recovers both frequencies exactly.

    Each window (4 waves of 16 samples, dt = 0.25 s, 16 s) holds whole periods of both
    (2 and 5 cycles), so the training mean is zero and centring keeps the system linear.
    """
    dt = 0.25
    t = dt * np.arange(600)
    slow, fast = 2 * np.pi * 2 / 16, 2 * np.pi * 5 / 16
    states = np.column_stack((np.cos(slow * t), np.sin(slow * t),
                              0.3 * np.cos(fast * t), 0.3 * np.sin(fast * t)))
    rng = np.random.default_rng(4)
    record = study.Series('linear', states @ rng.standard_normal((4, 4)),
                          ['a', 'b', 'c', 'd'], dt, 2 * np.pi / slow)
    modal = study.modal_analysis(record, waves=4, samples=20, seed=1, samples_per_wave=16)
    frequency, _ = modal.dominant_oscillatory()
    np.testing.assert_allclose(frequency, slow, atol=1e-8)
    np.testing.assert_allclose(modal.frequency, np.tile([slow, fast], (20, 1)), atol=1e-8)
    np.testing.assert_allclose(modal.growth_rate, 0.0, atol=1e-8)
    ranks = modal.rank_summary()
    np.testing.assert_allclose(ranks['frequency'][1], [slow, fast], atol=1e-8)
    np.testing.assert_array_equal(ranks['count'], [20, 20])


def test_cli_errors_are_clear(tmp_path, capsys):
    config = ROOT / 'config' / '5415m.yaml'
    assert cli.main([str(tmp_path / 'missing'), '--config', str(config), '--out',
                     str(tmp_path / 'o')]) == 2
    assert 'bag not found' in capsys.readouterr().err
    broken = tmp_path / 'broken'
    broken.mkdir()
    short = ROOT / 'bags' / '5415m_short'
    (broken / 'metadata.yaml').write_bytes((short / 'metadata.yaml').read_bytes())
    (broken / '5415m_short.mcap').write_bytes((short / '5415m_short.mcap').read_bytes()[:5000])
    assert cli.main([str(broken), '--config', str(config), '--out', str(tmp_path / 'o')]) == 2
    err = capsys.readouterr().err
    assert 'evaluate: error: bag' in err and 'broken' in err
    bad_config = tmp_path / 'bad.yaml'
    bad_config.write_text('forecaster:\n  ros__parameters:\n    niw: 8\n')
    assert cli.main([str(short), '--config', str(bad_config), '--out', str(tmp_path)]) == 2
    assert '"variables" must be a non-empty list' in capsys.readouterr().err


def test_cli_rejects_bag_without_the_configured_topics(tmp_path, capsys):
    # the KCS variables need the propeller topic, which the 5415M bags do not carry
    config = tmp_path / 'thrust.yaml'
    config.write_text("forecaster:\n  ros__parameters:\n    variables: ['heave', 'thrust']\n"
                      '    encounter_period: 16.42\n')
    status = cli.main([str(ROOT / 'bags' / '5415m_short'), '--config', str(config),
                       '--out', str(tmp_path / 'o'), '--samples', '5'])
    err = capsys.readouterr().err
    if status == 0:
        pytest.fail('a 5415M bag unexpectedly carries /ship/propeller; pick another topic')
    assert status == 2 and 'propeller' in err


def test_cli_rejects_too_short_bag(tmp_path, capsys):
    status = cli.main([str(ROOT / 'bags' / '5415m_short'), '--config',
                       str(ROOT / 'config' / '5415m.yaml'), '--out', str(tmp_path),
                       '--samples', '100000', '--no-figures'])
    assert status == 2
    assert 'too short for 100000 distinct windows' in capsys.readouterr().err


def _write_marker(path):
    path.write_text('written', encoding='utf-8')


def _fail(path):
    raise OSError(f'cannot write {path}')


def test_table_written_aside_is_waited_for_and_its_failure_raised(tmp_path):
    wait = cli._aside(_write_marker, tmp_path / 'marker')
    wait()
    assert (tmp_path / 'marker').read_text(encoding='utf-8') == 'written'
    wait = cli._aside(_fail, tmp_path / 'never')
    with pytest.raises(RuntimeError, match='_fail failed in its process'):
        wait()


def test_cli_end_to_end_with_figures_and_two_bags(tmp_path):
    out = tmp_path / 'out'
    second = tmp_path / '5415m_short_again'       # a second bag, under another name
    shutil.copytree(ROOT / 'bags' / '5415m_short', second)
    status = cli.main([str(ROOT / 'bags' / '5415m_short'), str(second),
                       '--config', str(ROOT / 'config' / '5415m.yaml'), '--out', str(out),
                       '--niw', '2', '8', '--now', '1', '4', '--nde', '0', '2', '--nts', '0',
                       '2', '--samples', '12', '--seed', '3', '--workers', '1',
                       '--no-progress', '--modal-waves', '8'])
    assert status == 0
    with open(out / 'study.csv', newline='') as stream:
        table = list(csv.DictReader(stream))
    assert {row['bag'] for row in table} == {'5415m_short', '5415m_short_again'}
    summary = json.loads((out / 'summary.json').read_text())
    assert set(summary['bags']) == {'5415m_short', '5415m_short_again'}
    first = [r for r in table if r['bag'] == '5415m_short']
    again = [r for r in table if r['bag'] == '5415m_short_again']
    assert [r['nrmse'] for r in first] == [r['nrmse'] for r in again]   # same seed, same bag
    provenance = json.loads((out / 'provenance.json').read_text())
    assert provenance['design']['seed'] == 3
    assert provenance['table_rows'] == len(table)
    assert all(len(s['sha256']) == 64 for bag in provenance['bags'] for s in bag['storage'])
    report = (out / 'report.md').read_text()
    for name in ('fig1_dmd_medians', 'fig2a_derivatives', 'fig2b_shifts', 'fig3_factorial',
                 'fig4_example', 'fig5_xcorr', 'fig6a_modes', 'fig6b_shapes'):
        for bag in ('5415m_short', '5415m_short_again'):
            figure = out / 'figures' / bag / f'{name}.png'
            assert figure.stat().st_size > 5000
            assert f'figures/{bag}/{name}.png' in report


def _method_window(series, method, origin, waves, design):
    """Return the past a method without a setup sees before ``origin``, cut by time."""
    length = study.window_length(method, design.samples_per_wave, design.now, waves)
    t0 = series.time[origin]
    return series.values[series.time < t0 - 1e-9][-length:]


def test_every_method_is_scored_on_the_same_windows(series, result):
    """Each method's score at window w equals its single-window API at the shared origin."""
    from ship_dmd_forecast.auto import AutoForecaster
    from ship_dmd_forecast.baselines import ChannelAR, PeriodicPersistence, VAR
    bag = result.bags[0]
    spw, steps = SMALL.samples_per_wave, SMALL.samples_per_wave * max(SMALL.now)
    assert {key[0] for key in bag.scores} == set(study.ALL_METHODS)
    assert all(value.shape[2] == SMALL.samples for value in bag.scores.values())
    waves = bag.history_waves
    assert waves == study.DEFAULT_HISTORY_WAVES
    assert bag.origins.min() >= spw * waves + study.lag_history(spw, SMALL.now)
    mean, scale = series.values.mean(0), series.values.std(0)
    models = {'var': VAR(), 'channel_ar': ChannelAR(), 'periodic_persistence':
              PeriodicPersistence(spw), 'auto': AutoForecaster(spw, now=max(SMALL.now))}
    for window in (0, 9, 23):
        origin = bag.origins[window]
        truth = series.values[origin:origin + steps]
        for method in study.FITTED:
            past = _method_window(series, method, origin, waves, SMALL)
            if method == 'window_mean':
                forecast = np.tile(past.mean(axis=0), (steps, 1))
            else:
                forecast = models[method].fit(past, series.dt).forecast(steps)
            for i, now in enumerate(SMALL.now):
                expected = all_metrics((forecast[:spw * now] - mean) / scale,
                                       (truth[:spw * now] - mean) / scale)
                got = bag.scores[(method, 0, 0, 0)][i, :, window]
                np.testing.assert_allclose(got[0], expected['nrmse'], rtol=1e-7, atol=1e-9)
        lo, hi = models['auto'].interval(steps, level=0.9)
        got = bag.intervals[('auto', 0, 0, 0)][-1, :, window]
        np.testing.assert_allclose(got[0], ((truth >= lo) & (truth <= hi)).mean(axis=0))
        np.testing.assert_allclose(got[1], ((hi - lo) / scale).mean(axis=0), rtol=1e-9)


def test_history_is_shortened_to_fit_and_origins_do_not_depend_on_methods():
    short = synthetic_series(length=1400, n=3)
    design = study.StudyDesign(niw=(2,), now=(1, 2), nde=(0,), nts=(0, 2), samples=10, seed=4)
    full = study.run_study([short], design, modal=False, progress=False)
    spw, lag = 32, study.lag_history(32, design.now)
    # the longest whole number of waves leaving 10 origins: (1400 - 64 - 10 + 1 - lag) // 32
    assert full.bags[0].history_waves == (1400 - 64 - 10 + 1 - lag) // spw
    assert full.bags[0].origins.min() >= spw * full.bags[0].history_waves + lag
    only = study.StudyDesign(**dict(design.as_dict(), methods=('var', 'persistence')))
    part = study.run_study([short], only, modal=False, progress=False)
    np.testing.assert_array_equal(part.bags[0].origins, full.bags[0].origins)
    assert {key[0] for key in part.bags[0].scores} == {'var', 'persistence'}
    for key, value in part.bags[0].scores.items():
        np.testing.assert_array_equal(value, full.bags[0].scores[key])
    with pytest.raises(ValueError, match='methods must be a non-empty subset'):
        study.StudyDesign(methods=('admd', 'oracle'))


def test_interval_coverage_of_a_known_gaussian_error():
    """Truth = forecast + N(0, sigma^2); the +-1.645 sigma interval covers 90 % of it."""
    rng = np.random.default_rng(8)
    windows, spw, n = 400, 32, 3
    sigma = np.array([0.5, 1.0, 2.0])
    forecast = rng.standard_normal((windows, 4 * spw, n))
    truth = forecast + sigma * rng.standard_normal(forecast.shape)
    half = 1.6448536269514722 * sigma
    scale = np.array([2.0, 4.0, 1.0])
    stats = study.interval_statistics(forecast - half, forecast + half, truth, scale, spw,
                                      (1, 4))
    assert stats.shape == (2, 2, windows, n)
    # binomial standard error of 400 x 32 samples: 0.0027; 4 x that
    np.testing.assert_allclose(stats[:, 0].mean(axis=1), 0.9, atol=0.011)
    np.testing.assert_allclose(stats[:, 1], np.broadcast_to(2 * half / scale, stats[:, 1].shape))
    # exact case: the first half of every window's samples inside, the second half outside
    exact = truth.copy()
    exact[:, :spw // 2] = forecast[:, :spw // 2]
    exact[:, spw // 2:] = forecast[:, spw // 2:] + 10 * sigma
    stats = study.interval_statistics(forecast - half, forecast + half, exact, scale, spw, (1,))
    np.testing.assert_allclose(stats[0, 0], 0.5)
    # the summary averages over windows and variables
    bag = study.BagResult(series=synthetic_series(length=600, n=n), origins=np.arange(windows),
                          mean=np.zeros(n), scale=scale)
    bag.intervals[('auto', 0, 0, 0)] = np.stack([stats[0], stats[0] * [[[1]], [[0]]]])
    design = study.StudyDesign(now=(1, 2), samples=windows)
    summary = study.interval_summary(bag, design, 1)
    assert summary['coverage'] == pytest.approx(0.5)
    assert summary['width'] == pytest.approx(np.mean(2 * half / scale))
    assert study.interval_summary(bag, design, 2)['width'] == 0.0


def test_new_methods_independent_of_workers(series):
    design = study.StudyDesign(**dict(SMALL.as_dict(), methods=study.FITTED, samples=140))
    one = study.run_study([series], design, workers=1, progress=False, modal=False)
    two = study.run_study([series], design, workers=2, progress=False, modal=False)
    assert len(study.plan_method_tasks(design, {0: None})) == 2 * len(study.FITTED)
    assert set(one.bags[0].scores) == {(m, 0, 0, 0) for m in study.FITTED}
    for key, value in one.bags[0].scores.items():
        np.testing.assert_array_equal(two.bags[0].scores[key], value)
    np.testing.assert_array_equal(two.bags[0].intervals[('auto', 0, 0, 0)],
                                  one.bags[0].intervals[('auto', 0, 0, 0)])


def test_skill_against_best_baseline_and_persistence_on_planted_scores():
    design = study.StudyDesign(niw=(2, 8), now=(1,), nde=(0, 2), nts=(0, 4), samples=40,
                               hankel_shifts=4, paper_setup=(8, 2, 4))
    planted = {('admd', niw, nde, nts): 1.0 for niw in (2, 8) for nde in (0, 2)
               for nts in (0, 4)}
    planted[('admd', 8, 2, 4)] = 0.8      # the paper's setup, also the best ADMD
    planted.update({('hankel', 2, 0, 4): 0.7, ('hankel', 8, 0, 4): 0.9,
                    ('persistence', 0, 0, 0): 1.5, ('var', 0, 0, 0): 0.5,
                    ('channel_ar', 0, 0, 0): 0.6, ('window_mean', 0, 0, 0): 1.2,
                    ('periodic_persistence', 0, 0, 0): 0.95, ('auto', 0, 0, 0): 0.4})
    bag = _planted_bag(design, planted)
    row = study.skill(bag, design, np.arange(0, 40, 2), np.arange(1, 40, 2))[0]
    assert row['best_baseline']['method'] == 'var'
    auto = row['methods']['auto']
    assert auto['skill_vs_best_baseline_pct'] == pytest.approx(100 * (1 - 0.4 / 0.5), abs=2)
    assert auto['skill_vs_persistence_pct'] == pytest.approx(100 * (1 - 0.4 / 1.5), abs=1)
    assert row['methods']['hankel']['niw'] == 2
    assert row['methods']['paper_setup']['niw'] == 8
    for other in ('best_baseline', 'paper_setup', 'best_admd'):
        test = row['paired_tests'][f'auto~{other}']
        assert test['fraction_windows_better'] == 1.0 and test['wilcoxon_p_two_sided'] < 1e-4
    assert row['auto_interval'] is None       # no interval statistics planted


def test_cli_methods_option_restricts_the_study(tmp_path):
    out = tmp_path / 'out'
    status = cli.main([str(ROOT / 'bags' / '5415m_short'), '--config',
                       str(ROOT / 'config' / '5415m.yaml'), '--out', str(out), '--samples',
                       '8', '--seed', '3', '--workers', '1', '--no-progress', '--no-modal',
                       '--methods', 'auto', 'var', 'persistence'])
    assert status == 0
    summary = json.loads((out / 'summary.json').read_text())
    bag = summary['bags']['5415m_short']
    assert {cell['method'] for cell in bag['cells']} == {'auto', 'var', 'persistence'}
    assert bag['skill_held_out'][0]['best_baseline']['method'] in ('var', 'persistence')
    assert 0.0 <= bag['skill_held_out'][0]['auto_interval']['coverage'] <= 1.0
    assert summary['design']['paper_setup'] == [8, 2, 2]
    with open(out / 'study.csv', newline='') as stream:
        table = list(csv.DictReader(stream))
    assert all((row['interval_coverage'] != '') == (row['method'] == 'auto') for row in table)
    assert 'fig7_skill_horizon.png' in (out / 'report.md').read_text()
