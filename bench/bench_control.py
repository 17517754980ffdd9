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

Usage::

    python bench/bench_control.py [--quick] [--bags 5415m_course_keeping ...]

``--quick`` uses the first 900 s of each full-scale bag (the whole kcs_basin) and a horizon
sweep of 4, 16, 64 s; the default the first 2400 s and 4, 8, 16, 32, 64 s.
"""
import argparse
import json
import multiprocessing
import os
from pathlib import Path
import sys
import time

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from ship_dmd_forecast.bagio.reader import read_bag  # noqa: E402
from ship_dmd_forecast.control.closed_loop import point_forecast, simulate  # noqa: E402
from ship_dmd_forecast.control.closed_loop import value_captured  # noqa: E402
from ship_dmd_forecast.control.compensator import NO_PREVIEW_MODELS  # noqa: E402
from ship_dmd_forecast.control.deck import point_vertical_motion  # noqa: E402
from ship_dmd_forecast.engine import ForecastEngine  # noqa: E402
from ship_dmd_forecast.messages import euler_from_quaternion, NS  # noqa: E402
import yaml  # noqa: E402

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


def run_cell(z, dt, settings, timelines, start):
    """Run every controller on one cell; return {controller: metrics}."""
    cell = {}
    for name in CONTROLLERS:
        timeline = timelines.get(TIMELINE.get(name), ())
        metrics = simulate(z, dt, settings, MODE[name], timeline, start=start)
        for series in ('commands', 'position', 'residual'):
            metrics.pop(series)
        cell[name] = metrics
    for name in CONTROLLERS:
        cell[name]['value_captured'] = value_captured(
            cell[name]['cost'], cell['reactive']['cost'], cell['perfect']['cost'])
    return cell


def bench_bag(bag, duration_s, horizons_s, cache, no_preview='hold'):
    """Return the cells of one bag: (stroke factor, latency, horizon) -> controllers."""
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
    sd = float(np.std(z))
    limits = {'velocity': 1.5 * float(np.std(np.gradient(z, dt))),
              'acceleration': 1.5 * float(np.std(np.gradient(np.gradient(z, dt), dt)))}
    cells = []
    grid = [(s, lat, HORIZON_S) for s in STROKES_SD for lat in LATENCIES_S]
    grid += [(1.0, 0.0, h) for h in horizons_s if h != HORIZON_S]
    for stroke_sd, latency, horizon in grid:
        settings = dict(limits, stroke=stroke_sd * sd, horizon_s=horizon * scale,
                        latency_s=round(latency * scale / dt) * dt, no_preview=no_preview)
        begin = time.perf_counter()
        result = run_cell(z, dt, settings, timelines, start)
        cells.append({'bag': name, 'stroke_sd': stroke_sd, 'latency_s': latency,
                      'horizon_s': horizon, 'controllers': result})
        print(f'{name} stroke {stroke_sd} sd latency {latency} s horizon {horizon} s '
              f'({time.perf_counter() - begin:.0f} s): ' + ', '.join(
                  f'{c} {r["rms_ratio"]:.3f}/{r["value_captured"]:.2f}'
                  for c, r in result.items()), flush=True)
    info = {'bag': name, 'point_m': point, 'sd_m': sd, 'dt_s': dt, 'scored_from_s': start * dt,
            'scored_s': (t.size - start) * dt, **limits,
            'forecasts': {m: len(v) for m, v in timelines.items()}}
    return info, cells


def table(cells):
    """Return the markdown table of the cells."""
    lines = ['| bag | stroke/sd | latency s | horizon s | ' + ' | '.join(
        f'{c} rms / value' for c in CONTROLLERS) + ' | limit hits | step p50/p99 ms (auto) |',
        '|' + '---|' * (6 + len(CONTROLLERS))]
    for cell in cells:
        r = cell['controllers']
        hits = sum(m['limit_hits'] for m in r.values())
        lines.append(f'| {cell["bag"]} | {cell["stroke_sd"]} | {cell["latency_s"]} | '
                     f'{cell["horizon_s"]} | ' + ' | '.join(
                         f'{r[c]["rms_ratio"]:.3f} / {r[c]["value_captured"]:.2f}'
                         for c in CONTROLLERS)
                     + f' | {hits} | {1e3 * r["auto"]["step_p50_s"]:.2f} / '
                       f'{1e3 * r["auto"]["step_p99_s"]:.2f} |')
    return '\n'.join(lines)


def figure(cells, path):
    """Draw residual RMS ratio against stroke per controller, one panel per bag."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    bags = list(dict.fromkeys(c['bag'] for c in cells))
    fig, axes = plt.subplots(1, len(bags), figsize=(4.2 * len(bags), 3.6), squeeze=False)
    for ax, bag in zip(axes[0], bags):
        for latency, style in zip(LATENCIES_S, ('-', '--')):
            rows = [c for c in cells if c['bag'] == bag and c['latency_s'] == latency
                    and c['horizon_s'] == HORIZON_S]
            rows.sort(key=lambda c: c['stroke_sd'])
            for index, name in enumerate(CONTROLLERS):
                ax.plot([c['stroke_sd'] for c in rows],
                        [c['controllers'][name]['rms_ratio'] for c in rows], style,
                        marker='o', color=f'C{index}',
                        label=f'{name}' if latency == 0.0 else None)
        ax.set_title(f'{bag} (dashed: 0.3 s latency)', fontsize=8)
        ax.set_xlabel('stroke / sd of point motion [-]')
        ax.set_ylabel('residual RMS / uncompensated RMS [-]')
        ax.grid(alpha=0.3)
    axes[0][0].legend(fontsize=7)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)


def main():
    """Run the bench and print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--bags', nargs='+', default=list(BAGS))
    parser.add_argument('--quick', action='store_true')
    parser.add_argument('--duration-s', type=float, default=None,
                        help='first seconds of each full-scale bag (default 2400, quick 900)')
    parser.add_argument('--jobs', type=int, default=1, help='bags run in parallel processes')
    parser.add_argument('--no-preview', default='hold', choices=NO_PREVIEW_MODELS,
                        help="the compensator's prediction without a preview")
    parser.add_argument('--out', type=Path, default=ROOT / 'results' / 'control')
    parser.add_argument('--figure', type=Path,
                        default=ROOT / 'docs' / 'control' / 'residual_vs_stroke.png')
    args = parser.parse_args()
    duration = args.duration_s or (900.0 if args.quick else 2400.0)
    horizons = (4.0, 16.0, 64.0) if args.quick else (4.0, 8.0, 16.0, 32.0, 64.0)
    args.out.mkdir(parents=True, exist_ok=True)
    # kcs_basin (150 s) is used whole
    work = [(ROOT / 'bags' / name, duration if BAGS[name][2] == 1.0 else np.inf, horizons,
             args.out, args.no_preview) for name in args.bags]
    if args.jobs > 1:
        with multiprocessing.get_context('spawn').Pool(args.jobs) as pool:
            results = pool.starmap(bench_bag, work)
    else:
        results = [bench_bag(*item) for item in work]
    infos = [info for info, _ in results]
    cells = [cell for _, bag_cells in results for cell in bag_cells]
    stamp = time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())
    print(f'\n{stamp}, load {os.getloadavg()[0]:.1f}, command: {" ".join(sys.argv)}')
    for info in infos:
        print(json.dumps(info))
    print(table(cells))
    (args.out / 'bench_control.json').write_text(json.dumps(
        {'date': stamp, 'load': os.getloadavg(), 'argv': sys.argv, 'bags': infos,
         'cells': cells}, indent=1, default=float))
    figure(cells, args.figure)


if __name__ == '__main__':
    main()
