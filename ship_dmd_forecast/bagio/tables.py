# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
Input tables of ``convert`` and ``evaluate``: CSV/TSV, NPZ and MAT files, column options, units.

:func:`load_columns` reads a file and checks its time column and the ``--column`` variables
(:func:`parse_columns`, :class:`ColumnSpec`), giving stamps [ns] and SI values to
:mod:`ship_dmd_forecast.bagio.convert`; :func:`read_table` reads a file by its suffix into a
:class:`Table`; :func:`is_table` tells a table from a bag.

Input
-----
The format follows the file name:

- ``.csv``, ``.tsv``, ``.txt``, ``.dat``: a text table with one header line of column names
  (lines starting with ``#`` and blank lines are skipped anywhere). The delimiter is sniffed
  from the first lines (comma, semicolon, tab, ``|``, else runs of white space) unless
  ``--delimiter`` is given (one character, or ``tab``, or ``space`` for white space). Empty
  cells and ``nan`` are missing values (rejected). Rows are reported by their file line (from 1).
- ``.npz`` (``numpy.savez``): columns are array names.
- ``.mat`` (MATLAB v5/v7 MAT-file, read with ``scipy.io.loadmat``; v7.3 files are HDF5:
  save with ``-v7``): columns are variable names.

In NPZ and MAT files a column is a vector (``N``, ``1 x N`` or ``N x 1``), or one column of
a matrix written ``NAME:INDEX``, with INDEX counted from 0 as in numpy (``data:0`` is
MATLAB's ``data(:,1)``). A matrix has one row per sample; one that is ``k x N`` (N the
length of the time column, k not N) is transposed. Rows are reported by their index (from 0).

Columns
-------
``--time COL``: the time column in seconds, >= 0 and below 2**31 s (e.g. Unix time); it
must increase strictly (after rounding to whole nanoseconds).

``--column VAR=COL[:UNIT]`` (repeated): registry variable VAR
(:data:`ship_dmd_forecast.variables.REGISTRY`) is the column COL in unit UNIT (default: the
variable's SI unit). The text after the last ``:`` is the unit unless it is a whole number
(a matrix index); a CSV column whose name contains ``:`` therefore needs an explicit unit.
Units (:data:`UNITS`) are converted to SI and must fit the variable's dimension:

=========  ==============================  ======================================
dimension  variables                       units
=========  ==============================  ======================================
angle      roll pitch yaw drift_angle      rad, deg
           rudder
length     x y z heave surge sway          m, mm
velocity   u v w speed                     m/s, kn (1852/3600 m/s)
rate       p q r                           rad/s, deg/s, rps (2 pi rad/s), rpm
force      thrust                          N, kN
moment     torque                          N*m, kN*m
=========  ==============================  ======================================

A variable may come from one source only (x/y or surge/sway, z or heave, u/v or
speed/drift_angle), and ``drift_angle`` needs ``speed``.
"""
import csv
import math
from pathlib import Path
import re

import numpy as np
from ship_dmd_forecast.messages import NS
from ship_dmd_forecast.variables import REGISTRY

#: File name suffixes read as tables (all others are taken for bags by ``evaluate``).
TEXT_SUFFIXES = ('.csv', '.tsv', '.txt', '.dat')
TABLE_SUFFIXES = TEXT_SUFFIXES + ('.npz', '.mat')

#: Unit -> (dimension, factor to SI).
UNITS = {
    'rad': ('angle', 1.0), 'deg': ('angle', math.pi / 180.0),
    'm': ('length', 1.0), 'mm': ('length', 1e-3),
    'm/s': ('velocity', 1.0), 'kn': ('velocity', 1852.0 / 3600.0),
    'rad/s': ('rate', 1.0), 'deg/s': ('rate', math.pi / 180.0),
    'rps': ('rate', 2.0 * math.pi), 'rpm': ('rate', 2.0 * math.pi / 60.0),
    'N': ('force', 1.0), 'kN': ('force', 1e3),
    'N*m': ('moment', 1.0), 'kN*m': ('moment', 1e3),
}

#: Registry SI unit -> dimension.
DIMENSIONS = {'rad': 'angle', 'm': 'length', 'm/s': 'velocity', 'rad/s': 'rate',
              'N': 'force', 'N m': 'moment'}

#: Groups of variables that set the same fields; one group may be used at a time.
_SOURCES = (
    (('x', 'y'), ('surge', 'sway')),
    (('z',), ('heave',)),
    (('u', 'v'), ('speed', 'drift_angle')),
)
_MAX_TIME_S = 2 ** 31 - 1


class ColumnSpec:
    """
    One ``--column VAR=COL[:UNIT]`` option.

    Parameters
    ----------
    text : str
        The option value.

    Attributes
    ----------
    variable, column, unit : str
        Registry variable, input column, unit (the variable's SI unit when not given).
    factor : float
        Factor from ``unit`` to SI.

    """

    def __init__(self, text):
        """Parse and check ``text``; raise ValueError when it is wrong."""
        self.text = text
        variable, sep, rest = text.partition('=')
        variable = variable.strip()
        if not sep or not variable or not rest:
            raise ValueError(f'--column {text!r}: expected VAR=COL[:UNIT]')
        if variable not in REGISTRY:
            raise ValueError(f'--column {text!r}: unknown variable {variable!r}; known: '
                             f'{" ".join(sorted(REGISTRY))}')
        si_unit = REGISTRY[variable].unit
        column, unit = rest, None
        head, colon, tail = rest.rpartition(':')
        if colon and not tail.strip().isdigit():
            column, unit = head, tail.strip()
        if unit is None:
            unit = si_unit.replace(' ', '*')
        if unit not in UNITS:
            raise ValueError(f'--column {text!r}: unknown unit {unit!r}; known: '
                             f'{" ".join(UNITS)}')
        dimension, factor = UNITS[unit]
        if dimension != DIMENSIONS[si_unit]:
            fitting = [u for u, (d, _) in UNITS.items() if d == DIMENSIONS[si_unit]]
            raise ValueError(f'--column {text!r}: unit {unit!r} measures {dimension}, but '
                             f'{variable} is measured in {si_unit} ({DIMENSIONS[si_unit]}); '
                             f'use one of {" ".join(fitting)}')
        if not column.strip():
            raise ValueError(f'--column {text!r}: empty column name')
        self.variable, self.column, self.unit, self.factor = variable, column, unit, factor

    def as_dict(self):
        """Return the specification as JSON-ready dict."""
        return {'variable': self.variable, 'column': self.column, 'unit': self.unit,
                'factor_to_si': self.factor}


def parse_columns(texts):
    """
    Parse and cross-check the ``--column`` options.

    Parameters
    ----------
    texts : sequence of str
        ``VAR=COL[:UNIT]`` texts.

    Returns
    -------
    list of ColumnSpec

    Raises
    ------
    ValueError
        For no columns, a bad option, a variable given twice, conflicting sources (e.g. x
        and surge), or drift_angle without speed.

    """
    specs = [ColumnSpec(text) for text in texts or ()]
    if not specs:
        raise ValueError('no --column VAR=COL[:UNIT] given')
    names = [s.variable for s in specs]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise ValueError(f'variable(s) {" ".join(twice)} given by several --column options')
    given = set(names)
    for first, second in _SOURCES:
        if given & set(first) and given & set(second):
            raise ValueError(f'{" ".join(sorted(given & set(first)))} and '
                             f'{" ".join(sorted(given & set(second)))} set the same message '
                             'fields; give one of them')
    if 'drift_angle' in given and 'speed' not in given:
        raise ValueError('drift_angle needs speed (u = speed cos(drift_angle), '
                         'v = speed sin(drift_angle))')
    return specs


class Table:
    """
    Named columns of an input file, with row labels for messages.

    Parameters
    ----------
    path : Path
        Input file.
    columns : dict of str to ndarray
        Columns by name (vectors or matrices with one row per sample).
    text : bool
        True for a text table (rows are file lines), False for NPZ/MAT arrays.
    lines : ndarray of int, optional
        File line of every row of a text table.
    fmt : str
        ``'csv'``, ``'npz'`` or ``'mat'``.
    delimiter : str, optional
        Delimiter of a text table (``None``: white space).

    """

    def __init__(self, path, columns, text, lines=None, fmt='csv', delimiter=None):
        """Store the columns; see the class documentation."""
        self.path, self.columns, self.text, self.lines = path, columns, text, lines
        self.format, self.delimiter = fmt, delimiter

    def where(self, row):
        """Return the label of ``row`` (0-based): ``line L`` or ``row index I``."""
        if self.text:
            return f'{self.path.name} line {int(self.lines[row])}'
        return f'{self.path.name} row index {int(row)}'

    def get(self, name, length=None, option=''):
        """
        Return column ``name`` (``NAME`` or ``NAME:INDEX``) as a float vector.

        Parameters
        ----------
        name : str
            Column name, with a matrix column index for NPZ/MAT files.
        length : int, optional
            Number of samples (the time column's); orients ``k x N`` matrices.
        option : str
            The command-line option naming the column, for messages.

        Returns
        -------
        ndarray of float, shape (N,)

        """
        where = f' ({option})' if option else ''
        key, index = name, None
        if not self.text:
            match = re.fullmatch(r'(.*):(\d+)', name)
            if match and name not in self.columns:
                key, index = match.group(1), int(match.group(2))
        if key not in self.columns:
            raise ValueError(f'{self.path.name}: no column {key!r}{where}; columns: '
                             f'{" ".join(sorted(self.columns))}')
        if self.text:
            return self.columns[key]
        array = self.columns[key]
        if array.dtype.kind not in 'biuf':
            raise ValueError(f'{self.path.name}: {key!r}{where} is not a numeric array '
                             f'(dtype {array.dtype})')
        array = np.asarray(array, dtype=float)
        if array.ndim == 2 and 1 in array.shape and index is None:
            array = array.reshape(-1)
        if array.ndim == 2:
            if length is not None and array.shape[0] != length and array.shape[1] == length:
                array = array.T
            if index is None:
                raise ValueError(f'{self.path.name}: {key!r}{where} is a {array.shape[0]} x '
                                 f'{array.shape[1]} matrix; name one column as '
                                 f'{key}:INDEX (0 to {array.shape[1] - 1})')
            if index >= array.shape[1]:
                raise ValueError(f'{self.path.name}: {key!r}{where} has {array.shape[1]} '
                                 f'columns; index {index} is out of range (0 to '
                                 f'{array.shape[1] - 1})')
            array = array[:, index]
        elif index is not None:
            raise ValueError(f'{self.path.name}: {key!r}{where} is a vector; drop the '
                             f':{index}')
        if array.ndim != 1:
            raise ValueError(f'{self.path.name}: {key!r}{where} has shape {array.shape}; '
                             'expected a vector or a matrix')
        if length is not None and array.size != length:
            raise ValueError(f'{self.path.name}: {name!r}{where} has {array.size} rows, the '
                             f'time column has {length}')
        return array


_DELIMITER_NAMES = {'tab': '\t', '\\t': '\t', 'space': None, 'whitespace': None}


def _sniff(lines, suffix):
    """Return the delimiter of a text table from its first lines (None: white space)."""
    sample = '\n'.join(lines[:20])
    try:
        return csv.Sniffer().sniff(sample, delimiters=',;\t|').delimiter
    except csv.Error:
        pass
    header = lines[0] if lines else ''
    for delimiter in ('\t', ',', ';', '|'):
        if delimiter in header:
            return delimiter
    return '\t' if suffix == '.tsv' and '\t' in sample else None


def _float(text):
    text = text.strip()
    if text == '' or text.lower() in ('nan', 'na'):
        return math.nan
    return float(text)


def read_text_table(path, delimiter=None, needed=None):
    """
    Read a CSV/TSV text table.

    Parameters
    ----------
    path : Path
        File with one header line of names; ``#`` lines and blank lines are skipped.
    delimiter : str, optional
        Field delimiter; sniffed when None (``'tab'``, ``'space'`` are accepted names).
    needed : iterable of str, optional
        Columns to convert to numbers (default all).

    Returns
    -------
    Table

    """
    try:
        text = path.read_text(encoding='utf-8-sig')
    except (OSError, UnicodeDecodeError) as error:
        raise ValueError(f'cannot read {path}: {error}') from None
    numbered = [(number, line) for number, line in enumerate(text.splitlines(), start=1)
                if line.strip() and not line.lstrip().startswith('#')]
    if not numbered:
        raise ValueError(f'{path.name}: no header line')
    if delimiter is not None:
        delimiter = _DELIMITER_NAMES.get(delimiter.lower(), delimiter)
        if delimiter is not None and len(delimiter) != 1:
            raise ValueError(f'--delimiter must be one character, tab or space, got '
                             f'{delimiter!r}')
    else:
        delimiter = _sniff([line for _, line in numbered], path.suffix.lower())

    def split(line):
        if delimiter is None:
            return line.split()
        return next(csv.reader([line], delimiter=delimiter))

    header = [name.strip() for name in split(numbered[0][1])]
    names = {}
    for position, name in enumerate(header):
        names.setdefault(name, []).append(position)
    rows = numbered[1:]
    needed = list(dict.fromkeys(header if needed is None else needed))
    columns = {}
    for name in needed:
        if name in names and len(names[name]) > 1:
            raise ValueError(f'{path.name} line {numbered[0][0]}: column {name!r} appears '
                             f'{len(names[name])} times in the header')
    positions = {name: names[name][0] for name in needed if name in names}
    data = {name: np.empty(len(rows)) for name in positions}
    for row, (number, line) in enumerate(rows):
        cells = split(line)
        if len(cells) != len(header):
            raise ValueError(f'{path.name} line {number}: {len(cells)} fields, the header '
                             f'has {len(header)} (delimiter {delimiter or "white space"!r})')
        for name, position in positions.items():
            try:
                data[name][row] = _float(cells[position])
            except ValueError:
                raise ValueError(f'{path.name} line {number}: column {name!r}: '
                                 f'{cells[position].strip()!r} is not a number') from None
    for name in header:
        columns[name] = data.get(name)
    table = Table(path, columns, text=True, lines=np.array([n for n, _ in rows], dtype=int),
                  fmt='csv', delimiter=delimiter)
    return table


def read_table(path, delimiter=None, needed=None):
    """
    Read an input file (CSV/TSV, NPZ or MAT) by its suffix.

    Parameters
    ----------
    path : str or Path
        Input file.
    delimiter : str, optional
        Delimiter of a text table.
    needed : iterable of str, optional
        Columns that will be used (text tables parse only these).

    Returns
    -------
    Table

    Raises
    ------
    ValueError
        If the file is missing, of an unknown type or unreadable.

    """
    path = Path(path)
    if not path.is_file():
        raise ValueError(f'input file not found: {path}')
    suffix = path.suffix.lower()
    if suffix in TEXT_SUFFIXES:
        return read_text_table(path, delimiter, needed)
    if delimiter is not None:
        raise ValueError('--delimiter applies to text tables only')
    if suffix == '.npz':
        try:
            with np.load(path, allow_pickle=False) as archive:
                columns = {name: archive[name] for name in archive.files}
        except Exception as error:      # zipfile, format and pickle errors
            raise ValueError(f'cannot read {path} as NPZ: {type(error).__name__}: '
                             f'{error}') from None
        return Table(path, columns, text=False, fmt='npz')
    if suffix == '.mat':
        from scipy.io import loadmat
        try:
            document = loadmat(path)
        except Exception as error:      # v7.3 (HDF5) and corrupt files
            raise ValueError(f'cannot read {path} as a MATLAB v5/v7 file (save v7.3 files '
                             f'with -v7): {type(error).__name__}: {error}') from None
        columns = {name: np.asarray(value) for name, value in document.items()
                   if not name.startswith('__')}
        return Table(path, columns, text=False, fmt='mat')
    raise ValueError(f'{path.name}: unknown input type {suffix!r}; expected one of '
                     f'{" ".join(TABLE_SUFFIXES)}')


def first_bad(table, mask, message):
    """Raise ValueError naming the first row where ``mask`` holds, in ``message(row)``."""
    bad = np.flatnonzero(mask)
    if bad.size:
        more = f' ({bad.size} rows in all)' if bad.size > 1 else ''
        raise ValueError(f'{table.where(bad[0])}: {message(bad[0])}{more}')


def load_columns(path, time, columns, delimiter=None):
    """
    Read and check the time and the variables of an input file.

    Parameters
    ----------
    path : str or Path
        Input file.
    time : str
        Time column [s].
    columns : sequence of str
        ``VAR=COL[:UNIT]`` options.
    delimiter : str, optional
        Delimiter of a text table.

    Returns
    -------
    stamps_ns : ndarray of int64, shape (N,)
        Strictly increasing stamps [ns].
    values : dict of str to ndarray
        SI values by variable.
    specs : list of ColumnSpec
    table : Table

    Raises
    ------
    ValueError
        For any bad input; the message names the line or row.

    """
    if not time:
        raise ValueError('no --time column given')
    specs = parse_columns(columns)
    needed = [time] + [s.column for s in specs]
    table = read_table(path, delimiter, needed)
    seconds = table.get(time, option='--time')
    if seconds.size < 2:
        raise ValueError(f'{Path(path).name}: {seconds.size} rows; need at least 2')
    raw = {s.variable: table.get(s.column, seconds.size, f'--column {s.text}') for s in specs}
    first_bad(table, ~np.isfinite(seconds),
              lambda i: f'time column {time!r} is missing or not finite ({float(seconds[i])})')
    for spec in specs:
        column = raw[spec.variable]
        first_bad(table, ~np.isfinite(column),
                  lambda i: f'column {spec.column!r} ({spec.variable}) is missing or not '
                            f'finite ({float(column[i])}); rows with missing values are not '
                            'accepted: remove or fill them')
    first_bad(table, (seconds < 0) | (seconds > _MAX_TIME_S),
              lambda i: f'time {float(seconds[i])!r} s is outside [0, {_MAX_TIME_S}] s')
    stamps = np.rint(seconds * NS).astype(np.int64)
    steps = np.concatenate(([1], np.diff(stamps)))
    first_bad(table, steps <= 0, lambda i: (
        f'duplicate time {float(seconds[i])!r} s (same as {table.where(i - 1)}); time must '
        'increase strictly' if steps[i] == 0 else
        f'time {float(seconds[i])!r} s goes back (previous row, {table.where(i - 1)}, has '
        f'{float(seconds[i - 1])!r} s); time must increase strictly'))
    values = {spec.variable: raw[spec.variable] * spec.factor for spec in specs}
    if 'speed' in values:
        speed = values['speed']
        first_bad(table, speed < 0, lambda i: f'speed {float(speed[i])!r} m/s is negative')
    return stamps, values, specs, table


def is_table(path):
    """Return whether ``path`` names an input table (by its suffix) rather than a bag."""
    path = Path(path)
    return path.suffix.lower() in TABLE_SUFFIXES and not path.is_dir()
