# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
Heave compensation at a deck point with the motion forecast (ROS-free).

- :func:`point_vertical_motion`: vertical motion of a deck point from heave, roll, pitch.
- :class:`HeaveCompensator`: the OSQP model-predictive controller of the actuator.
- :mod:`ship_dmd_forecast.control.closed_loop`: the forecast as a preview
  (:func:`point_forecast`, :func:`preview_at`), the closed-loop simulation and its metrics
  (bench and node test).

See docs/control.md.
"""
from ship_dmd_forecast.control.closed_loop import point_forecast, PointForecast, preview_at
from ship_dmd_forecast.control.closed_loop import residual_from_commands, simulate
from ship_dmd_forecast.control.compensator import HeaveCompensator
from ship_dmd_forecast.control.deck import point_sensitivities, point_vertical_motion

__all__ = ['HeaveCompensator', 'point_forecast', 'PointForecast', 'point_sensitivities',
           'point_vertical_motion', 'preview_at', 'residual_from_commands', 'simulate']
