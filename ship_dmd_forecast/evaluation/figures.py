# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
The paper's six figure families and ``report.md`` (optional extra ``report``: matplotlib).

Per series (bag) ``figures/<bag>/``:

1. ``fig1_dmd_medians.png``: standard DMD medians of NRMSE, NAMMAE, R, AAM versus NIW, one
   line per NOW.
2. ``fig2a_derivatives.png`` and ``fig2b_shifts.png``: NRMSE box plots at the longest NOW
   (4 by default) of ADMD with derivatives (NDE levels, NTS = 0) and with shifts (NTS
   levels, NDE = 0) versus NIW.
3. ``fig3_factorial.png``: median NRMSE over (NTS, NDE) for every (NIW, NOW), best setup
   starred.
4. ``fig4_example.png``: one random window (window 0 of the seeded draw): last input waves,
   true future and the forecasts of DMD and of the best ADMD (in-sample choice at the
   longest NOW, same NIW for both), standardised variables, time in encounter periods,
   per-variable NRMSE in the titles.
5. ``fig5_xcorr.png``: per variable, the maximum past/future cross-correlation
   (:func:`.design.max_cross_correlation`) versus NRMSE for DMD and the best ADMD, with the
   Pearson correlation of each cloud.
6. ``fig6a_modes.png`` (complex frequencies per mode rank with inter-quartile bands, and
   participation versus frequency) and ``fig6b_shapes.png`` (median magnitude of every
   mode-shape component with its IQR, modes sorted by frequency).
7. ``fig7_skill_horizon.png`` (not in the paper): median NRMSE against NOW for every
   method, with its inter-quartile band, held out (families chosen on the even-numbered
   windows, all scored on the odd-numbered ones; :func:`.summary.skill`).
"""
import math
import pathlib

import numpy as np

from . import short_history
from .comparison import headline_lines, METHOD_NAMES, skill_table
from .results import AUTO, DMD, window_scores


def _pyplot():
    try:
        import matplotlib
    except ImportError as error:     # pragma: no cover - depends on the installation
        raise ValueError('figures need matplotlib: pip install "ship_dmd_forecast[report]", '
                         'or pass --no-figures') from error
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    return plt


def _horizon(design):
    return 4 if 4 in design.now else max(design.now)


def _has_dmd(design):
    return 0 in design.nde and 0 in design.nts


def _best_admd(summary_bag, now):
    for row in summary_bag['headline_in_sample']:
        if row['now'] == now and 'best_admd' in row:
            entry = row['best_admd']
            return entry['niw'], entry['nde'], entry['nts']
    return None


def figure_dmd_medians(plt, bag, design, path):
    """Figure 1: standard DMD medians of the four metrics versus NIW and NOW."""
    fig, axes = plt.subplots(1, 4, figsize=(14, 3.4))
    titles = {'nrmse': 'NRMSE (lower is better)', 'nammae': 'NAMMAE (lower is better)',
              'r': 'R (higher is better)', 'aam': 'AAM (higher is better)'}
    for ax, metric in zip(axes, ('nrmse', 'nammae', 'r', 'aam')):
        for now in design.now:
            medians = [np.nanmedian(window_scores(bag, (DMD, niw, 0, 0), now, design, metric))
                       for niw in design.niw]
            ax.plot(range(len(design.niw)), medians, marker='o', label=f'NOW = {now}')
        ax.set_xticks(range(len(design.niw)), [str(n) for n in design.niw])
        ax.set_xlabel('NIW [encounter waves]')
        ax.set_ylabel(f"{metric.upper() if metric != 'r' else 'R'} [-]")
        ax.set_title(titles[metric], fontsize=10)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.suptitle(f'{bag.series.label}: standard DMD, medians over {len(bag.origins)} windows')
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _boxes(plt, bag, design, now, levels, key_of, label_of, title, path):
    fig, ax = plt.subplots(figsize=(10, 4))
    width = 0.8 / len(levels)
    colours = plt.cm.viridis(np.linspace(0.05, 0.9, len(levels)))
    handles = []
    for j, level in enumerate(levels):
        data = [window_scores(bag, key_of(niw, level), now, design)
                for niw in design.niw]
        data = [d[np.isfinite(d)] for d in data]
        positions = np.arange(len(design.niw)) + (j - (len(levels) - 1) / 2) * width
        parts = ax.boxplot(data, positions=positions, widths=width * 0.9, patch_artist=True,
                           showfliers=False, manage_ticks=False)
        for box in parts['boxes']:
            box.set_facecolor(colours[j])
        handles.append(parts['boxes'][0])
    ax.legend(handles, [label_of(level) for level in levels], fontsize=8, ncol=len(levels))
    ax.set_xticks(range(len(design.niw)), [str(n) for n in design.niw])
    ax.set_xlabel('NIW [encounter waves]')
    ax.set_ylabel(f'NRMSE at NOW = {now} [-]')
    ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3, axis='y')
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def figure_boxplots(plt, bag, design, paths):
    """Figure 2: NRMSE box plots with derivatives (NTS = 0) and with shifts (NDE = 0)."""
    now = _horizon(design)
    written = []
    if 0 in design.nts:
        _boxes(plt, bag, design, now, design.nde, lambda niw, nde: (DMD, niw, nde, 0),
               lambda nde: f'NDE = {nde}',
               f'{bag.series.label}: ADMD with derivatives (NTS = 0), whiskers 1.5 IQR',
               paths[0])
        written.append(paths[0])
    if 0 in design.nde:
        _boxes(plt, bag, design, now, design.nts, lambda niw, nts: (DMD, niw, 0, nts),
               lambda nts: f'NTS = {nts}',
               f'{bag.series.label}: ADMD with time shifts (NDE = 0), whiskers 1.5 IQR',
               paths[1])
        written.append(paths[1])
    return written


def figure_factorial(plt, bag, design, path):
    """Figure 3: median NRMSE over (NTS, NDE) per (NIW, NOW), best setup starred."""
    rows, cols = len(design.niw), len(design.now)
    medians = np.array([[[[np.nanmedian(window_scores(bag, (DMD, niw, nde, nts),
                                                      now, design))
                           for nts in design.nts] for nde in design.nde]
                         for now in design.now] for niw in design.niw])
    finite = medians[np.isfinite(medians)]
    vmin, vmax = (np.percentile(finite, 1), np.percentile(finite, 99)) if finite.size else (0, 1)
    fig, axes = plt.subplots(rows, cols, figsize=(3.2 * cols + 1, 2.6 * rows + 0.6),
                             squeeze=False)
    image = None
    for i, niw in enumerate(design.niw):
        for j, now in enumerate(design.now):
            ax = axes[i, j]
            grid = medians[i, j]
            image = ax.imshow(grid, origin='lower', cmap='viridis', vmin=vmin, vmax=vmax,
                              aspect='auto')
            best = np.unravel_index(np.nanargmin(grid), grid.shape)
            ax.plot(best[1], best[0], marker='*', color='black', markersize=14)
            for (a, b), value in np.ndenumerate(grid):
                ax.text(b, a, f'{value:.2f}', ha='center', va='center', fontsize=6,
                        color='white' if value > (vmin + vmax) / 2 else 'black')
            ax.set_xticks(range(len(design.nts)), [str(v) for v in design.nts], fontsize=7)
            ax.set_yticks(range(len(design.nde)), [str(v) for v in design.nde], fontsize=7)
            ax.set_title(f'NIW {niw}, NOW {now}', fontsize=9)
            if i == rows - 1:
                ax.set_xlabel('NTS [time-shifted copies]')
            if j == 0:
                ax.set_ylabel('NDE [derivatives]')
    fig.colorbar(image, ax=axes, shrink=0.6, label='median NRMSE [-]')
    fig.suptitle(f'{bag.series.label}: full factorial, median NRMSE (star: best per panel)')
    fig.savefig(path, dpi=110)
    plt.close(fig)


def example_forecasts(bag, design, setup, window=0):
    """
    Forecasts of DMD and of ``setup`` on one window, standardised (for figure 4).

    Returns
    -------
    dict
        ``past`` (32 NIW, n), ``truth`` and ``dmd``, ``admd`` forecasts (32 NOW, n), all
        standardised like the metrics; ``now`` [waves].

    """
    from ..admd import ADMD
    from ..augmentation import history_length
    niw, nde, nts = setup
    now = _horizon(design)
    spw = design.samples_per_wave
    values, origin = bag.series.values, int(bag.origins[window])
    steps = spw * now
    out = {'now': now}
    for name, (d, s) in (('dmd', (0, 0)), ('admd', (nde, nts))):
        length = spw * niw + history_length(d, s)
        model = ADMD(nde=d, nts=s, stabilize=design.stabilize)
        forecast = model.fit(values[origin - length:origin], bag.series.dt).forecast(steps)
        out[name] = (forecast - bag.mean) / bag.scale
    out['past'] = (values[origin - spw * niw:origin] - bag.mean) / bag.scale
    out['truth'] = (values[origin:origin + steps] - bag.mean) / bag.scale
    return out


def figure_example(plt, bag, design, setup, path, window=0):
    """Figure 4: one random window, DMD versus the best ADMD, per variable."""
    niw, nde, nts = setup
    now = _horizon(design)
    data = example_forecasts(bag, design, setup, window)
    spw = design.samples_per_wave
    names = bag.series.names
    cols = 2 if len(names) <= 8 else 3
    rows = math.ceil(len(names) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(6 * cols, 2.2 * rows + 0.8), squeeze=False)
    shown = min(niw, 4) * spw
    t_past = np.arange(-shown, 0) / spw
    t_future = np.arange(0, spw * now) / spw
    index = design.now.index(now)
    dmd = bag.scores[(DMD, niw, 0, 0)][index, 0, window]
    admd = bag.scores[(DMD, niw, nde, nts)][index, 0, window]
    for i, name in enumerate(names):
        ax = axes.flat[i]
        ax.plot(t_past, data['past'][-shown:, i], color='black', lw=1.2, label='observed')
        ax.plot(t_future, data['truth'][:, i], color='black', ls='--', lw=1.2, label='true')
        ax.plot(t_future, data['dmd'][:, i], color='tab:blue', lw=1.2, label='DMD')
        ax.plot(t_future, data['admd'][:, i], color='tab:orange', lw=1.2,
                label=f'ADMD ({nde}, {nts})')
        ax.axvline(0, color='grey', lw=0.6)
        ax.set_title(f'{name}: NRMSE DMD {dmd[i]:.2f}, ADMD {admd[i]:.2f}', fontsize=9)
        ax.set_ylabel(f'{name} [standard deviations]', fontsize=8)
        ax.grid(alpha=0.3)
    for ax in axes.flat[len(names):]:
        ax.axis('off')
    axes.flat[0].legend(fontsize=7, ncol=2)
    for ax in axes[-1]:
        ax.set_xlabel('time from the origin [encounter periods]')
    fig.suptitle(f'{bag.series.label}: window {window} (origin t = '
                 f'{bag.series.time[bag.origins[window]]:.1f} s), NIW {niw}, NOW {now}, '
                 f'standardised variables; mean NRMSE DMD {dmd.mean():.2f}, '
                 f'ADMD {admd.mean():.2f}', fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def figure_xcorr(plt, bag, design, setup, path):
    """Figure 5: maximum past/future cross-correlation versus NRMSE, DMD and ADMD."""
    niw, nde, nts = setup
    now = _horizon(design)
    index = design.now.index(now)
    xcorr = bag.xcorr[(niw, now)]
    names = bag.series.names
    cols = 4 if len(names) > 8 else min(len(names), 4)
    rows = math.ceil(len(names) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3.6 * cols, 3.0 * rows + 0.6),
                             squeeze=False)
    for i, name in enumerate(names):
        ax = axes.flat[i]
        for key, colour, label in (((DMD, niw, 0, 0), 'tab:blue', 'DMD'),
                                   ((DMD, niw, nde, nts), 'tab:orange',
                                    f'ADMD ({nde}, {nts})')):
            nrmse = bag.scores[key][index, 0, :, i]
            keep = np.isfinite(nrmse) & np.isfinite(xcorr[:, i])
            rho = np.corrcoef(xcorr[keep, i], nrmse[keep])[0, 1] if keep.sum() > 2 else np.nan
            ax.scatter(xcorr[keep, i], nrmse[keep], s=4, alpha=0.4, color=colour,
                       label=f'{label}, r = {rho:+.2f}')
        ax.set_title(name, fontsize=9)
        ax.set_xlabel('max cross-correlation past/future [-]')
        ax.set_ylabel('NRMSE [-]')
        ax.legend(fontsize=7)
        ax.grid(alpha=0.3)
    for ax in axes.flat[len(names):]:
        ax.axis('off')
    fig.suptitle(f'{bag.series.label}: NIW {niw}, NOW {now}; r = Pearson correlation')
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def figure_modes(plt, bag, paths):
    """Figure 6: modal frequencies, participation and mode shapes over many windows."""
    modal = bag.modal
    ranks = modal.rank_summary()
    k = ranks['frequency'].shape[1]
    index = np.arange(k)
    fig, (left, right) = plt.subplots(1, 2, figsize=(12, 4.2))
    f, g = ranks['frequency'], ranks['growth_rate']
    left.errorbar(index, f[1], yerr=[f[1] - f[0], f[2] - f[1]], fmt='o', capsize=3,
                  label='frequency |Im omega| [rad/s]')
    left.errorbar(index, g[1], yerr=[g[1] - g[0], g[2] - g[1]], fmt='s', capsize=3,
                  label='growth rate Re omega [1/s]')
    left.axhline(2 * math.pi / bag.series.encounter_period, color='grey', ls=':',
                 label='mean encounter frequency')
    left.set_xlabel('mode (sorted by frequency) [rank]')
    left.set_ylabel('frequency [rad/s], growth rate [1/s]')
    left.set_title('complex frequencies: median and IQR', fontsize=10)
    left.legend(fontsize=8)
    left.grid(alpha=0.3)
    p = ranks['participation']
    right.errorbar(f[1], p[1], xerr=[f[1] - f[0], f[2] - f[1]],
                   yerr=[p[1] - p[0], p[2] - p[1]], fmt='o', capsize=3)
    for i in index:
        right.annotate(str(i), (f[1, i], p[1, i]), fontsize=7, xytext=(3, 3),
                       textcoords='offset points')
    right.set_yscale('log')
    right.set_xlabel('frequency [rad/s]')
    right.set_ylabel('participation <q^2> [-]')
    right.set_title('modal participation versus frequency', fontsize=10)
    right.grid(alpha=0.3)
    fig.suptitle(f'{bag.series.label}: DMD (NDE {modal.nde}, NTS {modal.nts}) over '
                 f'{modal.frequency.shape[0]} windows of {modal.waves} waves')
    fig.tight_layout()
    fig.savefig(paths[0], dpi=110)
    plt.close(fig)

    names = modal.names
    s = ranks['shapes']
    fig, axes = plt.subplots(k, 1, figsize=(max(6, 0.7 * len(names) + 2), 1.3 * k + 0.8),
                             sharex=True, squeeze=False)
    for i in range(k):
        ax = axes[i, 0]
        ax.bar(range(len(names)), s[1, i], yerr=[s[1, i] - s[0, i], s[2, i] - s[1, i]],
               capsize=2, color='tab:blue')
        ax.set_ylim(0, 1)
        ax.set_ylabel(f'{f[1, i]:.2f}\nrad/s\n|shape| [-]', fontsize=7, rotation=0,
                      labelpad=22)
        ax.tick_params(labelsize=7)
    axes[-1, 0].set_xticks(range(len(names)), names, rotation=30, fontsize=8)
    axes[-1, 0].set_xlabel('component [state variable]', fontsize=8)
    fig.suptitle(f'{bag.series.label}: |mode-shape components|\nmedian and IQR, modes '
                 'sorted by frequency (top: slowest)', fontsize=9)
    fig.tight_layout()
    fig.savefig(paths[1], dpi=110)
    plt.close(fig)
    return list(paths)


def _skill_rows(summary_bag):
    return summary_bag.get('skill_held_out') or summary_bag.get('skill_in_sample') or []


def figure_skill_horizon(plt, summary_bag, label, path):
    """Figure 7: median NRMSE versus NOW per method with inter-quartile bands."""
    rows = _skill_rows(summary_bag)
    nows = [row['now'] for row in rows]
    fig, ax = plt.subplots(figsize=(7.5, 4.6))
    for name in METHOD_NAMES:
        stats = [row['methods'].get(name, {}).get('nrmse') for row in rows]
        if not stats or any(entry is None or entry['median'] is None for entry in stats):
            continue
        median = [entry['median'] for entry in stats]
        heavy = name in (AUTO, 'best_admd', 'paper_setup')
        line, = ax.plot(nows, median, marker='o', lw=2.2 if heavy else 1.2,
                        label=METHOD_NAMES[name])
        ax.fill_between(nows, [e['q1'] for e in stats], [e['q3'] for e in stats],
                        color=line.get_color(), alpha=0.12 if heavy else 0.06)
    ax.set_xticks(nows, [str(now) for now in nows])
    ax.set_xlabel('NOW [encounter waves]')
    ax.set_ylabel('NRMSE [-] (median, IQR band)')
    held = 'held out' if summary_bag.get('skill_held_out') else 'in sample'
    ax.set_title(f'{label}: skill against horizon ({held})', fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def write_figures(result, summary, folder):
    """Write every figure of every series; return ``{label: [paths]}``."""
    plt = _pyplot()
    folder = pathlib.Path(folder)
    design = result.design
    written = {}
    for bag in result.bags:
        label = bag.series.label
        target = folder / label
        target.mkdir(parents=True, exist_ok=True)
        paths = []
        grid = DMD in design.methods
        if _has_dmd(design) and grid:
            figure_dmd_medians(plt, bag, design, target / 'fig1_dmd_medians.png')
            paths.append(target / 'fig1_dmd_medians.png')
        if grid:
            paths += figure_boxplots(plt, bag, design, (target / 'fig2a_derivatives.png',
                                                        target / 'fig2b_shifts.png'))
            figure_factorial(plt, bag, design, target / 'fig3_factorial.png')
            paths.append(target / 'fig3_factorial.png')
        setup = _best_admd(summary['bags'][label], _horizon(design))
        if setup is not None and _has_dmd(design) and grid:
            figure_example(plt, bag, design, setup, target / 'fig4_example.png')
            figure_xcorr(plt, bag, design, setup, target / 'fig5_xcorr.png')
            paths += [target / 'fig4_example.png', target / 'fig5_xcorr.png']
        if bag.modal is not None:
            paths += figure_modes(plt, bag, (target / 'fig6a_modes.png',
                                             target / 'fig6b_shapes.png'))
        if _skill_rows(summary['bags'][label]):
            figure_skill_horizon(plt, summary['bags'][label], label,
                                 target / 'fig7_skill_horizon.png')
            paths.append(target / 'fig7_skill_horizon.png')
        written[label] = paths
    return written


def _fmt(value, digits=3):
    return '-' if value is None else f'{value:.{digits}f}'


def _setup(entry):
    return f'NIW {entry["niw"]}, NDE {entry["nde"]}, NTS {entry["nts"]}'


def write_report(result, summary, provenance, figures, folder):
    """Write ``report.md``: headline numbers per series and the embedded figures."""
    folder = pathlib.Path(folder)
    lines = ['# ADMD statistical study', '',
             f'{len(result.bags)} bag(s); {result.design.samples} random windows per bag '
             f'(seed {result.design.seed}); NIW {list(result.design.niw)}, NOW '
             f'{list(result.design.now)}, NDE {list(result.design.nde)}, NTS '
             f'{list(result.design.nts)}; methods {", ".join(result.design.methods)}; '
             f'runtime {result.runtime_s:.1f} s ({result.scheduler}).', '',
             'Every method is scored at the same origins. auto, VAR, channel AR and the '
             'window mean see the last W waves before the origin (W per bag below, 64 unless '
             'the record is too short); the ADMD setups their last NIW waves.', '',
             'Metrics on standardised variables (whole-series mean and deviation); a '
             'window\'s score is the mean over variables. "Held out": setups chosen on the '
             'even-numbered windows, scored on the odd-numbered ones. Improvement = relative '
             'reduction of the median NRMSE by the best ADMD.', '']
    for bag in result.bags:
        label = bag.series.label
        entry = summary['bags'][label]
        lines += [f'## {label}', '',
                  f'Variables: {", ".join(entry["variables"])}; T_e = '
                  f'{entry["encounter_period_s"]:.3f} s, dt = {entry["dt_s"]:.4f} s, '
                  f'{entry["grid_samples"]} grid samples; W = {entry["history_waves"]} '
                  f'waves of history.', '']
        lines += headline_lines(entry) + skill_table(entry)
        for title, rows in (('Held out', entry['headline_held_out']),
                            ("In sample (the paper's choice)", entry['headline_in_sample'])):
            if not rows:
                continue
            lines += [f'### ADMD grid, {title.lower()}: median NRMSE', '',
                      '| NOW | persistence | DMD (setup) | Hankel DMD (setup) | best ADMD (setup) '
                      '| vs DMD | vs Hankel | vs persistence |',
                      '|---|---|---|---|---|---|---|---|']
            for row in rows:
                improvement = row.get('improvement_pct', {})
                cells = [str(row['now']),
                         _fmt(row.get('persistence', {}).get('nrmse', {}).get('median'))]
                for family in ('dmd', 'hankel', 'best_admd'):
                    if family in row:
                        cells.append(f'{_fmt(row[family]["nrmse"]["median"])} '
                                     f'({_setup(row[family])})')
                    else:
                        cells.append('-')
                for family in ('dmd', 'hankel', 'persistence'):
                    value = improvement.get(family)
                    cells.append('-' if value is None else f'{value:+.1f} %')
                lines.append('| ' + ' | '.join(cells) + ' |')
            lines.append('')
        consistency = entry['metric_consistency_spearman']
        lines += ['Metric consistency (Spearman rank correlation of median metrics across '
                  'setups):', '']
        for now, row in consistency.items():
            pairs = ', '.join(f'{k} {_fmt(v, 2)}' for k, v in row.items())
            lines.append(f'- NOW {now}: {pairs}')
        modal = entry.get('modal_analysis')
        if modal:
            dominant = modal['dominant_oscillatory_frequency_rad_s']
            lines += ['', f'Modal analysis ({modal["windows"]} windows of {modal["waves"]} '
                          f'waves): most energetic oscillatory mode at median '
                          f'{_fmt(dominant["median"])} rad/s (IQR {_fmt(dominant["q1"])}-'
                          f'{_fmt(dominant["q3"])}).']
        lines.append('')
        for path in figures.get(label, []):
            relative = pathlib.Path(path).relative_to(folder)
            lines += [f'![{relative.stem}]({relative.as_posix()})', '']
    lines += short_history.report_lines(summary)
    lines += ['## Provenance', '', f'- command: `{" ".join(provenance["command"])}`',
              f'- versions: {provenance["versions"]}', '']
    for bag in provenance['bags']:
        storage = ', '.join(f'{s["file"]} sha256 {s["sha256"][:12]}' for s in bag['storage'])
        lines.append(f'- {bag["label"]}: {bag["bag"]} ({storage})')
    (folder / 'report.md').write_text('\n'.join(lines) + '\n', encoding='utf-8')
    return folder / 'report.md'


def write_short_history_figure(section, path):
    """Plot median NRMSE at NOW 4 (auto, VAR) and coverage against the history; PNG."""
    plt = _pyplot()
    fig, (skill, cover) = plt.subplots(1, 2, figsize=(9, 3.6))
    for label, cells in section['bags'].items():
        done = [(int(w), c) for w, c in cells.items() if c['windows'] > 0]
        if not done:
            continue
        waves = [w for w, _ in done]
        line, = skill.plot(waves, [c['auto_nrmse'][-1] for _, c in done], 'o-',
                           label=f'{label} auto')
        skill.plot(waves, [c['var_nrmse'][-1] for _, c in done], 's--',
                   color=line.get_color(), label=f'{label} VAR')
        cover.plot(waves, [c['coverage'] for _, c in done], 'o-', color=line.get_color(),
                   label=label)
    ticks = section['histories_waves']
    now = max(short_history.NOWS)
    skill.set(xlabel='history [waves]', ylabel=f'median NRMSE at NOW {now} [-]', xticks=ticks)
    cover.axhspan(0.87, 0.93, color='0.9', label='target 0.87-0.93')
    cover.axhline(section['level'], color='0.5', lw=0.8)
    cover.set(xlabel='history [waves]',
              ylabel=f'coverage of the {section["level"]:.0%} band [-]', xticks=ticks,
              ylim=(0.6, 1.0))
    skill.legend(fontsize=7)
    cover.legend(fontsize=7)
    fig.suptitle(f'Short history: auto against the VAR baseline '
                 f'({section["windows"]} windows per history)', fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
