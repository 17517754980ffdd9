# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""Ship-in-waves simulators that stand in for the paper's CFD and EFD series."""
