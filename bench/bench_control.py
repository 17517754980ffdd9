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
Limits: stroke = factor x sd(z); velocity 1.5 sd(dz/dt), acceleration 1.5 sd(d2z/dt2).
Horizon, latency and the no-preview extrapolation's decay time (1 s) are full-scale times,
Froude-scaled for kcs_basin.

Usage::

    python bench/bench_control.py [--quick] [--bags 5415m_course_keeping ...]

``--quick`` uses the first 900 s of each full-scale bag (the whole kcs_basin) and a horizon
sweep of 4, 16, 64 s; the default the first 2400 s and 4, 8, 16, 32, 64 s (stroke 1 sd, no
latency). The main grid is stroke 0.5, 1, 2 sd x latency 0, 0.3 s at a 32 s horizon (full
scale). Cells run in ``--jobs`` processes, the targets' cells (1 sd) first, and are appended
to ``results/control/cells.jsonl`` as they finish; ``--report`` prints the table and draws
the figure (``docs/control/residual_vs_stroke.png``) from that file.
"""
import argparse
import json
import multiprocessing
import os
from pathlib import Path
import sys
import time

import numpy as np
from ship_dmd_forecast.bagio.reader import read_bag
from ship_dmd_forecast.control.closed_loop import point_forecast, simulate, value_captured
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
MODE = {'none': 'none', 'reactive': 'reactive', 'paper': 'forecast', 'auto': 'forecast',
        'auto+band': 'band', 'perfect': 'perfect'}
TIMELINE = {'paper': 'paper', 'auto': 'auto', 'auto+band': 'auto'}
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


def timeline_of(bag, method, duration_s, cache):
    """Return the node's forecasts of heave/roll/pitch over the first ``duration_s``, cached."""
    length = 'whole' if np.isinf(duration_s) else f'{int(duration_s)}s'
    path = cache / f'{Path(bag).name}_{method}_{length}.npz'
    if path.exists():
        with np.load(path) as saved:
            return {k: saved[k] for k in saved.files}
    spec = BAGS[Path(bag).name]
    config = yaml.safe_load((ROOT / 'config' / spec[0]).read_text())['forecaster'][
        'ros__parameters']
    config = dict(config, method=method)
    engine = ForecastEngine(config)
    names = list(engine.names)
    columns = [names.index(v) for v in (spec[3], 'roll', 'pitch')]
    data = read_bag(bag, required=tuple(engine.kinds))
    events = []
    start = min(int(data[k].stamps_ns[0]) for k in engine.kinds)
    for kind in engine.kinds:
        topic = data[kind]
        keep = topic.stamps_ns < start + duration_s * NS
        events += [(int(s), kind, i) for i, s in enumerate(topic.stamps_ns[keep])]
    events.sort()
    out = {'stamp_ns': [], 'values': [], 'lower': [], 'upper': []}

    def collect(result):
        out['stamp_ns'].append(result.stamp_ns)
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
    """Return the PointForecast list of a cached timeline on the control clock."""
    steps = saved['values'].shape[1]
    leads = saved['dt'] * np.arange(1, steps + 1)
    result = []
    for k, stamp in enumerate(saved['stamp_ns']):
        lower, upper = saved['lower'][k], saved['upper'][k]
        band = {} if np.isnan(lower).any() else {'lower': lower, 'upper': upper}
        result.append(point_forecast((int(stamp) - t0_ns) / NS, leads, saved['values'][k],
                                     point, offset=offset, **band))
    return result


def run_cell(z, dt, settings, timelines, start, controllers=CONTROLLERS):
    """Run ``controllers`` on one cell; return {controller: metrics}."""
    cell = {}
    for name in controllers:
        timeline = timelines.get(TIMELINE.get(name), ())
        metrics = simulate(z, dt, settings, MODE[name], timeline, start=start)
        for series in ('commands', 'position', 'residual'):
            metrics.pop(series)
        cell[name] = metrics
    return cell


def merged(cells, no_preview=None):
    """
    Merge the saved cells by (bag, stroke, latency, horizon), later runs winning.

    Only the cells run with the no-preview model ``no_preview`` (None: the default's) are
    taken; cells saved without one were run with ``'hold'``.
    """
    no_preview = no_preview or NO_PREVIEW_MODELS[0]
    out = {}
    for cell in cells:
        if cell.get('no_preview', 'hold') != no_preview:
            continue
        key = (cell['bag'], cell['stroke_sd'], cell['latency_s'], cell['horizon_s'])
        if key in out:
            out[key]['controllers'].update(cell['controllers'])
        else:
            out[key] = cell
    result = [c for c in out.values() if set(c['controllers']) == set(CONTROLLERS)]
    for cell in result:
        r = cell['controllers']
        for name in CONTROLLERS:
            r[name]['value_captured'] = value_captured(
                r[name]['cost'], r['reactive']['cost'], r['perfect']['cost'])
    return result


def prepare(bag, duration_s, cache):
    """Return the plant and forecasts of one bag (timelines computed once and cached)."""
    name = Path(bag).name
    scale = BAGS[name][2]
    stamps_ns, z_raw, point, _ = deck_motion(bag)
    dt = FULL_SCALE_DT * scale
    t0_ns = int(stamps_ns[0])
    end_s = min(duration_s, (stamps_ns[-1] - t0_ns) / NS)
    t = np.arange(0.0, end_s, dt)
    offset = float(np.mean(z_raw))
    z = np.interp(t, (stamps_ns - t0_ns) / NS, z_raw) - offset
    timelines = {m: forecasts(timeline_of(bag, m, duration_s, cache), point, t0_ns, offset)
                 for m in ('paper', 'auto')}
    first = min(f[0].issue_time_s for f in timelines.values())
    start = int(np.ceil(first / dt)) + 1
    limits = {'velocity': 1.5 * float(np.std(np.gradient(z, dt))),
              'acceleration': 1.5 * float(np.std(np.gradient(np.gradient(z, dt), dt)))}
    info = {'bag': name, 'point_m': point, 'sd_m': float(np.std(z)), 'dt_s': dt,
            'scored_from_s': start * dt, 'scored_s': (t.size - start) * dt, **limits,
            'forecasts': {m: len(v) for m, v in timelines.items()}}
    return {'z': z, 'dt': dt, 'scale': scale, 'start': start, 'limits': limits,
            'timelines': timelines, 'info': info}


def cell_grid(bags, horizons_s, strokes_sd=STROKES_SD):
    """Return the (bag, stroke factor, latency, horizon) cells, the targets' cells first."""
    main = [(b, s, lat, HORIZON_S) for s in sorted(strokes_sd, key=lambda s: abs(s - 1.0))
            for lat in LATENCIES_S for b in bags]
    return main + [(b, 1.0, 0.0, h) for h in horizons_s if h != HORIZON_S for b in bags]


_PLANTS = {}


def bench_cell(bag, stroke_sd, latency, horizon, duration_s, cache, no_preview,
               controllers=CONTROLLERS):
    """Run one cell (every controller); the bag's plant is prepared once per process."""
    key = (str(bag), duration_s)
    if key not in _PLANTS:
        _PLANTS[key] = prepare(bag, duration_s, cache)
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
    return {'bag': Path(bag).name, 'stroke_sd': stroke_sd, 'latency_s': latency,
            'horizon_s': horizon, 'no_preview': no_preview, 'controllers': result,
            'info': plant['info']}


def table(cells):
    """Return the markdown tables of the cells: RMS, value captured, hits, step times; p99."""
    order = sorted(cells, key=lambda c: (list(BAGS).index(c['bag']), c['horizon_s'],
                                         c['latency_s'], c['stroke_sd']))
    head = '| bag | stroke/sd | latency s | horizon s | '
    rms = [head + ' | '.join(CONTROLLERS) + ' | value paper / auto / auto+band | limit hits'
           ' | step p50 / p99 ms |', '|' + '---|' * (7 + len(CONTROLLERS))]
    p99 = [head + ' | '.join(CONTROLLERS) + ' |', '|' + '---|' * (4 + len(CONTROLLERS))]
    for cell in order:
        r = cell['controllers']
        key = (f'| {cell["bag"]} | {cell["stroke_sd"]} | {cell["latency_s"]} | '
               f'{cell["horizon_s"]} | ')
        hits = sum(m['limit_hits'] for m in r.values())
        value = ' / '.join(f'{r[c]["value_captured"]:.2f}' for c in ('paper', 'auto',
                                                                     'auto+band'))
        rms.append(key + ' | '.join(f'{r[c]["rms_ratio"]:.3f}' for c in CONTROLLERS)
                   + f' | {value} | {hits} | {1e3 * r["auto+band"]["step_p50_s"]:.2f} / '
                     f'{1e3 * r["auto+band"]["step_p99_s"]:.2f} |')
        p99.append(key + ' | '.join(f'{r[c]["p99_ratio"]:.3f}' for c in CONTROLLERS) + ' |')
    return ('Residual RMS / uncompensated RMS; value captured; limit hits of all controllers; '
            'auto+band step time\n\n' + '\n'.join(rms)
            + '\n\nResidual p99 / uncompensated p99 (|z|)\n\n' + '\n'.join(p99))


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
                        choices=CONTROLLERS, help='run only these (merged with saved cells)')
    parser.add_argument('--strokes', nargs='+', type=float, default=list(STROKES_SD),
                        help='stroke / sd of the main grid')
    parser.add_argument('--horizons', nargs='+', type=float, default=None,
                        help='horizon sweep [s, full scale] (stroke 1 sd, no latency)')
    parser.add_argument('--skip-done', action='store_true',
                        help='skip the cells saved with every controller')
    parser.add_argument('--step-time', action='store_true',
                        help='only time the MPC steps (wall and thread CPU) on the first bag')
    parser.add_argument('--report', action='store_true',
                        help='only print the table and draw the figure of the saved cells')
    parser.add_argument('--out', type=Path, default=ROOT / 'results' / 'control')
    parser.add_argument('--figure', type=Path,
                        default=ROOT / 'docs' / 'control' / 'residual_vs_stroke.png')
    args = parser.parse_args()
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
    if not args.report:
        # kcs_basin (150 s) is used whole
        lengths = {n: duration if BAGS[n][2] == 1.0 else np.inf for n in args.bags}
        work = [(args.bag_dir / b, s, lat, h, lengths[b], args.out, args.no_preview,
                 args.controllers)
                for b, s, lat, h in cell_grid(args.bags, horizons, args.strokes)]
        if args.skip_done:
            done = {(c['bag'], c['stroke_sd'], c['latency_s'], c['horizon_s'])
                    for c in merged(_saved(cells_path), args.no_preview)}
            work = [w for w in work if (w[0].name, *w[1:4]) not in done]
        context = multiprocessing.get_context('spawn')
        with context.Pool(args.jobs) as pool, cells_path.open('a') as sink:
            # timelines first, one bag per process, then the cells in priority order
            pool.starmap(prepare, [(args.bag_dir / n, lengths[n], args.out)
                                   for n in args.bags])
            for cell in pool.imap_unordered(_bench_cell, work):
                sink.write(json.dumps(cell, default=float) + '\n')
                sink.flush()
    cells = merged(_saved(cells_path), args.no_preview)
    stamp = time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())
    print(f'\n{stamp}, load {os.getloadavg()[0]:.1f}, command: {" ".join(sys.argv)}')
    for info in {c['bag']: c['info'] for c in cells}.values():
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
