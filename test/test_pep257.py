# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""ament_pep257 docstring conventions over the package and its tests."""
from ament_pep257.main import main
import pytest


@pytest.mark.linter
@pytest.mark.pep257
def test_pep257():
    rc = main(argv=['ship_dmd_forecast', 'test', 'bench', 'examples', 'scripts'])
    assert rc == 0, 'Found code style errors / warnings'
