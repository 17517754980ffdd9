# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
The ``heave_compensator`` node's configuration contract: every parameter, declared once.

This module imports no ROS. It reuses the machinery of :mod:`ship_dmd_forecast.config`
(:class:`~ship_dmd_forecast.config.Parameter`, its validation and its words for the ranges),
so the node's ROS descriptors, ``ros2 param describe`` and the reasons given for a rejected
value read as the forecaster's do. The values of the 5415M case are in
``config/heave_compensator.yaml``; docs/heave_compensator.md explains each group.

Which parameters can change at run time: the ones the controller reads at every step (the
forecast age limit, the preview's anchor, the use of the band, the stale timeout). The ones
that shape the QP or its predictions (rate, horizon, point, limits, latency, lag, the
no-preview model) and the topics are read-only:
the QP is built once (:class:`ship_dmd_forecast.control.HeaveCompensator`), and a changed
limit would need a new one, which a running actuator should not get silently.
"""
from ship_dmd_forecast import config as contract
from ship_dmd_forecast.config import EXECUTORS, QOS_CHOICES
from ship_dmd_forecast.control.compensator import NO_PREVIEW_MODELS

#: Joint name of the actuator in the sensor_msgs/JointState command.
JOINT = 'compensator'
#: Forecast variables the preview needs (joint names of the forecast trajectory).
MOTIONS = ('heave', 'roll', 'pitch')
#: Largest magnitude of a deck-point coordinate [m] (a ship is not a kilometre long).
POINT_LIMIT_M = 1000.0


_p = contract._p       # the forecaster contract's constructor


def _positive(name, default, unit, description, **kwargs):
    return _p(name, float, default, unit, description, low=0.0, open_low=True, **kwargs)


def _topic(name, default, description, **kwargs):
    return _p(name, str, default, '', description, check='topic', read_only=True, **kwargs)


#: Every heave-compensator parameter, in declaration order.
PARAMETERS = (
    _positive('rate_hz', 10.0, 'Hz', 'control rate: one MPC step per control instant, the '
              'multiples of 1 / rate_hz on the node clock (sim time with use_sim_time)',
              read_only=True),
    _positive('horizon_s', 32.0, 's', 'MPC prediction horizon (steps = horizon_s * rate_hz)',
              read_only=True),
    _p('point_x_m', float, 0.0, 'm', 'compensated deck point, x forward of the odometry '
       'reference point (REP 103 base_link)', low=-POINT_LIMIT_M, high=POINT_LIMIT_M,
       read_only=True),
    _p('point_y_m', float, 0.0, 'm', 'compensated deck point, y to port',
       low=-POINT_LIMIT_M, high=POINT_LIMIT_M, read_only=True),
    _positive('stroke_m', 1.0, 'm', 'hard position limit of the actuator: |position| <= '
              'stroke_m', read_only=True),
    _positive('max_velocity_m_s', 1.0, 'm/s', 'hard velocity limit of the actuator',
              read_only=True),
    _positive('max_acceleration_m_s2', 1.0, 'm/s^2', 'hard acceleration limit of the '
              'actuator', read_only=True),
    _p('measurement_wait_s', float, 0.1, 's', 'a control instant is stepped when odometry '
       'stamped at or after it arrives, or by the timer this long after it (odometry late '
       'or lost: the last measurement is used)', low=0.0, high=10.0, read_only=True),
    _p('latency_s', float, 0.0, 's', 'measurement latency the MPC compensates (odometry '
       'age at the step)', low=0.0, read_only=True),
    _p('actuator_lag_s', float, 0.0, 's', 'first-order lag of the actuator that the MPC '
       'models (0: the command is followed exactly)', low=0.0, read_only=True),
    _p('no_preview', str, 'extrapolate', '', 'point motion predicted without a forecast (and '
       'blended with the forecast by its band): extrapolate (the measured velocity, decaying '
       'over extrapolation_s) or hold (the last measurement)', choices=NO_PREVIEW_MODELS,
       read_only=True),
    _positive('extrapolation_s', 1.0, 's', 'decay time of the extrapolated velocity of '
              'no_preview extrapolate', read_only=True),
    _positive('max_forecast_age_s', 40.0, 's', 'a forecast whose last observed sample is '
              'older than this, on the node clock, is not used: the node steps reactively '
              '(no preview) until a fresh one arrives'),
    _p('anchor_s', float, 2.0, 's', 'the preview is shifted by the measured point motion '
       'minus the forecast at the measurement, the shift decaying over this time '
       '(ship_dmd_forecast.control.closed_loop.preview_at); 0: no shift', low=0.0),
    _p('use_band', bool, True, '', 'pass the forecast band (~/forecast/lower and upper of '
       'the same forecast) to the MPC; false: the point forecast only'),
    _positive('stale_timeout_s', 2.0, 's', 'wall time without odometry before the '
              'measurement is reported stale'),
    _topic('odometry_topic', '/ship/odometry', 'nav_msgs/Odometry input (the measurement)'),
    _topic('forecast_topic', '/forecaster/forecast/trajectory', 'trajectory_msgs/'
           'JointTrajectory forecast; joints heave, roll and pitch are needed'),
    _topic('lower_topic', '/forecaster/forecast/lower', 'lower edge of the forecast band'),
    _topic('upper_topic', '/forecaster/forecast/upper', 'upper edge of the forecast band'),
    _topic('command_topic', '~/command', 'sensor_msgs/JointState command output (joint '
           f'{JOINT!r}: position [m], velocity [m/s], effort = acceleration [m/s^2])'),
    _p('input_qos', str, 'sensor_data', '', 'odometry QoS: sensor_data (best effort), '
       'reliable or system_default', choices=QOS_CHOICES, read_only=True),
    _p('forecast_qos', str, 'reliable', '', 'QoS of the forecast and band subscriptions '
       '(the forecaster publishes them reliable)', choices=QOS_CHOICES, read_only=True),
    _p('qos_depth', int, 10, 'messages', 'history depth of the subscriptions', low=1,
       high=10000, read_only=True),
    _p('output_qos', str, 'reliable', '', 'command QoS: reliable, sensor_data or '
       'system_default', choices=QOS_CHOICES, read_only=True),
    _positive('diagnostics_period_s', 1.0, 's', 'period of /diagnostics (steady clock)',
              read_only=True),
    _p('executor', str, 'single_threaded', '', 'executor of main(): single_threaded or '
       'events (rclpy.experimental.EventsExecutor; in a check it fired a 10 Hz sim-time timer '
       'at 14 Hz)', choices=EXECUTORS, read_only=True),
    _p('autostart', bool, True, '', 'configure and activate the lifecycle node at start-up '
       '(false: wait for change_state)', read_only=True),
)

#: Parameters by name.
SCHEMA = {parameter.name: parameter for parameter in PARAMETERS}


def defaults():
    """Return a new dict of every compensator parameter's default value."""
    return contract.defaults(PARAMETERS)


def validate(config):
    """Return the first reason why compensator parameter values are invalid, or ``None``."""
    return contract.validate(config, SCHEMA)
