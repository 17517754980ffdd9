# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
Regenerate the committed bags from code, bit for bit.

Usage: ``make_bags --out bags [--only NAME ...] [--list]`` (also
``python -m ship_dmd_forecast.bagio.make_bags``). Every bag is a pure function of the
simulator code, the seeds below and :mod:`ship_dmd_forecast.bagio.writer`: rerunning writes
byte-identical files.
"""
import argparse
from dataclasses import dataclass
import importlib
from pathlib import Path
import sys
import time

from ship_dmd_forecast.bagio.writer import MARINE_SENSOR_NOISE, write_bag

#: Simulator module of each case.
SIMULATORS = {
    '5415m': 'ship_dmd_forecast.simulation.dtmb5415m',
    'kcs': 'ship_dmd_forecast.simulation.kcs',
}


@dataclass(frozen=True)
class BagSpec:
    """
    Recipe of one committed bag.

    Attributes
    ----------
    case : str
        ``'5415m'`` or ``'kcs'``.
    duration_s : float
        Simulated duration [s].
    seed : int
        Simulator seed (wave phases and anything else random in the run).
    noise_seed : int or None
        Seed of the sensor noise; ``None`` writes the clean signals.
    description : str
        One line on what the bag is for.

    """

    case: str
    duration_s: float
    seed: int
    noise_seed: object = None
    description: str = ''


#: The committed bags. 5415M: mean encounter period about 16.4 s, so 7000 s holds more than
#: 400 encounter waves. The noisy bag is the same run as the clean one plus sensor noise
#: (:data:`~ship_dmd_forecast.bagio.writer.MARINE_SENSOR_NOISE`).
BAGS = {
    '5415m_course_keeping': BagSpec(
        '5415m', 7000.0, 5415, None,
        '5415M course keeping, irregular stern-quartering waves, clean'),
    '5415m_course_keeping_noisy': BagSpec(
        '5415m', 7000.0, 5415, 20261,
        'the same run as 5415m_course_keeping with marine sensor noise'),
    '5415m_short': BagSpec(
        '5415m', 600.0, 1541, None,
        '5415M course keeping, an independent short run (tests, demo)'),
    'kcs_turning_circle': BagSpec(
        'kcs', 600.0, 2305, None,
        'KCS model turning circle (35 deg rudder) in regular waves, several circles'),
    'kcs_short': BagSpec(
        'kcs', 120.0, 2306, None,
        'KCS model turning circle, a short independent run (tests, demo)'),
}


def simulate(spec):
    """Run the simulator of ``spec`` and return its ShipRecord."""
    module = importlib.import_module(SIMULATORS[spec.case])
    return module.simulate(duration_s=spec.duration_s, seed=spec.seed)


def bag_size(path):
    """Return the total size [bytes] of the files in bag directory ``path``."""
    return sum(item.stat().st_size for item in Path(path).iterdir() if item.is_file())


def make_bags(out, names=None, log=print):
    """
    Write the bags ``names`` (default all of :data:`BAGS`) into directory ``out``.

    Parameters
    ----------
    out : str or Path
        Output directory; each bag becomes ``out/<name>/`` (replaced if it exists).
    names : iterable of str, optional
        Bag names, keys of :data:`BAGS`.
    log : callable
        Receives one line of text per bag.

    Returns
    -------
    dict
        Metadata written per bag name.

    Raises
    ------
    ValueError
        For an unknown bag name.

    """
    names = list(BAGS) if not names else list(dict.fromkeys(names))
    unknown = [name for name in names if name not in BAGS]
    if unknown:
        raise ValueError(f'unknown bag(s) {unknown}; known: {sorted(BAGS)}')
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    records = {}
    written = {}
    for name in names:
        spec = BAGS[name]
        key = (spec.case, spec.duration_s, spec.seed)
        start = time.perf_counter()
        if key not in records:
            records = {key: simulate(spec)}  # keep one run: the noisy bag reuses it
        record = records[key]
        noise = None if spec.noise_seed is None else MARINE_SENSOR_NOISE
        metadata = write_bag(record, out / name, noise=noise,
                             seed=0 if spec.noise_seed is None else spec.noise_seed,
                             name=name, description=spec.description, overwrite=True)
        written[name] = metadata
        counts = ', '.join(f"{kind} {topic['message_count']}"
                           for kind, topic in metadata['topics'].items())
        log(f'{name}: {spec.duration_s:g} s, {counts}, '
            f'{bag_size(out / name) / 1e6:.2f} MB, {time.perf_counter() - start:.1f} s')
    return written


def main(argv=None):
    """Command-line entry point (console script ``make_bags``)."""
    parser = argparse.ArgumentParser(prog='make_bags', description=__doc__.splitlines()[0])
    parser.add_argument('--out', default='bags', help='output directory (default: bags)')
    parser.add_argument('--only', action='append', metavar='NAME', choices=sorted(BAGS),
                        help='write only this bag (repeatable)')
    parser.add_argument('--list', action='store_true', help='list the bags and exit')
    args = parser.parse_args(argv)
    if args.list:
        for name, spec in BAGS.items():
            print(f'{name}: {spec.case}, {spec.duration_s:g} s, seed {spec.seed}, '
                  f'noise seed {spec.noise_seed}: {spec.description}')
        return 0
    make_bags(args.out, args.only)
    return 0


if __name__ == '__main__':
    sys.exit(main())
