# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""Offline statistical study of ADMD forecasting on recorded bags."""
