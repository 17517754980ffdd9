# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
Read the project's rosbag2 MCAP bags into stamp and field arrays.

Two independent readers return the same :class:`BagData`:

- :func:`read_bag` uses rosbags (rosbag2 directory reader, ROS 2 Jazzy typestore). Topics
  whose CDR messages all share one layout (same length and same string/sequence headers, as
  every bag written by :mod:`ship_dmd_forecast.bagio.writer`) are decoded in one vectorised
  pass over the raw bytes; any other topic is deserialized message by message.
- :func:`read_bag_mcap` uses the ``mcap`` library and the ``mcap_ros2`` decoder on every
  message, sharing no decoding code with :func:`read_bag`; it exists to cross-check it.

Both reduce messages with :func:`ship_dmd_forecast.messages.fields_from_message` (or its
vectorised equivalent) so the field layout is :data:`~ship_dmd_forecast.messages.FIELDS`.
"""
from dataclasses import dataclass, field
from pathlib import Path
import struct

import numpy as np
from rosbags.rosbag2 import Reader
from rosbags.typesys import get_typestore, Stores
from ship_dmd_forecast.bagio.metadata import file_sha256, read_run_metadata, SIDECAR_NAME
from ship_dmd_forecast.bagio.recovery import mcap_is_complete, recovered_information
from ship_dmd_forecast.bagio.recovery import scan_mcap, warn
from ship_dmd_forecast.bagio.reindex import REINDEXED_KEY, storage_file
from ship_dmd_forecast.executable import UnreadableInput
from ship_dmd_forecast.messages import cdr_layout, CDR_LE, FIELDS, fields_from_message, NS
from ship_dmd_forecast.messages import stamp_ns, TOPICS
import yaml

#: Kinds a bag must contain unless the caller asks otherwise.
REQUIRED_KINDS = ('odometry', 'rudder')

_TYPESTORE = get_typestore(Stores.ROS2_JAZZY)


@dataclass(frozen=True)
class TopicData:
    """
    All messages of one topic, as arrays in bag order.

    Attributes
    ----------
    kind : str
        Input kind (key of :data:`~ship_dmd_forecast.messages.TOPICS`).
    topic, msgtype : str
        Topic name and ROS message type.
    fields : tuple of str
        Column names of ``values`` (:data:`~ship_dmd_forecast.messages.FIELDS`).
    stamps_ns : ndarray of int64, shape (N,)
        Header stamps [ns].
    receive_ns : ndarray of int64, shape (N,)
        Bag receive (log) times [ns].
    values : ndarray of float, shape (N, len(fields))
        Message fields (SI units, radians).
    frame_id : str
        ``header.frame_id`` of the first message.
    decode : str
        ``'vectorised'``, ``'per-message'`` (rosbags) or ``'mcap_ros2'``.

    """

    kind: str
    topic: str
    msgtype: str
    fields: tuple
    stamps_ns: np.ndarray
    receive_ns: np.ndarray
    values: np.ndarray
    frame_id: str
    decode: str

    def __len__(self):
        """Return the number of messages."""
        return int(self.stamps_ns.size)

    def column(self, name):
        """Return the values of field ``name`` (1-D array)."""
        return self.values[:, self.fields.index(name)]


@dataclass(frozen=True)
class BagData:
    """
    Contents of one bag.

    Attributes
    ----------
    path : Path
        Bag directory.
    topics : dict of str to TopicData
        Decoded topics by kind.
    metadata : dict
        The run's metadata: the sidecar JSON, else the ``custom_data`` JSON, else empty.
    info : dict
        Bag-level facts: ``version``, ``storage_identifier``, ``compression_mode``,
        ``compression_format``, ``custom_data``, ``topics`` (name to type, serialization
        format and count) and, from :func:`read_bag_mcap`, ``chunk_compression``.

    """

    path: Path
    topics: dict
    metadata: dict = field(default_factory=dict)
    info: dict = field(default_factory=dict)

    def __getitem__(self, kind):
        """Return the :class:`TopicData` of ``kind``."""
        return self.topics[kind]

    def __contains__(self, kind):
        """Return whether the bag holds topic ``kind``."""
        return kind in self.topics


def _bag_dir(path):
    """Return the bag directory of ``path`` (a bag directory or its ``.mcap`` file)."""
    path = Path(path)
    if not path.exists():
        raise ValueError(f'bag {path} does not exist')
    if path.is_file():
        if path.suffix != '.mcap':
            raise ValueError(f'{path} is not a rosbag2 bag directory or its .mcap file')
        path = path.parent
    if not (path / 'metadata.yaml').is_file() and not any(path.glob('*.mcap')):
        raise ValueError(f'{path} is not a rosbag2 bag: no metadata.yaml and no .mcap file')
    return path


def _storage(directory):
    """Return (the bag's MCAP file, whether it must be recovered: cut, unfinished or alone)."""
    _, mcap_path = storage_file(directory)
    damaged = not (directory / 'metadata.yaml').is_file() or not mcap_is_complete(mcap_path)
    return mcap_path, damaged


def _damaged(directory):
    """Return the MCAP file to recover (cut, unfinished or without metadata), else None."""
    mcap_path, damaged = _storage(directory)
    return mcap_path if damaged else None


def _bag_metadata(directory, verify, damaged=False):
    """Return (rosbag2 information dict, run metadata dict) of a bag directory."""
    information, custom_data = {}, None
    if (directory / 'metadata.yaml').is_file() or not damaged:
        try:
            text = (directory / 'metadata.yaml').read_text(encoding='utf-8')
            information = yaml.safe_load(text)['rosbag2_bagfile_information']
            custom_data = information.get('custom_data')
        except (OSError, UnicodeDecodeError, yaml.YAMLError, KeyError, TypeError,
                AttributeError) as error:
            if not damaged:
                raise ValueError(f'bag {directory}: unreadable metadata.yaml ({error})') \
                    from None
            information, custom_data = {}, None
    metadata = read_run_metadata(directory, custom_data)
    if verify and 'storage_sha256' in metadata:
        storage = directory / Path(metadata.get('storage_file', '')).name
        try:
            digest = file_sha256(storage)
        except OSError as error:
            raise ValueError(f'bag {directory}: storage file unreadable ({error})') from None
        if digest != metadata['storage_sha256']:
            if damaged or digest == (custom_data or {}).get(REINDEXED_KEY):
                warn('warning', f'bag {directory}: {storage.name} no longer matches the '
                     f'SHA-256 recorded in {SIDECAR_NAME} (recovered or reindexed file)')
            else:
                raise ValueError(f'bag {directory}: {storage.name} does not match the '
                                 f'SHA-256 recorded in {SIDECAR_NAME} (damaged or modified '
                                 'file)')
    return information, metadata


def recover_messages(directory, mcap_path, prog='warning'):
    """
    Scan a cut or summary-less MCAP file and say on stderr how much was recovered.

    Parameters
    ----------
    directory : Path
        Bag directory.
    mcap_path : Path
        Its storage file.
    prog : str
        Prefix of the stderr line.

    Returns
    -------
    (RecoveredMcap, dict)
        The scan, and ``{topic: [(log_time_ns, raw), ...]}`` in log-time order.

    Raises
    ------
    UnreadableInput
        If nothing is recoverable or the file is not MCAP.

    """
    recovered = scan_mcap(mcap_path)
    if not recovered.messages:
        raise UnreadableInput(f'bag {directory}: nothing recoverable ({recovered.describe()})')
    warn(prog, f'bag {directory}: {recovered.describe()}')
    by_channel = {cid: [] for cid in recovered.channels}
    for message in recovered.messages:
        if message.channel_id in by_channel:
            by_channel[message.channel_id].append((message.log_time, message.data))
    messages = {}
    for cid, items in by_channel.items():
        items.sort(key=lambda item: item[0])
        messages.setdefault(recovered.channels[cid].topic, []).extend(items)
    return recovered, messages


def _info(information):
    topics = {}
    for entry in information.get('topics_with_message_count', []):
        meta = entry['topic_metadata']
        topics[meta['name']] = {'type': meta['type'],
                                'serialization_format': meta['serialization_format'],
                                'type_description_hash': meta.get('type_description_hash'),
                                'message_count': entry['message_count']}
    return {
        'version': information.get('version'),
        'storage_identifier': information.get('storage_identifier'),
        'compression_mode': information.get('compression_mode'),
        'compression_format': information.get('compression_format'),
        'message_count': information.get('message_count'),
        'starting_time_ns': information.get('starting_time', {}).get('nanoseconds_since_epoch'),
        'duration_ns': information.get('duration', {}).get('nanoseconds'),
        'ros_distro': information.get('ros_distro'),
        'custom_data': dict(information.get('custom_data') or {}),
        'topics': topics,
    }


def _select(available, topics, required):
    """
    Map kind to topic name for the kinds present; check types and required kinds.

    ``available`` maps topic name to message type.
    """
    unknown = sorted(set(required) - set(TOPICS)) + sorted(set(topics or {}) - set(TOPICS))
    if unknown:
        raise ValueError(f'unknown topic kinds {unknown}; expected some of {sorted(TOPICS)}')
    names = {kind: (topics or {}).get(kind, TOPICS[kind][0]) for kind in TOPICS}
    selected = {}
    for kind, name in names.items():
        if name not in available:
            continue
        if available[name] != TOPICS[kind][1]:
            raise ValueError(f'topic {name} has type {available[name]}, '
                             f'expected {TOPICS[kind][1]}')
        selected[kind] = name
    missing = [names[kind] for kind in required if kind not in selected]
    if missing:
        raise ValueError(f'bag lacks required topic(s) {missing}; it has {sorted(available)}')
    return selected


# --- vectorised CDR decoding ----------------------------------------------------------------

def _decode_vectorised(kind, msgtype, raws):
    """Decode same-layout CDR messages at once; return None when they do not qualify."""
    length = len(raws[0])
    if any(len(raw) != length for raw in raws) or bytes(raws[0][:2]) != CDR_LE:
        return None
    body0 = memoryview(raws[0])[4:]
    try:
        frame_id, static_end, offsets, needed = cdr_layout(kind, body0)
    except (ValueError, struct.error, UnicodeDecodeError):
        return None
    if needed > len(body0):
        return None
    data = np.frombuffer(b''.join(raws), dtype=np.uint8).reshape(len(raws), length)
    if not (np.array_equal(data[:, :4], np.broadcast_to(data[0, :4], (len(raws), 4)))
            and np.array_equal(data[:, 12:4 + static_end],
                               np.broadcast_to(data[0, 12:4 + static_end],
                                               (len(raws), static_end - 8)))):
        return None
    columns = (4 + np.asarray(offsets)[:, None] + np.arange(8)).ravel()
    values = np.ascontiguousarray(data[:, columns]).view('<f8').astype(float)
    sec = np.ascontiguousarray(data[:, 4:8]).view('<i4')[:, 0].astype(np.int64)
    nanosec = np.ascontiguousarray(data[:, 8:12]).view('<u4')[:, 0].astype(np.int64)
    stamps = sec * NS + nanosec
    # Guard against a layout mistake: both ends must agree with full deserialization.
    for index in {0, len(raws) - 1}:
        msg = _TYPESTORE.deserialize_cdr(raws[index], msgtype)
        if (stamp_ns(msg) != stamps[index]
                or not np.array_equal(fields_from_message(kind, msg), values[index],
                                      equal_nan=True)):
            return None
    return stamps, values, frame_id


def _decode_per_message(kind, msgtype, raws):
    values = np.empty((len(raws), len(FIELDS[kind])))
    stamps = np.empty(len(raws), dtype=np.int64)
    frame_id = ''
    for index, raw in enumerate(raws):
        msg = _TYPESTORE.deserialize_cdr(raw, msgtype)
        if index == 0:
            frame_id = msg.header.frame_id
        stamps[index] = stamp_ns(msg)
        values[index] = fields_from_message(kind, msg)
    return stamps, values, frame_id


def _read_rosbags(directory, topics, required):
    """Return (selected kinds, raws, receive times) of a complete bag, read with rosbags."""
    try:
        with Reader(directory) as reader:
            available = {c.topic: c.msgtype for c in reader.connections}
            selected = _select(available, topics, required)
            connections = {c.topic: c for c in reader.connections
                           if c.topic in selected.values()}
            raws = {name: [] for name in connections}
            receive = {name: [] for name in connections}
            for connection, timestamp, raw in reader.messages(list(connections.values())):
                raws[connection.topic].append(raw)
                receive[connection.topic].append(timestamp)
    except ValueError:
        raise
    except Exception as error:  # rosbags and storage errors of a corrupt bag
        raise ValueError(f'bag {directory} cannot be read: {type(error).__name__}: {error}') \
            from None
    return selected, raws, receive


def read_bag(path, required=REQUIRED_KINDS, topics=None, verify=True):
    """
    Read a rosbag2 bag with rosbags.

    Parameters
    ----------
    path : str or Path
        Bag directory (or its ``.mcap`` file).
    required : iterable of str
        Kinds that must be present; other kinds of
        :data:`~ship_dmd_forecast.messages.TOPICS` are read when present.
    topics : dict, optional
        Topic name per kind, overriding the default names.
    verify : bool
        Check the storage file against the SHA-256 in the sidecar, when it has one.

    Returns
    -------
    BagData
        Stamps [ns], receive times [ns] and field arrays per kind, run metadata and bag info.

    Raises
    ------
    ValueError
        If the bag is missing, corrupt (including a storage file that does not match its
        recorded SHA-256) or lacks a required topic, or a topic has the wrong type or
        serialization format.

    """
    directory = _bag_dir(path)
    damaged = _damaged(directory)
    information, metadata = _bag_metadata(directory, verify, damaged is not None)
    if damaged is not None:
        recovered, messages = recover_messages(directory, damaged)
        info = _info(information or recovered_information(recovered))
        selected = _select(recovered.topics(), topics, required)
        raws = {name: [raw for _, raw in messages.get(name, [])] for name in selected.values()}
        receive = {name: [t for t, _ in messages.get(name, [])] for name in selected.values()}
    else:
        info = _info(information)
        selected, raws, receive = _read_rosbags(directory, topics, required)
    result = {}
    for kind, name in selected.items():
        msgtype = TOPICS[kind][1]
        if not raws[name]:
            if kind in required:
                raise ValueError(f'bag {directory}: required topic {name} has no messages')
            continue
        decoded = _decode_vectorised(kind, msgtype, raws[name])
        decode = 'vectorised'
        if decoded is None:
            decode = 'per-message'
            try:
                decoded = _decode_per_message(kind, msgtype, raws[name])
            except ValueError:
                raise
            except Exception as error:
                raise ValueError(f'bag {directory}: topic {name} holds undecodable '
                                 f'messages ({type(error).__name__}: {error})') from None
        stamps, values, frame_id = decoded
        result[kind] = TopicData(kind=kind, topic=name, msgtype=msgtype, fields=FIELDS[kind],
                                 stamps_ns=stamps,
                                 receive_ns=np.asarray(receive[name], dtype=np.int64),
                                 values=values, frame_id=frame_id, decode=decode)
    return BagData(path=directory, topics=result, metadata=metadata, info=info)


def _mcap_topics(directory, selected, required, rows, stamps, receive, frames):
    """Return the :class:`TopicData` by kind of messages decoded with ``mcap_ros2``."""
    result = {}
    for kind, name in selected.items():
        if not rows[name]:
            if kind in required:
                raise ValueError(f'bag {directory}: required topic {name} has no messages')
            continue
        result[kind] = TopicData(kind=kind, topic=name, msgtype=TOPICS[kind][1],
                                 fields=FIELDS[kind],
                                 stamps_ns=np.asarray(stamps[name], dtype=np.int64),
                                 receive_ns=np.asarray(receive[name], dtype=np.int64),
                                 values=np.vstack(rows[name]), frame_id=frames[name],
                                 decode='mcap_ros2')
    return result


def read_bag_mcap(path, required=REQUIRED_KINDS, topics=None, verify=True):
    """
    Read a bag with the ``mcap`` library and the ``mcap_ros2`` decoder.

    Independent of rosbags; same parameters, result and errors as :func:`read_bag`, with
    ``info`` taken from the rosbag2 metadata record inside the MCAP file and
    ``info['chunk_compression']`` the set of chunk compressions.

    Parameters
    ----------
    path : str or Path
        Bag directory (or its ``.mcap`` file).
    required : iterable of str
        Kinds that must be present.
    topics : dict, optional
        Topic name per kind, overriding the default names.
    verify : bool
        Check the storage file against the SHA-256 in the sidecar, when it has one.

    Returns
    -------
    BagData
        Stamps [ns], receive times [ns] and field arrays per kind, run metadata and bag info.

    Raises
    ------
    ValueError
        If the bag is missing, corrupt or lacks a required topic.

    """
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    directory = _bag_dir(path)
    mcap_path, damaged = _storage(directory)
    information, metadata = _bag_metadata(directory, verify, damaged)
    if damaged:
        return _read_recovered_mcap(directory, mcap_path, metadata, information, required,
                                    topics)
    try:
        with open(mcap_path, 'rb') as stream:
            reader = make_reader(stream, validate_crcs=True,
                                 decoder_factories=[DecoderFactory()])
            summary = reader.get_summary()
            if summary is None:
                raise ValueError(f'bag {directory}: MCAP file has no summary section')
            embedded = {}
            for record in reader.iter_metadata():
                if record.name == 'rosbag2':
                    embedded = yaml.safe_load(record.metadata['serialized_metadata'])
            info = _info(embedded)
            info['chunk_compression'] = sorted({c.compression
                                                for c in summary.chunk_indexes})
            info['profile'] = reader.get_header().profile
            channels = summary.channels
            available = {c.topic: summary.schemas[c.schema_id].name for c in channels.values()}
            encodings = {c.topic: c.message_encoding for c in channels.values()}
            selected = _select(available, topics, required)
            for name in selected.values():
                if encodings[name] != 'cdr':
                    raise ValueError(f'topic {name} is encoded as {encodings[name]}, not cdr')
            kinds = {name: kind for kind, name in selected.items()}
            rows = {name: [] for name in kinds}
            stamps = {name: [] for name in kinds}
            receive = {name: [] for name in kinds}
            frames = {}
            for _, channel, message, decoded in reader.iter_decoded_messages(
                    topics=list(kinds), log_time_order=False):
                name = channel.topic
                rows[name].append(fields_from_message(kinds[name], decoded))
                stamps[name].append(stamp_ns(decoded))
                receive[name].append(message.log_time)
                frames.setdefault(name, decoded.header.frame_id)
    except ValueError:
        raise
    except Exception as error:  # mcap, decompression and decoding errors of a corrupt bag
        raise ValueError(f'bag {directory} cannot be read: {type(error).__name__}: {error}') \
            from None
    topics = _mcap_topics(directory, selected, required, rows, stamps, receive, frames)
    return BagData(path=directory, topics=topics, metadata=metadata, info=info)


def _read_recovered_mcap(directory, mcap_path, metadata, information, required, topics):
    """Decode the recovered messages of a damaged bag with ``mcap_ros2`` (read_bag_mcap)."""
    from mcap_ros2.decoder import DecoderFactory

    recovered = scan_mcap(mcap_path)
    if not recovered.messages:
        raise UnreadableInput(f'bag {directory}: nothing recoverable ({recovered.describe()})')
    warn('warning', f'bag {directory}: {recovered.describe()}')
    embedded = {}
    if 'rosbag2' in recovered.metadata:
        embedded = yaml.safe_load(recovered.metadata['rosbag2']['serialized_metadata']) or {}
    info = _info(embedded or information or recovered_information(recovered))
    info['chunk_compression'] = sorted({c.record.compression for c in recovered.chunks})
    info['profile'] = recovered.header.profile
    selected = _select(recovered.topics(), topics, required)
    kinds = {name: kind for kind, name in selected.items()}
    channels = {cid: c for cid, c in recovered.channels.items() if c.topic in kinds}
    for channel in channels.values():
        if channel.message_encoding != 'cdr':
            raise ValueError(f'topic {channel.topic} is encoded as {channel.message_encoding}, '
                             'not cdr')
    factory = DecoderFactory()
    decoders = {cid: factory.decoder_for('cdr', recovered.schemas[c.schema_id])
                for cid, c in channels.items()}
    rows = {name: [] for name in kinds}
    stamps = {name: [] for name in kinds}
    receive = {name: [] for name in kinds}
    frames = {}
    try:
        for message in sorted((m for m in recovered.messages if m.channel_id in channels),
                              key=lambda m: m.log_time):
            name = channels[message.channel_id].topic
            decoded = decoders[message.channel_id](message.data)
            rows[name].append(fields_from_message(kinds[name], decoded))
            stamps[name].append(stamp_ns(decoded))
            receive[name].append(message.log_time)
            frames.setdefault(name, decoded.header.frame_id)
    except Exception as error:  # decoding errors of a corrupt message
        raise ValueError(f'bag {directory}: undecodable message ({type(error).__name__}: '
                         f'{error})') from None
    topics = _mcap_topics(directory, selected, required, rows, stamps, receive, frames)
    return BagData(path=directory, topics=topics, metadata=metadata, info=info)
