# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
Resampling of asynchronous input topics onto the uniform DMD grid (node and study).

The forecaster node and the offline study share this one implementation: the node pushes
every message as it arrives, :func:`resample_topics` (through
:func:`ship_dmd_forecast.bagio.resample.resample_bag`) pushes a bag's messages in stamp order.

How a grid row is made
----------------------
Each accepted message is reduced to the state variables of its input kind
(:mod:`ship_dmd_forecast.variables`); wrapping angles (yaw) are unwrapped against the
previous message of the same topic. The grid instants are ``t_k = t_0 + k dt`` (integer
nanoseconds, ``dt = T_e / samples_per_wave``). Each topic's messages are joined linearly in
header-stamp time, and row ``k`` holds, per ``sampling``:

- ``'mean'`` (the default): the mean of that line over the grid step centred on ``t_k``,
  ``[t_k - dt/2, t_k + dt/2]``, so every message counts: white sensor noise falls by about
  the square root of the messages per step (3x for 5415M) while the encounter wave is
  scaled by 0.998 at 32 samples per wave (docs/decisions/grid-means.md has the reason and
  the measurements). Row ``k`` is made once every required topic has a message at or after
  ``t_k + dt/2``; ``t_0`` is the latest first stamp over the required topics plus half a
  step.
- ``'interpolate'``: the line's value at ``t_k``, i.e. the linear interpolation between
  the two messages bracketing ``t_k``; row ``k`` is made once every topic has a message at
  or after ``t_k``, and ``t_0`` is the latest first stamp.

What is rejected or reset (counted in :attr:`GridResampler.rejected` / ``resets``)
-------------------------------------------------------------------------------------
- ``nonfinite``: NaN or inf in a field a configured variable uses; the message is dropped.
- ``absurd``: a used field beyond :data:`ship_dmd_forecast.variables.FIELD_LIMITS`, or a
  quaternion whose norm is off by more than 10 %; dropped.
- ``duplicate``: the same stamp as the topic's previous accepted message; dropped.
- ``out_of_order``: older than the previous accepted message by at most ``max_gap_s``;
  dropped.
- ``time_jump`` (reset): older by more than ``max_gap_s``, e.g. a bag replayed in a loop.
- ``gap`` (reset): newer than the previous accepted message of the topic by more than
  ``max_gap_s`` (a silent topic that resumes, or lost data).
- ``overflow`` (reset): a topic ran so far ahead of a silent one that the samples needed to
  interpolate were dropped from its bounded queue.

A reset empties the grid buffer and every topic queue and starts a new segment at the next
messages, so no row is ever interpolated across a gap or a jump; the forecaster then warms
up again.

Changing encounter period
-------------------------
With a configured ``T_e`` the grid step is fixed. With ``T_e`` estimated online
(:class:`ship_dmd_forecast.encounter.EncounterPeriodEstimator`, median up-crossing
period of one variable), the caller
calls :meth:`GridResampler.set_dt` when the smoothed estimate has moved by more than its
tolerance; the rows already in the buffer are then linearly re-interpolated onto the new
step, anchored at the newest row, so forecasting continues through a KCS turn without a
new warm-up (amplitude error below 0.5 % at 32 samples per wave).

"""
from collections import deque
from dataclasses import dataclass, field
import itertools
import math
from typing import Dict, Optional, Tuple

import numpy as np
from ship_dmd_forecast.encounter import EncounterPeriodEstimator
from ship_dmd_forecast.messages import FIELDS, NS
from ship_dmd_forecast.variables import KindExtractor, resolve

#: Reasons for dropping one message.
REJECTIONS = ('malformed', 'nonfinite', 'absurd', 'duplicate', 'out_of_order')
#: Reasons for a reset of the grid.
RESETS = ('time_jump', 'gap', 'overflow')
#: How a grid row is made from a topic's messages (see the module documentation).
SAMPLINGS = ('mean', 'interpolate')

_TWO_PI = 2.0 * math.pi


class GridRing:
    """
    Fixed-capacity ring buffer of grid rows whose window is always contiguous.

    Every row is written twice (at slot ``i`` and ``i + capacity``) into storage allocated
    once, so :meth:`window` is a view, oldest row first, with no copy and no allocation.

    Parameters
    ----------
    capacity : int
        Rows kept (the DMD window length T).
    n : int
        Values per row.

    """

    def __init__(self, capacity, n):
        """Set up; see the class documentation for the parameters."""
        if capacity < 1 or n < 1:
            raise ValueError(f'capacity and n must be >= 1, got {capacity}, {n}')
        self.capacity = int(capacity)
        self.n = int(n)
        self._values = np.zeros((2 * self.capacity, self.n))
        self._stamps = np.zeros(2 * self.capacity, dtype=np.int64)
        self._pos = 0
        self.count = 0

    def clear(self):
        """Forget all rows (storage is kept)."""
        self._pos = 0
        self.count = 0

    @property
    def full(self):
        """Return whether ``capacity`` rows are held."""
        return self.count >= self.capacity

    def push(self, stamp_ns, row):
        """Append one row stamped ``stamp_ns`` [ns]."""
        pos = self._pos
        self._values[pos] = row
        self._values[pos + self.capacity] = row
        self._stamps[pos] = stamp_ns
        self._stamps[pos + self.capacity] = stamp_ns
        self._pos = (pos + 1) % self.capacity
        if self.count < self.capacity:
            self.count += 1

    def window(self):
        """Return the held rows, oldest first, as views ``(stamps_ns, values)``."""
        start = self._pos + self.capacity - self.count
        return (self._stamps[start:start + self.count],
                self._values[start:start + self.count])

    def last(self):
        """Return ``(stamp_ns, row)`` of the newest row (views)."""
        if self.count == 0:
            raise IndexError('the ring is empty')
        index = self._pos + self.capacity - 1
        return int(self._stamps[index]), self._values[index]

    def resized(self, capacity):
        """Return a new ring of ``capacity`` rows holding the newest rows of this one."""
        ring = GridRing(capacity, self.n)
        stamps, values = self.window()
        keep = min(capacity, len(stamps))
        for i in range(len(stamps) - keep, len(stamps)):
            ring.push(stamps[i], values[i])
        return ring


def _interval_mean(samples, lo, hi):
    """Return the mean over ``[lo, hi]`` [ns] of the line joining ``samples`` (t, values)."""
    total = 0.0
    t_a, v_a = samples[0]
    for t_b, v_b in itertools.islice(samples, 1, None):
        if t_a >= hi:
            break
        a, b = max(t_a, lo), min(t_b, hi)
        if b > a:
            slope = (v_b - v_a) / (t_b - t_a)
            total = total + (b - a) * (2.0 * v_a + slope * ((a - t_a) + (b - t_a)))
        t_a, v_a = t_b, v_b
    return total / (2.0 * (hi - lo))


class _Topic:
    """Queue and bookkeeping of one input kind."""

    def __init__(self, kind, extractor, columns, queue_length):
        """Set up; see the class documentation for the parameters."""
        self.kind = kind
        self.extractor = extractor
        self.columns = columns
        self.samples = deque(maxlen=queue_length)
        self.last_stamp = None
        self.last_values = None
        self.accepted = 0
        self.wraps = [j for j, w in enumerate(extractor.wraps) if w]

    def clear(self):
        self.samples.clear()
        self.last_stamp = None
        self.last_values = None


class GridResampler:
    """
    Turn asynchronous messages into rows of the uniform DMD grid.

    Parameters
    ----------
    variables : sequence of str
        State variables (names from :data:`ship_dmd_forecast.variables.REGISTRY`), in
        column order.
    dt : float or None
        Grid step [s]; ``None`` until an encounter-period estimate sets it.
    capacity : int
        Rows held in :attr:`ring` (the DMD window length).
    max_gap_s : float
        Longest accepted interval between two messages of one topic [s]; see the module
        documentation for what happens beyond it.
    te_variable : str, optional
        Variable fed to :attr:`estimator` (any registry variable); ``None`` for none.
    estimator : EncounterPeriodEstimator, optional
        Estimator to feed; a default one is made when ``te_variable`` is given.
    queue_length : int
        Messages kept per topic while waiting for the slowest topic.
    sampling : {'mean', 'interpolate'}
        How a row is made from a topic's messages (module documentation).

    Attributes
    ----------
    ring : GridRing
        The newest ``capacity`` rows.
    rejected : dict
        Dropped messages per reason of :data:`REJECTIONS`.
    resets : dict
        Resets per reason of :data:`RESETS`.
    segment : int
        Incremented at every reset and re-grid; row indices restart at 0.
    rows : int
        Rows made in the current segment (index of the next row).
    gaps_bridged : int
        Intervals between two messages of a topic longer than one grid step but within
        ``max_gap_s``, interpolated across (counted so that no drop passes unseen; the
        contract's topics are all faster than the grid, so such an interval means lost
        messages).

    """

    def __init__(self, variables, dt, capacity, max_gap_s, te_variable=None, estimator=None,
                 queue_length=4096, sampling='mean'):
        """Set up; see the class documentation for the parameters."""
        variables = resolve(variables)
        if not max_gap_s > 0.0:
            raise ValueError(f'max_gap_s must be > 0, got {max_gap_s}')
        if sampling not in SAMPLINGS:
            raise ValueError(f'sampling must be one of {list(SAMPLINGS)}, got {sampling!r}')
        self.sampling = sampling
        self.names = tuple(v.name for v in variables)
        self.n = len(variables)
        self.max_gap_ns = int(round(max_gap_s * NS))
        self.topics: Dict[str, _Topic] = {}
        for kind in FIELDS:
            cols = [i for i, v in enumerate(variables) if v.kind == kind]
            if cols:
                extractor = KindExtractor(kind, [variables[i] for i in cols])
                self.topics[kind] = _Topic(kind, extractor, np.array(cols), queue_length)
        self.kinds = tuple(self.topics)
        self.te_variable = te_variable
        self._te_extractor = None
        self._te_column = None          # T_e's variable in its kind's state columns, if there
        self.estimator = estimator
        if te_variable is not None:
            te_var = resolve([te_variable])[0]
            self._te_extractor = KindExtractor(te_var.kind, [te_var])
            topic = self.topics.get(te_var.kind)
            if topic is not None and te_var.name in topic.extractor.names:
                # the state's extractor checks a superset of its fields with the same limits
                # and gives its value: no second extraction per message
                self._te_column = topic.extractor.names.index(te_var.name)
            if self.estimator is None:
                self.estimator = EncounterPeriodEstimator()
        self.ring = GridRing(capacity, self.n)
        self.rejected = dict.fromkeys(REJECTIONS, 0)
        self.resets = dict.fromkeys(RESETS, 0)
        self.segment = 0
        self.rows = 0
        self.rows_total = 0
        self.gaps_bridged = 0
        self._row = np.zeros(self.n)
        self._t0 = None
        self.dt = None
        self._dt_ns = None
        if dt is not None:
            self.set_dt(dt)

    @property
    def te_kind(self):
        """Input kind feeding the encounter-period estimator, or None."""
        return None if self._te_extractor is None else self._te_extractor.kind

    # -- configuration -------------------------------------------------------------------
    def set_dt(self, dt):
        """
        Set the grid step [s]; re-interpolate the held rows when it changes.

        Parameters
        ----------
        dt : float
            New grid step [s], > 0.

        """
        if not (dt > 0.0 and math.isfinite(dt)):
            raise ValueError(f'dt must be finite and > 0, got {dt}')
        old = self.dt
        self.dt = float(dt)
        self._dt_ns = self.dt * NS
        if old is None or old == self.dt or self.ring.count == 0:
            return
        stamps, values = self.ring.window()
        stamps = stamps.copy()
        values = values.copy()
        last = int(stamps[-1])
        count = min(self.ring.capacity,
                    int(math.floor((last - stamps[0]) / self._dt_ns + 1e-9)) + 1)
        new_stamps = last - np.round(np.arange(count - 1, -1, -1) * self._dt_ns).astype(np.int64)
        rel_old = (stamps - last).astype(float)
        rel_new = (new_stamps - last).astype(float)
        columns = np.column_stack([np.interp(rel_new, rel_old, values[:, j])
                                   for j in range(self.n)])
        self.ring.clear()
        for i in range(count):
            self.ring.push(new_stamps[i], columns[i])
        self._t0 = last
        self.rows = 1
        self.segment += 1

    def set_capacity(self, capacity):
        """Change the ring capacity, keeping the newest rows."""
        if capacity != self.ring.capacity:
            self.ring = self.ring.resized(capacity)

    def reset(self, reason):
        """Drop all queued messages and rows, count ``reason`` and start a new segment."""
        if reason in self.resets:
            self.resets[reason] += 1
        for topic in self.topics.values():
            topic.clear()
        self.ring.clear()
        self._t0 = None
        self.rows = 0
        self.segment += 1
        if self.estimator is not None:
            self.estimator.restart()

    # -- input ---------------------------------------------------------------------------
    def push(self, kind, stamp_ns, fields):
        """
        Offer one message; return ``None`` when accepted, else the reason.

        Parameters
        ----------
        kind : str
            Input kind of the message.
        stamp_ns : int
            Header stamp [ns].
        fields : sequence of float, length len(FIELDS[kind])
            Flat field vector (:func:`ship_dmd_forecast.messages.fields_from_message`).

        Returns
        -------
        str or None
            ``None`` if the message was accepted (possibly after a reset, see
            :attr:`resets`), otherwise the rejection reason of :data:`REJECTIONS`.

        """
        expected = len(FIELDS.get(kind, ()))
        try:
            fields = [float(v) for v in fields]
        except (TypeError, ValueError):
            fields = ()
        if len(fields) != expected or expected == 0:
            self.rejected['malformed'] += 1
            return 'malformed'
        te_value = None
        feeds_te = self._te_extractor is not None and self._te_extractor.kind == kind
        if feeds_te and self._te_column is None:
            if self._te_extractor.check(fields) is None:
                te_value = self._te_extractor.one(fields)[0]
        topic = self.topics.get(kind)
        if topic is None:
            if te_value is not None:
                self.estimator.update(stamp_ns / NS, te_value)
            return None
        reason = topic.extractor.check(fields)
        if reason is not None:
            self.rejected[reason] += 1
            return reason
        stamp_ns = int(stamp_ns)
        last = topic.last_stamp
        if last is not None:
            if stamp_ns == last:
                self.rejected['duplicate'] += 1
                return 'duplicate'
            if stamp_ns < last:
                if last - stamp_ns <= self.max_gap_ns:
                    self.rejected['out_of_order'] += 1
                    return 'out_of_order'
                self.reset('time_jump')
            elif stamp_ns - last > self.max_gap_ns:
                self.reset('gap')
            elif self._dt_ns is not None and stamp_ns - last > self._dt_ns:
                self.gaps_bridged += 1
        extracted = topic.extractor.one(fields)
        if feeds_te and self._te_column is not None:
            te_value = extracted[self._te_column]
        values = np.array(extracted)
        if topic.last_values is not None and topic.wraps:
            for j in topic.wraps:
                values[j] += _TWO_PI * round((topic.last_values[j] - values[j]) / _TWO_PI)
        topic.samples.append((stamp_ns, values))
        topic.last_stamp = stamp_ns
        topic.last_values = values
        topic.accepted += 1
        if te_value is not None:
            self.estimator.update(stamp_ns / NS, te_value)
        return None

    # -- output --------------------------------------------------------------------------
    def next_stamp(self):
        """Return the stamp [ns] of the next grid row, or ``None`` before the grid starts."""
        if self._t0 is None or self._dt_ns is None:
            return None
        return self._t0 + int(round(self.rows * self._dt_ns))

    def step(self):
        """
        Make the next grid row if every topic has data past its instant.

        Returns
        -------
        bool
            True if a row was appended to :attr:`ring` (also counted in :attr:`rows`).

        """
        if self._dt_ns is None:
            return False
        topics = self.topics.values()
        mean = self.sampling == 'mean'
        if self._t0 is None:
            if any(not t.samples for t in topics):
                return False
            self._t0 = max(t.samples[0][0] for t in topics)
            if mean:
                self._t0 += int(math.ceil(self._dt_ns / 2.0))
            self.rows = 0
        stamp = self._t0 + int(round(self.rows * self._dt_ns))
        if mean:        # the step [lo, hi] around the row; hi is the next row's lo
            lo = self._t0 + int(round((self.rows - 0.5) * self._dt_ns))
            hi = self._t0 + int(round((self.rows + 0.5) * self._dt_ns))
        else:
            lo = hi = stamp
        for topic in topics:
            if topic.last_stamp is None or topic.last_stamp < hi:
                return False
        row = self._row
        for topic in topics:
            samples = topic.samples
            while len(samples) >= 2 and samples[1][0] <= lo:
                samples.popleft()
            t_a, v_a = samples[0]
            if t_a > lo:
                self.reset('overflow')
                return False
            if mean:
                row[topic.columns] = _interval_mean(samples, lo, hi)
            elif t_a == stamp:
                row[topic.columns] = v_a
            else:
                t_b, v_b = samples[1]
                weight = (stamp - t_a) / (t_b - t_a)
                row[topic.columns] = v_a + weight * (v_b - v_a)
        self.ring.push(stamp, row)
        self.rows += 1
        self.rows_total += 1
        return True


@dataclass
class GridSeries:
    """
    A record resampled onto the uniform DMD grid.

    Attributes
    ----------
    time : ndarray, shape (K,)
        Grid instants [s] (header-stamp time of the bag).
    values : ndarray, shape (K, n)
        Variables in SI units, columns in the order of ``names``.
    names : tuple of str
        Variable names.
    dt : float
        Grid step [s].
    stamps_ns : ndarray, shape (K,)
        Grid instants [ns], exact.
    segment : ndarray, shape (K,)
        Segment index of every row; it changes after a reset (gap, time jump), so windows
        must not straddle a change.
    rejected, resets : dict
        Counters of :class:`GridResampler`.
    encounter_period : float
        Encounter period used [s].

    """

    time: np.ndarray
    values: np.ndarray
    names: Tuple[str, ...]
    dt: float
    stamps_ns: np.ndarray
    segment: np.ndarray
    rejected: dict = field(default_factory=dict)
    resets: dict = field(default_factory=dict)
    encounter_period: Optional[float] = None


def resample_topics(topics, variables, dt, max_gap_s, sampling='mean'):
    """
    Resample per-kind message arrays onto the grid with :class:`GridResampler`.

    Messages are pushed in header-stamp order (ties in the order odometry, rudder,
    propeller), exactly as the node would receive them from a replay.

    Parameters
    ----------
    topics : dict
        ``kind -> (stamps_ns (M,), fields (M, len(FIELDS[kind])))``.
    variables : sequence of str
        State variables.
    dt : float
        Grid step [s].
    max_gap_s : float
        See :class:`GridResampler`.
    sampling : {'mean', 'interpolate'}
        See :class:`GridResampler`.

    Returns
    -------
    GridSeries

    """
    resampler = GridResampler(variables, dt, capacity=1, max_gap_s=max_gap_s,
                              sampling=sampling)
    missing = [k for k in resampler.kinds if k not in topics]
    if missing:
        raise ValueError(f'no messages of kind(s) {missing}, needed by {list(variables)}')
    order_keys, order_kind, order_index = [], [], []
    for rank, kind in enumerate(resampler.kinds):
        stamps = np.asarray(topics[kind][0], dtype=np.int64)
        order_keys.append(stamps)
        order_kind.append(np.full(len(stamps), rank))
        order_index.append(np.arange(len(stamps)))
    keys = np.concatenate(order_keys)
    kinds = np.concatenate(order_kind)
    index = np.concatenate(order_index)
    order = np.lexsort((kinds, keys))
    fields = {kind: np.asarray(topics[kind][1], dtype=float) for kind in resampler.kinds}
    stamps_out, values_out, segment_out = [], [], []
    names = resampler.kinds
    for i in order:
        kind = names[kinds[i]]
        resampler.push(kind, int(keys[i]), fields[kind][index[i]])
        while resampler.step():
            stamp, row = resampler.ring.last()
            stamps_out.append(stamp)
            values_out.append(row.copy())
            segment_out.append(resampler.segment)
    stamps_ns = np.array(stamps_out, dtype=np.int64)
    values = np.array(values_out).reshape(-1, resampler.n)
    return GridSeries(time=stamps_ns / NS, values=values, names=resampler.names,
                      dt=float(dt), stamps_ns=stamps_ns,
                      segment=np.array(segment_out, dtype=int),
                      rejected=dict(resampler.rejected), resets=dict(resampler.resets))
