# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""Shared test configuration: keep any DDS traffic on this machine."""
import os

# Tests that create rclpy contexts must never discover beyond loopback (see README).
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
if os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] != 'LOCALHOST':
    raise RuntimeError('tests require ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST')
os.environ.setdefault('ROS_DOMAIN_ID', str(os.getpid() % 100 + 1))
