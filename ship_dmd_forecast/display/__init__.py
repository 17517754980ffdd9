# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
The bridge display, ROS-free: the page's state, its HTTP server and a headless-browser driver.

:mod:`.state` keeps what the page shows, :mod:`.server` serves it (``assets/`` holds the page),
:mod:`.browser` drives headless Chromium for the tests, the bench and the docs' screenshot.
The ROS node is :mod:`ship_dmd_forecast.ros.bridge_display` (docs/bridge_display.md).
"""
from ship_dmd_forecast.display.server import DisplayServer
from ship_dmd_forecast.display.state import DisplayState

__all__ = ['DisplayServer', 'DisplayState']
