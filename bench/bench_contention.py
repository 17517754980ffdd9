# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
The node's refit with and without a selection job running in another thread.

The forecaster node (``method: auto``) refits every wave on its executor thread while the
full backtest and the modal table of a selection job run in a worker thread of the same
process. This bench times :meth:`AutoForecaster.refit` plus the forecast on the KCS turning
circle's history (variables and T_e of ``config/kcs.yaml``, 64 waves, one BLAS thread):
first alone, then while a second thread runs :meth:`AutoForecaster.fit` and
:meth:`AutoForecaster.modes` in a loop (the worst case: in the node the job starts after a
refit and is usually done before the next one), for each interpreter switch interval given.
Prints median, 90th percentile and maximum [ms].

Usage: ``python bench/bench_contention.py [--refits 60] [--switch-intervals 0.005 0.0005]``.
"""
import argparse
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
    stop = threading.Event()

    def selection_jobs():
        while not stop.is_set():
            AutoForecaster(samples_per_wave=SAMPLES_PER_WAVE, now=4).fit(history, dt).modes()

    print(f'KCS refit + forecast, {args.refits} refits per case [ms]: median / p90 / max')
    for interval in args.switch_intervals:
        sys.setswitchinterval(interval)
        alone = refit_times(model, series, dt, args.refits // 2)
        stop.clear()
        worker = threading.Thread(target=selection_jobs)
        worker.start()
        try:
            loaded = refit_times(model, series, dt, args.refits)
        finally:
            stop.set()
            worker.join()
        for label, times in (('alone', alone), ('with a selection job', loaded)):
            print(f'switch interval {interval * 1e3:.1f} ms, {label:21s}'
                  f' {np.median(times) * 1e3:6.1f} / {np.percentile(times, 90) * 1e3:6.1f}'
                  f' / {times.max() * 1e3:6.1f}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
