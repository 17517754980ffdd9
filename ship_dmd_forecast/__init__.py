# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
Augmented dynamic mode decomposition (ADMD) forecasting of ships in waves.

Layout: augmentation, admd and metrics are the ROS-free numerics core;
simulation holds the ship-in-waves simulators; bagio writes and reads the rosbag2
MCAP bags; variables and grid turn sensor messages into the uniform DMD grid;
ros holds the nodes; evaluation the offline statistical study.
"""

__version__ = '0.1.0'
