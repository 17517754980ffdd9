# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
Benchmark of the forecaster node: refit-to-publish latency and CPU share per executor.

For each executor (``single_threaded``, ``events``), in one run:

1. Latency: the 5415M bag is replayed faster than real time into a forecaster process with
   the shipped ``config/5415m.yaml`` (``method: auto``). The node measures, for every refit,
   the wall time from the start of the callback of the message that completed the wave to
   the return of the forecast, band and trajectory ``publish`` calls; its ``/diagnostics``
   report the median and p99 over the refits, and the same of the fit alone.
2. Nominal rates, per bag (5415M: odometry 20 Hz, rudder 10 Hz; KCS: odometry 100 Hz,
   propeller 50 Hz) and per method (``auto``, the shipped one, and ``paper`` as the
   baseline in the same run): the first ``history_waves + 2`` encounter waves of the bag are
   replayed fast so the history is full, then the bag goes on at rate 1 and the
   forecaster's user + system CPU time (``/proc/PID/stat``, its selection worker process
   included) over ``--nominal-duration`` seconds is divided by the wall time. The
   refit-to-publish p99 and the median fit time are read from the same process's last
   ``/diagnostics`` (over all its refits, fast phase included; with the default
   ``--warm-wall`` of 90 s the KCS history fills at rate 1, so every KCS refit is at the
   nominal rate: a faster fill lets the selection job of one wave still run at the next
   refit, which is not the nominal case); the target for
   ``auto`` on KCS is p99 <= 3x the median fit.
3. The floor of that CPU share, first: a node that only receives the KCS topics at rate 1
   (events executor, the forecaster's input QoS, callbacks that do nothing), with raw
   subscriptions (as the forecaster) and with rclpy deserializing every message.

Run after ``make build`` inside scripts/isolated.sh (``make bench-node``). The figures depend
on the load of the machine; executors and methods are compared under the same load.
"""
import argparse
import os
from pathlib import Path
import signal
import subprocess
import sys
import tempfile
import time

from ament_index_python.packages import get_package_prefix, get_package_share_directory
from diagnostic_msgs.msg import DiagnosticArray
import rclpy

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = 'ship_dmd_forecast'
VARIABLES_5415M = ['surge', 'sway', 'heave', 'roll', 'pitch', 'yaw', 'rudder']


def executable(name):
    """Return the path ``ros2 run ship_dmd_forecast NAME`` would execute."""
    return str(Path(get_package_prefix(PACKAGE)) / 'lib' / PACKAGE / name)


def config(name):
    """Return the installed parameter file ``config/NAME``."""
    return str(Path(get_package_share_directory(PACKAGE)) / 'config' / name)


def cpu_seconds(pid):
    """
    Return user + system CPU time [s] of process ``pid`` and its live descendants.

    The descendants are the forecaster's selection worker process (and the resource tracker
    of its ``multiprocessing`` context): their time is the node's too.
    """
    fields = Path(f'/proc/{pid}/stat').read_text(encoding='ascii').rsplit(')', 1)[1].split()
    total = (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')
    for task in Path(f'/proc/{pid}/task').iterdir():
        try:
            children = (task / 'children').read_text(encoding='ascii').split()
        except OSError:             # the thread or the process ended meanwhile
            continue
        for child in children:
            try:
                total += cpu_seconds(int(child))
            except OSError:
                pass
    return total


class Probe:
    """Subscribes to /diagnostics and keeps the forecaster's last status."""

    def __init__(self):
        """Create the probe node."""
        self.node = rclpy.create_node('bench_probe')
        self.status = None
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self._on, 10)

    def _on(self, msg):
        for status in msg.status:
            if status.name.endswith(': ADMD forecast'):
                self.status = {kv.key: kv.value for kv in status.values}

    def spin_while(self, proc, timeout_s):
        """Spin until ``proc`` exits or ``timeout_s`` [s] passed."""
        deadline = time.monotonic() + timeout_s
        while proc.poll() is None and time.monotonic() < deadline:
            rclpy.spin_once(self.node, timeout_sec=0.05)

    def spin_for(self, seconds):
        """Spin for ``seconds`` [s]."""
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            rclpy.spin_once(self.node, timeout_sec=0.05)


def parameters(args):
    """Return the ``-p NAME:=VALUE`` arguments of ``--param`` for every forecaster."""
    return [word for value in args.param for word in ('-p', value)]


def start_forecaster(params, executor, log, extra=()):
    """Start a forecaster process with a parameter file, an executor and extra arguments."""
    command = [executable('forecaster'), '--ros-args', '--params-file', config(params),
               '-p', f'executor:={executor}', '-p', 'input_qos:=reliable',
               '-p', 'qos_depth:=2000', '-p', 'diagnostics_period_s:=0.5', *extra]
    return subprocess.Popen(command, stdout=log, stderr=subprocess.STDOUT)


def replay(bag, rate, start, duration, topics, log):
    """Start a replay process."""
    command = [executable('replay'), str(bag), '--rate', str(rate), '--start', str(start),
               '--duration', str(duration), '--wait-subscribers', '20', '--topics', *topics]
    return subprocess.Popen(command, stdout=log, stderr=subprocess.STDOUT)


def stop(proc):
    """Stop a process with SIGTERM and return its exit code."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGTERM)
    try:
        return proc.wait(15)
    except subprocess.TimeoutExpired:
        proc.kill()
        return proc.wait()


def latency_phase(probe, executor, args, logdir):
    """Replay the 5415M bag fast; return the forecaster's latency figures."""
    with open(logdir / f'latency_{executor}.log', 'w') as log:
        node = start_forecaster('5415m.yaml', executor, log, parameters(args))
        player = replay(args.bag_5415m, args.fast_rate, args.fast_start, args.fast_duration,
                        ['/ship/odometry', '/ship/rudder'], log)
        probe.status = None
        probe.spin_while(player, args.fast_duration / args.fast_rate + 60)
        probe.spin_for(1.5)
        stop(player)
        code = stop(node)
    status = probe.status or {}
    return {
        'refits': int(status.get('forecasts_published', 0)),
        'refit_to_publish_ms': (status.get('refit_to_publish_ms_median', 'n/a'),
                                status.get('refit_to_publish_ms_p99', 'n/a')),
        'fit_ms': (status.get('fit_latency_ms_median', 'n/a'),
                   status.get('fit_latency_ms_p99', 'n/a')),
        'resets': sum(int(v) for k, v in status.items() if k.startswith('reset_')),
        'exit_code': code,
    }


def read_params(name):
    """Return the ``ros__parameters`` of the installed parameter file ``config/NAME``."""
    import yaml
    with open(config(name), encoding='utf-8') as stream:
        return yaml.safe_load(stream)['forecaster']['ros__parameters']


def nominal_phase(probe, executor, params, method, bag, topics, args, logdir):
    """Fill the history fast, then replay at rate 1; return (CPU share, last status)."""
    values = read_params(params)
    warm_s = values['encounter_period'] * (values['history_waves'] + 2)
    warm_rate = max(1.0, warm_s / args.warm_wall)
    with open(logdir / f'nominal_{executor}_{params}_{method}.log', 'w') as log:
        node = start_forecaster(params, executor, log,
                                parameters(args) + ['-p', f'method:={method}'])
        player = replay(bag, warm_rate, 0.0, warm_s, topics, log)
        probe.spin_while(player, warm_s / warm_rate + 60)
        player = replay(bag, 1.0, warm_s, args.nominal_duration + 5.0, topics, log)
        probe.spin_for(3.0)   # discovery of the second player
        wall0, cpu0 = time.monotonic(), cpu_seconds(node.pid)
        probe.spin_for(args.nominal_duration)
        wall1, cpu1 = time.monotonic(), cpu_seconds(node.pid)
        probe.spin_for(1.0)
        status = dict(probe.status or {})
        stop(player)
        stop(node)
    return (cpu1 - cpu0) / (wall1 - wall0), status


#: A node that only receives: the floor of the nominal-rate CPU share (argv: topics..., raw).
FLOOR_NODE = """
import sys
import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.experimental import EventsExecutor
from ship_dmd_forecast.executable import spin
from ship_dmd_forecast.messages import TOPICS
from ship_dmd_forecast.ros.forecaster_node import MESSAGE_TYPES, qos_profile
rclpy.init()
node = rclpy.create_node('bench_floor')
types = {topic: MESSAGE_TYPES[kind] for kind, (topic, _) in TOPICS.items()}
for topic in sys.argv[1:-1]:
    node.create_subscription(types[topic], topic, lambda msg: None,
                             qos_profile('reliable', 2000), raw=sys.argv[-1] == 'raw')
executor = EventsExecutor()
executor.add_node(node)
spin(executor, timeout_s=0.2)
"""


def floor_phase(probe, bag, topics, raw, args, logdir):
    """CPU share of :data:`FLOOR_NODE` while ``bag`` plays at rate 1 for the nominal time."""
    with open(logdir / f'floor_{"raw" if raw else "typed"}.log', 'w') as log:
        node = subprocess.Popen([sys.executable, '-c', FLOOR_NODE, *topics,
                                 'raw' if raw else 'typed'], stdout=log, stderr=subprocess.STDOUT)
        player = replay(bag, 1.0, 0.0, args.nominal_duration + 5.0, topics, log)
        probe.spin_for(3.0)
        wall0, cpu0 = time.monotonic(), cpu_seconds(node.pid)
        probe.spin_for(args.nominal_duration)
        wall1, cpu1 = time.monotonic(), cpu_seconds(node.pid)
        stop(player)
        stop(node)
    return (cpu1 - cpu0) / (wall1 - wall0)


def main(argv=None):
    """Run the benchmark and print a table."""
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--bag-5415m', default=str(ROOT / 'bags' / '5415m_course_keeping'))
    parser.add_argument('--bag-kcs', default=str(ROOT / 'bags' / 'kcs_turning_circle'))
    parser.add_argument('--fast-rate', type=float, default=60.0)
    parser.add_argument('--fast-start', type=float, default=0.0)
    parser.add_argument('--fast-duration', type=float, default=1500.0,
                        help='bag seconds replayed fast (default 1500: about 80 refits)')
    parser.add_argument('--warm-wall', type=float, default=90.0,
                        help='wall seconds to fill the history before the nominal phase '
                        '(default 90: the KCS history of 66 waves, 87 s, fills at rate 1, '
                        'so all its refits, and its p99, are at the nominal rate)')
    parser.add_argument('--nominal-duration', type=float, default=60.0,
                        help='wall seconds of CPU measurement per bag, method and executor')
    parser.add_argument('--executors', nargs='+', default=['single_threaded', 'events'])
    parser.add_argument('--methods', nargs='+', default=['auto', 'paper'])
    parser.add_argument('--bags', nargs='+', default=['5415M', 'KCS'], choices=['5415M', 'KCS'],
                        help='bags of the nominal-rate phase')
    parser.add_argument('--no-latency', action='store_true',
                        help='skip the fast-replay latency phase')
    parser.add_argument('--param', action='append', default=[], metavar='NAME:=VALUE',
                        help='a parameter of every forecaster started (repeatable), e.g. '
                        'selection_worker:=thread')
    args = parser.parse_args(argv)
    if 'ROS_DOMAIN_ID' not in os.environ:
        print('bench_node: run it through scripts/isolated.sh (make bench-node)',
              file=sys.stderr)
        return 2
    logdir = Path(tempfile.mkdtemp(prefix='bench_node_'))
    started = time.monotonic()
    rclpy.init()
    probe = Probe()
    latency, nominal = {}, []
    bags = (('5415M', '5415m.yaml', args.bag_5415m, ['/ship/odometry', '/ship/rudder']),
            ('KCS', 'kcs.yaml', args.bag_kcs, ['/ship/odometry', '/ship/propeller']))
    floors = {}
    try:
        for raw in (True, False):
            floors[raw] = floor_phase(probe, args.bag_kcs, bags[1][3], raw, args, logdir)
        for executor in args.executors:
            if not args.no_latency:
                latency[executor] = latency_phase(probe, executor, args, logdir)
            for label, params, bag, topics in bags:
                if label not in args.bags:
                    continue
                for method in args.methods:
                    share, status = nominal_phase(probe, executor, params, method, bag,
                                                  topics, args, logdir)
                    nominal.append((executor, label, method, share, status))
    finally:
        probe.node.destroy_node()
        rclpy.try_shutdown()
    print(f'bench_node ({time.monotonic() - started:.0f} s, logs in {logdir})')
    print(f'5415M shipped config, replay at {args.fast_rate:g}x of {args.fast_duration:g} s:')
    print(f"{'executor':16s} {'refits':>6s} {'refit->publish ms':>20s} {'fit ms':>14s}"
          f" {'resets':>6s}")
    for executor, row in latency.items():
        total = '%s / %s' % row['refit_to_publish_ms']
        fit = '%s / %s' % row['fit_ms']
        print(f"{executor:16s} {row['refits']:6d} {total:>20s} {fit:>14s} {row['resets']:6d}")
    print('(median / p99 over the refits)')
    print(f'\nNominal rates (history filled first, then {args.nominal_duration:g} s at '
          'rate 1):')
    print(f"{'executor':16s} {'bag':5s} {'method':6s} {'CPU % core':>10s} {'refits':>6s} "
          f"{'refit->publish ms':>17s} {'fit ms':>13s} {'p99 / median fit':>16s} "
          f"{'buffer':>6s}")
    for executor, label, method, share, status in nominal:
        p99 = status.get('refit_to_publish_ms_p99', 'n/a')
        fit = status.get('fit_latency_ms_median', 'n/a')
        try:
            ratio = f'{float(p99) / float(fit):.2f}'
        except ValueError:
            ratio = 'n/a'
        total = f"{status.get('refit_to_publish_ms_median', 'n/a')} / {p99}"
        fits = f"{fit} / {status.get('fit_latency_ms_p99', 'n/a')}"
        refits = status.get('forecasts_published', 'n/a')
        fill = status.get('buffer_fill', 'n/a')
        print(f'{executor:16s} {label:5s} {method:6s} {100 * share:10.1f} {refits:>6s} '
              f'{total:>17s} {fits:>13s} {ratio:>16s} {fill:>6s}')
    print('(median / p99 over the refits; p99 refit->publish over the median fit)')
    print(f'floor, a node that only receives the KCS topics at rate 1 (events executor): '
          f'{100 * floors[True]:.1f} % raw, {100 * floors[False]:.1f} % deserialized by rclpy')
    for executor in args.executors:
        shares = {(label, method): share for e, label, method, share, _ in nominal
                  if e == executor}
        for label in ('5415M', 'KCS'):
            if {(label, 'auto'), (label, 'paper')} <= shares.keys():
                print(f'{executor}, {label}: CPU auto / paper '
                      f"{shares[(label, 'auto')] / shares[(label, 'paper')]:.2f}")
    return 0


if __name__ == '__main__':
    sys.exit(main())
