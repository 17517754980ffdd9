# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
Record the forecaster's outputs to an MCAP bag: ``record <out> [options]``.

Subscribes to the forecast, trajectory, modes, encounter-period and diagnostics topics and
writes the serialized messages unchanged (rosbag2 version 9, MCAP storage, CDR, zstd
chunks), stamped with the node clock at receipt (bag time with ``use_sim_time`` and a
replayed ``/clock``). The bag opens in Foxglove or with ``ros2 bag`` on a Jazzy machine.

Crash safety: every ``--flush-period`` seconds (default 1) the open chunk is closed, written
with its message indexes and flushed, and ``metadata.yaml`` is rewritten with the counts so
far (:class:`ship_dmd_forecast.bagio.recovery.StreamingBagWriter`). SIGINT/SIGTERM finish
the bag (summary and footer); after ``kill -9`` at most the last flush period is lost, the
readers of this package and ``replay`` read the bag as it is, and ``reindex OUT`` adds the
summary so that any MCAP or rosbag2 reader opens it.

With ``--summary-period S`` it prints one line every S seconds of wall time: forecasts
received, history held, live skill (NRMSE for NOW = 1, 2, ... waves) beside the live
window-mean baseline's, fit and refit-to-publish latency, T_e and status, taken from the
forecaster's ``/diagnostics``; at the end, a table of the live skill against the baseline
(:func:`skill_report`).

``record --plot PNG --source BAG <recorded>`` draws, without ROS, the latest recorded forecast
whose horizon the source bag covers against the motions realised there (angles in degrees).

Usage::

    record results/outputs --summary-period 5
    record --plot results/forecast.png --source bags/5415m_short results/outputs

Exit code 0 on SIGINT/SIGTERM or after ``--duration``, 2 on a bad argument or bag.
"""
import argparse
from pathlib import Path
import shutil
import sys
import time

from diagnostic_msgs.msg import DiagnosticArray
import numpy as np
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from rclpy.utilities import remove_ros_args
from rosbags.typesys import get_typestore, Stores
from ship_dmd_forecast.bagio.recovery import StreamingBagWriter
from ship_dmd_forecast.executable import ros_session, run_main, spin
from ship_dmd_forecast.messages import NS
from ship_dmd_forecast.plot_units import axis_label, display_unit
from ship_dmd_forecast.ros.replay import message_class


#: Topics recorded by default, relative to the forecaster node, and their types.
OUTPUTS = {
    'forecast': 'std_msgs/msg/Float64MultiArray',
    'forecast/trajectory': 'trajectory_msgs/msg/JointTrajectory',
    'forecast/lower': 'trajectory_msgs/msg/JointTrajectory',
    'forecast/upper': 'trajectory_msgs/msg/JointTrajectory',
    'modes': 'std_msgs/msg/Float64MultiArray',
    'encounter_period': 'std_msgs/msg/Float64',
}
DIAGNOSTICS = ('/diagnostics', 'diagnostic_msgs/msg/DiagnosticArray')


def parse_args(argv):
    """Parse the command line (ROS arguments already removed)."""
    parser = argparse.ArgumentParser(prog='record',
                                     description=__doc__.strip().splitlines()[0])
    parser.add_argument('out', help='bag directory to write (or, with --plot, to read)')
    parser.add_argument('--also', nargs=2, action='append', default=[],
                        metavar=('TOPIC', 'TYPE'),
                        help='also record TOPIC of message TYPE, e.g. /heave_compensator/'
                             'command sensor_msgs/msg/JointState (repeatable)')
    parser.add_argument('--node', default='/forecaster',
                        help='fully qualified name of the forecaster (default /forecaster)')
    parser.add_argument('--duration', type=float, default=None, metavar='S',
                        help='stop after S seconds of wall time')
    parser.add_argument('--summary-period', type=float, default=0.0, metavar='S',
                        help='print a live summary every S seconds of wall time')
    parser.add_argument('--overwrite', action='store_true', help='replace an existing bag')
    parser.add_argument('--flush-period', type=float, default=1.0, metavar='S',
                        help='close and flush a chunk and rewrite metadata.yaml every S '
                             'seconds of wall time (default 1; at most S is lost on a crash)')
    parser.add_argument('--plot', metavar='PNG',
                        help='no recording: plot one forecast of the bag OUT into PNG')
    parser.add_argument('--source', metavar='BAG', help='with --plot: the replayed input bag')
    parser.add_argument('--variables', nargs='+', metavar='NAME',
                        help='with --plot: variables to draw (default: all)')
    args = parser.parse_args(argv)
    if args.plot and not args.source:
        parser.error('--plot needs --source')
    if not args.flush_period > 0:
        parser.error('--flush-period must be > 0')
    return args


def _per_wave(values, prefix):
    """Return the diagnostics values ``prefix_now_1``, ``prefix_now_2``, ... in order."""
    keys = [k for k in values if k.startswith(f'{prefix}_now_')]
    return [values[k] for k in sorted(keys, key=lambda k: int(k.rsplit('_', 1)[1]))]


def _history(values):
    """Return the history the last forecast rests on, in words."""
    if 'history_waves' in values:
        return f"{values['history_waves']} waves of history"
    return f"history buffer {100.0 * float(values.get('buffer_fill', 'nan')):.0f} % full"


def summary_line(elapsed_s, forecasts, status):
    """Format one live-summary line from a DiagnosticStatus (or None)."""
    if status is None:
        return f'[{elapsed_s:6.1f} s] forecasts {forecasts} | waiting for /diagnostics'
    values = {kv.key: kv.value for kv in status.values}
    skill = _per_wave(values, 'skill_nrmse')
    baseline = _per_wave(values, 'baseline_nrmse')
    level = {0: 'OK', 1: 'WARN', 2: 'ERROR'}.get(status.level[0], 'STALE')
    return (f'[{elapsed_s:6.1f} s] forecasts {forecasts} | {_history(values)} | NRMSE '
            f"NOW=1..{len(skill)} {' '.join(skill) or 'n/a'} (window mean "
            f"{' '.join(baseline) or 'n/a'}) | fit {values.get('fit_latency_ms_median', 'n/a')} ms"
            f" (p99 {values.get('fit_latency_ms_p99', 'n/a')}) | refit->publish "
            f"{values.get('refit_to_publish_ms_median', 'n/a')} ms"
            f" (p99 {values.get('refit_to_publish_ms_p99', 'n/a')})"
            f" | T_e {values.get('encounter_period_s', 'n/a')} s | {level}: {status.message}")


def skill_report(status):
    """
    Return the lines of a table: live skill against the live window-mean baseline.

    Parameters
    ----------
    status : diagnostic_msgs.msg.DiagnosticStatus or None
        The forecaster's last report (its ``skill_nrmse_now_k``, ``baseline_nrmse_now_k``
        and ``coverage_now_k`` values).

    Returns
    -------
    list of str
        Empty when nothing has been scored yet.

    """
    values = {} if status is None else {kv.key: kv.value for kv in status.values}
    skill, baseline = _per_wave(values, 'skill_nrmse'), _per_wave(values, 'baseline_nrmse')
    coverage = _per_wave(values, 'coverage') or ['n/a'] * len(skill)
    if not skill or values.get('skill_forecasts_scored', '0') == '0':
        return []
    scored = values['skill_forecasts_scored']
    lines = [f'live skill of the last forecasts ({scored} scored; the last on '
             f'{_history(values)}): NRMSE, lower is better',
             '  NOW  forecaster  window mean  forecaster / window mean  band coverage']
    for k, (ours, mean, inside) in enumerate(zip(skill, baseline, coverage), start=1):
        try:
            ratio = f'{float(ours) / float(mean):.2f}'
        except (ValueError, ZeroDivisionError):
            ratio = 'n/a'
        lines.append(f'  {k:3d}  {ours:>10}  {mean:>11}  {ratio:>24}  {inside:>13}')
    return lines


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
    flush_period_s : float
        Chunk and metadata flush period [s] (wall time).
    also : dict of str to str, optional
        More topics to record, with their message types.

    """

    def __init__(self, node, path, forecaster, flush_period_s=1.0, also=None):
        """Open the bag writer and subscribe."""
        self.node = node
        typestore = get_typestore(Stores.ROS2_JAZZY)
        self.writer = StreamingBagWriter(path, flush_period_s=flush_period_s)
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE)
        topics = {f"{forecaster.rstrip('/')}/{name}": msgtype
                  for name, msgtype in OUTPUTS.items()}
        topics[DIAGNOSTICS[0]] = DIAGNOSTICS[1]
        topics.update(also or {})
        self.counts = dict.fromkeys(topics, 0)
        self.trajectory_topic = f"{forecaster.rstrip('/')}/forecast/trajectory"
        self.status = None
        self._subscriptions = []
        for topic, msgtype in topics.items():
            channel = self.writer.add_topic(topic, msgtype, typestore=typestore)
            self._subscriptions.append(node.create_subscription(
                message_class(msgtype), topic,
                lambda raw, c=channel, t=topic: self._on_message(c, t, raw), qos, raw=True))
        self.writer.flush()

    def _on_message(self, channel, topic, raw):
        stamp = self.node.get_clock().now().nanoseconds
        self.writer.write(channel, stamp, raw)
        self.counts[topic] += 1
        if topic == DIAGNOSTICS[0]:
            msg = deserialize_message(raw, DiagnosticArray)
            for status in msg.status:
                if status.name.endswith(': ADMD forecast'):
                    self.status = status

    @property
    def forecasts(self):
        """Trajectories received so far."""
        return self.counts[self.trajectory_topic]

    def flush(self):
        """Flush the bag when the flush period has passed (call often)."""
        self.writer.maybe_flush()

    def close(self):
        """Finish the bag (writes the MCAP summary and metadata.yaml)."""
        self.writer.close()


def record(args, argv):
    """Record until shutdown or ``--duration``; return the exit code."""
    path = Path(args.out)
    if path.exists():
        if not args.overwrite:
            raise ValueError(f'{path} exists (use --overwrite)')
        shutil.rmtree(path)
    with ros_session(argv):
        node = rclpy.create_node('record')
        recorder = None
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        start = time.monotonic()
        next_summary = [start + args.summary_period]

        def tick():
            recorder.flush()
            now = time.monotonic()
            if args.summary_period > 0 and now >= next_summary[0]:
                print(summary_line(now - start, recorder.forecasts, recorder.status),
                      flush=True)
                next_summary[0] += args.summary_period

        def done():
            return args.duration is not None and time.monotonic() - start >= args.duration

        try:
            recorder = Recorder(node, path, args.node, args.flush_period, dict(args.also))
            spin(executor, until=done, on_tick=tick)
        finally:
            if recorder is not None:
                recorder.close()
                counts = ', '.join(f'{t} {c}' for t, c in recorder.counts.items())
                print(f'record: wrote {path} ({counts})', flush=True)
                if args.summary_period > 0:
                    print('\n'.join(skill_report(recorder.status)), flush=True)
            node.destroy_node()
    return 0


def read_messages(path, msgtype=None, topic_suffix=None):
    """
    Yield the raw CDR messages of a bag of one type or topic suffix, in log-time order.

    A finished bag is read with rosbags; a bag left by a killed ``record`` (no MCAP summary)
    or without ``metadata.yaml`` is read from every complete chunk.
    """
    from ship_dmd_forecast.bagio.reader import _bag_dir, _damaged, recover_messages
    directory = _bag_dir(path)
    damaged = _damaged(directory)
    if damaged is not None:
        recovered, messages = recover_messages(directory, damaged, 'record')
        types = recovered.topics()
        for name, items in messages.items():
            if (msgtype is None or types.get(name) == msgtype) and (
                    topic_suffix is None or name.endswith(topic_suffix)):
                for _, raw in items:
                    yield raw
        return
    from rosbags.rosbag2 import Reader
    with Reader(directory) as reader:
        connections = [c for c in reader.connections
                       if (msgtype is None or c.msgtype == msgtype)
                       and (topic_suffix is None or c.topic.endswith(topic_suffix))]
        if not connections:         # rosbags reads every connection when given none
            return
        for _, _, raw in reader.messages(connections=connections):
            yield bytes(raw)


def read_forecasts(path, topic_suffix='/forecast/trajectory'):
    """
    Read the recorded trajectories of a bag written by :class:`Recorder`.

    Parameters
    ----------
    path : str or path-like
        The recorded bag.
    topic_suffix : str
        Which trajectories: the forecast (default), ``'/forecast/lower'`` or
        ``'/forecast/upper'`` (its prediction interval).

    Returns
    -------
    list of (stamp_ns, names, offsets_s, values)
        One entry per forecast: stamp of its last observed sample [ns], variable names,
        ``time_from_start`` of every step [s] and the ``(steps, n)`` values.

    """
    from trajectory_msgs.msg import JointTrajectory
    out = []
    for raw in read_messages(path, msgtype='trajectory_msgs/msg/JointTrajectory',
                             topic_suffix=topic_suffix):
        msg = deserialize_message(raw, JointTrajectory)
        stamp = msg.header.stamp.sec * NS + msg.header.stamp.nanosec
        offsets = np.array([p.time_from_start.sec + p.time_from_start.nanosec / NS
                            for p in msg.points])
        values = np.array([p.positions for p in msg.points])
        out.append((stamp, list(msg.joint_names), offsets, values))
    return out


def read_encounter_period(path):
    """Return the last recorded ``encounter_period`` [s] of a bag, or None."""
    from std_msgs.msg import Float64
    value = None
    for raw in read_messages(path, topic_suffix='/encounter_period'):
        value = deserialize_message(raw, Float64).data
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
    lowers, uppers = ({stamp_ns: band for stamp_ns, _, _, band in read_forecasts(args.out, suffix)}
                      for suffix in ('/forecast/lower', '/forecast/upper'))
    _, names, offsets, _ = forecasts[-1]
    dt = offsets[0]
    period = read_encounter_period(args.out) or 32 * dt
    spw = int(round(period / dt))
    series = resample_bag(args.source, names, samples_per_wave=spw,
                          encounter_period_s=period, max_gap_s=4 * dt)
    # the latest forecast of this layout whose horizon the source covers: the longest history
    covered = [f for f in forecasts if f[1] == names and len(f[2]) == len(offsets)
               and f[0] / NS + f[2][-1] <= series.time[-1]]
    stamp, names, offsets, values = (covered or forecasts)[-1]
    t = series.time - stamp / NS
    past = (t > -4 * period) & (t <= 0)
    future = (t > 0) & (t <= offsets[-1] + 1e-9)
    show = args.variables or names
    fig, axes = plt.subplots(len(show), 1, figsize=(9, 1.6 * len(show) + 0.6), sharex=True)
    axes = np.atleast_1d(axes)
    for ax, name in zip(axes, show):
        j = names.index(name)
        scale = display_unit(name)[0]       # angles in degrees
        ax.plot(t[past] / period, scale * series.values[past, j], 'k-', lw=1,
                label='observed')
        ax.plot(t[future] / period, scale * series.values[future, j], 'k--', lw=1,
                label='realised')
        if stamp in lowers and stamp in uppers:
            ax.fill_between(offsets / period, scale * lowers[stamp][:, j],
                            scale * uppers[stamp][:, j], color='tab:orange', alpha=0.25, lw=0,
                            label='prediction band')
        ax.plot(offsets / period, scale * values[:, j], '-', color='tab:orange', lw=1.5,
                label='forecast')
        ax.set_ylabel(axis_label(name), fontsize=8)
        ax.axvline(0.0, color='0.6', lw=0.8)
    axes[0].legend(loc='upper left', fontsize=7, ncol=3)
    axes[-1].set_xlabel('time from the last observed sample [encounter periods]')
    fig.suptitle(f'forecast issued at t = {stamp / NS:.1f} s (T_e = {period:.2f} s)',
                 fontsize=9)
    fig.tight_layout()
    Path(args.plot).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.plot, dpi=110)
    print(f'record: wrote {args.plot}', flush=True)
    return 0


def _run(argv):
    options = parse_args(remove_ros_args(argv)[1:])
    if options.plot:
        return plot(options)
    return record(options, argv)


def main(args=None):
    """Record or plot; return the exit code."""
    return run_main('record', _run, args, handle_sigterm=False)


if __name__ == '__main__':
    sys.exit(main())
