# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
AutoForecaster against the baselines on the committed bags, same random windows for all.

Every window has 64 waves of history (plus the lag history of each method) before a random
origin and is scored on the 4 waves after it. Prints, per bag and method, the median over
windows of the NRMSE averaged over variables at NOW = 1, 2, 4 waves; for AutoForecaster the
empirical coverage and mean half-width (in units of the variable's standard deviation over
the whole bag) of its 90 % intervals per NOW; the fraction of windows where it beats the
VAR baseline and the paired Wilcoxon p-value; and the median fit and refit times of
AutoForecaster and the fit time of the VAR baseline measured in the same run (one BLAS
thread).

Usage: ``python bench/bench_auto.py [--windows 40] [--seed 1] [--bags NAME ...]
[--bag-root DIR]`` (default bags: the clean and noisy 5415M and the KCS turning circle; the
short-crested 5415M, ``kcs_basin`` and ``kcs_irregular`` bags can be chosen too).
"""
import argparse
import os
import pathlib
import time

# One BLAS thread, as in the node: small matrices, and threads only contend on 2 cores.
os.environ.setdefault('OPENBLAS_NUM_THREADS', '1')

import numpy as np  # noqa: E402  (after the thread setting)
from scipy.stats import wilcoxon  # noqa: E402

from ship_dmd_forecast.admd import ADMD  # noqa: E402, I100
from ship_dmd_forecast.auto import AutoForecaster  # noqa: E402
from ship_dmd_forecast.baselines import ChannelAR, PeriodicPersistence, VAR  # noqa: E402
from ship_dmd_forecast.metrics import nrmse  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[1]
#: Bag, configuration and the paper's best fixed setup (NIW, NDE, NTS) for NOW = 4.
BAGS = {'5415m_course_keeping': ('5415m', (8, 2, 2)),
        '5415m_course_keeping_noisy': ('5415m', (8, 2, 2)),
        'kcs_turning_circle': ('kcs', (8, 4, 2)),
        '5415m_short_crested': ('5415m', (8, 2, 2)),
        'kcs_basin': ('kcs', (8, 4, 2)),
        'kcs_irregular': ('kcs', (8, 4, 2))}
#: Bags run without ``--bags``.
DEFAULT_BAGS = ('5415m_course_keeping', '5415m_course_keeping_noisy', 'kcs_turning_circle')
SAMPLES_PER_WAVE = 32
HISTORY_WAVES = 64
NOWS = (1, 2, 4)
LEVEL = 0.9


def load(name, root=None):
    """Return the grid values (T, n) and step [s] of a bag (default: the committed one)."""
    try:
        from ship_dmd_forecast.evaluation.cli import load_bag, read_config
    except ImportError:
        from ship_dmd_forecast.bagio import load_bag, read_config
    config_name, _ = BAGS[name]
    config = read_config(ROOT / 'config' / f'{config_name}.yaml')
    series = load_bag(pathlib.Path(root or ROOT / 'bags') / name, config)
    return np.asarray(series.values, dtype=float), float(series.dt)


class WindowMean:
    """The mean of the whole history window, held."""

    def fit(self, snapshots, dt):
        """Remember the mean of ``snapshots`` (T, n)."""
        self._mean = np.asarray(snapshots, dtype=float).mean(axis=0)
        return self

    def forecast(self, steps):
        """Return the mean repeated, (steps, n)."""
        return np.tile(self._mean, (steps, 1))


class Paper:
    """The paper's best fixed setup: ADMD on the last NIW waves of the window."""

    def __init__(self, niw, nde, nts):
        self.model = ADMD(nde=nde, nts=nts)
        self.length = niw * SAMPLES_PER_WAVE + self.model.history

    def fit(self, snapshots, dt):
        """Fit ADMD on the last ``NIW`` waves."""
        self.model.fit(snapshots[-self.length:], dt)
        return self

    def forecast(self, steps):
        """Forecast ``steps`` samples."""
        return self.model.forecast(steps)


def methods(paper_setup):
    """Return the compared forecasters by name."""
    niw, nde, nts = paper_setup
    return {f'paper ADMD({niw},{nde},{nts})': Paper(niw, nde, nts),
            'ADMD(8,4,0)': Paper(8, 4, 0),
            'VAR(16 lags x2, 60 waves)': VAR(nts=16, lag_stride=2, training_waves=60,
                                             ridge=1e-6),
            'VAR(16 lags x2, all history)': VAR(nts=16, lag_stride=2, ridge=1e-6),
            'VAR(24 lags x2, all history)': VAR(nts=24, lag_stride=2, ridge=1e-6),
            'ChannelAR(16 lags x2)': ChannelAR(order=16, lag_stride=2),
            'PeriodicPersistence': PeriodicPersistence(SAMPLES_PER_WAVE),
            'window mean': WindowMean(),
            'auto': AutoForecaster(SAMPLES_PER_WAVE, now=max(NOWS), level=LEVEL)}


def run_bag(name, windows, seed, root=None):
    """Score every method on the same windows of one bag and print the table."""
    values, dt = load(name, root)
    steps = max(NOWS) * SAMPLES_PER_WAVE
    past = HISTORY_WAVES * SAMPLES_PER_WAVE + 64          # covers every method's lag history
    rng = np.random.default_rng(seed)
    origins = np.sort(rng.choice(np.arange(past, values.shape[0] - steps + 1), windows,
                                 replace=False))
    spread = values.std(axis=0)
    models = methods(BAGS[name][1])
    scores = {label: [] for label in models}
    times = {label: [] for label in models}
    coverage, width = [], []
    for origin in origins:
        truth = values[origin:origin + steps]
        for label, model in models.items():
            history = getattr(model, 'history', 0)
            window = values[origin - HISTORY_WAVES * SAMPLES_PER_WAVE - history:origin]
            start = time.perf_counter()
            model.fit(window, dt)
            times[label].append(time.perf_counter() - start)
            forecast = model.forecast(steps)
            scores[label].append([nrmse(forecast[:k * SAMPLES_PER_WAVE],
                                        truth[:k * SAMPLES_PER_WAVE]).mean() for k in NOWS])
        lo, hi = models['auto'].interval(steps)
        inside = (truth >= lo) & (truth <= hi)
        half = (hi - lo) / (2 * spread)
        coverage.append([inside[:k * SAMPLES_PER_WAVE].mean() for k in NOWS])
        width.append([half[:k * SAMPLES_PER_WAVE].mean() for k in NOWS])
    print(f'\n{name}: {windows} windows, seed {seed}, {HISTORY_WAVES} waves of history, '
          f'median NRMSE (mean over {values.shape[1]} variables)')
    print(f'{"method":32s}' + ''.join(f'  NOW={k:<5d}' for k in NOWS))
    for label, rows in scores.items():
        print(f'{label:32s}' + ''.join(f'  {v:<9.3f}' for v in np.median(rows, axis=0)))
    print(f'{"auto 90% coverage":32s}' + ''.join(f'  {v:<9.3f}' for v in np.mean(coverage, 0)))
    print(f'{"auto half-width / sigma":32s}' + ''.join(f'  {v:<9.3f}' for v in np.mean(width, 0)))
    label = 'VAR(16 lags x2, all history)'
    difference = np.array(scores['auto']) - np.array(scores[label])
    tests = [wilcoxon(d).pvalue if np.any(d != 0) else 1.0 for d in difference.T]
    print(f'{"auto better than VAR(16 x2)":32s}' + ''.join(
        f'  {np.mean(d < 0):<9.2f}' for d in difference.T) + '  (fraction of windows)')
    print(f'{"paired Wilcoxon p":32s}' + ''.join(f'  {p:<9.3f}' for p in tests))
    refit = []
    for origin in origins[:10]:       # refit one wave later, selection and calibration kept
        window = values[origin - HISTORY_WAVES * SAMPLES_PER_WAVE - models['auto'].history
                        + SAMPLES_PER_WAVE:origin + SAMPLES_PER_WAVE]
        models['auto'].fit(window[:-SAMPLES_PER_WAVE], dt)
        start = time.perf_counter()
        models['auto'].refit(window[SAMPLES_PER_WAVE:], dt)
        refit.append(time.perf_counter() - start)
    print(f'fit time median: auto {1e3 * np.median(times["auto"]):.1f} ms, auto refit '
          f'{1e3 * np.median(refit):.1f} ms, {label} {1e3 * np.median(times[label]):.1f} ms')
    print('last auto choice:', *models['auto'].choice, sep='\n  ')


def main():
    """Parse the options and run the bags."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--windows', type=int, default=40)
    parser.add_argument('--seed', type=int, default=1)
    parser.add_argument('--bags', nargs='+', default=list(DEFAULT_BAGS), choices=list(BAGS),
                        help='default: %(default)s; every committed bag can be chosen')
    parser.add_argument('--bag-root', default=None,
                        help='folder of the bags (default: the committed bags/), e.g. bags '
                        'written with python -m ship_dmd_forecast.bagio.make_bags --seed')
    options = parser.parse_args()
    for name in options.bags:
        run_bag(name, options.windows, options.seed, options.bag_root)


if __name__ == '__main__':
    main()
