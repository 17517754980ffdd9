# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
Statistical claims of the study on the committed bags (fixed seeds, reduced counts).

Reduced design so that CI stays fast: 101 windows (seed 11), NIW {2, 4, 8}, NOW {1, 2, 4},
NDE {0, 1, 2}, NTS {0, 2, 4} (the paper's best setups, (8, 2, 2) for 5415M and (8, 4, 2)
for KCS, are near or in it; NDE 4 is left out for time). Claims about the best ADMD are
made on held-out windows: the setup is chosen on the even-numbered windows and scored on
the odd-numbered ones, so they are not flattered by choosing among many setups on the data
that score them. Thresholds are fixed from the issue and the paper, stated at each test.

The bags are gridded as in the paper's setting, by point interpolation at the grid instants
(``grid_sampling: interpolate``), not with the study's default step means. On step means,
at this reduced design, the NOW = 4 claim for 5415M was not significant (held-out best ADMD
5.7 % better than DMD in the median, p 0.27, about 50 scored windows); the full default
study (1001 windows) on step means finds it at p 3e-5.
"""
import math
import pathlib

import numpy as np
import pytest

from ship_dmd_forecast import evaluation as study
from ship_dmd_forecast.evaluation import cli

ROOT = pathlib.Path(__file__).resolve().parents[1]
DESIGN = study.StudyDesign(niw=(2, 4, 8), now=(1, 2, 4), nde=(0, 1, 2), nts=(0, 2, 4),
                           samples=101, seed=11, hankel_shifts=4)
CASES = {'5415m': ('5415m_course_keeping', '5415m.yaml'),
         'kcs': ('kcs_turning_circle', 'kcs.yaml')}
_CACHE = {}


def run_case(case):
    if case not in _CACHE:
        bag, config = CASES[case]
        config = dict(cli.read_config(ROOT / 'config' / config), grid_sampling='interpolate')
        series = cli.load_bag(ROOT / 'bags' / bag, config)
        result = study.run_study([series], DESIGN, workers=1, progress=False)
        _CACHE[case] = (series, result, study.summarize_bag(result.bags[0], DESIGN))
    return _CACHE[case]


def _held_out(summary, now):
    return next(row for row in summary['headline_held_out'] if row['now'] == now)


@pytest.mark.slow
@pytest.mark.parametrize('case', sorted(CASES))
def test_best_admd_beats_standard_dmd_at_four_waves(case):
    """Held-out best ADMD has a lower median NRMSE than DMD at NOW = 4 (paired test p < 0.05)."""
    _, _, summary = run_case(case)
    row = _held_out(summary, 4)
    assert row['best_admd']['nrmse']['median'] < row['dmd']['nrmse']['median'], row
    assert row['paired_tests']['dmd']['wilcoxon_p_less'] < 0.05, row


@pytest.mark.slow
@pytest.mark.parametrize('case', sorted(CASES))
@pytest.mark.parametrize('now', [1, 2])
def test_best_admd_beats_persistence_at_one_and_two_waves(case, now):
    """Held-out best ADMD has a lower median NRMSE than persistence (paired test p < 0.05)."""
    _, _, summary = run_case(case)
    row = _held_out(summary, now)
    assert row['best_admd']['nrmse']['median'] < row['persistence']['nrmse']['median'], row
    assert row['paired_tests']['persistence']['wilcoxon_p_less'] < 0.05, row


#: Spearman correlation across setups below which an error metric and an agreement metric
#: are said to rank setups consistently (a clear negative association).
CONSISTENCY_THRESHOLD = -0.5


@pytest.mark.slow
@pytest.mark.parametrize('case', sorted(CASES))
def test_metrics_rank_setups_consistently(case):
    """Median NRMSE and NAMMAE rank setups opposite to R and AAM (rho < -0.5) at every NOW."""
    _, result, summary = run_case(case)
    report = summary['metric_consistency_spearman']
    for now in DESIGN.now:
        for pair in ('nrmse~r', 'nrmse~aam', 'nammae~r', 'nammae~aam'):
            assert report[now][pair] < CONSISTENCY_THRESHOLD, (case, now, pair, report[now])


@pytest.mark.slow
def test_5415m_most_energetic_oscillatory_mode_is_at_the_encounter_peak():
    """
    Median frequency of the dominant oscillatory mode within the paper's 0.39-0.43 rad/s.

    The band is widened on each side by half the Fourier resolution of an 8-wave window,
    pi / (8 T_e) = 0.024 rad/s at T_e = 16.4 s, and its spread (IQR) must be narrow
    (below that resolution), as the paper reports.
    """
    series, result, _ = run_case('5415m')
    modal = result.bags[0].modal
    frequency, _ = modal.dominant_oscillatory()
    half = math.pi / (8 * series.encounter_period)
    q1, median, q3 = np.nanpercentile(frequency, (25, 50, 75))
    assert 0.39 - half <= median <= 0.43 + half, (q1, median, q3)
    assert q3 - q1 < 2 * half, (q1, median, q3)


#: Below a quarter of the lowest encounter frequency of the KCS run (3.8 rad/s): "slow".
SLOW_BOUND = 3.8 / 4


@pytest.mark.slow
def test_kcs_modes_turning_circle_and_encounter_band():
    """
    KCS: x and y live in a slow turning-circle mode; energetic modes lie in the encounter band.

    * For x and for y, the mode holding the variable's largest shape component is slower
      than 3.8 / 4 rad/s in at least 3/4 of the windows (the paper: "x and y participate
      in a significantly slower mode associated to accomplishing the turning circle").
    * Its median frequency is within a factor 2 of the turning rate measured independently
      from the trajectory (rate of the course angle of (dx, dy)). An 8-wave window covers
      only a sixth of a circle, so the frequency is weakly determined; a factor 2 still
      separates it from a pure trend (0) and from the encounter band (about 40 times higher).
    * The most energetic oscillatory mode above 3.8 / 4 rad/s lies within the simulated
      encounter sweep, 3.8-6.6 rad/s, in at least 3/4 of the windows.
    """
    series, result, _ = run_case('kcs')
    modal = result.bags[0].modal
    names = list(modal.names)
    rows = np.arange(modal.frequency.shape[0])
    x, y = series.values[:, names.index('x')], series.values[:, names.index('y')]
    course = np.unwrap(np.arctan2(np.gradient(y), np.gradient(x)))
    turning_rate = abs(course[-1] - course[0]) / (series.time[-1] - series.time[0])
    for variable in ('x', 'y'):
        component = np.nan_to_num(modal.shapes[:, :, names.index(variable)], nan=-1.0)
        carrier = modal.frequency[rows, np.argmax(component, axis=1)]
        assert np.mean(carrier < SLOW_BOUND) >= 0.75, (variable, carrier)
        median = np.median(carrier)
        assert turning_rate / 2 <= median <= 2 * turning_rate, (variable, median, turning_rate)
    with np.errstate(invalid='ignore'):
        weights = np.where((modal.frequency >= SLOW_BOUND) & modal.oscillatory(),
                           modal.participation, -np.inf)
    top = np.argmax(weights, axis=1)
    frequency = np.where(np.isfinite(weights[rows, top]), modal.frequency[rows, top], np.nan)
    with np.errstate(invalid='ignore'):
        in_band = (frequency >= 3.8) & (frequency <= 6.6)
    assert np.mean(in_band) >= 0.75, np.nanpercentile(frequency, (25, 50, 75))


@pytest.mark.slow
def test_bag_results_identical_for_seed_and_workers():
    series, result, _ = run_case('5415m')
    design = study.StudyDesign(niw=(8,), now=(4,), nde=(0, 2), nts=(0, 2), samples=101,
                               seed=11, hankel_shifts=4)
    again = study.run_study([series], design, workers=2, progress=False, modal=False)
    for key, value in again.bags[0].scores.items():
        np.testing.assert_array_equal(value, result.bags[0].scores[key][[2]])
