# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
Fit + 128-step forecast per window: ship_dmd_forecast.ADMD against PyDMD in the same run.

PyDMD has no derivative augmentation, so for NDE > 0 it runs the pure-delay model with
``max(NTS, NDE + 1)`` shifts, which gives the same forecast (the structural identity of
:mod:`ship_dmd_forecast.admd`; the printed ``max rel diff`` checks it on every setup).
Both get the same standardised windows and unstabilised eigenvalues, so they do the same
work. Prints medians per call and the ratio; ``--profile`` adds where ADMD's time goes.

Usage: ``python bench/bench_admd.py [--windows 60] [--profile]``.
"""
import argparse
import cProfile
import os
import pstats
import statistics
import time
import warnings

# One BLAS thread for both libraries: small matrices, and threads only contend on 2 cores.
os.environ.setdefault('OPENBLAS_NUM_THREADS', '1')

import numpy as np  # noqa: E402  (after the thread setting)

from ship_dmd_forecast.admd import ADMD, forecast_windows  # noqa: E402, I100

SETUPS = ((8, 0, 0), (8, 2, 2), (8, 4, 2), (4, 0, 8), (8, 0, 16))   # (NIW, NDE, NTS)
SAMPLES_PER_WAVE = 32
STEPS = 128
DT = 0.5


def ship_like_series(length, n, seed):
    """Return noisy, weakly nonlinear multi-frequency signals (length, n)."""
    rng = np.random.default_rng(seed)
    t = np.arange(length) * DT
    columns = []
    for i in range(n):
        base = sum(rng.uniform(0.2, 1.0) * np.sin(w * t + rng.uniform(0, 2 * np.pi))
                   for w in (0.39, 0.42, 0.25, 1.1))
        columns.append(base + 0.1 * base ** 2 + 0.05 * rng.standard_normal(length))
    return np.column_stack(columns)


def windows_of(series, niw, nde, nts, count, seed):
    """Draw ``count`` random windows of NIW waves plus the augmentation history."""
    length = SAMPLES_PER_WAVE * niw + max(nts, nde + 1 if nde > 0 else 0)
    starts = np.random.default_rng(seed).integers(0, series.shape[0] - length, count)
    return np.stack([series[s:s + length] for s in starts])


def time_calls(function, windows):
    """Return per-call wall times [s] and the results of ``function`` on every window."""
    function(windows[0])
    times, results = [], []
    for window in windows:
        start = time.perf_counter()
        results.append(function(window))
        times.append(time.perf_counter() - start)
    return times, results


def admd_call(nde, nts):
    """Return one ADMD fit + forecast per window, configured once."""
    model = ADMD(nde=nde, nts=nts, stabilize=False)
    return lambda window: model.fit(window, DT).forecast(STEPS)


def pydmd_call(nde, nts):
    """Return a PyDMD HankelDMD call doing the same work on the same standardised window."""
    from pydmd import DMD, HankelDMD
    history = max(nts, nde + 1 if nde > 0 else 0)

    def call(window):
        mean = window[history:].mean(axis=0)
        scale = window[history:].std(axis=0)
        if history == 0:
            model = DMD(svd_rank=-1, exact=True, opt=-1)
        else:
            model = HankelDMD(svd_rank=-1, exact=True, opt=-1, d=history + 1)
        with warnings.catch_warnings():
            warnings.simplefilter('ignore')
            model.fit(((window - mean) / scale).T)
            model.dmd_time['tend'] += STEPS * model.dmd_time['dt']
            return model.reconstructed_data.real.T[-STEPS:] * scale + mean
    return call


def main():
    """Run the benchmark and print one line per setup."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[1])
    parser.add_argument('--windows', type=int, default=60, help='windows per setup')
    parser.add_argument('--profile', action='store_true', help='profile ADMD (8, 2, 2), n = 7')
    args = parser.parse_args()
    print(f'{"n":>3} {"NIW":>3} {"NDE":>3} {"NTS":>3} {"ADMD us":>9} {"batch us":>9} '
          f'{"PyDMD us":>9} {"ratio":>6} {"max rel diff":>12}')
    for n in (7, 11):
        series = ship_like_series(6000, n, seed=n)
        for niw, nde, nts in SETUPS:
            windows = windows_of(series, niw, nde, nts, args.windows, seed=niw + nde + nts)
            ours_t, ours = time_calls(admd_call(nde, nts), windows)
            theirs_t, theirs = time_calls(pydmd_call(nde, nts), windows)
            start = time.perf_counter()
            forecast_windows(windows, DT, STEPS, nde, nts, stabilize=False)
            batch = (time.perf_counter() - start) / len(windows)
            diff = max(np.abs(a - b).max() / np.abs(b).max() for a, b in zip(ours, theirs))
            ours_median = statistics.median(ours_t)
            theirs_median = statistics.median(theirs_t)
            print(f'{n:>3} {niw:>3} {nde:>3} {nts:>3} {ours_median * 1e6:>9.0f} '
                  f'{batch * 1e6:>9.0f} {theirs_median * 1e6:>9.0f} '
                  f'{theirs_median / ours_median:>6.1f} {diff:>12.1e}', flush=True)
    if args.profile:
        # LAPACK floor: the eigendecomposition alone of the (8, 2, 2), n = 7 operator (28 x 28)
        operators = np.random.default_rng(0).standard_normal((200, 28, 28))
        eig_times, _ = time_calls(np.linalg.eig, operators)
        print(f'np.linalg.eig of a 28 x 28 matrix alone: '
              f'{statistics.median(eig_times) * 1e6:.0f} us (median)')
        windows = windows_of(ship_like_series(6000, 7, 7), 8, 2, 2, 400, 1)
        call = admd_call(2, 2)
        profiler = cProfile.Profile()
        profiler.enable()
        for window in windows:
            call(window)
        profiler.disable()
        pstats.Stats(profiler).sort_stats('tottime').print_stats(12)


if __name__ == '__main__':
    main()
