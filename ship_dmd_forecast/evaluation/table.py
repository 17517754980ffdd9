# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""Tidy table of a study (``study.csv``): one row per series, window, setup and horizon."""
import numpy as np

from .design import METRICS
from .results import INTERVAL_STATISTICS, PERSISTENCE

#: Interval columns (``auto`` only; empty for the other methods).
INTERVAL_COLUMNS = tuple(f'interval_{name}' for name in INTERVAL_STATISTICS)


def table_columns(result):
    """Column names of the tidy table (variables: union over series, in first-seen order)."""
    names = []
    for bag in result.bags:
        names += [name for name in bag.series.names if name not in names]
    head = ['bag', 'window', 'origin_index', 'origin_time_s', 'method', 'niw', 'now', 'nde',
            'nts'] + list(METRICS)
    per = [f'{metric}:{name}' for metric in METRICS + ('max_xcorr',) for name in names]
    return head + per + list(INTERVAL_COLUMNS), names


def table_rows(result):
    """Return the number of data rows :func:`write_table` writes for ``result``."""
    return sum(len(bag.scores) * len(result.design.now) * len(bag.origins)
               for bag in result.bags)


def write_table(result, path):
    """
    Write the tidy table: one row per window and setup, CSV.

    Columns: ``bag, window, origin_index, origin_time_s, method, niw, now, nde, nts``, the
    four metrics averaged over variables, then ``<metric>:<variable>`` per variable and
    ``max_xcorr:<variable>`` (:func:`max_cross_correlation` of the NIW-wave past and the
    NOW-wave future; empty for the methods without a setup), and ``interval_coverage``,
    ``interval_width`` (``auto``: fraction of the window's truth samples inside the 90 %
    interval and mean width in whole-series deviations, means over variables; empty
    otherwise). A variable absent from a series is empty.

    Parameters
    ----------
    result : StudyResult
        The study.
    path : str or path-like
        Output file.

    Returns
    -------
    int
        Number of data rows.

    """
    columns, names = table_columns(result)
    with open(path, 'w', encoding='utf-8') as stream:
        stream.write(','.join(columns) + '\n')
        for bag in result.bags:
            label = bag.series.label.replace(',', '_').replace('%', '%%')
            index = {name: i for i, name in enumerate(bag.series.names)}
            ident = np.column_stack((np.arange(len(bag.origins)), bag.origins,
                                     bag.series.time[bag.origins]))
            for key in sorted(bag.scores):
                method, niw, nde, nts = key
                for i, now in enumerate(result.design.now):
                    per = bag.scores[key][i]                       # (4, B, n)
                    blocks = [ident, per.mean(axis=-1).T]
                    fmt = [f'{label},%d,%d,%.6f,{method},{niw},{now},{nde},{nts}',
                           ','.join(['%.6g'] * len(METRICS))]
                    xcorr = bag.xcorr.get((niw, now)) if method != PERSISTENCE else None
                    intervals = bag.intervals.get(key)
                    for j in range(len(METRICS) + 1):
                        present = []
                        for name in names:
                            if name not in index or (j == len(METRICS) and xcorr is None):
                                fmt.append('')
                                continue
                            fmt.append('%.6g')
                            source = xcorr if j == len(METRICS) else per[j]
                            present.append(source[:, index[name]])
                        if present:
                            blocks.append(np.column_stack(present))
                    if intervals is None:
                        fmt += [''] * len(INTERVAL_COLUMNS)
                    else:
                        fmt += ['%.6g'] * len(INTERVAL_COLUMNS)
                        blocks.append(intervals[i].mean(axis=-1).T)
                    np.savetxt(stream, np.hstack(blocks), fmt=','.join(fmt))
    return table_rows(result)
