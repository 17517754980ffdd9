# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
The rclpy plumbing the package's nodes share: parameter contract, lifecycle, logging, main.

- :class:`ContractLifecycleNode`: a lifecycle node whose parameters are a contract (a
  ``SCHEMA`` of :mod:`ship_dmd_forecast.config` parameters and its ``validate``): it declares
  them with their descriptors, refuses a change the contract rejects (with the contract's
  reason), reports the ranges in ``describe_parameter``, turns an exception in ``configure``
  into a logged failure, releases everything on ``cleanup``, ``shutdown`` and ``error``, and
  publishes ``/diagnostics``. The forecaster and the heave compensator derive from it.
- :func:`decode_input`: the stamp and fields of a serialized motion input (odometry,
  rudder, propeller), read from the CDR or, in another encapsulation, by rclpy.
- :class:`EventLog`: log the first event of a kind, then at most every 30 s.
- :func:`qos_profile`: the QoS of an ``input_qos`` / ``output_qos`` choice.
- :func:`make_executor`: the executor of an ``executor`` parameter.
- :func:`run_node`: the ``main()`` of a node: spin it until SIGINT, SIGTERM (exit code 0)
  or its shutdown transition; a bad parameter is exit code 2 and one line on stderr
  (:func:`ship_dmd_forecast.executable.run_main`).
"""
import time

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                ParameterType, SetParametersResult)
from rclpy.exceptions import InvalidParameterValueException
from rclpy.executors import SingleThreadedExecutor
from rclpy.lifecycle import LifecycleNode, TransitionCallbackReturn
from rclpy.qos import (DurabilityPolicy, HistoryPolicy, qos_profile_system_default, QoSProfile,
                       ReliabilityPolicy)
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState
from ship_dmd_forecast.executable import ros_session, run_main, spin
from ship_dmd_forecast.messages import fields_from_cdr, fields_from_message, stamp_ns

#: ROS message type of each input kind.
MESSAGE_TYPES = {'odometry': Odometry, 'rudder': JointState, 'propeller': WrenchStamped}
_ROS_TYPES = {int: ParameterType.PARAMETER_INTEGER, float: ParameterType.PARAMETER_DOUBLE,
              bool: ParameterType.PARAMETER_BOOL, str: ParameterType.PARAMETER_STRING,
              tuple: ParameterType.PARAMETER_STRING_ARRAY}


def descriptor(parameter):
    """
    Return the ROS descriptor of a contract parameter, without its range.

    The range goes in ``additional_constraints`` as words, and
    :meth:`ContractLifecycleNode.describe_parameter` reports it as an ``integer_range`` or
    ``floating_point_range``. rclpy checks a stored range before the node's validation
    callback and answers with a generic reason, so the stored descriptor leaves the range to
    the contract, whose reason names the rule broken.
    """
    unit = f' [{parameter.unit}]' if parameter.unit else ''
    return ParameterDescriptor(name=parameter.name, type=_ROS_TYPES[parameter.value_type],
                               description=parameter.description + unit,
                               additional_constraints=parameter.constraints,
                               read_only=parameter.read_only)


def with_range(described, parameter):
    """Return ``described`` with the range of contract ``parameter``, where it has one."""
    if parameter.value_type is int:
        described.integer_range = [IntegerRange(from_value=int(parameter.low),
                                                to_value=int(parameter.high), step=1)]
    elif parameter.value_type is float and parameter.high is not None:
        described.floating_point_range = [FloatingPointRange(
            from_value=float(parameter.low), to_value=float(parameter.high), step=0.0)]
    return described


def qos_profile(choice, depth):
    """Return the QoS profile of an ``input_qos``/``output_qos`` choice with ``depth``."""
    if choice == 'sensor_data':
        return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                          reliability=ReliabilityPolicy.BEST_EFFORT,
                          durability=DurabilityPolicy.VOLATILE)
    if choice == 'reliable':
        return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                          reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.VOLATILE)
    return qos_profile_system_default


def decode_input(kind, raw):
    """
    Return ``(stamp [ns], fields)`` of one serialized input message of ``kind``.

    :func:`~ship_dmd_forecast.messages.fields_from_cdr` reads the CDR; a message in another
    encapsulation is deserialized by rclpy. A malformed message raises ValueError,
    AttributeError, TypeError or IndexError.
    """
    decoded = fields_from_cdr(kind, raw)
    if decoded is None:     # another encapsulation: rclpy decodes it
        msg = deserialize_message(raw, MESSAGE_TYPES[kind])
        decoded = stamp_ns(msg), fields_from_message(kind, msg)
    return decoded


class EventLog:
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


class ContractLifecycleNode(LifecycleNode):
    """
    A lifecycle node whose parameters are a contract; see the module documentation.

    A subclass implements ``_configure()`` (returns a ``TransitionCallbackReturn``; an
    exception fails the transition after ``_release()``), ``_release()`` (drop what
    ``configure`` built; safe to call twice), ``diagnostics()`` (one DiagnosticStatus) and
    ``_diagnostics_failed(error)``, keeps its ``/diagnostics`` publisher in
    ``pub_diagnostics``, and calls :meth:`_autostart` at the end of its ``__init__``.

    Parameters
    ----------
    node_name : str
        Name of the node.
    schema : dict
        Contract parameters by name, in declaration order.
    validate : callable
        ``validate(config) -> str or None``: why a full set of values is invalid.
    **kwargs
        Passed to :class:`rclpy.lifecycle.LifecycleNode` (e.g. ``parameter_overrides``).

    Raises
    ------
    ValueError
        If the initial parameter values are invalid, or (:meth:`_autostart`) ``autostart``
        is set and the configuration fails.

    Attributes
    ----------
    finalized : bool
        Whether the shutdown transition is done (:func:`run_node` then returns).

    """

    def __init__(self, node_name, schema, validate, **kwargs):
        """Declare and validate the parameters."""
        super().__init__(node_name, **kwargs)
        self._schema = schema
        self._validate = validate
        try:
            for parameter in schema.values():
                default = parameter.default
                self.declare_parameter(parameter.name,
                                       list(default) if parameter.value_type is tuple else default,
                                       descriptor(parameter))
        except InvalidParameterValueException as error:
            raise ValueError(f'invalid parameter: {error}') from None
        reason = validate(self._config())
        if reason:
            raise ValueError(f'invalid parameter: {reason}')
        self.add_on_set_parameters_callback(self._check_parameters)
        self._events = EventLog(self.get_logger())
        self._configure_error = None
        self.finalized = False

    def _autostart(self):
        """Configure and activate with ``autostart``; ValueError if configuring fails."""
        if self.get_parameter('autostart').value:
            if self.trigger_configure() != TransitionCallbackReturn.SUCCESS:
                raise ValueError(f'configuration failed: {self._configure_error}')
            self.trigger_activate()

    def describe_parameter(self, name):
        """Return the descriptor of ``name``, with the contract's range where it has one."""
        described = super().describe_parameter(name)
        parameter = self._schema.get(name)
        if parameter is None:
            return described
        copy = ParameterDescriptor()
        for field in ParameterDescriptor.get_fields_and_field_types():
            setattr(copy, field, getattr(described, field))
        return with_range(copy, parameter)

    def _config(self):
        return {name: self.get_parameter(name).value for name in self._schema}

    def _check_parameters(self, parameters):
        config = self._config()
        config.update({p.name: p.value for p in parameters if p.name in self._schema})
        reason = self._validate(config)
        return SetParametersResult(successful=reason is None, reason=reason or '')

    # -- lifecycle -----------------------------------------------------------------------
    def on_configure(self, state):
        """Configure (the subclass's ``_configure``); an exception fails it, logged."""
        # rclpy turns an exception escaping a transition callback into ERROR without a word
        try:
            return self._configure()
        except Exception as error:
            self._release()
            self._configure_error = f'{type(error).__name__}: {error}'
            self.get_logger().error(f'configure failed: {self._configure_error}')
            return TransitionCallbackReturn.FAILURE

    def on_cleanup(self, state):
        """Drop what ``configure`` built."""
        self._release()
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state):
        """Release everything before finalizing; :func:`run_node` then returns."""
        self._release()
        self.finalized = True
        return TransitionCallbackReturn.SUCCESS

    def on_error(self, state):
        """Release everything; the node returns to unconfigured."""
        self._release()
        return TransitionCallbackReturn.SUCCESS

    def publish_diagnostics(self):
        """Publish /diagnostics (timer callback, while active)."""
        try:
            msg = DiagnosticArray()
            msg.header.stamp = self.get_clock().now().to_msg()
            msg.status = [self.diagnostics()]
            self.pub_diagnostics.publish(msg)
        except Exception as error:  # diagnostics must not stop the node
            self._diagnostics_failed(error)


def make_executor(kind):
    """Return the executor of an ``executor`` parameter: ``events`` or single-threaded."""
    if kind == 'events':
        from rclpy.experimental import EventsExecutor
        return EventsExecutor()
    return SingleThreadedExecutor()


def run_node(name, make_node, args=None, executor=None, prepare=None, timeout_s=0.1):
    """
    Run a node until SIGINT, SIGTERM or its shutdown transition; return the exit code.

    Parameters
    ----------
    name : str
        Executable name, prefixed to an error message.
    make_node : callable
        ``make_node() -> rclpy.node.Node``, called after ``rclpy.init``; a ValueError (a
        bad parameter) is exit code 2.
    args : list of str, optional
        Full command line (``sys.argv`` when None).
    executor : str, optional
        ``events`` or ``single_threaded``; None: the node's ``executor`` parameter.
    prepare : callable, optional
        ``prepare(node)``, called before spinning.
    timeout_s : float
        Timeout of one ``spin_once`` [s]: how long a stop may wait when nothing arrives.

    Returns
    -------
    int
        0, or 2 on a bad parameter.

    """
    def body(argv):
        with ros_session(argv):
            node = make_node()
            try:
                if prepare is not None:
                    prepare(node)
                spinning = make_executor(executor or node.get_parameter('executor').value)
                spinning.add_node(node)
                spin(spinning, until=lambda: getattr(node, 'finalized', False),
                     timeout_s=timeout_s)
            finally:
                node.destroy_node()
        return 0
    return run_main(name, body, args, handle_sigterm=False)
