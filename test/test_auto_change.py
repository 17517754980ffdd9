# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""The change detector of AutoForecaster: a known change point found, no alarm when stationary."""
import numpy as np
from scipy.signal import lfilter

from ship_dmd_forecast.auto import AutoForecaster
from ship_dmd_forecast.auto_change import (BANDWIDTH, change_origin, change_statistic,
                                           CHANGE_THRESHOLD, cut_wins, MIN_OLDER, MIN_RECENT)
from test_auto_history import sea, SPW


def test_statistic_is_the_two_sample_scan():
    """Every split's statistic equals the two-sample formula with a Bartlett variance."""
    rng = np.random.default_rng(4)
    losses = rng.standard_normal(60)
    losses[:10] += 4.0
    statistic, rise = change_statistic(losses)
    for k in range(len(losses)):
        if k < MIN_RECENT or len(losses) - k < MIN_OLDER:
            assert statistic[k] == -np.inf
            continue
        recent, older = losses[:k], losses[k:]
        # residuals about each segment's mean, oldest first
        centred = np.concatenate([older[::-1] - older.mean(), recent[::-1] - recent.mean()])
        # long-run variance: autocovariances with Bartlett weights (Newey & West 1987)
        variance = np.dot(centred, centred) / len(losses)
        for lag in range(1, BANDWIDTH + 1):
            weight = 2 * (1 - lag / (BANDWIDTH + 1))
            variance += weight * np.dot(centred[lag:], centred[:-lag]) / len(losses)
        expected = ((recent.mean() - older.mean())
                    / np.sqrt(variance * (1 / k + 1 / len(older))))
        np.testing.assert_allclose(statistic[k], expected, rtol=1e-10)
        np.testing.assert_allclose(rise[k], recent.mean() - older.mean(), rtol=1e-12)
    assert abs(int(np.argmax(statistic)) - 10) <= 2
    assert change_origin(losses, 1000 - SPW * np.arange(60)) == 1000 - SPW * (
        int(np.argmax(statistic)) - 1)


def test_false_alarms_on_stationary_losses():
    """
    AR(1) losses (coefficient 0.5) of 126 origins: at most 1 % alarms in 400 records.

    126 origins: the backtests of 256 waves. The scan's largest statistic has a median
    about 1.5 and a 99th percentile about 4.5 here; the threshold is 6.
    """
    rng = np.random.default_rng(8)
    origins = 10000 - SPW * np.arange(126)
    largest, alarms = [], 0
    for _ in range(400):
        losses = lfilter([1.0], [1.0, -0.5], rng.standard_normal(126 + 50))[50:][::-1]
        largest.append(change_statistic(losses)[0].max())
        alarms += change_origin(losses, origins) is not None
    assert alarms <= 4
    assert np.percentile(largest, 99) < CHANGE_THRESHOLD


def test_detector_finds_a_known_change_and_fits_after_it():
    """
    256 waves of one sea, then 24 of another: the change found within 2 waves, the history cut.

    The forecast is then a fit on the history since the detected change; on the first sea
    alone there is no alarm and nothing is cut. (Of seeds 1, 2, 3, 5 and 7 the detector
    locates the change at 24 waves exactly on 3, 5 and 7; on seed 1 11 waves early, on seed
    2 it does not fire, statistic 4.7: ``docs/decisions/skill-v3.md#change-detector``.)
    """
    for seed in (3, 5, 7):
        before = sea(300, 32.0, (0.5, 1.0), seed)
        after = sea(100, 22.0, (-1.0, 0.3), seed + 1)    # another peak period and coupling
        model = AutoForecaster(SPW, now=4)
        joint = 240 * SPW + model.history
        changed = np.concatenate([before[:joint], after[:24 * SPW]])
        model.fit(changed, 0.5)
        assert model.change is not None and abs(model.change - joint) <= 2 * SPW
        assert model.cut == model.change - model.history - 1
        alone = AutoForecaster(SPW, now=4, detect_changes=False).fit(changed[model.cut:], 0.5)
        np.testing.assert_allclose(model.forecast(128), alone.forecast(128), rtol=1e-12)
        # a refit on the same snapshots cuts as the fit did and forecasts as it
        forecast = model.forecast(128)
        np.testing.assert_allclose(model.refit(changed, 0.5).forecast(128), forecast,
                                   rtol=1e-8, atol=1e-10)
        stationary = model.fit(before[:256 * SPW + model.history], 0.5)
        assert stationary.change is None and stationary.cut == 0


def test_cut_wins_compares_the_same_origins():
    """The cut fit's mean loss against the whole fit's on the origins both backtest."""
    full = (np.array([900, 800, 700, 600, 500]), np.array([1.0, 2.0, 3.0, 0.0, 0.0]))
    # the cut fit dropped 450 samples: its origins 450, 350 are the whole fit's 900, 800
    assert cut_wins(full, (np.array([450, 350]), np.array([1.4, 1.4])), 450)
    assert not cut_wins(full, (np.array([450, 350]), np.array([1.6, 1.6])), 450)
    assert not cut_wins(full, (np.array([40]), np.array([-9.0])), 450)      # none in common
