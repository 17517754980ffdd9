# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
``convert``: turn a table of measured or simulated time series into a bag of our topics.

Usage::

    convert INPUT OUT_BAG --time COL --column VAR=COL[:UNIT] [--column ...]
        [--delimiter D] [--frame-id odom] [--overwrite]

(``ros2 run ship_dmd_forecast convert ...`` after ``colcon build``.) The bag is a rosbag2
MCAP bag like those of :mod:`ship_dmd_forecast.bagio.writer` (format version 9, CDR,
zstd-compressed chunks, values rounded to float32, JSON sidecar), so ``evaluate``, ``replay``
and the forecaster read it like any other bag. ``evaluate`` also takes the table itself, with
the same ``--time``, ``--column`` and ``--delimiter`` options (:func:`temporary_bag`).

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
must increase strictly (after rounding to whole nanoseconds). The stamps of every message
(header stamp and bag receive time) are this time in nanoseconds.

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

Messages
--------
One message per row and kind, for the kinds of the given variables only (odometry for the
motions, rudder for ``rudder``, propeller for ``thrust``/``torque``). Fields not given are
filled with neutral values: position 0 m, angles 0 rad (the identity quaternion when no
angle is given), velocities 0 m/s, rates 0 rad/s, thrust 0 N, torque 0 N m, zero
covariances, wrench y and z components 0, no rudder velocity or effort. The odometry
``header.frame_id`` is ``--frame-id`` (default ``odom``), its ``child_frame_id``
``base_link``.

Variables that are not message fields are turned into fields: ``heave`` is ``z``;
``roll``, ``pitch``, ``yaw`` give the quaternion (:func:`euler_to_quaternion`);
``surge``, ``sway`` (with ``yaw``, else yaw 0) give ``x = surge cos(yaw) - sway sin(yaw)``,
``y = surge sin(yaw) + sway cos(yaw)``; ``speed`` (>= 0) and ``drift_angle`` give
``u = speed cos(drift_angle)``, ``v = speed sin(drift_angle)``. A missing partner is 0
(``sway``), but ``drift_angle`` needs ``speed``. A field may come from one source only: x/y
or surge/sway, z or heave, u/v or speed/drift_angle.

Round trip
----------
Reading the bag (:func:`ship_dmd_forecast.bagio.reader.read_bag`) and extracting a variable
with the registry gives back:

- exactly the input value (in SI) rounded to float32 for the stored fields
  :data:`EXACT_VARIABLES`: x, y, z, heave, u, v, w, p, q, r, rudder, thrust, torque;
- within :data:`TOLERANCES` for the others, because the quaternion (and x, y or u, v of
  a derived input) is rounded to float32, not the angle: pitch within 2e-7 rad; roll and
  yaw within 2e-7 rad / cos(pitch) (modulo 2 pi for yaw, returned in (-pi, pi]); surge and
  sway within 4e-7 hypot(surge, sway) / cos(pitch) m; speed within 1.2e-7 speed; drift
  angle within 1.2e-7 rad (modulo 2 pi; undefined at speed 0).

Bad input
---------
Unknown variables or units, a unit of the wrong dimension, conflicting sources, missing
columns, missing (NaN) or non-numeric values, a time that repeats or goes back, and values
beyond the plausibility limits of :data:`ship_dmd_forecast.variables.FIELD_LIMITS` (often a
wrong unit) end the command with a one-line message naming the line or row, and exit code 2.
The bag is written into a temporary directory beside ``OUT_BAG`` and moved into place only
when complete, so a failed conversion leaves nothing behind.
"""
import argparse
import contextlib
import csv
import json
import math
import os
from pathlib import Path
import re
import shutil
import sys
import tempfile

import numpy as np
from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer
from ship_dmd_forecast.bagio.metadata import CUSTOM_DATA_KEY, file_sha256, read_run_metadata
from ship_dmd_forecast.bagio.metadata import SIDECAR_NAME
from ship_dmd_forecast.bagio.writer import _odometry_messages, _propeller_messages
from ship_dmd_forecast.bagio.writer import _rudder_messages, _TYPESTORE, CHILD_FRAME_ID
from ship_dmd_forecast.executable import run_main
from ship_dmd_forecast.messages import euler_to_quaternion, FIELDS, NS, TOPICS
from ship_dmd_forecast.variables import FIELD_LIMITS, REGISTRY

#: Identifier of the sidecar layout of a converted bag.
CONVERTED_FORMAT = 'ship_dmd_forecast.converted/1'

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

#: Variables stored as message fields: they round-trip exactly as float32.
EXACT_VARIABLES = ('x', 'y', 'z', 'heave', 'u', 'v', 'w', 'p', 'q', 'r', 'rudder', 'thrust',
                   'torque')

#: Round-trip error bounds of the other variables (see the module documentation).
TOLERANCES = {
    'pitch': '2e-7 rad',
    'roll': '2e-7 rad / cos(pitch)',
    'yaw': '2e-7 rad / cos(pitch), modulo 2 pi',
    'surge': '4e-7 hypot(surge, sway) / cos(pitch) m',
    'sway': '4e-7 hypot(surge, sway) / cos(pitch) m',
    'speed': '1.2e-7 speed',
    'drift_angle': '1.2e-7 rad, modulo 2 pi, speed > 0',
}

#: Groups of variables that set the same fields; one group may be used at a time.
_SOURCES = (
    (('x', 'y'), ('surge', 'sway')),
    (('z',), ('heave',)),
    (('u', 'v'), ('speed', 'drift_angle')),
)

_DEFAULT_FRAME_ID = 'odom'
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


def available_variables(given):
    """
    Return the registry variables a converted bag carries, from the given ones.

    Parameters
    ----------
    given : iterable of str
        Variables of the ``--column`` options.

    Returns
    -------
    list of str
        ``given`` plus the variables computed only from given inputs (``heave`` from
        ``z``, ``surge`` and ``sway`` from ``x``, ``y``, ``yaw``, ...), in registry order.
        The others read neutral fill values.

    """
    have = set(given)
    changed = True
    rules = (({'z'}, {'heave'}), ({'heave'}, {'z'}),
             ({'x', 'y', 'yaw'}, {'surge', 'sway'}), ({'surge', 'sway', 'yaw'}, {'x', 'y'}),
             ({'u', 'v'}, {'speed', 'drift_angle'}), ({'speed', 'drift_angle'}, {'u', 'v'}))
    while changed:
        changed = False
        for need, gives in rules:
            if need <= have and not gives <= have:
                have |= gives
                changed = True
    return [name for name in REGISTRY if name in have]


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


def _first_bad(table, mask, message):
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
    _first_bad(table, ~np.isfinite(seconds),
               lambda i: f'time column {time!r} is missing or not finite ({float(seconds[i])})')
    for spec in specs:
        column = raw[spec.variable]
        _first_bad(table, ~np.isfinite(column),
                   lambda i: f'column {spec.column!r} ({spec.variable}) is missing or not '
                             f'finite ({float(column[i])}); rows with missing values are not '
                             'accepted: remove or fill them')
    _first_bad(table, (seconds < 0) | (seconds > _MAX_TIME_S),
               lambda i: f'time {float(seconds[i])!r} s is outside [0, {_MAX_TIME_S}] s')
    stamps = np.rint(seconds * NS).astype(np.int64)
    steps = np.concatenate(([1], np.diff(stamps)))
    _first_bad(table, steps <= 0, lambda i: (
        f'duplicate time {float(seconds[i])!r} s (same as {table.where(i - 1)}); time must '
        'increase strictly' if steps[i] == 0 else
        f'time {float(seconds[i])!r} s goes back (previous row, {table.where(i - 1)}, has '
        f'{float(seconds[i - 1])!r} s); time must increase strictly'))
    values = {spec.variable: raw[spec.variable] * spec.factor for spec in specs}
    if 'speed' in values:
        speed = values['speed']
        _first_bad(table, speed < 0, lambda i: f'speed {float(speed[i])!r} m/s is negative')
    return stamps, values, specs, table


def build_fields(values, count):
    """
    Return the field arrays of every kind the given variables need (float64, unrounded).

    Parameters
    ----------
    values : dict of str to ndarray
        SI values by variable, each of length ``count``.
    count : int
        Number of rows.

    Returns
    -------
    dict of str to ndarray
        ``kind -> (count, len(FIELDS[kind]))`` in :data:`FIELDS` order, missing fields set
        to their neutral values.

    """
    zero = np.zeros(count)

    def value(name):
        return values.get(name, zero)

    kinds = {REGISTRY[name].kind for name in values}
    fields = {}
    if 'odometry' in kinds:
        yaw = value('yaw')
        if 'surge' in values or 'sway' in values:
            surge, sway = value('surge'), value('sway')
            x = surge * np.cos(yaw) - sway * np.sin(yaw)
            y = surge * np.sin(yaw) + sway * np.cos(yaw)
        else:
            x, y = value('x'), value('y')
        z = values['heave'] if 'heave' in values else value('z')
        quaternion = euler_to_quaternion(value('roll'), value('pitch'), yaw)
        if 'speed' in values:
            speed, drift = values['speed'], value('drift_angle')
            u, v = speed * np.cos(drift), speed * np.sin(drift)
        else:
            u, v = value('u'), value('v')
        fields['odometry'] = np.column_stack((x, y, z, quaternion, u, v, value('w'),
                                              value('p'), value('q'), value('r')))
    if 'rudder' in kinds:
        fields['rudder'] = value('rudder')[:, None].copy()
    if 'propeller' in kinds:
        fields['propeller'] = np.column_stack((value('thrust'), value('torque')))
    return fields


def _check_limits(fields, table):
    for kind, array in fields.items():
        for j, name in enumerate(FIELDS[kind]):
            limit = FIELD_LIMITS[kind][name]
            column = array[:, j]
            _first_bad(table, np.abs(column) > limit,
                       lambda i: f'{kind} field {name} = {column[i]:.6g} is beyond the '
                                 f'plausibility limit {limit:g} (SI units; wrong unit?)')


def _write(path, stamps, fields, metadata, frame_id):
    """Write the bag directory ``path`` (which must not exist) and its sidecar."""
    streams = []
    covariance = (np.zeros(36), np.zeros(36))
    for kind in ('odometry', 'rudder', 'propeller'):
        if kind not in fields:
            continue
        values = fields[kind].astype(np.float32).astype(float)
        if kind == 'odometry':
            messages = _odometry_messages(stamps, values, frame_id, covariance)
        elif kind == 'rudder':
            messages = _rudder_messages(stamps, values)
        else:
            messages = _propeller_messages(stamps, values)
        streams.append((kind, messages))
    writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
    writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
    writer.set_custom_data(CUSTOM_DATA_KEY, json.dumps(metadata, sort_keys=True))
    with writer:
        connections = [writer.add_connection(TOPICS[kind][0], TOPICS[kind][1],
                                             typestore=_TYPESTORE) for kind, _ in streams]
        for stamp in stamps.tolist():
            for connection, (kind, messages) in zip(connections, streams):
                data = _TYPESTORE.serialize_cdr(next(messages), TOPICS[kind][1])
                writer.write(connection, stamp, data)
    storage = path / f'{path.name}.mcap'
    sidecar = dict(metadata, storage_file=storage.name, storage_sha256=file_sha256(storage))
    (path / SIDECAR_NAME).write_text(json.dumps(sidecar, indent=1, sort_keys=True) + '\n',
                                     encoding='utf-8')
    return sidecar


def _missing_parents(path):
    missing = []
    parent = path.parent
    while not parent.exists():
        missing.append(parent)
        parent = parent.parent
    return missing


def convert(input_path, out_bag, time, columns, delimiter=None, frame_id=_DEFAULT_FRAME_ID,
            overwrite=False):
    """
    Convert an input table into a rosbag2 MCAP bag of the package's topics.

    Parameters
    ----------
    input_path : str or Path
        CSV/TSV, NPZ or MAT file (see the module documentation).
    out_bag : str or Path
        Bag directory to create; its MCAP file is ``<out_bag>/<name>.mcap``.
    time : str
        Time column [s].
    columns : sequence of str
        ``VAR=COL[:UNIT]`` options.
    delimiter : str, optional
        Delimiter of a text table (sniffed when None).
    frame_id : str
        Odometry ``header.frame_id``.
    overwrite : bool
        Replace an existing bag directory at ``out_bag``.

    Returns
    -------
    dict
        The sidecar metadata written.

    Raises
    ------
    ValueError
        For bad input (nothing is written then).

    """
    input_path, out_bag = Path(input_path), Path(out_bag)
    if out_bag.exists():
        if not overwrite:
            raise ValueError(f'{out_bag} exists; pass --overwrite to replace it')
        if not out_bag.is_dir() or (not (out_bag / 'metadata.yaml').is_file()
                                    and any(out_bag.iterdir())):
            raise ValueError(f'{out_bag} exists and is not a bag directory; not replacing it')
    if not frame_id:
        raise ValueError('--frame-id must not be empty')
    stamps, values, specs, table = load_columns(input_path, time, columns, delimiter)
    fields = build_fields(values, stamps.size)
    _check_limits(fields, table)
    given = [s.variable for s in specs]
    metadata = {
        'format': CONVERTED_FORMAT,
        'bag': out_bag.name,
        'description': f'converted from {input_path.name}',
        'source': {'file': input_path.name, 'format': table.format,
                   'sha256': file_sha256(input_path), 'rows': int(stamps.size),
                   'delimiter': table.delimiter if table.text else None,
                   'time_column': time, 'columns': [s.as_dict() for s in specs]},
        'variables_given': given,
        'variables_available': available_variables(given),
        'neutral_fill': 'position 0 m, angles 0 rad, velocities 0 m/s, rates 0 rad/s, '
                        'thrust 0 N, torque 0 N m, covariances 0',
        'frame_id': frame_id,
        'child_frame_id': CHILD_FRAME_ID,
        'duration_s': float((stamps[-1] - stamps[0]) / NS),
        'stamps': 'header stamp = bag receive time = input time [ns]',
        'quaternion': 'REP 103 z-y-x Euler angles, yaw wrapped to (-pi, pi]',
        'precision': 'float32',
        'topics': {kind: {'topic': TOPICS[kind][0], 'type': TOPICS[kind][1],
                          'fields': list(FIELDS[kind]), 'message_count': int(stamps.size)}
                   for kind in fields},
    }
    created = _missing_parents(out_bag)
    out_bag.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f'.{out_bag.name}.', suffix='.partial',
                                    dir=out_bag.parent))
    try:
        sidecar = _write(staging / out_bag.name, stamps, fields, metadata, frame_id)
        if out_bag.exists():
            os.replace(out_bag, staging / 'previous')
        os.replace(staging / out_bag.name, out_bag)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        for parent in created:
            with contextlib.suppress(OSError):
                parent.rmdir()
        raise
    shutil.rmtree(staging, ignore_errors=True)
    return sidecar


@contextlib.contextmanager
def temporary_bag(input_path, time, columns, delimiter=None):
    """
    Convert an input table into a temporary bag for the duration of the block.

    Parameters
    ----------
    input_path : str or Path
        Input table.
    time : str
        Time column [s].
    columns : sequence of str
        ``VAR=COL[:UNIT]`` options.
    delimiter : str, optional
        Delimiter of a text table.

    Yields
    ------
    Path
        The bag directory, named after the input file's stem (so a study labels it as it
        would label a bag converted to ``<stem>``).

    """
    with tempfile.TemporaryDirectory(prefix='ship_dmd_forecast-convert-') as directory:
        bag = Path(directory) / Path(input_path).stem
        convert(input_path, bag, time, columns, delimiter)
        yield bag


def is_table(path):
    """Return whether ``path`` names an input table (by its suffix) rather than a bag."""
    path = Path(path)
    return path.suffix.lower() in TABLE_SUFFIXES and not path.is_dir()


def check_variables(bag, names):
    """
    Check that a converted bag carries ``names`` (not only their neutral fill values).

    Parameters
    ----------
    bag : str or Path
        Bag directory or its ``.mcap`` file; bags not written by :func:`convert` pass.
    names : sequence of str
        Variables a study or the forecaster will read.

    Raises
    ------
    ValueError
        If the bag was converted and lacks some of ``names``.

    """
    directory = Path(bag)
    if directory.is_file():
        directory = directory.parent
    metadata = read_run_metadata(directory)
    if metadata.get('format') != CONVERTED_FORMAT:
        return
    available = metadata.get('variables_available') or []
    missing = [name for name in names if name not in available]
    if missing:
        raise ValueError(f'{directory.name} was converted without {" ".join(missing)} '
                         f'(it carries {" ".join(available)}); its message fields hold '
                         'neutral fill values, not data')


def _parser():
    parser = argparse.ArgumentParser(
        prog='convert',
        description='Convert a CSV/TSV, NPZ or MATLAB .mat table of time series into a '
                    'rosbag2 MCAP bag of the ship_dmd_forecast topics.',
        epilog='Units: ' + ', '.join(f'{u} ({d})' for u, (d, _) in UNITS.items())
               + '. Variables: ' + ' '.join(REGISTRY) + '.')
    parser.add_argument('input', metavar='INPUT', help='.csv/.tsv/.txt/.dat, .npz or .mat')
    parser.add_argument('out_bag', metavar='OUT_BAG', help='bag directory to create')
    add_table_options(parser, required=True)
    parser.add_argument('--frame-id', default=_DEFAULT_FRAME_ID,
                        help='odometry header.frame_id (default odom)')
    parser.add_argument('--overwrite', action='store_true',
                        help='replace an existing bag directory OUT_BAG')
    return parser


def add_table_options(parser, required=False):
    """
    Add ``--time``, ``--column`` and ``--delimiter`` to an argument parser.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        Parser of ``convert`` or ``evaluate``.
    required : bool
        Whether ``--time`` and ``--column`` are required.

    """
    parser.add_argument('--time', required=required, metavar='COL',
                        help='time column [s], strictly increasing')
    parser.add_argument('--column', action='append', required=required,
                        metavar='VAR=COL[:UNIT]',
                        help='registry variable VAR is column COL (NAME:INDEX for a matrix '
                             'column of an NPZ/MAT file) in UNIT (default SI); repeat per '
                             'variable')
    parser.add_argument('--delimiter', default=None,
                        help='delimiter of a text table (default: sniffed; tab, space)')


def _run(argv):
    args = _parser().parse_args(argv[1:])
    metadata = convert(args.input, args.out_bag, args.time, args.column, args.delimiter,
                       args.frame_id, args.overwrite)
    topics = ', '.join(f'{t["topic"]} ({t["message_count"]})'
                       for t in metadata['topics'].values())
    print(f'convert: wrote {args.out_bag}: {topics}; variables '
          f'{" ".join(metadata["variables_available"])}', flush=True)
    return 0


def main(args=None):
    """Run the ``convert`` command; return the exit code."""
    argv = list(sys.argv if args is None else args)
    if '--ros-args' in argv:            # tolerate ``ros2 run`` remappings
        argv = argv[:argv.index('--ros-args')]
    return run_main('convert', _run, argv)


if __name__ == '__main__':
    sys.exit(main())
