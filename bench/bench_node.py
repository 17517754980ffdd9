# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
Benchmark of the forecaster node: refit-to-publish latency and CPU share per executor.

For each executor (``single_threaded``, ``events``), in one run:

1. Latency: the 5415M bag is replayed faster than real time into a forecaster process with
   the paper's best 5415M setup (``config/5415m.yaml``). The node measures, for every refit,
   the wall time from the start of the callback of the message that completed the wave to
   the return of the forecast and trajectory ``publish`` calls; its ``/diagnostics`` report
   the median and p99 over the refits. Baseline in the same run: ADMD fit + forecast alone
   on windows of the same bag, in this process (the node's overhead is the difference).
2. CPU share at nominal rates: the 5415M bag (odometry 20 Hz, rudder 10 Hz) and the KCS bag
   (odometry 100 Hz, propeller 50 Hz, with ``config/kcs.yaml``) are replayed at rate 1 and
   the forecaster's user + system CPU time (``/proc/PID/stat``) is divided by the wall time.

Run after ``make build`` inside scripts/isolated.sh (``make bench-node``). The figures depend
on the load of the machine; the executors are compared under the same load.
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
import numpy as np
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
    """Return user + system CPU time [s] of process ``pid``."""
    with open(f'/proc/{pid}/stat', encoding='ascii') as stat:
        fields = stat.read().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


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


def start_forecaster(params, executor, log):
    """Start a forecaster process with a parameter file and an executor."""
    command = [executable('forecaster'), '--ros-args', '--params-file', config(params),
               '-p', f'executor:={executor}', '-p', 'input_qos:=reliable',
               '-p', 'qos_depth:=2000', '-p', 'diagnostics_period_s:=0.5']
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
        node = start_forecaster('5415m.yaml', executor, log)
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


def cpu_phase(probe, executor, params, bag, topics, args, logdir):
    """Replay a bag at rate 1; return the forecaster's CPU share of one core."""
    with open(logdir / f'cpu_{executor}_{params}.log', 'w') as log:
        node = start_forecaster(params, executor, log)
        player = replay(bag, 1.0, 0.0, args.nominal_duration + 5.0, topics, log)
        probe.spin_for(5.0)   # discovery, warm-up fit, first messages
        wall0, cpu0 = time.monotonic(), cpu_seconds(node.pid)
        probe.spin_for(args.nominal_duration)
        wall1, cpu1 = time.monotonic(), cpu_seconds(node.pid)
        stop(player)
        stop(node)
    return (cpu1 - cpu0) / (wall1 - wall0)


def core_baseline(args):
    """ADMD fit + forecast alone on windows of the same bag: (median, p99) [ms]."""
    from ship_dmd_forecast.admd import ADMD
    from ship_dmd_forecast.bagio.resample import resample_bag
    from ship_dmd_forecast.ros.forecaster_node import limit_blas_threads
    limit_blas_threads(1)
    series = resample_bag(args.bag_5415m, VARIABLES_5415M, 32, max_gap_s=2.0)
    length = 32 * 8 + 3
    model = ADMD(nde=2, nts=2, stabilize=True)
    times = []
    for end in range(length, min(series.values.shape[0], length + 32 * 200), 32):
        start = time.perf_counter()
        model.fit(series.values[end - length:end], series.dt)
        model.forecast(128)
        times.append(time.perf_counter() - start)
    times = np.array(times[1:]) * 1e3
    return float(np.median(times)), float(np.percentile(times, 99)), len(times)


def main(argv=None):
    """Run the benchmark and print a table."""
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--bag-5415m', default=str(ROOT / 'bags' / '5415m_course_keeping'))
    parser.add_argument('--bag-kcs', default=str(ROOT / 'bags' / 'kcs_turning_circle'))
    parser.add_argument('--fast-rate', type=float, default=60.0)
    parser.add_argument('--fast-start', type=float, default=0.0)
    parser.add_argument('--fast-duration', type=float, default=1500.0,
                        help='bag seconds replayed fast (default 1500: about 80 refits)')
    parser.add_argument('--nominal-duration', type=float, default=20.0,
                        help='wall seconds of CPU measurement per bag and executor')
    parser.add_argument('--executors', nargs='+', default=['single_threaded', 'events'])
    args = parser.parse_args(argv)
    if 'ROS_DOMAIN_ID' not in os.environ:
        print('bench_node: run it through scripts/isolated.sh (make bench-node)',
              file=sys.stderr)
        return 2
    logdir = Path(tempfile.mkdtemp(prefix='bench_node_'))
    started = time.monotonic()
    baseline = core_baseline(args)
    rclpy.init()
    probe = Probe()
    results = {}
    try:
        for executor in args.executors:
            latency = latency_phase(probe, executor, args, logdir)
            cpu_5415m = cpu_phase(probe, executor, '5415m.yaml', args.bag_5415m,
                                  ['/ship/odometry', '/ship/rudder'], args, logdir)
            cpu_kcs = cpu_phase(probe, executor, 'kcs.yaml', args.bag_kcs,
                                ['/ship/odometry', '/ship/propeller'], args, logdir)
            results[executor] = (latency, cpu_5415m, cpu_kcs)
    finally:
        probe.node.destroy_node()
        rclpy.try_shutdown()
    print(f'bench_node ({time.monotonic() - started:.0f} s, logs in {logdir})')
    print(f'baseline, ADMD(2, 2) fit + 128-step forecast alone on {baseline[2]} 5415M '
          f'windows: median {baseline[0]:.2f} ms, p99 {baseline[1]:.2f} ms')
    print(f'5415M best setup, replay at {args.fast_rate:g}x of {args.fast_duration:g} s:')
    header = (f"{'executor':16s} {'refits':>6s} {'refit->publish ms':>20s} {'fit ms':>14s}"
              f" {'resets':>6s} {'CPU 5415M':>10s} {'CPU KCS':>8s}")
    print(header)
    for executor, (latency, cpu_5415m, cpu_kcs) in results.items():
        total = '%s / %s' % latency['refit_to_publish_ms']
        fit = '%s / %s' % latency['fit_ms']
        print(f"{executor:16s} {latency['refits']:6d} {total:>20s} {fit:>14s} "
              f"{latency['resets']:6d} {100 * cpu_5415m:9.1f}% {100 * cpu_kcs:7.1f}%")
    print('(latency: median / p99 over the refits; CPU: share of one core at the nominal '
          'rates of the bags, rate 1)')
    if len(results) == 2:
        (a, ra), (b, rb) = results.items()
        for index, label in ((1, '5415M'), (2, 'KCS')):
            if rb[index] > 0:
                print(f'CPU ratio {a} / {b}, {label}: {ra[index] / rb[index]:.2f}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
