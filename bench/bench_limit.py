# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
AutoForecaster against the linear limit of a record, on held-out windows of its second half.

The limit (:mod:`ship_dmd_forecast.evaluation.limit`) is one VAR with lags 0..64 step 2
fitted on the whole first half of the record: NOT causal, a yardstick. Every window's origin
lies in the second half and leaves room for the longest history asked for; the same windows
serve every method. Prints Markdown: per record the median over windows of the NRMSE
averaged over variables at NOW 1 / 2 / 4 of ``auto`` fed each of ``--auto-waves`` waves
before the origin, of the limit, their ratio, of a causal VAR 0..64 step 2 on the last
``--var-waves`` waves, of the study's VAR baseline (lags 0..32 step 2) on 64 waves, the
paired mean over windows of ``log(auto / VAR 0..64)`` with its Newey-West standard error
(windows in time order, bandwidth the most windows whose horizons overlap: medians of
overlapping windows are noisy, the paired mean says whether auto trails that VAR), the same
for ``log(auto / limit)`` with its verdict on the target ``TARGET_RATIO`` (``above`` /
``within`` when the mean lies more than 2 standard errors above / below ``log 1.05``, else
``n.d.``), the coverage of auto's 90 % band, and auto's median fit time (one BLAS thread).

Usage: ``python bench/bench_limit.py [--bags 5415m_course_keeping] [--bag-paths DIR ...]
[--windows 80] [--seed 3] [--auto-waves 64] [--sets default long] [--var-waves 256]
[--profile WAVES] [--config YAML] [--tree DIR] [--save DIR]`` (``--sets long``: auto with
``auto_selection.LONG_HISTORY_CANDIDATES`` at every history, ``short``: with
``DEFAULT_CANDIDATES`` at every history; ``default`` switches between the two at
``LONG_HISTORY_WAVES``). ``--bag-paths`` takes bags not committed (e.g.
``make_bags --only 5415m_course_keeping --seed 77 --out /tmp/x``; the configuration is
chosen by the folder's name, ``5415m`` or ``kcs``, unless ``--config`` names a parameter
file for every record, e.g. a measured record converted by ``convert``). ``--profile W``
prints the cProfile of one auto fit on ``W`` waves. ``--tree`` imports ``ship_dmd_forecast``
from another checkout (code before a change). ``--save DIR`` writes per record
``DIR/<folder>_<name>.npz``: the origins and every method's NRMSE per window and NOW,
``(windows, 3)``.
"""
import argparse
import cProfile
import os
import pathlib
import pstats
import sys
import time

# One BLAS thread, as in the node: small matrices, and threads only contend on 2 cores.
os.environ.setdefault('OPENBLAS_NUM_THREADS', '1')

ROOT = pathlib.Path(__file__).resolve().parents[1]
SAMPLES_PER_WAVE = 32
NOWS = (1, 2, 4)
LEVEL = 0.9
#: Waves of history of the study's VAR baseline.
STUDY_WAVES = 64
#: Issue 24's target: auto within this factor of the limit's NRMSE.
TARGET_RATIO = 1.05


def load(path, config=None):
    """Return the grid values (T, n) and step [s] of a bag folder (``config``: YAML path)."""
    from ship_dmd_forecast.evaluation.cli import load_bag, read_config
    case = 'kcs' if 'kcs' in path.name else '5415m'
    series = load_bag(path, read_config(config or ROOT / 'config' / f'{case}.yaml'))
    return series.values, float(series.dt)


def scores(forecast, truth):
    """NRMSE averaged over variables at every NOW, (len(NOWS),)."""
    from ship_dmd_forecast.metrics import nrmse
    spw = SAMPLES_PER_WAVE
    return [float(nrmse(forecast[:k * spw], truth[:k * spw]).mean()) for k in NOWS]


def run_record(path, options):
    """Score every method on the same held-out windows of one record; return table rows."""
    import numpy as np
    from ship_dmd_forecast.auto import AutoForecaster
    from ship_dmd_forecast.baselines import VAR
    from ship_dmd_forecast.evaluation.limit import fit_limit, LIMIT_MODEL, limit_forecasts
    values, dt = load(path, options.config)
    name = path.name if path.parent == ROOT / 'bags' else f'{path.parent.name}/{path.name}'
    spw, steps = SAMPLES_PER_WAVE, max(NOWS) * SAMPLES_PER_WAVE
    limit = fit_limit(values, spw)
    if limit is None:
        return [f'| {name} | too short for a limit | | | | | | | | | |']
    sets = {'default': {}}
    if 'long' in options.sets:            # absent from a tree before issue 24
        from ship_dmd_forecast import auto_selection
        sets['long'] = {'candidates': auto_selection.LONG_HISTORY_CANDIDATES,
                        'combine': auto_selection.LONG_HISTORY_COMBINE}
    if 'short' in options.sets:
        from ship_dmd_forecast.auto_selection import DEFAULT_CANDIDATES
        sets['short'] = {'candidates': DEFAULT_CANDIDATES}
    autos = {(w, name): AutoForecaster(spw, now=max(NOWS), level=LEVEL, **sets[name])
             for w in options.auto_waves for name in options.sets}
    long_var = VAR(nts=LIMIT_MODEL.nts, lag_stride=LIMIT_MODEL.stride(spw),
                   training_waves=options.var_waves, samples_per_wave=spw)
    study_var = VAR()
    past = max([spw * w + m.history for (w, _), m in autos.items()]
               + [spw * options.var_waves + long_var.history + 1])
    first = max(values.shape[0] // 2, past)
    candidates = np.arange(first, values.shape[0] - steps + 1)
    if len(candidates) < options.windows:
        return [f'| {name} | {len(candidates)} second-half origins hold {past} samples '
                f'of history, {options.windows} wanted | | | | | | | | | |']
    rng = np.random.default_rng(options.seed)
    origins = np.sort(rng.choice(candidates, options.windows, replace=False))
    table = {'limit': [scores(f, values[o:o + steps]) for o, f in zip(
        origins, limit_forecasts(values, origins, steps, spw, limit))]}
    for label, model, waves in (('var_long', long_var, options.var_waves),
                                ('var_study', study_var, STUDY_WAVES)):
        table[label] = [scores(model.fit(values[o - spw * waves - model.history - 1:o], dt)
                               .forecast(steps), values[o:o + steps]) for o in origins]
    coverage, seconds = {}, {}
    for key, model in autos.items():
        waves, rows, inside, times = key[0], [], [], []
        for o in origins:
            start = time.perf_counter()
            model.fit(values[o - spw * waves - model.history:o], dt)
            times.append(time.perf_counter() - start)
            truth = values[o:o + steps]
            rows.append(scores(model.forecast(steps), truth))
            lo, hi = model.interval(steps, level=LEVEL)
            inside.append(((truth >= lo) & (truth <= hi)).mean())
        table[key], coverage[key], seconds[key] = rows, np.mean(inside), np.median(times)
    median = {key: np.median(rows, axis=0) for key, rows in table.items()}
    # the most windows whose horizons share a sample: their errors are dependent
    bandwidth = int(np.max(np.searchsorted(origins, origins + steps) - np.arange(len(origins))))

    def fmt(vector):
        return ' / '.join(f'{v:.3f}' for v in vector)

    def paired(key, reference, bound=None):
        """Paired mean of ``log(key / reference)`` +- s.e. per NOW, verdict on ``bound``."""
        from ship_dmd_forecast.auto_calibration import newey_west_variance
        ratio = np.log(np.array(table[key]) / np.array(table[reference])).T      # (NOW, J)
        error = np.sqrt(newey_west_variance(ratio, bandwidth))
        cells = []
        for m, e in zip(ratio.mean(axis=1), error):
            verdict = ('' if bound is None else ' above' if m - 2 * e > bound
                       else ' within' if m + 2 * e < bound else ' n.d.')
            cells.append(f'{m:+.3f}+-{e:.3f}{verdict}')
        return ' / '.join(cells)
    if options.save is not None:
        options.save.mkdir(parents=True, exist_ok=True)
        arrays = {'_'.join(map(str, k)) if isinstance(k, tuple) else k: np.array(v)
                  for k, v in table.items()}
        np.savez(options.save / f'{path.parent.name}_{path.name}.npz', origins=origins,
                 bandwidth=bandwidth, **arrays)
    out = []
    for key in autos:
        ratio = median[key] / median['limit']
        out.append(f'| {name} ({len(origins)} windows) | {key[0]} ({key[1]}) | '
                   f'{fmt(median[key])} | '
                   f'{fmt(median["limit"])} | {" / ".join(f"{v:.2f}" for v in ratio)} | '
                   f'{paired(key, "limit", np.log(TARGET_RATIO))} | '
                   f'{fmt(median["var_long"])} | {paired(key, "var_long")} | '
                   f'{fmt(median["var_study"])} | '
                   f'{coverage[key]:.3f} | {1e3 * seconds[key]:.0f} |')
    return out


def profile(path, waves, config=None):
    """Print where one auto fit on ``waves`` waves of a record spends its time."""
    from ship_dmd_forecast.auto import AutoForecaster
    values, dt = load(path, config)
    model = AutoForecaster(SAMPLES_PER_WAVE, now=max(NOWS), level=LEVEL)
    window = values[-SAMPLES_PER_WAVE * waves - model.history:]
    model.fit(window, dt)                    # warm caches and imports
    profiler = cProfile.Profile()
    profiler.runcall(model.fit, window, dt)
    print(f'\ncProfile of one AutoForecaster.fit on {waves} waves of {path.name}:')
    pstats.Stats(profiler).sort_stats('tottime').print_stats(14)


def main():
    """Parse the options and print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--bags', nargs='*', default=['5415m_course_keeping'])
    parser.add_argument('--bag-paths', nargs='*', default=[], type=pathlib.Path)
    parser.add_argument('--windows', type=int, default=80)
    parser.add_argument('--seed', type=int, default=3)
    parser.add_argument('--auto-waves', nargs='+', type=int, default=[64])
    parser.add_argument('--sets', nargs='+', default=['default'],
                        choices=['default', 'long', 'short'],
                        help='auto candidate sets: the default one, LONG_HISTORY_CANDIDATES, '
                        'DEFAULT_CANDIDATES')
    parser.add_argument('--var-waves', type=int, default=256)
    parser.add_argument('--profile', type=int, default=None, metavar='WAVES')
    parser.add_argument('--config', type=pathlib.Path, default=None,
                        help='parameter file of every record (default: by folder name)')
    parser.add_argument('--tree', type=pathlib.Path, default=None)
    parser.add_argument('--save', type=pathlib.Path, default=None, metavar='DIR')
    options = parser.parse_args()
    if options.tree is not None:
        sys.path.insert(0, str(options.tree.resolve()))
    paths = [ROOT / 'bags' / name for name in options.bags] + options.bag_paths
    print(f'held-out windows of the second half, seed {options.seed}; median NRMSE (mean '
          'over variables) at NOW 1 / 2 / 4; the limit is fitted on the first half (NOT '
          'causal)\n')
    print(f'| record | auto waves | auto | limit | auto / limit | log(auto / limit), paired, '
          f'against {TARGET_RATIO}x | VAR 0..64 on last {options.var_waves} waves | '
          f'log(auto / that VAR), paired | VAR (study) on {STUDY_WAVES} waves | '
          f'auto 90 % coverage | auto fit [ms] |')
    print('|---|---|---|---|---|---|---|---|---|---|---|')
    for path in paths:
        print(*run_record(path, options), sep='\n', flush=True)
    if options.profile:
        profile(paths[0], options.profile, options.config)


if __name__ == '__main__':
    main()
