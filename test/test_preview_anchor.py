# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""The preview's anchor: the forecast's own start and the shift toward the measurement."""
import numpy as np
import pytest
from ship_dmd_forecast.control.closed_loop import forecast_start, PointForecast, preview_at

LEADS = np.array([0.0, 0.1, 0.25, 1.0, 3.0, 20.0])


def _forecast(motion, issue, leads):
    return PointForecast(issue, leads, motion(issue + leads))


@pytest.mark.parametrize('age', [0.0, 0.05, 0.3, 0.51, 2.0])
@pytest.mark.parametrize('anchor_s', [0.0, 0.5, 2.0])
def test_an_exact_linear_forecast_is_its_own_preview(age, anchor_s):
    # a linear motion forecast exactly from a grid step after its issue on: the preview is
    # the motion at every target, also before the first sample, and the anchor shifts nothing
    def motion(t):
        return 0.3 - 0.7 * t

    step = 0.513
    forecast = _forecast(motion, 100.0, step * np.arange(1, 130))
    now = 100.0 + age
    preview, _, _ = preview_at(forecast, now, LEADS, motion(now), now, anchor_s)
    np.testing.assert_allclose(preview, motion(now + LEADS), atol=1e-12)


def test_the_start_of_a_parabola_is_exact_on_any_leads():
    def motion(t):
        return 1.0 + 0.4 * (t - 7.0) - 0.25 * (t - 7.0) ** 2

    for leads in (0.513 * np.arange(1, 40), np.r_[0.08, 0.08 + 0.513 * np.arange(1, 40)]):
        assert forecast_start(_forecast(motion, 7.5, leads)) == pytest.approx(motion(7.5))
    # a forecast that starts at its issue is its own start; two samples give the line
    assert forecast_start(_forecast(motion, 7.5, np.arange(0.0, 3.0))) == motion(7.5)
    line = PointForecast(0.0, np.array([1.0, 2.0]), np.array([5.0, 3.0]))
    assert forecast_start(line) == pytest.approx(7.0)


def test_the_start_of_a_sinusoid_is_within_the_parabolas_bound():
    # Lagrange's remainder at lead 0 of the parabola through leads h, 2h, 3h:
    # |f'''| h 2h 3h / 3! <= w^3 h^3 for sin(w t)
    omega, h = 2.0 * np.pi / 16.42, 0.513
    for issue in np.linspace(0.0, 16.42, 23):
        start = forecast_start(_forecast(lambda t: np.sin(omega * t), issue,
                                         h * np.arange(1, 50)))
        assert abs(start - np.sin(omega * issue)) <= (omega * h) ** 3


def test_the_shift_at_a_fresh_forecast_is_the_measurement_minus_the_start():
    def motion(t):
        return np.cos(0.4 * t)

    forecast = _forecast(motion, 50.0, 0.513 * np.arange(1, 130))
    start = forecast_start(forecast)
    raw, _, _ = preview_at(forecast, 50.0, LEADS, 0.0, 50.0, anchor_s=0.0)
    anchored, _, _ = preview_at(forecast, 50.0, LEADS, 0.42, 50.0, anchor_s=2.0)
    np.testing.assert_allclose(anchored - raw, (0.42 - start) * np.exp(-LEADS / 2.0),
                               atol=1e-12)
    assert raw[0] == pytest.approx(start)               # the curve begins at the start
    assert anchored[0] == pytest.approx(0.42)           # and is anchored to the measurement
