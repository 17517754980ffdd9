# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
Summary of a study (``summary.json``): medians, quartiles, best setups and baselines.

Per series (:func:`summarize_bag`): every cell's quartiles, the best setup per NIW and NOW,
the best ADMD against DMD, pure-delay DMD and persistence in-sample and held out
(:func:`headline`), the agreement of the four metrics (:func:`metric_consistency`) and the
modal analysis (:func:`modal_summary`); :func:`summarize` gathers the whole study.
"""
import math

import numpy as np
from scipy import stats

from .design import METRICS
from .results import DMD, HANKEL, PERSISTENCE, window_scores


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


def _best(bag, keys, now, design, windows):
    """Key with the lowest median NRMSE over ``windows`` (ties: first in design order)."""
    medians = [_median(window_scores(bag, key, now, design)[windows]) for key in keys]
    return keys[int(np.argmin(medians))], float(min(medians))


def _describe(key):
    method, niw, nde, nts = key
    return {'method': method, 'niw': niw, 'nde': nde, 'nts': nts}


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
    families = {
        'best_admd': _admd_keys(design, include_dmd=False),
        'dmd': [(DMD, niw, 0, 0) for niw in design.niw] if (0 in design.nde and
                                                            0 in design.nts) else [],
        'hankel': [(HANKEL, niw, 0, design.hankel_shifts) for niw in design.niw],
        'persistence': [(PERSISTENCE, 0, 0, 0)],
    }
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
                base = _median(chosen[family])
                improvement[family] = float(100.0 * (1.0 - _median(admd) / base))
                finite = np.isfinite(admd) & np.isfinite(chosen[family])
                diff = admd[finite] - chosen[family][finite]
                if np.count_nonzero(diff) > 0:
                    test = stats.wilcoxon(admd[finite], chosen[family][finite],
                                          alternative='less')
                    tests[family] = {'wilcoxon_p_less': float(test.pvalue),
                                     'fraction_windows_better': float(np.mean(diff < 0))}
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
    keys = _admd_keys(design)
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
            keys = [(DMD, niw, nde, nts) for nde in design.nde for nts in design.nts]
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
        },
        'runtime_s': result.runtime_s,
        'workers': result.workers,
        'scheduler': result.scheduler,
        'bags': {bag.series.label: summarize_bag(bag, result.design) for bag in result.bags},
    }
