# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""bench_quiescence after a reset: an issue's probabilities and reference use no later row."""
import pytest
from ship_dmd_forecast.messages import NS
from ship_dmd_forecast.quiescence import parse_limits
from test_engine import messages, VARIABLES

CONFIG = {'method': 'auto', 'variables': VARIABLES, 'niw': 8, 'nde': 0, 'nts': 2, 'now': 2,
          'encounter_period': 2.0, 'max_gap_s': 0.5, 'history_waves': 16, 'reissue_rows': 0,
          'quiescence_paths': 100}


@pytest.fixture(scope='module')
def bench(load_bench):
    return load_bench('bench_quiescence')


def run(bench, cut_s, gain):
    """Score one run whose heave is multiplied by ``gain`` after ``cut_s``."""
    items = []
    for kind, stamp, fields in messages(0.0, 30.0, 2.0):
        if kind == 'odometry' and stamp > cut_s * NS:
            fields = list(fields)
            fields[2] *= gain
        items.append((stamp, kind, stamp, fields))
    table = [('heave 1 wave', parse_limits(['heave dev 1.5 m']), 1, None)]
    return {held: row for held, _, row, _ in bench.reset_run(items, CONFIG, table, [8, 10],
                                                             VARIABLES)}


def test_an_issue_is_judged_on_later_rows_only(bench):
    # the 8-wave issue is at about 16 s, its outcome (one wave, 2 s) straddles 17 s
    calm, rough = run(bench, 17.0, 1.0), run(bench, 17.0, 3.0)
    assert calm[8]['origin'] < 17.0 * NS < calm[10]['origin']
    for key in ('p', 'p_recal', 'clim', 'persist', 'origin'):
        assert calm[8][key] == rough[8][key]
    # the later rows decide the outcome: within 1.5 m of the mean until the heave triples
    assert calm[8]['seen'] and not rough[8]['seen']
    assert calm[8]['startup'] and calm[8]['outcomes'] == 0


def test_a_run_with_a_grid_reset_is_returned_as_dropped(bench):
    # a 1 s silence (max_gap_s 0.5) resets the grid: the run is not one reset's state
    items = [(stamp, kind, stamp, fields) for kind, stamp, fields in messages(0.0, 30.0, 2.0)
             if not 10.0 * NS < stamp < 11.0 * NS]
    table = [('heave 1 wave', parse_limits(['heave dev 1.5 m']), 1, None)]
    assert bench.reset_run(items, CONFIG, table, [8, 10], VARIABLES) is None
