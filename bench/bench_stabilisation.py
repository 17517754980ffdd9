# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
ADMD options (stabilisation, rank truncation, ridge, shift stride) on held-out bag windows.

For every bag, ``--windows`` forecast origins are drawn at random (``--seed``) once; every
setup and every option forecasts from the same origins, so the columns are paired. A
window is the ``32 NIW`` training samples plus the setup's history before the origin; its
truth is the ``32 NOW`` samples after it, never seen by the fit. The score is
:func:`ship_dmd_forecast.metrics.nrmse` averaged over the variables, and the table gives its
median over the windows at NOW = 1, 2 and 4 waves, the fraction of windows whose NOW = 4
error exceeds 2 (a forecast twice as far off as the truth's own spread: a blow-up), and the
fit + forecast time per window of the batched core.

Setups ``(NIW, NDE, NTS[, stride])``: the paper's best 5415M setup (8, 2, 2), the KCS
configuration's (8, 4, 2), the pure-delay (8, 0, 16) and a long-memory delay model,
``NTS 16`` with a shift stride of 2 samples on 32 training waves.

Usage: ``python bench/bench_stabilisation.py [--windows 200] [--seed 0]``.
"""
import argparse
import os
import pathlib
import time

# One BLAS thread: small matrices, and threads only contend on a shared machine.
os.environ.setdefault('OPENBLAS_NUM_THREADS', '1')

import numpy as np  # noqa: E402  (after the thread setting)

from ship_dmd_forecast.admd import forecast_windows  # noqa: E402, I100
from ship_dmd_forecast.augmentation import history_length  # noqa: E402
from ship_dmd_forecast.metrics import nrmse  # noqa: E402

try:
    from ship_dmd_forecast.evaluation.cli import load_bag, read_config  # noqa: E402
except ImportError:     # the bag readers may live in the bagio package
    from ship_dmd_forecast.bagio import load_bag, read_config  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[1]
BAGS = (('bags/5415m_course_keeping', 'config/5415m.yaml'),
        ('bags/5415m_course_keeping_noisy', 'config/5415m.yaml'),
        ('bags/kcs_turning_circle', 'config/kcs.yaml'))
#: (NIW, NDE, NTS, shift stride [samples])
SETUPS = ((8, 2, 2, 1), (8, 4, 2, 1), (8, 0, 16, 1), (32, 0, 16, 2))
#: (label, keyword options of forecast_windows)
OPTIONS = (
    ('paper', {}),
    ('none', {'stabilize': False}),
    ('clip', {'stabilize': 'clip'}),
    ('paper, rank optimal', {'rank': 'optimal'}),
    ('paper, rank 0.999', {'rank': 0.999}),
    ('paper, ridge 1e-6', {'ridge': 1e-6}),
    ('paper, ridge 1e-4', {'ridge': 1e-4}),
    ('clip, rank optimal', {'stabilize': 'clip', 'rank': 'optimal'}),
    ('clip, ridge 1e-6', {'stabilize': 'clip', 'ridge': 1e-6}),
)
NOWS = (1, 2, 4)
SAMPLES_PER_WAVE = 32
#: NRMSE at NOW = 4 above which a window counts as a blow-up.
BLOW_UP_NRMSE = 2.0


def origins_for(length, count, seed):
    """Return ``count`` random forecast origins [samples] that fit every setup and horizon."""
    before = max(SAMPLES_PER_WAVE * niw + history_length(nde, nts, stride)
                 for niw, nde, nts, stride in SETUPS)
    after = SAMPLES_PER_WAVE * max(NOWS)
    if length < before + after + 1:
        raise ValueError(f'record of {length} samples is too short for {before} + {after}')
    return np.random.default_rng(seed).integers(before, length - after + 1, count)


def score(forecast, truth):
    """Return the per-window variable-averaged NRMSE at every NOW, shape (len(NOWS), B)."""
    return np.array([nrmse(forecast[:, :SAMPLES_PER_WAVE * now],
                           truth[:, :SAMPLES_PER_WAVE * now]).mean(axis=-1) for now in NOWS])


def main():
    """Run every option on every setup and bag, and print one markdown table per bag."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[1])
    parser.add_argument('--windows', type=int, default=200, help='forecast origins per bag')
    parser.add_argument('--seed', type=int, default=0, help='seed of the origins')
    args = parser.parse_args()
    steps = SAMPLES_PER_WAVE * max(NOWS)
    for bag, config_path in BAGS:
        config = read_config(ROOT / config_path)
        series = load_bag(ROOT / bag, config)
        values = np.asarray(series.values, dtype=float)
        origins = origins_for(values.shape[0], args.windows, args.seed)
        truth = np.stack([values[t:t + steps] for t in origins])
        print(f'\n### {pathlib.Path(bag).name}: {values.shape[1]} variables, dt '
              f'{series.dt:.4g} s, {len(origins)} windows, seed {args.seed}\n')
        print('| setup (NIW,NDE,NTS,stride) | option | NOW 1 | NOW 2 | NOW 4 | '
              f'P(NOW 4 > {BLOW_UP_NRMSE:g}) | ms/window |')
        print('|---|---|---|---|---|---|---|')
        for niw, nde, nts, stride in SETUPS:
            length = SAMPLES_PER_WAVE * niw + history_length(nde, nts, stride)
            windows = np.stack([values[t - length:t] for t in origins])
            for label, options in OPTIONS:
                start = time.perf_counter()
                forecast = forecast_windows(windows, series.dt, steps, nde, nts,
                                            shift_stride=stride, **options)
                elapsed = (time.perf_counter() - start) / len(origins)
                errors = score(forecast, truth)
                medians = ' | '.join(f'{m:.3f}' for m in np.median(errors, axis=1))
                blow_ups = np.mean(~(errors[-1] <= BLOW_UP_NRMSE))
                print(f'| ({niw},{nde},{nts},{stride}) | {label} | {medians} | '
                      f'{blow_ups:.2f} | {elapsed * 1e3:.1f} |', flush=True)


if __name__ == '__main__':
    main()
