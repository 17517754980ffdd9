# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
Replay a rosbag2 bag with its original relative timing: ``replay <bag> [options]``.

A stand-in for ``ros2 bag play`` where rosbag2 is not installed: rosbags reads the raw CDR
messages and rclpy publishes them unchanged (``Publisher.publish`` of serialized bytes), at
their bag receive times scaled by ``--rate``. ``--clock`` also publishes ``/clock``
(rosgraph_msgs/Clock, the bag time of the message about to be published, at most every
``--clock-period`` of bag time), so nodes with ``use_sim_time`` follow the bag. ``--loop``
starts over at the end (time then jumps back, which the forecaster handles as a reset).

Usage::

    replay bags/5415m_short --rate 20 --clock
    replay bags/kcs_short --loop --topics /ship/odometry /ship/propeller

A bag whose MCAP file is cut or unfinished (no footer), or that has no ``metadata.yaml``, is
replayed from every complete chunk (a line on stderr says how much was recovered). Topics
whose message type is not installed are skipped with a warning; a contract input topic
(``/ship/odometry``, ``/ship/rudder``, ``/ship/propeller``) of the wrong type is an error.

Exit code 0 at the end of the bag or on SIGINT/SIGTERM, 2 on a bad or unreadable bag or
argument.
"""
import argparse
import importlib
import sys
import time

import rclpy
from rclpy.duration import Duration
from rclpy.executors import ExternalShutdownException
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.utilities import remove_ros_args
from rosbags.rosbag2 import Reader, ReaderError
from rosgraph_msgs.msg import Clock
from ship_dmd_forecast.executable import ros_session, run_main, UnreadableInput
from ship_dmd_forecast.messages import NS


def message_class(msgtype):
    """
    Return the rclpy message class of a ROS type name such as ``nav_msgs/msg/Odometry``.

    Raises
    ------
    ValueError
        If the type is malformed or its Python package is not installed.

    """
    parts = msgtype.split('/')
    if len(parts) != 3:
        raise ValueError(f'malformed message type {msgtype!r}')
    package, kind, name = parts
    try:
        return getattr(importlib.import_module(f'{package}.{kind}'), name)
    except (ImportError, AttributeError):
        raise ValueError(f'message type {msgtype} is not installed') from None


def parse_args(argv):
    """Parse the command line (ROS arguments already removed)."""
    parser = argparse.ArgumentParser(prog='replay',
                                     description=__doc__.strip().splitlines()[0])
    parser.add_argument('bag', help='rosbag2 bag directory')
    parser.add_argument('--rate', type=float, default=1.0,
                        help='playback rate, > 0 (default 1: real time)')
    parser.add_argument('--loop', action='store_true', help='start over at the end')
    parser.add_argument('--clock', action='store_true', help='publish /clock from bag time')
    parser.add_argument('--clock-period', type=float, default=0.01, metavar='S',
                        help='least bag time between two /clock messages [s] (default 0.01)')
    parser.add_argument('--topics', nargs='+', metavar='TOPIC',
                        help='publish only these topics (default: all)')
    parser.add_argument('--start', type=float, default=0.0, metavar='S',
                        help='skip the first S seconds of the bag')
    parser.add_argument('--duration', type=float, default=None, metavar='S',
                        help='play only S seconds of the bag (from --start)')
    parser.add_argument('--wait-subscribers', type=float, default=0.0, metavar='S',
                        help='wait up to S seconds for every topic to have a subscriber')
    parser.add_argument('--qos', choices=('reliable', 'sensor_data'), default='reliable',
                        help='QoS of the publishers (default reliable)')
    parser.add_argument('--depth', type=int, default=100, help='publisher history depth')
    parser.add_argument('--linger', type=float, default=0.0, metavar='S',
                        help='reliable QoS: after the last message wait up to S seconds until '
                             'every subscriber has acknowledged all (a busy subscriber lags; '
                             'what it has not received is lost when replay exits)')
    args = parser.parse_args(argv)
    if not args.rate > 0:
        parser.error('--rate must be > 0')
    if not args.clock_period > 0:
        parser.error('--clock-period must be > 0')
    if args.start < 0 or (args.duration is not None and args.duration <= 0):
        parser.error('--start must be >= 0 and --duration > 0')
    return args


class BagSource:
    """
    Messages of one bag: rosbags for a finished bag, the MCAP scan for a damaged one.

    Parameters
    ----------
    bag : str
        Bag directory (or its ``.mcap`` file).

    Attributes
    ----------
    topics : dict of str to str
        Message type per topic.
    start_time : int
        First log time [ns].
    recovered : RecoveredMcap or None
        The scan, when the bag was recovered.

    """

    def __init__(self, bag):
        """Open the bag, recovering it when the MCAP is damaged."""
        from ship_dmd_forecast.bagio.reader import _bag_dir, _damaged, recover_messages
        from ship_dmd_forecast.messages import TOPICS
        directory = _bag_dir(bag)
        damaged = _damaged(directory)
        self.reader = None
        self.recovered = None
        if damaged is None:
            try:
                self.reader = Reader(directory)
                self.reader.open()
            except (ReaderError, OSError) as error:
                raise UnreadableInput(f'cannot open bag {bag}: {error}') from None
            self.topics = {c.topic: c.msgtype for c in self.reader.connections}
            self.start_time = self.reader.start_time
        else:
            self.recovered, messages = recover_messages(directory, damaged, 'replay')
            self.topics = self.recovered.topics()
            self._messages = sorted(((t, topic, raw) for topic, items in messages.items()
                                     for t, raw in items), key=lambda item: item[0])
            self.start_time = self._messages[0][0]
        for topic, msgtype in self.topics.items():
            for name, expected, *_ in TOPICS.values():
                if topic == name and msgtype != expected:
                    raise UnreadableInput(f'bag {bag}: topic {topic} has type {msgtype}, '
                                          f'expected {expected}')

    def messages(self, topics, start, stop):
        """Yield (topic, log time [ns], raw CDR) of ``topics`` in ``[start, stop)``."""
        if self.reader is not None:
            connections = [c for c in self.reader.connections if c.topic in topics]
            for connection, stamp, raw in self.reader.messages(connections=connections,
                                                               start=start, stop=stop):
                yield connection.topic, stamp, raw
            return
        for stamp, topic, raw in self._messages:
            if topic in topics and stamp >= start and (stop is None or stamp < stop):
                yield topic, stamp, raw

    def close(self):
        """Close the bag."""
        if self.reader is not None:
            self.reader.close()


class Replayer:
    """
    Publishes one bag's messages on a node, paced by the wall clock.

    Parameters
    ----------
    node : rclpy.node.Node
        Node owning the publishers.
    args : argparse.Namespace
        Parsed options of :func:`parse_args`.

    """

    def __init__(self, node, args):
        """Open the bag and create one publisher per replayed topic."""
        self.node = node
        self.args = args
        self.source = BagSource(args.bag)
        reliability = (ReliabilityPolicy.RELIABLE if args.qos == 'reliable'
                       else ReliabilityPolicy.BEST_EFFORT)
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=args.depth,
                         reliability=reliability, durability=DurabilityPolicy.VOLATILE)
        self.publishers = {}
        for topic, msgtype in self.source.topics.items():
            if args.topics and topic not in args.topics:
                continue
            try:
                cls = message_class(msgtype)
            except ValueError as error:
                if args.topics:
                    raise
                print(f'replay: skipping {topic}: {error}', file=sys.stderr, flush=True)
                continue
            self.publishers[topic] = node.create_publisher(cls, topic, qos)
        missing = sorted(set(args.topics or ()) - set(self.publishers))
        if missing:
            raise ValueError(f'bag {args.bag} has no topic(s) {missing}')
        if not self.publishers:
            raise ValueError(f'bag {args.bag} has nothing to replay')
        self.clock = node.create_publisher(Clock, '/clock', 10) if args.clock else None
        self.published = 0

    def close(self):
        """Close the bag."""
        self.source.close()

    def wait_for_subscribers(self, timeout_s):
        """Wait until every publisher has a subscriber, or ``timeout_s`` [s] passed."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline and rclpy.ok():
            if all(p.get_subscription_count() > 0 for p in self.publishers.values()):
                return True
            time.sleep(0.05)
        return False

    def wait_for_acknowledgements(self, timeout_s):
        """Wait up to ``timeout_s`` [s] until subscribers acknowledged every message."""
        deadline = time.monotonic() + timeout_s
        for publisher in self.publishers.values():
            left = Duration(nanoseconds=int(max(deadline - time.monotonic(), 0.0) * NS))
            if not publisher.wait_for_all_acked(left):
                return False
        return True

    def play_once(self):
        """Publish the bag (or its --start/--duration part) once; False if interrupted."""
        args = self.args
        begin = self.source.start_time + int(args.start * NS)
        end = None if args.duration is None else begin + int(args.duration * NS)
        wall_start = None
        bag_start = None
        last_clock = None
        clock_period = int(args.clock_period * NS)
        for topic, stamp, raw in self.source.messages(set(self.publishers), begin, end):
            if not rclpy.ok():
                return False
            if wall_start is None:
                wall_start = time.monotonic()
                bag_start = stamp
            target = wall_start + (stamp - bag_start) / NS / args.rate
            while True:
                delay = target - time.monotonic()
                if delay <= 0:
                    break
                time.sleep(min(delay, 0.1))
                if not rclpy.ok():
                    return False
            if self.clock is not None and (last_clock is None or stamp - last_clock >=
                                           clock_period or stamp < last_clock):
                msg = Clock()
                msg.clock.sec, msg.clock.nanosec = divmod(stamp, NS)
                try:
                    self.clock.publish(msg)
                except Exception:  # context shut down by a signal
                    if not rclpy.ok():
                        return False
                    raise
                last_clock = stamp
            try:
                self.publishers[topic].publish(bytes(raw))
            except Exception:  # SIGINT/SIGTERM invalidated the context between two checks
                if not rclpy.ok():
                    return False
                raise
            self.published += 1
        return True


def _run(argv):
    options = parse_args(remove_ros_args(argv)[1:])
    with ros_session(argv):
        node = rclpy.create_node('replay')
        replayer = None
        start = time.monotonic()
        try:
            replayer = Replayer(node, options)
            if options.wait_subscribers > 0 and not replayer.wait_for_subscribers(
                    options.wait_subscribers):
                node.get_logger().warning('not every topic has a subscriber; replaying anyway')
            start = time.monotonic()
            while replayer.play_once() and options.loop:
                pass
            if rclpy.ok():
                print(f'replay: published {replayer.published} messages in '
                      f'{time.monotonic() - start:.1f} s', flush=True)
                if options.linger > 0:
                    acknowledged = replayer.wait_for_acknowledgements(options.linger)
                    print(f"replay: {'all' if acknowledged else 'not all'} acknowledged after "
                          f'{time.monotonic() - start:.1f} s', flush=True)
            else:
                print(f'replay: stopped after {replayer.published} messages', flush=True)
        except (KeyboardInterrupt, ExternalShutdownException):
            if replayer is not None:
                print(f'replay: stopped after {replayer.published} messages', flush=True)
        finally:
            if replayer is not None:
                replayer.close()
            node.destroy_node()
    return 0


def main(args=None):
    """Replay a bag; return the exit code (0 at the end or on a signal, 2 on bad input)."""
    return run_main('replay', _run, args, handle_sigterm=False)


if __name__ == '__main__':
    sys.exit(main())
