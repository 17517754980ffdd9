# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""Ill-posed fits on short histories: the fall-back to a well-posed row, the short memory."""
from pathlib import Path

import numpy as np
import pytest

from ship_dmd_forecast.auto import AutoForecaster
from ship_dmd_forecast.auto_selection import (CandidateModels, DEFAULT_CANDIDATES,
                                              OVERFIT_RATIO, select_per_wave,
                                              SHORT_HISTORY_CANDIDATE)
from ship_dmd_forecast.baselines import VAR
from ship_dmd_forecast.metrics import nrmse

ROOT = Path(__file__).resolve().parents[1]
SPW = 32


def chosen(scale, ill_posed, runaways=(0,)):
    """
    Return the row chosen for one wave and variable of rows ``scale`` times the naive one.

    The naive row is the last, the first row the incumbent; the rows ``runaways`` run away
    at one origin of eight (a square error 10^4 times the naive one there).
    """
    origins = 1000 - SPW * np.arange(8)
    rng = np.random.default_rng(5)
    base = np.exp(0.1 * rng.standard_normal((8, SPW, 1)))
    errors = np.array([s * base for s in scale])
    for row in runaways:
        errors[row, 3] = 100.0 * base[3]
    naive = len(scale) - 1
    return select_per_wave(errors, origins, 1000 + SPW, SPW, 1, naive, 0, 3.0,
                           np.array(ill_posed), half_life=np.inf)[0][0, 0]


def test_a_runaway_ill_posed_incumbent_falls_back_to_the_best_well_posed_row():
    # the incumbent's log loss is the lowest; its plain mean square error (1e4 / 8 of the
    # naive one's) is not, so it is replaced by the well-posed row of the lowest mean loss
    assert chosen([0.5, 0.8, 0.9, 1.0], [True, False, False, False]) == 1
    assert chosen([0.5, 0.8, 0.9, 1.0], [True, True, False, False]) == 2
    # a well-posed row must beat the naive forecast in plain mean square error too
    assert chosen([0.5, 0.8, 0.9, 1.0], [True, False, False, False], (0, 1)) == 2
    # no well-posed model beats the naive forecast: the naive forecast
    assert chosen([0.5, 1.2, 1.3, 1.0], [True, False, False, False]) == 3
    # without the runaway origin, or well-posed, the incumbent stays
    assert chosen([0.5, 0.8, 0.9, 1.0], [True, False, False, False], ()) == 0
    assert chosen([0.5, 0.8, 0.9, 1.0], [False, False, False, False]) == 0


@pytest.mark.parametrize('waves', [12, 64])
def test_short_history_candidate_is_well_posed_where_the_study_var_is_not(waves):
    """Rows per regressor of each default row on KCS's 11 variables, counted by hand."""
    n = 11
    models = CandidateModels(DEFAULT_CANDIDATES, SPW)
    pairs = waves * SPW - 1                        # one-step pairs after the lag history
    assert models.history + 1 + pairs == waves * SPW + models.history
    ratio = [min(pairs, SPW * (c.training_waves or np.inf)) / (1 + n * (c.nts + 1))
             for c in DEFAULT_CANDIDATES]
    expected = [r < OVERFIT_RATIO for r in ratio] + [False, ratio[0] < OVERFIT_RATIO
                                                     or ratio[1] < OVERFIT_RATIO]
    got = models.ill_posed(waves * SPW + models.history, n, len(DEFAULT_CANDIDATES) + 2, 2)
    np.testing.assert_array_equal(got, expected)
    short = DEFAULT_CANDIDATES.index(SHORT_HISTORY_CANDIDATE)
    # at 12 waves: 383 pairs, 188 regressors of the study's VAR, 100 of the short memory
    assert got[0] == (waves == 12) and not got[short]


def test_twelve_waves_of_a_kcs_basin_record_are_not_left_to_the_naive_forecast():
    """
    Keep auto within 25 % of the VAR at NOW 2 on 12 waves of the noisy KCS basin bag.

    The defect of issue 22: there the backtests of the study's VAR run away, and auto's
    median NRMSE at NOW 2 was 3x the VAR's (0.75 against 0.23 on these windows, 4 waves
    apart). The reference is the VAR fitted on the whole history, an independent fit.
    """
    from ship_dmd_forecast.evaluation.cli import load_bag, read_config
    series = load_bag(ROOT / 'bags' / 'kcs_basin', read_config(ROOT / 'config' / 'kcs.yaml'))
    x, dt = np.asarray(series.values, dtype=float), float(series.dt)
    model = AutoForecaster(SPW, now=4)
    length = 12 * SPW + model.history
    steps = 2 * SPW
    auto, var = [], []
    for end in range(length, x.shape[0] - 4 * SPW + 1, 4 * SPW):
        history, future = x[end - length:end], x[end:end + steps]
        auto.append(np.mean(nrmse(model.fit(history, dt).forecast(steps), future)))
        baseline = VAR(nts=16, lag_stride=2, ridge=1e-6).fit(history, dt)
        var.append(np.mean(nrmse(baseline.forecast(steps), future)))
    assert len(auto) >= 20
    assert np.median(auto) <= 1.25 * np.median(var), (np.median(auto), np.median(var))
