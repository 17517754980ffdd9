# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""The control bench's logic: the limit's origins and leads, merging, the preview's skill."""
import numpy as np
import pytest
from ship_dmd_forecast.control.closed_loop import PointForecast


@pytest.fixture(scope='module')
def bench(load_bench):
    return load_bench('bench_control')


def test_limit_origins_use_the_rows_at_or_before_the_stamp(bench):
    grid = 10.0 + 0.5 * np.arange(8)                     # rows at 10.0, 10.5, ..., 13.5 s
    stamps = np.array([10.5, 10.7, 11.0, 12.99])
    origins, first = bench.limit_origins(grid, stamps)
    np.testing.assert_array_equal(origins, [2, 2, 3, 6])     # first row after each stamp
    np.testing.assert_allclose(first, [0.5, 0.3, 0.5, 0.01], atol=1e-12)


def test_forecasts_take_the_first_lead_of_the_timeline(bench):
    heave = np.array([[1.0], [2.0], [3.0]]) * np.ones((1, 3))
    saved = {'stamp_ns': np.array([5_000_000_000, 7_000_000_000]), 'dt': np.asarray(0.5),
             'values': np.stack([np.column_stack([heave[:, 0], np.zeros((3, 2))])] * 2),
             'lower': np.full((2, 3, 3), np.nan), 'upper': np.full((2, 3, 3), np.nan)}
    node = bench.forecasts(saved, (-50.0, 5.0), 1_000_000_000, offset=0.25)
    np.testing.assert_allclose(node[0].leads_s, [0.5, 1.0, 1.5])
    assert node[1].issue_time_s == pytest.approx(6.0)
    # no roll, no pitch: the point moves with the heave, less the offset
    np.testing.assert_allclose(node[0].values, [0.75, 1.75, 2.75])
    assert node[0].lower is None
    limit = bench.forecasts(dict(saved, first_lead_s=np.array([0.2, 0.4])), (-50.0, 5.0),
                            1_000_000_000, offset=0.0)
    np.testing.assert_allclose(limit[1].leads_s, [0.4, 0.9, 1.4])


def test_merged_keys_the_window_and_values_the_optional_controllers(bench):
    def cell(start, costs):
        return {'bag': 'b', 'start_s': start, 'stroke_sd': 1.0, 'latency_s': 0.0,
                'horizon_s': 32.0, 'no_preview': 'extrapolate',
                'controllers': {c: {'cost': v} for c, v in costs.items()}}
    base = dict(zip(bench.CONTROLLERS, (4.0, 2.0, 1.8, 1.5, 1.4, 1.0)))
    cells = bench.merged([cell(0.0, base), cell(1800.0, base),
                          cell(1800.0, {'limit': 1.25, 'limit+band': 2.5}),
                          cell(900.0, {'limit': 1.0})])                 # incomplete: dropped
    assert sorted(bench.cell_key(c)[1] for c in cells) == [0.0, 1800.0]
    second = next(c for c in cells if c['start_s'] == 1800.0)['controllers']
    # (J_reactive - J) / (J_reactive - J_perfect) with J_reactive 2, J_perfect 1
    assert second['limit']['value_captured'] == pytest.approx(0.75)
    assert second['limit+band']['value_captured'] == pytest.approx(-0.5)
    assert second['auto']['value_captured'] == pytest.approx(0.5)


def test_preview_skill_matches_the_phasor_closed_form(bench):
    dt, omega, tau = 0.1, 2.0 * np.pi / 9.0, bench.EXTRAPOLATION_S
    t = np.arange(0.0, 900.0, dt)
    z = np.sin(omega * t)
    leads = dt * np.arange(0, 700)          # from the issue: the anchor is exact too
    exact = [PointForecast(s, leads, np.sin(omega * (s + leads))) for s in t[::50]]
    plant = {'z': z, 'dt': dt, 'scale': 1.0, 'start': 20, 'timelines': {'exact': exact}}
    skill = bench.preview_skill(plant, leads_s=(0.5, 2.0, 8.0))
    # an exact forecast, anchored or not, has no error beyond interpolation's
    assert np.abs(skill['exact']).max() < 1e-9
    assert np.abs(skill['exact raw']).max() < 1e-9
    # extrapolation: z(t) + g (z(t) - z(t - dt)) predicts z(t + L), g = tau (1 - e^(-L/tau)) / dt;
    # its error is the phasor e^(iwt) (1 + g (1 - e^(-iw dt)) - e^(iwL)), NRMSE = its modulus
    lead = np.array([0.5, 2.0, 8.0])
    g = tau * (1.0 - np.exp(-lead / tau)) / dt
    phasor = 1.0 + g * (1.0 - np.exp(-1j * omega * dt)) - np.exp(1j * omega * lead)
    np.testing.assert_allclose(skill['extrapolate'], np.abs(phasor), rtol=5e-3)


def test_optional_controllers_name_the_timelines_they_need(bench):
    assert bench.optional_timelines(bench.CONTROLLERS) == ()
    assert bench.optional_timelines(('auto', 'limit-rows+band', 'limit')) == ('limit',)
    assert bench.optional_timelines(('auto-refits+band', 'limit+band')) == \
        ('auto-refits', 'limit')
