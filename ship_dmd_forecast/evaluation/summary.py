# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
Summary of a study (``summary.json``): medians, quartiles, best setups and baselines.

Per series (:func:`summarize_bag`): every cell's quartiles, the best setup per NIW and NOW,
the best ADMD against DMD, pure-delay DMD and persistence in-sample and held out
(:func:`headline`), every method against the best baseline and persistence with the
``auto`` forecaster's interval coverage (:func:`skill`), the agreement of the four metrics
(:func:`metric_consistency`) and the modal analysis (:func:`modal_summary`);
:func:`summarize` gathers the whole study.
"""
import math

import numpy as np
from scipy import stats

from .design import METRICS
from .methods import INTERVAL_LEVEL
from .results import AUTO, BASELINES, DMD, HANKEL, INTERVAL_STATISTICS, LIMIT, PERSISTENCE
from .results import window_scores


def _quartiles(values):
    """Median and quartiles of finite values, with the count of non-finite ones."""
    finite = values[np.isfinite(values)]
    if finite.size == 0:
        return {'median': None, 'q1': None, 'q3': None, 'nonfinite': int(values.size)}
    q1, median, q3 = np.percentile(finite, (25, 50, 75))
    return {'median': float(median), 'q1': float(q1), 'q3': float(q3),
            'nonfinite': int(values.size - finite.size)}


def _median(values):
    finite = values[np.isfinite(values)]
    return float(np.median(finite)) if finite.size else math.inf


def _admd_keys(design, include_dmd=True):
    return [(DMD, niw, nde, nts) for niw in design.niw for nde in design.nde
            for nts in design.nts if include_dmd or (nde, nts) != (0, 0)]


def _present(bag, keys):
    return [key for key in keys if key in bag.scores]


def _best(bag, keys, now, design, windows):
    """Key with the lowest median NRMSE over ``windows`` (ties: first in design order)."""
    medians = [_median(window_scores(bag, key, now, design)[windows]) for key in keys]
    return keys[int(np.argmin(medians))], float(min(medians))


def _describe(key):
    method, niw, nde, nts = key
    return {'method': method, 'niw': niw, 'nde': nde, 'nts': nts}


def _families(design):
    """Candidate keys of the ADMD families and the setup-free baselines."""
    return {
        'best_admd': _admd_keys(design, include_dmd=False),
        'dmd': [(DMD, niw, 0, 0) for niw in design.niw] if (0 in design.nde and
                                                            0 in design.nts) else [],
        'hankel': [(HANKEL, niw, 0, design.hankel_shifts) for niw in design.niw],
        'persistence': [(PERSISTENCE, 0, 0, 0)],
    }


def _skill_pct(values, reference):
    """``100 (1 - median(values) / median(reference))`` [%]."""
    return float(100.0 * (1.0 - _median(values) / _median(reference)))


def paired_test(a, b):
    """
    Paired Wilcoxon signed-rank test of per-window scores ``a`` against ``b``.

    Returns
    -------
    dict or None
        ``wilcoxon_p_less`` (one-sided: ``a`` lower), ``wilcoxon_p_two_sided`` and
        ``fraction_windows_better`` (share of windows with ``a < b``), over windows where
        both are finite; ``None`` when every difference is zero.

    """
    finite = np.isfinite(a) & np.isfinite(b)
    diff = a[finite] - b[finite]
    if np.count_nonzero(diff) == 0:
        return None
    less = stats.wilcoxon(a[finite], b[finite], alternative='less')
    both = stats.wilcoxon(a[finite], b[finite])
    return {'wilcoxon_p_less': float(less.pvalue), 'wilcoxon_p_two_sided': float(both.pvalue),
            'fraction_windows_better': float(np.mean(diff < 0))}


def skill(bag, design, windows_select=None, windows_score=None):
    """
    Every method's median NRMSE and its skill against the best baseline and persistence.

    Families with a choice (best ADMD, standard DMD and Hankel DMD over their setups, and
    the best baseline: the lowest median among the Hankel DMD setups and the setup-free
    baselines, :data:`.results.BASELINES`) are chosen on ``windows_select``; everything is
    scored on ``windows_score`` (both all windows by default). Skill is
    ``100 (1 - median / median of the reference)`` [%]. ``auto`` is tested (paired
    Wilcoxon) against the best baseline, the best ADMD and the paper's setup
    (``design.paper_setup``, when it is a cell).

    Returns
    -------
    list of dict
        One entry per NOW: ``best_baseline``; ``methods`` (name -> setup, NRMSE quartiles,
        ``skill_vs_best_baseline_pct``, ``skill_vs_persistence_pct``); ``paired_tests``;
        ``auto_interval`` (coverage and width, means over all windows and variables);
        ``auto_vs_limit`` (:func:`limit_ratio`) when both were scored.

    """
    count = len(bag.origins)
    select = np.arange(count) if windows_select is None else windows_select
    score = np.arange(count) if windows_score is None else windows_score
    families = {name: _present(bag, keys) for name, keys in _families(design).items()}
    fixed = [key for key in bag.scores if key[1:] == (0, 0, 0) and key[0] != PERSISTENCE]
    families.update({key[0]: [key] for key in sorted(fixed)})
    if design.paper_setup is not None:
        families['paper_setup'] = _present(bag, [(DMD,) + tuple(design.paper_setup)])
    baselines = families['hankel'] + _present(
        bag, [(name, 0, 0, 0) for name in BASELINES if name != HANKEL])
    rows = []
    for now in design.now:
        chosen = {}
        for name, keys in families.items():
            if keys:
                chosen[name] = _best(bag, keys, now, design, select)[0]
        if baselines:
            chosen['best_baseline'] = _best(bag, baselines, now, design, select)[0]
        values = {name: window_scores(bag, key, now, design)[score]
                  for name, key in chosen.items()}
        row = {'now': now, 'methods': {}, 'paired_tests': {}}
        if 'best_baseline' in chosen:
            row['best_baseline'] = _describe(chosen['best_baseline'])
        for name, key in chosen.items():
            if name == 'best_baseline':
                continue
            entry = dict(_describe(key), nrmse=_quartiles(values[name]))
            for reference in ('best_baseline', 'persistence'):
                entry[f'skill_vs_{reference}_pct'] = (
                    _skill_pct(values[name], values[reference]) if reference in values
                    else None)
            row['methods'][name] = entry
        if AUTO in values:
            for other in ('best_baseline', 'best_admd', 'paper_setup'):
                if other in values:
                    row['paired_tests'][f'auto~{other}'] = paired_test(values[AUTO],
                                                                       values[other])
        if AUTO in values and LIMIT in values:
            row['auto_vs_limit'] = limit_ratio(values[AUTO], values[LIMIT])
        row['auto_interval'] = interval_summary(bag, design, now)
        rows.append(row)
    return rows


def limit_ratio(auto, limit):
    """Median NRMSE of ``auto`` over the limit's on the windows both score, or None."""
    held_out = np.isfinite(limit) & np.isfinite(auto)
    if not held_out.any():
        return None
    return {'windows': int(held_out.sum()),
            'ratio': _median(auto[held_out]) / _median(limit[held_out])}


def interval_summary(bag, design, now):
    """Mean coverage and width of ``auto``'s intervals at ``now`` over all windows, or None."""
    stored = bag.intervals.get((AUTO, 0, 0, 0))
    if stored is None:
        return None
    per = stored[design.now.index(now)]
    out = {'level': INTERVAL_LEVEL, 'windows': int(per.shape[1])}
    for j, name in enumerate(INTERVAL_STATISTICS):
        window = per[j].mean(axis=-1)
        finite = window[np.isfinite(window)]
        out[name] = float(finite.mean()) if finite.size else None
        out[f'{name}_quartiles'] = _quartiles(window)
    out['nonfinite_width_windows'] = int(np.sum(~np.isfinite(per[1].mean(axis=-1))))
    return out


def headline(bag, design, windows_select=None, windows_score=None):
    """
    Best ADMD versus DMD, pure-delay DMD and persistence at every horizon.

    Each family's best setup (ADMD over NIW, NDE, NTS with (NDE, NTS) != (0, 0); DMD and
    Hankel DMD over NIW) is chosen by median NRMSE on ``windows_select`` and scored on
    ``windows_score`` (both all windows by default: the paper's in-sample choice).

    Returns
    -------
    list of dict
        One entry per NOW with each family's setup, median NRMSE and quartiles, and the
        relative reduction of median NRMSE of the best ADMD [%].

    """
    count = len(bag.origins)
    select = np.arange(count) if windows_select is None else windows_select
    score = np.arange(count) if windows_score is None else windows_score
    families = {name: _present(bag, keys) for name, keys in _families(design).items()}
    rows = []
    for now in design.now:
        row = {'now': now}
        chosen = {}
        for family, keys in families.items():
            if not keys:
                continue
            key, _ = _best(bag, keys, now, design, select)
            values = window_scores(bag, key, now, design)[score]
            chosen[family] = values
            row[family] = dict(_describe(key), nrmse=_quartiles(values))
        if 'best_admd' in chosen:
            admd = chosen['best_admd']
            improvement, tests = {}, {}
            for family in ('dmd', 'hankel', 'persistence'):
                if family not in chosen:
                    continue
                improvement[family] = _skill_pct(admd, chosen[family])
                test = paired_test(admd, chosen[family])
                if test is not None:
                    tests[family] = test
            row['improvement_pct'] = improvement
            row['paired_tests'] = tests
        rows.append(row)
    return rows


def metric_consistency(bag, design):
    """
    Spearman rank correlation across setups of the median metrics, per horizon.

    Over every ADMD cell (NIW, NDE, NTS, standard DMD included) at one NOW, the medians of
    an error metric (NRMSE, NAMMAE; lower is better) should rank setups opposite to the
    medians of an agreement metric (R, AAM; higher is better): a negative correlation.

    Returns
    -------
    dict
        ``{now: {'nrmse~r': rho, 'nrmse~aam': rho, 'nammae~r': rho, 'nammae~aam': rho,
        'nrmse~nammae': rho, 'r~aam': rho}}``.

    """
    keys = _present(bag, _admd_keys(design))
    out = {}
    for now in design.now:
        medians = {metric: np.array([_median(window_scores(bag, key, now, design, metric))
                                     for key in keys]) for metric in METRICS}
        row = {}
        for a, b in (('nrmse', 'r'), ('nrmse', 'aam'), ('nammae', 'r'), ('nammae', 'aam'),
                     ('nrmse', 'nammae'), ('r', 'aam')):
            rho = stats.spearmanr(medians[a], medians[b]).statistic if len(keys) > 2 else None
            row[f'{a}~{b}'] = None if rho is None or not np.isfinite(rho) else float(rho)
        out[now] = row
    return out


def modal_summary(modal):
    """JSON-ready summary of a :class:`ModalResult`."""
    if modal is None:
        return None
    ranks = modal.rank_summary()
    frequency, _ = modal.dominant_oscillatory()
    return {
        'windows': int(modal.frequency.shape[0]), 'waves': modal.waves,
        'nde': modal.nde, 'nts': modal.nts,
        'dominant_oscillatory_frequency_rad_s': _quartiles(frequency),
        'ranks': [{'rank': i,
                   'windows': int(ranks['count'][i]),
                   'frequency_rad_s': list(map(float, ranks['frequency'][:, i])),
                   'growth_rate_1_s': list(map(float, ranks['growth_rate'][:, i])),
                   'participation': list(map(float, ranks['participation'][:, i])),
                   'shape_median': dict(zip(modal.names,
                                            map(float, ranks['shapes'][1, i])))}
                  for i in range(len(ranks['count']))],
        'percentiles': [25, 50, 75],
    }


def summarize_bag(bag, design):
    """Summary of one series: every cell, best setups, baselines, consistency, modes."""
    names = bag.series.names
    cells = []
    for key in sorted(bag.scores, key=lambda k: (k[0], k[1], k[2], k[3])):
        for now in design.now:
            per = bag.scores[key][design.now.index(now)]
            entry = dict(_describe(key), now=now)
            for j, metric in enumerate(METRICS):
                entry[metric] = _quartiles(per[j].mean(axis=-1))
            with np.errstate(invalid='ignore'):
                entry['nrmse_median_by_variable'] = {
                    name: float(np.nanmedian(per[0][:, i])) for i, name in enumerate(names)}
            cells.append(entry)
    best = []
    for niw in design.niw:
        for now in design.now:
            keys = _present(bag, [(DMD, niw, nde, nts) for nde in design.nde
                                  for nts in design.nts])
            if keys:
                key, value = _best(bag, keys, now, design, np.arange(len(bag.origins)))
                best.append(dict(_describe(key), now=now, median_nrmse=value))
    count = len(bag.origins)
    select, score = np.arange(0, count, 2), np.arange(1, count, 2)
    return {
        'label': bag.series.label,
        'variables': list(names),
        'windows': count,
        'dt_s': float(bag.series.dt),
        'encounter_period_s': float(bag.series.encounter_period),
        'grid_samples': int(bag.series.values.shape[0]),
        'source': bag.series.source,
        'cells': cells,
        'best_setup_per_niw_now': best,
        'headline_in_sample': headline(bag, design),
        'headline_held_out': headline(bag, design, select, score) if count >= 4 else None,
        'history_waves': int(bag.history_waves),
        'skill_held_out': skill(bag, design, select, score) if count >= 4 else None,
        'skill_in_sample': skill(bag, design),
        'metric_consistency_spearman': metric_consistency(bag, design),
        'modal_analysis': modal_summary(bag.modal),
    }


def summarize(result):
    """JSON-ready summary of a whole study (one entry per series)."""
    return {
        'design': result.design.as_dict(),
        'conventions': {
            'metrics': 'per window and variable on variables standardised with the mean and '
                       'deviation of their whole grid series; window score = mean over '
                       'variables; medians and quartiles over windows',
            'persistence': 'stored with niw = nde = nts = 0',
            'hankel': f'pure-delay DMD, ADMD(nde=0, nts={result.design.hankel_shifts})',
            'best_admd': 'lowest median NRMSE over NIW, NDE, NTS with (NDE, NTS) != (0, 0)',
            'held_out': 'setups chosen on even-numbered windows, scored on odd-numbered ones',
            'improvement_pct': '100 (1 - median NRMSE of best ADMD / median of baseline)',
            'skill': 'skill_vs_<reference>_pct = 100 (1 - median NRMSE / median of the '
                     'reference); best_baseline = lowest median NRMSE among the Hankel DMD '
                     'setups and the setup-free baselines (persistence, periodic persistence, '
                     'channel AR, VAR, window mean), chosen on the selection windows',
            'history_waves': 'waves of past before every origin for auto, VAR, channel AR '
                             'and the window mean (plus their lag history); every method is '
                             'scored at the same origins',
            'auto_interval': f'auto {INTERVAL_LEVEL:.0%} interval: coverage = fraction of '
                             'truth samples in [lo, hi]; width = mean (hi - lo) / whole-series '
                             'deviation; means over windows and variables',
            'paired_tests': 'Wilcoxon signed-rank on per-window NRMSE (scipy.stats.wilcoxon)',
            'limit': 'NOT causal: one VAR, lags 0..64 step 2, fitted on the first half of the '
                     'series, scored on the windows of the second half (NaN elsewhere); '
                     'auto_vs_limit = median auto / median limit on those windows',
        },
        'runtime_s': result.runtime_s,
        'workers': result.workers,
        'scheduler': result.scheduler,
        'bags': {bag.series.label: summarize_bag(bag, result.design) for bag in result.bags},
    }
