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
- The issued start-now probabilities are recalibrated online against their own outcomes
  once ``T_op`` has been observed (:class:`IssuedRecord`, :class:`OnlineRecalibration`): an
  isotonic map shrunk to the identity, causal by construction.
"""
import dataclasses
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
    return Quiescence(
        dt=dt, n_op=n_op, p_within=within.mean(axis=0), p_complete=p_complete,
        p_window=float(found.mean()),
        expected_start_s=float((first[found] + 1).mean() * dt) if found.any() else None,
        **_light(p_complete, dt, confidence),
        binding_limit=limits[int(np.argmin(flags.sum(axis=(1, 2))))].text, first_start=first)


def _light(p_complete, dt, confidence):
    """Return the state, ``seconds_to_window`` and ``p_next_window`` of ``p_complete``."""
    confident = np.flatnonzero(p_complete >= confidence)
    if not confident.size:
        return {'state': 'no-go', 'seconds_to_window': None, 'p_next_window': None}
    return {'state': 'go' if confident[0] == 0 else 'amber',
            'seconds_to_window': (confident[0] + 1) * dt,
            'p_next_window': float(p_complete[confident[0]])}


def recalibrate(result, transform, confidence):
    """
    Return ``result`` with ``p_complete`` mapped by ``transform``, the light derived again.

    ``transform`` is monotone (e.g. an :class:`OnlineRecalibration` at a time), so the
    order of the starts is kept. ``p_within`` and ``p_window`` are not recalibrated (the map
    is fitted on the start-now event), only raised where needed to stay coherent with the
    new ``p_complete``: a lead is within the limits whenever a window holding it is, and a
    window starts within the horizon whenever one start completes.
    """
    p_complete = np.asarray(transform(result.p_complete), dtype=float)
    if p_complete.shape != result.p_complete.shape:
        raise ValueError('transform must keep the shape of p_complete')
    # lead k is held by the windows that start at k - n_op + 1 .. k: their largest p
    edge = np.full(result.n_op - 1, -np.inf)
    held = np.lib.stride_tricks.sliding_window_view(
        np.concatenate([edge, p_complete, edge]), result.n_op).max(axis=1)
    p_within = np.maximum(result.p_within, held)
    return dataclasses.replace(result, p_complete=p_complete, p_within=p_within,
                               p_window=max(result.p_window, float(p_complete.max())),
                               **_light(p_complete, result.dt, confidence))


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


#: Weight, in outcomes, of the identity in the recalibration map: one pseudo-outcome
#: ``y = p`` at each of 21 probabilities 0, 0.05 .. 1 (a bin of 0.1 holds two of them
#: against the 20 real outcomes of a reliability bin).
RECALIBRATION_PRIOR = 21.0
#: Recency half-life of the outcomes [encounter waves]: the forecaster's 64-wave history.
RECALIBRATION_HALF_LIFE_WAVES = 64


def fit_isotonic(p, seen, weights=None, prior=RECALIBRATION_PRIOR):
    """
    Fit a monotone map ``p -> P(seen)`` (weighted isotonic regression), shrunk to the identity.

    Isotonic regression of the outcomes and of ``prior`` pseudo-outcomes ``y = p`` spread
    evenly over a grid of 21 probabilities: with no outcomes the map is the identity, with
    many the isotonic regression of the outcomes.

    Parameters
    ----------
    p : array_like, shape (N,)
        Issued probabilities.
    seen : array_like of bool, shape (N,)
        Outcomes.
    weights : array_like, shape (N,), optional
        Non-negative weights of the outcomes (default 1).
    prior : float
        Total weight of the pseudo-outcomes (> 0).

    Returns
    -------
    knots : ndarray, shape (2, K)
        The centre (weighted mean probability) of each block of the isotonic regression
        and its value; between centres the map is linear, beyond them constant
        (``numpy.interp``).

    """
    p = np.clip(np.asarray(p, dtype=float).reshape(-1), 0.0, 1.0)
    y = np.asarray(seen, dtype=float).reshape(-1)
    w = np.ones_like(y) if weights is None else np.asarray(weights, dtype=float).reshape(-1)
    if y.shape != p.shape or w.shape != p.shape:
        raise ValueError(f'p, seen and weights need one value each, got {p.size}, {y.size}, '
                         f'{w.size}')
    grid = np.linspace(0.0, 1.0, 21)
    x = np.concatenate([p, grid])
    w = np.concatenate([w, np.full(grid.size, _positive(prior, 'prior') / grid.size)])
    unique, index = np.unique(x, return_inverse=True)      # equal p: one value
    weight = np.bincount(index, w)
    level = np.bincount(index, w * np.concatenate([y, grid])) / weight
    return _pool_adjacent_violators(unique, level, weight)


def _pool_adjacent_violators(x, level, weight):
    """
    Return the blocks of the weighted isotonic regression of ``level`` on increasing ``x``.

    As knots ``(2, K)``: each block's weighted mean ``x`` and its value, so that the map
    interpolates between block centres instead of stepping at block edges.
    """
    blocks = []                                            # [value, weight, weight * x]
    for where, value, mass in zip(x, level, weight):
        blocks.append([value, mass, mass * where])
        while len(blocks) > 1 and blocks[-2][0] >= blocks[-1][0]:
            top = blocks.pop()
            low = blocks[-1]
            low[0] = (low[0] * low[1] + top[0] * top[1]) / (low[1] + top[1])
            low[1] += top[1]
            low[2] += top[2]
    return np.array([[b[2] / b[1] for b in blocks], [b[0] for b in blocks]])


class OnlineRecalibration:
    """
    The outcomes of one event's issued probabilities, and the map they give so far.

    Causal by construction: the map at time ``now`` (:func:`fit_isotonic`) uses only the
    outcomes known by then (``known_at <= now``), each weighted by
    ``0.5 ** (age / half_life)`` so that a change of sea state is followed. Times are in
    any one unit (the bench: samples; the node: seconds).

    Parameters
    ----------
    half_life : float
        Recency half-life of an outcome, in the unit of the times (> 0).
    prior : float
        Weight of the identity map (:data:`RECALIBRATION_PRIOR`).

    """

    def __init__(self, half_life, prior=RECALIBRATION_PRIOR):
        self.half_life = _positive(half_life, 'half_life')
        self.prior = _positive(prior, 'prior')
        self._rows = []
        self._cache = (None, None)

    def __len__(self):
        """Return the number of outcomes kept."""
        return len(self._rows)

    def add(self, p, seen, known_at):
        """Record an issued probability and its outcome, known at time ``known_at``."""
        self._rows.append((float(p), bool(seen), float(known_at)))
        self._cache = (None, None)

    def knots(self, now):
        """Return the map at ``now`` (:func:`fit_isotonic`'s knots); times do not go back."""
        if self._cache[0] != now:
            # outcomes older than 20 half-lives weigh < 1e-6: dropped, so a node's memory
            # and time stay bounded
            self._rows = [row for row in self._rows if now - row[2] < 20 * self.half_life]
            rows = np.array([row for row in self._rows if row[2] <= now]).reshape(-1, 3)
            weights = 0.5 ** ((now - rows[:, 2]) / self.half_life)
            self._cache = (now, fit_isotonic(rows[:, 0], rows[:, 1], weights, self.prior))
        return self._cache[1]

    def __call__(self, p, now):
        """Return the recalibrated probabilities ``p`` at time ``now``."""
        return np.interp(p, *self.knots(now))


class IssuedRecord:
    """
    The start-now probabilities a node issued, judged as the record arrives.

    :meth:`issue` after each assessment, :meth:`resolve` with each new history (an issue is
    judged once ``T_op`` after its origin is observed, by :func:`observed`), and
    :attr:`recalibration` (:class:`OnlineRecalibration`) maps the next probabilities. One
    record per set of limits, ``T_op`` and deck point: a new event starts from the identity,
    and so does a stamp before an issue's (a bag replayed again, a clock reset).

    Parameters
    ----------
    names, dt, limits, t_op_s, deck_point, mean_samples
        As :func:`assess`.
    half_life_s : float
        Recency half-life of the outcomes [s].

    """

    def __init__(self, names, dt, limits, t_op_s, deck_point, mean_samples, half_life_s):
        self.names, self.dt, self.limits = list(names), _positive(dt, 'dt'), tuple(limits)
        self.t_op_s, self.deck_point = _positive(t_op_s, 't_op_s'), tuple(deck_point)
        self.mean_samples = mean_samples
        self.n_op = window_length(self.t_op_s, self.dt)
        self.recalibration = OnlineRecalibration(half_life_s)
        self._pending = []

    def issue(self, stamp, p, history):
        """Keep ``p`` issued at ``stamp`` [s] (the last row of ``history``) until judged."""
        tail = np.array(history[-(self.mean_samples + 1):], dtype=float)
        self._pending.append((float(stamp), float(p), tail))

    def resolve(self, history, stamp):
        """Judge the issues whose ``T_op`` is in ``history`` (rows ``dt`` apart, to ``stamp``)."""
        history = np.asarray(history, dtype=float)
        if any(stamp < origin for origin, _, _ in self._pending):     # time went back
            self._pending, self.recalibration = [], OnlineRecalibration(
                self.recalibration.half_life, self.recalibration.prior)
        waiting = []
        for origin, p, tail in self._pending:
            after = int(round((stamp - origin) / self.dt))        # rows since the origin
            if after < self.n_op:
                waiting.append((origin, p, tail))
            elif after <= len(history):                           # else: out of the window
                future = history[len(history) - after:][:self.n_op]
                first = observed(future, self.names, self.dt, tail, self.limits, self.t_op_s,
                                 self.deck_point, min(self.mean_samples, len(tail)))
                self.recalibration.add(p, first == 0, known_at=origin + self.n_op * self.dt)
        self._pending = waiting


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


def report(forecaster, history, names, dt, steps, config, encounter_period_s, seed=None,
           records=None, stamp=None):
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
    records : dict, optional
        The caller's (initially empty) store of :class:`IssuedRecord`: with it and ``stamp``,
        the issued ``p_complete`` is recalibrated online against the outcomes of the earlier
        issues of the same event (docs/quiescence.md#recalibration); without, it is raw.
    stamp : float, optional
        Time [s] of the last row of ``history``.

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
        deck = (config['quiescence_deck_x'], config['quiescence_deck_y'])
        mean_samples = min(len(history), config['quiescence_mean_waves']
                           * config['samples_per_wave'])
        result = assess(paths, names, dt, history, limits, t_op_s, confidence,
                        deck_point=deck, mean_samples=mean_samples)
        raw, extra = float(result.p_complete[0]), []
        if records is not None and stamp is not None:
            key = (tuple(texts), t_op_s, deck, mean_samples, tuple(names), dt)
            if key not in records:
                records.clear()
                records[key] = IssuedRecord(names, dt, limits, t_op_s, deck, mean_samples,
                                            RECALIBRATION_HALF_LIFE_WAVES * encounter_period_s)
            record = records[key]
            record.resolve(history, stamp)
            record.issue(stamp, raw, history)
            result = recalibrate(result, lambda p: record.recalibration(p, stamp), confidence)
            extra = [('p_go_now_raw', f'{raw:.3f}'),
                     ('recalibration_outcomes', str(len(record.recalibration)))]
    except (ValueError, np.linalg.LinAlgError) as error:
        return (LEVELS['unavailable'], f'unavailable: {error}',
                unavailable(str(error), t_op_s, confidence, texts))
    return (LEVELS[result.state], result.state,
            key_values(result, t_op_s, confidence, texts, config['quiescence_paths']) + extra)
