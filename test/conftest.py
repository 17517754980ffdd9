# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""Shared test configuration: keep any DDS traffic on this machine; load the benches."""
import importlib.util
import os
from pathlib import Path
from unittest import mock

import pytest

ROOT = Path(__file__).resolve().parents[1]

# Tests that create rclpy contexts must never discover beyond loopback (see README).
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
if os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] != 'LOCALHOST':
    raise RuntimeError('tests require ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST')
os.environ.setdefault('ROS_DOMAIN_ID', str(os.getpid() % 100 + 1))


@pytest.fixture(scope='session')
def load_bench():
    """
    Return ``load(name)``: ``bench/<name>.py`` as a module (the benches are no package).

    A bench sets ``OPENBLAS_NUM_THREADS`` for its own process on import; the environment is
    restored, else the workers of later tests inherit it and no longer compute as the test
    process does (the evaluation's worker-independence tests).
    """
    def load(name):
        spec = importlib.util.spec_from_file_location(name, ROOT / 'bench' / f'{name}.py')
        module = importlib.util.module_from_spec(spec)
        with mock.patch.dict(os.environ):
            spec.loader.exec_module(module)
        return module
    return load
