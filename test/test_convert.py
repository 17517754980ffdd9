# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
``convert``: tables of the user's own series into bags, and ``evaluate`` on such tables.

Round trip: every variable stored as a message field comes back from ``read_bag`` and the
registry as exactly the input rounded to float32; the angles (through the float32
quaternion) and the variables derived from them come back within the documented bounds.
"""
import json
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.io import savemat

from ship_dmd_forecast.bagio import convert
from ship_dmd_forecast.bagio.reader import read_bag, read_bag_mcap
from ship_dmd_forecast.evaluation import cli
from ship_dmd_forecast.messages import FIELDS
from ship_dmd_forecast.variables import extract, REGISTRY

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / 'examples' / 'own_series.csv'
EXAMPLE_CONFIG = ROOT / 'examples' / 'own_series.yaml'
EXAMPLE_COLUMNS = ['--time', 'time_s', '--column', 'heave=heave_mm:mm',
                   '--column', 'roll=roll_deg:deg', '--column', 'pitch=pitch_deg:deg',
                   '--column', 'yaw=yaw_deg:deg', '--column', 'rudder=rudder_deg:deg',
                   '--column', 'speed=speed_kn:kn']


def write_csv(path, columns, delimiter=','):
    """Write ``{name: values}`` with exact (repr) floats; return the path."""
    names = list(columns)
    lines = [delimiter.join(names)]
    for row in zip(*(columns[n] for n in names)):
        lines.append(delimiter.join(repr(float(v)) if not isinstance(v, str) else v
                                    for v in row))
    path.write_text('\n'.join(lines) + '\n', encoding='utf-8')
    return path


def run_convert(args):
    return convert.main(['convert'] + [str(a) for a in args])


def registry_values(bag, name):
    """Return variable ``name`` of every message of its kind in ``bag``."""
    kind = REGISTRY[name].kind
    data = read_bag(bag, required=(kind,))
    return extract([name], kind, data[kind].values)[:, 0]


def f32(values):
    return np.asarray(values, dtype=float).astype(np.float32).astype(float)


def wrapped(a, b):
    return np.abs(np.angle(np.exp(1j * (np.asarray(a) - np.asarray(b)))))


@pytest.fixture
def rng():
    return np.random.default_rng(2026)


DIRECT = {'x': 2e3, 'y': 2e3, 'z': 5.0, 'u': 12.0, 'v': 2.0, 'w': 1.5, 'p': 0.5, 'q': 0.3,
          'r': 0.2, 'rudder': 0.6, 'thrust': 2e6, 'torque': 3e6}


def test_direct_fields_round_trip_exactly(tmp_path, rng):
    n = 200
    time = np.cumsum(rng.uniform(0.01, 0.2, n))
    data = {'t': time}
    data.update({name: rng.uniform(-scale, scale, n) for name, scale in DIRECT.items()})
    data['x'][:3] = (1.0e-30, 123456.789012345, -9.999999e6)     # tiny and large values
    csv = write_csv(tmp_path / 'direct.csv', data)
    bag = tmp_path / 'direct'
    args = [csv, bag, '--time', 't'] + sum((['--column', f'{k}={k}'] for k in DIRECT), [])
    assert run_convert(args) == 0
    stamps = read_bag(bag, required=('odometry',))['odometry'].stamps_ns
    assert np.array_equal(stamps, np.rint(time * 1e9).astype(np.int64))
    assert set(convert.EXACT_VARIABLES) == set(DIRECT) | {'heave'}
    for name in DIRECT:
        got = registry_values(bag, name)
        assert np.array_equal(got, f32(data[name])), name
        assert not np.array_equal(got, data[name]), name      # float32, not float64
    # the independent mcap reader agrees
    mcap = read_bag_mcap(bag, required=('odometry', 'rudder', 'propeller'))
    plain = read_bag(bag, required=('odometry', 'rudder', 'propeller'))
    for kind in FIELDS:
        assert np.array_equal(mcap[kind].values, plain[kind].values)
    # heave is z
    write_csv(tmp_path / 'heave.csv', {'t': time, 'h': data['z']})
    assert run_convert([tmp_path / 'heave.csv', tmp_path / 'heave', '--time', 't',
                        '--column', 'heave=h']) == 0
    for name in ('heave', 'z'):
        assert np.array_equal(registry_values(tmp_path / 'heave', name), f32(data['z']))


def test_angles_and_derived_variables_within_tolerance(tmp_path, rng):
    n = 400
    pitch = np.concatenate((rng.uniform(-0.4, 0.4, n - 6),
                            [1.4, -1.4, 1.5, -1.5, 0.0, 1.55]))
    data = {'t': np.arange(n) * 0.05, 'roll': rng.uniform(-3.1, 3.1, n), 'pitch': pitch,
            'yaw': np.cumsum(rng.uniform(-0.2, 0.4, n)) - 3.0,    # several turns, unwrapped
            'surge': rng.uniform(-1.5e3, 1.5e3, n), 'sway': rng.uniform(-500, 500, n),
            'speed': rng.uniform(0.1, 15.0, n), 'drift_angle': rng.uniform(-3.1, 3.1, n)}
    assert data['yaw'].max() - data['yaw'].min() > 4 * math.pi
    csv = write_csv(tmp_path / 'angles.csv', data)
    args = [csv, tmp_path / 'angles', '--time', 't'] + sum(
        (['--column', f'{k}={k}'] for k in data if k != 't'), [])
    assert run_convert(args) == 0
    got = {name: registry_values(tmp_path / 'angles', name) for name in data if name != 't'}
    cos = np.cos(pitch)
    assert np.all(np.abs(got['pitch'] - pitch) <= 2e-7)
    assert np.all(np.abs(got['roll'] - data['roll']) <= 2e-7 / cos)
    assert np.all(wrapped(got['yaw'], data['yaw']) <= 2e-7 / cos)
    assert np.all(np.abs(got['yaw']) <= math.pi)
    radius = np.hypot(data['surge'], data['sway'])
    for name in ('surge', 'sway'):
        assert np.all(np.abs(got[name] - data[name]) <= 4e-7 * radius / cos), name
    assert np.all(np.abs(got['speed'] - data['speed']) <= 1.2e-7 * data['speed'])
    assert np.all(wrapped(got['drift_angle'], data['drift_angle']) <= 1.2e-7)
    # not exact: the quaternion, not the angle, is what is rounded to float32
    assert not np.array_equal(got['roll'], f32(data['roll']))
    metadata = json.loads((tmp_path / 'angles' / 'ship_dmd_forecast.json').read_text())
    assert set(metadata['variables_available']) >= {'x', 'y', 'u', 'v', 'roll', 'surge'}


def test_neutral_fill_values(tmp_path):
    write_csv(tmp_path / 'pitch.csv', {'t': [0.0, 0.1, 0.2], 'th': [0.01, -0.02, 0.03],
                                       'f': [1.0e5, 1.1e5, 1.2e5]})
    assert run_convert([tmp_path / 'pitch.csv', tmp_path / 'bag', '--time', 't',
                        '--column', 'pitch=th', '--column', 'thrust=f']) == 0
    data = read_bag(tmp_path / 'bag', required=('odometry', 'propeller'))
    assert 'rudder' not in data            # only the kinds of the given variables
    odometry = data['odometry']
    for name in ('x', 'y', 'z', 'qx', 'qz', 'u', 'v', 'w', 'p', 'q', 'r'):
        assert np.all(odometry.column(name) == 0.0), name
    assert np.all(registry_values(tmp_path / 'bag', 'roll') == 0.0)
    assert np.all(registry_values(tmp_path / 'bag', 'yaw') == 0.0)
    assert np.all(data['propeller'].column('torque') == 0.0)
    assert odometry.frame_id == 'odom'
    metadata = json.loads((tmp_path / 'bag' / 'ship_dmd_forecast.json').read_text())
    assert metadata['variables_available'] == ['pitch', 'thrust']
    # identity quaternion when no angle is given
    write_csv(tmp_path / 'x.csv', {'t': [0.0, 1.0], 'x': [1.0, 2.0]})
    assert run_convert([tmp_path / 'x.csv', tmp_path / 'x', '--time', 't',
                        '--column', 'x=x']) == 0
    assert np.all(read_bag(tmp_path / 'x', required=('odometry',))['odometry'].column('qw')
                  == 1.0)


# value, unit, variable, SI value computed by hand
UNIT_CASES = [
    (10.0, 'deg', 'roll', 0.17453292519943295),           # 10 * pi / 180
    (-30.0, 'deg', 'rudder', -0.5235987755982988),        # -30 * pi / 180
    (0.25, 'rad', 'rudder', 0.25),
    (1500.0, 'mm', 'heave', 1.5),
    (12.5, 'm', 'x', 12.5),
    (2.0, 'kn', 'u', 1.0288888888888888),                 # 2 * 1852 / 3600
    (3.0, 'm/s', 'speed', 3.0),
    (3.0, 'rpm', 'r', 0.3141592653589793),                # 3 * 2 pi / 60
    (0.5, 'rps', 'p', 3.141592653589793),                 # 0.5 * 2 pi
    (90.0, 'deg/s', 'q', 1.5707963267948966),             # 90 * pi / 180
    (2.5, 'kN', 'thrust', 2500.0),
    (7.0, 'N', 'thrust', 7.0),
    (1.5, 'kN*m', 'torque', 1500.0),
    (42.0, 'N*m', 'torque', 42.0),
]


@pytest.mark.parametrize('value, unit, variable, expected', UNIT_CASES)
def test_unit_conversion_against_hand_computation(tmp_path, value, unit, variable, expected):
    write_csv(tmp_path / 'in.csv', {'t': [0.0, 0.5], 'c': [value, value]})
    assert run_convert([tmp_path / 'in.csv', tmp_path / 'bag', '--time', 't',
                        '--column', f'{variable}=c:{unit}']) == 0
    got = registry_values(tmp_path / 'bag', variable)
    if variable in convert.EXACT_VARIABLES:
        assert np.all(got == np.float32(expected))
    else:
        assert np.allclose(got, expected, rtol=2e-7, atol=0)


def test_default_unit_is_si_and_columns_parse():
    spec = convert.ColumnSpec('torque=Q')
    assert (spec.variable, spec.column, spec.unit, spec.factor) == ('torque', 'Q', 'N*m', 1.0)
    spec = convert.ColumnSpec('roll=data:3')            # a matrix index, not a unit
    assert (spec.column, spec.unit) == ('data:3', 'rad')
    spec = convert.ColumnSpec('roll=data:3:deg')
    assert (spec.column, spec.unit) == ('data:3', 'deg')


def test_npz_and_mat_inputs(tmp_path, rng):
    n = 50
    time = np.arange(n) * 0.1
    motions = rng.uniform(-1, 1, (n, 3))
    rudder = rng.uniform(-0.3, 0.3, n)
    np.savez(tmp_path / 'run.npz', time=time, motions=motions, rudder=rudder)
    args = ['--time', 'time', '--column', 'x=motions:0', '--column', 'y=motions:2:mm',
            '--column', 'rudder=rudder:rad']
    assert run_convert([tmp_path / 'run.npz', tmp_path / 'npz'] + args) == 0
    assert np.array_equal(registry_values(tmp_path / 'npz', 'x'), f32(motions[:, 0]))
    assert np.array_equal(registry_values(tmp_path / 'npz', 'y'), f32(motions[:, 2] * 1e-3))
    # MATLAB: row vectors and a 3 x N matrix (transposed to N x 3)
    savemat(tmp_path / 'run.mat', {'time': time[None, :], 'motions': motions.T,
                                   'rudder': rudder[:, None]})
    assert run_convert([tmp_path / 'run.mat', tmp_path / 'mat'] + args) == 0
    for name in ('x', 'y', 'rudder'):
        assert np.array_equal(registry_values(tmp_path / 'mat', name),
                              registry_values(tmp_path / 'npz', name))


def test_tsv_comments_and_delimiter(tmp_path):
    text = '# logger export\n\ntime\theave\n0.0\t0.5\n# a comment\n0.1\t0.25\n'
    (tmp_path / 'a.tsv').write_text(text)
    assert run_convert([tmp_path / 'a.tsv', tmp_path / 'a', '--time', 'time',
                        '--column', 'heave=heave']) == 0
    assert np.array_equal(registry_values(tmp_path / 'a', 'heave'), [0.5, 0.25])
    (tmp_path / 'c.txt').write_text('time heave\n0.0  1.0\n0.2 2.0\n')
    assert run_convert([tmp_path / 'c.txt', tmp_path / 'c', '--time', 'time',
                        '--column', 'heave=heave', '--delimiter', 'space']) == 0
    assert np.array_equal(registry_values(tmp_path / 'c', 'heave'), [1.0, 2.0])


GOOD = 't,roll,x\n0.0,1.0,5.0\n0.1,2.0,5.0\n0.2,3.0,5.0\n0.3,4.0,5.0\n0.4,5.0,5.0\n'

# (file text, extra options, expected message part)
BAD_INPUTS = {
    'missing column': (GOOD, ['--column', 'roll=rol:deg'], "no column 'rol'"),
    'missing time column': (GOOD, ['--time', 'time', '--column', 'roll=roll:deg'],
                            "no column 'time' (--time)"),
    'non-monotonic time': ('t,roll\n0.0,1\n0.1,2\n0.3,3\n0.2,4\n', ['--column', 'roll=roll'],
                           'in.csv line 5: time 0.2 s goes back'),
    'duplicate time': ('t,roll\n0.0,1\n0.1,2\n0.1,3\n0.2,4\n', ['--column', 'roll=roll'],
                       'in.csv line 4: duplicate time 0.1 s (same as in.csv line 3)'),
    'NaN row': ('t,roll,x\n0.0,1,2\n0.1,,3\n0.2,nan,4\n', ['--column', 'roll=roll'],
                "in.csv line 3: column 'roll' (roll) is missing or not finite (nan)"),
    'NaN time': ('t,roll\n0.0,1\nnan,2\n', ['--column', 'roll=roll'],
                 "in.csv line 3: time column 't' is missing or not finite"),
    'not a number': ('t,roll\n0.0,1\n0.1,one\n', ['--column', 'roll=roll'],
                     "in.csv line 3: column 'roll': 'one' is not a number"),
    'ragged row': ('t,roll\n0.0,1\n0.1\n', ['--column', 'roll=roll'],
                   'in.csv line 3: 1 fields, the header has 2'),
    'unknown unit': (GOOD, ['--column', 'roll=roll:degrees'], "unknown unit 'degrees'"),
    'unit of wrong dimension': (GOOD, ['--column', 'roll=roll:m'],
                                "unit 'm' measures length, but roll is measured in rad"),
    'unknown variable': (GOOD, ['--column', 'rol=roll'], "unknown variable 'rol'"),
    'variable twice': (GOOD, ['--column', 'roll=roll', '--column', 'roll=x'],
                       'roll given by several --column options'),
    'conflicting sources': (GOOD, ['--column', 'x=x', '--column', 'surge=roll'],
                            'x and surge set the same message fields'),
    'drift without speed': (GOOD, ['--column', 'drift_angle=roll'],
                            'drift_angle needs speed'),
    'beyond the limits': (GOOD, ['--column', 'rudder=roll'],
                          'in.csv line 3: rudder field rudder = 2 is beyond the plausibility'),
    'negative time': ('t,roll\n-0.1,1\n0.0,2\n', ['--column', 'roll=roll'],
                      'in.csv line 2: time -0.1 s is outside'),
    'one row': ('t,roll\n0.0,1\n', ['--column', 'roll=roll'], '1 rows; need at least 2'),
    'bad column option': (GOOD, ['--column', 'roll'], "--column 'roll': expected VAR=COL"),
}


@pytest.mark.parametrize('case', sorted(BAD_INPUTS))
def test_bad_input_exits_2_and_writes_nothing(tmp_path, capsys, case):
    text, options, message = BAD_INPUTS[case]
    (tmp_path / 'in.csv').write_text(text)
    if '--time' not in options:
        options = ['--time', 't'] + options
    out = tmp_path / 'new' / 'bag'
    assert run_convert([tmp_path / 'in.csv', out] + options) == 2
    err = capsys.readouterr().err
    assert err.startswith('convert: ') and message in err, err
    assert len(err.strip().splitlines()) == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ['in.csv']


def test_bad_array_inputs_name_the_row_index(tmp_path, capsys):
    time = np.array([0.0, 0.1, 0.2, 0.3])
    np.savez(tmp_path / 'a.npz', time=time, roll=np.array([0.0, 0.1, np.nan, 0.2]),
             m=np.zeros((4, 2)))
    base = [tmp_path / 'a.npz', tmp_path / 'bag', '--time', 'time']
    cases = [(['--column', 'roll=roll'],
              "a.npz row index 2: column 'roll' (roll) is missing or not finite"),
             (['--column', 'roll=m'], 'is a 4 x 2 matrix; name one column as m:INDEX'),
             (['--column', 'roll=m:5'], 'index 5 is out of range (0 to 1)'),
             (['--column', 'roll=nope'], "no column 'nope'")]
    for options, message in cases:
        assert run_convert(base + options) == 2
        assert message in capsys.readouterr().err
    savemat(tmp_path / 'b.mat', {'time': np.array([0.0, 0.2, 0.1])})
    assert run_convert([tmp_path / 'b.mat', tmp_path / 'bag', '--time', 'time',
                        '--column', 'roll=time']) == 2
    assert 'b.mat row index 2: time 0.1 s goes back' in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ['a.npz', 'b.mat']


def test_failure_while_writing_leaves_nothing(tmp_path, monkeypatch):
    (tmp_path / 'in.csv').write_text(GOOD)
    real = convert._write

    def failing(path, *args):
        real(path, *args)
        assert (path / 'metadata.yaml').is_file()
        raise OSError('disk full')

    monkeypatch.setattr(convert, '_write', failing)
    with pytest.raises(OSError):
        convert.convert(tmp_path / 'in.csv', tmp_path / 'a' / 'b' / 'bag', 't', ['roll=roll'])
    assert sorted(p.name for p in tmp_path.iterdir()) == ['in.csv']


def test_existing_output_needs_overwrite(tmp_path, capsys):
    (tmp_path / 'in.csv').write_text(GOOD)
    args = [tmp_path / 'in.csv', tmp_path / 'bag', '--time', 't', '--column', 'roll=roll']
    assert run_convert(args) == 0
    before = (tmp_path / 'bag' / 'bag.mcap').read_bytes()
    assert run_convert(args) == 2
    assert 'exists; pass --overwrite' in capsys.readouterr().err
    (tmp_path / 'in.csv').write_text(GOOD.replace('5.0\n', '6.0\n'))
    assert run_convert(args + ['--column', 'x=x', '--overwrite']) == 0
    assert (tmp_path / 'bag' / 'bag.mcap').read_bytes() != before
    assert np.all(registry_values(tmp_path / 'bag', 'x') == 6.0)
    assert sorted(p.name for p in tmp_path.iterdir()) == ['bag', 'in.csv']
    (tmp_path / 'notabag').mkdir()
    (tmp_path / 'notabag' / 'keep.txt').write_text('x')
    assert run_convert([tmp_path / 'in.csv', tmp_path / 'notabag', '--time', 't',
                        '--column', 'roll=roll', '--overwrite']) == 2
    assert (tmp_path / 'notabag' / 'keep.txt').is_file()


def test_example_converts_with_the_documented_units(tmp_path):
    assert run_convert([EXAMPLE, tmp_path / 'own_series'] + EXAMPLE_COLUMNS) == 0
    heave = registry_values(tmp_path / 'own_series', 'heave')
    lines = [line.split(',') for line in EXAMPLE.read_text().splitlines()
             if not line.startswith('#')]
    table = {name: np.array([float(row[j]) for row in lines[1:]])
             for j, name in enumerate(lines[0])}
    assert np.array_equal(heave, f32(table['heave_mm'] * 1e-3))
    assert np.array_equal(registry_values(tmp_path / 'own_series', 'rudder'),
                          f32(table['rudder_deg'] * (math.pi / 180)))
    assert 60 <= table['time_s'][-1] - table['time_s'][0] <= 120


STUDY = ['--config', str(EXAMPLE_CONFIG), '--workers', '1', '--no-figures', '--no-modal',
         '--no-progress', '--samples', '15', '--niw', '1', '2', '--now', '1', '--nde', '0',
         '1', '--nts', '0', '2', '--methods', 'admd', 'persistence', 'hankel']


def _comparable(value):
    """Drop what depends on the run (timings) and on the input's path."""
    if isinstance(value, dict):
        return {k: _comparable(v) for k, v in value.items()
                if k not in ('runtime_s', 'source', 'bag', 'converted')}
    if isinstance(value, list):
        return [_comparable(v) for v in value]
    return value


def test_evaluate_on_a_table_equals_convert_then_evaluate(tmp_path, capsys):
    bag = tmp_path / 'own_series'
    assert run_convert([EXAMPLE, bag] + EXAMPLE_COLUMNS) == 0
    assert cli.main([str(bag), '--out', str(tmp_path / 'bag_study')] + STUDY) == 0
    assert cli.main([str(EXAMPLE)] + EXAMPLE_COLUMNS
                    + ['--out', str(tmp_path / 'table_study')] + STUDY) == 0
    first, second = tmp_path / 'bag_study', tmp_path / 'table_study'
    assert (first / 'study.csv').read_bytes() == (second / 'study.csv').read_bytes()
    summaries = [json.loads((d / 'summary.json').read_text()) for d in (first, second)]
    assert _comparable(summaries[0]) == _comparable(summaries[1])
    provenance = [json.loads((d / 'provenance.json').read_text()) for d in (first, second)]
    assert provenance[0]['bags'][0]['storage'] == provenance[1]['bags'][0]['storage']
    assert provenance[1]['bags'][0]['bag'] == str(EXAMPLE)
    assert provenance[1]['bags'][0]['converted']['source']['file'] == EXAMPLE.name
    assert provenance[1]['bags'][0]['label'] == 'own_series'


def test_evaluate_table_errors(tmp_path, capsys):
    out = ['--out', str(tmp_path / 'out')]
    assert cli.main([str(EXAMPLE)] + out + STUDY) == 2
    assert 'is a table: give --time COL and --column' in capsys.readouterr().err
    assert cli.main([str(EXAMPLE), '--time', 'time_s', '--column', 'roll=nope:deg']
                    + out + STUDY) == 2
    assert "no column 'nope'" in capsys.readouterr().err
    # the configured variables must come from the data, not from neutral fill values
    index = EXAMPLE_COLUMNS.index('roll=roll_deg:deg')
    columns = EXAMPLE_COLUMNS[:index - 1] + EXAMPLE_COLUMNS[index + 1:]
    assert cli.main([str(EXAMPLE)] + columns + out + STUDY) == 2
    assert 'converted without roll' in capsys.readouterr().err
    bag = tmp_path / 'own_series'
    assert run_convert([EXAMPLE, bag] + columns) == 0
    assert cli.main([str(bag)] + out + STUDY) == 2
    assert 'converted without roll' in capsys.readouterr().err
    assert not (tmp_path / 'out').exists()
