# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
Cost of the node's per-wave work with ``method: auto``: refit, forecast and interval.

Slides a 64-wave window of a bag by one encounter wave at a time (as the node refits) and
times ``AutoForecaster.refit`` followed by ``forecast`` and ``interval`` over the horizon,
against the fit of the VAR baseline (16 lags x 2, all of the window) on the same windows in
the same run, one BLAS thread. With ``--profile`` prints the cProfile of the refits.

Usage: ``python bench/bench_refit.py [--bag kcs_turning_circle] [--refits 20]
[--tree DIR] [--profile]`` (``--tree``: import ``ship_dmd_forecast`` from another checkout,
for a before/after in turn).
"""
import argparse
import cProfile
import os
import pathlib
import pstats
import sys
import time

os.environ.setdefault('OPENBLAS_NUM_THREADS', '1')
ROOT = pathlib.Path(__file__).resolve().parents[1]


def main():
    """Print the median time per refit + forecast + interval and per VAR fit [ms]."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--bag', default='kcs_turning_circle')
    parser.add_argument('--refits', type=int, default=20)
    parser.add_argument('--tree', type=pathlib.Path, default=None)
    parser.add_argument('--profile', action='store_true')
    args = parser.parse_args()
    if args.tree:
        sys.path.insert(0, str(args.tree.resolve()))
    sys.path.insert(0, str(ROOT / 'bench'))
    import numpy as np
    from bench_auto import load
    import ship_dmd_forecast
    from ship_dmd_forecast.auto import AutoForecaster
    from ship_dmd_forecast.baselines import VAR

    x, dt = load(args.bag)
    spw = 32
    length = 64 * spw + 200
    model = AutoForecaster(samples_per_wave=spw, now=4)
    model.fit(x[:length], dt)
    windows = [x[spw * k:spw * k + length] for k in range(1, args.refits + 1)]

    def refits():
        times = []
        for window in windows:
            start = time.perf_counter()
            model.refit(window, dt)
            model.forecast(model.steps)
            model.interval(model.steps)
            times.append(time.perf_counter() - start)
        return times

    auto = refits()
    var = []
    for window in windows:
        start = time.perf_counter()
        VAR(nts=16, lag_stride=2, ridge=1e-6).fit(window, dt)
        var.append(time.perf_counter() - start)
    print(f'{args.bag}, code from {pathlib.Path(ship_dmd_forecast.__file__).parent}, '
          f'{args.refits} refits of 64 waves')
    print(f'auto refit + forecast + interval: median {1e3 * np.median(auto):.1f} ms; '
          f'VAR fit (baseline): median {1e3 * np.median(var):.1f} ms')
    if args.profile:
        profile = cProfile.Profile()
        profile.runcall(refits)
        pstats.Stats(profile).sort_stats('tottime').print_stats(12)
    return 0


if __name__ == '__main__':
    sys.exit(main())
