# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
``evaluate``: the paper's statistical assessment of ADMD on one or several bags.

Usage::

    evaluate BAG [BAG ...] --config config/5415m.yaml --out results/5415m
        [--niw 1 2 4 8] [--now 1 2 4] [--nde 0 1 2 3 4] [--nts 0 2 4 8 16]
        [--samples 1001] [--seed 0] [--workers 2] [--scheduler tcp://host:port]
        [--methods admd hankel persistence periodic_persistence channel_ar var
                   window_mean auto] [--history-waves 64]

A table of your own (CSV/TSV, NPZ or MATLAB ``.mat``) may stand in for a bag, with the
options of ``convert`` (:mod:`ship_dmd_forecast.bagio.convert`)::

    evaluate series.csv --time COL --column VAR=COL[:UNIT] [--column ...] [--delimiter D]
        --config my_case.yaml --out results/mine

It is converted into a temporary bag named after the file's stem and evaluated exactly as
that bag would be, so the study equals ``convert series.csv series`` then ``evaluate
series``. The configured variables must all come from the data (not from neutral fill
values), for a table and for a converted bag alike.

(``ros2 run ship_dmd_forecast evaluate ...`` after ``colcon build``.) Bags are read and
resampled with :func:`ship_dmd_forecast.bagio.resample.resample_bag`, the code the forecaster
node uses; the parameter file is validated by the node's contract
(:mod:`ship_dmd_forecast.config`). The output folder receives

* ``study.csv``: the tidy table, one row per window and setup
  (:func:`ship_dmd_forecast.evaluation.table.write_table`);
* ``summary.json``: medians, quartiles, best setups per NIW/NOW, baselines and the
  improvement of the best ADMD, every method's skill against the best baseline and
  persistence with paired tests, the auto forecaster's interval coverage and width,
  metric consistency, modal analysis;
* ``provenance.json``: bags (paths, SHA-256, run metadata), seed, design, versions;
* ``figures/``: the paper's six figure families per bag, ``short_history.png`` (skill and
  coverage at 12, 24 and 64 waves of history, :mod:`.short_history`), and ``report.md``.

Exit status: 0 on success, 2 on bad input (unreadable or corrupt bag, missing topics, a
record too short for the requested windows, bad options), with a one-line message.
"""
import argparse
import dataclasses
import datetime
import json
import multiprocessing
import os
import pathlib
import platform
import subprocess
import sys

import numpy as np

from . import short_history
from .results import AUTO
from .. import evaluation as study
from ..bagio import convert
from ..bagio.convert import add_table_options
from ..bagio.metadata import describe, file_sha256, read_run_metadata
from ..bagio.resample import resample_bag
from ..config import SAMPLES_PER_WAVE, validate

#: Parameters of the node's file that the study uses.
_CONFIG_KEYS = ('variables', 'samples_per_wave', 'encounter_period', 'te_variable',
                'stabilize', 'max_gap_s', 'niw', 'nde', 'nts', 'now')


def read_config(path):
    """
    Read the study's parameters from a ROS parameter file of the forecaster node.

    Parameters
    ----------
    path : str or path-like
        YAML file ``<node>: ros__parameters: {...}`` (``config/5415m.yaml``,
        ``config/kcs.yaml``); the ``forecaster`` node is preferred, else ``/**``, else the
        only node.

    Returns
    -------
    dict
        The keys of :data:`_CONFIG_KEYS` that are present; ``encounter_period`` 0 becomes
        ``None`` (taken from the bag's metadata or estimated, see ``resample_bag``).

    Raises
    ------
    ValueError
        If the file is missing, is not YAML, has no ``variables`` list, or holds a value
        the forecaster's contract rejects (:func:`ship_dmd_forecast.config.validate`).

    """
    import yaml
    path = pathlib.Path(path)
    try:
        document = yaml.safe_load(path.read_text(encoding='utf-8'))
    except OSError as error:
        raise ValueError(f'cannot read config {path}: {error}') from None
    except yaml.YAMLError as error:
        raise ValueError(f'config {path} is not valid YAML: {error}') from None
    if not isinstance(document, dict):
        raise ValueError(f'config {path}: expected a mapping of node names')
    nodes = {name: body['ros__parameters'] for name, body in document.items()
             if isinstance(body, dict) and isinstance(body.get('ros__parameters'), dict)}
    if not nodes:
        raise ValueError(f'config {path}: no "<node>: ros__parameters:" section')
    for name in ('forecaster', '/**'):
        if name in nodes:
            parameters = nodes[name]
            break
    else:
        if len(nodes) > 1:
            raise ValueError(f'config {path}: several nodes {sorted(nodes)}; expected one '
                             f'named "forecaster"')
        parameters = next(iter(nodes.values()))
    config = {key: parameters[key] for key in _CONFIG_KEYS if key in parameters}
    variables = config.get('variables')
    if not isinstance(variables, list) or not variables or \
            not all(isinstance(v, str) for v in variables):
        raise ValueError(f'config {path}: "variables" must be a non-empty list of names')
    reason = validate(config)
    if reason:
        raise ValueError(f'config {path}: {reason}')
    if not config.get('encounter_period'):
        config['encounter_period'] = None
    return config


def load_bag(path, config, samples_per_wave=None):
    """
    Read a bag onto the DMD grid and return a :class:`study.Series`.

    Parameters
    ----------
    path : str or path-like
        rosbag2 directory (or its ``.mcap`` file).
    config : dict
        Output of :func:`read_config`.
    samples_per_wave : int, optional
        Overrides the configuration's value (default 32).

    Returns
    -------
    study.Series
        The longest reset-free segment of the grid, with provenance.

    Raises
    ------
    ValueError
        If the bag does not exist, cannot be read (corrupt), lacks the configured topics,
        or yields no grid samples.

    """
    path = pathlib.Path(path)
    if not path.exists():
        raise ValueError(f'bag not found: {path}')
    spw = int(samples_per_wave or config.get('samples_per_wave') or
              SAMPLES_PER_WAVE)
    kwargs = {}
    if config.get('max_gap_s'):
        kwargs['max_gap_s'] = float(config['max_gap_s'])
    if config.get('te_variable'):
        kwargs['te_variable'] = config['te_variable']
    if config.get('grid_sampling'):
        kwargs['sampling'] = config['grid_sampling']
    try:
        grid = resample_bag(path, config['variables'], samples_per_wave=spw,
                            encounter_period_s=config.get('encounter_period'), **kwargs)
    except ValueError as error:
        raise ValueError(f'bag {path}: {error}') from None
    except Exception as error:      # decoding libraries raise many types on corrupt data
        raise ValueError(f'bag {path} cannot be read (corrupt or not a rosbag2 MCAP bag): '
                         f'{type(error).__name__}: {error}') from None
    values = np.asarray(grid.values, dtype=float)
    if values.shape[0] == 0:
        raise ValueError(f'bag {path}: no grid samples (topics without overlapping data)')
    segment = np.asarray(getattr(grid, 'segment', np.zeros(len(values), dtype=int)))
    keep = np.ones(len(values), dtype=bool)
    if segment.size and np.unique(segment).size > 1:   # windows must not straddle a reset
        labels, counts = np.unique(segment, return_counts=True)
        keep = segment == labels[np.argmax(counts)]
    directory = path if path.is_dir() else path.parent
    mcaps = sorted(directory.glob('*.mcap'))
    source = {
        'bag': str(path.resolve()),
        'storage': [{'file': f.name, 'bytes': f.stat().st_size, 'sha256': file_sha256(f)}
                    for f in mcaps],
        'sidecar': describe(directory, read_run_metadata(directory)),
        'grid_samples_total': int(values.shape[0]),
        'grid_samples_used': int(keep.sum()),
        'rejected': dict(getattr(grid, 'rejected', {}) or {}),
        'resets': dict(getattr(grid, 'resets', {}) or {}),
    }
    te = grid.encounter_period if getattr(grid, 'encounter_period', None) else grid.dt * spw
    return study.Series(label=directory.name, values=values[keep], names=tuple(grid.names),
                        dt=float(grid.dt), encounter_period=float(te),
                        time=np.asarray(grid.time, dtype=float)[keep], source=source)


def load_input(path, config, samples_per_wave, args):
    """
    Load a bag, or a table converted into a temporary bag, with :func:`load_bag`.

    Parameters
    ----------
    path : str or path-like
        Bag directory or ``.mcap`` file, or a table (:func:`convert.is_table`).
    config : dict
        Output of :func:`read_config`.
    samples_per_wave : int
        Grid steps per encounter wave.
    args : argparse.Namespace
        ``time``, ``column`` and ``delimiter`` options (as for ``convert``).

    Returns
    -------
    study.Series
        For a table, labelled by the file's stem; ``source['bag']`` is the table and
        ``source['converted']`` the conversion.

    Raises
    ------
    ValueError
        For a bad table or options (see :func:`convert.convert`), a converted input that
        lacks a configured variable, and every error of :func:`load_bag`.

    """
    if not convert.is_table(path):
        if args.time is not None or args.column:
            if not any(convert.is_table(p) for p in args.bags):
                raise ValueError('--time and --column apply to table inputs (.csv .tsv .txt '
                                 '.dat .npz .mat) only')
        convert.check_variables(path, config['variables'])
        return load_bag(path, config, samples_per_wave)
    if args.time is None or not args.column:
        raise ValueError(f'{path} is a table: give --time COL and --column VAR=COL[:UNIT] '
                         'for its columns')
    with convert.temporary_bag(path, args.time, args.column, args.delimiter) as bag:
        convert.check_variables(bag, config['variables'])
        series = load_bag(bag, config, samples_per_wave)
        sidecar = read_run_metadata(bag)
    source = dict(series.source, bag=str(pathlib.Path(path).resolve()),
                  converted={key: sidecar.get(key) for key in
                             ('source', 'variables_given', 'variables_available',
                              'neutral_fill', 'precision')})
    return dataclasses.replace(series, source=source)


def _versions():
    import scipy
    versions = {'python': platform.python_version(), 'numpy': np.__version__,
                'scipy': scipy.__version__, 'platform': platform.platform()}
    try:
        from importlib.metadata import version
        versions['ship_dmd_forecast'] = version('ship_dmd_forecast')
    except Exception:      # not installed as a distribution (running from the tree)
        versions['ship_dmd_forecast'] = None
    root = pathlib.Path(__file__).resolve().parents[2]
    try:
        commit = subprocess.run(['git', '-C', str(root), 'rev-parse', 'HEAD'],
                                capture_output=True, text=True, timeout=5)
        dirty = subprocess.run(['git', '-C', str(root), 'status', '--porcelain'],
                               capture_output=True, text=True, timeout=5)
        if commit.returncode == 0:
            versions['git_commit'] = commit.stdout.strip()
            versions['git_dirty'] = bool(dirty.stdout.strip())
    except (OSError, subprocess.SubprocessError):
        pass
    return versions


def _parser():
    parser = argparse.ArgumentParser(
        prog='evaluate',
        description='Full-factorial statistical assessment of ADMD forecasts on rosbag2 '
                    'MCAP bags (Serani et al., sections 4-5).')
    parser.add_argument('bags', nargs='+', help='rosbag2 directories, or tables (.csv .tsv '
                                                '.txt .dat .npz .mat, see --time); several give '
                                                'one combined table')
    add_table_options(parser)
    parser.add_argument('--config', required=True,
                        help='ROS parameter file of the case (config/5415m.yaml, '
                             'config/kcs.yaml): variables, samples per wave, encounter '
                             'period')
    parser.add_argument('--out', required=True, help='output folder (created)')
    parser.add_argument('--niw', type=int, nargs='+', default=list(study.DEFAULT_NIW),
                        help='input waves (default 1 2 4 8)')
    parser.add_argument('--now', type=int, nargs='+', default=list(study.DEFAULT_NOW),
                        help='output waves (default 1 2 4)')
    parser.add_argument('--nde', type=int, nargs='+', default=list(study.DEFAULT_NDE),
                        help='time derivatives (default 0 1 2 3 4)')
    parser.add_argument('--nts', type=int, nargs='+', default=list(study.DEFAULT_NTS),
                        help='time shifts (default 0 2 4 8 16)')
    parser.add_argument('--samples', type=int, default=study.DEFAULT_SAMPLES,
                        help='random windows per bag (default 1001)')
    parser.add_argument('--seed', type=int, default=0, help='seed of the window draw')
    parser.add_argument('--workers', type=int, default=None,
                        help='local processes (default: the CPU count; 1 = in-process)')
    parser.add_argument('--scheduler', default=None,
                        help='Dask scheduler address tcp://host:port (needs the '
                             '"distributed" extra); overrides --workers')
    parser.add_argument('--methods', nargs='+', default=list(study.ALL_METHODS),
                        choices=list(study.ALL_METHODS), metavar='METHOD',
                        help='methods to score (default: all: '
                             + ' '.join(study.ALL_METHODS) + '); the windows do not depend '
                             'on it')
    parser.add_argument('--history-waves', type=int, default=study.DEFAULT_HISTORY_WAVES,
                        help='waves of past for auto, VAR, AR and the window mean (default '
                             '64; shortened to fit on a short record)')
    parser.add_argument('--hankel-shifts', type=int, default=study.DEFAULT_HANKEL_SHIFTS,
                        help='shifts q of the pure-delay DMD baseline (default 16)')
    parser.add_argument('--modal-waves', type=int, default=8,
                        help='waves per modal-analysis window (default 8)')
    parser.add_argument('--no-modal', action='store_true', help='skip the modal analysis')
    parser.add_argument('--short-history-windows', type=int, default=short_history.WINDOWS,
                        help='windows per bag at each of 12, 24 and 64 waves of history in '
                             f'the short-history section (default {short_history.WINDOWS}; '
                             '0 skips it; run when auto is among the methods)')
    parser.add_argument('--no-figures', action='store_true',
                        help='skip figures and report.md (no matplotlib needed)')
    parser.add_argument('--progress', dest='progress', action='store_true', default=None,
                        help='force the progress bar (default: only on a terminal)')
    parser.add_argument('--no-progress', dest='progress', action='store_false')
    return parser


def main(argv=None):
    """Run the ``evaluate`` command; return the exit status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if '--ros-args' in argv:            # tolerate ``ros2 run`` remappings
        argv = argv[:argv.index('--ros-args')]
    args = _parser().parse_args(argv)
    from ..executable import run_main
    return run_main('evaluate: error', lambda _: _run(args, argv), argv)


def _run(args, argv):
    started = datetime.datetime.now(datetime.timezone.utc)
    config = read_config(args.config)
    spw = int(config.get('samples_per_wave') or SAMPLES_PER_WAVE)
    design = study.StudyDesign(niw=args.niw, now=args.now, nde=args.nde, nts=args.nts,
                               samples=args.samples, seed=args.seed, samples_per_wave=spw,
                               hankel_shifts=args.hankel_shifts,
                               stabilize=bool(config.get('stabilize', True)),
                               methods=args.methods, history_waves=args.history_waves,
                               paper_setup=_paper_setup(config))
    if args.workers is not None and args.workers < 1:
        raise ValueError(f'--workers must be >= 1, got {args.workers}')
    if args.short_history_windows < 0:
        raise ValueError('--short-history-windows must be >= 0, '
                         f'got {args.short_history_windows}')
    labels = [pathlib.Path(bag).resolve() for bag in args.bags]
    if len(set(labels)) != len(labels):
        raise ValueError('a bag is given twice')
    series = [load_input(bag, config, spw, args) for bag in args.bags]
    names = [s.label for s in series]
    if len(set(names)) != len(names):
        raise ValueError(f'bags must have distinct folder names, got {names}')
    workers = args.workers if args.workers is not None else (os.cpu_count() or 1)
    result = study.run_study(series, design, workers=workers, scheduler=args.scheduler,
                             progress=args.progress, modal=not args.no_modal,
                             modal_waves=args.modal_waves)
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = study.table_rows(result)
    table_written = _aside(study.write_table, result, out / 'study.csv')
    try:
        _write_summaries(args, argv, config, design, series, result, rows, started, out)
    finally:
        table_written()
    print(f'wrote {out}/study.csv ({rows} rows), summary.json, provenance.json'
          + ('' if args.no_figures else ', figures/, report.md'))
    return 0


def _aside(function, *args):
    """
    Run ``function(*args)`` in a forked child and return a function that waits for it.

    The tidy table is written this way (KCS: 6.7 s of formatting for 330 330 rows) while
    the parent summarises and draws, on the second core. The child shares the study's
    arrays copy-on-write, so nothing is pickled. Where ``fork`` is unavailable the call is
    made at once. The waiting function raises ``RuntimeError`` if the child failed (its
    traceback is on stderr).
    """
    if 'fork' not in multiprocessing.get_all_start_methods():
        function(*args)
        return lambda: None
    child = multiprocessing.get_context('fork').Process(target=function, args=args)
    child.start()

    def wait():
        child.join()
        if child.exitcode != 0:
            raise RuntimeError(f'{function.__name__} failed in its process '
                               f'(exit code {child.exitcode})')
    return wait


def _write_summaries(args, argv, config, design, series, result, rows, started, out):
    """Write summary.json, provenance.json, the figures and report.md; print the headline."""
    summary = study.summarize(result)
    summary['configured_setup'] = _configured_setup(summary, config)
    if args.short_history_windows and AUTO in design.methods:
        summary['short_history'] = short_history.short_history_section(
            series, design.samples_per_wave, args.short_history_windows, args.seed)
    (out / 'summary.json').write_text(json.dumps(summary, indent=1, default=_json) + '\n',
                                      encoding='utf-8')
    provenance = {
        'command': ['evaluate'] + argv,
        'started_utc': started.isoformat(timespec='seconds'),
        'runtime_s': result.runtime_s,
        'config': {'file': str(pathlib.Path(args.config).resolve()), 'parameters': config},
        'design': design.as_dict(),
        'bags': [dict(s.source, label=s.label, dt_s=s.dt, encounter_period_s=s.encounter_period,
                      variables=list(s.names)) for s in series],
        'versions': _versions(),
        'workers': result.workers,
        'scheduler': result.scheduler,
        'table_rows': rows,
    }
    (out / 'provenance.json').write_text(json.dumps(provenance, indent=1, default=_json) + '\n',
                                         encoding='utf-8')
    if not args.no_figures:
        from .figures import write_figures, write_report, write_short_history_figure
        figures = write_figures(result, summary, out / 'figures')
        if 'short_history' in summary:
            write_short_history_figure(summary['short_history'],
                                       out / 'figures' / 'short_history.png')
        write_report(result, summary, provenance, figures, out)
    print(_headline_text(summary, result))


def _paper_setup(config):
    """Return the configured fixed setup (NIW, NDE, NTS), or None if the file lacks one."""
    setup = tuple(config.get(key) for key in ('niw', 'nde', 'nts'))
    return None if None in setup else tuple(int(value) for value in setup)


def _configured_setup(summary, config):
    """Return the configured setup with its median NRMSE per bag and NOW (if in the design)."""
    setup = {key: config.get(key) for key in ('niw', 'nde', 'nts', 'now')}
    scores = {}
    for label, bag in summary['bags'].items():
        scores[label] = {cell['now']: cell['nrmse']['median'] for cell in bag['cells']
                         if cell['method'] == study.DMD and
                         (cell['niw'], cell['nde'], cell['nts']) ==
                         (setup['niw'], setup['nde'], setup['nts'])}
    setup['median_nrmse_by_bag_and_now'] = scores
    return setup


def _json(value):
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, (np.floating,)):
        return float(value)
    if isinstance(value, np.ndarray):
        return value.tolist()
    return str(value)


def _headline_text(summary, result):
    lines = [f'study: {len(result.bags)} bag(s), {result.design.samples} windows, '
             f'{result.runtime_s:.1f} s ({result.scheduler})']
    for label, bag in summary['bags'].items():
        rows = bag['headline_held_out'] or bag['headline_in_sample']
        for row in rows:
            parts = [f'{label} NOW={row["now"]}: median NRMSE']
            for family in ('persistence', 'dmd', 'hankel', 'best_admd'):
                if family in row:
                    entry = row[family]
                    parts.append(f'{family} {entry["nrmse"]["median"]:.3f}'
                                 + ('' if family == 'persistence' else
                                    f' (NIW {entry["niw"]}, NDE {entry["nde"]}, '
                                    f'NTS {entry["nts"]})'))
            lines.append('; '.join(parts))
        lines += _skill_text(label, bag)
    return '\n'.join(lines)


def _skill_text(label, bag):
    """Lines of the auto forecaster against the best baseline, with its intervals."""
    lines = []
    for row in bag['skill_held_out'] or bag['skill_in_sample']:
        methods = row['methods']
        if 'auto' not in methods:
            continue
        auto = methods['auto']
        text = f'{label} NOW={row["now"]}: auto {auto["nrmse"]["median"]:.3f}'
        if 'best_baseline' in row:
            base = row['best_baseline']
            name = base['method'] + (f' NIW {base["niw"]}' if base['niw'] else '')
            test = row['paired_tests'].get('auto~best_baseline') or {}
            text += (f', best baseline {name} skill {auto["skill_vs_best_baseline_pct"]:+.1f} %'
                     f' (p = {test.get("wilcoxon_p_two_sided", float("nan")):.2g})')
        interval = row.get('auto_interval')
        if interval:
            text += (f'; 90 % interval coverage {interval["coverage"]:.3f}, width '
                     f'{interval["width"]:.2f} sd')
        lines.append(text)
    return lines


if __name__ == '__main__':
    sys.exit(main())
