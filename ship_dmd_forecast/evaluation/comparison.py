# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
Text of the comparison of methods in ``report.md``: the headline and the skill table.

:func:`headline_lines` states, per horizon, what beats what and by how much, from the
held-out skill summary (:func:`.summary.skill`), with the paired Wilcoxon p-values, and the
coverage and width of the ``auto`` forecaster's 90 % intervals; :func:`skill_table` lists
every method's median NRMSE with quartiles and its skill against the best baseline and
persistence. Nothing here computes a statistic; the words follow the numbers' signs.
"""
#: Report names of the methods of the skill summary.
METHOD_NAMES = {'auto': 'auto', 'best_admd': 'best ADMD', 'paper_setup': 'paper setup',
                'dmd': 'standard DMD', 'hankel': 'Hankel DMD', 'persistence': 'persistence',
                'periodic_persistence': 'periodic persistence', 'channel_ar': 'channel AR',
                'var': 'VAR', 'window_mean': 'window mean'}
#: Significance level of the words "significantly" / "not significantly".
ALPHA = 0.05


def _name(entry, family=None):
    """Report name of a method entry, with its setup when it has one."""
    name = METHOD_NAMES.get(family or entry['method'], family or entry['method'])
    if entry['method'] == 'admd':
        return f'{name} ({entry["niw"]},{entry["nde"]},{entry["nts"]})'
    if entry['method'] == 'hankel':
        return f'{name} (NIW {entry["niw"]})'
    return name


def _versus(methods, tests, other, label, test_key=None):
    """One clause: auto against ``other`` with the relative change and the p-value."""
    if other not in methods:
        return None
    auto = methods['auto']['nrmse']['median']
    base = methods[other]['nrmse']['median']
    if auto is None or base is None:
        return None
    change = 100.0 * (1.0 - auto / base)
    word = 'lower' if change > 0 else 'higher'
    text = f'{abs(change):.1f} % {word} than {label} ({base:.3f})'
    test = tests.get(test_key or f'auto~{other}')
    if test:
        p = test['wilcoxon_p_two_sided']
        verdict = 'significant' if p < ALPHA else 'not significant'
        text += (f', paired Wilcoxon p = {p:.2g} ({verdict} at {ALPHA:g}; auto better on '
                 f'{100 * test["fraction_windows_better"]:.0f} % of windows)')
    return text


def headline_lines(entry):
    """
    Markdown lines of the headline of one series.

    Parameters
    ----------
    entry : dict
        The series' summary (:func:`.summary.summarize_bag`).

    Returns
    -------
    list of str
        One bullet per NOW, or a note when ``auto`` was not scored.

    """
    rows = entry.get('skill_held_out') or entry.get('skill_in_sample') or []
    held = 'held out' if entry.get('skill_held_out') else 'in sample'
    lines = [f'### Headline ({held}; median NRMSE over windows)', '']
    for row in rows:
        methods, tests = row['methods'], row['paired_tests']
        if 'auto' not in methods:
            continue
        auto = methods['auto']['nrmse']
        parts = [f'NOW {row["now"]}: auto {auto["median"]:.3f} '
                 f'(IQR {auto["q1"]:.3f}-{auto["q3"]:.3f})']
        if 'best_baseline' in row:
            best = row['best_baseline']
            family = 'hankel' if best['method'] == 'hankel' else best['method']
            parts.append(_versus(methods, tests, family, f'the best baseline, {_name(best)}',
                                 'auto~best_baseline'))
        for family in ('paper_setup', 'best_admd'):
            if family in methods:
                parts.append(_versus(methods, tests, family,
                                     f'the {_name(methods[family], family)}'))
        parts.append(_versus(methods, tests, 'persistence', 'persistence'))
        limit = row.get('auto_vs_limit')
        if limit:
            parts.append(f'{limit["ratio"]:.2f}x the median NRMSE of the linear limit on the '
                         f'{limit["windows"]} windows it holds out (a VAR fitted on the first '
                         'half: not causal)')
        interval = row.get('auto_interval')
        if interval and interval.get('coverage') is not None:
            parts.append(f'its {interval["level"]:.0%} interval covers '
                         f'{100 * interval["coverage"]:.1f} % of the truth samples, mean '
                         f'width {interval["width"]:.2f} whole-series deviations')
        lines.append('- ' + '; '.join(part for part in parts if part) + '.')
    if len(lines) == 2:
        lines.append('- auto was not scored (see `--methods`).')
    lines += ['', 'p-values: two-sided paired Wilcoxon signed-rank tests on per-window NRMSE '
              '(scipy.stats.wilcoxon). Best baseline and best ADMD are chosen on the '
              'even-numbered windows; every number above is on the odd-numbered ones.', '']
    return lines


def skill_table(entry):
    """Markdown table of every method's median NRMSE and skill per NOW (one series)."""
    rows = entry.get('skill_held_out') or entry.get('skill_in_sample') or []
    if not rows:
        return []
    lines = ['### Every method: median NRMSE [q1, q3]; skill vs best baseline / vs '
             'persistence', '',
             '| method | ' + ' | '.join(f'NOW {row["now"]}' for row in rows) + ' |',
             '|---|' + '---|' * len(rows)]
    for family in METHOD_NAMES:
        cells = []
        for row in rows:
            method = row['methods'].get(family)
            if method is None or method['nrmse']['median'] is None:
                cells.append('-')
                continue
            stats = method['nrmse']
            skills = [method.get(f'skill_vs_{ref}_pct') for ref in ('best_baseline',
                                                                    'persistence')]
            skills = ' / '.join('-' if value is None else f'{value:+.1f} %' for value in skills)
            setup = (f'({method["niw"]},{method["nde"]},{method["nts"]}) '
                     if method['method'] in ('admd', 'hankel') else '')
            cells.append(f'{setup}{stats["median"]:.3f} [{stats["q1"]:.3f}, '
                         f'{stats["q3"]:.3f}]; {skills}')
        if any(cell != '-' for cell in cells):
            lines.append(f'| {METHOD_NAMES[family]} | ' + ' | '.join(cells) + ' |')
    best = ', '.join(f'NOW {row["now"]}: {_name(row["best_baseline"])}' for row in rows
                     if 'best_baseline' in row)
    lines += ['', f'Best baseline: {best}.' if best else '', '']
    return lines
