# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
CPU share of the forecaster's ROS-free work: a ``ForecastEngine`` fed a whole bag as the node.

Every message of the bag is pushed in receive order into a ``ForecastEngine`` with a shipped
parameter file (``config/kcs.yaml`` by default, ``method: auto``), its selection jobs run in
the caller (``background=False``: their CPU is counted here, as the worker's is in the node),
and the calm-window report is made after every forecast, as the node does. Prints the
process CPU time over the bag's duration (the engine's share of a core at the nominal rate,
without the receiving, decoding and publishing of the node: ``bench/bench_node.py`` measures
those with the rest), the CPU per refit of ``AutoForecaster.refit`` and a checksum of the
forecasts, so that two checkouts compare (``--tree``). The modal table's share is not in it:
the engine gives modal tables a share of wall time (``modes_cpu_share``), and this loop runs
faster than the bag. ``--profile`` prints the cProfile of the loop.

Usage: ``python bench/bench_engine.py [--bag kcs_turning_circle] [--config kcs.yaml]
[--tree DIR] [--profile]``.
"""
import argparse
import cProfile
import os
import pathlib
import pstats
import sys
import time

os.environ.setdefault('OPENBLAS_NUM_THREADS', '1')
ROOT = pathlib.Path(__file__).resolve().parents[1]


def main():
    """Print the engine's CPU share, the refit's CPU per call and a forecast checksum."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--bag', default='kcs_turning_circle')
    parser.add_argument('--config', default='kcs.yaml')
    parser.add_argument('--tree', type=pathlib.Path, default=None)
    parser.add_argument('--profile', action='store_true')
    args = parser.parse_args()
    if args.tree:
        sys.path.insert(0, str(args.tree.resolve()))
    import numpy as np
    import yaml
    import ship_dmd_forecast
    from ship_dmd_forecast.auto import AutoForecaster
    from ship_dmd_forecast.bagio.reader import read_bag
    from ship_dmd_forecast.engine import ForecastEngine

    bag = read_bag(ROOT / 'bags' / args.bag)
    with open(ROOT / 'config' / args.config, encoding='utf-8') as stream:
        config = yaml.safe_load(stream)['forecaster']['ros__parameters']
    messages = sorted((int(topic.receive_ns[i]), kind, int(topic.stamps_ns[i]), topic.values[i])
                      for kind, topic in bag.topics.items() for i in range(len(topic)))
    refit_cpu = [0.0]
    refit = AutoForecaster.refit

    def timed_refit(model, snapshots, dt):
        start = time.process_time()
        try:
            return refit(model, snapshots, dt)
        finally:
            refit_cpu[0] += time.process_time() - start

    AutoForecaster.refit = timed_refit
    engine = ForecastEngine(config, background=False)
    last_values = []

    def on_forecast(result):
        last_values.append(result.values[-1].copy())
        engine.quiescence()

    def feed():
        for _, kind, stamp, fields in messages:
            engine.push(kind, stamp, fields, on_forecast)

    profile = cProfile.Profile() if args.profile else None
    start = time.process_time()
    if profile is None:
        feed()
    else:
        profile.runcall(feed)
    cpu = time.process_time() - start
    span = (messages[-1][0] - messages[0][0]) / 1e9
    count = max(1, len(last_values))
    print(f'{args.bag} with config/{args.config}, code from '
          f'{pathlib.Path(ship_dmd_forecast.__file__).parent}: engine CPU {cpu:.2f} s over '
          f'{span:.0f} s of bag = {100 * cpu / span:.2f} % of a core; refit '
          f'{1e3 * refit_cpu[0] / count:.2f} ms per forecast; {len(last_values)} forecasts, '
          f'checksum {np.sum(np.abs(last_values)):.6e}')
    if profile is not None:
        pstats.Stats(profile).sort_stats('cumulative').print_stats(30)
    return 0


if __name__ == '__main__':
    sys.exit(main())
