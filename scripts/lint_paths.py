# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""Run ament_flake8 and ament_pep257 on the given paths (the checks of the linter tests)."""
import sys

from ament_flake8.main import main_with_errors
from ament_pep257.main import main as pep257_main

if __name__ == '__main__':
    paths = sys.argv[1:] or ['.']
    flake8_rc, errors = main_with_errors(argv=paths)
    pep257_rc = pep257_main(argv=paths)
    sys.exit(flake8_rc or pep257_rc)
