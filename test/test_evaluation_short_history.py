# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""The study's short-history section: skill and coverage at 12, 24 and 64 waves."""
import json

import numpy as np
import pytest

from ship_dmd_forecast.auto import AutoForecaster
from ship_dmd_forecast.baselines import VAR
from ship_dmd_forecast.evaluation import cli, Series
from ship_dmd_forecast.evaluation.figures import write_short_history_figure
from ship_dmd_forecast.evaluation.short_history import short_history_section

SPW = 8
DT = 0.5


def waves_series(samples, seed, label='sea'):
    """Two coupled narrow-band motions with a little noise (a wave of SPW samples)."""
    rng = np.random.default_rng(seed)
    t = np.arange(samples)
    phase = 2 * np.pi * t / SPW
    envelope = 1.0 + 0.3 * np.sin(2 * np.pi * t / (37 * SPW))
    first = envelope * np.sin(phase) + 0.2 * rng.standard_normal(samples)
    second = 0.6 * envelope * np.cos(phase + 0.4) + 0.2 * rng.standard_normal(samples)
    return Series(label=label, values=np.column_stack([first, second]),
                  names=('heave', 'roll'), dt=DT, encounter_period=DT * SPW)


def direct_cell(values, waves, windows, seed):
    """Skill and coverage of one history length, computed window by window."""
    model = AutoForecaster(SPW, now=4)
    length = max(model.minimum_samples, waves * SPW + model.history)
    steps = 4 * SPW
    ends = np.sort(np.random.default_rng(seed + 1000 * waves).choice(
        np.arange(length, len(values) - steps + 1), windows, replace=False))
    auto, var, inside = [], [], []
    for end in ends:
        history, truth = values[end - length:end], values[end:end + steps]
        fitted = AutoForecaster(SPW, now=4, level=0.9).fit(history, DT)
        forecasts = {'auto': fitted.forecast(steps), 'var': VAR().fit(history, DT)
                     .forecast(steps)}
        for name, out in (('auto', auto), ('var', var)):
            row = []
            for now in (1, 2, 4):
                f, y = forecasts[name][:now * SPW], truth[:now * SPW]
                per_variable = [np.sqrt(np.mean((f[:, v] - y[:, v]) ** 2)) / np.std(y[:, v])
                                for v in range(values.shape[1])]
                row.append(np.mean(per_variable))
            out.append(row)
        lo, hi = fitted.interval(steps)
        inside += [lo[h, v] <= truth[h, v] <= hi[h, v]
                   for h in range(steps) for v in range(values.shape[1])]
    return np.median(auto, axis=0), np.median(var, axis=0), np.mean(inside)


def test_section_equals_an_independent_computation_and_figure_is_a_png(tmp_path):
    series = waves_series(64 * SPW + 600, seed=3)
    section = short_history_section([series], SPW, windows=2, seed=5)
    assert section['histories_waves'] == [12, 24, 64] and section['nows_waves'] == [1, 2, 4]
    cells = section['bags']['sea']
    for waves in (12, 24, 64):
        cell = cells[str(waves)]
        assert cell['windows'] == 2
        values = cell['auto_nrmse'] + cell['var_nrmse'] + [cell['coverage']]
        values += list(cell['coverage_by_variable'].values())
        assert np.all(np.isfinite(values))
        assert 0.0 <= cell['coverage'] <= 1.0
        auto, var, coverage = direct_cell(series.values, waves, 2, seed=5)
        np.testing.assert_allclose(cell['auto_nrmse'], auto, rtol=1e-9)
        np.testing.assert_allclose(cell['var_nrmse'], var, rtol=1e-9)
        np.testing.assert_allclose(cell['coverage'], coverage, rtol=1e-12)
    path = write_short_history_figure(section, tmp_path / 'short.png')
    assert path.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'


def test_history_the_record_cannot_hold_is_left_out():
    series = waves_series(30 * SPW, seed=4, label='short')
    cells = short_history_section([series], SPW, windows=3, seed=0)['bags']['short']
    assert cells['12']['windows'] == 3
    assert cells['24']['windows'] == 0 and cells['64']['windows'] == 0
    assert short_history_section([series], SPW, windows=0)['bags']['short']['12'][
        'windows'] == 0


@pytest.mark.parametrize('windows', ['4', '-1'])
def test_evaluate_writes_the_section_and_its_figure(tmp_path, windows):
    series = waves_series(40 * SPW, seed=6)
    table = tmp_path / 'sea.csv'
    np.savetxt(table, np.column_stack([DT * np.arange(40 * SPW), series.values]),
               delimiter=',', header='time_s,heave_m,roll_rad', comments='')
    config = tmp_path / 'sea.yaml'
    config.write_text('forecaster:\n  ros__parameters:\n'
                      "    variables: ['heave', 'roll']\n"
                      f'    encounter_period: {DT * SPW}\n    samples_per_wave: {SPW}\n')
    out = tmp_path / 'out'
    status = cli.main([str(table), '--time', 'time_s', '--column', 'heave=heave_m:m',
                       '--column', 'roll=roll_rad:rad', '--config', str(config),
                       '--out', str(out), '--workers', '1', '--no-modal', '--no-progress',
                       '--samples', '5', '--niw', '1', '--now', '1', '--nde', '0',
                       '--nts', '0', '--methods', 'auto', 'var',
                       '--short-history-windows', windows])
    if windows == '-1':
        assert status == 2
        return
    assert status == 0
    section = json.loads((out / 'summary.json').read_text())['short_history']
    cell = section['bags']['sea']['12']
    assert section['windows'] == 4 and cell['windows'] == 4
    assert np.all(np.isfinite(cell['auto_nrmse'] + cell['var_nrmse'] + [cell['coverage']]))
    assert section['bags']['sea']['64']['windows'] == 0
    assert (out / 'figures' / 'short_history.png').read_bytes()[:4] == b'\x89PNG'
    report = (out / 'report.md').read_text()
    assert '## Short history' in report and 'figures/short_history.png' in report
    assert f'| sea | 12 | 4 | {cell["auto_nrmse"][0]:.3f}/' in report
