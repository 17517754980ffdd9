# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""Bag writing and reading: format, contents, reproducibility, noise and errors."""
import hashlib
import json
from pathlib import Path
import shutil
import sys

from mcap.reader import make_reader
import numpy as np
import pytest
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import get_typestore, Stores
from scipy.spatial.transform import Rotation
from ship_dmd_forecast.bagio import make_bags
from ship_dmd_forecast.bagio.reader import read_bag, read_bag_mcap
from ship_dmd_forecast.bagio.writer import (CUSTOM_DATA_KEY, DEFAULT_OFFSETS_S,
                                            DEFAULT_RATES_HZ, MARINE_SENSOR_NOISE,
                                            SIDECAR_NAME, write_bag)
from ship_dmd_forecast.messages import (euler_to_quaternion, FIELDS, quaternion_to_euler,
                                        TOPICS)
from ship_dmd_forecast.simulation import dtmb5415m
from ship_dmd_forecast.simulation.record import ShipRecord
import yaml

BAGS_DIR = Path(__file__).resolve().parents[1] / 'bags'
#: Keys of the standard run description in every bag's metadata.
RUN_KEYS = ('case', 'seed', 'simulator_version', 'sea_state', 'nominal_speed_m_s',
            'mean_encounter_period_s', 'samples_per_wave', 'dmd_step_s')


# --- synthetic records --------------------------------------------------------------------

def polynomial_record(case='5415m', duration=30.0, step=None, thrust=None):
    """
    Record whose every channel is a cubic polynomial of time (rudder: linear).

    A not-a-knot cubic spline reproduces cubic polynomials exactly, so topic samples at
    offset stamps can be checked against the closed form.
    """
    step = step or (0.05 if case == '5415m' else 0.01)
    t = np.arange(int(round(duration / step)) + 1) * step
    # coefficients in powers of t / duration: every channel stays within +-4
    coefficients = np.random.default_rng(7).uniform(-1, 1, (15, 4))
    coefficients /= duration ** np.arange(4)
    channels = closed_form(coefficients, t)
    euler = channels[:, 3:6] * 0.3
    record = ShipRecord(
        case=case, time=t, position=channels[:, 0:3] * 10, euler=euler,
        body_velocity=channels[:, 6:12], rudder=0.01 + 0.002 * t,
        wave_elevation=channels[:, 12], frame_id='carriage' if case == '5415m' else 'earth',
        thrust=None if thrust is None else 3.0 + channels[:, 13],
        torque=None if thrust is None else 0.1 + 0.01 * channels[:, 14],
        metadata={'case': case, 'seed': 3, 'simulator_version': 'polynomial-1',
                  'hs_m': 0.0, 'nominal_speed_m_s': 1.0, 'mean_encounter_period_s': 16.4,
                  'array': np.arange(3), 'wall_time_s': 0.25})
    return record, coefficients


def closed_form(coefficients, t):
    """Return the channels of :func:`polynomial_record` at ``t`` [s]."""
    return np.column_stack([np.polyval(c[::-1], t) for c in coefficients])


@pytest.fixture(scope='module')
def synthetic(tmp_path_factory):
    """Small clean, noisy and KCS-like bags written from polynomial records."""
    root = tmp_path_factory.mktemp('bags')
    record, coefficients = polynomial_record('5415m', 120.0)
    kcs, kcs_coefficients = polynomial_record('kcs', 30.0, thrust=True)
    write_bag(record, root / 'clean')
    write_bag(record, root / 'noisy', noise=MARINE_SENSOR_NOISE, seed=11)
    write_bag(kcs, root / 'kcs')
    write_bag(record, root / 'clean64', precision='float64')
    write_bag(kcs, root / 'kcs64', precision='float64')
    return {'root': root, 'record': record, 'coefficients': coefficients, 'kcs': kcs,
            'kcs_coefficients': kcs_coefficients}


def mcap_path(bag):
    """Return the MCAP storage file of a bag directory written by the writer."""
    return Path(bag) / f'{Path(bag).name}.mcap'


def rosidl_type_hash(msgtype):
    """Return the RIHS01 hash rosidl generated for ``msgtype`` (what rmw reports)."""
    package, _, name = msgtype.split('/')
    description = Path(sys.prefix) / 'share' / package / 'msg' / f'{name}.json'
    hashes = json.loads(description.read_text())['type_hashes']
    return next(h['hash_string'] for h in hashes if h['type_name'] == msgtype)


def check_format(bag, kinds):
    """Assert rosbag2 v9 / mcap / cdr / zstd chunks and the schema's topic types."""
    info = yaml.safe_load((Path(bag) / 'metadata.yaml').read_text())
    info = info['rosbag2_bagfile_information']
    assert info['version'] == 9
    assert info['storage_identifier'] == 'mcap'
    assert info['relative_file_paths'] == [mcap_path(bag).name]
    topics = {t['topic_metadata']['name']: t for t in info['topics_with_message_count']}
    assert sorted(topics) == sorted(TOPICS[kind][0] for kind in kinds)
    for kind in kinds:
        meta = topics[TOPICS[kind][0]]['topic_metadata']
        assert meta['type'] == TOPICS[kind][1]
        assert meta['serialization_format'] == 'cdr'
        assert meta['type_description_hash'] == rosidl_type_hash(TOPICS[kind][1])
    with open(mcap_path(bag), 'rb') as stream:
        reader = make_reader(stream)
        header = reader.get_header()
        summary = reader.get_summary()
    assert header.profile == 'ros2'
    assert summary.chunk_indexes
    assert {c.compression for c in summary.chunk_indexes} == {'zstd'}
    assert all(c.compressed_size < c.uncompressed_size for c in summary.chunk_indexes)
    assert {c.message_encoding for c in summary.channels.values()} == {'cdr'}
    assert {s.encoding for s in summary.schemas.values()} == {'ros2msg'}
    assert sum(summary.statistics.channel_message_counts.values()) == info['message_count']


def check_readers_agree(bag):
    """Read with rosbags and with mcap + mcap_ros2; every decoded field must be equal."""
    first, second = read_bag(bag), read_bag_mcap(bag)
    assert sorted(first.topics) == sorted(second.topics)
    for kind in first.topics:
        a, b = first[kind], second[kind]
        assert a.decode == 'vectorised' and b.decode == 'mcap_ros2'
        assert a.fields == b.fields == FIELDS[kind]
        assert np.array_equal(a.stamps_ns, b.stamps_ns)
        assert np.array_equal(a.receive_ns, b.receive_ns)
        assert np.array_equal(a.values, b.values)
        assert a.frame_id == b.frame_id
    assert first.metadata == second.metadata
    return first, second


def check_stamps(data):
    """Stamps strictly increasing, equal to receive times; no two topics share a stamp."""
    rates = data.metadata['topics']
    seen = set()
    for kind, topic in data.topics.items():
        stamps = topic.stamps_ns
        assert np.all(np.diff(stamps) > 0)
        assert np.array_equal(stamps, topic.receive_ns)
        period = np.diff(stamps)
        assert np.all(period == period[0])
        assert 1e9 / period[0] == pytest.approx(rates[kind]['rate_hz'], rel=1e-12)
        assert stamps[0] == round(rates[kind]['offset_s'] * 1e9)
        assert not seen & set(stamps.tolist())
        seen |= set(stamps.tolist())
        assert rates[kind]['message_count'] == len(topic)
        assert np.all(np.isfinite(topic.values))


def euler_of(topic):
    """Return roll, pitch, yaw [rad] of an odometry topic."""
    return quaternion_to_euler(topic.values[:, 3:7])


# --- conversions ---------------------------------------------------------------------------

def test_quaternion_matches_scipy_zyx():
    """Quaternions equal scipy's intrinsic Z-Y-X rotation; the inverse recovers the angles."""
    rng = np.random.default_rng(0)
    angles = rng.uniform([-1.2, -1.2, -3.1], [1.2, 1.2, 3.1], (500, 3))
    quat = euler_to_quaternion(angles[:, 0], angles[:, 1], angles[:, 2])
    expected = Rotation.from_euler('ZYX', angles[:, ::-1]).as_quat()
    # q and -q are the same rotation: compare with scipy's sign aligned to ours
    expected *= np.sign(np.sum(expected * quat, axis=1))[:, None]
    np.testing.assert_allclose(quat, expected, atol=1e-14)
    np.testing.assert_allclose(quaternion_to_euler(quat), angles, atol=1e-12)


def test_quaternion_closed_forms():
    """Single-axis rotations give the textbook quaternions."""
    half = np.sqrt(0.5)
    np.testing.assert_allclose(euler_to_quaternion([0.0], [0.0], [np.pi / 2]),
                               [[0, 0, half, half]], atol=1e-15)
    np.testing.assert_allclose(euler_to_quaternion([np.pi / 2], [0.0], [0.0]),
                               [[half, 0, 0, half]], atol=1e-15)
    # yaw 3 pi / 2 wraps to -pi / 2: w stays positive
    np.testing.assert_allclose(euler_to_quaternion([0.0], [0.0], [1.5 * np.pi]),
                               [[0, 0, -half, half]], atol=1e-15)


# --- synthetic bags ------------------------------------------------------------------------

def test_synthetic_format(synthetic):
    """Synthetic bags have the rosbag2 v9 / MCAP / CDR / zstd format and schema types."""
    check_format(synthetic['root'] / 'clean', ('odometry', 'rudder'))
    check_format(synthetic['root'] / 'kcs', ('odometry', 'rudder', 'propeller'))


def test_synthetic_readers_agree_and_stamps(synthetic):
    """Both readers agree; stamps, rates and frames are as configured."""
    for name in ('clean', 'noisy', 'kcs'):
        data, _ = check_readers_agree(synthetic['root'] / name)
        check_stamps(data)
    kcs = read_bag(synthetic['root'] / 'kcs')
    from_file = read_bag(mcap_path(synthetic['root'] / 'kcs'))
    assert from_file.path == kcs.path
    assert np.array_equal(from_file['propeller'].values, kcs['propeller'].values)
    rates = {kind: 1e9 / np.diff(kcs[kind].stamps_ns).mean() for kind in kcs.topics}
    assert rates == pytest.approx(DEFAULT_RATES_HZ['kcs'], rel=1e-12)
    assert kcs['odometry'].frame_id == 'earth'
    assert kcs['rudder'].frame_id == kcs['propeller'].frame_id == 'base_link'


def test_synthetic_values_match_closed_form(synthetic):
    """Topic values at (offset) stamps equal the closed-form polynomials."""
    for name, key in (('clean64', 'coefficients'), ('kcs64', 'kcs_coefficients')):
        data = read_bag(synthetic['root'] / name)
        coefficients = synthetic[key]
        odometry = data['odometry']
        t = odometry.stamps_ns * 1e-9
        exact = closed_form(coefficients, t)
        np.testing.assert_allclose(odometry.values[:, :3], exact[:, 0:3] * 10, atol=1e-9)
        angles = euler_of(odometry) - exact[:, 3:6] * 0.3
        np.testing.assert_allclose(np.angle(np.exp(1j * angles)), 0.0, atol=1e-12)
        np.testing.assert_allclose(odometry.values[:, 7:], exact[:, 6:12], atol=1e-12)
        rudder = data['rudder']
        t = rudder.stamps_ns * 1e-9
        assert t[0] == pytest.approx(DEFAULT_OFFSETS_S['rudder'], abs=1e-12)
        np.testing.assert_allclose(rudder.values[:, 0], 0.01 + 0.002 * t, atol=1e-14)
    propeller = read_bag(synthetic['root'] / 'kcs64')['propeller']
    t = propeller.stamps_ns * 1e-9
    exact = closed_form(synthetic['kcs_coefficients'], t)
    # the offset stamps fall between record samples: exact only through the cubic spline
    assert np.all(np.abs(t / 0.01 - np.rint(t / 0.01)) > 0.1)
    np.testing.assert_allclose(propeller.values[:, 0], 3.0 + exact[:, 13], atol=1e-10)
    np.testing.assert_allclose(propeller.values[:, 1], 0.1 + 0.01 * exact[:, 14], atol=1e-10)


def test_single_precision_rounding(synthetic):
    """Default bags hold binary32-rounded values within half an ulp of full precision."""
    for name in ('clean', 'kcs'):
        single = read_bag(synthetic['root'] / name)
        double = read_bag(synthetic['root'] / f'{name}64')
        assert single.metadata['precision'] == 'float32'
        assert double.metadata['precision'] == 'float64'
        for kind in double.topics:
            values, exact = single[kind].values, double[kind].values
            assert np.array_equal(values, values.astype(np.float32))
            assert not np.array_equal(exact, exact.astype(np.float32))
            # round to nearest: at most half a unit in the last place of binary32
            assert np.all(np.abs(values - exact) <= 2.0 ** -24 * np.abs(exact))
            assert np.array_equal(single[kind].stamps_ns, double[kind].stamps_ns)


def test_rclpy_deserializes_the_same_values(synthetic):
    """The rclpy deserializer reads the same odometry values."""
    from nav_msgs.msg import Odometry
    from rclpy.serialization import deserialize_message
    data = read_bag(synthetic['root'] / 'clean')
    with open(mcap_path(synthetic['root'] / 'clean'), 'rb') as stream:
        raws = [m.data for _, c, m in make_reader(stream).iter_messages(
            topics=[TOPICS['odometry'][0]])]
    for index in (0, 1, len(raws) // 2, len(raws) - 1):
        msg = deserialize_message(raws[index], Odometry)
        pose, twist = msg.pose.pose, msg.twist.twist
        assert msg.header.frame_id == 'carriage' and msg.child_frame_id == 'base_link'
        row = (pose.position.x, pose.position.y, pose.position.z, pose.orientation.x,
               pose.orientation.y, pose.orientation.z, pose.orientation.w, twist.linear.x,
               twist.linear.y, twist.linear.z, twist.angular.x, twist.angular.y,
               twist.angular.z)
        assert np.array_equal(row, data['odometry'].values[index])


def test_synthetic_metadata(synthetic):
    """Sidecar, custom_data and the standard run description are present and consistent."""
    for name in ('clean', 'noisy', 'kcs'):
        bag = synthetic['root'] / name
        sidecar = json.loads((bag / SIDECAR_NAME).read_text())
        data = read_bag(bag)
        assert data.metadata == sidecar
        assert data.info['custom_data']['seed'] == '3'
        digest = hashlib.sha256(mcap_path(bag).read_bytes()).hexdigest()
        assert sidecar.pop('storage_sha256') == digest
        assert sidecar.pop('storage_file') == mcap_path(bag).name
        assert json.loads(data.info['custom_data'][CUSTOM_DATA_KEY]) == sidecar
        assert sorted(sidecar['run']) == sorted(RUN_KEYS)
        assert sidecar['run']['sea_state'] == {'hs_m': 0.0}
        assert sidecar['run']['dmd_step_s'] == pytest.approx(16.4 / 32, rel=1e-15)
        assert sidecar['simulation']['array'] == [0, 1, 2]
        assert 'wall_time_s' not in sidecar['simulation']
        assert sidecar['bag'] == name
        assert sidecar['stamp_epoch_ns'] == 0
    noisy = json.loads((synthetic['root'] / 'noisy' / SIDECAR_NAME).read_text())
    assert noisy['noise'] == json.loads(json.dumps(MARINE_SENSOR_NOISE))
    assert noisy['noise_seed'] == 11
    assert json.loads((synthetic['root'] / 'clean' / SIDECAR_NAME).read_text())['noise'] is None


def test_bytes_reproducible(synthetic, tmp_path):
    """The same inputs give byte-identical bags; another noise seed gives other values."""
    record = synthetic['record']
    write_bag(record, tmp_path / 'noisy', noise=MARINE_SENSOR_NOISE, seed=11)
    for item in sorted((synthetic['root'] / 'noisy').iterdir()):
        assert (tmp_path / 'noisy' / item.name).read_bytes() == item.read_bytes(), item.name
    write_bag(record, tmp_path / 'other', noise=MARINE_SENSOR_NOISE, seed=12)
    other = read_bag(tmp_path / 'other')['odometry'].values
    assert not np.array_equal(other, read_bag(synthetic['root'] / 'noisy')['odometry'].values)


def noise_std(clean, noisy):
    """Per-channel standard deviations of noisy - clean, by noise channel name."""
    assert np.array_equal(clean['odometry'].stamps_ns, noisy['odometry'].stamps_ns)
    odometry_c, odometry_n = clean['odometry'], noisy['odometry']
    difference = {name: odometry_n.column(name) - odometry_c.column(name)
                  for name in ('x', 'y', 'z', 'u', 'v', 'w', 'p', 'q', 'r')}
    angles = euler_of(odometry_n) - euler_of(odometry_c)
    angles = np.angle(np.exp(1j * angles))
    difference.update(roll=angles[:, 0], pitch=angles[:, 1], yaw=angles[:, 2])
    difference['rudder'] = noisy['rudder'].values[:, 0] - clean['rudder'].values[:, 0]
    return {name: (float(np.mean(d)), float(np.std(d)), d.size)
            for name, d in difference.items()}


def check_noise(clean, noisy, model):
    """Assert noisy - clean has zero mean and the model's standard deviation per channel."""
    for name, (mean, std, count) in noise_std(clean, noisy).items():
        sigma = model['std'][name]
        # sample std: relative standard error 1/sqrt(2 N); allow 5 standard errors
        assert std == pytest.approx(sigma, rel=5 / np.sqrt(2 * count)), name
        assert abs(mean) < 5 * sigma / np.sqrt(count), name


def test_noise_level(synthetic):
    """Noisy minus clean has the documented standard deviations and covariance."""
    clean = read_bag(synthetic['root'] / 'clean')
    noisy = read_bag(synthetic['root'] / 'noisy')
    check_noise(clean, noisy, MARINE_SENSOR_NOISE)
    covariance = np.zeros(36)
    # covariance of the noisy odometry = documented variances (read via mcap_ros2)
    with open(mcap_path(synthetic['root'] / 'noisy'), 'rb') as stream:
        from mcap_ros2.decoder import DecoderFactory
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        _, _, _, msg = next(reader.iter_decoded_messages(topics=[TOPICS['odometry'][0]]))
    std = MARINE_SENSOR_NOISE['std']
    covariance[::7] = [std[n] ** 2 for n in ('x', 'y', 'z', 'roll', 'pitch', 'yaw')]
    np.testing.assert_allclose(msg.pose.covariance, covariance, rtol=1e-15)


def test_missing_topic_and_type_errors(synthetic, tmp_path):
    """Missing required topics and wrong topic types raise ValueError."""
    record = synthetic['record']
    write_bag(record, tmp_path / 'odom_only', rates_hz={'odometry': 20.0})
    for reader in (read_bag, read_bag_mcap):
        with pytest.raises(ValueError, match='/ship/rudder'):
            reader(tmp_path / 'odom_only')
        assert sorted(reader(tmp_path / 'odom_only', required=('odometry',)).topics) == \
            ['odometry']
        with pytest.raises(ValueError, match='/ship/propeller'):
            reader(synthetic['root'] / 'clean', required=('propeller',))
        with pytest.raises(ValueError, match='expected sensor_msgs/msg/JointState'):
            reader(synthetic['root'] / 'clean', topics={'rudder': '/ship/odometry'})
        with pytest.raises(ValueError, match='unknown topic kinds'):
            reader(synthetic['root'] / 'clean', required=('imu',))


def test_missing_and_corrupt_bags(synthetic, tmp_path):
    """Missing, damaged or unreadable bags raise ValueError in both readers."""
    for reader in (read_bag, read_bag_mcap):
        with pytest.raises(ValueError, match='does not exist'):
            reader(tmp_path / 'nothing')
        (tmp_path / 'empty').mkdir(exist_ok=True)
        with pytest.raises(ValueError, match='metadata.yaml'):
            reader(tmp_path / 'empty')
    source = synthetic['root'] / 'clean'
    data = mcap_path(source).read_bytes()
    middle = len(data) // 2
    # a cut file is recovered chunk by chunk instead (test/test_faults.py)
    damaged = {'garbled': data[:2000] + bytes(len(data) - 4000) + data[-2000:],
               'one bit': data[:middle] + bytes([data[middle] ^ 1]) + data[middle + 1:],
               'no file': None}
    for label, corrupt in damaged.items():
        for sidecar in (False, True):
            if label == 'one bit' and not sidecar:
                continue  # rosbags writes no chunk CRCs: only the sidecar checksum sees it
            bag = tmp_path / f'{label} {sidecar}'
            bag.mkdir()
            (bag / 'metadata.yaml').write_bytes((source / 'metadata.yaml').read_bytes())
            if sidecar:
                (bag / SIDECAR_NAME).write_bytes((source / SIDECAR_NAME).read_bytes())
            if corrupt is not None:
                (bag / mcap_path(source).name).write_bytes(corrupt)
            for reader in (read_bag, read_bag_mcap):
                with pytest.raises(ValueError, match='SHA-256' if sidecar and corrupt else None):
                    reader(bag)
    bag = tmp_path / 'bad_yaml'
    bag.mkdir()
    (bag / 'metadata.yaml').write_text('rosbag2_bagfile_information: [unclosed\n')
    for reader in (read_bag, read_bag_mcap):
        with pytest.raises(ValueError, match='metadata'):
            reader(bag)


def test_per_message_fallback_matches_mcap(tmp_path):
    """Messages of differing layout (frame ids of varying length) take the slow path."""
    typestore = get_typestore(Stores.ROS2_JAZZY)
    types = typestore.types
    path = tmp_path / 'mixed'
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        odometry = writer.add_connection(TOPICS['odometry'][0], TOPICS['odometry'][1],
                                         typestore=typestore)
        rudder = writer.add_connection(TOPICS['rudder'][0], TOPICS['rudder'][1],
                                       typestore=typestore)
        for k in range(50):
            stamp = types['builtin_interfaces/msg/Time'](sec=k, nanosec=7 * k)
            header = types['std_msgs/msg/Header'](stamp=stamp, frame_id='f' * (k % 5 + 1))
            vector = types['geometry_msgs/msg/Vector3']
            msg = types['nav_msgs/msg/Odometry'](
                header=header, child_frame_id='base_link',
                pose=types['geometry_msgs/msg/PoseWithCovariance'](
                    pose=types['geometry_msgs/msg/Pose'](
                        position=types['geometry_msgs/msg/Point'](x=k, y=-k, z=0.5 * k),
                        orientation=types['geometry_msgs/msg/Quaternion'](
                            x=0.0, y=0.0, z=0.0, w=1.0)),
                    covariance=np.zeros(36)),
                twist=types['geometry_msgs/msg/TwistWithCovariance'](
                    twist=types['geometry_msgs/msg/Twist'](
                        linear=vector(x=1.0 * k, y=2.0, z=3.0),
                        angular=vector(x=4.0, y=5.0, z=6.0 * k)),
                    covariance=np.zeros(36)))
            stamp_ns = k * 1_000_000_000 + 7 * k
            writer.write(odometry, stamp_ns, typestore.serialize_cdr(msg, TOPICS['odometry'][1]))
            names = ['rudder'] if k % 2 else ['other', 'rudder']
            joint = types['sensor_msgs/msg/JointState'](
                header=header, name=names, position=np.arange(len(names)) + 0.25 * k,
                velocity=np.zeros(0), effort=np.zeros(0))
            writer.write(rudder, stamp_ns + 1,
                         typestore.serialize_cdr(joint, TOPICS['rudder'][1]))
    first, second = read_bag(path), read_bag_mcap(path)
    for kind in ('odometry', 'rudder'):
        assert first[kind].decode == 'per-message'
        assert np.array_equal(first[kind].values, second[kind].values)
        assert np.array_equal(first[kind].stamps_ns, second[kind].stamps_ns)
    k = np.arange(50)
    np.testing.assert_array_equal(first['odometry'].column('x'), k)
    np.testing.assert_array_equal(first['rudder'].values[:, 0], 0.25 * k + (k % 2 == 0))
    assert first.metadata == {}


def test_writer_rejects_bad_input(synthetic, tmp_path):
    """Inconsistent records, rates, offsets, noise and paths raise ValueError."""
    record, _ = polynomial_record('5415m', 5.0)
    fields = dict(record.__dict__)
    bad_time = ShipRecord(**dict(fields, time=record.time ** 1.01))
    bad_value = ShipRecord(**dict(fields, rudder=np.where(record.time > 2, np.nan, 0.0)))
    bad_shape = ShipRecord(**dict(fields, euler=record.euler[:, :2]))
    no_speed = ShipRecord(**dict(fields, metadata={'seed': 1, 'hs_m': 1.0}))
    for bad in (bad_time, bad_value, bad_shape, no_speed):
        with pytest.raises(ValueError, match='record'):
            write_bag(bad, tmp_path / 'bad')
    with pytest.raises(ValueError, match='whole-nanosecond'):
        write_bag(record, tmp_path / 'bad', rates_hz={'odometry': 3.0, 'rudder': 10.0})
    with pytest.raises(ValueError, match='offset'):
        write_bag(record, tmp_path / 'bad', offsets_s={'rudder': 0.2})
    with pytest.raises(ValueError, match='unknown noise'):
        write_bag(record, tmp_path / 'bad', noise={'std': {'heave': 0.1}})
    with pytest.raises(ValueError, match='exists'):
        write_bag(record, synthetic['root'] / 'clean')
    assert not (tmp_path / 'bad').exists()
    (tmp_path / 'notabag').mkdir()
    (tmp_path / 'notabag' / 'keep.txt').write_text('x')
    with pytest.raises(ValueError, match='not a bag'):
        write_bag(record, tmp_path / 'notabag', overwrite=True)
    assert (tmp_path / 'notabag' / 'keep.txt').exists()


def test_overview_figures(synthetic, tmp_path):
    """The overview figures are drawn from a bag and saved as PNG files."""
    from ship_dmd_forecast.bagio import overview
    data = read_bag(synthetic['root'] / 'kcs')
    labels = [label for label, _, _ in overview.variables(data)]
    assert len(labels) == 15 and labels[-2:] == ['thrust [N]', 'torque [N m]']
    roll = overview.variables(data)[3]
    np.testing.assert_allclose(roll[2], np.degrees(euler_of(data['odometry'])[:, 0]))
    for draw in (overview.plot_time_histories, overview.plot_spectra,
                 overview.plot_trajectory):
        path = tmp_path / f'{draw.__name__}.png'
        draw(data, path)
        assert path.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    assert overview.make_figures(tmp_path / 'no_bags', tmp_path / 'out') == []


def test_make_bags_rejects_unknown_name(tmp_path):
    """Unknown bag names are refused by the API and the command line."""
    with pytest.raises(ValueError, match='unknown bag'):
        make_bags.make_bags(tmp_path, ['no_such_bag'])
    with pytest.raises(SystemExit):
        make_bags.main(['--out', str(tmp_path), '--only', 'no_such_bag'])


# --- committed bags ------------------------------------------------------------------------

@pytest.mark.parametrize('name', sorted(make_bags.BAGS))
def test_committed_bag(name):
    """A committed bag: format, both readers equal, stamps, rates, metadata."""
    bag = BAGS_DIR / name
    assert bag.is_dir(), f'{bag} missing: run make bags'
    spec = make_bags.BAGS[name]
    kinds = tuple(DEFAULT_RATES_HZ[spec.case])
    check_format(bag, kinds)
    data, _ = check_readers_agree(bag)
    check_stamps(data)
    meta = data.metadata
    assert meta['bag'] == name and meta['case'] == spec.case
    assert meta['description'] == spec.description
    assert sorted(meta['run']) == sorted(RUN_KEYS)
    assert meta['run']['seed'] == meta['simulation']['seed'] == spec.seed
    assert meta['run']['case'] == spec.case
    assert meta['duration_s'] == pytest.approx(spec.duration_s)
    for kind, rate in DEFAULT_RATES_HZ[spec.case].items():
        assert 1e9 / np.diff(data[kind].stamps_ns).mean() == pytest.approx(rate, rel=1e-12)
        assert len(data[kind]) == pytest.approx(rate * spec.duration_s, abs=1)
    assert data['odometry'].frame_id == ('carriage' if spec.case == '5415m' else 'earth')


def test_5415m_long_run_holds_400_encounter_waves():
    """The long 5415M run spans at least 400 mean encounter periods."""
    data = read_bag(BAGS_DIR / '5415m_course_keeping')
    period = data.metadata['run']['mean_encounter_period_s']
    span = (data['odometry'].stamps_ns[-1] - data['odometry'].stamps_ns[0]) * 1e-9
    assert span / period >= 400


def test_kcs_turning_circle_completes_several_circles():
    """The KCS turning-circle bag turns through at least three full circles."""
    data = read_bag(BAGS_DIR / 'kcs_turning_circle')
    yaw = np.unwrap(euler_of(data['odometry'])[:, 2])
    assert abs(yaw[-1] - yaw[0]) / (2 * np.pi) >= 3


def test_committed_noisy_bag_noise_level():
    """The committed noisy bag is the clean run plus the documented noise."""
    clean = read_bag(BAGS_DIR / '5415m_course_keeping')
    noisy = read_bag(BAGS_DIR / '5415m_course_keeping_noisy')
    assert noisy.metadata['noise'] == json.loads(json.dumps(MARINE_SENSOR_NOISE))
    assert clean.metadata['noise'] is None
    assert noisy.metadata['simulation'] == clean.metadata['simulation']
    check_noise(clean, noisy, MARINE_SENSOR_NOISE)


def test_committed_bags_size():
    """The committed bags stay below 60 MB together."""
    total = sum(make_bags.bag_size(BAGS_DIR / name) for name in make_bags.BAGS)
    assert total < 60e6


# A CPU difference (libm, the OpenBLAS kernel chosen at run time) moves the simulators' double
# results by a few ulp, and a stored float32 value flips to its neighbour where the double sat at
# a rounding boundary: 1 of 156 013 values (6.3e-8 relative) on an AMD EPYC against the committed
# bags. A regression (a changed coefficient) moves nearly every value by many float32 steps, which
# these bounds cannot hide (test_regeneration_check_detects_a_changed_coefficient).
MAX_FLOAT32_STEPS = 1
MAX_CHANGED_FRACTION = 1e-4
# Floats in the metadata are double-precision summaries of the same run (maxima, deviations).
METADATA_RTOL = 1e-9
SHORT_BAGS = ('5415m_short', 'kcs_short')


def float32_steps(fresh, old):
    """Return how many float32 rounding steps separate ``fresh`` from ``old``, elementwise."""
    def ordinal(values):
        bits = np.asarray(values, np.float32).view(np.int32).astype(np.int64)
        return np.where(bits < 0, -(2 ** 31) - bits, bits)  # sign-magnitude onto a line
    return np.abs(ordinal(fresh) - ordinal(old))


def json_differences(fresh, old, where):
    """Return where two decoded JSON documents differ (floats within METADATA_RTOL)."""
    if isinstance(old, dict) and isinstance(fresh, dict):
        if sorted(fresh) != sorted(old):
            return [f'{where}: keys {sorted(set(fresh) ^ set(old))}']
        return [p for key in old for p in json_differences(fresh[key], old[key], f'{where}.{key}')]
    if isinstance(old, list) and isinstance(fresh, list) and len(fresh) == len(old):
        return [p for i, pair in enumerate(zip(fresh, old))
                for p in json_differences(*pair, f'{where}[{i}]')]
    if type(old) is float and type(fresh) is float:
        return [] if abs(fresh - old) <= METADATA_RTOL * abs(old) else [f'{where}: {fresh} {old}']
    return [] if type(fresh) is type(old) and fresh == old else [f'{where}: {fresh!r} {old!r}']


def bag_metadata(bag):
    """Return the sidecar less its SHA-256, and metadata.yaml with its custom data decoded."""
    sidecar = json.loads((Path(bag) / SIDECAR_NAME).read_text())
    sidecar.pop('storage_sha256')
    info = yaml.safe_load((Path(bag) / 'metadata.yaml').read_text())
    custom = info['rosbag2_bagfile_information']['custom_data']
    for key, text in custom.items():  # rosbag2 custom data are strings; some hold JSON
        try:
            custom[key] = json.loads(text)
        except ValueError:
            pass
    return {'sidecar': sidecar, 'metadata.yaml': info}


def regeneration_differences(fresh_dir, old_dir):
    """Return what separates a regenerated bag from a committed one beyond a CPU's rounding."""
    files = sorted(p.name for p in Path(old_dir).iterdir())
    if sorted(p.name for p in Path(fresh_dir).iterdir()) != files:
        return [f'files differ from {files}']
    fresh, old = read_bag(fresh_dir), read_bag(old_dir)
    if sorted(fresh.topics) != sorted(old.topics):
        return [f'topics {sorted(fresh.topics)} against {sorted(old.topics)}']
    problems = []
    for kind in old.topics:
        if not np.array_equal(fresh[kind].stamps_ns, old[kind].stamps_ns):
            problems.append(f'{kind}: message counts or stamps differ')
        elif fresh[kind].values.shape != old[kind].values.shape:
            problems.append(f'{kind}: fields differ')
        else:
            steps = float32_steps(fresh[kind].values, old[kind].values)
            changed = np.count_nonzero(steps)
            if steps.max() > MAX_FLOAT32_STEPS or changed > MAX_CHANGED_FRACTION * steps.size:
                problems.append(f'{kind}: {changed} of {steps.size} values changed, by up to '
                                f'{steps.max()} float32 steps')
    fresh_meta, old_meta = bag_metadata(fresh_dir), bag_metadata(old_dir)
    return problems + json_differences(fresh_meta, old_meta, Path(old_dir).name)


@pytest.fixture(scope='module')
def regenerated(tmp_path_factory):
    """Return the directory of the short bags written anew by make_bags."""
    out = tmp_path_factory.mktemp('regenerated')
    make_bags.main(['--out', str(out)] + [f'--only={name}' for name in SHORT_BAGS])
    return out


def test_float32_steps_closed_forms():
    """Neighbouring float32 values are one step apart, across zero and a power of two."""
    one = np.float32(1.0)
    below = np.nextafter(one, np.float32(0))
    tiny = np.nextafter(np.float32(0), one)
    assert float32_steps([one, one, -one, tiny, 0.0], [below, one, -below, -tiny, 0.0]).tolist() \
        == [1, 0, 1, 2, 0]
    assert float32_steps([np.nextafter(one, np.float32(2))], [below])[0] == 2


@pytest.mark.parametrize('name', SHORT_BAGS)
def test_short_bags_regenerate(regenerated, name):
    """
    Regenerate a short bag: files, topics, stamps, metadata and nearly all values agree.

    The values lie within one float32 step of the committed ones, at most 1e-4 of them
    changed. On the machine that wrote the committed bags the regeneration is bit for bit;
    another CPU may round a few values the other way (see MAX_FLOAT32_STEPS).
    """
    assert regeneration_differences(regenerated / name, BAGS_DIR / name) == []


def test_regeneration_check_detects_a_changed_coefficient(monkeypatch, tmp_path):
    """A 1 % change of one simulator coefficient fails the regeneration check."""
    monkeypatch.setattr(dtmb5415m, 'RESIDUAL_ROLL_ZETA', dtmb5415m.RESIDUAL_ROLL_ZETA * 1.01)
    make_bags.main(['--out', str(tmp_path), '--only=5415m_short'])
    problems = regeneration_differences(tmp_path / '5415m_short', BAGS_DIR / '5415m_short')
    assert any(p.startswith('odometry:') for p in problems), problems


def test_regeneration_check_detects_changed_metadata(regenerated, tmp_path):
    """A changed seed or a float moved by 1e-6 fails the check; a move by 1e-12 does not."""
    bag = tmp_path / 'kcs_short'
    shutil.copytree(regenerated / 'kcs_short', bag)
    sidecar = json.loads((bag / SIDECAR_NAME).read_text())

    def differences(section, key, value):
        changed = json.loads(json.dumps(sidecar))
        changed[section][key] = value
        (bag / SIDECAR_NAME).write_text(json.dumps(changed))
        return regeneration_differences(bag, BAGS_DIR / 'kcs_short')

    assert differences('run', 'seed', sidecar['run']['seed'] + 1)[0].startswith(
        'kcs_short.sidecar.run.seed:')
    period = sidecar['run']['mean_encounter_period_s']
    assert len(differences('run', 'mean_encounter_period_s', period * (1 + 1e-6))) == 1
    assert differences('run', 'mean_encounter_period_s', period * (1 + 1e-12)) == []
