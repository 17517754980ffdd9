# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""The linear limit: the first-half VAR, its held-out forecasts and its row in the study."""
import numpy as np
import pytest

from ship_dmd_forecast import evaluation as study
from ship_dmd_forecast.evaluation.limit import fit_limit, limit_forecasts, limit_lags

SPW = 32


def ar_record(length, seed=0):
    """Two variables of a known stable VAR on lags 0 and 2 (within the limit's lags)."""
    rng = np.random.default_rng(seed)
    gain0 = np.array([[1.2, 0.1], [0.0, 0.9]])
    gain2 = np.array([[-0.45, 0.0], [0.05, -0.3]])
    intercept = np.array([0.2, -0.1])
    x = np.zeros((length, 2))
    for k in range(2, length - 1):
        x[k + 1] = intercept + gain0 @ x[k] + gain2 @ x[k - 2] + 0.1 * rng.standard_normal(2)
    return x, intercept, gain0, gain2


def test_limit_lags_are_two_waves_step_two():
    np.testing.assert_array_equal(limit_lags(32), np.arange(0, 65, 2))


def test_limit_recovers_the_generating_model_and_forecasts_held_out_only():
    x, intercept, gain0, gain2 = ar_record(8000)
    coefficients = fit_limit(x, SPW)
    # solve_lagged layout: intercept row, then per lag a block of n rows (regressors)
    np.testing.assert_allclose(coefficients[0], intercept, atol=0.05)
    np.testing.assert_allclose(coefficients[1:3].T, gain0, atol=0.05)
    np.testing.assert_allclose(coefficients[3:5].T, gain2, atol=0.05)
    assert np.abs(coefficients[5:]).max() < 0.1               # lags 4..64: not in the model
    origins = np.array([100, 3999, 4000, 6000, 7990])
    forecast = limit_forecasts(x, origins, 4, SPW)
    assert np.isnan(forecast[:2]).all()                      # first half: in-sample
    assert np.isfinite(forecast[2:]).all()
    # one step ahead: the generating model's conditional mean, up to the fit's error
    for row, origin in zip(forecast[2:], origins[2:]):
        expected = intercept + gain0 @ x[origin - 1] + gain2 @ x[origin - 3]
        np.testing.assert_allclose(row[0], expected, atol=0.05)


def test_too_short_a_record_has_no_limit():
    x = ar_record(1200)[0]                    # 600 rows for 67 regressors: fewer than 10 each
    assert fit_limit(x, SPW) is None
    assert np.isnan(limit_forecasts(x, np.array([700, 1000]), 8, SPW)).all()


def test_limit_is_a_row_of_the_study_scored_on_the_second_half():
    x = ar_record(6000, seed=4)[0]
    series = study.Series(label='ar', values=x, names=('a', 'b'), dt=0.25,
                          encounter_period=8.0)
    design = study.StudyDesign(niw=(1,), now=(1, 2), nde=(0,), nts=(0,), samples=40, seed=2,
                               methods=('var', 'limit'), history_waves=16)
    result = study.run_study([series], design, workers=1, progress=False, modal=False)
    bag = result.bags[0]
    scores = bag.scores[('limit', 0, 0, 0)][:, 0]                     # NRMSE (NOW, B, n)
    held_out = bag.origins >= len(x) // 2
    assert held_out.any() and (~held_out).any()
    assert np.isnan(scores[:, ~held_out]).all()
    assert np.isfinite(scores[:, held_out]).all()
    steps = SPW * max(design.now)
    forecast = limit_forecasts(x, bag.origins[held_out], steps, SPW)
    truth = x[bag.origins[held_out, None] + np.arange(steps)]
    mean, scale = x.mean(axis=0), x.std(axis=0)
    error = (forecast[:, :SPW] - truth[:, :SPW]) / scale
    spread = ((truth[:, :SPW] - mean) / scale).std(axis=1)
    expected = np.sqrt((error ** 2).mean(axis=1)) / spread                # NRMSE at NOW 1
    np.testing.assert_allclose(scores[0, held_out], expected, rtol=1e-9)
    summary = study.summarize(result)['bags']['ar']
    rows = summary.get('skill_held_out') or summary['skill_in_sample']
    assert all(row['methods']['limit']['nrmse']['nonfinite'] > 0 for row in rows)
    assert 'auto_vs_limit' not in rows[0]                       # auto was not scored


def test_study_reports_auto_against_the_limit():
    from ship_dmd_forecast.evaluation.summary import limit_ratio
    auto = np.array([1.0, 2.0, 4.0, np.nan])
    limit = np.array([np.nan, 1.0, 2.0, 2.0])
    got = limit_ratio(auto, limit)
    # windows 1 and 2 are held out by the limit and scored by auto: medians 3 / 1.5
    assert got['windows'] == 2
    assert got['ratio'] == pytest.approx(3.0 / 1.5)
    assert limit_ratio(auto, np.full(4, np.nan)) is None
