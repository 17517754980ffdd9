#!/usr/bin/env python3
# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
Forecaster under load: replay ``--rate`` 1, 10 and 60 with sensor_data and reliable input QoS.

For every (rate, QoS) one forecaster (config/kcs.yaml) and one ``record`` of its outputs run
while ``replay`` publishes ``bags/kcs_short`` (``--duration`` scaled so each run takes about
12 s of wall time). Measured from the recorded ``/diagnostics`` (last status) and the replay
count: messages published vs received (the cumulative ``messages_received`` counters of the
last status, taken after the replay ended), grid resets by reason, gaps bridged, rejected
messages, forecasts published, refit-to-publish p99 and the forecaster's CPU time
(``/proc``, its selection worker process included: ``bench_node.cpu_seconds``).
``--method`` sets the forecaster's method (default: the config's). Run under
scripts/isolated.sh (``make bench-load``)::

    scripts/isolated.sh .venv/bin/python bench/bench_load.py [--rates 1 10 60] [--method paper]
"""
import argparse
import os
from pathlib import Path
import signal
import subprocess
import sys
import tempfile
import time

from bench_node import cpu_seconds, executable

ROOT = Path(__file__).resolve().parents[1]
BAG = ROOT / 'bags' / 'kcs_short'
TOPICS = ('/ship/odometry', '/ship/propeller')


def diagnostics(bag):
    """Return (list of (receive_ns, {key: value})) of the forecaster's statuses in ``bag``."""
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.serialization import deserialize_message
    from ship_dmd_forecast.ros.record import read_messages
    out = []
    for raw in read_messages(bag, msgtype='diagnostic_msgs/msg/DiagnosticArray'):
        for status in deserialize_message(raw, DiagnosticArray).status:
            if status.name.endswith('ADMD forecast'):
                out.append({kv.key: kv.value for kv in status.values})
    return out


def run(rate, qos, wall_s, work, method=None):
    """Run one load case; return its row."""
    duration = min(120.0, wall_s * rate)
    out = work / f'rec_{rate:g}_{qos}'
    extra = ['-p', f'method:={method}'] if method else []
    fc = subprocess.Popen([executable('forecaster'), '--ros-args', '--params-file',
                           str(ROOT / 'install/ship_dmd_forecast/share/ship_dmd_forecast/'
                               'config/kcs.yaml'), '-p', f'input_qos:={qos}', *extra],
                          stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT)
    rec = subprocess.Popen([executable('record'), str(out)], stdout=subprocess.DEVNULL)
    time.sleep(3.0)
    cpu0 = cpu_seconds(fc.pid)
    start = time.monotonic()
    rep = subprocess.run([executable('replay'), str(BAG), '--rate', str(rate), '--duration',
                          str(duration), '--topics', *TOPICS, '--wait-subscribers', '10',
                          '--qos', 'reliable'], capture_output=True, text=True)
    elapsed = time.monotonic() - start
    time.sleep(2.5)
    cpu = cpu_seconds(fc.pid) - cpu0
    fc.send_signal(signal.SIGTERM)
    fc.wait(20)
    rec.send_signal(signal.SIGTERM)
    rec.wait(20)
    published = int(rep.stdout.split('published ')[1].split()[0])
    statuses = diagnostics(out)
    last = statuses[-1] if statuses else {}
    received = sum(int(v) for k, v in last.items() if k.startswith('messages_received'))
    resets = {k[6:]: int(v) for k, v in last.items() if k.startswith('reset_') and int(v)}
    rejected = {k[9:]: int(v) for k, v in last.items() if k.startswith('rejected_') and int(v)}
    return {'rate': rate, 'qos': qos, 'published': published, 'received': received,
            'dropped': max(0, published - received), 'resets': resets,
            'bridged': last.get('gaps_bridged', 'n/a'),
            'rejected': rejected, 'forecasts': last.get('forecasts_published', 'n/a'),
            'p99_ms': last.get('refit_to_publish_ms_p99', 'n/a'),
            'cpu_pct': round(100.0 * cpu / max(elapsed + 2.5, 1e-9), 1)}


def main(argv=None):
    """Run the load table and print it as Markdown."""
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--rates', type=float, nargs='+', default=[1.0, 10.0, 60.0])
    parser.add_argument('--qos', nargs='+', default=['sensor_data', 'reliable'])
    parser.add_argument('--wall', type=float, default=12.0, help='wall time per run [s]')
    parser.add_argument('--method', choices=('auto', 'paper'), default=None,
                        help="forecaster method (default: config/kcs.yaml's)")
    args = parser.parse_args(argv)
    if os.environ.get('ROS_AUTOMATIC_DISCOVERY_RANGE') != 'LOCALHOST':
        parser.error('run it through scripts/isolated.sh (make bench-load)')
    print('| rate | input QoS | published | received | dropped | grid resets | gaps bridged '
          '| rejected | forecasts | refit->publish p99 [ms] | CPU [% core] |')
    print('|---|---|---|---|---|---|---|---|---|---|---|')
    with tempfile.TemporaryDirectory() as tmp:
        for rate in args.rates:
            for qos in args.qos:
                r = run(rate, qos, args.wall, Path(tmp), args.method)
                print(f"| {r['rate']:g}x | {r['qos']} | {r['published']} | {r['received']} "
                      f"| {r['dropped']} | {r['resets'] or 0} | {r['bridged']} "
                      f"| {r['rejected'] or 0} "
                      f"| {r['forecasts']} | {r['p99_ms']} | {r['cpu_pct']} |", flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
