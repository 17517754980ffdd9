# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
Calm-window (quiescence) probabilities from joint scenario paths of the forecast.

An operator asks when the next window of at least ``T_op`` seconds starts with every motion
within its limit, and how sure we are. :func:`assess` answers from ``n`` joint scenario paths
of the horizon (``AutoForecaster.sample_paths``): it marks, path by path, the leads at which
every :class:`Limit` holds and the runs of such leads at least ``T_op`` long, and returns a
:class:`Quiescence`. No ROS: :func:`report` is what the forecaster node publishes on
``~/quiescence`` after each refit (layout in docs/quiescence.md).

Usage::

    limits = parse_limits(PRESETS['stanag4154'])
    paths = forecaster.sample_paths(steps, 200)            # (n, steps, variables), SI
    q = assess(paths, names, dt, history, limits, t_op_s=30.0, confidence=0.9,
               deck_point=(-60.0, 0.0))
    q.state, q.seconds_to_window, q.p_window

Decisions (definitions and the measured skill in docs/quiescence.md):

- Joint paths, not the marginal bands: whether a whole window stays calm depends on the
  correlation between leads, which per-lead intervals do not carry.
- Leads are ``t_k = (k + 1) dt`` (as ``~/forecast/trajectory``); a window is
  ``n_op = max(1, ceil(T_op / dt))`` consecutive in-limit leads and must fit in the horizon.
- A limit is ``|x| <= thr`` (``abs``) or ``|x - mean| <= thr`` (``dev``, the mean of the last
  ``mean_samples`` rows of history), so a sinkage or trim offset need not be known.
- A deck point's vertical velocity is the backward difference of its vertical motion along
  the path, the first lead against the last observed sample (paths carry no velocities).
- Go when an operation started at the first lead completes with at least the user's
  confidence; amber when only a later start in the horizon does; no-go otherwise.
- The climatological reference (:func:`climatology`) is the event's frequency over the
  history's own record, with the same limits and the same recent mean.
"""
from dataclasses import dataclass
import math

import numpy as np
from ship_dmd_forecast.control import point_vertical_motion
from ship_dmd_forecast.variables import REGISTRY

#: Quantities derived from heave, roll and pitch at a deck point, with their units.
DECK_QUANTITIES = {'deck_vertical': 'm', 'deck_vertical_velocity': 'm/s'}
#: Limit modes: absolute bound, or deviation from the recent mean.
MODES = ('abs', 'dev')
#: Units a threshold may be given in: the SI unit it converts to, and the factor.
UNITS = {'m': ('m', 1.0), 'mm': ('m', 1e-3), 'm/s': ('m/s', 1.0), 'rad': ('rad', 1.0),
         'deg': ('rad', math.pi / 180.0), 'rad/s': ('rad/s', 1.0),
         'deg/s': ('rad/s', math.pi / 180.0), 'N': ('N', 1.0), 'N m': ('N m', 1.0)}
#: Documented limit sets; STANAG 4154 helicopter deck limits as cited by Chen et al.,
#: J. Mar. Sci. Eng. 12(9):1591, 2024 (the heave velocity at the deck point given).
PRESETS = {'stanag4154': ('roll abs 2.5 deg', 'pitch abs 1.5 deg',
                          'deck_vertical_velocity abs 1.0 m/s')}


@dataclass(frozen=True)
class Limit:
    """
    One user limit.

    Attributes
    ----------
    quantity : str
        A variable of the registry, or one of :data:`DECK_QUANTITIES`.
    mode : {'abs', 'dev'}
        ``|x| <= threshold`` or ``|x - recent mean| <= threshold``.
    threshold : float
        Bound in the quantity's SI unit (> 0).
    text : str
        The limit as given (``'roll abs 2.5 deg'``).

    """

    quantity: str
    mode: str
    threshold: float
    text: str


def parse_limit(text):
    """
    Parse ``'<quantity> abs|dev <threshold> [unit]'``, e.g. ``'roll abs 2.5 deg'``.

    Parameters
    ----------
    text : str
        The limit; without a unit the threshold is in the quantity's SI unit.

    Returns
    -------
    Limit

    Raises
    ------
    ValueError
        Unknown quantity, mode or unit, a unit that does not fit the quantity, or a
        threshold that is not a finite number > 0.

    """
    if not isinstance(text, str):
        raise ValueError(f'a limit must be a string, got {type(text).__name__}')
    words = text.split()
    if len(words) < 3:
        raise ValueError(f'limit {text!r}: expected "<quantity> abs|dev <threshold> [unit]"')
    quantity, mode, number, unit = words[0], words[1], words[2], ' '.join(words[3:])
    if quantity in DECK_QUANTITIES:
        si = DECK_QUANTITIES[quantity]
    elif quantity in REGISTRY:
        si = REGISTRY[quantity].unit
    else:
        raise ValueError(f'limit {text!r}: unknown quantity {quantity!r}; known: '
                         f'{sorted(REGISTRY) + sorted(DECK_QUANTITIES)}')
    if mode not in MODES:
        raise ValueError(f'limit {text!r}: mode must be one of {list(MODES)}, got {mode!r}')
    try:
        threshold = float(number)
    except ValueError:
        raise ValueError(f'limit {text!r}: threshold {number!r} is not a number') from None
    if unit:
        if unit not in UNITS or UNITS[unit][0] != si:
            fits = sorted(u for u, (base, _) in UNITS.items() if base == si)
            raise ValueError(f'limit {text!r}: unit {unit!r} does not fit {quantity} '
                             f'[{si}]; use one of {fits}')
        threshold *= UNITS[unit][1]
    if not (math.isfinite(threshold) and threshold > 0.0):
        raise ValueError(f'limit {text!r}: threshold must be a finite number > 0')
    return Limit(quantity, mode, threshold, ' '.join(words))


def parse_limits(texts):
    """Return the :class:`Limit` of each text (see :func:`parse_limit`); at least one."""
    if isinstance(texts, str) or len(texts) == 0:
        raise ValueError('limits must be a non-empty list of "<quantity> abs|dev <threshold> '
                         '[unit]" strings')
    limits = tuple(parse_limit(text) for text in texts)
    quantities = [limit.quantity for limit in limits]
    if len(set(quantities)) != len(quantities):
        raise ValueError(f'one limit per quantity, got {quantities}')
    return limits


def required_variables(limits, names=()):
    """Return the state variables the limits need (deck heave: ``heave``, else ``z``)."""
    heave = 'heave' if 'heave' in names or 'z' not in names else 'z'
    needed = []
    for limit in limits:
        wanted = ((heave, 'roll', 'pitch') if limit.quantity in DECK_QUANTITIES
                  else (limit.quantity,))
        needed += [name for name in wanted if name not in needed]
    return tuple(needed)


def _quantity(series, columns, limit, dt, point):
    """Return ``limit``'s quantity along ``series`` (..., T, variables), velocity from row 1."""
    if limit.quantity not in DECK_QUANTITIES:
        return series[..., columns[limit.quantity]]
    heave = columns['heave'] if 'heave' in columns else columns['z']
    vertical = point_vertical_motion(series[..., heave],
                                     series[..., columns['roll']],
                                     series[..., columns['pitch']], point)
    if limit.quantity == 'deck_vertical':
        return vertical
    velocity = np.empty_like(vertical)
    velocity[..., 1:] = np.diff(vertical, axis=-1) / dt
    velocity[..., 0] = velocity[..., 1] if vertical.shape[-1] > 1 else 0.0
    return velocity


def _finite_array(value, ndim, what):
    array = np.asarray(value, dtype=float)
    if array.ndim != ndim or min(array.shape) < 1:
        raise ValueError(f'{what} must be a non-empty {ndim}-D array, got shape {array.shape}')
    if not np.all(np.isfinite(array)):
        raise ValueError(f'{what} must be finite')
    return array


def _positive(value, what):
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0.0):
        raise ValueError(f'{what} must be a finite number > 0, got {value!r}')
    return float(value)


def _checked(paths, names, dt, history, limits, mean_samples):
    paths = _finite_array(paths, 3, 'paths (n, steps, variables)')
    history = _finite_array(history, 2, 'history (samples, variables)')
    names = list(names)
    if len(set(names)) != len(names) or paths.shape[2] != len(names) \
            or history.shape[1] != len(names):
        raise ValueError(f'paths {paths.shape} and history {history.shape} need one column '
                         f'per distinct name of {names}')
    dt = _positive(dt, 'dt')
    if not limits or not all(isinstance(limit, Limit) for limit in limits):
        raise ValueError('limits must be a non-empty sequence of Limit (see parse_limits)')
    missing = [name for name in required_variables(limits, names) if name not in names]
    if missing:
        raise ValueError(f'the limits need variables {missing}, not in {names}')
    if mean_samples is None:
        mean_samples = history.shape[0]
    if not (isinstance(mean_samples, int) and mean_samples >= 1):
        raise ValueError(f'mean_samples must be an integer >= 1, got {mean_samples!r}')
    return paths, names, dt, history, mean_samples


def _in_limits(paths, history, names, dt, limits, point, mean_samples, previous=None):
    """Return in-limit flags (limits, n, steps); ``previous`` precedes the paths (last row)."""
    columns = {name: i for i, name in enumerate(names)}
    previous = history[-1] if previous is None else previous
    joined = np.concatenate([np.broadcast_to(previous, (paths.shape[0], 1, len(names))),
                             paths], axis=1)
    flags = np.empty((len(limits),) + paths.shape[:2], dtype=bool)
    for i, limit in enumerate(limits):
        values = _quantity(joined, columns, limit, dt, point)[:, 1:]
        if limit.mode == 'dev':
            past = _quantity(history[-mean_samples - 1:], columns, limit, dt, point)
            values = values - past[-mean_samples:].mean()
        flags[i] = np.abs(values) <= limit.threshold
    return flags


def window_length(t_op_s, dt):
    """Return ``n_op = max(1, ceil(T_op / dt))``, the in-limit leads a window needs."""
    return max(1, math.ceil(t_op_s / dt - 1e-9))


def first_window(within, n_op):
    """
    Return the first start of ``n_op`` consecutive in-limit leads, per path.

    Parameters
    ----------
    within : ndarray of bool, shape (n, steps)
        In-limit flags.
    n_op : int
        Leads a window needs (``<= steps``).

    Returns
    -------
    complete : ndarray of bool, shape (n, steps - n_op + 1)
        Whether a window starts at each lead.
    first : ndarray of int, shape (n,)
        Index of the first start, -1 where none.

    """
    counts = np.concatenate([np.zeros((within.shape[0], 1), dtype=int),
                             np.cumsum(within, axis=1)], axis=1)
    complete = counts[:, n_op:] - counts[:, :-n_op] == n_op
    first = np.where(complete.any(axis=1), complete.argmax(axis=1), -1)
    return complete, first


@dataclass
class Quiescence:
    """
    Calm-window probabilities over the horizon (definitions in docs/quiescence.md).

    Attributes
    ----------
    dt : float
        Lead step [s]; lead ``k`` is ``(k + 1) dt`` after the forecast origin.
    n_op : int
        Consecutive in-limit leads a window needs.
    p_within : ndarray, shape (steps,)
        P(within all limits) per lead.
    p_complete : ndarray, shape (steps - n_op + 1,)
        P(an operation started at that lead stays within all limits for ``T_op``).
    p_window : float
        P(a window of ``T_op`` starts within the horizon).
    expected_start_s : float or None
        Mean start [s] of the first window over the paths that have one (None if none).
    seconds_to_window : float or None
        Lead [s] of the earliest start with ``p_complete >= confidence`` (None if none).
    p_next_window : float or None
        ``p_complete`` at that start.
    state : {'go', 'amber', 'no-go'}
        Go when ``p_complete[0] >= confidence``, amber when only a later start qualifies.
    binding_limit : str
        Text of the limit violated at the most (path, lead) pairs.
    first_start : ndarray of int, shape (n,)
        Per path, the index of the first window's start lead, -1 where none.

    """

    dt: float
    n_op: int
    p_within: np.ndarray
    p_complete: np.ndarray
    p_window: float
    expected_start_s: object
    seconds_to_window: object
    p_next_window: object
    state: str
    binding_limit: str
    first_start: np.ndarray

    def p_window_by(self, lead_s):
        """Return P(a window starts at a lead <= ``lead_s`` [s])."""
        last = math.floor(lead_s / self.dt + 1e-9) - 1
        return float(np.mean((self.first_start >= 0) & (self.first_start <= last)))


def assess(paths, names, dt, history, limits, t_op_s, confidence, deck_point=(0.0, 0.0),
           mean_samples=None):
    """
    Return the calm-window probabilities of joint scenario paths.

    Parameters
    ----------
    paths : array_like, shape (n, steps, variables)
        Scenario paths, SI units; row ``k`` is lead ``(k + 1) dt``.
    names : sequence of str
        Variable of each column.
    dt : float
        Lead step [s].
    history : array_like, shape (samples, variables)
        Observed samples up to the origin, oldest first (the recent mean of ``dev`` limits;
        the last row starts the deck velocity).
    limits : sequence of Limit
        From :func:`parse_limits`.
    t_op_s : float
        Minimum window duration [s], > 0 and at most the horizon.
    confidence : float
        Probability in (0, 1) a start needs to count as a window.
    deck_point : (float, float)
        Deck point ``(x, y)`` [m] of the ``deck_*`` quantities.
    mean_samples : int, optional
        History rows of the recent mean (default all).

    Returns
    -------
    Quiescence

    Raises
    ------
    ValueError
        Bad shapes, non-finite values, missing variables, or ``T_op`` beyond the horizon.

    """
    paths, names, dt, history, mean_samples = _checked(paths, names, dt, history, limits,
                                                       mean_samples)
    t_op_s = _positive(t_op_s, 't_op_s')
    confidence = _positive(confidence, 'confidence')
    if confidence >= 1.0:
        raise ValueError(f'confidence must be in (0, 1), got {confidence}')
    steps = paths.shape[1]
    n_op = window_length(t_op_s, dt)
    if n_op > steps:
        raise ValueError(f'T_op = {t_op_s:g} s needs {n_op} leads; the horizon has {steps} '
                         f'({steps * dt:g} s)')
    flags = _in_limits(paths, history, names, dt, limits, tuple(deck_point), mean_samples)
    within = flags.all(axis=0)
    complete, first = first_window(within, n_op)
    p_complete = complete.mean(axis=0)
    found = first >= 0
    confident = np.flatnonzero(p_complete >= confidence)
    if confident.size:
        state = 'go' if confident[0] == 0 else 'amber'
        seconds, p_next = (confident[0] + 1) * dt, float(p_complete[confident[0]])
    else:
        state, seconds, p_next = 'no-go', None, None
    return Quiescence(
        dt=dt, n_op=n_op, p_within=within.mean(axis=0), p_complete=p_complete,
        p_window=float(found.mean()),
        expected_start_s=float((first[found] + 1).mean() * dt) if found.any() else None,
        seconds_to_window=seconds, p_next_window=p_next, state=state,
        binding_limit=limits[int(np.argmin(flags.sum(axis=(1, 2))))].text, first_start=first)


def observed(future, names, dt, history, limits, t_op_s, deck_point=(0.0, 0.0),
             mean_samples=None):
    """
    Return the realised first window start [index, -1 if none] of an observed future.

    ``future`` (steps, variables) is judged as one path with the rules of :func:`assess`.
    """
    future = _finite_array(future, 2, 'future (steps, variables)')
    paths, names, dt, history, mean_samples = _checked(future[None], names, dt, history,
                                                       limits, mean_samples)
    within = _in_limits(paths, history, names, dt, limits, tuple(deck_point),
                        mean_samples).all(axis=0)
    return int(first_window(within, window_length(t_op_s, dt))[1][0])


def climatology(history, names, dt, limits, t_op_s, start_within_s, deck_point=(0.0, 0.0),
                mean_samples=None):
    """
    Return the frequency of "a window of ``T_op`` starts within ``start_within_s``" in history.

    Every origin of the history whose following ``start_within_s + T_op`` is observed counts
    once; the ``dev`` limits use the recent mean at the end of the history (as :func:`assess`).

    Returns
    -------
    float or None
        The frequency, or None when the history is shorter than one event.

    """
    history = _finite_array(history, 2, 'history (samples, variables)')
    _, names, dt, history, mean_samples = _checked(history[None, :1], names, dt, history,
                                                   limits, mean_samples)
    n_op = window_length(_positive(t_op_s, 't_op_s'), dt)
    starts = math.floor(_positive(start_within_s, 'start_within_s') / dt + 1e-9)
    if starts < 1:
        raise ValueError(f'start_within_s must be at least one lead step ({dt:g} s)')
    if history.shape[0] - 1 < n_op + starts - 1:
        return None
    within = _in_limits(history[None, 1:], history, names, dt, limits, tuple(deck_point),
                        mean_samples, previous=history[0])
    complete, _ = first_window(within.all(axis=0), n_op)
    if complete.shape[1] < starts:
        return None
    # a window starts within `starts` leads of origin o if any start in o .. o + starts - 1
    counts = np.concatenate([[0], np.cumsum(complete[0])])
    return float(np.mean(counts[starts:] - counts[:-starts] > 0))


def key_values(result, t_op_s, confidence, limits, paths):
    """
    Return the ``~/quiescence`` key-values of docs/quiescence.md, every number finite.

    Parameters
    ----------
    result : Quiescence
        The assessment.
    t_op_s, confidence : float
        The values in use.
    limits : sequence of str
        The limits in use, as given.
    paths : int
        Scenario paths used.

    Returns
    -------
    list of (str, str)

    """
    def number(value, digits=3):
        return 'none' if value is None else f'{value:.{digits}f}'

    def curve(values):
        return ','.join(f'{v:.3f}' for v in values)

    steps = result.p_within.size
    return [('state', result.state), ('reason', ''), ('t_op_s', number(t_op_s)),
            ('confidence', number(confidence)), ('limits', ';'.join(limits)),
            ('dt_s', number(result.dt, 4)), ('horizon_s', number(steps * result.dt)),
            ('paths', str(paths)), ('p_window', number(result.p_window)),
            ('expected_start_s', number(result.expected_start_s)),
            ('seconds_to_window', number(result.seconds_to_window)),
            ('p_next_window', number(result.p_next_window)),
            ('p_go_now', number(float(result.p_complete[0]))),
            ('binding_limit', result.binding_limit),
            ('p_within', curve(result.p_within)), ('p_complete', curve(result.p_complete))]


def unavailable(reason, t_op_s, confidence, limits):
    """Return the ``~/quiescence`` key-values when no assessment can be made."""
    return [('state', 'unavailable'), ('reason', reason), ('t_op_s', f'{t_op_s:.3f}'),
            ('confidence', f'{confidence:.3f}'), ('limits', ';'.join(limits))]


#: DiagnosticStatus levels of the states (OK, WARN, ERROR) and of ``unavailable`` (STALE).
LEVELS = {'go': 0, 'amber': 1, 'no-go': 2, 'unavailable': 3}


def report(forecaster, history, names, dt, steps, config, encounter_period_s, seed=None):
    """
    Return the ``~/quiescence`` status of one refit: ``(level, message, key_values)``.

    Never raises on bad input: whatever prevents an assessment (method ``paper``, no limits,
    a limit's variable not in the state, ``T_op`` beyond the horizon, paths that cannot be
    drawn or are not finite) gives ``unavailable`` with the reason.

    Parameters
    ----------
    forecaster : AutoForecaster or None
        The fitted forecaster (None: method ``paper``, no scenario paths).
    history : ndarray, shape (samples, variables)
        The window it was fitted on.
    names : sequence of str
        Variable of each column.
    dt : float
        Grid step [s].
    steps : int
        Forecast horizon [grid steps].
    config : dict
        The ``quiescence_*`` parameters of :mod:`ship_dmd_forecast.config`.
    encounter_period_s : float
        T_e [s] (``quiescence_t_op_s`` 0 means one encounter period).
    seed : int, optional
        Seed of the scenario paths.

    Returns
    -------
    level : int
        :data:`LEVELS` of the state.
    message : str
        ``go``, ``amber``, ``no-go`` or ``unavailable: <reason>``.
    key_values : list of (str, str)

    """
    texts = list(config['quiescence_limits'])
    t_op_s = config['quiescence_t_op_s'] or encounter_period_s
    confidence = config['quiescence_confidence']
    try:
        if forecaster is None:
            raise ValueError('no scenario paths with method paper (use method auto)')
        if not texts:
            raise ValueError('no limits set (quiescence_limits)')
        limits = parse_limits(texts)
        missing = [name for name in required_variables(limits, names) if name not in names]
        if missing:
            raise ValueError(f'the limits need variables {missing}, not in the state')
        paths = forecaster.sample_paths(steps, config['quiescence_paths'], seed=seed)
        result = assess(paths, names, dt, history, limits, t_op_s, confidence,
                        deck_point=(config['quiescence_deck_x'], config['quiescence_deck_y']),
                        mean_samples=min(len(history), config['quiescence_mean_waves']
                                         * config['samples_per_wave']))
    except (ValueError, np.linalg.LinAlgError) as error:
        return (LEVELS['unavailable'], f'unavailable: {error}',
                unavailable(str(error), t_op_s, confidence, texts))
    return (LEVELS[result.state], result.state,
            key_values(result, t_op_s, confidence, texts, config['quiescence_paths']))
