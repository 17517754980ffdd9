# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
The forecaster's configuration contract: every parameter, declared once, and shared defaults.

This module imports no ROS. The ``forecaster`` node declares its ROS parameters from
:data:`PARAMETERS` (type, default, description with unit, range or choices, read-only), and
the node, :class:`ship_dmd_forecast.engine.ForecastEngine`, the offline study (``evaluate``)
and the bag-to-grid adapter all validate through :func:`validate` / :func:`complete`, so a
value accepted in one place is accepted everywhere, with the same reason when it is not.
The one time constant, nanoseconds per second, belongs to the message contract
(:data:`ship_dmd_forecast.messages.NS`).

Each parameter also states what a change at run time costs (:attr:`Parameter.restarts`):

- ``'grid'``: the grid resampler is rebuilt, the buffer empties and the forecaster warms up
  again (the state's variables, the grid step, the gap rule);
- ``'model'``: the forecasting model and the live skill are rebuilt on the next refit; the
  buffer is kept (window length, orders, horizon);
- ``'inputs'``: the input subscriptions are recreated (topic names, QoS);
- ``None``: the new value is simply used from then on.

A ``'grid'`` change also rebuilds the model (its window depends on the grid).
"""
from dataclasses import dataclass
import math
import re
from typing import Optional, Tuple

from ship_dmd_forecast.grid import SAMPLINGS
from ship_dmd_forecast.quiescence import parse_limits, PRESETS
from ship_dmd_forecast.variables import REGISTRY, resolve
#: Grid steps per encounter wave: the paper's 32 samples per wave.
SAMPLES_PER_WAVE = 32
#: Variable whose up-crossing period estimates the encounter period when it is not given.
TE_VARIABLE = 'pitch'
#: Default longest accepted interval between two messages of a topic, in grid steps.
MAX_GAP_STEPS = 4
#: The 5415M state of the paper (default of ``variables``).
DEFAULT_VARIABLES = ('surge', 'sway', 'heave', 'roll', 'pitch', 'yaw', 'rudder')
#: Quality-of-service choices of the node's inputs and outputs.
QOS_CHOICES = ('sensor_data', 'reliable', 'system_default')
#: Executors the node's ``main()`` can spin.
EXECUTORS = ('single_threaded', 'events')
#: Values of ``selection_worker``: where ``method: auto`` runs its selection jobs.
SELECTION_WORKERS = ('process', 'thread')
#: Forecasting methods of the node: the self-tuning forecaster, or the paper's fixed ADMD.
METHODS = ('auto', 'paper')
#: What a run-time change of a parameter rebuilds (see the module documentation).
RESTARTS = ('grid', 'model', 'inputs', None)

# ROS 2 topic names: tokens of letters, digits and underscores, separated by '/', optionally
# starting with '/' or '~/', no repeated underscores
# (http://design.ros2.org/articles/topic_and_service_names.html; substitutions such as
# '{node}' are not accepted).
_TOPIC_NAME = re.compile(r'^(~(/|$)|/)?([A-Za-z_][A-Za-z0-9_]*)(/[A-Za-z_][A-Za-z0-9_]*)*$')


@dataclass(frozen=True)
class Parameter:
    """
    One forecaster parameter of the contract.

    Attributes
    ----------
    name : str
        Parameter name (also the ROS parameter name).
    value_type : type
        ``int``, ``float``, ``bool``, ``str`` or ``tuple`` (a list of strings).
    default : object
        Default value.
    unit : str
        Unit of the value (``''`` when it has none).
    description : str
        What the value means.
    low, high : float, optional
        Inclusive bounds of a number (``None``: unbounded on that side).
    open_low : bool
        True when the lower bound itself is excluded (``value > low``).
    open_high : bool
        True when the upper bound itself is excluded (``value < high``).
    choices : tuple of str, optional
        Allowed values of a string.
    check : str, optional
        Name of a special rule: ``'variables'``, ``'variable'`` (a registry name) or
        ``'topic'`` (a ROS topic name).
    read_only : bool
        True when the value can only be given at start-up.
    restarts : {'grid', 'model', 'inputs', None}
        What a run-time change rebuilds.

    """

    name: str
    value_type: type
    default: object
    unit: str
    description: str
    low: Optional[float] = None
    high: Optional[float] = None
    open_low: bool = False
    open_high: bool = False
    choices: Optional[Tuple[str, ...]] = None
    check: Optional[str] = None
    read_only: bool = False
    restarts: Optional[str] = None

    @property
    def constraints(self):
        """Return the allowed values in words, e.g. ``'integer in 1..64'``."""
        if self.choices is not None:
            return f'one of {list(self.choices)}'
        if self.value_type is int:
            return f'integer in {self.low:g}..{self.high:g}'
        if self.value_type is float:
            if self.high is None:
                return f'finite number {">" if self.open_low else ">="} {self.low:g}'
            return (f'in {"(" if self.open_low else "["}{self.low:g}, '
                    f'{self.high:g}{")" if self.open_high else "]"}')
        if self.check == 'variables':
            return 'distinct names of the variable registry'
        if self.check == 'variable':
            return 'a name of the variable registry'
        if self.check == 'topic':
            return 'a ROS 2 topic name'
        if self.check == 'limits':
            return "'<quantity> abs|dev <threshold> [unit]' strings, one per quantity"
        return ''

    def reason(self, value):
        """
        Return why ``value`` is invalid for this parameter, or ``None``.

        Parameters
        ----------
        value : object
            Candidate value.

        Returns
        -------
        str or None
            ``'<name> must be ..., got ...'`` or the registry's message.

        """
        why = _reason(self, value)
        if why is None:
            return None
        return f'{self.name}{"" if why.startswith(":") else " "}{why}'


def _type_reason(parameter, value):
    wanted = parameter.value_type
    if wanted is float:
        ok = isinstance(value, (int, float)) and not isinstance(value, bool)
    elif wanted is int:
        ok = isinstance(value, int) and not isinstance(value, bool)
    elif wanted is tuple:
        ok = (isinstance(value, (list, tuple))
              and all(isinstance(item, str) for item in value))
    else:
        ok = isinstance(value, wanted)
    return None if ok else f'must be of type {wanted.__name__}, got {type(value).__name__}'


def _reason(parameter, value):
    why = _type_reason(parameter, value)
    if why is not None:
        return why
    if parameter.value_type is int and not parameter.low <= value <= parameter.high:
        return f'must be an integer in {parameter.low}..{parameter.high}, got {value}'
    if parameter.value_type is float:
        low, high = parameter.low, parameter.high
        above = value > low if parameter.open_low else value >= low
        below = high is None or (value < high if parameter.open_high else value <= high)
        if not (math.isfinite(value) and above and below):
            article = 'a ' if high is None else ''
            return f'must be {article}{parameter.constraints}, got {value}'
    if parameter.choices is not None and value not in parameter.choices:
        return f'must be one of {list(parameter.choices)}, got {value!r}'
    if parameter.check == 'variables':
        try:
            resolve(list(value))
        except ValueError as error:
            return f': {error}'
    if parameter.check == 'variable':
        if value not in REGISTRY:
            return f': unknown variable {value!r}; known: {sorted(REGISTRY)}'
    if parameter.check == 'topic' and (not _TOPIC_NAME.match(value) or '__' in value):
        return f': invalid topic name {value!r} (tokens of letters, digits and underscores)'
    if parameter.check == 'limits' and len(value):
        try:
            parse_limits(list(value))
        except ValueError as error:
            return f': {error}'
    return None


def _p(name, type_, default, unit, description, **kwargs):
    return Parameter(name=name, value_type=type_, default=default, unit=unit,
                     description=description, **kwargs)


#: Every forecaster parameter, in declaration order.
PARAMETERS = (
    _p('method', str, 'auto', '',
       'forecaster: auto (the recommendation: ship_dmd_forecast.auto.AutoForecaster, '
       'backtested selection with calibrated intervals, on history_waves) or paper (exactly '
       'the paper: ADMD with niw, nde, nts, stabilize)', choices=METHODS, restarts='model'),
    _p('history_waves', int, 256, 'encounter waves', 'history the auto method fits and '
       'backtests on (a full backtest of 7 variables on 256 waves peaks at about 140 MB, '
       'on 512 at 270 MB)', low=8, high=512, restarts='model'),
    _p('reselect_every', int, 8, 'refits',
       'auto: the full backtest (selection and interval calibration) runs every this many '
       'refits, off the refit path, and is used from the next refit on; every refit fits '
       'the chosen models on the new history', low=1, high=64),
    _p('modes_cpu_share', float, 0.01, 'fraction of one core',
       'auto: the modal table is recomputed after a full backtest only if its last '
       'computation took at most this share of the time since (the eigen-analysis of a '
       'long-memory VAR costs about half a second for KCS: a table about every minute)',
       low=0.0, high=1.0,
       open_low=True),
    _p('interval_level', float, 0.9, '', 'coverage of ~/forecast/lower and ~/forecast/upper '
       '(auto)', low=0.0, high=1.0, open_low=True, open_high=True, restarts='model'),
    _p('niw', int, 8, 'encounter waves', 'input (training) window of the paper method',
       low=1, high=64, restarts='model'),
    _p('nde', int, 2, '', 'backward-difference time derivatives in the state', low=0, high=4,
       restarts='model'),
    _p('nts', int, 2, '', 'time-shifted (Hankel) copies in the state', low=0, high=16,
       restarts='model'),
    _p('now', int, 4, 'encounter waves', 'forecast horizon', low=1, high=16,
       restarts='model'),
    _p('samples_per_wave', int, SAMPLES_PER_WAVE, 'grid steps per encounter wave',
       'grid resolution: dt = T_e / samples_per_wave', low=4, high=256, restarts='grid'),
    _p('encounter_period', float, 0.0, 's',
       'encounter period T_e; 0 = estimate online from te_variable', low=0.0,
       restarts='grid'),
    _p('te_variable', str, TE_VARIABLE, '',
       'variable whose up-crossing period estimates T_e', check='variable', restarts='grid'),
    _p('te_smoothing', int, 16, 'up-crossing intervals',
       'intervals in the median T_e estimate', low=1, high=256, restarts='grid'),
    _p('te_tolerance', float, 0.05, '',
       'relative change of the T_e estimate that re-grids the buffer', low=0.0, high=1.0,
       open_low=True, open_high=True),
    _p('variables', tuple, DEFAULT_VARIABLES, '',
       'state variables (ship_dmd_forecast.variables registry), in order', check='variables',
       restarts='grid'),
    _p('refit_every', int, 1, 'encounter waves', 'refit period', low=1, high=64,
       restarts='model'),
    _p('reissue_rows', int, 1, 'grid rows',
       'auto: between refits the forecast is issued again every this many grid rows, from '
       "the newest row with the last refit's models (no least squares; no calm-window "
       "report), so that a controller's preview starts from the last observation; 0: only "
       'at refits', low=0, high=256),
    _p('reissue_cpu_share', float, 0.25, 'fraction of one core',
       'auto: a re-issue is skipped (counted) until the wall time of the last one, its '
       'publication included, is at most this share of the time since it began, so that '
       'a node behind its input (a fast replay, a loaded machine) catches up instead of '
       'losing messages; 1: never skipped; offline use (evaluate, benches) makes every '
       're-issue', low=0.0, high=1.0, open_low=True),
    _p('stabilize', bool, True, '', 'set positive growth rates to zero (paper)',
       restarts='model'),
    _p('grid_sampling', str, 'mean', '',
       'a grid row is the mean of each input over its grid step (mean: uses every message) '
       'or the input interpolated at the row instant (interpolate)',
       choices=SAMPLINGS, restarts='grid'),
    _p('max_gap_s', float, 0.0, 's',
       'longest accepted interval between two messages of a topic; beyond it the grid '
       f'resets. 0 = {MAX_GAP_STEPS} grid steps', low=0.0, restarts='grid'),
    _p('stale_timeout_s', float, 2.0, 's',
       'wall time without a message before an input is reported stale', low=0.0,
       open_low=True),
    _p('skill_window', int, 10, 'forecasts', 'completed forecasts averaged in the live skill',
       low=1, high=1000, restarts='model'),
    _p('quiescence_limits', tuple, PRESETS['stanag4154'], '',
       'calm-window limits of ~/quiescence (docs/quiescence.md), e.g. "roll abs 2.5 deg" or '
       '"heave dev 0.5 m" (deviation from the recent mean); default STANAG 4154 helicopter '
       'deck limits; [] turns the assessment off', check='limits'),
    _p('quiescence_deck_x', float, 0.0, 'm', 'deck point of the deck_* limits, forward of '
       'the reference point', low=-1000.0, high=1000.0),
    _p('quiescence_deck_y', float, 0.0, 'm', 'deck point of the deck_* limits, to port of '
       'the reference point', low=-1000.0, high=1000.0),
    _p('quiescence_t_op_s', float, 0.0, 's',
       'minimum calm-window duration T_op; 0 = one encounter period', low=0.0),
    _p('quiescence_confidence', float, 0.9, '',
       'probability a start needs to count as a window (go / amber / no-go)', low=0.0,
       high=1.0, open_low=True, open_high=True),
    _p('quiescence_paths', int, 200, 'paths', 'joint scenario paths per assessment',
       low=10, high=5000),
    _p('quiescence_mean_waves', int, 8, 'encounter waves',
       'history of the recent mean of dev limits', low=1, high=256),
    _p('odometry_topic', str, '/ship/odometry', '', 'nav_msgs/Odometry input',
       check='topic', restarts='inputs'),
    _p('rudder_topic', str, '/ship/rudder', '', 'sensor_msgs/JointState input',
       check='topic', restarts='inputs'),
    _p('propeller_topic', str, '/ship/propeller', '', 'geometry_msgs/WrenchStamped input',
       check='topic', restarts='inputs'),
    _p('input_qos', str, 'sensor_data', '',
       'input QoS: sensor_data (best effort), reliable or system_default',
       choices=QOS_CHOICES, restarts='inputs'),
    _p('qos_depth', int, 10, 'messages', 'history depth of the input subscriptions',
       low=1, high=10000, restarts='inputs'),
    _p('output_qos', str, 'reliable', '', 'output QoS: reliable, sensor_data or system_default',
       choices=QOS_CHOICES, read_only=True),
    _p('diagnostics_period_s', float, 1.0, 's', 'period of /diagnostics (steady clock)',
       low=0.0, open_low=True, read_only=True),
    _p('executor', str, 'events', '',
       'executor of main(): events (rclpy.experimental.EventsExecutor, about 2.5x less CPU, '
       'see bench/bench_node.py) or single_threaded', choices=EXECUTORS, read_only=True),
    _p('blas_threads', int, 1, 'threads', 'BLAS threads of the process (0 = library default)',
       low=0, high=64, read_only=True),
    _p('selection_worker', str, 'process', '',
       'where method auto runs its full backtests: process (a worker process: no GIL '
       'shared with the refit, see ship_dmd_forecast.selection_worker) or thread',
       choices=SELECTION_WORKERS, read_only=True),
    _p('autostart', bool, True, '',
       'configure and activate the lifecycle node at start-up (false: wait for '
       'change_state)', read_only=True),
)

#: Parameters by name.
SCHEMA = {parameter.name: parameter for parameter in PARAMETERS}


def defaults(parameters=PARAMETERS):
    """Return a new dict of every parameter's default value (of ``parameters``, a contract)."""
    return {p.name: (list(p.default) if p.value_type is tuple else p.default) for p in parameters}


def validate(config, schema=None):
    """
    Return the first reason why parameter values are invalid, or ``None``.

    Parameters
    ----------
    config : dict
        Parameter name to value; names outside the contract are ignored.
    schema : dict of str to Parameter, optional
        The contract (default :data:`SCHEMA`, the forecaster's).

    Returns
    -------
    str or None

    """
    schema = SCHEMA if schema is None else schema
    for name, value in config.items():
        parameter = schema.get(name)
        if parameter is not None:
            reason = parameter.reason(value)
            if reason:
                return reason
    return None


def complete(overrides=None):
    """
    Return a full, validated configuration: the defaults updated with ``overrides``.

    Parameters
    ----------
    overrides : dict, optional
        Parameter name to value.

    Returns
    -------
    dict
        Every parameter of :data:`PARAMETERS`; ``variables`` as a list.

    Raises
    ------
    ValueError
        If a name is not a parameter or a value is invalid (the message says why).

    """
    overrides = dict(overrides or {})
    unknown = sorted(set(overrides) - set(SCHEMA))
    if unknown:
        raise ValueError(f'unknown parameter(s) {unknown}; known: {sorted(SCHEMA)}')
    config = defaults()
    config.update(overrides)
    reason = validate(config)
    if reason:
        raise ValueError(f'invalid parameter: {reason}')
    config['variables'] = list(config['variables'])
    return config


def restarts(changes):
    """
    Return what a set of changed parameters rebuilds.

    Parameters
    ----------
    changes : iterable of str
        Names of changed parameters.

    Returns
    -------
    set of str
        Subset of ``{'grid', 'model', 'inputs'}``; a grid restart implies a model rebuild.

    """
    what = {SCHEMA[name].restarts for name in changes if name in SCHEMA} - {None}
    if 'grid' in what:
        what.add('model')
    return what


def max_gap_s(config, dt):
    """Return the gap limit [s] of ``config`` for grid step ``dt`` [s] (0 means default)."""
    gap = config.get('max_gap_s') or 0.0
    return gap if gap > 0.0 else MAX_GAP_STEPS * dt
