# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
The study's short-history section: skill and coverage at 12, 24 and 64 waves of history.

A node forecasts from its minimum history on, after every start and reset (issue 22 A.5).
:func:`short_history_section` scores :class:`ship_dmd_forecast.auto.AutoForecaster` and the
study's VAR baseline (:class:`ship_dmd_forecast.baselines.VAR` with its defaults) on the same
random windows of each series with :data:`HISTORIES` waves of history: the median over
windows of the NRMSE averaged over variables at NOW 1, 2 and 4 waves (each variable
normalised by its deviation over the horizon, :func:`ship_dmd_forecast.metrics.nrmse`), and
the coverage of auto's 90 % band over the 4 waves after each window, for all variables and
per variable. ``figures.write_short_history_figure`` draws both against the history length.
``evaluate`` writes the section into ``summary.json`` (key ``short_history``), the figure
to ``figures/short_history.png`` and a table into ``report.md`` (:func:`report_lines`).

Key decisions:

* A modest, fixed number of windows per history (:data:`WINDOWS`, option
  ``--short-history-windows``) keeps the study fast; the windows differ per history length
  (seed ``seed + 1000 x waves``), as in ``bench/bench_short_history.py``.
* A history the record cannot hold is left out of the section (``windows`` 0).
"""
import numpy as np

from ..auto import AutoForecaster
from ..baselines import VAR
from ..metrics import nrmse

#: History lengths [waves].
HISTORIES = (12, 24, 64)
#: Random windows per series and history length.
WINDOWS = 12
#: Horizons [waves] of the skill figures, and the band's level.
NOWS = (1, 2, 4)
LEVEL = 0.9


def window_ends(samples, history_samples, steps, windows, seed):
    """Return sorted window ends (exclusive) with ``history_samples`` before, ``steps`` after."""
    first, last = history_samples, samples - steps
    if last < first:
        return np.zeros(0, dtype=int)
    rng = np.random.default_rng(seed)
    candidates = np.arange(first, last + 1)
    return np.sort(rng.choice(candidates, min(windows, len(candidates)), replace=False))


def score_window(history, truth, dt, samples_per_wave):
    """
    Score auto and the VAR on one window.

    Returns the NRMSE (len(NOWS), n) of auto and of the VAR at each NOW and where the truth
    (steps, n) lies inside auto's band at LEVEL.
    """
    steps = max(NOWS) * samples_per_wave
    auto = AutoForecaster(samples_per_wave, now=max(NOWS), level=LEVEL).fit(history, dt)
    forecast = auto.forecast(steps)
    lo, hi = auto.interval(steps, level=LEVEL)
    var = VAR().fit(history, dt).forecast(steps)
    leads = [now * samples_per_wave for now in NOWS]
    return (np.array([nrmse(forecast[:m], truth[:m]) for m in leads]),
            np.array([nrmse(var[:m], truth[:m]) for m in leads]),
            (truth >= lo) & (truth <= hi))


def short_history_section(series, samples_per_wave, windows=WINDOWS, seed=0,
                          histories=HISTORIES):
    """
    Return the short-history section: per series and history length, skill and coverage.

    Parameters
    ----------
    series : sequence of ship_dmd_forecast.evaluation.Series
        The records on the uniform grid.
    samples_per_wave : int
        Grid samples per encounter wave.
    windows : int
        Random windows per series and history length (0: an empty section).
    seed : int
        Window seed; history ``w`` waves uses ``seed + 1000 w``.
    histories : sequence of int
        History lengths [waves] (auto needs at least its minimum history).

    Returns
    -------
    dict
        ``histories_waves``, ``nows_waves``, ``level``, ``windows`` and per series label,
        per history (key: waves as a string): ``windows``, ``history_samples``,
        ``auto_nrmse`` and ``var_nrmse`` (median over windows of the NRMSE averaged over
        variables, one value per NOW), ``coverage`` (all variables) and
        ``coverage_by_variable``.

    """
    steps = max(NOWS) * samples_per_wave
    minimum = AutoForecaster(samples_per_wave, now=max(NOWS), level=LEVEL).minimum_samples
    section = {'histories_waves': list(histories), 'nows_waves': list(NOWS), 'level': LEVEL,
               'windows': int(windows), 'bags': {}}
    for record in series:
        values = np.asarray(record.values, dtype=float)
        cells = {}
        for waves in histories:
            length = max(minimum, waves * samples_per_wave
                         + AutoForecaster(samples_per_wave, now=max(NOWS)).history)
            ends = window_ends(len(values), length, steps, windows, seed + 1000 * waves)
            if len(ends) == 0:
                cells[str(waves)] = {'windows': 0, 'history_samples': int(length)}
                continue
            scored = [score_window(values[end - length:end], values[end:end + steps],
                                   record.dt, samples_per_wave) for end in ends]
            auto, var, inside = (np.array(part) for part in zip(*scored))
            cells[str(waves)] = {
                'windows': len(ends), 'history_samples': int(length),
                'auto_nrmse': np.median(auto.mean(axis=-1), axis=0).tolist(),
                'var_nrmse': np.median(var.mean(axis=-1), axis=0).tolist(),
                'coverage': float(inside.mean()),
                'coverage_by_variable': dict(zip(record.names,
                                                 inside.mean(axis=(0, 1)).tolist()))}
        section['bags'][record.label] = cells
    return section


def report_lines(summary):
    """Markdown lines of the section for ``report.md`` (none if the summary lacks it)."""
    section = summary.get('short_history')
    if not section:
        return []
    lines = ['## Short history', '',
             f'auto against the VAR baseline on {section["windows"]} random windows per bag '
             f'and history length: median NRMSE (averaged over variables) at NOW '
             f'{"/".join(map(str, section["nows_waves"]))} waves, coverage of the '
             f'{section["level"]:.0%} band over {max(section["nows_waves"])} waves.', '',
             '| bag | history [waves] | windows | auto NRMSE | VAR NRMSE | coverage |',
             '|---|---|---|---|---|---|']
    for label, cells in section['bags'].items():
        for waves, cell in cells.items():
            if cell['windows'] == 0:
                lines.append(f'| {label} | {waves} | 0 (record too short) | - | - | - |')
                continue
            auto, var = ('/'.join(f'{v:.3f}' for v in cell[key])
                         for key in ('auto_nrmse', 'var_nrmse'))
            lines.append(f'| {label} | {waves} | {cell["windows"]} | {auto} | {var} | '
                         f'{cell["coverage"]:.3f} |')
    return lines + ['', '![short_history](figures/short_history.png)', '']
