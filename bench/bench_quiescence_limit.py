# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
The ceiling of the calm-window Brier skill: the linear limit's probabilities against auto's.

For each record, on the same held-out origins of its second half (every ``--spacing`` waves,
64 waves of history before each), three probabilities of the events of
``bench_quiescence.py`` (``roll 1 wave``, ``roll 2 waves``, ``heave 1 wave``: the motion stays
within its ``dev`` limit over the next 1 / 2 waves, the limits and the climatological
reference exactly as there):

- ``auto``: ``AutoForecaster.sample_paths`` through ``assess``, as ``bench_quiescence.py``
  (raw, and recalibrated online by its ``OnlineRecalibration`` of the earlier outcomes);
- ``limit``: the linear limit (:mod:`ship_dmd_forecast.evaluation.limit`: one least-squares
  VAR, lags 0..64 step 2, fitted on the whole first half of the record; NOT causal) as the
  point forecast, and as scenario paths its own errors at every lead of forecasts from
  origins of the first half (joint over leads and variables: each path is the forecast plus
  one first-half error trajectory, ``--error-paths`` of them evenly spaced);
- ``--fit-on whole``: the same VAR and errors from the whole record, the scored windows
  included (in-sample: the best linear fit to the record itself);
- ``truth k``: an upper bound, the limit's paths given the true future's first ``k``
  samples: leads ``0..k-1`` are the truth, the rest the limit forecast from the origin
  ``+ k`` plus the same first-half errors of leads ``0..steps-k-1``.

Brier skill against the history's own climatology (as ``bench_quiescence.py``), reliability
per bin of at least 20 windows; ``cv-isotonic``: the probability mapped by the isotonic
regression fitted on the other half (in time) of the same windows (NOT causal: about the most
a monotone recalibration gives out of sample). ``--raw DIR`` keeps the per-origin arrays
(``.npz``); ``--from-raw DIR`` summarises them again. Usage:
``python bench/bench_quiescence_limit.py --records PATH:CASE:LABEL ... [--spacing 0.5]
[--paths 200] [--error-paths 400] [--known 8 16] [--fit-on whole] [--raw DIR]``
(``CASE`` is ``5415m`` or ``kcs``: the configuration). Results: docs/quiescence.md, section
'Ceiling of the missed cells'.
"""
import argparse
import math
import os
import pathlib
import sys

# One BLAS thread, as in the node: small matrices, and threads only contend on 2 cores.
os.environ.setdefault('OPENBLAS_NUM_THREADS', '1')

import numpy as np  # noqa: E402  (after the thread setting)

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
import bench_quiescence as bq  # noqa: E402, I100
from ship_dmd_forecast.baselines import recursive_forecast  # noqa: E402
from ship_dmd_forecast.evaluation.limit import fit_limit, limit_lags  # noqa: E402
from ship_dmd_forecast.quiescence import assess, fit_isotonic  # noqa: E402

#: The events with a start-now probability (``p_complete[0]``), the targets' events.
EVENTS = ('roll 1 wave', 'roll 2 waves', 'heave 1 wave')


def lagged_forecasts(values, origins, steps, coefficients, lags):
    """Return the VAR forecasts (B, steps, n) from ``origins`` (first forecast sample)."""
    top = int(lags[-1])
    tails = values[np.asarray(origins)[:, None] + np.arange(-top - 1, 0)]
    batch = np.broadcast_to(coefficients, (len(tails),) + coefficients.shape)
    return recursive_forecast(tails, batch, lags, steps)


def fitted_errors(values, coefficients, lags, steps, count, end):
    """Return ``count`` error trajectories (truth - forecast) from origins before ``end``."""
    top = int(lags[-1])
    candidates = np.arange(top + 1, end - steps + 1)
    origins = candidates[np.linspace(0, candidates.size - 1, min(count, candidates.size))
                         .round().astype(int)]
    forecasts = lagged_forecasts(values, origins, steps, coefficients, lags)
    truth = values[origins[:, None] + np.arange(steps)]
    return truth - forecasts


def known_paths(known, forecast, errors):
    """
    Return scenario paths (paths, steps, n): the ``k`` known samples, then forecast + errors.

    ``known`` (k, n) are the true first samples (k may be 0), ``forecast`` (steps - k, n) the
    forecast from the sample after them, ``errors`` (paths, >= steps - k, n) error
    trajectories from lead 0.
    """
    k, rest = known.shape[0], forecast.shape[0]
    paths = np.empty((errors.shape[0], k + rest, forecast.shape[1]))
    paths[:, :k] = known
    paths[:, k:] = forecast + errors[:, :rest]
    return paths


def limit_probabilities(values, names, dt, auto_rows, known, error_count, whole=False):
    """
    Return, per event, the limit's and the upper bounds' start-now probabilities.

    ``auto_rows`` are ``bench_quiescence.run_record``'s results (their origins, limits and
    histories are reused). Returns ``{event: {'limit': p, 'truth k': p, ...}}`` or None when
    the record's first half is too short for a limit. ``whole``: the VAR and its errors from
    the whole record, the scored windows included (in-sample, the most a linear model can
    fit to this record).
    """
    wave = bq.SAMPLES_PER_WAVE
    steps = bq.NOW * wave
    # fit_limit fits on the first half of what it is given
    coefficients = fit_limit(np.concatenate([values, values]) if whole else values, wave)
    if coefficients is None:
        return None
    lags = limit_lags(wave)
    errors = fitted_errors(values, coefficients, lags, steps, error_count,
                           values.shape[0] if whole else values.shape[0] // 2)
    table = {event[0]: event for event in bq.events(values, names)}
    origins = auto_rows[EVENTS[0]]['origin'].astype(int)
    history_samples = min(bq.HISTORY_WAVES * wave, len(values) - steps - 4 * wave)
    out = {name: {} for name in EVENTS}
    for k in (0,) + tuple(known):
        forecasts = lagged_forecasts(values, origins + k, steps - k, coefficients, lags)
        key = 'limit' if k == 0 else f'truth {k}'
        for name in EVENTS:
            out[name][key] = np.empty(len(origins))
        for i, origin in enumerate(origins):
            paths = known_paths(values[origin:origin + k], forecasts[i], errors)
            history = values[origin - history_samples:origin]
            for name in EVENTS:
                _, limits, t_op_waves, _ = table[name]
                q = assess(paths, names, dt, history, limits, t_op_waves * wave * dt,
                           bq.CONFIDENCE, mean_samples=bq.MEAN_WAVES * wave)
                out[name][key][i] = q.p_complete[0]
    return out


def bss(p, clim, seen):
    """Return the Brier skill score of ``p`` against ``clim`` for outcomes ``seen``."""
    reference = bq.brier(clim, seen)
    return 1 - bq.brier(p, seen) / reference if reference > 0 else float('nan')


def bins_text(p, seen):
    """Return the reliability bins of at least 20 windows as ``p->seen (n)``, and the worst."""
    bins = [b for b in bq.reliability(p, seen) if b[2] >= bq.MIN_BIN]
    worst = max((abs(m - f) for m, f, _ in bins), default=float('nan'))
    return ', '.join(f'{m:.2f}->{f:.2f} ({c})' for m, f, c in bins), worst


def cross_validated(p, seen):
    """
    Return ``p`` mapped by isotonic regressions fitted on the other half of the windows.

    The windows are split at their middle in time; each half is mapped by the isotonic
    regression of ``seen`` on ``p`` over the other half (NOT causal: it uses later
    outcomes): about the most a monotone recalibration of ``p`` gives out of sample.
    """
    half = p.size // 2
    out = np.empty_like(p)
    for scored, fitted in ((slice(0, half), slice(half, None)),
                           (slice(half, None), slice(0, half))):
        out[scored] = np.interp(p[scored], *fit_isotonic(p[fitted], seen[fitted], prior=1e-9))
    return out


#: The columns of the Markdown table, in order.
COLUMNS = ('auto', 'auto recalibrated', 'auto cv-isotonic', 'limit', 'limit recalibrated',
           'limit cv-isotonic', 'truth 8', 'truth 16')


def summarise(label, rows, table):
    """Print, per event, the BSS and the reliability of every probability of one record."""
    for name in EVENTS:
        row = dict(rows[name])
        usable = np.isfinite(row['clim'])
        order = np.argsort(row['origin'][usable], kind='stable')
        seen = row['seen'][usable][order].astype(bool)
        clim = row['clim'][usable][order]
        kinds = [k for k in row if k in ('auto', 'auto recalibrated', 'limit',
                                         'limit recalibrated') or k.startswith('truth')]
        values = {k: row[k][usable][order] for k in kinds}
        for k in ('auto', 'limit'):
            if k in values:
                values[f'{k} cv-isotonic'] = cross_validated(values[k], seen)
        print(f'{label} | {name} | n {seen.size} | base {seen.mean():.3f} | ' + ' | '.join(
            f'{k} {bss(v, clim, seen):+.3f}' for k, v in values.items()), flush=True)
        for k, v in values.items():
            text, worst = bins_text(v, seen)
            print(f'    {k}: worst gap {worst:.3f}; bins >= {bq.MIN_BIN}: {text}')
        table.append(f'| {label} | {name} | {seen.size} | {seen.mean():.3f} | ' + ' | '.join(
            f'{bss(values[k], clim, seen):+.3f}' if k in values else '' for k in COLUMNS) + ' |')


def run(spec, args):
    """Return ``(label, rows)`` of one ``PATH:CASE:LABEL`` record."""
    path, case, label = spec.split(':')
    values, dt, names = bq.load(pathlib.Path(path), case)
    wave = bq.SAMPLES_PER_WAVE
    auto_rows = bq.run_record(label, values, dt, names, args,
                              first_origin_wave=math.ceil(values.shape[0] / 2 / wave))
    limit = limit_probabilities(values, names, dt, auto_rows, args.known, args.error_paths,
                                args.fit_on == 'whole')
    if limit is None:
        print(f'{label}: too short for a limit')
    rows = {}
    for name in EVENTS:
        a = auto_rows[name]
        row = {'origin': a['origin'], 'known': a['known'], 'seen': a['seen'],
               'clim': a['clim'], 'auto': a['p'], 'auto recalibrated': bq.online(a)}
        if limit is not None:
            row.update(limit[name])
            row['limit recalibrated'] = bq.online({**a, 'p': limit[name]['limit']})
        rows[name] = row
    return label, rows


def main(argv=None):
    """Run (or read) the records and print the table."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[1])
    parser.add_argument('--records', nargs='*', default=[], help='PATH:CASE:LABEL')
    parser.add_argument('--paths', type=int, default=200)
    parser.add_argument('--spacing', type=float, default=0.5, help='origin spacing [waves]')
    parser.add_argument('--seed', type=int, default=1)
    parser.add_argument('--error-paths', type=int, default=400)
    parser.add_argument('--known', type=int, nargs='*', default=[8, 16],
                        help='true future samples of the upper bounds')
    parser.add_argument('--fit-on', choices=('first-half', 'whole'), default='first-half',
                        help='the limit VAR from the first half (the limit) or from the whole '
                        'record, the scored windows included (in-sample)')
    parser.add_argument('--raw', type=pathlib.Path)
    parser.add_argument('--from-raw', type=pathlib.Path)
    args = parser.parse_args(argv)
    table = []
    if args.from_raw:
        for path in sorted(args.from_raw.glob('*.npz')):
            summarise(*bq.restore(path), table)
    for spec in [] if args.from_raw else args.records:
        label, rows = run(spec, args)
        if args.raw:
            bq.save(args.raw, label, rows)
        summarise(label, rows, table)
    print("\nBrier skill score against the history's climatology:\n")
    print('| record | event | windows | base | ' + ' | '.join(COLUMNS) + ' |')
    print('|---|---|---|---|' + '---|' * len(COLUMNS))
    print(*table, sep='\n')
    return 0


if __name__ == '__main__':
    sys.exit(main())
