# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
Joint calibration of ``AutoForecaster.sample_paths`` on held-out windows: window maxima.

For random windows of bags (history of ``--waves`` waves, the 4 waves after it held out), draws
``--paths`` scenario paths and, for heave (KCS: z), roll and pitch, compares the largest
forecast error over the first L leads of the truth, ``max |x - forecast|``, with the same
maximum of every path. The probability integral transform ``u`` (the fraction of paths whose
maximum is below the truth's) is uniform on [0, 1] when the paths' joint behaviour over the
window is calibrated: mean 0.5, and 10 % of windows below the paths' 10 % quantile and 10 %
above their 90 %. The same at one lead (averaged over leads) separates the marginal shape from
the dependence over leads. Prints Markdown.

Usage: ``python bench/bench_paths.py [--bags kcs_irregular ...] [--windows 30] [--waves 64]
[--seed 21] [--bag-root DIR] [--tree DIR]`` (``--tree``: import ``ship_dmd_forecast`` from
another checkout).
"""
import argparse
import os
import pathlib
import sys

os.environ.setdefault('OPENBLAS_NUM_THREADS', '1')
ROOT = pathlib.Path(__file__).resolve().parents[1]
SAMPLES_PER_WAVE = 32
NOW = 4
#: Leads over which the maxima are taken: a quarter wave, one, two and four waves.
WINDOW_LEADS = (8, 32, 64, 128)


def main():
    """Print the PIT table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--bags', nargs='+',
                        default=['5415m_course_keeping', 'kcs_irregular', 'kcs_turning_circle'])
    parser.add_argument('--windows', type=int, default=30)
    parser.add_argument('--waves', type=int, default=64)
    parser.add_argument('--paths', type=int, default=400)
    parser.add_argument('--seed', type=int, default=21)
    parser.add_argument('--bag-root', type=pathlib.Path, default=ROOT / 'bags')
    parser.add_argument('--tree', type=pathlib.Path, default=None)
    args = parser.parse_args()
    if args.tree:
        sys.path.insert(0, str(args.tree.resolve()))
    import numpy as np
    import ship_dmd_forecast
    from ship_dmd_forecast.auto import AutoForecaster
    from ship_dmd_forecast.evaluation.cli import load_bag, read_config

    steps = NOW * SAMPLES_PER_WAVE
    print(f'{args.windows} windows per bag, {args.waves} waves of history, {args.paths} paths, '
          f'seed {args.seed}; code from {pathlib.Path(ship_dmd_forecast.__file__).parent}\n')
    print('| bag | variable | one lead: mean u | ' + ' | '.join(
        f'max over {lead}: mean u / u<0.1 / u>0.9' for lead in WINDOW_LEADS) + ' |')
    print('|---|---|---|' + '---|' * len(WINDOW_LEADS))
    for b, bag in enumerate(args.bags):
        config = read_config(ROOT / 'config' / ('kcs.yaml' if bag.startswith('kcs')
                                                else '5415m.yaml'))
        series = load_bag(args.bag_root / bag, config)
        values, dt, names = np.asarray(series.values, float), float(series.dt), list(series.names)
        reported = ['z' if 'z' in names else 'heave', 'roll', 'pitch']
        columns = [names.index(name) for name in reported]
        model = AutoForecaster(SAMPLES_PER_WAVE, now=NOW)
        length = max(model.minimum_samples, args.waves * SAMPLES_PER_WAVE + model.history)
        rng = np.random.default_rng(args.seed + b)
        ends = rng.choice(np.arange(length, values.shape[0] - steps + 1), args.windows,
                          replace=False)
        single, maxima = [], {lead: [] for lead in WINDOW_LEADS}
        for end in ends:
            model.fit(values[end - length:end], dt)
            forecast = model.forecast(steps)
            paths = np.abs(model.sample_paths(steps, args.paths, seed=1) - forecast)[..., columns]
            truth = np.abs(values[end:end + steps] - forecast)[:, columns]
            single.append(np.mean(paths < truth, axis=0).mean(axis=0))
            for lead in WINDOW_LEADS:
                maxima[lead].append(np.mean(paths[:, :lead].max(axis=1)
                                            < truth[:lead].max(axis=0), axis=0))
        single = np.mean(single, axis=0)
        for v, name in enumerate(reported):
            cells = []
            for lead in WINDOW_LEADS:
                u = np.array(maxima[lead])[:, v]
                cells.append(f'{u.mean():.2f} / {np.mean(u < 0.1):.2f} / {np.mean(u > 0.9):.2f}')
            print(f'| {bag} | {name} | {single[v]:.2f} | ' + ' | '.join(cells) + ' |')


if __name__ == '__main__':
    main()
