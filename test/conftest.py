# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""Shared test configuration: keep any DDS traffic on this machine; load the benches."""
import importlib.util
import os
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

# Tests that create rclpy contexts must never discover beyond loopback (see README).
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
if os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] != 'LOCALHOST':
    raise RuntimeError('tests require ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST')
os.environ.setdefault('ROS_DOMAIN_ID', str(os.getpid() % 100 + 1))


@pytest.fixture(scope='session')
def load_bench():
    """Return ``load(name)``: ``bench/<name>.py`` as a module (the benches are no package)."""
    def load(name):
        spec = importlib.util.spec_from_file_location(name, ROOT / 'bench' / f'{name}.py')
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        return module
    return load
