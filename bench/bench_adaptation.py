# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
Recency-weighted selection of AutoForecaster: adaptation after a change, skill when stationary.

Every half-life of ``--half-lives`` (``auto_selection.SELECTION_HALF_LIFE``, waves; ``inf``:
all backtest origins alike) is scored on the same origins in the same run:

* ``--change BEFORE AFTER``: the grid values of two records joined (the last
  ``--waves`` waves and lag history of BEFORE, then AFTER: a change of sea state or course
  at the joint). Origins every 2 waves from 8 to 64 waves after the change, auto fed the
  ``--waves`` waves before each. Prints the median NRMSE (mean over variables) at NOW 1 / 2 /
  4 over origins 8-24 and 26-64 waves after, and the share of the wave-variable cells that
  the selection gives to a candidate with a training window (a shorter history) per origin
  group; in the per-origin line a ``c`` marks a fit that cut its history at a detected change
  (``AutoForecaster.cut``).
* ``--stationary PATH``: ``--windows`` held-out windows of the record's second half (seed
  ``--seed``), auto fed the configuration's ``history_waves`` (256 for 5415M, 64 for KCS):
  median NRMSE at NOW 1 / 2 / 4, coverage of the 90 % band and the share of the windows
  whose fit cut its history at a detected change (false alarms).

Usage: ``python bench/bench_adaptation.py [--change BEFORE AFTER ...] [--stationary PATH
...] [--half-lives inf 32] [--waves 256] [--windows 40] [--seed 3] [--sets default long]``.
Record folders are bags; the configuration is chosen by the folder's name (``kcs`` in it,
else 5415M). One BLAS thread, as in the node.
"""
import argparse
import os
import pathlib

os.environ.setdefault('OPENBLAS_NUM_THREADS', '1')

ROOT = pathlib.Path(__file__).resolve().parents[1]
SAMPLES_PER_WAVE = 32
NOWS = (1, 2, 4)
LEVEL = 0.9
#: Origins after the change [waves]: every 2 from 8 to 64, split into an early and a late group.
AFTER = tuple(range(8, 65, 2))
EARLY = 24


def load(path):
    """Return the grid values (T, n), step [s] and configured history [waves] of a bag."""
    import yaml
    from ship_dmd_forecast.evaluation.cli import load_bag, read_config
    case = 'kcs' if 'kcs' in path.name else '5415m'
    config_path = ROOT / 'config' / f'{case}.yaml'
    series = load_bag(path, read_config(config_path))
    parameters = yaml.safe_load(config_path.read_text())['forecaster']['ros__parameters']
    return series.values, float(series.dt), int(parameters['history_waves'])


def models(options):
    """Return {(set, half-life): AutoForecaster} for the asked sets."""
    from ship_dmd_forecast import auto_selection
    from ship_dmd_forecast.auto import AutoForecaster
    # 'before': the default set without the 64-wave VAR (the set before issue 24's change)
    # and without the short-history memory added after it
    later = [getattr(auto_selection, name, None)
             for name in ('RECENT_CANDIDATE', 'SHORT_HISTORY_CANDIDATE')]
    before = tuple(c for c in auto_selection.DEFAULT_CANDIDATES if c not in later)
    sets = {'default': {}, 'before': {'candidates': before},
            'long': {'candidates': auto_selection.LONG_HISTORY_CANDIDATES,
                     'combine': auto_selection.LONG_HISTORY_COMBINE}}
    for name in options.sets:        # 'w64', 'w64+32': 'before' plus windowed VARs
        if name.startswith('w'):
            sets[name] = {'candidates': before + tuple(
                auto_selection.Candidate(nts=16, lag_stride=2, training_waves=int(w))
                for w in name[1:].split('+'))}
    return {(name, h): AutoForecaster(SAMPLES_PER_WAVE, now=max(NOWS), level=LEVEL,
                                      **sets[name])
            for name in options.sets for h in options.half_lives}


def score(model, half_life, x, dt, truth):
    """Fit with ``half_life``; return NRMSE per NOW, coverage, short-history share."""
    import numpy as np
    from ship_dmd_forecast import auto_selection
    from ship_dmd_forecast.metrics import nrmse
    auto_selection.SELECTION_HALF_LIFE = half_life
    model.fit(x, dt)
    forecast = model.forecast(len(truth))
    lo, hi = model.interval(len(truth), level=LEVEL)
    spw = SAMPLES_PER_WAVE
    windowed = [c for c, candidate in enumerate(model.candidates)
                if candidate.training_waves is not None]
    return ([float(nrmse(forecast[:k * spw], truth[:k * spw]).mean()) for k in NOWS],
            float(((truth >= lo) & (truth <= hi)).mean()),
            float(np.isin(model.selected, windowed).mean()), getattr(model, 'cut', 0) > 0)


def fmt(vector):
    """Three decimals joined by slashes."""
    return ' / '.join(f'{v:.3f}' for v in vector)


def run_change(before, after, options):
    """Score every model on the origins after the change of a joined record."""
    import numpy as np
    a, dt, _ = load(before)
    b, _, _ = load(after)
    autos = models(options)
    spw, steps = SAMPLES_PER_WAVE, max(NOWS) * SAMPLES_PER_WAVE
    past = options.waves * spw + max(m.history for m in autos.values())
    x = np.concatenate([a[-past:], b])
    change = past
    offsets = [k for k in AFTER if change + k * spw + steps <= len(x)]
    rows = []
    for key, model in autos.items():
        results = [score(model, key[1], x[change + k * spw - past:change + k * spw], dt,
                         x[change + k * spw:change + k * spw + steps]) for k in offsets]
        early = [r for k, r in zip(offsets, results) if k <= EARLY]
        late = [r for k, r in zip(offsets, results) if k > EARLY]
        cells = []
        for group in (early, late):
            cells += [fmt(np.median([r[0] for r in group], axis=0)),
                      f'{np.mean([r[2] for r in group]):.2f}']
        rows.append(f'| {before.name} -> {after.name} | {key[0]} | {key[1]:g} | '
                    + ' | '.join(cells) + ' |')
        if key[1] == options.half_lives[0]:     # yardstick: only the waves since the change
            since = [score(model, key[1], x[change - model.history - 1:change + k * spw], dt,
                           x[change + k * spw:change + k * spw + steps]) for k in offsets]
            rows.append(f'| {before.name} -> {after.name} | {key[0]}, fed only the waves '
                        f'since the change | {key[1]:g} | ' + ' | '.join(
                            [fmt(np.median([r[0] for k, r in zip(offsets, since)
                                            if (k <= EARLY) == early], axis=0)) + ' | '
                             for early in (True, False)]) + ' |')
        share = ' '.join(f'{k}:{r[2]:.2f}' + 'c' * r[3] for k, r in zip(offsets, results))
        rows.append(f'|  | shorter-history share per origin [waves after: share; c: cut '
                    'at a detected change] | '
                    f'{key[1]:g} | {share} | | | |')
    return rows


def run_stationary(path, options):
    """Score every model on the held-out windows of the second half of one record."""
    import numpy as np
    x, dt, waves = load(path)
    autos = models(options)
    spw, steps = SAMPLES_PER_WAVE, max(NOWS) * SAMPLES_PER_WAVE
    past = waves * spw + max(m.history for m in autos.values())
    first = max(x.shape[0] // 2, past)
    rng = np.random.default_rng(options.seed)
    origins = np.sort(rng.choice(np.arange(first, x.shape[0] - steps + 1),
                                 min(options.windows, x.shape[0] - steps + 1 - first),
                                 replace=False))
    rows, first_scores = [], None
    for key, model in autos.items():
        results = [score(model, key[1], x[o - past:o], dt, x[o:o + steps]) for o in origins]
        nrmse = np.array([r[0] for r in results])                  # (windows, NOWS)
        first_scores = nrmse if first_scores is None else first_scores
        # paired against the first row on the same windows: mean difference +- its error
        difference = nrmse - first_scores
        error = difference.std(axis=0, ddof=1) / np.sqrt(len(origins)) if len(origins) > 1 \
            else np.zeros(len(NOWS))
        paired = ' / '.join(f'{m:+.3f}+-{e:.3f}' for m, e in zip(difference.mean(axis=0), error))
        rows.append(f'| {path.name} ({len(origins)} windows, {waves} waves) | {key[0]} | '
                    f'{key[1]:g} | {fmt(np.median(nrmse, axis=0))} | {paired} | '
                    f'{np.mean([r[1] for r in results]):.3f} | '
                    f'{np.mean([r[2] for r in results]):.2f} | '
                    f'{np.mean([r[3] for r in results]):.2f} |')
    return rows


def main():
    """Parse the options and print the tables."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--change', nargs=2, action='append', default=[], type=pathlib.Path,
                        metavar=('BEFORE', 'AFTER'))
    parser.add_argument('--stationary', nargs='*', default=[], type=pathlib.Path)
    parser.add_argument('--half-lives', nargs='+', type=float, default=[float('inf'), 32.0])
    parser.add_argument('--waves', type=int, default=256)
    parser.add_argument('--windows', type=int, default=40)
    parser.add_argument('--seed', type=int, default=3)
    parser.add_argument('--sets', nargs='+', default=['default'],
                        help='candidate sets: default, before (the default without '
                        'RECENT_CANDIDATE), long (LONG_HISTORY_CANDIDATES), w64, w64+32 '
                        '(before plus VARs lags 0..32 step 2 on the last 64 / 32 waves)')
    options = parser.parse_args()
    if options.change:
        print(f'\nchange records: auto on {options.waves} waves; median NRMSE at NOW 1 / 2 / 4 '
              f'and shorter-history share, origins 8-{EARLY} and {EARLY + 2}-64 waves after\n')
        print('| record | set | half-life | NRMSE 8-24 | share 8-24 | NRMSE 26-64 | '
              'share 26-64 |')
        print('|---|---|---|---|---|---|---|')
        for before, after in options.change:
            print(*run_change(before, after, options), sep='\n', flush=True)
    if options.stationary:
        print(f'\nstationary records: held-out windows of the second half, seed '
              f'{options.seed}\n')
        print('| record | set | half-life | NRMSE NOW 1 / 2 / 4 | mean paired difference to '
              'the first row | 90 % coverage | shorter-history share | share cut at a '
              'detected change |')
        print('|---|---|---|---|---|---|---|---|')
        for path in options.stationary:
            print(*run_stationary(path, options), sep='\n', flush=True)


if __name__ == '__main__':
    main()
