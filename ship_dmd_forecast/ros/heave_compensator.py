# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
The ``heave_compensator`` node: an active heave compensator fed by the forecaster.

A thin rclpy lifecycle shell over :class:`ship_dmd_forecast.control.HeaveCompensator` (a
linear MPC, OSQP). The control instants are the multiples of ``1 / rate_hz`` on the node
clock (bag time with ``use_sim_time`` and a replayed ``/clock``). An instant is stepped when
the odometry stamped at or after it arrives, so the MPC measures the point at the instant;
when the odometry is late or lost, the timer steps it ``measurement_wait_s`` later with the
last measurement, and instants a late executor owes are caught up (the MPC models one step
per ``dt``; docs/decisions/heave-compensator-timing.md). A step takes the deck point's
vertical motion (:func:`ship_dmd_forecast.control.point_vertical_motion`), the preview of
the last usable forecast and, with ``use_band``, its band, the way the offline closed loop
does (:func:`ship_dmd_forecast.control.closed_loop.preview_at`), and publishes the command.
Topics, message layout, parameters, modes and faults: docs/heave_compensator.md; the
parameters are the contract of :mod:`ship_dmd_forecast.compensator_config`.

Lifecycle: as the forecaster (``configure`` builds the MPC and the publishers, ``activate``
subscribes and starts the control timer and ``/diagnostics``, ``deactivate`` stops them and
keeps the MPC, ``cleanup`` drops it); ``autostart`` (default true) does the first two.

Modes
-----
- ``preview``: the last accepted forecast holds heave, roll and pitch, its last observed
  sample is at most ``max_forecast_age_s`` old and it reaches the end of the horizon.
- ``reactive``: otherwise (none yet, too old, the forecaster gone, a forecast without the
  motions): the MPC steps without preview. The mode is decided at every step, so the switch
  is immediate both ways.

Faults: a forecast or band with NaN/inf, points of the wrong size or a ``time_from_start``
that does not increase from above zero is rejected and counted (the previous forecast stays
in use while it is fresh); odometry with NaN/inf, absurd values or a stamp that does not
increase is rejected and counted. Errors are logged once per kind, then at most every 30 s.
SIGINT and SIGTERM end ``main()`` with exit code 0.
"""
import sys
import time

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from nav_msgs.msg import Odometry
import numpy as np
from rclpy.clock import Clock, ClockType
from rclpy.lifecycle import TransitionCallbackReturn
from sensor_msgs.msg import JointState
from ship_dmd_forecast.compensator_config import JOINT, MOTIONS, SCHEMA, validate
from ship_dmd_forecast.control import HeaveCompensator, point_vertical_motion
from ship_dmd_forecast.control.closed_loop import point_forecast, preview_at
from ship_dmd_forecast.health import ERROR, fmt, LatencyLog, OK, WARN
from ship_dmd_forecast.messages import NS
from ship_dmd_forecast.ros.node_support import ContractLifecycleNode, decode_input
from ship_dmd_forecast.ros.node_support import qos_profile, run_node
from ship_dmd_forecast.variables import KindExtractor, resolve
from trajectory_msgs.msg import JointTrajectory

NODE_NAME = 'heave_compensator'
#: Modes of the controller (``mode`` in /diagnostics).
PREVIEW, REACTIVE = 'preview', 'reactive'
#: Most control steps one timer callback takes to catch up with a late timer.
MAX_CATCH_UP = 10
#: Rejection reasons of a forecast or band message.
FORECAST_REJECTIONS = ('nonfinite', 'time_order', 'malformed')
#: Rejection reasons of an odometry message.
ODOMETRY_REJECTIONS = ('nonfinite', 'absurd', 'out_of_order', 'malformed')


class Rejected(ValueError):
    """A message that cannot be used; ``reason`` is one of the rejection reasons."""

    def __init__(self, reason, text):
        """Keep the reason key and the words."""
        super().__init__(text)
        self.reason = reason


def trajectory_arrays(msg):
    """
    Return the contents of a forecast JointTrajectory, checked.

    Parameters
    ----------
    msg : trajectory_msgs.msg.JointTrajectory
        A forecast (or band edge) of the forecaster's layout.

    Returns
    -------
    stamp_ns : int
        Stamp of the last observed sample [ns].
    names : list of str
        Variable (joint) names.
    offsets_s : ndarray, shape (steps,)
        ``time_from_start`` of every point [s], increasing from above zero.
    values : ndarray, shape (steps, len(names))
        Finite values.

    Raises
    ------
    Rejected
        ``malformed`` (no points, positions not one per joint), ``time_order``
        (``time_from_start`` not increasing from above zero) or ``nonfinite``.

    """
    names = list(msg.joint_names)
    points = msg.points
    if not points or not names:
        raise Rejected('malformed', 'no points or no joint names')
    if any(len(p.positions) != len(names) for p in points):
        raise Rejected('malformed', f'positions are not one per joint ({len(names)})')
    offsets = np.array([p.time_from_start.sec + p.time_from_start.nanosec / NS
                        for p in points])
    if offsets[0] <= 0.0 or np.any(np.diff(offsets) <= 0.0):
        raise Rejected('time_order', 'time_from_start does not increase from above zero')
    values = np.array([p.positions for p in points], dtype=float)
    if not np.all(np.isfinite(values)):
        raise Rejected('nonfinite', 'NaN or inf values')
    return msg.header.stamp.sec * NS + msg.header.stamp.nanosec, names, offsets, values


class ForecastPreview:
    """
    The last accepted forecast of the deck point's motion, and its band (ROS-free).

    The forecast becomes a :class:`ship_dmd_forecast.control.closed_loop.PointForecast`
    (:func:`~ship_dmd_forecast.control.closed_loop.point_forecast`) and the preview is
    :func:`~ship_dmd_forecast.control.closed_loop.preview_at`'s: the node and the offline
    closed-loop simulation turn a forecast into a preview in one way.

    Parameters
    ----------
    point : (float, float)
        Deck point (x forward, y to port) [m].

    Attributes
    ----------
    forecast : PointForecast or None
        The forecast in use (None: none, or the last one lacked a motion); its issue time is
        the stamp of its last observed sample [s].
    missing : list of str
        Motions the last forecast lacked.

    """

    def __init__(self, point):
        """Start with no forecast."""
        self.point = point
        self.forecast = None
        self.missing = []
        self._motions = None
        self._edges = {}

    @property
    def band(self):
        """Return whether the forecast in use has its band."""
        return self.forecast is not None and self.forecast.lower is not None

    def accept(self, stamp_ns, names, offsets_s, values):
        """Take a checked forecast; one without heave, roll or pitch leaves none in use."""
        self.missing = [m for m in MOTIONS if m not in names]
        self._edges = {}
        self.forecast = self._motions = None
        if not self.missing:
            self._motions = (stamp_ns, offsets_s, _columns(names, values))
            self.forecast = point_forecast(stamp_ns / NS, offsets_s, self._motions[2],
                                           self.point)

    def accept_edge(self, edge, stamp_ns, names, offsets_s, values):
        """
        Take one checked band edge (``'lower'`` or ``'upper'``) of the forecast in use.

        Returns False (not used) when it belongs to another forecast or has another layout.
        """
        if (self._motions is None or stamp_ns != self._motions[0]
                or any(m not in names for m in MOTIONS)
                or offsets_s.shape != self._motions[1].shape
                or not np.allclose(offsets_s, self._motions[1])):
            return False
        self._edges[edge] = _columns(names, values)
        if len(self._edges) == 2:
            stamp_ns, offsets_s, motions = self._motions
            self.forecast = point_forecast(stamp_ns / NS, offsets_s, motions, self.point,
                                           lower=self._edges['lower'],
                                           upper=self._edges['upper'])
        return True

    def forget(self):
        """Drop the forecast (a jump back in time makes it meaningless)."""
        self.forecast = self._motions = None
        self._edges = {}
        self.missing = []

    def age_s(self, now_ns):
        """Return the age [s] of the forecast's last observed sample at ``now_ns``, or None."""
        return None if self.forecast is None else now_ns / NS - self.forecast.issue_time_s

    def usable(self, now_ns, horizon_s, max_age_s):
        """Return None if the forecast gives the preview at ``now_ns``, else why not."""
        if self.forecast is None:
            return ('forecast without ' + ', '.join(self.missing) if self.missing
                    else 'no forecast yet')
        age = self.age_s(now_ns)
        if age < 0.0:
            return f'forecast from the future (age {age:.2f} s)'
        if age > max_age_s:
            return f'forecast too old ({age:.1f} s > {max_age_s:g} s)'
        if age + horizon_s > self.forecast.leads_s[-1] + 1e-9:
            return f'forecast ends before the horizon (age {age:.1f} s)'
        return None


def _columns(names, values):
    """Return the heave, roll and pitch columns of a forecast, shape (steps, 3)."""
    return values[:, [names.index(m) for m in MOTIONS]]


class HeaveCompensatorNode(ContractLifecycleNode):
    """
    rclpy lifecycle node commanding a heave compensator; see the module documentation.

    ``**kwargs`` and the ValueError of a bad parameter or a failed ``autostart``: as
    :class:`~ship_dmd_forecast.ros.node_support.ContractLifecycleNode`.
    """

    def __init__(self, **kwargs):
        """Declare and validate the parameters; configure and activate with ``autostart``."""
        super().__init__(NODE_NAME, SCHEMA, validate, **kwargs)
        self.compensator = None
        self.preview_source = None
        self._active_subscriptions = []
        self._active_timers = []
        self._lifecycle_publishers = []
        self._autostart()

    # -- lifecycle -----------------------------------------------------------------------
    def _configure(self):
        """Build the MPC, reset the counters and create the publishers."""
        c = self._config()
        self.dt = 1.0 / c['rate_hz']
        self._dt_ns = int(round(self.dt * NS))
        self._wait_ns = int(round(c['measurement_wait_s'] * NS))
        self.point = (c['point_x_m'], c['point_y_m'])
        self.compensator = HeaveCompensator(
            self.dt, c['horizon_s'], c['stroke_m'], c['max_velocity_m_s'],
            c['max_acceleration_m_s2'], latency_s=c['latency_s'],
            actuator_lag_s=c['actuator_lag_s'], no_preview=c['no_preview'],
            extrapolation_s=c['extrapolation_s'])
        self.preview_source = ForecastPreview(self.point)
        self._odometry = KindExtractor('odometry', resolve(list(MOTIONS)))
        self.measurement = None       # (stamp_ns, point motion [m]) of the last odometry
        self.mode, self.why_reactive = REACTIVE, 'no forecast yet'
        self.counts = {'commands': 0, 'odometry': 0, 'forecasts': 0, 'bands': 0,
                       'preview_steps': 0, 'reactive_steps': 0, 'switches_to_reactive': 0,
                       'late_steps': 0, 'missed_ticks': 0,
                       'limit_hits': 0, 'internal_errors': 0}
        self.rejected = {('forecast', r): 0 for r in FORECAST_REJECTIONS}
        self.rejected.update({('odometry', r): 0 for r in ODOMETRY_REJECTIONS})
        self.latency = LatencyLog()       # MPC step and whole tick [s]
        self._next_tick_ns = None
        self._last_odometry_wall = None
        self._started_wall = time.monotonic()
        self.pub_command = self.create_lifecycle_publisher(
            JointState, c['command_topic'], qos_profile(c['output_qos'], 10))
        self.pub_diagnostics = self.create_lifecycle_publisher(DiagnosticArray,
                                                               '/diagnostics', 10)
        self._lifecycle_publishers = [self.pub_command, self.pub_diagnostics]
        self.get_logger().info(
            f"compensating point ({c['point_x_m']:g}, {c['point_y_m']:g}) m at "
            f"{c['rate_hz']:g} Hz, horizon {c['horizon_s']:g} s, stroke {c['stroke_m']:g} m,"
            f" {c['max_velocity_m_s']:g} m/s, {c['max_acceleration_m_s2']:g} m/s^2")
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state):
        """Subscribe, start the control timer (node clock) and /diagnostics (steady clock)."""
        c = self._config()
        self._next_tick_ns = None        # an inactive spell is not a missed tick
        forecast_qos = qos_profile(c['forecast_qos'], c['qos_depth'])
        self._active_subscriptions = [
            self.create_subscription(Odometry, c['odometry_topic'], self.on_odometry,
                                     qos_profile(c['input_qos'], c['qos_depth']), raw=True),
            self.create_subscription(JointTrajectory, c['forecast_topic'], self.on_forecast,
                                     forecast_qos),
            self.create_subscription(JointTrajectory, c['lower_topic'],
                                     lambda msg: self.on_band('lower', msg), forecast_qos),
            self.create_subscription(JointTrajectory, c['upper_topic'],
                                     lambda msg: self.on_band('upper', msg), forecast_qos)]
        self._active_timers = [
            self.create_timer(self.dt, self.on_tick),
            self.create_timer(c['diagnostics_period_s'], self.publish_diagnostics,
                              clock=Clock(clock_type=ClockType.STEADY_TIME))]
        return super().on_activate(state)

    def on_deactivate(self, state):
        """Unsubscribe and stop the timers; keep the MPC and the last forecast."""
        self._stop()
        return super().on_deactivate(state)

    def _stop(self):
        for subscription in self._active_subscriptions:
            self.destroy_subscription(subscription)
        for timer in self._active_timers:
            self.destroy_timer(timer)
        self._active_subscriptions, self._active_timers = [], []

    def _release(self):
        """Drop the MPC and the publishers."""
        self._stop()
        for publisher in self._lifecycle_publishers:
            if hasattr(publisher, 'handle'):
                self.destroy_lifecycle_publisher(publisher)
        self._lifecycle_publishers = []
        self.compensator = None
        self.preview_source = None

    # -- inputs ----------------------------------------------------------------------------
    def _reject(self, source, reason, text):
        self.rejected[(source, reason)] += 1
        self._events.warn(f'{source} {reason}', f'rejected a {source} message: {text}')

    def on_odometry(self, raw):
        """Handle one serialized nav_msgs/Odometry: the point's measured vertical motion."""
        if self.compensator is None:
            return
        try:
            try:
                stamp, fields = decode_input('odometry', raw)
            except (ValueError, TypeError, AttributeError) as error:
                self._reject('odometry', 'malformed', str(error))
                return
            reason = self._odometry.check(fields)
            if reason is not None:
                self._reject('odometry', reason, f'{reason} values at stamp {stamp / NS:.3f} s')
                return
            if self.measurement is not None and stamp <= self.measurement[0]:
                if stamp < self.measurement[0] - NS * self._config()['stale_timeout_s']:
                    self._jump_back(stamp)       # a replay that starts over
                else:
                    self._reject('odometry', 'out_of_order', f'stamp {stamp / NS:.3f} s not '
                                 f'after {self.measurement[0] / NS:.3f} s')
                    return
            heave, roll, pitch = self._odometry.one(fields)
            self.measurement = (stamp, float(point_vertical_motion(heave, roll, pitch,
                                                                   self.point)))
            self.counts['odometry'] += 1
            self._last_odometry_wall = time.monotonic()
            due = self._next_tick_ns
            if due is not None and due <= stamp <= self.now_ns() + self._dt_ns:
                self._step_until(stamp)      # the measurement of a due instant is in
        except Exception as error:  # never let one message kill the node
            self._internal_error('odometry', error)

    def _jump_back(self, stamp):
        self._events.warn('jump', f'odometry stamp jumped back to {stamp / NS:.3f} s; '
                          'forecast dropped')
        self.preview_source.forget()

    def on_forecast(self, msg):
        """Handle one forecast JointTrajectory."""
        if self.compensator is None:
            return
        try:
            arrays = trajectory_arrays(msg)
        except Rejected as rejected:
            self._reject('forecast', rejected.reason, str(rejected))
            return
        except Exception as error:
            self._internal_error('forecast', error)
            return
        self.counts['forecasts'] += 1
        self.preview_source.accept(*arrays)
        if self.preview_source.missing:
            self._events.warn('missing', 'forecast without '
                              f"{', '.join(self.preview_source.missing)}: reactive mode")

    def on_band(self, edge, msg):
        """Handle one band edge (``'lower'`` or ``'upper'``) JointTrajectory."""
        if self.compensator is None:
            return
        try:
            arrays = trajectory_arrays(msg)
        except Rejected as rejected:
            self._reject('forecast', rejected.reason, f'{edge} band: {rejected}')
            return
        except Exception as error:
            self._internal_error('band', error)
            return
        if self.preview_source.accept_edge(edge, *arrays):
            self.counts['bands'] += 1

    def _internal_error(self, where, error):
        self.counts['internal_errors'] += 1
        self._events.warn('internal', f'internal error on {where}: '
                          f'{type(error).__name__}: {error}')

    # -- control ---------------------------------------------------------------------------
    def now_ns(self):
        """Return the node clock's time [ns] (bag time with ``use_sim_time``)."""
        return self.get_clock().now().nanoseconds

    def on_tick(self):
        """Step the instants whose measurement is ``measurement_wait_s`` late (timer)."""
        if self.compensator is None or self.measurement is None:
            return
        try:
            self._step_until(self.now_ns() - self._wait_ns)
        except Exception as error:  # the next tick tries again
            self._internal_error('tick', error)

    def _step_until(self, until_ns):
        """Step the MPC at every control instant up to ``until_ns`` not yet stepped."""
        c = self._config()
        for instant_ns in self._due_instants(until_ns):
            self._step_at(instant_ns, c)

    def _due_instants(self, until_ns):
        """
        Return the control instants [ns] up to ``until_ns`` not yet stepped.

        The instants are the multiples of ``1 / rate_hz`` on the node clock: the MPC models
        one step per ``dt``, so steps a late executor (a loaded host) owes are caught up, up
        to :data:`MAX_CATCH_UP`; a longer silence, or time going back as far, starts again
        at the next instant and counts the instants lost as ``missed_ticks``.
        """
        due, step = self._next_tick_ns, self._dt_ns
        if due is None or abs(until_ns - due) >= MAX_CATCH_UP * step:
            if due is not None and until_ns > due:
                lost = (until_ns - due) // step
                self.counts['missed_ticks'] += lost
                self._events.warn('missed', f'{lost} control instants lost before '
                                  f'{until_ns / NS:.2f} s (the executor was late)')
            due = -(-until_ns // step) * step           # the next multiple of dt
        instants = list(range(due, until_ns + 1, step))
        self.counts['late_steps'] += max(len(instants) - 1, 0)
        self._next_tick_ns = due + len(instants) * step
        return instants

    def _step_at(self, instant_ns, c):
        """Choose the mode, step the MPC and publish the command of one control instant."""
        started = time.perf_counter()
        source = self.preview_source
        why = source.usable(instant_ns, c['horizon_s'], c['max_forecast_age_s'])
        preview = lower = upper = None
        if why is None:
            stamp_ns, measured = self.measurement
            preview, lower, upper = preview_at(source.forecast, instant_ns / NS,
                                               self.compensator.leads_s, measured,
                                               stamp_ns / NS, c['anchor_s'])
            if not c['use_band']:
                lower = upper = None
        self._set_mode(PREVIEW if why is None else REACTIVE, why)
        stepped = time.perf_counter()
        position, velocity, acceleration = self.compensator.step(
            self.measurement[1], preview=preview, lower=lower, upper=upper)
        step_s = time.perf_counter() - stepped
        if not np.all(np.isfinite((position, velocity, acceleration))):
            raise ValueError(f'non-finite command {(position, velocity, acceleration)}')
        self._check_limits(position, velocity, acceleration, c)
        command = JointState(name=[JOINT], position=[float(position)],
                             velocity=[float(velocity)], effort=[float(acceleration)])
        acts_ns = instant_ns + self._dt_ns        # the position is for the next dt
        command.header.stamp = Time(sec=acts_ns // NS, nanosec=acts_ns % NS)
        self.pub_command.publish(command)
        self.counts['commands'] += 1
        self.counts[f'{self.mode}_steps'] += 1
        self.latency.record(step_s, time.perf_counter() - started)

    def _set_mode(self, mode, why):
        if mode != self.mode:
            if mode == REACTIVE:
                self.counts['switches_to_reactive'] += 1
                self._events.warn('reactive', f'reactive mode: {why}')
            else:
                self.get_logger().info('preview mode: forecast in use')
        self.mode, self.why_reactive = mode, why

    def _check_limits(self, position, velocity, acceleration, c):
        """Count a command beyond a hard limit (the MPC must never give one)."""
        tolerance = 1e-6
        if (abs(position) > c['stroke_m'] * (1 + tolerance)
                or abs(velocity) > c['max_velocity_m_s'] * (1 + tolerance)
                or abs(acceleration) > c['max_acceleration_m_s2'] * (1 + tolerance)):
            self.counts['limit_hits'] += 1
            self._events.warn('limits', f'command beyond a hard limit: position {position}, '
                              f'velocity {velocity}, acceleration {acceleration}')

    # -- diagnostics -----------------------------------------------------------------------
    def diagnostics(self):
        """Return the node's health as a DiagnosticStatus."""
        c = self._config()
        now_ns = self.now_ns()
        problems = []
        if self.measurement is None:
            problems.append((ERROR, 'no odometry yet: no command'))
        elif time.monotonic() - self._last_odometry_wall > c['stale_timeout_s']:
            problems.append((ERROR, 'stale odometry: commanding on the last measurement '
                             f'({time.monotonic() - self._last_odometry_wall:.1f} s old)'))
        if self.mode == REACTIVE:
            problems.append((WARN, f'reactive: {self.why_reactive}'))
        if self.counts['limit_hits'] or self.counts['internal_errors']:
            problems.append((ERROR, f"{self.counts['limit_hits']} commands beyond a limit, "
                             f"{self.counts['internal_errors']} internal errors"))
        level = max((lvl for lvl, _ in problems), default=OK)
        message = '; '.join(r for _, r in problems) or 'preview: forecast in use'
        step, step_p99, tick, tick_p99 = self.latency.summary()
        age = self.preview_source.age_s(now_ns)
        measured_age = (None if self.measurement is None
                        else (now_ns - self.measurement[0]) / NS)
        values = [('mode', self.mode), ('forecast_age_s', fmt(age)),
                  ('measurement_age_s', fmt(measured_age)),
                  ('band_in_use', str(c['use_band'] and self.preview_source.band
                                      and self.mode == PREVIEW).lower()),
                  ('step_ms_median', fmt(step * 1e3)), ('step_ms_p99', fmt(step_p99 * 1e3)),
                  ('tick_ms_median', fmt(tick * 1e3)), ('tick_ms_p99', fmt(tick_p99 * 1e3))]
        values += [(name, str(count)) for name, count in self.counts.items()]
        values += [(f'compensator_{name}', str(count))
                   for name, count in self.compensator.counters.items()]
        values += [(f'rejected_{source}_{reason}', str(count))
                   for (source, reason), count in self.rejected.items()]
        return DiagnosticStatus(level=bytes([level]), name=f'{self.get_name()}: heave compensator',
                                message=message, hardware_id='ship',
                                values=[KeyValue(key=k, value=v) for k, v in values])

    def _diagnostics_failed(self, error):
        self._internal_error('diagnostics', error)


def main(args=None):
    """Run the compensator until SIGINT, SIGTERM or the shutdown transition; return 0, or 2."""
    return run_node(NODE_NAME, HeaveCompensatorNode, args, timeout_s=0.2)


if __name__ == '__main__':
    sys.exit(main())
