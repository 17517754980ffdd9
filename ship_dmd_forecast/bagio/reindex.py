# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
Rebuild the summary and ``metadata.yaml`` of a cut or unfinished MCAP bag: ``reindex BAG``.

The MCAP file is scanned record by record (:func:`ship_dmd_forecast.bagio.recovery.scan_mcap`):
every complete chunk and un-chunked record is kept byte for byte, the incomplete tail is
dropped, and a rosbag2 metadata record, the summary section (schemas, channels, chunk
indexes, statistics, summary offsets) and the footer are appended, so any MCAP reader and
``rosbags.rosbag2.Reader`` open the bag again. ``metadata.yaml`` is rewritten from what the
file holds (its ``custom_data`` kept when the old one is readable). A finished file is left
as it is and only ``metadata.yaml`` is rewritten.

A sidecar SHA-256 of the storage file no longer matches after a rewrite: the new digest is
stored in ``custom_data`` under :data:`REINDEXED_KEY` and the readers then warn instead of
refusing the bag.

Usage::

    reindex results/outputs
    reindex bags_copy/kcs_short/kcs_short.mcap

Exit code 0 when every bag was reindexed, 2 when one is unreadable (nothing recoverable, not
MCAP, no storage file).
"""
import argparse
import json
import os
from pathlib import Path
import sys

from mcap.records import ChunkIndex, MessageIndex, MetadataIndex, Statistics
from ship_dmd_forecast.bagio.metadata import file_sha256
from ship_dmd_forecast.bagio.recovery import (_emit, metadata_record, recovered_information,
                                              scan_mcap, warn, write_metadata_yaml,
                                              write_summary)
from ship_dmd_forecast.executable import run_main, UnreadableInput
import yaml

#: ``custom_data`` key holding the SHA-256 of a storage file rewritten by :func:`reindex`.
REINDEXED_KEY = 'ship_dmd_forecast.reindexed_sha256'

_SIDECAR = 'ship_dmd_forecast.json'


def storage_file(path):
    """
    Return (bag directory, ``.mcap`` file) of a bag directory or its ``.mcap`` file.

    Raises
    ------
    UnreadableInput
        If there is no (single) ``.mcap`` file.

    """
    path = Path(path)
    if path.is_file():
        if path.suffix != '.mcap':
            raise UnreadableInput(f'{path} is not an .mcap file or a bag directory')
        return path.parent, path
    if not path.is_dir():
        raise UnreadableInput(f'bag {path} does not exist')
    files = sorted(path.glob('*.mcap'))
    unreadable = ''
    try:
        listed = yaml.safe_load((path / 'metadata.yaml').read_text(encoding='utf-8'))
        names = listed['rosbag2_bagfile_information']['relative_file_paths']
        wanted = [path / Path(n).name for n in names if str(n).endswith('.mcap')]
        if len(wanted) == 1 and wanted[0].is_file():
            return path, wanted[0]
    except Exception as error:  # no or unreadable metadata.yaml: use the directory listing
        if (path / 'metadata.yaml').is_file():
            unreadable = f' (and its metadata.yaml is unreadable: {type(error).__name__})'
    if len(files) != 1:
        raise UnreadableInput(f'bag {path}: expected one .mcap storage file, found '
                              f'{[f.name for f in files]}{unreadable}')
    return path, files[0]


def old_custom_data(directory, recovered=None):
    """Return the ``custom_data`` of metadata.yaml, else of the embedded rosbag2 record."""
    try:
        text = (Path(directory) / 'metadata.yaml').read_text(encoding='utf-8')
        custom = yaml.safe_load(text)['rosbag2_bagfile_information'].get('custom_data')
        if custom:
            return dict(custom)
    except Exception:  # missing or unreadable
        pass
    if recovered is not None and 'rosbag2' in recovered.metadata:
        try:
            embedded = yaml.safe_load(recovered.metadata['rosbag2']['serialized_metadata'])
            return dict(embedded.get('custom_data') or {})
        except Exception:  # unreadable embedded metadata
            pass
    return {}


def _rewrite(recovered, information):
    """Write a finished copy of the recovered MCAP next to it, then replace it."""
    chunks = recovered.chunks
    cut = recovered.data_end
    missing = None
    if chunks and not chunks[-1].indexed and chunks[-1].index_end == cut:
        missing = chunks[-1]
        cut = missing.offset + missing.length
    tmp = recovered.path.with_name(recovered.path.name + '.reindex.tmp')
    with open(recovered.path, 'rb') as source, open(tmp, 'wb') as out:
        remaining = cut
        while remaining > 0:
            block = source.read(min(remaining, 1 << 20))
            if not block:
                break
            out.write(block)
            remaining -= len(block)
        pos = cut
        if missing is not None:
            missing.index_offsets = {}
            for cid in sorted(missing.index):
                missing.index_offsets[cid] = pos
                pos += _emit(out, MessageIndex(channel_id=cid, records=missing.index[cid]))
            missing.index_end = pos
        metadata_start = pos
        pos += _emit(out, metadata_record(information))
        metadata_index = MetadataIndex(offset=metadata_start, length=pos - metadata_start,
                                       name='rosbag2')
        indexes = []
        for info in chunks:
            chunk = info.record
            end = info.offset + info.length
            indexes.append(ChunkIndex(
                message_start_time=chunk.message_start_time,
                message_end_time=chunk.message_end_time, chunk_start_offset=info.offset,
                chunk_length=info.length, message_index_offsets=dict(info.index_offsets),
                message_index_length=max(info.index_end - end, 0),
                compression=chunk.compression, compressed_size=len(chunk.data),
                uncompressed_size=chunk.uncompressed_size))
        counts = recovered.counts()
        times = [m.log_time for m in recovered.messages]
        statistics = Statistics(
            message_count=len(recovered.messages), schema_count=len(recovered.schemas),
            channel_count=len(recovered.channels), attachment_count=0, metadata_count=1,
            chunk_count=len(chunks), message_start_time=min(times) if times else 0,
            message_end_time=max(times) if times else 0, channel_message_counts=counts)
        write_summary(out, pos, [recovered.schemas[k] for k in sorted(recovered.schemas)],
                      [recovered.channels[k] for k in sorted(recovered.channels)], indexes,
                      [metadata_index], statistics)
    os.replace(tmp, recovered.path)


def reindex(path, prog='reindex'):
    """
    Rebuild the MCAP summary (when missing) and ``metadata.yaml`` of one bag.

    Parameters
    ----------
    path : str or Path
        Bag directory or its ``.mcap`` file.
    prog : str
        Prefix of the lines printed on stderr.

    Returns
    -------
    RecoveredMcap
        What the scan recovered (before the rewrite).

    Raises
    ------
    UnreadableInput
        If the file is not MCAP or holds no channel.

    """
    directory, mcap_path = storage_file(path)
    recovered = scan_mcap(mcap_path)
    if not recovered.channels:
        raise UnreadableInput(f'{mcap_path}: nothing recoverable ({recovered.describe()})')
    custom = old_custom_data(directory, recovered)
    if not recovered.complete:
        warn(prog, recovered.describe())
        custom.pop(REINDEXED_KEY, None)
        information = recovered_information(recovered, custom)
        _rewrite(recovered, information)
        digest = file_sha256(mcap_path)
        sidecar = directory / _SIDECAR
        try:
            recorded = json.loads(sidecar.read_text(encoding='utf-8')).get('storage_sha256')
        except (OSError, ValueError, AttributeError):
            recorded = None
        if recorded and recorded != digest:
            warn(prog, f'{mcap_path.name} was rewritten: it no longer matches the SHA-256 '
                       f'in {_SIDECAR} (new digest stored in metadata.yaml custom_data '
                       f'{REINDEXED_KEY})')
            custom[REINDEXED_KEY] = digest
    information = recovered_information(recovered, custom)
    write_metadata_yaml(directory, information)
    return recovered


def _run(argv):
    parser = argparse.ArgumentParser(prog='reindex',
                                     description=__doc__.strip().splitlines()[0])
    parser.add_argument('bags', nargs='+', metavar='BAG',
                        help='bag directory or .mcap file')
    args = parser.parse_args(argv[1:])
    for bag in args.bags:
        recovered = reindex(bag)
        state = 'finished file, metadata.yaml rewritten' if recovered.complete else \
            'summary and metadata.yaml rebuilt'
        print(f'reindex: {bag}: {len(recovered.messages)} messages, '
              f'{len(recovered.chunks)} chunks ({state})', flush=True)
    return 0


def main(args=None):
    """Reindex the bags on the command line; return the exit code."""
    return run_main('reindex', _run, args)


if __name__ == '__main__':
    sys.exit(main())
