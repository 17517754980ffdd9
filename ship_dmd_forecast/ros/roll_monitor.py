# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
MPC-side example: watch the predicted roll in ``~/forecast/trajectory``.

``roll_monitor`` subscribes to the forecaster's JointTrajectory and, for every forecast,
logs the largest predicted absolute value of one variable (default ``roll``) over the
horizon, when it is predicted to happen (bag/ROS time = ``header.stamp`` +
``time_from_start``) and whether it exceeds a limit. It is the reference for writing a
consumer: find the variable by name in ``joint_names`` (never by position), take timing
from ``header.stamp`` and ``time_from_start`` (never from the arrival time).

With ``method: auto`` (the default) the forecaster also publishes its prediction interval
(``~/forecast/lower`` and ``~/forecast/upper``, same stamp and timing); the monitor then
logs, with the peak, the probability that the variable exceeds its limit somewhere over the
horizon (:func:`exceedance_probability`) and words from that probability
(:func:`verdict`: ``ok`` below 0.1, ``caution`` below 0.5, ``WARNING`` from 0.5). Without a
band it can only say whether the point forecast is above the limit.

Parameters: ``trajectory_topic`` (default ``/forecaster/forecast/trajectory``; the band
topics are its siblings ``lower`` and ``upper``), ``variable`` (``roll``), ``limit`` (0.35
rad, about 20 deg; in the variable's SI unit), ``interval_level`` (the forecaster's, 0.9),
``degrees`` (print angles in degrees, default true).
"""
import math
import sys

import numpy as np
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from scipy.stats import norm
from ship_dmd_forecast.messages import NS
from ship_dmd_forecast.ros.node_support import run_node
from trajectory_msgs.msg import JointTrajectory


def peak(msg, variable):
    """
    Return (peak |value|, signed value, lead time [s], absolute time [s]) or None.

    Parameters
    ----------
    msg : trajectory_msgs.msg.JointTrajectory
        One forecast.
    variable : str
        Joint name to inspect.

    """
    names = list(msg.joint_names)
    if variable not in names or not msg.points:
        return None
    j = names.index(variable)
    values = np.array([p.positions[j] for p in msg.points])
    k = int(np.argmax(np.abs(values)))
    lead = msg.points[k].time_from_start.sec + msg.points[k].time_from_start.nanosec / NS
    issued = msg.header.stamp.sec + msg.header.stamp.nanosec / NS
    return abs(values[k]), float(values[k]), lead, issued + lead


def exceedance_probability(forecast, lower, upper, limit, level):
    """
    Probability that ``|x|`` exceeds ``limit`` at some step of the horizon.

    The band at ``level`` is read as a Gaussian error of deviation
    ``sigma_k = (upper_k - lower_k) / (2 z)``, ``z`` the two-sided normal quantile of
    ``level``, and the errors of one forecast as one common standardised error ``Z``
    (``x_k = forecast_k + sigma_k Z``): a forecast that is high is high all along, which
    is how the errors of a model forecast behave over a few waves. Then ``|x|`` exceeds the
    limit somewhere iff ``Z > min_k (limit - forecast_k) / sigma_k`` or
    ``Z < max_k (-limit - forecast_k) / sigma_k``, which gives a closed form. With
    independent errors the probability would be higher; it is never lower than the largest
    single-step probability, which this form is at least.

    Parameters
    ----------
    forecast, lower, upper : array_like, shape (steps,)
        Forecast and its interval, the variable's unit.
    limit : float
        Limit of ``|x|``, same unit, > 0.
    level : float
        Coverage of the interval, in (0, 1).

    Returns
    -------
    float
        Probability in [0, 1].

    """
    forecast, lower, upper = (np.asarray(a, dtype=float) for a in (forecast, lower, upper))
    z = norm.ppf(0.5 + level / 2.0)
    sigma = np.maximum((upper - lower) / (2.0 * z), 1e-300)
    above = float(np.min((limit - forecast) / sigma))
    below = float(np.max((-limit - forecast) / sigma))
    if below >= above:
        return 1.0
    return float(min(1.0, norm.sf(above) + norm.cdf(below)))


#: P(exceed) from which the words are ``caution`` and ``WARNING``.
CAUTION_PROBABILITY = 0.1
WARNING_PROBABILITY = 0.5


def verdict(magnitude, limit, probability=None):
    """
    Return the words of one forecast: from its exceedance probability when there is one.

    A point forecast that exceeds the limit has ``probability > 0.5`` (its own step's error
    is below the median), so the words never contradict the peak either.

    Parameters
    ----------
    magnitude, limit : float
        Predicted peak ``|x|`` and the limit, same unit.
    probability : float or None
        :func:`exceedance_probability` of the forecast, None without a band.

    Returns
    -------
    str
        ``ok``, ``caution`` or ``WARNING``; without a band ``below limit`` or ``ABOVE LIMIT``.

    """
    if probability is None:
        return 'ABOVE LIMIT' if magnitude > limit else 'below limit'
    if probability >= WARNING_PROBABILITY:
        return 'WARNING'
    return 'caution' if probability >= CAUTION_PROBABILITY else 'ok'


class RollMonitor(Node):
    """Logs the predicted peak of one variable for every forecast."""

    def __init__(self):
        """Declare parameters and subscribe."""
        super().__init__('roll_monitor')
        topic = self.declare_parameter('trajectory_topic',
                                       '/forecaster/forecast/trajectory').value
        self.variable = self.declare_parameter('variable', 'roll').value
        self.limit = self.declare_parameter('limit', 0.35).value
        self.degrees = self.declare_parameter('degrees', True).value
        self.level = self.declare_parameter('interval_level', 0.9).value
        self.received = 0
        self.last = None
        self.probability = None
        self._warned = False
        self._bands_seen = False
        self._latest = {}
        qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        self.create_subscription(JointTrajectory, topic, self.on_trajectory, qos)
        base = topic.rsplit('/', 1)[0]
        for band in ('lower', 'upper'):
            self.create_subscription(JointTrajectory, f'{base}/{band}',
                                     lambda msg, band=band: self.on_band(band, msg), qos)

    def on_trajectory(self, msg):
        """Log the predicted peak of ``variable`` in one forecast."""
        self.received += 1
        result = peak(msg, self.variable)
        if result is None:
            if not self._warned:
                self.get_logger().warning(f'no {self.variable!r} in joint_names '
                                          f'{list(msg.joint_names)}')
                self._warned = True
            return
        self.last = result
        self.probability = None
        if not self._bands_seen:      # a paper-mode forecaster: no band will follow
            self._report(None)
        self._latest['forecast'] = msg
        self._band_probability()

    def on_band(self, band, msg):
        """Keep the latest lower or upper band; report once all three match."""
        self._bands_seen = True
        self._latest[band] = msg
        self._band_probability()

    def _report(self, probability):
        """Log the last peak, with its exceedance probability if known, and the words."""
        magnitude, value, lead, when = self.last
        scale, unit = (180.0 / math.pi, 'deg') if self.degrees else (1.0, '')
        risk = '' if probability is None else f', P(exceed) {probability:.2f}'
        self.get_logger().info(
            f'predicted max |{self.variable}| {magnitude * scale:.2f} {unit} '
            f'({value * scale:+.2f}) in {lead:.1f} s (t = {when:.1f} s), '
            f'limit {self.limit * scale:.1f} {unit}{risk}: '
            f'{verdict(magnitude, self.limit, probability)}')

    def _band_probability(self):
        msgs = [self._latest.get(k) for k in ('forecast', 'lower', 'upper')]
        if any(m is None for m in msgs) or len({(m.header.stamp.sec, m.header.stamp.nanosec)
                                                for m in msgs}) != 1:
            return
        names = list(msgs[0].joint_names)
        if self.variable not in names:
            return
        j = names.index(self.variable)
        series = [[p.positions[j] for p in m.points] for m in msgs]
        self.probability = exceedance_probability(*series, self.limit, self.level)
        self._latest.clear()
        if self.last is not None:
            self._report(self.probability)


def main(args=None):
    """Run the monitor until SIGINT or SIGTERM; return 0 (2 on a bad parameter)."""
    return run_node('roll_monitor', RollMonitor, args, executor='single_threaded')


if __name__ == '__main__':
    sys.exit(main())
