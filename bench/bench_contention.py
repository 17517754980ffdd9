# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
The node's refit with and without a selection job running in another thread or process.

The forecaster node (``method: auto``) refits every wave on its executor thread while the
full backtest and the modal table of a selection job run in a worker process (the node's
default in :class:`ship_dmd_forecast.engine.ForecastEngine`; a worker thread before).
This bench times :meth:`AutoForecaster.refit` plus the forecast on the KCS turning circle's
history (variables and T_e of ``config/kcs.yaml``, 64 waves, one BLAS thread): alone, then
while a worker thread, then a worker process, runs :meth:`AutoForecaster.fit` and
:meth:`AutoForecaster.modes` in a loop (the worst case: in the node a job starts after a
refit and is usually done before the next one), for each interpreter switch interval given.
Prints median, 90th and 99th percentiles and maximum [ms].

Usage: ``python bench/bench_contention.py [--refits 60] [--switch-intervals 0.005 0.0005]``.
"""
import argparse
import multiprocessing
import os
import pathlib
import sys
import threading
import time

# One BLAS thread, as in the node.
os.environ.setdefault('OPENBLAS_NUM_THREADS', '1')

import numpy as np  # noqa: E402  (after the thread setting)
from ship_dmd_forecast.auto import AutoForecaster  # noqa: E402
from ship_dmd_forecast.bagio.resample import resample_bag  # noqa: E402
import yaml  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[1]
SAMPLES_PER_WAVE = 32
HISTORY_WAVES = 66
#: Wait for a worker process's imports before timing [s].
PROCESS_START_S = 3.0


def refit_times(model, series, dt, count, pause_s=0.02):
    """Return ``count`` wall times [s] of refit + forecast on windows sliding by one row."""
    length = HISTORY_WAVES * SAMPLES_PER_WAVE
    times = []
    for k in range(count):
        start = time.perf_counter()
        model.refit(series[k:k + length], dt)
        model.forecast(4 * SAMPLES_PER_WAVE)
        times.append(time.perf_counter() - start)
        time.sleep(pause_s)
    return np.array(times)


def selection_jobs(history, dt, stop):
    """Run full backtests and modal tables on ``history`` until ``stop`` is set."""
    while not stop.is_set():
        AutoForecaster(samples_per_wave=SAMPLES_PER_WAVE, now=4).fit(history, dt).modes()


def main():
    """Print refit times alone and against a selection job, per switch interval."""
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--refits', type=int, default=60)
    parser.add_argument('--switch-intervals', type=float, nargs='+', default=[0.005, 0.0005])
    args = parser.parse_args()
    case = yaml.safe_load((ROOT / 'config' / 'kcs.yaml').read_text(encoding='utf-8'))
    case = case['forecaster']['ros__parameters']
    dt = case['encounter_period'] / SAMPLES_PER_WAVE
    series = resample_bag(ROOT / 'bags' / 'kcs_turning_circle', case['variables'],
                          samples_per_wave=SAMPLES_PER_WAVE,
                          encounter_period_s=case['encounter_period'],
                          max_gap_s=case['max_gap_s']).values
    series = series[:HISTORY_WAVES * SAMPLES_PER_WAVE + args.refits]
    history = series[:HISTORY_WAVES * SAMPLES_PER_WAVE]
    model = AutoForecaster(samples_per_wave=SAMPLES_PER_WAVE, now=4).fit(history, dt)
    print(f'KCS refit + forecast, {args.refits} refits per case [ms]: '
          'median / p90 / p99 / max')
    spawn = multiprocessing.get_context('spawn')
    for interval in args.switch_intervals:
        sys.setswitchinterval(interval)
        rows = [('alone', refit_times(model, series, dt, args.refits))]
        for label, event, start, worker_class in (
                ('beside a thread', threading.Event, 0.0, threading.Thread),
                ('beside a process', spawn.Event, PROCESS_START_S, spawn.Process)):
            stop = event()
            worker = worker_class(target=selection_jobs, args=(history, dt, stop))
            worker.start()
            try:
                time.sleep(start)                   # a process's imports are not contention
                rows.append((label, refit_times(model, series, dt, args.refits)))
            finally:
                stop.set()
                worker.join()
        for label, times in rows:
            print(f'switch interval {interval * 1e3:.1f} ms, {label:17s}'
                  f' {np.median(times) * 1e3:6.1f} / {np.percentile(times, 90) * 1e3:6.1f}'
                  f' / {np.percentile(times, 99) * 1e3:6.1f} / {times.max() * 1e3:6.1f}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
