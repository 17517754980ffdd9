# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
Write a :class:`~ship_dmd_forecast.simulation.record.ShipRecord` as a rosbag2 bag.

The bag is what Jazzy's ``ros2 bag record -s mcap`` writes: rosbag2 format version 9, storage
``mcap``, serialization ``cdr``, zstd-compressed MCAP chunks (rosbags'
``CompressionMode.STORAGE``; ``metadata.yaml`` then lists no file or message compression,
as rosbag2 does for the MCAP storage preset). Messages are serialized by rosbags, so the same
record, rates, noise and seed give a byte-identical bag.

Topics are sampled like sensors: each kind has its own rate and a small fixed stamp offset,
so no two topics share a stamp and a consumer has to resample (see :mod:`ship_dmd_forecast.grid`).
A topic sample at stamp ``t`` carries the simulated state at time ``t``: when ``t`` is not a
record sample the record is interpolated (cubic spline for the motions and propeller, linear
for the rate-limited rudder). Values are stored rounded to single precision by default (see
``precision`` of :func:`write_bag`).

Stamps
------
Header stamp = bag receive (log) time = simulated time [ns] + :data:`STAMP_EPOCH_NS`
(zero: the stamps are the simulated time itself).

Metadata
--------
A JSON sidecar :data:`SIDECAR_NAME` inside the bag directory holds the run's metadata: the
standard run description under ``'run'`` (:func:`run_summary`), the record's own metadata
under ``'simulation'``, topics, rates, offsets and the noise model. The same JSON (less the
sidecar-only ``storage_file`` and ``storage_sha256``, the SHA-256 of the MCAP file) is
stored in ``metadata.yaml`` ``custom_data`` under :data:`CUSTOM_DATA_KEY`, with a few flat
string entries for quick inspection.

"""
import json
import math
from pathlib import Path
import shutil

import numpy as np
from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer
from rosbags.typesys import get_typestore, Stores
from scipy.interpolate import CubicSpline
from ship_dmd_forecast.bagio.metadata import CUSTOM_DATA_KEY, file_sha256, SIDECAR_NAME
from ship_dmd_forecast.config import SAMPLES_PER_WAVE
from ship_dmd_forecast.messages import euler_to_quaternion, FIELDS, NS, RUDDER_JOINT, TOPICS

#: Header and receive stamps are simulated time plus this offset [ns].
STAMP_EPOCH_NS = 0

#: Identifier of the sidecar layout; bump when its keys change.
METADATA_FORMAT = 'ship_dmd_forecast.bag/1'

#: Frame of the twist (REP 105 body frame) and of the rudder and propeller messages.
CHILD_FRAME_ID = 'base_link'

#: Sensor-like topic rates [Hz] per case; all above the DMD grid of 32 samples per wave.
DEFAULT_RATES_HZ = {
    '5415m': {'odometry': 20.0, 'rudder': 10.0},
    'kcs': {'odometry': 100.0, 'rudder': 40.0, 'propeller': 50.0},
}

#: Fixed stamp offsets [s] of the first sample of each kind after simulated time 0.
DEFAULT_OFFSETS_S = {'odometry': 0.0, 'rudder': 0.013, 'propeller': 0.007}


def _deg(value):
    return math.radians(value)


#: Sensor noise model of the noisy bags: independent white Gaussian noise per channel and
#: sample, standard deviations in SI units and radians. The values are engineering judgement
#: for a full-scale ship with a marine motion reference unit / GNSS-aided INS and a rudder
#: angle transmitter, chosen inside the range that commercial data sheets quote: RTK GNSS
#: position 2 cm horizontal; heave 5 cm; roll and pitch 0.05 deg; heading 0.1 deg (dual-antenna
#: GNSS); GNSS/INS velocity 0.02 m/s; gyro rate white noise 0.02 deg/s at these rates; rudder
#: angle 0.1 deg. Attitude noise is added to roll, pitch and yaw before they are converted to the
#: quaternion. Channels not listed (thrust, torque) stay noise free.
MARINE_SENSOR_NOISE = {
    'model': 'white Gaussian, independent per channel and sample',
    'std': {
        'x': 0.02, 'y': 0.02, 'z': 0.05,
        'roll': _deg(0.05), 'pitch': _deg(0.05), 'yaw': _deg(0.1),
        'u': 0.02, 'v': 0.02, 'w': 0.02,
        'p': _deg(0.02), 'q': _deg(0.02), 'r': _deg(0.02),
        'rudder': _deg(0.1),
    },
    'units': 'm, rad, m/s, rad/s, rad; thrust N, torque N m',
}

#: Noise channels of each kind, in the order the random draws are taken.
NOISE_CHANNELS = {
    'odometry': ('x', 'y', 'z', 'roll', 'pitch', 'yaw', 'u', 'v', 'w', 'p', 'q', 'r'),
    'rudder': ('rudder',),
    'propeller': ('thrust', 'torque'),
}

#: Record metadata keys that describe the machine, not the run; left out of the bag so that
#: regenerated bags are byte-identical.
VOLATILE_METADATA_KEYS = ('wall_time_s',)

#: Keys of the record metadata every bag must carry (the ShipRecord metadata contract).
RUN_KEYS = ('seed', 'simulator_version', 'nominal_speed_m_s', 'mean_encounter_period_s')

#: Record metadata keys describing the waves, gathered into ``run['sea_state']``.
SEA_STATE_KEYS = ('sea_state', 'spectrum', 'hs_m', 'tp_s', 'gamma', 'heading_deg',
                  'wave_height_m', 'wave_length_m', 'wavelength_m', 'wave_amplitude_m',
                  'wave_frequency_rad_s', 'wave_omega_rad_s', 'wave_number_rad_m',
                  'wave_period_s', 'wave_heading_deg', 'wave_direction_deg', 'wave_phase_rad',
                  'n_wave_components', 'waves')

_TYPESTORE = get_typestore(Stores.ROS2_JAZZY)


def _jsonable(value):
    """Return ``value`` with numpy scalars/arrays and tuples turned into JSON types."""
    if isinstance(value, dict):
        return {str(key): _jsonable(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(item) for item in value]
    if isinstance(value, np.ndarray):
        return _jsonable(value.tolist())
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    if value is None or isinstance(value, (str, int, float, bool)):
        return value
    return str(value)


def run_summary(record):
    """
    Return the standard description of a run from ``record.metadata``.

    Parameters
    ----------
    record : ShipRecord
        The simulated run.

    Returns
    -------
    dict
        ``case``, ``seed``, ``simulator_version``, ``sea_state`` (dict), ``nominal_speed_m_s``
        [m/s], ``mean_encounter_period_s`` [s], ``samples_per_wave`` and ``dmd_step_s`` [s]
        (mean encounter period / samples per wave).

    Raises
    ------
    ValueError
        If the metadata lacks one of :data:`RUN_KEYS` or every sea-state key.

    """
    metadata = record.metadata
    missing = [key for key in RUN_KEYS if key not in metadata]
    sea_state = {key: metadata[key] for key in SEA_STATE_KEYS if key in metadata}
    if not sea_state:
        missing.append('a sea-state key (one of SEA_STATE_KEYS)')
    if missing:
        raise ValueError(f'record metadata lacks {missing}')
    period = float(metadata['mean_encounter_period_s'])
    if not period > 0:
        raise ValueError(f'mean encounter period must be positive, got {period} s')
    return _jsonable({
        'case': record.case, 'seed': metadata['seed'],
        'simulator_version': metadata['simulator_version'], 'sea_state': sea_state,
        'nominal_speed_m_s': metadata['nominal_speed_m_s'],
        'mean_encounter_period_s': period, 'samples_per_wave': SAMPLES_PER_WAVE,
        'dmd_step_s': period / SAMPLES_PER_WAVE})


def _check_record(record):
    """Validate the arrays of ``record`` and return its sample step [s]."""
    time = np.asarray(record.time, dtype=float)
    if time.ndim != 1 or time.size < 2:
        raise ValueError('record.time must be 1-D with at least two samples')
    steps = np.diff(time)
    step = float(steps.mean())
    if abs(time[0]) > 1e-9 or step <= 0 or np.max(np.abs(steps - step)) > 1e-6 * step:
        raise ValueError('record.time must start at 0 s and have a uniform positive step')
    shapes = {'position': (time.size, 3), 'euler': (time.size, 3),
              'body_velocity': (time.size, 6), 'rudder': (time.size,),
              'wave_elevation': (time.size,)}
    if record.thrust is not None or record.torque is not None:
        shapes.update(thrust=(time.size,), torque=(time.size,))
    for name, shape in shapes.items():
        array = getattr(record, name)
        if array is None or np.shape(array) != shape:
            raise ValueError(f'record.{name} must have shape {shape}, '
                             f'got {None if array is None else np.shape(array)}')
        if not np.all(np.isfinite(array)):
            raise ValueError(f'record.{name} contains non-finite values')
    if not isinstance(record.frame_id, str) or not record.frame_id:
        raise ValueError('record.frame_id must be a non-empty string')
    return step


def _stamps(duration_ns, rate_hz, offset_s):
    """Return the stamps [ns, from simulated time 0] of one topic."""
    if not rate_hz > 0:
        raise ValueError(f'rates must be positive, got {rate_hz!r} Hz')
    period_ns = NS / rate_hz
    if abs(period_ns - round(period_ns)) > 1e-6:
        raise ValueError(f'rate {rate_hz} Hz has no whole-nanosecond period')
    period_ns = int(round(period_ns))
    offset_ns = int(round(offset_s * NS))
    if not 0 <= offset_ns < period_ns:
        raise ValueError(f'offset {offset_s} s must lie in [0, 1/rate) = [0, {1 / rate_hz}) s')
    count = (duration_ns - offset_ns) // period_ns + 1
    return offset_ns + period_ns * np.arange(count, dtype=np.int64)


class _Sampler:
    """Values of a record at arbitrary simulated times (exact at record samples)."""

    def __init__(self, record, step):
        self.record = record
        self.step = step
        self.time = np.asarray(record.time, dtype=float)
        self._splines = {}

    def _channels(self, name):
        record = self.record
        if name == 'euler':
            euler = np.array(record.euler, dtype=float)
            euler[:, 2] = np.unwrap(euler[:, 2])
            return euler
        if name == 'propeller':
            return np.column_stack((record.thrust, record.torque)).astype(float)
        return np.asarray(getattr(record, name), dtype=float)

    def __call__(self, name, times_s):
        """Return channel group ``name`` at ``times_s`` [s]."""
        index = np.rint(times_s / self.step).astype(np.int64)
        on_grid = (np.all(np.abs(index * self.step - times_s) < 1e-9)
                   and index.max() < self.time.size)
        values = self._channels(name)
        if on_grid:
            return values[index]
        if name == 'rudder':
            return np.interp(times_s, self.time, values)
        if name not in self._splines:
            self._splines[name] = CubicSpline(self.time, values, axis=0)
        return self._splines[name](times_s)


def _sample_topics(record, step, rates_hz, offsets_s):
    """Sample every topic; return {kind: (stamps [ns from 0], values dict)}."""
    duration_ns = int(round(float(record.time[-1]) * NS))
    sampler = _Sampler(record, step)
    topics = {}
    for kind in ('odometry', 'rudder', 'propeller'):
        if kind not in rates_hz:
            continue
        stamps = _stamps(duration_ns, rates_hz[kind], offsets_s[kind])
        times = stamps * 1e-9
        if kind == 'odometry':
            position = sampler('position', times)
            euler = sampler('euler', times)
            velocity = sampler('body_velocity', times)
            values = np.column_stack((position, euler, velocity))
        elif kind == 'rudder':
            values = sampler('rudder', times)[:, None]
        else:
            values = sampler('propeller', times)
        topics[kind] = (stamps, values)
    return topics


def _add_noise(topics, noise, seed):
    """Add white Gaussian noise of ``noise['std']`` to the sampled channels (in place)."""
    std = noise.get('std', {})
    unknown = set(std) - {name for names in NOISE_CHANNELS.values() for name in names}
    if unknown:
        raise ValueError(f'unknown noise channels {sorted(unknown)}')
    rng = np.random.default_rng(seed)
    for kind in ('odometry', 'rudder', 'propeller'):
        if kind not in topics:
            continue
        stamps, values = topics[kind]
        sigma = np.array([float(std.get(name, 0.0)) for name in NOISE_CHANNELS[kind]])
        if np.any(sigma < 0) or not np.all(np.isfinite(sigma)):
            raise ValueError('noise standard deviations must be finite and >= 0')
        values += rng.standard_normal(values.shape) * sigma


def _header(stamp_ns, frame_id):
    types = _TYPESTORE.types
    return types['std_msgs/msg/Header'](
        stamp=types['builtin_interfaces/msg/Time'](sec=int(stamp_ns // NS),
                                                   nanosec=int(stamp_ns % NS)),
        frame_id=frame_id)


def _odometry_messages(stamps, values, frame_id, covariance):
    types = _TYPESTORE.types
    odometry = types['nav_msgs/msg/Odometry']
    pose_cov = types['geometry_msgs/msg/PoseWithCovariance']
    twist_cov = types['geometry_msgs/msg/TwistWithCovariance']
    pose_t, twist_t = types['geometry_msgs/msg/Pose'], types['geometry_msgs/msg/Twist']
    point, quaternion = types['geometry_msgs/msg/Point'], types['geometry_msgs/msg/Quaternion']
    vector = types['geometry_msgs/msg/Vector3']
    rows = values.tolist()
    pose_covariance, twist_covariance = covariance
    for stamp, row in zip(stamps.tolist(), rows):
        yield odometry(
            header=_header(stamp, frame_id),
            child_frame_id=CHILD_FRAME_ID,
            pose=pose_cov(pose=pose_t(position=point(x=row[0], y=row[1], z=row[2]),
                                      orientation=quaternion(x=row[3], y=row[4], z=row[5],
                                                             w=row[6])),
                          covariance=pose_covariance),
            twist=twist_cov(twist=twist_t(linear=vector(x=row[7], y=row[8], z=row[9]),
                                          angular=vector(x=row[10], y=row[11], z=row[12])),
                            covariance=twist_covariance))


def _rudder_messages(stamps, values):
    joint_state = _TYPESTORE.types['sensor_msgs/msg/JointState']
    empty = np.zeros(0)
    for stamp, angle in zip(stamps.tolist(), values[:, 0].tolist()):
        yield joint_state(header=_header(stamp, CHILD_FRAME_ID), name=[RUDDER_JOINT],
                          position=np.array((angle,)), velocity=empty, effort=empty)


def _propeller_messages(stamps, values):
    types = _TYPESTORE.types
    wrench_stamped = types['geometry_msgs/msg/WrenchStamped']
    wrench, vector = types['geometry_msgs/msg/Wrench'], types['geometry_msgs/msg/Vector3']
    for stamp, (thrust, torque) in zip(stamps.tolist(), values.tolist()):
        yield wrench_stamped(header=_header(stamp, CHILD_FRAME_ID),
                             wrench=wrench(force=vector(x=thrust, y=0.0, z=0.0),
                                           torque=vector(x=torque, y=0.0, z=0.0)))


def _covariances(noise):
    """Return the odometry pose and twist covariance matrices (row-major, 36 values each)."""
    pose = np.zeros(36)
    twist = np.zeros(36)
    if noise is not None:
        std = noise.get('std', {})
        for i, name in enumerate(('x', 'y', 'z', 'roll', 'pitch', 'yaw')):
            pose[7 * i] = float(std.get(name, 0.0)) ** 2
        for i, name in enumerate(('u', 'v', 'w', 'p', 'q', 'r')):
            twist[7 * i] = float(std.get(name, 0.0)) ** 2
    return pose, twist


def _round(values, precision):
    """Round ``values`` to the storage precision (float64 array either way)."""
    if precision == 'float64':
        return values
    return values.astype(np.float32).astype(float)


def _prepare_path(path, overwrite):
    path = Path(path)
    if path.exists():
        if not overwrite:
            raise ValueError(f'{path} exists; pass overwrite=True to replace it')
        if not path.is_dir() or not (path / 'metadata.yaml').exists() and any(path.iterdir()):
            raise ValueError(f'{path} exists and is not a bag directory; not replacing it')
        shutil.rmtree(path)
    return path


def write_bag(record, path, rates_hz=None, noise=None, seed=0, offsets_s=None, name=None,
              overwrite=False, precision='float32', description=''):
    """
    Write ``record`` as a rosbag2 (version 9, MCAP, CDR, zstd chunks) bag directory.

    Parameters
    ----------
    record : ShipRecord
        The simulated run (uniform time from 0 s, SI units, radians).
    path : str or Path
        Bag directory to create; its MCAP file is ``<path>/<path.name>.mcap``.
    rates_hz : dict, optional
        Topic rate [Hz] per kind (``'odometry'``, ``'rudder'``, ``'propeller'``); kinds left
        out are not written. Default :data:`DEFAULT_RATES_HZ` of ``record.case``; the
        propeller topic is written only when the record has thrust and torque.
    noise : dict, optional
        Sensor noise model ``{'model': str, 'std': {channel: std}}`` with channels of
        :data:`NOISE_CHANNELS` (SI units, radians), e.g. :data:`MARINE_SENSOR_NOISE`.
        ``None`` writes the clean signals.
    seed : int
        Seed of the noise generator (``numpy.random.default_rng``); recorded in the metadata.
    offsets_s : dict, optional
        Stamp offset [s] of each kind's first sample, in ``[0, 1 / rate)``; default
        :data:`DEFAULT_OFFSETS_S`.
    name : str, optional
        Bag name recorded in the metadata; default ``path.name``.
    overwrite : bool
        Replace an existing bag directory at ``path``.
    precision : {'float32', 'float64'}
        Precision of the message values. ``'float32'`` (default) rounds every value (after the
        noise, quaternion components included) to the nearest IEEE 754 binary32 number, as
        from a sensor driver computing in single precision: relative resolution 6e-8
        (0.12 mm at 1.5 km, 1e-8 rad at 0.2 rad), far below any sensor noise, and the bag
        compresses to about half the size of full-precision doubles. The message fields
        are float64 either way.
    description : str
        One line on what the bag is for, recorded in the metadata.

    Returns
    -------
    dict
        The metadata written to the sidecar (``custom_data`` holds it less
        ``storage_file`` and ``storage_sha256``).

    Raises
    ------
    ValueError
        For an inconsistent record, a bad rate, offset or noise model, or an existing
        ``path`` that may not be replaced.

    """
    step = _check_record(record)
    run = run_summary(record)
    if precision not in ('float32', 'float64'):
        raise ValueError(f"precision must be 'float32' or 'float64', got {precision!r}")
    has_propeller = record.thrust is not None and record.torque is not None
    if rates_hz is None:
        if record.case not in DEFAULT_RATES_HZ:
            raise ValueError(f'no default rates for case {record.case!r}; pass rates_hz')
        rates_hz = DEFAULT_RATES_HZ[record.case]
    rates_hz = {kind: float(rate) for kind, rate in rates_hz.items()}
    unknown = set(rates_hz) - set(TOPICS)
    if unknown:
        raise ValueError(f'unknown topic kinds {sorted(unknown)}; expected {sorted(TOPICS)}')
    if 'odometry' not in rates_hz:
        raise ValueError('the odometry topic is required')
    if not has_propeller:
        rates_hz.pop('propeller', None)
    offsets_s = dict(DEFAULT_OFFSETS_S, **(offsets_s or {}))
    offsets_ns = {kind: int(round(offsets_s[kind] * NS)) for kind in rates_hz}
    if len(set(offsets_ns.values())) != len(offsets_ns):
        raise ValueError('every topic needs its own stamp offset')

    topics = _sample_topics(record, step, rates_hz, offsets_s)
    if noise is not None:
        _add_noise(topics, noise, seed)
    path = _prepare_path(path, overwrite)

    metadata = {
        'format': METADATA_FORMAT,
        'bag': name or path.name,
        'description': str(description),
        'case': record.case,
        'run': run,
        'simulation': _jsonable({key: value for key, value in record.metadata.items()
                                 if key not in VOLATILE_METADATA_KEYS}),
        'frame_id': record.frame_id,
        'child_frame_id': CHILD_FRAME_ID,
        'duration_s': float(record.time[-1]),
        'record_step_s': step,
        'stamps': 'header stamp = bag receive time = simulated time [ns] + stamp_epoch_ns',
        'stamp_epoch_ns': STAMP_EPOCH_NS,
        'interpolation': 'record samples where stamps fall on them, else cubic spline '
                         '(motions, propeller) and linear (rudder); yaw unwrapped first',
        'quaternion': 'REP 103 z-y-x Euler angles, yaw wrapped to (-pi, pi]',
        'precision': precision,
        'topics': {
            kind: {'topic': TOPICS[kind][0], 'type': TOPICS[kind][1], 'fields': FIELDS[kind],
                   'rate_hz': rates_hz[kind], 'offset_s': round(offsets_ns[kind] * 1e-9, 9),
                   'message_count': int(topics[kind][0].size)}
            for kind in topics},
        'noise': None if noise is None else _jsonable(noise),
        'noise_seed': None if noise is None else int(seed),
    }
    metadata = _jsonable(metadata)

    streams = []
    for kind, (stamps, values) in topics.items():
        stamps = stamps + STAMP_EPOCH_NS
        if kind == 'odometry':
            quat = euler_to_quaternion(values[:, 3], values[:, 4], values[:, 5])
            values = np.column_stack((values[:, :3], quat, values[:, 6:]))
        values = _round(values, precision)
        if kind == 'odometry':
            messages = _odometry_messages(stamps, values, record.frame_id,
                                          _covariances(noise))
        elif kind == 'rudder':
            messages = _rudder_messages(stamps, values)
        else:
            messages = _propeller_messages(stamps, values)
        streams.append((kind, stamps, messages))
    # One merged, time-ordered stream, as a recorder receives it.
    kinds = np.concatenate([np.full(s.size, i) for i, (_, s, _) in enumerate(streams)])
    order = np.argsort(np.concatenate([s for _, s, _ in streams]), kind='stable')

    writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
    writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
    writer.set_custom_data(CUSTOM_DATA_KEY, json.dumps(metadata, sort_keys=True))
    writer.set_custom_data('case', record.case)
    for key in ('seed', 'simulator_version', 'mean_encounter_period_s'):
        writer.set_custom_data(key, str(run[key]))
    writer.set_custom_data('noise', 'none' if noise is None else str(noise.get('model', '')))
    try:
        with writer:
            connections = [writer.add_connection(TOPICS[kind][0], TOPICS[kind][1],
                                                 typestore=_TYPESTORE)
                           for kind, _, _ in streams]
            for index in order.tolist():
                stream = int(kinds[index])
                _, stamps, messages = streams[stream]
                message = next(messages)
                stamp = int(message.header.stamp.sec) * NS + \
                    int(message.header.stamp.nanosec)
                data = _TYPESTORE.serialize_cdr(message, TOPICS[streams[stream][0]][1])
                writer.write(connections[stream], stamp, data)
    except BaseException:
        shutil.rmtree(path, ignore_errors=True)
        raise
    # The sidecar alone also carries a checksum of the storage file: rosbags writes no
    # MCAP chunk CRCs, so this is what lets a reader detect a damaged file.
    storage = path / f'{path.name}.mcap'
    metadata = dict(metadata, storage_file=storage.name,
                    storage_sha256=file_sha256(storage))
    (path / SIDECAR_NAME).write_text(json.dumps(metadata, indent=1, sort_keys=True) + '\n',
                                     encoding='utf-8')
    return metadata
