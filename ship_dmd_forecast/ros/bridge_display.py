# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
The ``bridge_display`` node: a live web page of the forecast for the people on the bridge.

``ros2 run ship_dmd_forecast bridge_display`` serves ``http://127.0.0.1:8087/`` (parameters
``bind`` and ``port``; ``port:=0`` takes a free port, logged at start-up). The node is a thin
rclpy shell: it turns messages into :class:`ship_dmd_forecast.display.DisplayState` calls, and
:class:`ship_dmd_forecast.display.DisplayServer` serves the page from its own threads.

Subscribed:

- the motion inputs the shown ``variables`` need (``/ship/odometry``, ``/ship/rudder``,
  ``/ship/propeller``; names are parameters), raw, read with
  :func:`ship_dmd_forecast.messages.fields_from_cdr` (sensor_data QoS, which any publisher
  matches);
- ``FORECASTER/forecast/trajectory``, ``/lower``, ``/upper`` (JointTrajectory: values by
  ``joint_names``, leads by ``time_from_start``), ``FORECASTER/encounter_period``,
  ``FORECASTER/quiescence`` (docs/quiescence.md; absent topic: the page says so), and
  ``/diagnostics`` (the status named ``NAME: ADMD forecast``, NAME the forecaster's).

Parameters: ``port`` (8087), ``bind`` (``127.0.0.1``: not reachable from elsewhere unless
asked), ``variables`` (``[roll, pitch, heave]``), ``forecaster`` (``/forecaster``),
``waves_shown`` (3 encounter waves of observations), ``stale_after_waves`` (2: a forecast
older than two encounter periods greys out), ``update_period_s`` (0.5 s between two
updates of the page), ``odometry_topic``, ``rudder_topic``, ``propeller_topic``. A bad value
or an address that cannot be bound ends the node with exit code 2 and one line on stderr.

The node spins rclpy's ``EventsExecutor``: with the 5415M inputs at rate 1 (odometry 20 Hz)
its CPU was 0.83-0.87 % of a core, against 2.00-2.33 % with the ``SingleThreadedExecutor``
(two runs each, in turn, at load 20 on two cores; docs/bridge_display.md).
"""
import math
import sys

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data, QoSProfile, ReliabilityPolicy
from ship_dmd_forecast.display import DisplayServer, DisplayState
from ship_dmd_forecast.messages import NS, stamp_ns, TOPICS
from ship_dmd_forecast.ros.node_support import decode_input, MESSAGE_TYPES, run_node
from ship_dmd_forecast.variables import KindExtractor, resolve
from std_msgs.msg import Float64
from trajectory_msgs.msg import JointTrajectory

NODE_NAME = 'bridge_display'


def _seconds(duration):
    return duration.sec + duration.nanosec / NS


def _level(status):
    """Return a DiagnosticStatus level as an int (rclpy gives one byte)."""
    level = status.level
    return level[0] if isinstance(level, (bytes, bytearray)) else int(level)


class BridgeDisplay(Node):
    """Feeds the display state from the topics and serves the page; see the module notes."""

    def __init__(self):
        """Declare the parameters, subscribe and start serving."""
        super().__init__(NODE_NAME)
        p = {name: self.declare_parameter(name, default).value for name, default in (
            ('port', 8087), ('bind', '127.0.0.1'), ('variables', ['roll', 'pitch', 'heave']),
            ('forecaster', '/forecaster'), ('waves_shown', 3.0), ('stale_after_waves', 2.0),
            ('update_period_s', 0.5), *((f'{kind}_topic', topic)
                                        for kind, (topic, _) in TOPICS.items()))}
        self.state = DisplayState(p['variables'], p['waves_shown'], p['stale_after_waves'])
        try:
            self.server = DisplayServer(self.state, p['bind'], p['port'], p['update_period_s'])
        except OSError as error:
            raise ValueError(f"cannot serve on {p['bind']}:{p['port']}: {error}") from None
        self.rejected = 0
        self._extractors = {}
        for var in resolve(p['variables']):
            self._extractors.setdefault(var.kind, []).append(var)
        for kind, variables in self._extractors.items():
            self._extractors[kind] = KindExtractor(kind, variables)
            self.create_subscription(MESSAGE_TYPES[kind], p[f'{kind}_topic'],
                                     lambda raw, kind=kind: self.on_input(kind, raw),
                                     qos_profile_sensor_data, raw=True)
        base = p['forecaster'].rstrip('/')
        self._status_name = f"{base.rsplit('/', 1)[-1]}: ADMD forecast"
        reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        for band, topic in (('forecast', 'trajectory'), ('lower', 'lower'), ('upper', 'upper')):
            self.create_subscription(JointTrajectory, f'{base}/forecast/{topic}',
                                     lambda msg, band=band: self.on_trajectory(band, msg),
                                     reliable)
        self.create_subscription(Float64, f'{base}/encounter_period',
                                 lambda msg: self.state.encounter_period(msg.data), reliable)
        self.create_subscription(DiagnosticArray, f'{base}/quiescence', self.on_quiescence,
                                 reliable)
        self.create_subscription(DiagnosticArray, '/diagnostics', self.on_diagnostics, 10)
        self.server.start()
        self.get_logger().info(f'bridge display at {self.server.url} showing '
                               f"{list(p['variables'])}")

    def on_input(self, kind, raw):
        """Add one serialized motion input to the observations."""
        try:
            stamp, fields = decode_input(kind, raw)
            extractor = self._extractors[kind]
            if extractor.check(fields) is not None:
                raise ValueError(extractor.check(fields))
        except (ValueError, AttributeError, TypeError, IndexError):
            self.rejected += 1      # the forecaster logs and counts these; the page skips them
            return
        self.state.observe(stamp / NS, dict(zip(extractor.names, extractor.one(fields))))

    def on_trajectory(self, band, msg):
        """Keep the newest forecast or one side of its band."""
        if not msg.points:
            return
        names = list(msg.joint_names)
        series = {name: [point.positions[j] for point in msg.points]
                  for j, name in enumerate(names)}
        dt = _seconds(msg.points[0].time_from_start)
        if not (dt > 0 and all(math.isfinite(x) for values in series.values() for x in values)):
            self.rejected += 1
            return
        self.state.forecast(band, stamp_ns(msg) / NS, dt, series)

    def on_quiescence(self, msg):
        """Keep the calm-window answer (docs/quiescence.md)."""
        for status in msg.status:
            if status.name == 'quiescence':
                self.state.quiescence(stamp_ns(msg) / NS, _level(status), status.message,
                                      {kv.key: kv.value for kv in status.values})

    def on_diagnostics(self, msg):
        """Keep the forecaster's health report."""
        for status in msg.status:
            if status.name == self._status_name:
                self.state.health(_level(status), status.message,
                                  {kv.key: kv.value for kv in status.values})

    def destroy_node(self):
        """Stop serving, then destroy the node."""
        self.server.close()
        super().destroy_node()


def main(args=None):
    """Serve the page until SIGINT or SIGTERM; return 0 (2 on a bad parameter)."""
    return run_node(NODE_NAME, BridgeDisplay, args, executor='events')


if __name__ == '__main__':
    sys.exit(main())
