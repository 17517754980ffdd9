# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
Benchmark of the default study against the same work done window by window with PyDMD.

1. Reads a bag onto the grid (timed separately) and runs, with the batched core and a local
   process pool exactly as ``evaluate`` does: the ADMD grid alone (full factorial NIW
   {1,2,4,8} x NOW {1,2,4} x NDE {0..4} x NTS {0,2,4,8,16}, 1001 windows, with the Hankel
   and persistence baselines, cross-correlations and modal analysis; ``--methods admd
   hankel persistence``), then the whole default study (adding the long-history baselines
   and ``auto``). The difference is what those methods cost.
2. Baseline, in the same run: PyDMD fitting the same setups window by window. NDE = 0 setups
   use ``HankelDMD(d=NTS+1, svd_rank=-1, exact=True, opt=-1)`` (``DMD`` for NTS = 0). PyDMD
   has no derivative augmentation, so for NDE > 0 its ``DMD`` is fed the augmented matrices
   the core builds (standardised variables, backward-difference derivative rows scaled by
   their RMS, shift rows: :func:`ship_dmd_forecast.augmentation.augment`), i.e. the paper's
   full augmented regression. Each PyDMD call standardises, fits, forecasts ``32 max(NOW)``
   steps and scores every NOW with the same metrics. PyDMD is timed on ``--subset`` windows
   per setup, with the same single BLAS thread as the study, and the median per setup
   (robust to a busy machine; it lowers PyDMD's estimate) is extrapolated to the study's
   window count. Setups that the study fits once (:func:`study.fit_key`) are each timed
   for PyDMD, which fits each. Ours also includes the cross-correlations, the persistence
   baseline and the modal analysis, which the PyDMD estimate leaves out.

Printed: our wall times (ADMD grid, whole study), PyDMD's extrapolated serial time for the
grid, and the ratios of PyDMD serial and PyDMD ideally parallelised over the same number of
processes to our ADMD grid. ``--grid-only`` skips the whole-study run.

Usage: ``make bench-study`` or ``python bench/bench_study.py [--bag ...] [--config ...]``.
"""
import argparse
import os
import pathlib
import time
import warnings

import numpy as np

from ship_dmd_forecast import evaluation as study
from ship_dmd_forecast.augmentation import augment, history_length
from ship_dmd_forecast.evaluation import cli
from ship_dmd_forecast.metrics import all_metrics

ROOT = pathlib.Path(__file__).resolve().parents[1]
#: The ADMD grid with the baselines that need no long history (the paper's study).
GRID_METHODS = (study.DMD, study.HANKEL, study.PERSISTENCE)


def pydmd_window(window, dt, nde, nts, steps, spw, nows, mean, scale, truth):
    """Fit, forecast and score one window with PyDMD; return the metric dicts."""
    from pydmd import DMD, HankelDMD
    history = history_length(nde, nts)
    training = window[history:]
    mu, sd = training.mean(axis=0), training.std(axis=0)
    sd = np.where(sd > 0, sd, 1.0)
    z = (window - mu) / sd
    n = window.shape[1]
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')
        if nde == 0:
            model = DMD(svd_rank=-1, exact=True, opt=-1) if nts == 0 else \
                HankelDMD(svd_rank=-1, exact=True, opt=-1, d=nts + 1)
            model.fit(z.T)
            model.dmd_time['tend'] += steps * model.dmd_time['dt']
            forecast = model.reconstructed_data.real.T[-steps:]
        else:
            state = augment(z, dt, nde, nts)                     # (m, N), the core's rows
            derivatives = state[:, n:n * (nde + 1)]
            rms = np.sqrt(np.mean(derivatives ** 2, axis=0))
            state[:, n:n * (nde + 1)] = derivatives / np.where(rms > 0, rms, 1.0)
            model = DMD(svd_rank=-1, exact=True, opt=-1)
            model.fit(state.T)
            model.dmd_time['tend'] += steps * model.dmd_time['dt']
            forecast = model.reconstructed_data.real.T[-steps:, :n]
    forecast = forecast * sd + mu
    zf, zt = (forecast - mean) / scale, (truth - mean) / scale
    return [all_metrics(zf[:spw * now], zt[:spw * now]) for now in nows]


def time_pydmd(series, bag, design, niw, nde, nts, subset, spw, steps):
    """Median time [s] of :func:`pydmd_window` over the first ``subset`` study windows."""
    length = spw * niw + history_length(nde, nts)
    times = []
    for window in range(subset):
        origin = bag.origins[window]
        past = series.values[origin - length:origin]
        truth = series.values[origin:origin + steps]
        start = time.perf_counter()
        pydmd_window(past, series.dt, nde, nts, steps, spw, design.now, bag.mean, bag.scale,
                     truth)
        times.append(time.perf_counter() - start)
    return float(np.median(times))


def main():
    """Run the benchmark."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[1])
    parser.add_argument('--bag', default=str(ROOT / 'bags' / '5415m_course_keeping'))
    parser.add_argument('--config', default=str(ROOT / 'config' / '5415m.yaml'))
    parser.add_argument('--samples', type=int, default=study.DEFAULT_SAMPLES)
    parser.add_argument('--subset', type=int, default=8,
                        help='PyDMD windows timed per setup (default 8)')
    parser.add_argument('--workers', type=int, default=os.cpu_count() or 1)
    parser.add_argument('--grid-only', action='store_true',
                        help='time the ADMD grid only, not the whole default study')
    args = parser.parse_args()

    start = time.perf_counter()
    series = cli.load_bag(args.bag, cli.read_config(args.config))
    read_s = time.perf_counter() - start
    design = study.StudyDesign(samples=args.samples, seed=0)
    print(f'load average at start: {os.getloadavg()[0]:.2f} (2 cores shared)')
    print(f'bag {series.label}: {series.values.shape[0]} grid samples x '
          f'{series.values.shape[1]} variables, read in {read_s:.1f} s')
    print(f'design: {len(design.setups)} (NIW, NDE, NTS) fits x {design.samples} windows, '
          f'NOW {list(design.now)}, workers {args.workers}')

    grid = study.StudyDesign(samples=args.samples, seed=0,
                             methods=GRID_METHODS)
    start = time.perf_counter()
    result = study.run_study([series], grid, workers=args.workers, progress=False)
    ours_s = time.perf_counter() - start
    print(f'ours: ADMD grid (+ Hankel, persistence, xcorr, modal) {ours_s:.1f} s wall '
          f'(batched numpy, {args.workers} processes)', flush=True)
    if not args.grid_only:
        start = time.perf_counter()
        study.run_study([series], design, workers=args.workers, progress=False)
        whole_s = time.perf_counter() - start
        print(f'ours: whole default study {whole_s:.1f} s wall; the long-history baselines '
              f'and auto {whole_s - ours_s:.1f} s of it', flush=True)

    bag = result.bags[0]
    spw, steps = design.samples_per_wave, design.samples_per_wave * max(design.now)
    per_setup = {}
    with study.single_blas_thread():          # the same BLAS threading as the study
        for niw, nde, nts in design.setups:
            per_setup[(niw, nde, nts)] = time_pydmd(series, bag, design, niw, nde, nts,
                                                    args.subset, spw, steps)
    # the Hankel baseline is the (NDE 0, NTS 16) cell; persistence costs nothing comparable
    pydmd_s = sum(per_setup.values()) * design.samples
    worst = max(per_setup, key=per_setup.get)
    median_ms = 1e3 * np.median(list(per_setup.values()))
    print(f'PyDMD: {args.subset} windows per setup, median {median_ms:.1f} ms per window and '
          f'setup (slowest {worst}: {1e3 * per_setup[worst]:.1f} ms)')
    print(f'PyDMD: extrapolated serial time for the same study {pydmd_s:.0f} s '
          f'({pydmd_s / 60:.1f} min)')
    print(f'load average at end: {os.getloadavg()[0]:.2f}')
    print(f'ratio PyDMD serial / our ADMD grid: {pydmd_s / ours_s:.1f}x')
    print(f'ratio PyDMD on {args.workers} processes (ideal scaling) / our ADMD grid: '
          f'{pydmd_s / args.workers / ours_s:.1f}x')


if __name__ == '__main__':
    main()
