# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
The ``forecaster`` node: real-time ADMD forecasts of ship motions in waves.

The node is a thin rclpy shell over a ROS-free engine
(:class:`ship_dmd_forecast.engine.ForecastEngine`): the grid resampler of
:mod:`ship_dmd_forecast.grid` and :class:`ship_dmd_forecast.admd.ADMD`. Every input message
goes to :meth:`ForecastEngine.push`; when a wave of grid rows is complete and the window is
full, the engine refits and the node publishes the result.

Topics (the forecast contract)
------------------------------
Subscribed (names are parameters; input QoS ``sensor_data`` by default):

- ``/ship/odometry`` nav_msgs/Odometry, ``/ship/rudder`` sensor_msgs/JointState (joint
  ``rudder``), ``/ship/propeller`` geometry_msgs/WrenchStamped; only the kinds the
  configured variables need.

Published at every refit (reliable QoS by default):

- ``~/forecast`` std_msgs/Float64MultiArray, ``steps x variables`` row-major, layout dims
  ``step`` (size ``now * samples_per_wave``) and ``variable`` (size n), SI units.
- ``~/forecast/trajectory`` trajectory_msgs/JointTrajectory: ``header.stamp`` = stamp of the
  last observed grid sample, ``joint_names`` = variable names, one point per step with
  ``positions`` and ``time_from_start = (k + 1) dt``.
- ``~/modes`` std_msgs/Float64MultiArray ``modes x 3``: frequency [rad/s], growth rate
  [1/s], participation; dims ``mode`` and ``quantity``; sorted by frequency, conjugate
  pairs merged.
- ``~/encounter_period`` std_msgs/Float64: the encounter period in use [s].

Published every ``diagnostics_period_s`` (steady clock): ``/diagnostics``
diagnostic_msgs/DiagnosticArray with one status (OK / WARN / ERROR and the reasons) and
key-value pairs: forecasts published, fit and refit-to-publish latency, buffer fill, input
rates, T_e in use and estimated, rejection and reset counters, live skill
``skill_nrmse_now_k``: the NRMSE of the last forecasts over their first k waves against
what was then observed (the paper's NRMSE for NOW = k; mean of the last ``skill_window``).
Latencies are medians and 99th percentiles over the last 1024 refits: ``fit_latency`` is
ADMD fit + forecast, ``refit_to_publish`` runs from the start of the callback of the message
that completed the wave to the return of the trajectory and forecast ``publish`` calls (the
modal table is computed and published after that).

Faults
------
Rejected messages (NaN/inf, absurd values, duplicate or out-of-order stamps, malformed
messages) and grid resets (jump back in time, gap longer than ``max_gap_s``, overflow) are
counted in ``/diagnostics`` and logged once per kind, then at most every 30 s with a count;
nothing built on a gap or holding a non-finite value is published; the node warms up again
and resumes on its own. A silent input (no message for ``stale_timeout_s`` of wall time) is
reported as stale.

"""
import array
import math
import sys
import time

from builtin_interfaces.msg import Duration, Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
import numpy as np
from rcl_interfaces.msg import ParameterDescriptor, ParameterType, SetParametersResult
import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import (DurabilityPolicy, HistoryPolicy, qos_profile_system_default, QoSProfile,
                       ReliabilityPolicy)
from rclpy.validate_topic_name import validate_topic_name
from sensor_msgs.msg import JointState
from ship_dmd_forecast.bagio.schema import fields_from_message, stamp_ns, TOPICS
from ship_dmd_forecast.blas import limit_blas_threads
from ship_dmd_forecast.engine import ForecastEngine, NS as _NS
from ship_dmd_forecast.variables import REGISTRY, resolve
from std_msgs.msg import Float64, Float64MultiArray, MultiArrayDimension
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

NODE_NAME = 'forecaster'
_MESSAGE_TYPES = {'odometry': Odometry, 'rudder': JointState, 'propeller': WrenchStamped}

#: The 5415M state of the paper (default of ``variables``).
DEFAULT_VARIABLES = ['surge', 'sway', 'heave', 'roll', 'pitch', 'yaw', 'rudder']

QOS_CHOICES = ('sensor_data', 'reliable', 'system_default')
EXECUTORS = ('single_threaded', 'events')


def _int_range(low, high):
    def check(value):
        """Return why ``value`` is invalid, or None."""
        if not low <= value <= high:
            return f'must be an integer in {low}..{high}, got {value}'
        return None
    return check


def _positive(value):
    if not (math.isfinite(value) and value > 0.0):
        return f'must be a finite number > 0, got {value}'
    return None


def _non_negative(value):
    if not (math.isfinite(value) and value >= 0.0):
        return f'must be a finite number >= 0, got {value}'
    return None


def _fraction(value):
    if not (math.isfinite(value) and 0.0 < value < 1.0):
        return f'must be in (0, 1), got {value}'
    return None


def _variables(value):
    try:
        resolve(list(value))
    except ValueError as error:
        return str(error)
    return None


def _registry_name(value):
    if value not in REGISTRY:
        return f'unknown variable {value!r}; known: {sorted(REGISTRY)}'
    return None


def _topic(value):
    try:
        validate_topic_name(value)
    except Exception as error:  # rclpy raises InvalidTopicNameException
        return f'invalid topic name {value!r}: {error}'
    return None


def _choice(choices):
    def check(value):
        """Return why ``value`` is invalid, or None."""
        if value not in choices:
            return f'must be one of {list(choices)}, got {value!r}'
        return None
    return check


_INT = ParameterType.PARAMETER_INTEGER
_DOUBLE = ParameterType.PARAMETER_DOUBLE
_BOOL = ParameterType.PARAMETER_BOOL
_STRING = ParameterType.PARAMETER_STRING
_STRINGS = ParameterType.PARAMETER_STRING_ARRAY

#: name: (default, type, description, check, read_only)
PARAMETERS = {
    'niw': (8, _INT, 'input (training) window [encounter waves], 1..64', _int_range(1, 64),
            False),
    'nde': (2, _INT, 'backward-difference time derivatives in the state, 0..4',
            _int_range(0, 4), False),
    'nts': (2, _INT, 'time-shifted (Hankel) copies in the state, 0..16', _int_range(0, 16),
            False),
    'now': (4, _INT, 'forecast horizon [encounter waves], 1..16', _int_range(1, 16), False),
    'samples_per_wave': (32, _INT, 'grid steps per encounter wave, 4..256',
                         _int_range(4, 256), False),
    'encounter_period': (0.0, _DOUBLE,
                         'encounter period T_e [s]; 0 = estimate online from te_variable',
                         _non_negative, False),
    'te_variable': ('pitch', _STRING, 'variable whose up-crossing period estimates T_e',
                    _registry_name, False),
    'te_smoothing': (16, _INT, 'up-crossing intervals in the median T_e estimate, 1..256',
                     _int_range(1, 256), False),
    'te_tolerance': (0.05, _DOUBLE,
                     'relative change of the T_e estimate that re-grids the buffer, (0, 1)',
                     _fraction, False),
    'variables': (DEFAULT_VARIABLES, _STRINGS,
                  'state variables (ship_dmd_forecast.variables registry), in order',
                  _variables, False),
    'refit_every': (1, _INT, 'refit period [encounter waves], 1..64', _int_range(1, 64),
                    False),
    'stabilize': (True, _BOOL, 'set positive growth rates to zero (paper)', None, False),
    'max_gap_s': (0.0, _DOUBLE,
                  'longest accepted interval between two messages of a topic [s]; beyond '
                  'it the grid resets. 0 = four grid steps', _non_negative, False),
    'stale_timeout_s': (2.0, _DOUBLE,
                        'wall time without a message before an input is reported stale [s]',
                        _positive, False),
    'skill_window': (10, _INT, 'completed forecasts averaged in the live skill, 1..1000',
                     _int_range(1, 1000), False),
    'odometry_topic': (TOPICS['odometry'][0], _STRING, 'nav_msgs/Odometry input', _topic,
                       False),
    'rudder_topic': (TOPICS['rudder'][0], _STRING, 'sensor_msgs/JointState input', _topic,
                     False),
    'propeller_topic': (TOPICS['propeller'][0], _STRING, 'geometry_msgs/WrenchStamped input',
                        _topic, False),
    'input_qos': ('sensor_data', _STRING,
                  'input QoS: sensor_data (best effort), reliable or system_default',
                  _choice(QOS_CHOICES), False),
    'qos_depth': (10, _INT, 'history depth of the input subscriptions, 1..10000',
                  _int_range(1, 10000), False),
    'output_qos': ('reliable', _STRING, 'output QoS: reliable, sensor_data or system_default',
                   _choice(QOS_CHOICES), True),
    'diagnostics_period_s': (1.0, _DOUBLE, 'period of /diagnostics [s] (steady clock)',
                             _positive, True),
    'executor': ('events', _STRING,
                 'executor of main(): events (rclpy.experimental.EventsExecutor, about 2.5x '
                 'less CPU, see bench/bench_node.py) or single_threaded',
                 _choice(EXECUTORS), True),
    'blas_threads': (1, _INT, 'BLAS threads of the process (0 = library default), 0..64',
                     _int_range(0, 64), True),
}

_TOPIC_PARAMETERS = ('odometry_topic', 'rudder_topic', 'propeller_topic', 'input_qos',
                     'qos_depth')


def validate(config):
    """
    Return the first reason why parameter values are invalid, or ``None``.

    Parameters
    ----------
    config : dict
        Parameter name to value (all of :data:`PARAMETERS`).

    Returns
    -------
    str or None

    """
    for name, value in config.items():
        spec = PARAMETERS.get(name)
        if spec is None:
            continue
        check = spec[3]
        reason = check(value) if check is not None else None
        if reason:
            return f'{name} {reason}'
    return None


def _qos(choice, depth):
    if choice == 'sensor_data':
        return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                          reliability=ReliabilityPolicy.BEST_EFFORT,
                          durability=DurabilityPolicy.VOLATILE)
    if choice == 'reliable':
        return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                          reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.VOLATILE)
    return qos_profile_system_default


class _EventLog:
    """Log the first occurrence of each kind of event, then at most every ``period_s``."""

    def __init__(self, logger, period_s=30.0):
        """Wrap ``logger``."""
        self._logger = logger
        self._period = period_s
        self._last = {}
        self._suppressed = {}

    def warn(self, kind, text):
        """Log ``text`` unless ``kind`` was logged less than the period ago."""
        now = time.monotonic()
        last = self._last.get(kind)
        if last is None or now - last >= self._period:
            extra = self._suppressed.pop(kind, 0)
            suffix = f' ({extra} more since the last report)' if extra else ''
            self._logger.warning(text + suffix)
            self._last[kind] = now
        else:
            self._suppressed[kind] = self._suppressed.get(kind, 0) + 1


class ForecasterNode(Node):
    """
    rclpy node publishing ADMD forecasts; see the module documentation.

    Parameters
    ----------
    **kwargs
        Passed to :class:`rclpy.node.Node` (e.g. ``parameter_overrides``).

    Raises
    ------
    ValueError
        If the initial parameter values are invalid.

    """

    def __init__(self, **kwargs):
        """Declare and validate parameters, build the engine, subscriptions, publishers."""
        super().__init__(NODE_NAME, **kwargs)
        for name, (default, ptype, description, _, read_only) in PARAMETERS.items():
            self.declare_parameter(name, default, ParameterDescriptor(
                name=name, type=ptype, description=description, read_only=read_only))
        config = self._config()
        reason = validate(config)
        if reason:
            raise ValueError(f'invalid parameter: {reason}')
        self.engine = ForecastEngine(config)
        self.engine.warm_up()
        self.add_on_set_parameters_callback(self._check_parameters)
        self.add_post_set_parameters_callback(self._apply_parameters)
        self._events = _EventLog(self.get_logger())
        out_qos = _qos(config['output_qos'], 10)
        self.pub_forecast = self.create_publisher(Float64MultiArray, '~/forecast', out_qos)
        self.pub_trajectory = self.create_publisher(JointTrajectory, '~/forecast/trajectory',
                                                    out_qos)
        self.pub_modes = self.create_publisher(Float64MultiArray, '~/modes', out_qos)
        self.pub_period = self.create_publisher(Float64, '~/encounter_period', out_qos)
        self.pub_diagnostics = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self._inputs = {}
        self._arrivals = {}
        self._last_arrival = {}
        self._counted = {}
        self._latency = np.full(1024, np.nan)
        self._fit_latency = np.full(1024, np.nan)
        self._latency_count = 0
        self._last_reported = (dict(self.engine.grid.rejected), dict(self.engine.grid.resets))
        self._start = time.monotonic()
        self._last_diagnostics = self._start
        self._restarts = 0
        self._received = 0.0
        self._points = []
        self._points_key = None
        self.internal_errors = 0
        self._subscribe()
        self._timer = self.create_timer(config['diagnostics_period_s'], self.publish_diagnostics,
                                        clock=Clock(clock_type=ClockType.STEADY_TIME))
        c = config
        self.get_logger().info(
            f"forecasting {c['variables']} with NIW {c['niw']}, NDE {c['nde']}, NTS {c['nts']},"
            f" NOW {c['now']}, T_e {c['encounter_period'] or 'estimated'}")

    # -- parameters ----------------------------------------------------------------------
    def _config(self):
        return {name: self.get_parameter(name).value for name in PARAMETERS}

    def _check_parameters(self, parameters):
        config = self._config()
        for param in parameters:
            if param.name in PARAMETERS:
                config[param.name] = param.value
        reason = validate(config)
        if reason:
            return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)

    def _apply_parameters(self, parameters):
        changes = {p.name: p.value for p in parameters if p.name in PARAMETERS}
        if 'variables' in changes:
            changes['variables'] = list(changes['variables'])
        if self.engine.reconfigure(changes):
            self._restarts += 1
            self.get_logger().info(f'grid restarted after a change of {sorted(changes)}')
        if any(name in changes for name in _TOPIC_PARAMETERS + ('variables', 'te_variable')):
            self._subscribe()

    # -- inputs ----------------------------------------------------------------------------
    def _subscribe(self):
        config = self._config()
        kinds = list(self.engine.grid.kinds)
        te_kind = REGISTRY[config['te_variable']].kind
        if te_kind not in kinds:
            kinds.append(te_kind)
        qos = _qos(config['input_qos'], config['qos_depth'])
        wanted = {kind: config[f'{kind}_topic'] for kind in kinds}
        for kind, (topic, sub, qos_key) in list(self._inputs.items()):
            if wanted.get(kind) != topic or qos_key != (config['input_qos'], config['qos_depth']):
                self.destroy_subscription(sub)
                del self._inputs[kind]
        for kind, topic in wanted.items():
            if kind in self._inputs:
                continue
            sub = self.create_subscription(_MESSAGE_TYPES[kind], topic,
                                           getattr(self, f'on_{kind}'), qos)
            self._inputs[kind] = (topic, sub, (config['input_qos'], config['qos_depth']))
            self._arrivals.setdefault(kind, 0)
            self._counted.setdefault(kind, 0)

    def on_odometry(self, msg):
        """Handle one nav_msgs/Odometry message."""
        self._on_input('odometry', msg)

    def on_rudder(self, msg):
        """Handle one sensor_msgs/JointState message."""
        self._on_input('rudder', msg)

    def on_propeller(self, msg):
        """Handle one geometry_msgs/WrenchStamped message."""
        self._on_input('propeller', msg)

    def _on_input(self, kind, msg):
        received = time.perf_counter()
        self._arrivals[kind] = self._arrivals.get(kind, 0) + 1
        self._last_arrival[kind] = time.monotonic()
        engine = self.engine
        try:
            try:
                fields = fields_from_message(kind, msg)
                stamp = stamp_ns(msg)
            except (ValueError, AttributeError, TypeError, IndexError) as error:
                engine.grid.rejected['malformed'] += 1
                self._events.warn('malformed', f'rejected a malformed {kind} message: {error}')
                return
            resets = sum(engine.grid.resets.values())
            self._received = received
            reason = engine.push(kind, stamp, fields, self._on_forecast, self.publish_modes)
            if reason is not None:
                self._events.warn(reason, f'rejected a {kind} message: {reason} '
                                  f'(stamp {stamp / _NS:.3f} s)')
            if sum(engine.grid.resets.values()) != resets:
                self._events.warn('reset', f'grid reset on {kind} at stamp {stamp / _NS:.3f} s:'
                                  f' {self._reset_summary()}; warming up again')
            if engine.last_error:
                self._events.warn('fit', engine.last_error)
        except Exception as error:  # never let one message kill the node
            self.internal_errors += 1
            self._events.warn('internal', f'internal error on a {kind} message: '
                              f'{type(error).__name__}: {error}')

    def _on_forecast(self, result):
        self.publish_forecast(result)
        self._record_latency(time.perf_counter() - self._received, result.fit_s)
        self.pub_period.publish(Float64(data=float(
            result.dt * self.engine.config['samples_per_wave'])))

    def _reset_summary(self):
        return ', '.join(f'{k} {v}' for k, v in self.engine.grid.resets.items() if v)

    def _record_latency(self, total_s, fit_s):
        slot = self._latency_count % len(self._latency)
        self._latency[slot] = total_s
        self._fit_latency[slot] = fit_s
        self._latency_count += 1

    # -- outputs -------------------------------------------------------------------------
    def _trajectory_points(self, steps, dt):
        """Return the cached trajectory points of ``steps`` steps of ``dt`` [s]."""
        if self._points_key != (steps, dt):
            points = []
            for k in range(steps):
                offset = int(round((k + 1) * dt * _NS))
                points.append(JointTrajectoryPoint(
                    time_from_start=Duration(sec=offset // _NS, nanosec=offset % _NS)))
            self._points = points
            self._points_key = (steps, dt)
        return self._points

    def publish_forecast(self, result):
        """
        Publish one refit's result on ``~/forecast`` and ``~/forecast/trajectory``.

        The forecast goes out as a row-major ``array.array('d')`` (no per-element
        conversion); trajectory points are built once per (steps, dt) and reused.
        """
        values = result.values
        steps, n = values.shape
        trajectory = JointTrajectory()
        trajectory.header.stamp = Time(sec=result.stamp_ns // _NS,
                                       nanosec=result.stamp_ns % _NS)
        trajectory.joint_names = list(self.engine.grid.names)
        points = self._trajectory_points(steps, result.dt)
        flat = values.tobytes()
        width = 8 * n
        for k, point in enumerate(points):
            row = array.array('d')
            row.frombytes(flat[k * width:(k + 1) * width])
            point.positions = row
        trajectory.points = points
        self.pub_trajectory.publish(trajectory)

        forecast = Float64MultiArray()
        forecast.layout.dim = [MultiArrayDimension(label='step', size=steps, stride=steps * n),
                               MultiArrayDimension(label='variable', size=n, stride=n)]
        data = array.array('d')
        data.frombytes(flat)
        forecast.data = data
        self.pub_forecast.publish(forecast)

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

    def latency_summary(self):
        """Return (median, p99) of refit-to-publish and of fit latency [s] (NaN if none)."""
        count = min(self._latency_count, len(self._latency))
        if count == 0:
            return (math.nan,) * 4
        total = self._latency[:count]
        fit = self._fit_latency[:count]
        return (float(np.median(total)), float(np.percentile(total, 99)),
                float(np.median(fit)), float(np.percentile(fit, 99)))

    def diagnostics(self):
        """Return the current DiagnosticStatus (also used by :meth:`publish_diagnostics`)."""
        engine = self.engine
        grid = engine.grid
        now = time.monotonic()
        elapsed = max(now - self._last_diagnostics, 1e-9)
        self._last_diagnostics = now
        config = engine.config
        level = DiagnosticStatus.OK
        reasons = []
        warn = DiagnosticStatus.WARN
        error = DiagnosticStatus.ERROR

        values = []
        for kind, (topic, _, _) in self._inputs.items():
            rate = (self._arrivals.get(kind, 0) - self._counted.get(kind, 0)) / elapsed
            self._counted[kind] = self._arrivals.get(kind, 0)
            values.append(KeyValue(key=f'input_rate_hz {topic}', value=f'{rate:.2f}'))
            last = self._last_arrival.get(kind)
            if last is None:
                if now - self._start > config['stale_timeout_s']:
                    reasons.append(f'no message yet on {topic}')
                    level = max(level, warn)
            elif now - last > config['stale_timeout_s']:
                reasons.append(f'stale input: {topic} silent for {now - last:.1f} s')
                level = max(level, warn)
        rejected_before, resets_before = self._last_reported
        new_rejections = {k: v - rejected_before.get(k, 0) for k, v in grid.rejected.items()
                          if v - rejected_before.get(k, 0) > 0}
        new_resets = {k: v - resets_before.get(k, 0) for k, v in grid.resets.items()
                      if v - resets_before.get(k, 0) > 0}
        self._last_reported = (dict(grid.rejected), dict(grid.resets))
        if new_rejections:
            level = max(level, warn)
            reasons.append('rejected samples: ' + ', '.join(
                f'{k} {v}' for k, v in new_rejections.items()))
        if new_resets:
            level = max(level, warn)
            reasons.append('grid reset: ' + ', '.join(f'{k} {v}' for k, v in new_resets.items()))
        fill = grid.ring.count / grid.ring.capacity
        if grid.dt is None:
            level = max(level, warn)
            reasons.append('warming up: estimating the encounter period')
        elif fill < 1.0:
            level = max(level, warn)
            reasons.append(f'warming up: buffer {100 * fill:.0f} % full')
        if engine.last_error:
            level = max(level, error)
            reasons.append(engine.last_error)
        if self.internal_errors:
            level = max(level, error)
            reasons.append(f'{self.internal_errors} internal errors')
        if not reasons:
            reasons.append('forecasting')
        median, p99, fit_median, fit_p99 = self.latency_summary()
        te_used = engine.encounter_period
        te_estimate = grid.estimator.period if grid.estimator is not None else None
        skill = engine.skill.skill

        def fmt(value, digits=4):
            if value is None or not math.isfinite(value):
                return 'n/a'
            return f'{value:.{digits}g}'

        values += [
            KeyValue(key='forecasts_published', value=str(engine.published)),
            KeyValue(key='fit_latency_ms_median', value=fmt(fit_median * 1e3)),
            KeyValue(key='fit_latency_ms_p99', value=fmt(fit_p99 * 1e3)),
            KeyValue(key='refit_to_publish_ms_median', value=fmt(median * 1e3)),
            KeyValue(key='refit_to_publish_ms_p99', value=fmt(p99 * 1e3)),
            KeyValue(key='buffer_fill', value=f'{fill:.3f}'),
            KeyValue(key='buffer_rows', value=f'{grid.ring.count}/{grid.ring.capacity}'),
            KeyValue(key='encounter_period_s', value=fmt(te_used)),
            KeyValue(key='encounter_period_estimate_s', value=fmt(te_estimate)),
            KeyValue(key='dt_s', value=fmt(grid.dt)),
            KeyValue(key='grid_rows_total', value=str(grid.rows_total)),
            KeyValue(key='fit_failures', value=str(engine.fit_failures)),
            KeyValue(key='nonfinite_forecasts', value=str(engine.nonfinite_forecasts)),
            KeyValue(key='internal_errors', value=str(self.internal_errors)),
            KeyValue(key='skill_forecasts_scored', value=str(engine.skill.completed)),
        ]
        values += [KeyValue(key=f'rejected_{k}', value=str(v)) for k, v in grid.rejected.items()]
        values += [KeyValue(key=f'reset_{k}', value=str(v)) for k, v in grid.resets.items()]
        values += [KeyValue(key=f'skill_nrmse_now_{i + 1}', value=fmt(s))
                   for i, s in enumerate(skill)]
        status = DiagnosticStatus(level=level, name=f'{self.get_name()}: ADMD forecast',
                                  message='; '.join(reasons), hardware_id='ship',
                                  values=values)
        return status

    def publish_diagnostics(self):
        """Publish /diagnostics (timer callback)."""
        try:
            msg = DiagnosticArray()
            msg.header.stamp = self.get_clock().now().to_msg()
            msg.status = [self.diagnostics()]
            self.pub_diagnostics.publish(msg)
        except Exception as error:  # diagnostics must not stop the node
            self.internal_errors += 1
            self._events.warn('internal', f'diagnostics failed: {type(error).__name__}: {error}')


def _make_executor(kind):
    if kind == 'events':
        from rclpy.experimental import EventsExecutor
        return EventsExecutor()
    return SingleThreadedExecutor()


def main(args=None):
    """Run the forecaster until SIGINT or SIGTERM; return the exit code (0 when stopped)."""
    rclpy.init(args=args)
    node = None
    code = 0
    try:
        node = ForecasterNode()
        how = limit_blas_threads(node.get_parameter('blas_threads').value)
        node.get_logger().info(f"BLAS threads: {node.get_parameter('blas_threads').value}"
                               f' ({how})')
        executor = _make_executor(node.get_parameter('executor').value)
        executor.add_node(node)
        # spin_once in a loop: EventsExecutor.spin() of rclpy 7.1.6 does not return when
        # the context is shut down (SIGINT/SIGTERM); spin_once raises or returns then.
        while rclpy.ok():
            executor.spin_once(timeout_sec=0.2)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except ValueError as error:
        print(f'forecaster: {error}', file=sys.stderr)
        code = 2
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == '__main__':
    sys.exit(main())
