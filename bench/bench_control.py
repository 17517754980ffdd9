# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
What the forecast is worth to a heave compensator: closed-loop MPC on the bags' deck motion.

Plant: the bag's vertical motion at a deck point aft and to one side (x = -0.4 Lpp,
y = 0.3 B from the reference point; 5415M Lpp 142 m, B 19.06 m), interpolated to the
control rate (10 Hz at full scale; ``kcs_basin`` at model scale with every time Froude-scaled
by 1 / sqrt(85.2)), its record mean removed (the actuator's neutral). Forecast timelines are
the node's: a ``ForecastEngine`` fed with the bag's messages in stamp order (the case's
config, refit every wave on up to 64 waves), once with ``method: paper`` and once with
``auto``; they are cached in ``results/control/`` and every cell reuses them.

Controllers in one run: none (passive), reactive (MPC, no preview), paper (MPC + the paper's
ADMD forecast), auto (MPC + AutoForecaster), auto+band (its band hedges the preview), perfect
(the true future as preview). Scored on the same window for all: from the first forecast on.
On request (``--controllers ... limit limit+band limit-rows limit-rows+band``) also the
record's linear limit (:mod:`ship_dmd_forecast.evaluation.limit`: one VAR fitted on the first
half of the whole record, so NOT causal, a yardstick): ``limit`` forecasts from the bag's
grid at every refit of the node's ``auto`` timeline, with the rows the node had (grid
instant at or before its stamp); ``limit-rows`` re-issues it at every grid row (0.51 s);
``+band`` blends either like ``auto+band`` with a climatological band (1.645 sd of the
record's heave, roll and pitch), so the blend's weights come from its measured errors. It
needs the window in the record's second half: ``--second-half`` (or ``--start-s``) starts
the plant and the node's timelines at the record's midpoint (the node warms up afresh).
``--preview-skill`` prints the point-motion preview's NRMSE per lead of every timeline.
Limits: stroke = factor x sd(z); velocity 1.5 sd(dz/dt), acceleration 1.5 sd(d2z/dt2).
Horizon, latency and the no-preview extrapolation's decay time (1 s) are full-scale times,
Froude-scaled for kcs_basin.

Usage::

    python bench/bench_control.py [--quick] [--bags 5415m_course_keeping ...]
    python bench/bench_control.py --quick --second-half --strokes 1 --horizons 32
        --controllers none reactive paper auto auto+band perfect limit limit+band
        limit-rows limit-rows+band

(one command line).
``--quick`` uses the first 900 s of each full-scale bag (the whole kcs_basin) and a horizon
sweep of 4, 16, 64 s; the default the first 2400 s and 4, 8, 16, 32, 64 s (stroke 1 sd, no
latency). The main grid is stroke 0.5, 1, 2 sd x latency 0, 0.3 s at a 32 s horizon (full
scale). Cells run in ``--jobs`` processes, the targets' cells (1 sd) first, and are appended
to ``results/control/cells.jsonl`` as they finish; ``--report`` prints the table and draws
the figure from that file (by default beside it in ``--out``, so that a run never rewrites the
documentation: ``--report --figure docs/control/residual_vs_stroke.png`` does).
"""
import argparse
import json
import multiprocessing
import os
from pathlib import Path
import sys
import time

import numpy as np
from ship_dmd_forecast.bagio.metadata import read_run_metadata
from ship_dmd_forecast.bagio.reader import read_bag
from ship_dmd_forecast.control.closed_loop import (point_forecast, preview_at, simulate,
                                                   value_captured)
from ship_dmd_forecast.control.compensator import NO_PREVIEW_MODELS
from ship_dmd_forecast.control.deck import point_vertical_motion
from ship_dmd_forecast.engine import ForecastEngine
from ship_dmd_forecast.messages import euler_from_quaternion, NS
import yaml

ROOT = Path(__file__).resolve().parent.parent

#: Bag -> (config file, beam [m] when the metadata has none, Froude time scale, heave name).
BAGS = {
    '5415m_course_keeping': ('5415m.yaml', 19.06, 1.0, 'heave'),
    '5415m_course_keeping_noisy': ('5415m.yaml', 19.06, 1.0, 'heave'),
    '5415m_short_crested': ('5415m.yaml', 19.06, 1.0, 'heave'),
    'kcs_basin': ('kcs.yaml', None, 85.2 ** -0.5, 'z'),
}
CONTROLLERS = ('none', 'reactive', 'paper', 'auto', 'auto+band', 'perfect')
#: Run only on request: the record's linear limit (NOT causal), alone and blended, issued at
#: the node's refits and at every grid row.
OPTIONAL_CONTROLLERS = ('limit', 'limit+band', 'limit-rows', 'limit-rows+band',
                        'auto-refits', 'auto-refits+band')
MODE = {'none': 'none', 'reactive': 'reactive', 'paper': 'forecast', 'auto': 'forecast',
        'auto+band': 'band', 'perfect': 'perfect', 'limit': 'forecast', 'limit+band': 'band',
        'limit-rows': 'forecast', 'limit-rows+band': 'band', 'auto-refits': 'forecast',
        'auto-refits+band': 'band'}
TIMELINE = {'paper': 'paper', 'auto': 'auto', 'auto+band': 'auto', 'limit': 'limit',
            'limit+band': 'limit', 'limit-rows': 'limit-rows', 'limit-rows+band': 'limit-rows',
            'auto-refits': 'auto-refits', 'auto-refits+band': 'auto-refits'}
#: Half-width of a 90 % band of a normal variable [sd] (the limit's constant band).
Z90 = 1.6448536269514722
#: Leads of --preview-skill [s, full scale].
SKILL_LEADS_S = (0.5, 1.0, 2.0, 4.0, 8.0, 16.0, 32.0)
FULL_SCALE_DT = 0.1
LATENCIES_S = (0.0, 0.3)
STROKES_SD = (0.5, 1.0, 2.0)
HORIZON_S = 32.0
#: Decay time of the no-preview model's extrapolated velocity [s, full scale].
EXTRAPOLATION_S = 1.0


def deck_motion(bag):
    """Return (stamps [s], point motion [m], point, odometry) of a bag's deck point."""
    data = read_bag(bag, required=('odometry',))
    odometry = data['odometry']
    sim = data.metadata.get('simulation', {})
    spec = BAGS[Path(bag).name]
    beam = sim.get('breadth_m', spec[1])
    point = (-0.4 * sim['lpp_m'], 0.3 * beam)
    roll, pitch, _ = euler_from_quaternion(*(odometry.column(q) for q in ('qx', 'qy', 'qz',
                                                                          'qw')))
    z = point_vertical_motion(odometry.column('z'), roll, pitch, point)
    return odometry.stamps_ns, z, point, data


def timeline_of(bag, method, duration_s, cache, start_s=0.0, reissue_rows=None):
    """
    Return the node's forecasts of heave/roll/pitch, cached.

    The node is fed the bag's messages from ``start_s`` after the record's start for
    ``duration_s`` [s], with the case's configuration (``reissue_rows`` overrides its own).
    """
    length = 'whole' if np.isinf(duration_s) else f'{int(duration_s)}s'
    length += f'_from{int(start_s)}s' if start_s else ''
    spec = BAGS[Path(bag).name]
    config = yaml.safe_load((ROOT / 'config' / spec[0]).read_text())['forecaster'][
        'ros__parameters']
    config = dict(config, method=method)
    if reissue_rows is not None:
        config['reissue_rows'] = reissue_rows
    engine = ForecastEngine(config)
    # the cache is by the issue rate too: forecasts between refits change the timeline
    path = cache / (f'{Path(bag).name}_{method}_reissue{engine.config["reissue_rows"]}_'
                    f'{length}.npz')
    if path.exists():
        engine.close()
        with np.load(path) as saved:
            return {k: saved[k] for k in saved.files}
    names = list(engine.names)
    columns = [names.index(v) for v in (spec[3], 'roll', 'pitch')]
    data = read_bag(bag, required=tuple(engine.kinds))
    events = []
    start = min(int(data[k].stamps_ns[0]) for k in engine.kinds)
    for kind in engine.kinds:
        topic = data[kind]
        keep = ((topic.stamps_ns >= start + start_s * NS)
                & (topic.stamps_ns < start + (start_s + duration_s) * NS))
        events += [(int(topic.stamps_ns[i]), kind, int(i)) for i in np.flatnonzero(keep)]
    events.sort()
    out = {'stamp_ns': [], 'values': [], 'lower': [], 'upper': [], 'reissued': []}

    def collect(result):
        out['stamp_ns'].append(result.stamp_ns)
        out['reissued'].append(result.reissued)
        out['values'].append(result.values[:, columns])
        for side in ('lower', 'upper'):
            band = getattr(result, side)
            out[side].append(np.full((result.values.shape[0], 3), np.nan) if band is None
                             else band[:, columns])
        out['dt'] = result.dt

    begin = time.perf_counter()
    for stamp, kind, index in events:
        engine.push(kind, stamp, data[kind].values[index], on_forecast=collect)
    engine.close()
    saved = {k: np.asarray(v) for k, v in out.items()}
    saved['start_ns'] = np.asarray(start)
    np.savez_compressed(path, **saved)
    print(f'  {Path(bag).name} {method}: {len(out["stamp_ns"])} forecasts in '
          f'{time.perf_counter() - begin:.0f} s', flush=True)
    return saved


def forecasts(saved, point, t0_ns, offset):
    """
    Return the PointForecast list of a cached timeline on the control clock.

    A timeline's first forecast sample lies ``dt`` after its stamp, or ``first_lead_s[k]``
    after it where the timeline gives one (the limit's, on the bag's own grid).
    """
    steps = saved['values'].shape[1]
    result = []
    for k, stamp in enumerate(saved['stamp_ns']):
        first = saved['first_lead_s'][k] if 'first_lead_s' in saved else saved['dt']
        leads = first + saved['dt'] * np.arange(steps)
        lower, upper = saved['lower'][k], saved['upper'][k]
        band = {} if np.isnan(lower).any() else {'lower': lower, 'upper': upper}
        result.append(point_forecast((int(stamp) - t0_ns) / NS, leads, saved['values'][k],
                                     point, offset=offset, **band))
    return result


def limit_origins(grid_time_s, stamps_s):
    """
    Return the limit's origin on the grid of every node stamp and its first lead.

    Parameters
    ----------
    grid_time_s : ndarray, shape (K,)
        The bag's grid instants [s], increasing.
    stamps_s : ndarray, shape (B,)
        The node's forecast stamps [s] (the instant of its newest grid row), same clock.

    Returns
    -------
    origins : ndarray of int, shape (B,)
        Index of the first grid row after each stamp: the limit forecasts from the rows at
        or before the stamp, the ones the node had.
    first_lead_s : ndarray, shape (B,)
        Time from the stamp to that row [s], in (0, dt].

    """
    origins = np.searchsorted(grid_time_s, stamps_s, side='right')
    return origins, grid_time_s[origins] - stamps_s


def limit_timelines(bag, node):
    """
    Return the record's linear limit (NOT causal) as two timelines: limit and limit-rows.

    One VAR fitted on the first half of the bag's whole grid
    (:func:`ship_dmd_forecast.evaluation.limit.limit_forecasts`) forecasts heave, roll and
    pitch as many steps as the node does: ``limit`` at the stamps of the node timeline
    ``node`` (its refits), ``limit-rows`` at every grid row from the node's first stamp to one wave
    past its last (the same model re-issued at each sample). The band is climatological,
    1.645 sd of each variable over the record, so the ``+band`` controllers weight the limit
    by its measured errors.

    Raises
    ------
    ValueError
        If a stamp lies in the record's first half (the fit saw it) or past its grid, or
        the record is too short for a limit.

    """
    from ship_dmd_forecast.evaluation.cli import load_bag, read_config
    from ship_dmd_forecast.evaluation.limit import fit_limit, limit_forecasts
    spec = BAGS[Path(bag).name]
    config = read_config(ROOT / 'config' / spec[0])
    series = load_bag(bag, config)
    spw = int(config['samples_per_wave'])
    coefficients = fit_limit(series.values, spw)
    columns = [list(series.names).index(v) for v in (spec[3], 'roll', 'pitch')]
    half = Z90 * np.std(series.values[:, columns], axis=0)
    refits = ~node['reissued'] if 'reissued' in node else slice(None)
    node_s = node['stamp_ns'][refits] / NS
    if node_s[-1] >= series.time[-1]:
        raise ValueError(f'{Path(bag).name}: a node stamp lies past the grid')
    rows = (series.time >= node_s[0]) & (series.time < min(
        node_s[-1] + series.encounter_period, series.time[-1]))
    out = {}
    for name, stamps_s in (('limit', node_s), ('limit-rows', series.time[rows])):
        origins, first = limit_origins(series.time, stamps_s)
        values = limit_forecasts(series.values, origins, node['values'].shape[1], spw,
                                 coefficients)
        if np.isnan(values).any():
            raise ValueError(f'{Path(bag).name}: the limit needs the window in the second '
                             f'half of the record (from {series.time[len(series.time) // 2]:.0f}'
                             ' s on the bag clock) and a record long enough for its fit')
        values = values[:, :, columns]
        out[name] = {'stamp_ns': np.round(stamps_s * NS).astype(np.int64), 'values': values,
                     'lower': values - half, 'upper': values + half,
                     'dt': np.asarray(series.dt), 'first_lead_s': first}
    out['limit']['stamp_ns'] = node['stamp_ns']
    return out


def run_cell(z, dt, settings, timelines, start, controllers=CONTROLLERS):
    """Run ``controllers`` on one cell; return {controller: metrics}."""
    cell = {}
    for name in controllers:
        timeline = timelines[TIMELINE[name]] if name in TIMELINE else ()
        metrics = simulate(z, dt, settings, MODE[name], timeline, start=start)
        for series in ('commands', 'position', 'residual'):
            metrics.pop(series)
        cell[name] = metrics
    return cell


def cell_key(cell):
    """Return a saved cell's key: (bag, window start [s], stroke, latency, horizon)."""
    return (cell['bag'], cell.get('start_s', 0.0), cell['stroke_sd'], cell['latency_s'],
            cell['horizon_s'])


def merged(cells, no_preview=None):
    """
    Merge the saved cells by :func:`cell_key`, later runs winning.

    Only the cells run with the no-preview model ``no_preview`` (None: the default's) are
    taken; cells saved without one were run with ``'hold'``. A merged cell counts once it
    has every controller of :data:`CONTROLLERS` (the optional ones may be there too).
    """
    no_preview = no_preview or NO_PREVIEW_MODELS[0]
    out = {}
    for cell in cells:
        if cell.get('no_preview', 'hold') != no_preview:
            continue
        key = cell_key(cell)
        if key in out:
            out[key]['controllers'].update(cell['controllers'])
        else:
            out[key] = cell
    result = [c for c in out.values() if set(CONTROLLERS) <= set(c['controllers'])]
    for cell in result:
        r = cell['controllers']
        for name in r:
            r[name]['value_captured'] = value_captured(
                r[name]['cost'], r['reactive']['cost'], r['perfect']['cost'])
    return result


def prepare(bag, duration_s, cache, start_s=0.0, optional=()):
    """
    Return the plant and forecasts of one bag (timelines computed once and cached).

    The window is ``duration_s`` from ``start_s`` after the record's start [s]; the
    ``optional`` timelines (:func:`optional_timelines`) are added.
    """
    name = Path(bag).name
    scale = BAGS[name][2]
    stamps_ns, z_raw, point, _ = deck_motion(bag)
    dt = FULL_SCALE_DT * scale
    t0_ns = int(stamps_ns[0]) + int(round(start_s * NS))
    end_s = min(duration_s, (stamps_ns[-1] - t0_ns) / NS)
    t = np.arange(0.0, end_s, dt)
    offset = float(np.mean(z_raw))
    z = np.interp(t, (stamps_ns - t0_ns) / NS, z_raw) - offset
    saved = {m: timeline_of(bag, m, duration_s, cache, start_s) for m in ('paper', 'auto')}
    if 'limit' in optional:
        saved.update(limit_timelines(bag, saved['auto']))
    if 'auto-refits' in optional:     # the node's auto without forecasts between refits
        saved['auto-refits'] = timeline_of(bag, 'auto', duration_s, cache, start_s, 0)
    timelines = {m: forecasts(v, point, t0_ns, offset) for m, v in saved.items()}
    first = min(timelines[m][0].issue_time_s for m in ('paper', 'auto'))
    start = int(np.ceil(first / dt)) + 1
    limits = {'velocity': 1.5 * float(np.std(np.gradient(z, dt))),
              'acceleration': 1.5 * float(np.std(np.gradient(np.gradient(z, dt), dt)))}
    info = {'bag': name, 'start_s': start_s, 'point_m': point, 'sd_m': float(np.std(z)),
            'dt_s': dt, 'scored_from_s': start * dt, 'scored_s': (t.size - start) * dt,
            **limits, 'forecasts': {m: len(v) for m, v in timelines.items()}}
    return {'z': z, 'dt': dt, 'scale': scale, 'start': start, 'limits': limits,
            'timelines': timelines, 'info': info}


def preview_skill(plant, leads_s=SKILL_LEADS_S):
    """
    Return the NRMSE of the point-motion preview at ``leads_s`` (full scale [s]) per source.

    At every control step of the scored window (latency 0) the newest forecast of each
    timeline becomes a preview (:func:`preview_at`, anchored to the measurement) and is
    scored against the plant; ``<name> raw`` is the same without the anchor, and
    ``extrapolate`` the compensator's no-preview model (the measured velocity decaying over
    :data:`EXTRAPOLATION_S`). NRMSE = RMS error / sd of the point motion.

    Returns
    -------
    dict
        ``source -> ndarray (len(leads_s),)``.

    """
    z, dt, scale = plant['z'], plant['dt'], plant['scale']
    ahead = np.round(np.asarray(leads_s) * scale / dt).astype(int)
    leads = ahead * dt
    steps = np.arange(plant['start'], z.size - ahead[-1])
    truth = z[steps[:, None] + ahead]
    tau = EXTRAPOLATION_S * scale
    rate = (z[steps] - z[steps - 1]) / dt
    errors = {'extrapolate': z[steps, None] + rate[:, None] * tau * (
        1.0 - np.exp(-leads / tau)) - truth}
    for name, timeline in plant['timelines'].items():
        issue = np.array([f.issue_time_s for f in timeline])
        newest = np.searchsorted(issue, steps * dt, side='right') - 1
        for label, anchor in ((name, 2.0), (f'{name} raw', 0.0)):     # as simulate
            previews = np.array([
                preview_at(timeline[n], k * dt, leads, z[k], k * dt, anchor)[0]
                for k, n in zip(steps, newest) if n >= 0])
            errors[label] = previews - truth[newest >= 0]
    sd = float(np.std(z[plant['start']:]))
    return {k: np.sqrt(np.mean(np.square(e), axis=0)) / sd for k, e in errors.items()}


def cell_grid(bags, horizons_s, strokes_sd=STROKES_SD):
    """Return the (bag, stroke factor, latency, horizon) cells, the targets' cells first."""
    main = [(b, s, lat, HORIZON_S) for s in sorted(strokes_sd, key=lambda s: abs(s - 1.0))
            for lat in LATENCIES_S for b in bags]
    return main + [(b, 1.0, 0.0, h) for h in horizons_s if h != HORIZON_S for b in bags]


_PLANTS = {}


def bench_cell(bag, stroke_sd, latency, horizon, duration_s, cache, no_preview,
               controllers=CONTROLLERS, start_s=0.0):
    """Run one cell (every controller); the bag's plant is prepared once per process."""
    key = (str(bag), duration_s, start_s, optional_timelines(controllers))
    if key not in _PLANTS:
        _PLANTS[key] = prepare(bag, duration_s, cache, start_s, key[-1])
    plant = _PLANTS[key]
    dt, scale = plant['dt'], plant['scale']
    settings = dict(plant['limits'], stroke=stroke_sd * plant['info']['sd_m'],
                    horizon_s=horizon * scale, latency_s=round(latency * scale / dt) * dt,
                    no_preview=no_preview, extrapolation_s=EXTRAPOLATION_S * scale)
    begin = time.perf_counter()
    result = run_cell(plant['z'], dt, settings, plant['timelines'], plant['start'],
                      controllers)
    print(f'{Path(bag).name} stroke {stroke_sd} sd latency {latency} s horizon {horizon} s '
          f'({time.perf_counter() - begin:.0f} s): ' + ', '.join(
              f'{c} {r["rms_ratio"]:.3f}' for c, r in result.items()), flush=True)
    return {'bag': Path(bag).name, 'start_s': start_s, 'stroke_sd': stroke_sd,
            'latency_s': latency, 'horizon_s': horizon, 'no_preview': no_preview,
            'controllers': result, 'info': plant['info']}


def record_half_s(bag):
    """Return half a bag's duration [s] from its run metadata, rounded up to a second."""
    return float(np.ceil(0.5 * read_run_metadata(Path(bag))['duration_s']))


def optional_timelines(controllers):
    """Return the optional timelines ``controllers`` need: ``'limit'``, ``'auto-refits'``."""
    needed = {TIMELINE[c] for c in controllers if c in OPTIONAL_CONTROLLERS}
    return tuple(sorted({'limit' if name.startswith('limit') else name for name in needed}))


def table(cells):
    """Return the markdown tables of the cells: RMS, value captured, hits, step times; p99."""
    order = sorted(cells, key=lambda c: (list(BAGS).index(c['bag']), c.get('start_s', 0.0),
                                         c['horizon_s'], c['latency_s'], c['stroke_sd']))
    shown = CONTROLLERS + tuple(c for c in OPTIONAL_CONTROLLERS
                                if all(c in cell['controllers'] for cell in cells))
    valued = [c for c in shown if c not in ('none', 'reactive', 'perfect')]
    head = '| bag | stroke/sd | latency s | horizon s | '
    rms = [head + ' | '.join(shown) + f' | value {" / ".join(valued)} | limit hits'
           ' | step p50 / p99 ms |', '|' + '---|' * (7 + len(shown))]
    p99 = [head + ' | '.join(shown) + ' |', '|' + '---|' * (4 + len(shown))]
    for cell in order:
        r = cell['controllers']
        start = f' from {cell["start_s"]:.0f} s' if cell.get('start_s') else ''
        key = (f'| {cell["bag"]}{start} | {cell["stroke_sd"]} | {cell["latency_s"]} | '
               f'{cell["horizon_s"]} | ')
        hits = sum(m['limit_hits'] for m in r.values())
        value = ' / '.join(f'{r[c]["value_captured"]:.2f}' for c in valued)
        rms.append(key + ' | '.join(f'{r[c]["rms_ratio"]:.3f}' for c in shown)
                   + f' | {value} | {hits} | {1e3 * r["auto+band"]["step_p50_s"]:.2f} / '
                     f'{1e3 * r["auto+band"]["step_p99_s"]:.2f} |')
        p99.append(key + ' | '.join(f'{r[c]["p99_ratio"]:.3f}' for c in shown) + ' |')
    return ('Residual RMS / uncompensated RMS; value captured; limit hits of all controllers; '
            'auto+band step time\n\n' + '\n'.join(rms)
            + '\n\nResidual p99 / uncompensated p99 (|z|)\n\n' + '\n'.join(p99))


def skill_table(plants):
    """Return the markdown table of :func:`preview_skill` for each prepared plant."""
    lines = ['| bag | preview | ' + ' | '.join(f'{lead:g} s' for lead in SKILL_LEADS_S)
             + ' |', '|' + '---|' * (2 + len(SKILL_LEADS_S))]
    for plant in plants:
        info = plant['info']
        start = f' from {info["start_s"]:.0f} s' if info['start_s'] else ''
        for source, nrmse in preview_skill(plant).items():
            lines.append(f'| {info["bag"]}{start} | {source} | '
                         + ' | '.join(f'{v:.3f}' for v in nrmse) + ' |')
    return ('Point-motion preview NRMSE (RMS error / sd of the motion) per lead, every control '
            'step of the scored window, latency 0\n\n' + '\n'.join(lines))


def figure(cells, path):
    """Draw residual RMS ratio against stroke per controller, one panel per bag."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    bags = [b for b in BAGS if any(c['bag'] == b for c in cells)]
    columns = min(2, len(bags))
    fig, axes = plt.subplots(-(-len(bags) // columns), columns, figsize=(6.0 * columns,
                             4.2 * -(-len(bags) // columns)), squeeze=False)
    for ax in axes.flat[len(bags):]:
        ax.set_visible(False)
    for ax, bag in zip(axes.flat, bags):
        for latency, style in zip(LATENCIES_S, ('-', '--')):
            rows = [c for c in cells if c['bag'] == bag and c['latency_s'] == latency
                    and c['horizon_s'] == HORIZON_S]
            rows.sort(key=lambda c: c['stroke_sd'])
            for index, name in enumerate(CONTROLLERS):
                ax.plot([c['stroke_sd'] for c in rows],
                        [c['controllers'][name]['rms_ratio'] for c in rows], style,
                        marker='o', color=f'C{index}',
                        label=f'{name}' if latency == 0.0 else None)
        ax.set_title(f'{bag}, horizon 32 s (dashed: 0.3 s latency)', fontsize=9)
        ax.set_xlabel('stroke / sd of point motion [-]')
        ax.set_ylabel('residual RMS / uncompensated RMS [-]')
        ax.grid(alpha=0.3)
    axes.flat[0].legend(fontsize=8)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)


def main():
    """Run the bench and print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--bags', nargs='+', default=list(BAGS), choices=list(BAGS))
    parser.add_argument('--bag-dir', type=Path, default=ROOT / 'bags',
                        help='directory of the bags (for example fresh simulator seeds from '
                        'make_bags --seed; give them their own --out, the cache is by name)')
    parser.add_argument('--quick', action='store_true')
    parser.add_argument('--duration-s', type=float, default=None,
                        help='first seconds of each full-scale bag (default 2400, quick 900)')
    parser.add_argument('--jobs', type=int, default=1, help='bags run in parallel processes')
    parser.add_argument('--no-preview', default='extrapolate', choices=NO_PREVIEW_MODELS,
                        help="the compensator's prediction without a preview")
    parser.add_argument('--controllers', nargs='+', default=list(CONTROLLERS),
                        choices=CONTROLLERS + OPTIONAL_CONTROLLERS,
                        help='run only these (merged with saved cells); limit*: the linear '
                        'limit, NOT causal, needs --second-half')
    parser.add_argument('--start-s', type=float, default=0.0,
                        help='window start after the record start [s, full-scale bags]: the '
                        'plant and the node timelines begin there')
    parser.add_argument('--second-half', action='store_true',
                        help="start each full-scale bag's window at its record's midpoint "
                        "(run metadata's duration_s / 2): the limit's held-out half")
    parser.add_argument('--strokes', nargs='+', type=float, default=list(STROKES_SD),
                        help='stroke / sd of the main grid')
    parser.add_argument('--horizons', nargs='+', type=float, default=None,
                        help='horizon sweep [s, full scale] (stroke 1 sd, no latency)')
    parser.add_argument('--skip-done', action='store_true',
                        help='skip the cells saved with every controller')
    parser.add_argument('--step-time', action='store_true',
                        help='only time the MPC steps (wall and thread CPU) on the first bag')
    parser.add_argument('--preview-skill', action='store_true',
                        help='only print the preview NRMSE per lead of every timeline')
    parser.add_argument('--report', action='store_true',
                        help='only print the table and draw the figure of the saved cells')
    parser.add_argument('--out', type=Path, default=ROOT / 'results' / 'control')
    parser.add_argument('--figure', type=Path,
                        help='the figure [default: OUT/residual_vs_stroke.png]')
    args = parser.parse_args()
    args.figure = args.figure or args.out / 'residual_vs_stroke.png'
    duration = args.duration_s or (900.0 if args.quick else 2400.0)
    horizons = args.horizons or ((4.0, 16.0, 64.0) if args.quick
                                 else (4.0, 8.0, 16.0, 32.0, 64.0))
    args.out.mkdir(parents=True, exist_ok=True)
    if args.step_time:
        times = step_times(args.bag_dir / args.bags[0], duration, args.out)
        print(f'{args.bags[0]}, 32 s horizon, 10 Hz, load {os.getloadavg()[0]:.1f}: step '
              + ', '.join(f'{k} p50 {1e3 * v[0]:.2f} ms p99 {1e3 * v[1]:.2f} ms'
                          for k, v in times.items()))
        return
    cells_path = args.out / 'cells.jsonl'
    # kcs_basin (150 s) is used whole
    lengths = {n: duration if BAGS[n][2] == 1.0 else np.inf for n in args.bags}
    starts = {n: (record_half_s(args.bag_dir / n) if args.second_half else args.start_s)
              if BAGS[n][2] == 1.0 else 0.0 for n in args.bags}
    optional = optional_timelines(args.controllers)
    if args.preview_skill:
        print(skill_table([prepare(args.bag_dir / n, lengths[n], args.out, starts[n], optional)
                           for n in args.bags]))
        return
    if not args.report:
        work = [(args.bag_dir / b, s, lat, h, lengths[b], args.out, args.no_preview,
                 args.controllers, starts[b])
                for b, s, lat, h in cell_grid(args.bags, horizons, args.strokes)]
        if args.skip_done:
            done = {cell_key(c) for c in merged(_saved(cells_path), args.no_preview)}
            work = [w for w in work if (w[0].name, w[8], *w[1:4]) not in done]
        context = multiprocessing.get_context('spawn')
        with context.Pool(args.jobs) as pool, cells_path.open('a') as sink:
            # timelines first, one bag per process, then the cells in priority order
            pool.starmap(prepare, [(args.bag_dir / n, lengths[n], args.out, starts[n], optional)
                                   for n in args.bags])
            for cell in pool.imap_unordered(_bench_cell, work):
                sink.write(json.dumps(cell, default=float) + '\n')
                sink.flush()
    cells = merged(_saved(cells_path), args.no_preview)
    stamp = time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())
    print(f'\n{stamp}, load {os.getloadavg()[0]:.1f}, command: {" ".join(sys.argv)}')
    for info in {cell_key(c)[:2]: c['info'] for c in cells}.values():
        print(json.dumps(info))
    print(table(cells))
    figure(cells, args.figure)


def step_times(bag, duration_s, cache, steps=3000):
    """Time one MPC + auto + band at a 32 s horizon, 10 Hz, 1 sd stroke: wall and CPU [s]."""
    from ship_dmd_forecast.control.closed_loop import preview_at
    from ship_dmd_forecast.control.compensator import HeaveCompensator
    plant = prepare(bag, duration_s, cache)
    z, dt, timeline = plant['z'], plant['dt'], plant['timelines']['auto']
    comp = HeaveCompensator(dt, HORIZON_S, plant['info']['sd_m'], **plant['limits'])
    issue = np.array([f.issue_time_s for f in timeline])
    wall, cpu = [], []
    for k in range(plant['start'], min(plant['start'] + steps, z.size)):
        forecast = timeline[np.searchsorted(issue, k * dt, side='right') - 1]
        preview, lower, upper = preview_at(forecast, k * dt, comp.leads_s, z[k], k * dt)
        begin, begin_cpu = time.perf_counter(), time.thread_time()
        comp.step(z[k], preview, lower, upper)
        cpu.append(time.thread_time() - begin_cpu)
        wall.append(time.perf_counter() - begin)
    return {name: (float(np.median(v)), float(np.percentile(v, 99)))
            for name, v in (('wall', wall), ('cpu', cpu))}


def _saved(path):
    if not path.exists():
        return []
    return [json.loads(line) for line in path.read_text().splitlines() if line]


def _bench_cell(args):
    return bench_cell(*args)


if __name__ == '__main__':
    main()
