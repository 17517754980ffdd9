# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
Regenerate the committed bags from code, bit for bit.

Usage: ``make_bags --out bags [--only NAME ...] [--seed N] [--duration S] [--list]`` (also
``python -m ship_dmd_forecast.bagio.make_bags``). Every bag is a pure function of the
simulator code, the seeds below and :mod:`ship_dmd_forecast.bagio.writer`: rerunning writes
byte-identical files. ``--seed`` and ``--duration`` redraw the selected bags with another
simulator seed or length (an ensemble member or a held-out sea); the committed bags use the
defaults below.
"""
import argparse
from dataclasses import dataclass, replace
import importlib
from pathlib import Path
import sys
import time

from ship_dmd_forecast.bagio.writer import MARINE_SENSOR_NOISE, write_bag
from ship_dmd_forecast.executable import run_main
from ship_dmd_forecast.simulation.kcs import BASIN_SENSOR_NOISE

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
    options : tuple of (str, object)
        Extra keyword arguments of the case's ``simulate`` (e.g. ``('sea', 'jonswap')``).
    noise : dict or None
        Sensor noise model used with ``noise_seed``; ``None`` means
        :data:`~ship_dmd_forecast.bagio.writer.MARINE_SENSOR_NOISE`.

    """

    case: str
    duration_s: float
    seed: int
    noise_seed: object = None
    description: str = ''
    options: tuple = ()
    noise: object = None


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
    # Short-crested variant: cos-2s spreading with s = 10, Goda's (2010) value for wind
    # waves; one hour, about 220 mean encounter periods.
    '5415m_short_crested': BagSpec(
        '5415m', 3600.0, 5417, None,
        '5415M course keeping in a short-crested sea (cos-2s spreading, s = 10), clean',
        options=(('spreading_s', 10.0),)),
    'kcs_turning_circle': BagSpec(
        'kcs', 600.0, 2305, None,
        'KCS model turning circle (35 deg rudder) in regular waves, several circles'),
    'kcs_short': BagSpec(
        'kcs', 120.0, 2306, None,
        'KCS model turning circle, a short independent run (tests, demo)'),
    # Basin-like KCS runs: a 10 s approach at U0, then about 2.2 circles in 150 s, with the
    # basin instrumentation noise of simulation.kcs.BASIN_SENSOR_NOISE.
    'kcs_basin': BagSpec(
        'kcs', 150.0, 2307, 2308,
        'KCS basin-like run: approach at U0, then two circles in regular waves, with the '
        'sensor noise of a basin model', noise=BASIN_SENSOR_NOISE),
    'kcs_irregular': BagSpec(
        'kcs', 150.0, 2309, 2310,
        'KCS basin-like run in long-crested JONSWAP waves (same Hs and mean period as the '
        'regular wave), with basin sensor noise', options=(('sea', 'jonswap'),),
        noise=BASIN_SENSOR_NOISE),
}


def simulate(spec):
    """Run the simulator of ``spec`` and return its ShipRecord."""
    module = importlib.import_module(SIMULATORS[spec.case])
    return module.simulate(duration_s=spec.duration_s, seed=spec.seed, **dict(spec.options))


def bag_size(path):
    """Return the total size [bytes] of the files in bag directory ``path``."""
    return sum(item.stat().st_size for item in Path(path).iterdir() if item.is_file())


def make_bags(out, names=None, log=print, seed=None, duration_s=None):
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
    seed : int, optional
        Simulator seed replacing each selected bag's own (noise seeds are kept).
    duration_s : float, optional
        Simulated duration [s] replacing each selected bag's own.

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
        if seed is not None:
            spec = replace(spec, seed=int(seed))
        if duration_s is not None:
            spec = replace(spec, duration_s=float(duration_s))
        key = (spec.case, spec.duration_s, spec.seed, spec.options)
        start = time.perf_counter()
        if key not in records:
            records = {key: simulate(spec)}  # keep one run: the noisy bag reuses it
        record = records[key]
        noise = None if spec.noise_seed is None else (spec.noise or MARINE_SENSOR_NOISE)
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
    parser.add_argument('--seed', type=int, default=None,
                        help='simulator seed for the selected bags (default: their own)')
    parser.add_argument('--duration', type=float, default=None, metavar='S',
                        help='simulated duration [s] of the selected bags (default: their own)')
    parser.add_argument('--list', action='store_true', help='list the bags and exit')
    args = parser.parse_args(argv)
    if args.list:
        for name, spec in BAGS.items():
            print(f'{name}: {spec.case}, {spec.duration_s:g} s, seed {spec.seed}, '
                  f'noise seed {spec.noise_seed}: {spec.description}')
        return 0

    def body(_):
        make_bags(args.out, args.only, seed=args.seed, duration_s=args.duration)
        return 0
    return run_main('make_bags', body, argv)


if __name__ == '__main__':
    sys.exit(main())
