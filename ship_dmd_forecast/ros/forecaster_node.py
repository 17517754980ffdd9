# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
The ``forecaster`` node: real-time ADMD forecasts of ship motions in waves.

A thin rclpy lifecycle shell over the ROS-free :class:`ship_dmd_forecast.engine.ForecastEngine`:
every input message goes to :meth:`ForecastEngine.push` in arrival order; when a wave of
grid rows is complete and the window is full, the engine refits and the node publishes the
result. Its parameters are the contract of :mod:`ship_dmd_forecast.config`, declared with
their descriptors and validated through it.

Lifecycle (managed node, ``rclpy.lifecycle``)
---------------------------------------------
``configure`` validates the parameters, builds the engine, warms it up and creates the
publishers; ``activate`` subscribes and publishes; ``deactivate`` unsubscribes and stops
publishing but keeps the engine and its buffer (inputs resuming after more than
``max_gap_s`` reset the grid, and it says so); ``cleanup`` and ``shutdown`` drop both. With
``autostart`` (default true) the node configures and activates itself at start-up;
``autostart:=false`` waits for ``/forecaster/change_state``.

Topics (the forecast contract)
------------------------------
Subscribed (names are parameters; input QoS ``sensor_data`` by default), only the kinds the
configured variables need: ``/ship/odometry`` nav_msgs/Odometry, ``/ship/rudder``
sensor_msgs/JointState (joint ``rudder``), ``/ship/propeller`` geometry_msgs/WrenchStamped.
They are subscribed raw (:func:`~ship_dmd_forecast.messages.fields_from_cdr` reads the
fields from the CDR), and a message stamped below :meth:`ForecastEngine.refit_bound_ns` is
queued and offered with the next ones (at :data:`INPUT_BATCH` messages, a message that may
complete the refit, a diagnostics report, a parameter change or deactivation): the same
results as one push per message, for less CPU (docs/decisions/node-input-queue.md).

Published at every refit (reliable QoS by default); ``~/forecast``, its trajectory and its
band also every ``reissue_rows`` grid rows between refits (``method: auto``: the forecast
issued again from the newest row with the refit's models):

- ``~/forecast`` std_msgs/Float64MultiArray, ``steps x variables`` row-major, layout dims
  ``step`` (size ``now * samples_per_wave``) and ``variable`` (size n), SI units.
- ``~/forecast/trajectory`` trajectory_msgs/JointTrajectory: ``header.stamp`` = stamp of the
  last observed grid sample, ``joint_names`` = variable names, one point per step with
  ``positions`` and ``time_from_start = (k + 1) dt``.
- ``~/forecast/lower`` and ``~/forecast/upper``: the same layout and timing, the prediction
  interval at ``interval_level`` (``method: auto``; not published while the backtests are
  too few for the level).
- ``~/modes`` std_msgs/Float64MultiArray ``modes x 3``: frequency [rad/s], growth rate
  [1/s], participation; dims ``mode`` and ``quantity``; sorted by frequency, conjugate
  pairs merged.
- ``~/encounter_period`` std_msgs/Float64: the encounter period in use [s].
- ``~/quiescence`` diagnostic_msgs/DiagnosticArray: the calm-window probabilities of the
  ``quiescence_*`` limits, go / amber / no-go as the level (layout in docs/quiescence.md).

Every ``diagnostics_period_s`` (steady clock, while active): ``/diagnostics``, one status
(OK / WARN / ERROR, the reasons) with the pairs of :class:`ship_dmd_forecast.health.HealthReport`;
``refit_to_publish`` runs from the start of the callback of the message that completed the
wave to the return of the trajectory and forecast ``publish`` calls (the modal table follows).

Faults
------
Rejected messages (NaN/inf, absurd values, duplicate or out-of-order stamps, malformed) and
grid resets (jump back in time, gap over ``max_gap_s``, overflow) are counted in
``/diagnostics`` and logged once per kind, then at most every 30 s; nothing built on a gap
or holding a non-finite value is published; the node warms up again on its own. A silent
input (none for ``stale_timeout_s`` of wall time) is reported as stale.
"""
import array
import sys
import time

from builtin_interfaces.msg import Duration, Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
import numpy as np
from rclpy.clock import Clock, ClockType
from rclpy.lifecycle import TransitionCallbackReturn
from ship_dmd_forecast.blas import limit_blas_threads
from ship_dmd_forecast.config import SCHEMA, validate
from ship_dmd_forecast.engine import ForecastEngine
from ship_dmd_forecast.messages import NS, stamp_from_cdr
from ship_dmd_forecast.ros.node_support import ContractLifecycleNode, decode_input
from ship_dmd_forecast.ros.node_support import MESSAGE_TYPES, qos_profile, run_node
from std_msgs.msg import Float64, Float64MultiArray, MultiArrayDimension
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

NODE_NAME = 'forecaster'
#: Input messages queued at most before the queue is offered to the engine (module notes).
INPUT_BATCH = 64


class ForecasterNode(ContractLifecycleNode):
    """
    rclpy lifecycle node publishing ADMD forecasts; see the module documentation.

    Parameters
    ----------
    background_selection : bool, optional
        Run the ``method: auto`` full backtests off the refit path, in the worker that the
        ``selection_worker`` parameter names (default True; False runs them in the executor
        right after the refit, for tests that need a deterministic schedule;
        :mod:`ship_dmd_forecast.engine`).
    **kwargs
        Passed to :class:`rclpy.lifecycle.LifecycleNode` (e.g. ``parameter_overrides``).

    Raises
    ------
    ValueError
        If the initial parameter values are invalid, or ``autostart`` is set and the
        configuration fails.

    """

    def __init__(self, background_selection=True, **kwargs):
        """Declare and validate the parameters; configure and activate with ``autostart``."""
        super().__init__(NODE_NAME, SCHEMA, validate, **kwargs)
        self._background_selection = bool(background_selection)
        self.add_post_set_parameters_callback(self._apply_parameters)
        self.engine = None
        self._inputs = {}
        self._timer = None
        self._received = 0.0
        self._queue = []
        self._input_batch = INPUT_BATCH
        self._refit_bound_ns = None
        self._points = []
        self._points_key = None
        self._restarts = 0
        self._autostart()

    @property
    def internal_errors(self):
        """Unexpected errors while handling messages (0 before configuration)."""
        return 0 if self.engine is None else self.engine.internal_errors

    # -- lifecycle -----------------------------------------------------------------------
    def _configure(self):
        """Validate the parameters, build and warm up the engine, create the publishers."""
        config = self._config()
        try:
            self.engine = ForecastEngine(config, background=self._background_selection)
            self.engine.warm_up()
        except ValueError as error:
            self.engine = None
            self._configure_error = str(error)
            self.get_logger().error(f'configure failed: {error}')
            return TransitionCallbackReturn.FAILURE
        out_qos = qos_profile(config['output_qos'], 10)
        self.pub_forecast = self.create_lifecycle_publisher(Float64MultiArray, '~/forecast',
                                                            out_qos)
        self.pub_trajectory = self.create_lifecycle_publisher(
            JointTrajectory, '~/forecast/trajectory', out_qos)
        self.pub_lower = self.create_lifecycle_publisher(JointTrajectory, '~/forecast/lower',
                                                         out_qos)
        self.pub_upper = self.create_lifecycle_publisher(JointTrajectory, '~/forecast/upper',
                                                         out_qos)
        self.pub_modes = self.create_lifecycle_publisher(Float64MultiArray, '~/modes', out_qos)
        self.pub_quiescence = self.create_lifecycle_publisher(DiagnosticArray, '~/quiescence',
                                                              out_qos)
        self.pub_period = self.create_lifecycle_publisher(Float64, '~/encounter_period',
                                                          out_qos)
        self.pub_diagnostics = self.create_lifecycle_publisher(DiagnosticArray, '/diagnostics',
                                                               10)
        c = config
        self.get_logger().info(
            f"forecasting {c['variables']} with NIW {c['niw']}, NDE {c['nde']}, NTS {c['nts']},"
            f" NOW {c['now']}, T_e {c['encounter_period'] or 'estimated'}")
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state):
        """Subscribe to the inputs and start publishing."""
        self._subscribe()
        self._timer = self.create_timer(self.get_parameter('diagnostics_period_s').value,
                                        self.publish_diagnostics,
                                        clock=Clock(clock_type=ClockType.STEADY_TIME))
        return super().on_activate(state)

    def on_deactivate(self, state):
        """Unsubscribe and stop publishing; keep the engine and its buffer."""
        self._unsubscribe()
        self.offer_queued()
        if self._timer is not None:
            self.destroy_timer(self._timer)
            self._timer = None
        return super().on_deactivate(state)

    def _release(self):
        """Drop the engine and the publishers."""
        self._unsubscribe()
        self._queue = []
        self._refit_bound_ns = None
        if self._timer is not None:
            self.destroy_timer(self._timer)
            self._timer = None
        for name in ('pub_forecast', 'pub_trajectory', 'pub_lower', 'pub_upper', 'pub_modes',
                     'pub_period', 'pub_diagnostics', 'pub_quiescence'):
            publisher = getattr(self, name, None)
            if publisher is not None and hasattr(publisher, 'handle'):
                self.destroy_lifecycle_publisher(publisher)
            setattr(self, name, None)
        if self.engine is not None:
            self.engine.close()
        self.engine = None

    def destroy_node(self):
        """Stop the engine's selection worker, then destroy the node."""
        if self.engine is not None:
            self.engine.close()
        super().destroy_node()

    # -- parameters ----------------------------------------------------------------------
    def _apply_parameters(self, parameters):
        changes = {p.name: p.value for p in parameters if p.name in SCHEMA}
        if self.engine is None:
            return       # read again at the next configure
        self.offer_queued()     # messages received under the old values
        rebuilt = self.engine.reconfigure(changes)
        self._refit_bound_ns = None     # the grid may have changed: the next message says
        if 'grid' in rebuilt:
            self._restarts += 1
            self.get_logger().info(f'grid restarted after a change of {sorted(changes)}')
        if self._inputs and rebuilt & {'grid', 'inputs'}:
            self._subscribe()

    # -- inputs ----------------------------------------------------------------------------
    def _subscribe(self):
        config = self._config()
        qos_key = (config['input_qos'], config['qos_depth'])
        qos = qos_profile(*qos_key)
        wanted = {kind: config[f'{kind}_topic'] for kind in self.engine.kinds}
        for kind, (topic, sub, key) in list(self._inputs.items()):
            if wanted.get(kind) != topic or key != qos_key:
                self.destroy_subscription(sub)
                del self._inputs[kind]
        for kind, topic in wanted.items():
            if kind not in self._inputs:
                sub = self.create_subscription(MESSAGE_TYPES[kind], topic,
                                               getattr(self, f'on_{kind}'), qos, raw=True)
                self._inputs[kind] = (topic, sub, qos_key)

    def _unsubscribe(self):
        for _, sub, _ in self._inputs.values():
            self.destroy_subscription(sub)
        self._inputs = {}

    def on_odometry(self, raw):
        """Handle one serialized nav_msgs/Odometry message."""
        self._on_input('odometry', raw)

    def on_rudder(self, raw):
        """Handle one serialized sensor_msgs/JointState message."""
        self._on_input('rudder', raw)

    def on_propeller(self, raw):
        """Handle one serialized geometry_msgs/WrenchStamped message."""
        self._on_input('propeller', raw)

    def _on_input(self, kind, raw):
        if self.engine is None:
            return
        queue = self._queue
        queue.append((kind, raw, time.monotonic()))
        if len(queue) >= self._input_batch or not self._below_refit_bound(raw):
            self.offer_queued()

    def _below_refit_bound(self, raw):
        """Return True if a serialized message cannot bring on the next refit (module notes)."""
        bound = self._refit_bound_ns
        if bound is None:
            return False
        stamp = stamp_from_cdr(raw)     # None: offered at once, to be decoded or rejected
        return stamp is not None and stamp < bound

    def offer_queued(self):
        """Offer the queued input messages to the engine, oldest first."""
        queue, self._queue = self._queue, []
        for kind, raw, received in queue:
            self._offer(kind, raw, received)
        self._refit_bound_ns = self.engine.refit_bound_ns()

    def _offer(self, kind, raw, received):
        engine = self.engine
        try:
            try:
                stamp, fields = decode_input(kind, raw)
            except (ValueError, AttributeError, TypeError, IndexError) as error:
                engine.reject_malformed(kind)
                self._events.warn('malformed', f'rejected a malformed {kind} message: {error}')
                return
            resets = engine.resets
            self._received = received
            reason = engine.push(kind, stamp, fields, self._on_forecast, self.publish_modes,
                                 received)
            if reason is not None:
                self._events.warn(reason, f'rejected a {kind} message: {reason} '
                                  f'(stamp {stamp / NS:.3f} s)')
            if engine.resets != resets:
                self._events.warn('reset', f'grid reset on {kind} at stamp {stamp / NS:.3f} s:'
                                  f' {engine.reset_summary()}; warming up again')
            if engine.last_error:
                self._events.warn('fit', engine.last_error)
        except Exception as error:  # never let one message kill the node
            engine.internal_error()
            self._events.warn('internal', f'internal error on a {kind} message: '
                              f'{type(error).__name__}: {error}')

    def _on_forecast(self, result):
        self.publish_forecast(result)
        if result.reissued:         # the refit's latency and calm-window report stand
            return
        self.engine.record_latency(time.monotonic() - self._received, result.fit_s)
        self.pub_period.publish(Float64(data=float(
            result.dt * self.engine.config['samples_per_wave'])))
        self.publish_quiescence(result)

    # -- outputs -------------------------------------------------------------------------
    def _trajectory_points(self, steps, dt):
        """Return the cached trajectory points of ``steps`` steps of ``dt`` [s]."""
        if self._points_key != (steps, dt):
            points = []
            for k in range(steps):
                offset = int(round((k + 1) * dt * NS))
                points.append(JointTrajectoryPoint(
                    time_from_start=Duration(sec=offset // NS, nanosec=offset % NS)))
            self._points = points
            self._points_key = (steps, dt)
        return self._points

    def _trajectory(self, values, stamp_ns, dt):
        """Return a JointTrajectory of ``values`` (steps, n), reusing the cached points."""
        steps, n = values.shape
        trajectory = JointTrajectory()
        trajectory.header.stamp = Time(sec=stamp_ns // NS, nanosec=stamp_ns % NS)
        trajectory.joint_names = list(self.engine.names)
        points = self._trajectory_points(steps, dt)
        flat = np.ascontiguousarray(values, dtype=float).tobytes()
        width = 8 * n
        for k, point in enumerate(points):
            row = array.array('d')
            row.frombytes(flat[k * width:(k + 1) * width])
            point.positions = row
        trajectory.points = points
        return trajectory

    def publish_forecast(self, result):
        """
        Publish one refit's result on ``~/forecast``, ``~/forecast/trajectory`` and the band.

        The forecast goes out as a row-major ``array.array('d')`` (no per-element
        conversion); trajectory points are built once per (steps, dt) and reused (each
        message is serialized when published). ``~/forecast/lower`` and ``~/forecast/upper``
        carry the prediction interval when the method gives one.
        """
        values = result.values
        steps, n = values.shape
        self.pub_trajectory.publish(self._trajectory(values, result.stamp_ns, result.dt))
        forecast = Float64MultiArray()
        forecast.layout.dim = [MultiArrayDimension(label='step', size=steps, stride=steps * n),
                               MultiArrayDimension(label='variable', size=n, stride=n)]
        data = array.array('d')
        data.frombytes(values.tobytes())
        forecast.data = data
        self.pub_forecast.publish(forecast)
        if result.lower is not None:
            self.pub_lower.publish(self._trajectory(result.lower, result.stamp_ns, result.dt))
            self.pub_upper.publish(self._trajectory(result.upper, result.stamp_ns, result.dt))

    def publish_quiescence(self, result):
        """Publish the calm-window status of ``result``'s refit on ``~/quiescence``."""
        try:
            level, message, values = self.engine.quiescence()
            msg = DiagnosticArray()
            msg.header.stamp = Time(sec=result.stamp_ns // NS, nanosec=result.stamp_ns % NS)
            msg.status = [DiagnosticStatus(level=bytes([level]), name='quiescence',
                                           message=message, hardware_id='',
                                           values=[KeyValue(key=k, value=v)
                                                   for k, v in values])]
            self.pub_quiescence.publish(msg)
        except Exception as error:  # the forecast is out; this must not stop the node
            self.engine.internal_error()
            self._events.warn('quiescence', f'quiescence failed: {type(error).__name__}: '
                              f'{error}')

    def publish_modes(self, table):
        """Publish a ``(k, 3)`` modal table on ``~/modes``."""
        modes = Float64MultiArray()
        modes.layout.dim = [MultiArrayDimension(label='mode', size=table.shape[0],
                                                stride=table.shape[0] * 3),
                            MultiArrayDimension(label='quantity', size=3, stride=3)]
        data = array.array('d')
        data.frombytes(np.ascontiguousarray(table, dtype=float).tobytes())
        modes.data = data
        self.pub_modes.publish(modes)

    def diagnostics(self):
        """Return the engine's health report as a DiagnosticStatus (queued input offered first)."""
        self.offer_queued()
        report = self.engine.status({kind: topic for kind, (topic, _, _) in
                                     self._inputs.items()})
        return DiagnosticStatus(level=bytes([report.level]),
                                name=f'{self.get_name()}: ADMD forecast',
                                message=report.message, hardware_id='ship',
                                values=[KeyValue(key=k, value=v) for k, v in report.values])

    def _diagnostics_failed(self, error):
        if self.engine is not None:
            self.engine.internal_error()
        self._events.warn('internal', f'diagnostics failed: {type(error).__name__}: {error}')


def _limit_blas_threads(node):
    how = limit_blas_threads(node.get_parameter('blas_threads').value)
    node.get_logger().info(f"BLAS threads: {node.get_parameter('blas_threads').value} ({how})")


def main(args=None):
    """Run the forecaster until SIGINT, SIGTERM or the shutdown transition; return 0, or 2."""
    return run_node(NODE_NAME, ForecasterNode, args, prepare=_limit_blas_threads, timeout_s=0.2)


if __name__ == '__main__':
    sys.exit(main())
