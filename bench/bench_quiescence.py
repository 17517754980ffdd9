# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
Skill of the calm-window probabilities on held-out windows of the bags and a fresh record.

At origins every ``--spacing`` waves, an ``AutoForecaster`` (NOW 4, 32 samples per wave) is
fitted on up to 64 waves of history (a full fit every 8 origins, ``refit`` between, as the
node) and draws ``--paths`` joint scenario paths
(``sample_paths``); :func:`ship_dmd_forecast.quiescence.assess` turns them into probabilities
and the realised record says what happened. Events (limits ``dev`` = deviation from the mean
of the last 8 waves; the threshold, fixed per record, is the record's median of the largest
deviation over one wave, so the one-wave event happens about half the time; ``limit_level``):

- ``roll 1 wave``, ``roll 2 waves``, ``heave 1 wave``: the motion stays within its limit
  over the next 1 (2) encounter waves (an operation of T_op = 1 (2) waves started now
  completes; ``p_complete[0]``);
- ``roll window <= X``: a window of 1 wave starts within X = 1 and 2 waves (POD, FAR, CSI).

Skill: Brier score, Brier skill score against the climatological frequency of the event in
each origin's own history (:func:`ship_dmd_forecast.quiescence.climatology`), and against the
same forecaster's marginal bands drawn independently per lead (named baseline: joint paths
against no correlation between leads); reliability in 10 bins (the largest gap in a bin of at
least 20 windows, and the bins whose gap sampling does not explain); POD / FAR / CSI at
probability 0.5; operable time: an operation of T_op started when P >= 0.5, 0.7, 0.9 against
wait-and-see (start when the last T_op were calm), as the percentages of decision instants
with a successful start and with a failed one.

Recalibrated: each probability is also mapped by an
:class:`ship_dmd_forecast.quiescence.OnlineRecalibration` (isotonic) fitted on the outcomes of the
record's earlier origins that were observed by then (an outcome is known ``T_op`` after its
origin, or ``X + T_op`` for "a window within X"), as the node does; the skill is printed for
the raw and the recalibrated probabilities.

Held out: every bag except the development windows (5415m_course_keeping origins before
wave 160, looked at while writing this), and fresh records simulated with other seeds
(``--fresh BAG:SEED:SECONDS``, default a 3600 s 5415M course keeping and a 600 s KCS irregular
sea, seeds 7 and 11); ``--records BAG:CONFIG`` adds bags of other cases, each with its
parameter file (a record without heave has the roll events only). ``--raw DIR`` keeps the
per-origin probabilities and outcomes, ``--from-raw DIR`` summarises them again without the
forecasts.

After a start or a reset (``--history-waves 8 12 24``): the node's own calm-window report
at the given history lengths. From a reset every ``--run-spacing`` waves, a
:class:`ship_dmd_forecast.engine.ForecastEngine` (the record's parameter file, re-issues
off, the selection inline, as a node on a free CPU) is fed the bag's messages in receive
order; after each refit :func:`ship_dmd_forecast.quiescence.report` assesses the start-now
events with the engine's model in use (its start-up one until the segment's first selection
is in) and a record of the run's own issues, as ``ForecastEngine.quiescence`` does, so the
recalibration has only the outcomes since that reset. The refits whose window holds the
given number of whole waves (8: the first, at start-up) are scored against the climatology
of that same window. ``--history-waves`` is off by default. Usage:
``python bench/bench_quiescence.py [--bags NAME ...] [--paths 200] [--spacing 0.5]
[--fresh BAG:SEED:SECONDS ...] [--records BAG:CONFIG ...] [--cache DIR] [--raw DIR]
[--from-raw DIR] [--figure docs/quiescence/x.png] [--history-waves 8 12 24
[--run-spacing 2]]``.
"""
import argparse
import math
import os
import pathlib
import sys
import tempfile
import time

# One BLAS thread, as in the node: small matrices, and threads only contend on 2 cores.
os.environ.setdefault('OPENBLAS_NUM_THREADS', '1')

import numpy as np  # noqa: E402  (after the thread setting)

from ship_dmd_forecast.auto import AutoForecaster  # noqa: E402, I100
from ship_dmd_forecast.evaluation.cli import load_bag, read_config  # noqa: E402
from ship_dmd_forecast.quiescence import (assess, climatology, observed,  # noqa: E402
                                          OnlineRecalibration, parse_limits,
                                          RECALIBRATION_HALF_LIFE_WAVES, window_length)

ROOT = pathlib.Path(__file__).resolve().parents[1]
BAGS = ('5415m_course_keeping', '5415m_course_keeping_noisy', '5415m_short_crested',
        '5415m_short', 'kcs_basin', 'kcs_irregular', 'kcs_short', 'kcs_turning_circle')
SAMPLES_PER_WAVE = 32
NOW = 4
HISTORY_WAVES = 64
MEAN_WAVES = 8
#: A full fit (selection, calibration) every this many origins, a refit between: the node's
#: schedule (``reselect_every`` 8 refits), and 8x less time.
RESELECT_EVERY = 8
#: Origins of 5415m_course_keeping before this wave were looked at during development.
DEVELOPMENT_WAVES = 160
CONFIDENCE = 0.9
#: Fresh records: bag of make_bags, simulator seed, duration [s].
FRESH = ('5415m_course_keeping:7:3600', 'kcs_irregular:7:600', '5415m_course_keeping:11:3600',
         'kcs_irregular:11:600')
#: Confidences of the go policy in the operable-time comparison.
CONFIDENCES = (0.5, 0.7, 0.9)
PROBABILITY_YES = 0.5
BINS = 10
MIN_BIN = 20
Z90 = 1.6448536269514722        # standard normal quantile of 0.95 (90 % central band)


def limit_level(x, wave):
    """
    Return the median over the record of max |x - 8-wave trailing mean| over the next wave.

    The event "within the limit for the next wave" then happens about half the time in any
    sea, regular or irregular: a fixed, demanding limit per record (the user's in practice).
    """
    mean_samples = MEAN_WAVES * wave
    sums = np.concatenate([[0.0], np.cumsum(x)])
    trailing = (sums[mean_samples:] - sums[:-mean_samples]) / mean_samples    # ends at i
    deviation = np.abs(x[mean_samples:] - trailing[:-1])
    peaks = np.lib.stride_tricks.sliding_window_view(deviation, wave).max(axis=1)
    return float(np.median(peaks))


def events(values, names):
    """
    Return (label, limits, T_op [waves], start within [waves] or None = now) per event.

    A record without heave (or z) has the roll events only.
    """
    heave = next((name for name in ('heave', 'z') if name in names), None)
    level = {name: limit_level(values[:, names.index(name)], SAMPLES_PER_WAVE)
             for name in ('roll', heave) if name}
    roll = parse_limits([f"roll dev {level['roll']:.6g}"])
    table = [('roll 1 wave', roll, 1, None), ('roll 2 waves', roll, 2, None)]
    if heave:
        table.append(('heave 1 wave', parse_limits([f'{heave} dev {level[heave]:.6g}']), 1,
                      None))
    return table + [('roll window <= 1 wave', roll, 1, 1), ('roll window <= 2 waves', roll, 1, 2)]


def independent_paths(forecaster, steps, count, rng):
    """Paths with the forecaster's marginal bands, independent leads (the named baseline)."""
    mean = forecaster.forecast(steps)
    low, high = forecaster.interval(steps, level=0.9)
    scale = np.where(np.isfinite(high - low), (high - low) / (2 * Z90), 0.0)
    return mean + scale * rng.standard_normal((count,) + mean.shape)


def run_record(label, values, dt, names, args, first_origin_wave=0, last_origin_wave=None):
    """Return per-event arrays of forecast, baseline, climatology and outcome per origin."""
    wave = SAMPLES_PER_WAVE
    steps = NOW * wave
    history_samples = min(HISTORY_WAVES * wave, len(values) - steps - 4 * wave)
    table = events(values, names)
    spacing = max(1, int(round(args.spacing * wave)))
    start = max(history_samples, first_origin_wave * wave)
    stop = len(values) - steps
    if last_origin_wave is not None:
        stop = min(stop, last_origin_wave * wave)
    origins = range(start, stop + 1, spacing)
    out = {event[0]: {k: [] for k in ('p', 'p_indep', 'clim', 'seen', 'persist', 'origin',
                                      'known')}
           for event in table}
    rng = np.random.default_rng(args.seed)
    began = time.perf_counter()
    forecaster = AutoForecaster(samples_per_wave=wave, now=NOW)
    refit_s, assess_s = [], []
    for count, origin in enumerate(origins):
        history = values[origin - history_samples:origin]
        future = values[origin:origin + steps]
        tic = time.perf_counter()
        if count % RESELECT_EVERY:
            forecaster.refit(history, dt)
            forecaster.forecast(steps), forecaster.interval(steps)
            refit_s.append(time.perf_counter() - tic)
        else:
            forecaster.fit(history, dt)
        tic = time.perf_counter()
        paths = forecaster.sample_paths(steps, args.paths, seed=origin)
        assess(paths, names, dt, history, table[0][1], wave * dt, CONFIDENCE,
               mean_samples=MEAN_WAVES * wave)
        assess_s.append(time.perf_counter() - tic)
        baseline = independent_paths(forecaster, steps, args.paths, rng)
        for name, limits, t_op_waves, within_waves in table:
            t_op = t_op_waves * wave * dt
            common = {'names': names, 'dt': dt, 'history': history, 'limits': limits,
                      'mean_samples': MEAN_WAVES * wave}
            q = assess(paths, t_op_s=t_op, confidence=CONFIDENCE, **common)
            b = assess(baseline, t_op_s=t_op, confidence=CONFIDENCE, **common)
            first = observed(future, t_op_s=t_op, **common)
            row = out[name]
            row['origin'].append(origin)
            # the sample count at which the outcome is observed: the last lead it needs + 1
            n_op = window_length(t_op, dt)
            row['known'].append(origin + n_op + (0 if within_waves is None
                                                 else within_waves * wave - 1))
            if within_waves is None:
                row['p'].append(q.p_complete[0])
                row['p_indep'].append(b.p_complete[0])
                row['seen'].append(first == 0)
                row['clim'].append(climatology(start_within_s=dt, t_op_s=t_op, **common))
                # wait-and-see: the last T_op observed were within the limits
                recent = observed(history[-n_op:], t_op_s=t_op,
                                  **{**common, 'history': history[:-n_op]})
                row['persist'].append(recent == 0)
            else:
                horizon = within_waves * wave * dt
                row['p'].append(q.p_window_by(horizon))
                row['p_indep'].append(b.p_window_by(horizon))
                row['seen'].append(0 <= first < within_waves * wave)
                row['clim'].append(climatology(start_within_s=horizon, t_op_s=t_op, **common))
    seconds = time.perf_counter() - began
    print(f'{label}: {len(origins)} origins, dt {dt:.4f} s, history {history_samples // wave} '
          f'waves, {seconds:.0f} s; per origin, median: sample_paths + assess '
          f'{1e3 * np.median(assess_s):.1f} ms against refit + forecast + interval '
          f'{1e3 * np.median(refit_s):.1f} ms (the per-wave work of the node)', flush=True)
    return {name: {k: np.asarray(v, dtype=float) for k, v in row.items()}
            for name, row in out.items()}


def config_path(case):
    """Return the parameter file of a case name (``config/<case>.yaml``) or a YAML path."""
    return case if isinstance(case, pathlib.Path) else ROOT / 'config' / f'{case}.yaml'


def engine_config(case, paths):
    """Return the node's parameters of the case's parameter file, ``paths``, no re-issues."""
    import yaml
    with open(config_path(case), encoding='utf-8') as stream:
        params = yaml.safe_load(stream)['forecaster']['ros__parameters']
    return {**params, 'reissue_rows': 0, 'quiescence_paths': paths}


def reset_run(messages, config, table, waves, names):
    """
    Feed one run of messages to a new engine; return its scored issues at ``waves``.

    After each refit, every event of ``table`` is assessed by
    :func:`ship_dmd_forecast.quiescence.report` as ``ForecastEngine.quiescence`` does (the
    model in use, the window, the seed, a record of this run's issues); the refits whose
    window holds ``waves`` whole waves are kept and judged on the rows that follow them.
    None if the grid reset during the run (the caller counts it).
    """
    from ship_dmd_forecast.auto_startup import StartupForecaster
    from ship_dmd_forecast.engine import ForecastEngine
    from ship_dmd_forecast.quiescence import report
    engine = ForecastEngine(config, background=False)
    spw = engine.config['samples_per_wave']
    records = {event[0]: {} for event in table}
    issues = []

    def on_forecast(result):
        stamps, window = engine.grid.ring.window()
        held = window.shape[0] // spw
        startup = isinstance(engine.model_in_use, StartupForecaster)
        for name, limits, t_op_waves, _ in table:
            t_op = t_op_waves * engine.encounter_period
            event = {**engine.config, 'quiescence_limits': [limit.text for limit in limits],
                     'quiescence_t_op_s': t_op}
            _, state, values = report(engine.model_in_use, window, engine.names, engine.grid.dt,
                                      engine.steps, event, engine.encounter_period,
                                      seed=engine.grid.rows, records=records[name],
                                      stamp=float(stamps[-1]) / 1e9)
            if held in waves:
                issues.append((held, name, limits, t_op, int(stamps[-1]), window.copy(),
                               dict(values), startup))

    for _, kind, stamp, fields in messages:
        engine.push(kind, stamp, fields, on_forecast)
    if engine.resets:
        return None                         # a gap in the run: not the state after one reset
    stamps, rows = engine.grid.ring.window()
    dt, mean = engine.grid.dt, MEAN_WAVES * spw
    out = []
    for held, name, limits, t_op, stamp, window, values, startup in issues:
        n_op = window_length(t_op, dt)
        origin = int(np.searchsorted(stamps, stamp))
        future = rows[origin + 1:origin + 1 + n_op]
        if len(future) < n_op or values['state'] == 'unavailable':
            out.append((held, name, None, startup))
            continue
        common = {'names': names, 'dt': dt, 'limits': limits, 'mean_samples': mean}
        recent = observed(window[-n_op:], t_op_s=t_op, history=window[:-n_op], **common)
        out.append((held, name, {
            'p': float(values['p_go_now_raw']), 'p_recal': float(values['p_go_now']),
            'seen': observed(future, t_op_s=t_op, history=window, **common) == 0,
            'clim': climatology(window, t_op_s=t_op, start_within_s=dt, **common),
            'persist': recent == 0, 'origin': stamp,
            'outcomes': int(values['recalibration_outcomes']), 'startup': startup}, startup))
    return out


def run_resets(label, path, case, values, names, args, first_origin_wave=0,
               last_origin_wave=None):
    """
    Return ``{waves: per-event arrays}`` of the node's reports ``waves`` after a reset.

    A run starts every ``args.run_spacing`` waves of the record (from ``first_origin_wave``)
    and lasts until the outcome of its longest history's issue is in.
    """
    from ship_dmd_forecast.bagio.reader import read_bag
    config = engine_config(case, args.paths)
    bag = read_bag(path)
    messages = sorted((int(topic.receive_ns[i]), kind, int(topic.stamps_ns[i]),
                       topic.values[i]) for kind, topic in bag.topics.items()
                      for i in range(len(topic)))
    table = [event for event in events(values, names) if event[3] is None]
    waves = sorted(set(args.history_waves))
    period_ns = config['encounter_period'] * 1e9
    span = (max(waves) + max(event[2] for event in table) + 1.5) * period_ns
    first, last = messages[0][0], messages[-1][0]
    if last_origin_wave is not None:
        last = min(last, first + last_origin_wave * period_ns)
    starts = np.arange(first + first_origin_wave * period_ns, last - span + 1,
                       args.run_spacing * period_ns)
    receive = np.array([m[0] for m in messages])
    out = {h: {event[0]: {} for event in table} for h in waves}
    counts = {h: [0, 0, 0] for h in waves}          # issues, start-up, not scored
    dropped = 0                                     # runs with a grid reset inside
    began = time.perf_counter()
    for start in starts:
        low, high = np.searchsorted(receive, [start, start + span])
        issued = reset_run(messages[low:high], config, table, waves, names)
        dropped += issued is None
        for held, name, row, startup in issued or []:
            if name == table[0][0]:
                counts[held][0] += 1
                counts[held][1] += startup
                counts[held][2] += row is None
            for key, value in (row or {}).items():
                out[held][name].setdefault(key, []).append(value)

    def outcomes(h):
        known = out[h][table[0][0]].get('outcomes', [])
        return f'{np.median(known):.0f}' if known else 'none'
    print(f'{label}: {len(starts)} runs from a reset every {args.run_spacing:g} waves '
          f'({dropped} dropped: a grid reset inside), {time.perf_counter() - began:.0f} s; '
          + '; '.join(
              f'{h} waves: {c[0]} issues, {c[1]} from the start-up forecaster, {c[2]} not '
              f'scored, median {outcomes(h)} outcomes in the recalibration of '
              f'{table[0][0]}' for h, c in counts.items()), flush=True)
    return {h: {name: {k: np.asarray(v, dtype=float) for k, v in row.items()}
                for name, row in rows.items() if row} for h, rows in out.items()}


def brier(p, seen):
    """Return the Brier score of probabilities ``p`` for outcomes ``seen`` (0/1)."""
    return float(np.mean((p - seen) ** 2))


def reliability(p, seen):
    """Return (bin mean probability, observed frequency, count) for 10 equal bins."""
    index = np.minimum((p * BINS).astype(int), BINS - 1)
    rows = []
    for b in range(BINS):
        inside = index == b
        if inside.any():
            rows.append((p[inside].mean(), seen[inside].mean(), int(inside.sum())))
    return rows


def beyond_noise(bins):
    """
    Return the bins of at least 20 windows that sampling does not explain.

    Their mean probability is outside the 95 % Wilson interval of their observed frequency
    (windows taken as independent; neighbouring origins are not, so this is lenient).
    """
    z = 1.959963984540054
    out = []
    for mean, frequency, count in bins:
        if count < MIN_BIN:
            continue
        centre = (frequency + z * z / (2 * count)) / (1 + z * z / count)
        half = z * math.sqrt(frequency * (1 - frequency) / count + z * z / (4 * count * count)) \
            / (1 + z * z / count)
        if abs(mean - centre) > half:
            out.append((mean, frequency, count))
    return out


def chance_within(bins, tolerance=0.1):
    """
    Return the probability that a calibrated forecast meets the reliability target.

    For bins of the given counts and mean probabilities, with outcomes Bernoulli(bin mean)
    and independent (neighbouring origins are not: the true chance is lower), the
    probability that every bin of at least 20 windows is within ``tolerance``.
    """
    from scipy.stats import binom
    chance = 1.0
    for mean, _, count in bins:
        if count >= MIN_BIN:
            high = math.floor(count * (mean + tolerance) + 1e-9)
            low = math.ceil(count * (mean - tolerance) - 1e-9)
            chance *= binom.cdf(high, count, mean) - binom.cdf(low - 1, count, mean)
    return chance


def categorical(p, seen):
    """Return POD, FAR and CSI of "yes when p >= 0.5" (None where undefined)."""
    yes = p >= PROBABILITY_YES
    hits, misses = np.sum(yes & seen), np.sum(~yes & seen)
    false = np.sum(yes & ~seen)

    def ratio(a, b):
        return float(a / b) if b else None
    return ratio(hits, hits + misses), ratio(false, hits + false), \
        ratio(hits, hits + misses + false)


def operable(p, seen, wait):
    """
    Return, in words, the go decisions of the forecast and of wait-and-see.

    At every origin a policy starts the operation or not; a start succeeds when the realised
    motions stay within the limits for T_op. Percentages are of the decision instants:
    operable time used (go and success) and failed starts (go and failure).
    """
    def pair(go):
        return f'{100 * np.mean(go & seen):.1f} % ok / {100 * np.mean(go & ~seen):.1f} % failed'
    by_confidence = ', '.join(f'P>={c:g} {pair(p >= c)}' for c in CONFIDENCES)
    return (f'go: {by_confidence}; wait-and-see {pair(wait)}; '
            f'operable {100 * np.mean(seen):.1f} %')


def online(row, half_life=RECALIBRATION_HALF_LIFE_WAVES * SAMPLES_PER_WAVE):
    """
    Return the probabilities recalibrated online, origin by origin, in time order.

    At each origin the map is fitted on the outcomes observed by then (an outcome is known at
    ``row['known']``, the sample after the last lead it needs): what the node can do.
    """
    recalibration = OnlineRecalibration(half_life)
    order = np.argsort(row['known'], kind='stable')
    added, out = 0, np.empty_like(row['p'])
    for i in np.argsort(row['origin'], kind='stable'):
        origin = row['origin'][i]
        while added < order.size and row['known'][order[added]] <= origin:
            j = order[added]
            recalibration.add(row['p'][j], row['seen'][j], row['known'][j])
            added += 1
        out[i] = recalibration(row['p'][i], origin)
    return out


def skill(label, name, p, p_indep, clim, s, persist):
    """Print one line of the skill of ``p`` (``p_indep`` None: no baseline); return the bins."""
    bs, bs_clim = brier(p, s), brier(clim, s)
    bss = 1 - bs / bs_clim if bs_clim > 0 else float('nan')
    bins = reliability(p, s)
    gaps = [abs(m - f) for m, f, c in bins if c >= MIN_BIN]
    worst = (f'{max(gaps):.3f} ({len(gaps)} bins >= {MIN_BIN}, '
             f'{sum(g > 0.1 for g in gaps)} beyond 0.1, {len(beyond_noise(bins))} beyond '
             f'the 95 % binomial interval; a calibrated forecast meets +-0.1 with '
             f'P {chance_within(bins):.2f})' if gaps else 'no bin >= 20')
    pod, far, csi = categorical(p, s)
    if p_indep is None:
        baseline = ''
    else:
        bs_indep = brier(p_indep, s)
        bss_indep = 1 - bs_indep / bs_clim if bs_clim > 0 else float('nan')
        baseline = f'indep-lead BSS {bss_indep:+.3f} | '
    line = (f'  {label} | {name} | n {s.size} | base {s.mean():.3f} | BS {bs:.4f} | '
            f'clim {bs_clim:.4f} | BSS {bss:+.3f} | {baseline}'
            f'reliability max gap {worst}')
    if 'window' in name:
        fmt = (lambda v: 'n/a' if v is None else f'{v:.3f}')  # noqa: E731
        line += f' | POD {fmt(pod)} FAR {fmt(far)} CSI {fmt(csi)}'
    else:
        line += ' | ' + operable(p, s, persist)
    print(line, flush=True)
    print('      bins (p -> observed, n): ' + ', '.join(
        f'{m:.2f}->{f:.2f} ({c})' for m, f, c in bins), flush=True)
    return bins


def summarise(label, results, figure_rows, pooled):
    """
    Print the skill of one record, raw and recalibrated; keep the figure's rows.

    Recalibrated: by :func:`online` over the record, or as issued (``p_recal``, the runs
    after a reset, which have no independent-lead baseline).
    """
    for name, row in results.items():
        usable = np.isfinite(row['clim'])
        if not usable.any():
            print(f'  {label} {name}: no usable windows')
            continue
        s = row['seen'][usable].astype(bool)
        persist = (row['persist'][usable].astype(bool) if row['persist'].size
                   else np.zeros_like(s))
        indep = row['p_indep'][usable] if 'p_indep' in row else None
        recalibrated = row['p_recal'] if 'p_recal' in row else online(row)
        for kind, p in (('raw', row['p']), ('recalibrated', recalibrated)):
            bins = skill(f'{label} [{kind}]', name, p[usable], indep, row['clim'][usable], s,
                         persist)
            if kind == 'recalibrated':
                figure_rows.setdefault(name, []).append((label, bins))
            pooled.setdefault((name, kind), []).append((p[usable], s))


def figure(figure_rows, path):
    """Draw the reliability diagram of every event and record into ``path``."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, len(figure_rows), figsize=(4 * len(figure_rows), 4.8),
                             sharey=True)
    labels = list(dict.fromkeys(label for rows in figure_rows.values() for label, _ in rows))
    colours = dict(zip(labels, plt.get_cmap('tab20').colors))
    colours['all records'] = 'black'
    colours['all records, raw'] = '0.45'
    for ax, (name, records) in zip(np.atleast_1d(axes), figure_rows.items()):
        ax.plot([0, 1], [0, 1], color='0.6', lw=1)
        ax.fill_between([0, 1], [-0.1, 0.9], [0.1, 1.1], color='0.9')
        for label, bins in records:
            kept = [(m, f) for m, f, c in bins if c >= MIN_BIN]
            if kept:
                m, f = zip(*kept)
                ax.plot(m, f, marker='o', ms=3, lw=2 if label.startswith('all') else 1,
                        ls='--' if label.endswith('raw') else '-', color=colours[label],
                        label=label)
        ax.set(title=name, xlabel='forecast probability', xlim=(0, 1), ylim=(0, 1))
    np.atleast_1d(axes)[0].set_ylabel(f'observed frequency (bins >= {MIN_BIN} windows)')
    handles = [plt.Line2D([], [], color=colours[label], marker='o', ms=3,
                          ls='--' if label.endswith('raw') else '-') for label in labels]
    fig.legend(handles, labels, fontsize=7, loc='lower center', ncol=6)
    fig.tight_layout(rect=(0, 0.1, 1, 1))
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    print(f'figure: {path}')


def fresh_record(name, seed, duration_s, cache=None):
    """
    Simulate bag ``name`` afresh with another seed and length; return its path.

    With ``cache``, a record simulated there before with the same arguments is reused (the
    simulation is deterministic given the seed).
    """
    from ship_dmd_forecast.bagio.make_bags import make_bags
    if cache is None:
        out = pathlib.Path(tempfile.mkdtemp(prefix='quiescence_fresh_'))
    else:
        out = cache / f'{name}_seed{seed}_{duration_s:g}s'
        if (out / name).exists():
            return out / name
        out.mkdir(parents=True, exist_ok=True)
    make_bags(out, names=[name], seed=seed, duration_s=duration_s,
              log=lambda line: print(f'fresh record: {line}', flush=True))
    return out / name


def load(path, case):
    """Return grid values, dt [s] and variable names of a bag with a case name or YAML path."""
    config = read_config(config_path(case))
    series = load_bag(path, config)
    return np.asarray(series.values, dtype=float), float(series.dt), list(config['variables'])


def save(raw, label, results):
    """Write one record's per-origin arrays to ``raw/<label>.npz``."""
    raw.mkdir(parents=True, exist_ok=True)
    np.savez(raw / f"{label.replace(' ', '_')}.npz", label=label, **{
        f'{name}|{key}': value for name, row in results.items() for key, value in row.items()})


def restore(path):
    """Return ``(label, results)`` of a file written by :func:`save`."""
    with np.load(path) as data:
        results = {}
        for key in data.files:
            if key != 'label':
                name, field = key.split('|')
                results.setdefault(name, {})[field] = data[key]
        return str(data['label']), results


def records(args):
    """Yield ``(label, results)`` per record: run, or read from ``--from-raw``."""
    if args.from_raw:
        for path in sorted(args.from_raw.glob('*.npz')):
            yield restore(path)
        return
    specs = [(name, ROOT / 'bags' / name, name.split('_')[0]) for name in args.bags]
    for spec in args.records:
        path, config = (pathlib.Path(part) for part in spec.rsplit(':', 1))
        specs.append((path.name, path, config))
    if args.development:
        specs = [('5415m_course_keeping', ROOT / 'bags' / '5415m_course_keeping', '5415m')]
    for spec in [] if args.development else args.fresh:
        name, seed, seconds = spec.split(':')
        specs.append((f'{name} fresh seed {seed}', (name, int(seed), float(seconds)),
                      name.split('_')[0]))
    for label, path, case in specs:
        if isinstance(path, tuple):
            path = fresh_record(*path, cache=args.cache)
        values, dt, names = load(path, case)
        window = ((0, DEVELOPMENT_WAVES) if args.development else
                  (DEVELOPMENT_WAVES, None) if label == '5415m_course_keeping' else (0, None))
        if args.history_waves:
            results = {f'{name}, {held} waves after a reset': row for held, rows in
                       run_resets(label, path, case, values, names, args, *window).items()
                       for name, row in rows.items()}
        else:
            results = run_record(label, values, dt, names, args, *window)
        if args.raw:
            save(args.raw, label, results)
        yield label, results


def main(argv=None):
    """Run the bench and print one line per record and event."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[1])
    parser.add_argument('--bags', nargs='*', default=list(BAGS))
    parser.add_argument('--paths', type=int, default=200)
    parser.add_argument('--spacing', type=float, default=0.5, help='origin spacing [waves]')
    parser.add_argument('--seed', type=int, default=1)
    parser.add_argument('--fresh', nargs='*', default=FRESH, help='BAG:SEED:SECONDS')
    parser.add_argument('--records', nargs='*', default=[], metavar='BAG:CONFIG',
                        help='other bags (e.g. a measured record converted by convert), '
                        'each with its parameter file')
    parser.add_argument('--development', action='store_true',
                        help='only the development windows of 5415m_course_keeping')
    parser.add_argument('--raw', type=pathlib.Path,
                        help='write the per-origin probabilities and outcomes here (.npz)')
    parser.add_argument('--from-raw', type=pathlib.Path,
                        help='summarise the .npz files of an earlier --raw run instead')
    parser.add_argument('--cache', type=pathlib.Path,
                        help='keep the fresh records here and reuse them on a later run')
    parser.add_argument('--figure', type=pathlib.Path,
                        help='default docs/quiescence/reliability.png, none after a reset')
    parser.add_argument('--history-waves', nargs='*', type=int, default=[],
                        help='score the node after a reset at these histories [waves]')
    parser.add_argument('--run-spacing', type=float, default=2.0,
                        help='waves between the resets of --history-waves')
    args = parser.parse_args(argv)
    if any(waves < 1 for waves in args.history_waves) or args.run_spacing <= 0:
        raise ValueError('--history-waves must be >= 1 and --run-spacing > 0')
    print(f'{time.strftime("%Y-%m-%d %H:%M")} load {os.getloadavg()[0]:.1f} '
          f'paths {args.paths} spacing {args.spacing} waves', flush=True)
    if args.history_waves:
        print(f'after a reset: histories {args.history_waves} waves, a reset every '
              f'{args.run_spacing:g} waves', flush=True)
    figure_rows, pooled = {}, {}
    for label, results in records(args):
        summarise(label, results, figure_rows, pooled)
    for (name, kind), parts in pooled.items():
        p, seen = (np.concatenate(a) for a in zip(*parts))
        bins = reliability(p, seen)
        gaps = [abs(m - f) for m, f, c in bins if c >= MIN_BIN]
        print(f'  all records [{kind}] | {name} | n {p.size} | reliability max gap '
              f'{max(gaps) if gaps else float("nan"):.3f}, {sum(g > 0.1 for g in gaps)} of '
              f'{len(gaps)} bins beyond 0.1, {len(beyond_noise(bins))} beyond the 95 % '
              f'binomial interval, calibrated P {chance_within(bins):.2f} | bins: ' + ', '.join(
                  f'{m:.2f}->{f:.2f} ({c})' for m, f, c in bins))
        if kind == 'recalibrated':
            figure_rows[name].append(('all records', bins))
        elif kind == 'raw':
            figure_rows.setdefault(name, []).append(('all records, raw', bins))
    print(f'{time.strftime("%Y-%m-%d %H:%M")} load {os.getloadavg()[0]:.1f}')
    reset = any('after a reset' in name for name in figure_rows)
    if figure_rows and (args.figure or not reset):
        figure(figure_rows, args.figure or ROOT / 'docs' / 'quiescence' / 'reliability.png')
    return 0


if __name__ == '__main__':
    sys.exit(main())
