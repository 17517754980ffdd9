# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
Augmented dynamic mode decomposition (ADMD) forecasting of ships in waves.

The public API, for ``import ship_dmd_forecast as sdf``:

- forecasters with ``fit(snapshots, dt)`` / ``forecast(steps)``: :class:`AutoForecaster`
  (the recommended one: backtested selection with calibrated intervals), :class:`ADMD` (the
  paper's method and its options), the baselines :class:`Persistence`,
  :class:`PeriodicPersistence`, :class:`ChannelAR` and :class:`VAR`; :func:`forecast_windows`
  fits ADMD on a batch;
- the paper's metrics, per variable: :func:`nrmse`, :func:`pearson_r`, :func:`aam`,
  :func:`nammae`, :func:`all_metrics`;
- bags: :func:`read_bag` (rosbags), :func:`read_bag_mcap` (mcap) and :func:`resample_bag`
  (a bag on the uniform DMD grid, as the node grids it);
- the forecaster's configuration contract, :mod:`ship_dmd_forecast.config`.

Layout: ``augmentation``, ``admd`` and ``metrics`` are the ROS-free numerics core;
``config`` the parameter contract; ``messages`` and ``variables`` the message contract;
``encounter``, ``grid``, ``skill`` and ``engine`` the online forecaster; ``simulation`` the
ship-in-waves simulators; ``bagio`` the rosbag2 MCAP bags; ``ros`` the nodes;
``evaluation`` the offline statistical study.
"""
from ship_dmd_forecast.admd import ADMD, forecast_windows, Persistence
from ship_dmd_forecast.auto import AutoForecaster
from ship_dmd_forecast.bagio.reader import read_bag, read_bag_mcap
from ship_dmd_forecast.bagio.resample import resample_bag
from ship_dmd_forecast.baselines import ChannelAR, PeriodicPersistence, VAR
from ship_dmd_forecast.metrics import aam, all_metrics, nammae, nrmse, pearson_r

__version__ = '0.1.0'

__all__ = [
    'AutoForecaster', 'ADMD', 'forecast_windows',
    'Persistence', 'PeriodicPersistence', 'ChannelAR', 'VAR',
    'nrmse', 'pearson_r', 'aam', 'nammae', 'all_metrics',
    'read_bag', 'read_bag_mcap', 'resample_bag',
]
