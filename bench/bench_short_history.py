# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
AutoForecaster as a controller sees it, at 12, 24 and 64 waves of history (issue 22).

On random windows of 5415M bags (the same windows for every method), for heave, roll and
pitch at each history length: the fraction of window-variables whose largest forecast step
(from the last observation on) is at most 3x the largest step of the last 8 waves of
history, the worst such ratio, the median over windows of the 90 % band at its widest lead
over the climatological band ``2 x 1.645 x`` the history's standard deviation, the coverage
of the 90 % band over the 4 waves after the window (also per horizon wave, beside that of the
plain climatological band of the history), and the median NRMSE at NOW 4 of auto and
of the VAR baseline (:class:`ship_dmd_forecast.baselines.VAR`, the study's) in the same run.
A second table gives the median over windows of the NRMSE averaged over all variables at
NOW 1, 2 and 4 for both, the coverage of all variables, and the mean width and interval score
(Gneiting & Raftery 2007) of the band over the 4 waves, in units of the history's standard
deviation (all variables but constant ones). ``--leads`` adds, per history, the NRMSE at
single leads (0.25, 0.5, 1, 2, 3, 4 waves; RMS error over the windows over the record's
standard deviation, mean of heave, roll and pitch: what an MPC's cost sees) of auto, the
paper's ADMD (the bag's config: ``niw``, ``nde``, ``nts``, ``stabilize``, as ``method:
paper`` runs it) and the window mean. A history of 0 waves is the node's first forecast:
the paper's window, forecast by ``auto``'s start-up forecaster
(:class:`ship_dmd_forecast.auto_startup.StartupForecaster`). Prints Markdown.

Usage: ``python bench/bench_short_history.py [--windows 40] [--seed 7]
[--bags 5415m_short_crested 5415m_course_keeping_noisy] [--histories 0 12 24 64]
[--bag-root DIR] [--config YAML] [--tree DIR] [--figure PNG] [--leads]`` (``--bag-root``: bags
simulated with another simulator seed, e.g. by ``ship_dmd_forecast.bagio.make_bags --out DIR
--seed 4242``; KCS bags report z as heave; ``--config``: the parameter file of every bag
given, e.g. of a measured record converted by ``convert``, instead of the one chosen by the
bag's name; a record without heave reports roll and pitch only; ``--tree``: import
``ship_dmd_forecast`` from another checkout, e.g. the code before a change, to compare on the
same windows; ``--figure``: skill and coverage against the history length, needs
matplotlib).
"""
import argparse
import inspect
import os
import pathlib
import sys

# One BLAS thread, as in the node: small matrices, and threads only contend on 2 cores.
os.environ.setdefault('OPENBLAS_NUM_THREADS', '1')

ROOT = pathlib.Path(__file__).resolve().parents[1]
SAMPLES_PER_WAVE = 32
NOW = 4
NOWS = (1, 2, 4)
LEVEL = 0.9
#: Bag -> configuration name.
BAGS = {'5415m_course_keeping': '5415m', '5415m_course_keeping_noisy': '5415m',
        '5415m_short_crested': '5415m', 'kcs_irregular': 'kcs', 'kcs_turning_circle': 'kcs',
        'kcs_basin': 'kcs'}
#: The variables reported one by one (KCS calls heave z), and the step window in waves.
REPORTED = ('heave', 'roll', 'pitch')
ALIASES = {'heave': 'z'}
STEP_WAVES = 8
STEP_LIMIT = 3.0
#: Leads of ``--leads`` [samples]: 0.25, 0.5, 1, 2, 3 and 4 waves.
LEADS = (8, 16, 32, 64, 96, 128)


def arguments():
    """Parse the command line."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[1])
    parser.add_argument('--windows', type=int, default=40)
    parser.add_argument('--seed', type=int, default=7)
    parser.add_argument('--bags', nargs='+',
                        default=['5415m_short_crested', '5415m_course_keeping_noisy'])
    parser.add_argument('--histories', nargs='+', type=int, default=[12, 24, 64])
    parser.add_argument('--bag-root', type=pathlib.Path, default=ROOT / 'bags')
    parser.add_argument('--config', type=pathlib.Path, default=None)
    parser.add_argument('--tree', type=pathlib.Path, default=None)
    parser.add_argument('--figure', type=pathlib.Path, default=None)
    parser.add_argument('--leads', action='store_true')
    return parser.parse_args()


def load(name, root, config_path=None):
    """Return the grid values (T, n), the step [s], the variable names and config of a bag."""
    from ship_dmd_forecast.evaluation.cli import load_bag, read_config
    config = read_config(config_path or ROOT / 'config' / f'{BAGS[name]}.yaml')
    series = load_bag(root / name, config)
    return (np.asarray(series.values, dtype=float), float(series.dt), list(series.names),
            config)


def paper_setup(config):
    """Keyword giving auto the config's paper ADMD, where the code has it (else none)."""
    if 'paper' not in inspect.signature(AutoForecaster).parameters:
        return {}
    from ship_dmd_forecast.auto_paper import PaperSetup
    return {'paper': PaperSetup(config['niw'], config['nde'], config['nts'],
                                config['stabilize'])}


def step_ratio(history, forecast):
    """Largest forecast step from the last observation over the recent history's, (n,)."""
    recent = np.abs(np.diff(history[-STEP_WAVES * SAMPLES_PER_WAVE - 1:], axis=0)).max(axis=0)
    ahead = np.abs(np.diff(np.concatenate([history[-1:], forecast]), axis=0)).max(axis=0)
    with np.errstate(divide='ignore', invalid='ignore'):
        return np.where(recent > 0, ahead / recent, np.where(ahead > 0, np.inf, 1.0))


def run(values, dt, waves, windows, seed, config, leads=False):
    """Score auto and the VAR (``leads``: the paper's ADMD too) on ``windows`` windows."""
    steps = NOW * SAMPLES_PER_WAVE
    if waves == 0:
        from ship_dmd_forecast.auto_startup import StartupForecaster
        auto = StartupForecaster(SAMPLES_PER_WAVE, now=NOW, level=LEVEL, **paper_setup(config))
        length = auto.minimum_samples
    else:
        auto = AutoForecaster(SAMPLES_PER_WAVE, now=NOW, level=LEVEL, **paper_setup(config))
        length = max(auto.minimum_samples, waves * SAMPLES_PER_WAVE + auto.history)
    paper = ADMD(config['nde'], config['nts'], stabilize=config['stabilize'])
    window = config['niw'] * SAMPLES_PER_WAVE + history_length(config['nde'], config['nts'])
    deviation = values.std(axis=0)                  # the record's, scales the lead errors
    rng = np.random.default_rng(seed + 1000 * waves)
    ends = np.sort(rng.choice(np.arange(length, values.shape[0] - steps + 1), windows,
                              replace=False))
    out = {'step': [], 'band': [], 'inside': [], 'by_wave': [], 'climate': [], 'auto': [],
           'var': [], 'width': [], 'score': [], 'leads': []}
    for end in ends:
        history, truth = values[end - length:end], values[end:end + steps]
        auto.fit(history, dt)
        forecast = auto.forecast(steps)
        lo, hi = auto.interval(steps, level=LEVEL)
        out['step'].append(step_ratio(history, forecast))
        with np.errstate(invalid='ignore'):
            out['band'].append(np.max(hi - lo, axis=0) / (2 * 1.645 * history.std(axis=0)))
        inside = (truth >= lo) & (truth <= hi)
        # width and interval score (Gneiting & Raftery 2007) over the leads, in units of the
        # history's standard deviation (NaN for a constant variable)
        with np.errstate(divide='ignore', invalid='ignore'):
            sd = np.where(history.std(axis=0) > 0, history.std(axis=0), np.nan)
            miss = np.maximum(lo - truth, 0.0) + np.maximum(truth - hi, 0.0)
            out['width'].append(np.mean(hi - lo, axis=0) / sd)
            out['score'].append(np.mean(hi - lo + 2.0 / (1.0 - LEVEL) * miss, axis=0) / sd)
        out['inside'].append(np.mean(inside, axis=0))
        out['by_wave'].append(inside.reshape(NOW, SAMPLES_PER_WAVE, -1).mean(axis=1))
        # the plain climatological band of the last 64 waves, for reference: mean +- the
        # 90 % quantile of |x - mean| (what no forecast at all would cover)
        recent = history[-64 * SAMPLES_PER_WAVE:]
        mean = recent.mean(axis=0)
        reach = np.quantile(np.abs(recent - mean), LEVEL, axis=0)
        out['climate'].append((np.abs(truth - mean) <= reach).reshape(
            NOW, SAMPLES_PER_WAVE, -1).mean(axis=1))
        var = VAR(nts=16, lag_stride=2, ridge=1e-6).fit(history, dt).forecast(steps)
        out['auto'].append([nrmse(forecast[:now * SAMPLES_PER_WAVE],
                                  truth[:now * SAMPLES_PER_WAVE]) for now in NOWS])
        out['var'].append([nrmse(var[:now * SAMPLES_PER_WAVE], truth[:now * SAMPLES_PER_WAVE])
                           for now in NOWS])
        if leads:
            admd = paper.fit(history[-window:], dt).forecast(steps)
            at = np.array(LEADS) - 1
            out['leads'].append([(f[at] - truth[at]) / deviation
                                 for f in (forecast, admd, np.broadcast_to(
                                     history.mean(axis=0), truth.shape))])
    return {key: np.array(value) for key, value in out.items()}, length


def main():
    """Print the tables."""
    args = arguments()
    print(f'{args.windows} windows per bag and history, seed {args.seed}, bags '
          f'{", ".join(args.bags)} from {args.bag_root}; code from {args.tree or ROOT}\n')
    rows, totals, summary, waves_rows, lead_rows = [], [], [], [], []
    bags = [load(bag, args.bag_root, args.config) for bag in args.bags]
    names = bags[0][2]
    reported = [name for name in REPORTED if name in names or ALIASES.get(name) in names]
    shown = ' / '.join(reported)
    for waves in args.histories:
        cells = [run(values, dt, waves, args.windows, args.seed + b, config, args.leads)
                 for b, (values, dt, _, config) in enumerate(bags)]
        scores = {key: np.concatenate([cell[0][key] for cell in cells]) for key in cells[0][0]}
        length = cells[0][1]
        pick = [names.index(name if name in names else ALIASES[name]) for name in reported]
        step, band = scores['step'][:, pick], scores['band'][:, pick]
        auto4, var4 = scores['auto'][:, -1][:, pick], scores['var'][:, -1][:, pick]

        def triple(values, form):
            return ' / '.join(format(v, form) for v in values)
        rows.append(f'| {waves} waves ({length} samples) | '
                    f'{triple(np.mean(step <= STEP_LIMIT, axis=0), ".3f")} | '
                    f'{triple(step.max(axis=0), ".3g")} | '
                    f'{triple(np.median(band, axis=0), ".3g")} | '
                    f'{triple(scores["inside"][:, pick].mean(axis=0), ".3f")} | '
                    f'{triple(np.median(auto4, axis=0), ".3f")} | '
                    f'{triple(np.median(var4, axis=0), ".3f")} |')
        if args.leads:
            rms = np.sqrt(np.mean(scores['leads'][..., pick] ** 2, axis=0)).mean(axis=-1)
            lead_rows.append(f'| {waves} waves | ' + ' | '.join(triple(r, '.3f') for r in rms)
                             + ' |')
        summary.append((np.median(auto4, axis=0), np.median(var4, axis=0),
                        scores['inside'][:, pick].mean(axis=0)))
        for wave in range(NOW):
            waves_rows.append(
                f'| {waves} waves | {wave + 1} | '
                f'{triple(scores["by_wave"][:, wave][:, pick].mean(axis=0), ".3f")} | '
                f'{triple(scores["climate"][:, wave][:, pick].mean(axis=0), ".3f")} |')
        mean_auto = np.median(scores['auto'].mean(axis=-1), axis=0)
        mean_var = np.median(scores['var'].mean(axis=-1), axis=0)
        totals.append(f'| {waves} waves | {triple(mean_auto, ".3f")} | '
                      f'{triple(mean_var, ".3f")} | '
                      f'{scores["inside"].mean():.3f} | {np.nanmean(scores["width"]):.3f} | '
                      f'{np.nanmean(scores["score"]):.3f} |')
    print(f'{shown.capitalize()} ({len(args.bags)} x {args.windows} windows per row):\n')
    print('| history | step <= 3x | worst step | band / clim. band | coverage 90 % '
          '| NRMSE NOW 4 auto | NRMSE NOW 4 VAR |')
    print('|---|---|---|---|---|---|---|')
    print('\n'.join(rows))
    print('\nAll variables, median over windows of the NRMSE averaged over variables:\n')
    print('| history | auto NOW 1 / 2 / 4 | VAR NOW 1 / 2 / 4 | coverage (all) '
          '| width / sd | interval score / sd |')
    print('|---|---|---|---|---|---|')
    print('\n'.join(totals))
    print(f'\nCoverage per horizon wave, {shown}: the 90 % band of auto, and the '
          'plain climatological band of the last 64 waves (mean +- 90 % quantile of '
          '|x - mean|):\n')
    print('| history | wave | auto | climatology |')
    print('|---|---|---|---|')
    print('\n'.join(waves_rows))
    if args.leads:
        print('\nNRMSE at the leads 0.25 / 0.5 / 1 / 2 / 3 / 4 waves (RMS over the windows over '
              f"the record's deviation, mean of {', '.join(reported)}):\n")
        print('| history | auto | paper ADMD | window mean |')
        print('|---|---|---|---|')
        print('\n'.join(lead_rows))
    if args.figure:
        figure(args.figure, args.histories, summary, args.bags, reported)


def figure(path, histories, summary, bags, reported=REPORTED):
    """Plot NRMSE at NOW 4 (auto, VAR) and coverage against the history length."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    auto, var, inside = (np.array(values) for values in zip(*summary))
    fig, (skill, cover) = plt.subplots(1, 2, figsize=(9, 3.6))
    for v, name in enumerate(reported):
        line, = skill.plot(histories, auto[:, v], 'o-', label=f'{name} auto')
        skill.plot(histories, var[:, v], 's--', color=line.get_color(), label=f'{name} VAR')
        cover.plot(histories, inside[:, v], 'o-', color=line.get_color(), label=name)
    skill.set(xlabel='history [waves]', ylabel='median NRMSE at NOW 4 [-]', xticks=histories)
    cover.axhspan(0.87, 0.93, color='0.9', label='target 0.87-0.93')
    cover.set(xlabel='history [waves]', ylabel='coverage of the 90 % band [-]',
              xticks=histories, ylim=(0.7, 1.0))
    skill.legend(fontsize=7, ncol=2)
    cover.legend(fontsize=7)
    fig.suptitle(f'AutoForecaster at short history ({", ".join(bags)})', fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


if __name__ == '__main__':
    _tree = next((sys.argv[i + 1] for i, a in enumerate(sys.argv[:-1]) if a == '--tree'), None)
    if _tree:
        sys.path.insert(0, str(pathlib.Path(_tree).resolve()))
    import numpy as np  # noqa: E402  (after the thread setting and the tree)

    from ship_dmd_forecast.admd import ADMD  # noqa: E402
    from ship_dmd_forecast.augmentation import history_length  # noqa: E402
    from ship_dmd_forecast.auto import AutoForecaster  # noqa: E402
    from ship_dmd_forecast.baselines import VAR  # noqa: E402
    from ship_dmd_forecast.metrics import nrmse  # noqa: E402
    main()
