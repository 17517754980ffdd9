# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""The calm-window bench's events: heave where the record has it, roll events always."""
import numpy as np
import pytest


@pytest.fixture(scope='module')
def bench(load_bench):
    return load_bench('bench_quiescence')


def record(columns):
    """Return a record of 20 waves: a sine per column, amplitudes 1, 2, ..."""
    t = np.arange(20 * 32)
    return np.stack([(k + 1) * np.sin(2 * np.pi * t / 32 + k) for k in range(columns)], axis=1)


@pytest.mark.parametrize('names, heave', [(['heave', 'roll', 'pitch'], 'heave'),
                                          (['z', 'roll', 'pitch'], 'z'),
                                          (['roll', 'pitch', 'r', 'rudder'], None)])
def test_events_have_heave_only_where_the_record_has_it(bench, names, heave):
    values = record(len(names))
    table = bench.events(values, names)
    labels = [label for label, *_ in table]
    roll = ['roll 1 wave', 'roll 2 waves', 'roll window <= 1 wave', 'roll window <= 2 waves']
    assert [label for label in labels if label.startswith('roll')] == roll
    assert ('heave 1 wave' in labels) == (heave is not None)
    if heave:
        limits = {label: limits for label, limits, *_ in table}['heave 1 wave']
        level = bench.limit_level(values[:, names.index(heave)], bench.SAMPLES_PER_WAVE)
        assert str(limits) == str(bench.parse_limits([f'{heave} dev {level:.6g}']))
