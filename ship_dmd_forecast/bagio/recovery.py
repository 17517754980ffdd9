# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
Crash-safe writing and recovery of rosbag2 MCAP bags.

Writing: :class:`StreamingBagWriter` writes a rosbag2 (version 9, MCAP storage, CDR) bag whose
zstd chunks are closed, followed by their message indexes and flushed to the file at every
:meth:`~StreamingBagWriter.flush`, and rewrites ``metadata.yaml`` (atomically, with the
message counts written so far) at each flush. After a ``kill -9`` the directory is a rosbag2
bag whose MCAP lacks only its summary and footer, and the messages since the last flush are
lost. :meth:`~StreamingBagWriter.close` writes the summary, the ``rosbag2`` metadata record
and the footer, as rosbag2 does.

Recovery: :func:`scan_mcap` walks an MCAP file record by record without trusting its summary
or footer and keeps every complete record: schemas, channels, the messages of every chunk
that decompresses and passes its CRC, messages outside chunks and metadata records. It stops
at the first incomplete record (a cut file) and skips a damaged chunk. The readers of
:mod:`ship_dmd_forecast.bagio.reader`, ``replay`` and ``evaluate`` use it when the MCAP has no
footer or the bag no ``metadata.yaml``; ``reindex`` (:mod:`ship_dmd_forecast.bagio.reindex`)
uses it to rebuild the summary and ``metadata.yaml``.
"""
from dataclasses import dataclass, field
import io
import os
from pathlib import Path
import struct
import sys
import time
import zlib

from mcap.data_stream import ReadDataStream, RecordBuilder
from mcap.opcode import Opcode
from mcap.records import (Channel, Chunk, ChunkIndex, DataEnd, Footer, Header, Message,
                          MessageIndex, Metadata, MetadataIndex, Schema, Statistics,
                          SummaryOffset)
from ship_dmd_forecast.executable import UnreadableInput
import yaml

#: First and last 8 bytes of every MCAP file.
MAGIC = b'\x89MCAP0\r\n'

#: Library string of the MCAP files written here.
LIBRARY = 'ship_dmd_forecast'

_SUMMARY_OPCODES = (Opcode.SCHEMA, Opcode.CHANNEL, Opcode.CHUNK_INDEX, Opcode.METADATA_INDEX,
                    Opcode.STATISTICS)


def _decompress(compression, data, size):
    if compression == '':
        return bytes(data)
    if compression == 'zstd':
        import zstandard
        return zstandard.ZstdDecompressor().decompress(bytes(data), max_output_size=size)
    if compression == 'lz4':
        import lz4.frame
        return lz4.frame.decompress(bytes(data))
    raise ValueError(f'unknown chunk compression {compression!r}')


def _compress(data):
    import zstandard
    return zstandard.ZstdCompressor(level=3).compress(data)


def _records(buffer, start=0, end=None):
    """Yield (opcode, offset, body memoryview, record end) of the complete records."""
    view = memoryview(buffer)
    end = len(view) if end is None else end
    pos = start
    while pos + 9 <= end:
        opcode = view[pos]
        (length,) = struct.unpack_from('<Q', view, pos + 1)
        stop = pos + 9 + length
        if stop > end:
            return
        yield opcode, pos, view[pos + 9:stop], stop
        pos = stop


def _read(cls, body):
    return cls.read(ReadDataStream(io.BytesIO(bytes(body))))


@dataclass
class ChunkInfo:
    """
    One complete chunk found by :func:`scan_mcap`.

    Attributes
    ----------
    offset, length : int
        File offset and length of the chunk record [bytes].
    record : mcap.records.Chunk
        The chunk (compressed data included).
    index : dict of int to list of (int, int)
        Per channel, ``(log_time [ns], offset in the uncompressed chunk)`` of its messages.
    index_offsets : dict of int to int
        File offsets of the message-index records that follow the chunk.
    index_end : int
        End offset of the last of those records (the chunk's end when there are none).

    """

    offset: int
    length: int
    record: Chunk
    index: dict
    index_offsets: dict = field(default_factory=dict)
    index_end: int = 0

    @property
    def indexed(self):
        """Return whether every channel of the chunk has its message-index record."""
        return set(self.index_offsets) >= set(self.index)


@dataclass
class RecoveredMcap:
    """
    What :func:`scan_mcap` found in one MCAP file.

    Attributes
    ----------
    path : Path
        The file.
    size : int
        File size [bytes].
    header : mcap.records.Header
        The header record.
    schemas, channels : dict
        Records by id.
    messages : list of mcap.records.Message
        Every recovered message, in file order.
    metadata : dict of str to dict
        Metadata records by name.
    chunks : list of ChunkInfo
        Complete chunks.
    damaged_chunks : int
        Chunks skipped because they did not decompress or failed their CRC.
    data_end : int
        Offset after the last complete record of the data section [bytes].
    complete : bool
        The file ends with a footer and the end magic (a finished MCAP file).
    reason : str
        Why the scan stopped ('' for a complete file).

    """

    path: Path
    size: int
    header: Header
    schemas: dict = field(default_factory=dict)
    channels: dict = field(default_factory=dict)
    messages: list = field(default_factory=list)
    metadata: dict = field(default_factory=dict)
    chunks: list = field(default_factory=list)
    damaged_chunks: int = 0
    data_end: int = 0
    complete: bool = False
    reason: str = ''

    def topics(self):
        """Return {topic: message type} of the recovered channels."""
        return {c.topic: self.schemas[c.schema_id].name if c.schema_id in self.schemas else ''
                for c in self.channels.values()}

    def counts(self):
        """Return {channel id: recovered message count}."""
        counts = dict.fromkeys(self.channels, 0)
        for message in self.messages:
            counts[message.channel_id] = counts.get(message.channel_id, 0) + 1
        return counts

    def describe(self):
        """Return one line saying how much was recovered and from what."""
        fraction = 100.0 * self.data_end / self.size if self.size else 0.0
        text = (f'{self.path.name}: recovered {len(self.messages)} messages on '
                f'{len(self.channels)} topics from {len(self.chunks)} complete chunks '
                f'({self.data_end} of {self.size} bytes, {fraction:.1f} %)')
        if self.damaged_chunks:
            text += f', skipped {self.damaged_chunks} damaged chunks'
        return text + (f'; {self.reason}' if self.reason else '')


def mcap_is_complete(path):
    """Return whether the MCAP file ends with a footer and the end magic."""
    try:
        with open(path, 'rb') as stream:
            stream.seek(0, os.SEEK_END)
            size = stream.tell()
            if size < 8 + 9 + 20 + 8:
                return False
            stream.seek(size - 37)
            tail = stream.read(37)
    except OSError:
        return False
    return tail[-8:] == MAGIC and tail[0] == Opcode.FOOTER


def scan_mcap(path):
    """
    Recover every complete record of an MCAP file, ignoring its summary and footer.

    Parameters
    ----------
    path : str or Path
        The ``.mcap`` file.

    Returns
    -------
    RecoveredMcap
        Recovered records and where the scan stopped.

    Raises
    ------
    UnreadableInput
        If the file cannot be read or is not MCAP.

    """
    path = Path(path)
    try:
        buffer = path.read_bytes()
    except OSError as error:
        raise UnreadableInput(f'cannot read {path}: {error.strerror or error}') from None
    if len(buffer) < 8 or buffer[:8] != MAGIC:
        raise UnreadableInput(f'{path} is not an MCAP file (no MCAP magic)'
                              + (' (empty file)' if not buffer else ''))
    records = _records(buffer, 8)
    first = next(records, None)
    if first is None or first[0] != Opcode.HEADER:
        raise UnreadableInput(f'{path} is not a readable MCAP file (no header record)')
    result = RecoveredMcap(path=path, size=len(buffer), header=_read(Header, first[2]),
                           data_end=first[3])
    in_summary = False
    last_chunk = None
    for opcode, offset, body, stop in records:
        try:
            if opcode == Opcode.FOOTER:
                result.complete = buffer[stop:stop + 8] == MAGIC
                if not in_summary:
                    result.data_end = offset
                break
            if opcode == Opcode.DATA_END:
                in_summary = True
                result.data_end = offset
                continue
            if in_summary:
                if opcode == Opcode.SCHEMA:
                    schema = _read(Schema, body)
                    result.schemas.setdefault(schema.id, schema)
                elif opcode == Opcode.CHANNEL:
                    channel = _read(Channel, body)
                    result.channels.setdefault(channel.id, channel)
                continue
            if opcode == Opcode.SCHEMA:
                schema = _read(Schema, body)
                result.schemas[schema.id] = schema
            elif opcode == Opcode.CHANNEL:
                channel = _read(Channel, body)
                result.channels[channel.id] = channel
            elif opcode == Opcode.MESSAGE:
                result.messages.append(Message.read(
                    ReadDataStream(io.BytesIO(bytes(body))), len(body)))
                last_chunk = None
            elif opcode == Opcode.METADATA:
                record = _read(Metadata, body)
                result.metadata[record.name] = dict(record.metadata)
            elif opcode == Opcode.CHUNK:
                last_chunk = _scan_chunk(result, offset, body, stop)
            elif opcode == Opcode.MESSAGE_INDEX and last_chunk is not None:
                (channel_id,) = struct.unpack_from('<H', body, 0)
                last_chunk.index_offsets[channel_id] = offset
                last_chunk.index_end = stop
            else:
                last_chunk = None if opcode != Opcode.MESSAGE_INDEX else last_chunk
        except (ValueError, struct.error, UnicodeDecodeError, EOFError) as error:
            result.reason = f'stopped at a malformed record at byte {offset} ({error})'
            break
        result.data_end = stop
    else:
        result.reason = ('file cut inside a record' if result.data_end < len(buffer)
                         else 'no summary or footer (unfinished file)')
    if not result.complete and not result.reason:
        result.reason = 'footer without end magic'
    return result


def _scan_chunk(result, offset, body, stop):
    """Add the messages of one chunk record; return its ChunkInfo or None if damaged."""
    try:
        chunk = _read(Chunk, body)
        data = _decompress(chunk.compression, chunk.data, chunk.uncompressed_size)
        if len(data) != chunk.uncompressed_size or (
                chunk.uncompressed_crc and zlib.crc32(data) != chunk.uncompressed_crc):
            raise ValueError('chunk CRC or size mismatch')
        found, index = [], {}
        schemas, channels = {}, {}
        position = 0
        for opcode, inner, inner_body, inner_stop in _records(data):
            if opcode == Opcode.MESSAGE:
                message = Message.read(ReadDataStream(io.BytesIO(bytes(inner_body))),
                                       len(inner_body))
                found.append(message)
                index.setdefault(message.channel_id, []).append((message.log_time, inner))
            elif opcode == Opcode.SCHEMA:
                schema = _read(Schema, inner_body)
                schemas[schema.id] = schema
            elif opcode == Opcode.CHANNEL:
                channel = _read(Channel, inner_body)
                channels[channel.id] = channel
            position = inner_stop
        if position != len(data):
            raise ValueError('chunk holds a partial record')
    except Exception:  # any decompression or parse failure: the chunk is damaged
        result.damaged_chunks += 1
        return None
    result.schemas.update(schemas)
    result.channels.update(channels)
    result.messages.extend(found)
    info = ChunkInfo(offset=offset, length=stop - offset, record=chunk, index=index,
                     index_end=stop)
    result.chunks.append(info)
    return info


# --- rosbag2 metadata -------------------------------------------------------------------

def _type_hash(msgtype):
    try:
        from rosbags.typesys import get_typestore, Stores
        return get_typestore(Stores.ROS2_JAZZY).hash_rihs01(msgtype)
    except Exception:  # unknown type: rosbag2 leaves the hash empty too
        return ''


def bag_information(storage_name, topics, counts, start_ns, end_ns, custom_data=None,
                    hashes=None):
    """
    Return the ``rosbag2_bagfile_information`` dict of a one-file MCAP bag (version 9).

    Parameters
    ----------
    storage_name : str
        File name of the ``.mcap`` storage file.
    topics : list of (str, str, str)
        ``(topic, message type, serialization format)`` per topic.
    counts : list of int
        Message count per topic, same order.
    start_ns, end_ns : int or None
        First and last log time [ns] (None without messages).
    custom_data : dict, optional
        ``custom_data`` entries (strings).
    hashes : dict, optional
        RIHS01 type hash per message type (computed from the Jazzy typestore otherwise).

    """
    hashes = dict(hashes or {})
    total = int(sum(counts))
    start = int(start_ns) if total and start_ns is not None else 0
    duration = int(end_ns - start_ns) if total and end_ns is not None else 0
    return {
        'version': 9,
        'storage_identifier': 'mcap',
        'relative_file_paths': [storage_name],
        'duration': {'nanoseconds': duration},
        'starting_time': {'nanoseconds_since_epoch': start},
        'message_count': total,
        'topics_with_message_count': [
            {'topic_metadata': {'name': topic, 'type': msgtype,
                                'serialization_format': fmt or 'cdr',
                                'offered_qos_profiles': [],
                                'type_description_hash': hashes.get(msgtype)
                                or _type_hash(msgtype)},
             'message_count': int(count)}
            for (topic, msgtype, fmt), count in zip(topics, counts)],
        'compression_format': '',
        'compression_mode': '',
        'files': [{'path': storage_name,
                   'starting_time': {'nanoseconds_since_epoch': start},
                   'duration': {'nanoseconds': duration},
                   'message_count': total}],
        'custom_data': dict(custom_data) if custom_data else None,
        'ros_distro': 'jazzy',
    }


def recovered_information(recovered, custom_data=None):
    """Return the ``rosbag2_bagfile_information`` of what :func:`scan_mcap` recovered."""
    counts = recovered.counts()
    ids = sorted(recovered.channels)
    topics = []
    for cid in ids:
        channel = recovered.channels[cid]
        schema = recovered.schemas.get(channel.schema_id)
        topics.append((channel.topic, schema.name if schema else '', channel.message_encoding))
    times = [m.log_time for m in recovered.messages]
    return bag_information(recovered.path.name, topics, [counts[c] for c in ids],
                           min(times) if times else None, max(times) if times else None,
                           custom_data)


def write_metadata_yaml(directory, information):
    """Write ``metadata.yaml`` atomically (temporary file, then rename)."""
    directory = Path(directory)
    text = yaml.safe_dump({'rosbag2_bagfile_information': information},
                          default_flow_style=False, sort_keys=False)
    tmp = directory / 'metadata.yaml.tmp'
    tmp.write_text(text, encoding='utf-8')
    os.replace(tmp, directory / 'metadata.yaml')


def warn(prog, text):
    """Print one recovery line on stderr."""
    print(f'{prog}: {text}', file=sys.stderr, flush=True)


# --- summary writing (shared by the writer and reindex) ---------------------------------

def _emit(stream, record):
    builder = RecordBuilder()
    record.write(builder)
    data = builder.end()
    stream.write(data)
    return len(data)


def write_summary(stream, data_offset, schemas, channels, chunk_indexes, metadata_indexes,
                  statistics):
    """
    Write DataEnd, the summary section, the footer and the end magic at ``data_offset``.

    Parameters
    ----------
    stream : binary file
        Open for writing, positioned at ``data_offset``.
    data_offset : int
        Current offset [bytes].
    schemas, channels : iterable
        :class:`mcap.records.Schema` and :class:`mcap.records.Channel` records.
    chunk_indexes, metadata_indexes : list
        :class:`mcap.records.ChunkIndex` and :class:`mcap.records.MetadataIndex` records.
    statistics : mcap.records.Statistics
        Statistics record.

    """
    pos = data_offset + _emit(stream, DataEnd(data_section_crc=0))
    summary_start = pos
    groups = []
    for opcode, records in ((Opcode.SCHEMA, list(schemas)), (Opcode.CHANNEL, list(channels)),
                            (Opcode.CHUNK_INDEX, chunk_indexes),
                            (Opcode.METADATA_INDEX, metadata_indexes),
                            (Opcode.STATISTICS, [statistics])):
        start = pos
        for record in records:
            pos += _emit(stream, record)
        if pos > start:
            groups.append((opcode, start, pos - start))
    offsets_start = pos
    for opcode, start, length in groups:
        pos += _emit(stream, SummaryOffset(group_opcode=opcode, group_start=start,
                                           group_length=length))
    _emit(stream, Footer(summary_start=summary_start, summary_offset_start=offsets_start,
                         summary_crc=0))
    stream.write(MAGIC)


def metadata_record(information):
    """Return the ``rosbag2`` MCAP metadata record of a bag information dict."""
    text = yaml.safe_dump(information, default_flow_style=False, sort_keys=False).strip()
    return Metadata(name='rosbag2', metadata={'serialized_metadata': text})


# --- streaming writer -----------------------------------------------------------------------

class StreamingBagWriter:
    """
    Write a rosbag2 MCAP bag that is complete up to the last flush at every moment.

    Parameters
    ----------
    directory : str or Path
        Bag directory to create (must not exist).
    flush_period_s : float
        Period of :meth:`maybe_flush` [s] (wall time); <= 0 flushes at every message.
    custom_data : dict, optional
        ``custom_data`` of ``metadata.yaml`` (strings).
    fsync : bool
        Also ``fsync`` the MCAP file and metadata.yaml at each flush (survives power loss,
        not only a killed process).

    """

    def __init__(self, directory, flush_period_s=1.0, custom_data=None, fsync=True):
        """Create the directory, the MCAP header and metadata.yaml."""
        self.directory = Path(directory)
        self.directory.mkdir(parents=True, exist_ok=False)
        self.storage = self.directory / f'{self.directory.name}.mcap'
        self.flush_period_s = float(flush_period_s)
        self.custom_data = dict(custom_data or {})
        self.fsync = fsync
        self._file = open(self.storage, 'xb')
        self._file.write(MAGIC)
        self._pos = 8 + _emit(self._file, Header(profile='ros2', library=LIBRARY))
        self.topics = []          # (topic, msgtype, 'cdr') per channel id - 1
        self.counts = []
        self.hashes = {}
        self._schemas = {}
        self._schema_records = []
        self._channel_records = []
        self._chunk_indexes = []
        self._chunk = RecordBuilder()
        self._chunk_index = {}
        self._chunk_times = None
        self.start_ns = None
        self.end_ns = None
        self.flushes = 0
        self._last_flush = time.monotonic()
        self._closed = False
        self._sync()

    def add_topic(self, topic, msgtype, typestore=None):
        """
        Add a topic; return its channel id (written to the file at once).

        Parameters
        ----------
        topic : str
            Topic name.
        msgtype : str
            ROS message type such as ``std_msgs/msg/Float64``.
        typestore : rosbags typestore, optional
            Source of the message definition (Jazzy's by default).

        """
        if msgtype not in self._schemas:
            if typestore is None:
                from rosbags.typesys import get_typestore, Stores
                typestore = get_typestore(Stores.ROS2_JAZZY)
            text, _ = typestore.generate_msgdef(msgtype, ros_version=2)
            self.hashes[msgtype] = typestore.hash_rihs01(msgtype)
            schema = Schema(id=len(self._schemas) + 1, name=msgtype, encoding='ros2msg',
                            data=text.encode())
            self._schemas[msgtype] = schema
            self._schema_records.append(schema)
            self._pos += _emit(self._file, schema)
        channel = Channel(id=len(self.topics) + 1, topic=topic, message_encoding='cdr',
                          schema_id=self._schemas[msgtype].id,
                          metadata={'offered_qos_profiles': ''})
        self._channel_records.append(channel)
        self._pos += _emit(self._file, channel)
        self.topics.append((topic, msgtype, 'cdr'))
        self.counts.append(0)
        self._file.flush()
        return channel.id

    def write(self, channel_id, log_time_ns, data):
        """Append one serialized message (it reaches the file at the next flush)."""
        log_time_ns = int(log_time_ns)
        offset = self._chunk.count
        Message(channel_id=channel_id, log_time=log_time_ns, publish_time=log_time_ns,
                data=bytes(data), sequence=0).write(self._chunk)
        self._chunk_index.setdefault(channel_id, []).append((log_time_ns, offset))
        first, last = self._chunk_times or (log_time_ns, log_time_ns)
        self._chunk_times = (min(first, log_time_ns), max(last, log_time_ns))
        self.counts[channel_id - 1] += 1
        if self.start_ns is None or log_time_ns < self.start_ns:
            self.start_ns = log_time_ns
        if self.end_ns is None or log_time_ns > self.end_ns:
            self.end_ns = log_time_ns
        if self.flush_period_s <= 0:
            self.flush()

    def maybe_flush(self, now=None):
        """Flush when ``flush_period_s`` has passed since the last flush; return whether."""
        now = time.monotonic() if now is None else now
        if now - self._last_flush < self.flush_period_s:
            return False
        self.flush()
        return True

    def flush(self):
        """Close the open chunk, write its message indexes, flush and rewrite metadata."""
        self._last_flush = time.monotonic()
        if self._closed:
            return
        if self._chunk_times is not None:
            raw = self._chunk.end()
            compressed = _compress(raw)
            first, last = self._chunk_times
            chunk = Chunk(compression='zstd', data=compressed, message_start_time=first,
                          message_end_time=last, uncompressed_crc=zlib.crc32(raw),
                          uncompressed_size=len(raw))
            chunk_start = self._pos
            self._pos += _emit(self._file, chunk)
            chunk_end = self._pos
            offsets = {}
            for cid in sorted(self._chunk_index):
                offsets[cid] = self._pos
                self._pos += _emit(self._file, MessageIndex(channel_id=cid,
                                                            records=self._chunk_index[cid]))
            self._chunk_indexes.append(ChunkIndex(
                message_start_time=first, message_end_time=last, chunk_start_offset=chunk_start,
                chunk_length=chunk_end - chunk_start, message_index_offsets=offsets,
                message_index_length=self._pos - chunk_end, compression='zstd',
                compressed_size=len(compressed), uncompressed_size=len(raw)))
            self._chunk_index = {}
            self._chunk_times = None
        self.flushes += 1
        self._sync()

    def information(self):
        """Return the current ``rosbag2_bagfile_information`` dict."""
        return bag_information(self.storage.name, self.topics, self.counts, self.start_ns,
                               self.end_ns, self.custom_data, self.hashes)

    def _sync(self):
        self._file.flush()
        if self.fsync:
            os.fsync(self._file.fileno())
        write_metadata_yaml(self.directory, self.information())

    def close(self):
        """Write the last chunk, the summary and the footer; finish metadata.yaml."""
        if self._closed:
            return
        self.flush()
        information = self.information()
        metadata_start = self._pos
        self._pos += _emit(self._file, metadata_record(information))
        metadata_index = MetadataIndex(offset=metadata_start, length=self._pos - metadata_start,
                                       name='rosbag2')
        statistics = Statistics(
            message_count=sum(self.counts), schema_count=len(self._schema_records),
            channel_count=len(self._channel_records), attachment_count=0, metadata_count=1,
            chunk_count=len(self._chunk_indexes),
            message_start_time=self.start_ns or 0, message_end_time=self.end_ns or 0,
            channel_message_counts={i + 1: c for i, c in enumerate(self.counts)})
        write_summary(self._file, self._pos, self._schema_records, self._channel_records,
                      self._chunk_indexes, [metadata_index], statistics)
        self._closed = True
        self._file.flush()
        if self.fsync:
            os.fsync(self._file.fileno())
        self._file.close()
        write_metadata_yaml(self.directory, information)
