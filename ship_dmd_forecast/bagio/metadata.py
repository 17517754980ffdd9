# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
The run metadata of a bag: where the writer puts it, and the one reader every caller uses.

:mod:`ship_dmd_forecast.bagio.writer` writes the run's metadata once, as JSON, to the sidecar
:data:`SIDECAR_NAME` inside the bag directory and (less the sidecar-only storage checksum)
to ``metadata.yaml`` ``custom_data`` under :data:`CUSTOM_DATA_KEY`. :func:`read_run_metadata`
reads it back (sidecar first); :func:`encounter_period` and :func:`describe` read the keys the
writer writes, and no other.
"""
import hashlib
import json

#: Name of the JSON metadata file inside every bag directory.
SIDECAR_NAME = 'ship_dmd_forecast.json'
#: ``custom_data`` key of metadata.yaml holding the same JSON text as the sidecar.
CUSTOM_DATA_KEY = 'ship_dmd_forecast.metadata'


def file_sha256(path):
    """Return the SHA-256 hex digest of a file, read in 1 MiB blocks."""
    digest = hashlib.sha256()
    with open(path, 'rb') as stream:
        for block in iter(lambda: stream.read(1 << 20), b''):
            digest.update(block)
    return digest.hexdigest()


def read_run_metadata(directory, custom_data=None):
    """
    Return a bag's run metadata: the sidecar JSON, else the ``custom_data`` JSON, else {}.

    Parameters
    ----------
    directory : pathlib.Path
        Bag directory.
    custom_data : dict, optional
        ``custom_data`` of the bag's ``metadata.yaml``, if it was read.

    Returns
    -------
    dict

    Raises
    ------
    ValueError
        If the metadata exists but cannot be read or parsed.

    """
    sidecar = directory / SIDECAR_NAME
    try:
        if sidecar.is_file():
            return json.loads(sidecar.read_text(encoding='utf-8'))
        if custom_data and CUSTOM_DATA_KEY in custom_data:
            return json.loads(custom_data[CUSTOM_DATA_KEY])
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
        raise ValueError(f'bag {directory}: unreadable run metadata ({error})') from None
    return {}


def encounter_period(metadata):
    """Return the run's mean encounter period [s] (``run.mean_encounter_period_s``) or None."""
    value = (metadata.get('run') or {}).get('mean_encounter_period_s')
    if isinstance(value, (int, float)) and not isinstance(value, bool) and value > 0:
        return float(value)
    return None


def describe(directory, metadata):
    """Return the provenance summary of a run: metadata file, run, case and noise model."""
    if not metadata:
        return {}
    source = SIDECAR_NAME if (directory / SIDECAR_NAME).is_file() else 'metadata.yaml'
    return {'file': source, 'run': metadata.get('run'), 'case': metadata.get('case'),
            'noise': metadata.get('noise')}
