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

Exit code 0 at the end of the bag or on SIGINT/SIGTERM, 2 on a bad bag or argument.
"""
import argparse
import importlib
import sys
import time

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.utilities import remove_ros_args
from rosbags.rosbag2 import Reader, ReaderError
from rosgraph_msgs.msg import Clock

_NS = 1_000_000_000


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
    args = parser.parse_args(argv)
    if not args.rate > 0:
        parser.error('--rate must be > 0')
    if not args.clock_period > 0:
        parser.error('--clock-period must be > 0')
    if args.start < 0 or (args.duration is not None and args.duration <= 0):
        parser.error('--start must be >= 0 and --duration > 0')
    return args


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
        try:
            self.reader = Reader(args.bag)
            self.reader.open()
        except (ReaderError, OSError) as error:
            raise ValueError(f'cannot open bag {args.bag}: {error}') from None
        reliability = (ReliabilityPolicy.RELIABLE if args.qos == 'reliable'
                       else ReliabilityPolicy.BEST_EFFORT)
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=args.depth,
                         reliability=reliability, durability=DurabilityPolicy.VOLATILE)
        self.connections = []
        self.publishers = {}
        for connection in self.reader.connections:
            if args.topics and connection.topic not in args.topics:
                continue
            if connection.topic not in self.publishers:
                cls = message_class(connection.msgtype)
                self.publishers[connection.topic] = node.create_publisher(
                    cls, connection.topic, qos)
            self.connections.append(connection)
        missing = sorted(set(args.topics or ()) - set(self.publishers))
        if missing:
            raise ValueError(f'bag {args.bag} has no topic(s) {missing}')
        if not self.connections:
            raise ValueError(f'bag {args.bag} has nothing to replay')
        self.clock = node.create_publisher(Clock, '/clock', 10) if args.clock else None
        self.published = 0

    def close(self):
        """Close the bag."""
        self.reader.close()

    def wait_for_subscribers(self, timeout_s):
        """Wait until every publisher has a subscriber, or ``timeout_s`` [s] passed."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline and rclpy.ok():
            if all(p.get_subscription_count() > 0 for p in self.publishers.values()):
                return True
            time.sleep(0.05)
        return False

    def play_once(self):
        """Publish the bag (or its --start/--duration part) once; False if interrupted."""
        args = self.args
        begin = self.reader.start_time + int(args.start * _NS)
        end = None if args.duration is None else begin + int(args.duration * _NS)
        wall_start = None
        bag_start = None
        last_clock = None
        clock_period = int(args.clock_period * _NS)
        for connection, stamp, raw in self.reader.messages(connections=self.connections,
                                                           start=begin, stop=end):
            if not rclpy.ok():
                return False
            if wall_start is None:
                wall_start = time.monotonic()
                bag_start = stamp
            target = wall_start + (stamp - bag_start) / _NS / args.rate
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
                msg.clock.sec, msg.clock.nanosec = divmod(stamp, _NS)
                self.clock.publish(msg)
                last_clock = stamp
            self.publishers[connection.topic].publish(bytes(raw))
            self.published += 1
        return True


def main(args=None):
    """Replay a bag; return the exit code."""
    argv = sys.argv if args is None else args
    try:
        options = parse_args(remove_ros_args(argv)[1:])
    except SystemExit as error:
        return int(error.code or 0)
    rclpy.init(args=argv)
    node = rclpy.create_node('replay')
    replayer = None
    code = 0
    try:
        replayer = Replayer(node, options)
        if options.wait_subscribers > 0 and not replayer.wait_for_subscribers(
                options.wait_subscribers):
            node.get_logger().warning('not every topic has a subscriber; replaying anyway')
        start = time.monotonic()
        while replayer.play_once() and options.loop:
            pass
        print(f'replay: published {replayer.published} messages in '
              f'{time.monotonic() - start:.1f} s', flush=True)
    except (KeyboardInterrupt, ExternalShutdownException):
        if replayer is not None:
            print(f'replay: stopped after {replayer.published} messages', flush=True)
    except ValueError as error:
        print(f'replay: {error}', file=sys.stderr)
        code = 2
    finally:
        if replayer is not None:
            replayer.close()
        node.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == '__main__':
    sys.exit(main())
