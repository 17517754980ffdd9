# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
``convert``: turn a table of measured or simulated time series into a bag of our topics.

Usage::

    convert INPUT OUT_BAG --time COL --column VAR=COL[:UNIT] [--column ...]
        [--delimiter D] [--frame-id odom] [--overwrite]

(``ros2 run ship_dmd_forecast convert ...`` after ``colcon build``.) The input formats, the
``--time`` and ``--column`` options and the units are those of
:mod:`ship_dmd_forecast.bagio.tables`. The bag is a rosbag2 MCAP bag like those of
:mod:`ship_dmd_forecast.bagio.writer` (format version 9, CDR, zstd-compressed chunks,
values rounded to float32, JSON sidecar), so ``evaluate``, ``replay`` and the forecaster
read it like any other bag. ``evaluate`` also takes the table itself, with the same
options (:func:`temporary_bag`).

Messages
--------
One message per row and kind, for the kinds of the given variables only (odometry for the
motions, rudder for ``rudder``, propeller for ``thrust``/``torque``), stamped (header stamp
and bag receive time) with the time column in nanoseconds. Fields not given are filled
with neutral values: position 0 m, angles 0 rad (the identity quaternion when no angle is
given), velocities 0 m/s, rates 0 rad/s, thrust 0 N, torque 0 N m, zero covariances,
wrench y and z components 0, no rudder velocity or effort. The odometry
``header.frame_id`` is ``--frame-id`` (default ``odom``), its ``child_frame_id``
``base_link``.

Variables that are not message fields are turned into fields: ``heave`` is ``z``;
``roll``, ``pitch``, ``yaw`` give the quaternion (:func:`euler_to_quaternion`);
``surge``, ``sway`` (with ``yaw``, else yaw 0) give ``x = surge cos(yaw) - sway sin(yaw)``,
``y = surge sin(yaw) + sway cos(yaw)``; ``speed`` (>= 0) and ``drift_angle`` give
``u = speed cos(drift_angle)``, ``v = speed sin(drift_angle)``. A missing partner (``sway``)
is 0.

Round trip
----------
Reading the bag (:func:`ship_dmd_forecast.bagio.reader.read_bag`) and extracting a variable
with the registry gives back exactly the input value (in SI) rounded to float32 for the
stored fields :data:`EXACT_VARIABLES`, and the others within :data:`TOLERANCES`, because
the quaternion (and x, y or u, v of a derived input) is rounded to float32, not the angle:
pitch within 2e-7 rad; roll and yaw within 2e-7 rad / cos(pitch) (modulo 2 pi for yaw,
returned in (-pi, pi]); surge and sway within 4e-7 hypot(surge, sway) / cos(pitch) m;
speed within 1.2e-7 speed; drift angle within 1.2e-7 rad (modulo 2 pi; undefined at
speed 0).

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
import json
import os
from pathlib import Path
import shutil
import sys
import tempfile

import numpy as np
from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer
from ship_dmd_forecast.bagio.metadata import CUSTOM_DATA_KEY, file_sha256, read_run_metadata
from ship_dmd_forecast.bagio.metadata import SIDECAR_NAME
from ship_dmd_forecast.bagio.tables import (ColumnSpec, DIMENSIONS, first_bad, is_table,
                                            load_columns, parse_columns, read_table,
                                            read_text_table, Table, TABLE_SUFFIXES,
                                            TEXT_SUFFIXES, UNITS)
from ship_dmd_forecast.bagio.writer import _odometry_messages, _propeller_messages
from ship_dmd_forecast.bagio.writer import _rudder_messages, _TYPESTORE, CHILD_FRAME_ID
from ship_dmd_forecast.executable import run_main
from ship_dmd_forecast.messages import euler_to_quaternion, FIELDS, NS, TOPICS
from ship_dmd_forecast.variables import FIELD_LIMITS, REGISTRY

#: The reading of tables lives in :mod:`ship_dmd_forecast.bagio.tables`; these names stay
#: importable from here, as before.
__all__ = ['available_variables', 'build_fields', 'check_variables', 'ColumnSpec',
           'convert', 'CONVERTED_FORMAT', 'DIMENSIONS', 'EXACT_VARIABLES', 'is_table',
           'load_columns', 'main', 'parse_columns', 'read_table', 'read_text_table', 'Table',
           'TABLE_SUFFIXES', 'TEXT_SUFFIXES', 'TOLERANCES', 'UNITS', 'add_table_options',
           'temporary_bag']

#: Identifier of the sidecar layout of a converted bag.
CONVERTED_FORMAT = 'ship_dmd_forecast.converted/1'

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
_DEFAULT_FRAME_ID = 'odom'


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
            first_bad(table, np.abs(column) > limit,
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
