# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
Record the forecaster's outputs to an MCAP bag: ``record <out> [options]``.

Subscribes to the forecast, trajectory, modes, encounter-period and diagnostics topics and
writes the serialized messages unchanged with rosbags (rosbag2 version 9, MCAP storage,
CDR), stamped with the node clock at receipt (bag time with ``use_sim_time`` and a replayed
``/clock``). The bag opens in Foxglove or with ``ros2 bag`` on a Jazzy machine.

With ``--summary-period S`` it prints one line every S seconds of wall time: forecasts
received, live skill (NRMSE for NOW = 1, 2, ... waves), fit and refit-to-publish latency,
T_e and status, taken from the forecaster's ``/diagnostics``.

``record --plot PNG --source BAG <recorded>`` draws, without ROS, one recorded forecast
against the motions realised in the source bag.

Usage::

    record results/outputs --summary-period 5
    record --plot results/forecast.png --source bags/5415m_short results/outputs

Exit code 0 on SIGINT/SIGTERM or after ``--duration``, 2 on a bad argument.
"""
import argparse
from pathlib import Path
import shutil
import sys
import time

from diagnostic_msgs.msg import DiagnosticArray
import numpy as np
import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from rclpy.utilities import remove_ros_args
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import get_typestore, Stores
from ship_dmd_forecast.ros.replay import message_class

_NS = 1_000_000_000

#: Topics recorded by default, relative to the forecaster node, and their types.
OUTPUTS = {
    'forecast': 'std_msgs/msg/Float64MultiArray',
    'forecast/trajectory': 'trajectory_msgs/msg/JointTrajectory',
    'modes': 'std_msgs/msg/Float64MultiArray',
    'encounter_period': 'std_msgs/msg/Float64',
}
DIAGNOSTICS = ('/diagnostics', 'diagnostic_msgs/msg/DiagnosticArray')


def parse_args(argv):
    """Parse the command line (ROS arguments already removed)."""
    parser = argparse.ArgumentParser(prog='record',
                                     description=__doc__.strip().splitlines()[0])
    parser.add_argument('out', help='bag directory to write (or, with --plot, to read)')
    parser.add_argument('--node', default='/forecaster',
                        help='fully qualified name of the forecaster (default /forecaster)')
    parser.add_argument('--duration', type=float, default=None, metavar='S',
                        help='stop after S seconds of wall time')
    parser.add_argument('--summary-period', type=float, default=0.0, metavar='S',
                        help='print a live summary every S seconds of wall time')
    parser.add_argument('--overwrite', action='store_true', help='replace an existing bag')
    parser.add_argument('--plot', metavar='PNG',
                        help='no recording: plot one forecast of the bag OUT into PNG')
    parser.add_argument('--source', metavar='BAG', help='with --plot: the replayed input bag')
    parser.add_argument('--variables', nargs='+', metavar='NAME',
                        help='with --plot: variables to draw (default: all)')
    args = parser.parse_args(argv)
    if args.plot and not args.source:
        parser.error('--plot needs --source')
    return args


def summary_line(elapsed_s, forecasts, status):
    """Format one live-summary line from a DiagnosticStatus (or None)."""
    if status is None:
        return f'[{elapsed_s:6.1f} s] forecasts {forecasts} | waiting for /diagnostics'
    values = {kv.key: kv.value for kv in status.values}
    skill = [values[k] for k in sorted((k for k in values if k.startswith('skill_nrmse_now_')),
                                       key=lambda k: int(k.rsplit('_', 1)[1]))]
    level = {0: 'OK', 1: 'WARN', 2: 'ERROR'}.get(status.level[0], 'STALE')
    return (f'[{elapsed_s:6.1f} s] forecasts {forecasts} | NRMSE NOW=1..{len(skill)} '
            f"{' '.join(skill) or 'n/a'} | fit {values.get('fit_latency_ms_median', 'n/a')} ms"
            f" (p99 {values.get('fit_latency_ms_p99', 'n/a')}) | refit->publish "
            f"{values.get('refit_to_publish_ms_median', 'n/a')} ms"
            f" (p99 {values.get('refit_to_publish_ms_p99', 'n/a')})"
            f" | T_e {values.get('encounter_period_s', 'n/a')} s | {level}: {status.message}")


class Recorder:
    """
    Subscribes to the output topics and writes every message to an MCAP bag.

    Parameters
    ----------
    node : rclpy.node.Node
        Node owning the subscriptions (its clock stamps the bag).
    path : Path
        Bag directory to create.
    forecaster : str
        Fully qualified name of the forecaster node.

    """

    def __init__(self, node, path, forecaster):
        """Open the bag writer and subscribe."""
        self.node = node
        typestore = get_typestore(Stores.ROS2_JAZZY)
        self.writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
        self.writer.open()
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE)
        topics = {f"{forecaster.rstrip('/')}/{name}": msgtype
                  for name, msgtype in OUTPUTS.items()}
        topics[DIAGNOSTICS[0]] = DIAGNOSTICS[1]
        self.counts = dict.fromkeys(topics, 0)
        self.trajectory_topic = f"{forecaster.rstrip('/')}/forecast/trajectory"
        self.status = None
        self._subscriptions = []
        for topic, msgtype in topics.items():
            connection = self.writer.add_connection(topic, msgtype, typestore=typestore)
            self._subscriptions.append(node.create_subscription(
                message_class(msgtype), topic,
                lambda raw, c=connection: self._on_message(c, raw), qos, raw=True))

    def _on_message(self, connection, raw):
        stamp = self.node.get_clock().now().nanoseconds
        self.writer.write(connection, stamp, raw)
        self.counts[connection.topic] += 1
        if connection.topic == DIAGNOSTICS[0]:
            msg = deserialize_message(raw, DiagnosticArray)
            for status in msg.status:
                if status.name.endswith(': ADMD forecast'):
                    self.status = status

    @property
    def forecasts(self):
        """Trajectories received so far."""
        return self.counts[self.trajectory_topic]

    def close(self):
        """Finish the bag (writes the MCAP summary and metadata.yaml)."""
        self.writer.close()


def record(args, argv):
    """Record until shutdown or ``--duration``; return the exit code."""
    path = Path(args.out)
    if path.exists():
        if not args.overwrite:
            print(f'record: {path} exists (use --overwrite)', file=sys.stderr)
            return 2
        shutil.rmtree(path)
    rclpy.init(args=argv)
    node = rclpy.create_node('record')
    recorder = None
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    start = time.monotonic()
    next_summary = start + args.summary_period
    try:
        recorder = Recorder(node, path, args.node)
        while rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
            now = time.monotonic()
            if args.summary_period > 0 and now >= next_summary:
                print(summary_line(now - start, recorder.forecasts, recorder.status),
                      flush=True)
                next_summary += args.summary_period
            if args.duration is not None and now - start >= args.duration:
                break
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if recorder is not None:
            recorder.close()
            counts = ', '.join(f'{t} {c}' for t, c in recorder.counts.items())
            print(f'record: wrote {path} ({counts})', flush=True)
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


def read_forecasts(path):
    """
    Read the recorded trajectories of a bag written by :class:`Recorder`.

    Returns
    -------
    list of (stamp_ns, names, offsets_s, values)
        One entry per forecast: stamp of its last observed sample [ns], variable names,
        ``time_from_start`` of every step [s] and the ``(steps, n)`` forecast.

    """
    from rosbags.rosbag2 import Reader
    from trajectory_msgs.msg import JointTrajectory
    out = []
    with Reader(path) as reader:
        connections = [c for c in reader.connections
                       if c.msgtype == 'trajectory_msgs/msg/JointTrajectory']
        for _, _, raw in reader.messages(connections=connections):
            msg = deserialize_message(bytes(raw), JointTrajectory)
            stamp = msg.header.stamp.sec * _NS + msg.header.stamp.nanosec
            offsets = np.array([p.time_from_start.sec + p.time_from_start.nanosec / _NS
                                for p in msg.points])
            values = np.array([p.positions for p in msg.points])
            out.append((stamp, list(msg.joint_names), offsets, values))
    return out


def read_encounter_period(path):
    """Return the last recorded ``encounter_period`` [s] of a bag, or None."""
    from rosbags.rosbag2 import Reader
    from std_msgs.msg import Float64
    value = None
    with Reader(path) as reader:
        connections = [c for c in reader.connections if c.topic.endswith('/encounter_period')]
        for _, _, raw in reader.messages(connections=connections):
            value = deserialize_message(bytes(raw), Float64).data
    return value


def plot(args):
    """Draw one recorded forecast against the realised motions; return the exit code."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    from ship_dmd_forecast.bagio.resample import resample_bag
    forecasts = read_forecasts(args.out)
    if not forecasts:
        print(f'record: no forecast in {args.out}', file=sys.stderr)
        return 2
    stamp, names, offsets, values = forecasts[len(forecasts) // 2]
    dt = offsets[0]
    period = read_encounter_period(args.out) or 32 * dt
    spw = int(round(period / dt))
    series = resample_bag(args.source, names, samples_per_wave=spw,
                          encounter_period_s=period, max_gap_s=4 * dt)
    t = series.time - stamp / _NS
    past = (t > -4 * period) & (t <= 0)
    future = (t > 0) & (t <= offsets[-1] + 1e-9)
    show = args.variables or names
    fig, axes = plt.subplots(len(show), 1, figsize=(9, 1.6 * len(show) + 0.6), sharex=True)
    axes = np.atleast_1d(axes)
    for ax, name in zip(axes, show):
        j = names.index(name)
        ax.plot(t[past] / period, series.values[past, j], 'k-', lw=1, label='observed')
        ax.plot(t[future] / period, series.values[future, j], 'k--', lw=1, label='realised')
        ax.plot(offsets / period, values[:, j], '-', color='tab:orange', lw=1.5,
                label='ADMD forecast')
        ax.set_ylabel(name, fontsize=8)
        ax.axvline(0.0, color='0.6', lw=0.8)
    axes[0].legend(loc='upper left', fontsize=7, ncol=3)
    axes[-1].set_xlabel('time from the last observed sample [encounter periods]')
    fig.suptitle(f'forecast issued at t = {stamp / _NS:.1f} s (T_e = {period:.2f} s)',
                 fontsize=9)
    fig.tight_layout()
    Path(args.plot).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.plot, dpi=110)
    print(f'record: wrote {args.plot}', flush=True)
    return 0


def main(args=None):
    """Record or plot; return the exit code."""
    argv = sys.argv if args is None else args
    try:
        options = parse_args(remove_ros_args(argv)[1:])
    except SystemExit as error:
        return int(error.code or 0)
    if options.plot:
        return plot(options)
    return record(options, argv)


if __name__ == '__main__':
    sys.exit(main())
