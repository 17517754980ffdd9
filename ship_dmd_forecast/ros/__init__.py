# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""ROS 2 nodes: the forecaster, bag replay, recording and an MPC-side example."""
