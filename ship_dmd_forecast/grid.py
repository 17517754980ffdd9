# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
Resampling of asynchronous input topics onto the uniform DMD grid (node and study).

The forecaster node and the offline study share this one implementation: the node pushes
every message as it arrives, :func:`resample_bag` pushes a bag's messages in stamp order.

How a grid row is made
----------------------
Each accepted message is reduced to the state variables of its input kind
(:mod:`ship_dmd_forecast.variables`); wrapping angles (yaw) are unwrapped against the
previous message of the same topic. The grid instants are ``t_k = t_0 + k dt`` (integer
nanoseconds, ``dt = T_e / samples_per_wave``), with ``t_0`` the latest first stamp over the
required topics. Row ``k`` is made only once EVERY required topic has a message stamped at
or after ``t_k``; each topic's value is then the linear interpolation in header-stamp time
between its two messages bracketing ``t_k``.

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
(:class:`EncounterPeriodEstimator`, mean up-crossing period of one variable), the caller
calls :meth:`GridResampler.set_dt` when the smoothed estimate has moved by more than its
tolerance; the rows already in the buffer are then linearly re-interpolated onto the new
step, anchored at the newest row, so forecasting continues through a KCS turn without a
new warm-up (the re-interpolated rows carry a second linear interpolation, whose amplitude
error at 32 samples per wave is below (2 pi / 32)^2 / 8 = 0.5 %).

"""
from collections import deque
from dataclasses import dataclass, field
import math
from typing import Dict, Optional, Tuple

import numpy as np
from ship_dmd_forecast.bagio.schema import FIELDS
from ship_dmd_forecast.variables import KindExtractor, resolve

#: Reasons for dropping one message.
REJECTIONS = ('malformed', 'nonfinite', 'absurd', 'duplicate', 'out_of_order')
#: Reasons for a reset of the grid.
RESETS = ('time_jump', 'gap', 'overflow')

_NS = 1_000_000_000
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


class EncounterPeriodEstimator:
    """
    Online encounter period: median of recent up-crossing periods of one signal.

    The signal is centred on a running mean (cumulative until the first estimate, then an
    exponential mean with a time constant of four current periods) and an up-crossing of
    zero counts only after the centred signal went below ``-hysteresis`` times its running
    standard deviation, so noise around zero does not create spurious crossings. The
    crossing instant is interpolated linearly between samples. The estimate is the median
    of the last ``smoothing`` crossing intervals within ``[min_period_s, max_period_s]``.
    For irregular waves this is the mean up-crossing (zero-crossing) period of the
    response, which lies between the spectral-peak and the spectral-mean periods.

    Parameters
    ----------
    smoothing : int
        Crossing intervals in the median (>= 1).
    hysteresis : float
        Re-arming threshold in running standard deviations (>= 0).
    min_period_s, max_period_s : float
        Intervals outside this range [s] are ignored.

    """

    def __init__(self, smoothing=16, hysteresis=0.25, min_period_s=0.05, max_period_s=120.0):
        """Set up; see the class documentation for the parameters."""
        if smoothing < 1:
            raise ValueError(f'smoothing must be >= 1, got {smoothing}')
        if not 0.0 < min_period_s < max_period_s:
            raise ValueError('need 0 < min_period_s < max_period_s')
        self.smoothing = int(smoothing)
        self.hysteresis = float(hysteresis)
        self.min_period_s = float(min_period_s)
        self.max_period_s = float(max_period_s)
        self._intervals = deque(maxlen=self.smoothing)
        self.period = None
        self.restart()

    def restart(self):
        """Forget the signal's history (after a reset); keep the current estimate."""
        self._n = 0
        self._mean = 0.0
        self._var = 0.0
        self._prev = None
        self._armed = False
        self._last_crossing = None

    def update(self, t_s, x):
        """Feed one sample ``x`` at time ``t_s`` [s]; return the current estimate or None."""
        if self._n == 0 or self.period is None:
            self._n += 1
            delta = x - self._mean
            self._mean += delta / self._n
            self._var += (delta * (x - self._mean) - self._var) / self._n
        else:
            step = t_s - self._prev[0]
            alpha = 1.0 - math.exp(-max(step, 0.0) / (4.0 * self.period))
            delta = x - self._mean
            self._mean += alpha * delta
            self._var = (1.0 - alpha) * (self._var + alpha * delta * delta)
        centred = x - self._mean
        threshold = self.hysteresis * math.sqrt(max(self._var, 0.0))
        if centred < -threshold:
            self._armed = True
        if self._prev is not None:
            t_prev, c_prev = self._prev
            if self._armed and c_prev < 0.0 <= centred and t_s > t_prev:
                crossing = t_prev + (t_s - t_prev) * (-c_prev) / (centred - c_prev)
                if self._last_crossing is not None:
                    interval = crossing - self._last_crossing
                    if self.min_period_s <= interval <= self.max_period_s:
                        self._intervals.append(interval)
                        if len(self._intervals) >= min(3, self.smoothing):
                            self.period = float(np.median(self._intervals))
                self._last_crossing = crossing
                self._armed = False
        self._prev = (t_s, centred)
        return self.period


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

    """

    def __init__(self, variables, dt, capacity, max_gap_s, te_variable=None, estimator=None,
                 queue_length=4096):
        """Set up; see the class documentation for the parameters."""
        variables = resolve(variables)
        if not max_gap_s > 0.0:
            raise ValueError(f'max_gap_s must be > 0, got {max_gap_s}')
        self.names = tuple(v.name for v in variables)
        self.n = len(variables)
        self.max_gap_ns = int(round(max_gap_s * _NS))
        self.topics: Dict[str, _Topic] = {}
        for kind in FIELDS:
            cols = [i for i, v in enumerate(variables) if v.kind == kind]
            if cols:
                extractor = KindExtractor(kind, [variables[i] for i in cols])
                self.topics[kind] = _Topic(kind, extractor, np.array(cols), queue_length)
        self.kinds = tuple(self.topics)
        self.te_variable = te_variable
        self._te_extractor = None
        self.estimator = estimator
        if te_variable is not None:
            te_var = resolve([te_variable])[0]
            self._te_extractor = KindExtractor(te_var.kind, [te_var])
            if self.estimator is None:
                self.estimator = EncounterPeriodEstimator()
        self.ring = GridRing(capacity, self.n)
        self.rejected = dict.fromkeys(REJECTIONS, 0)
        self.resets = dict.fromkeys(RESETS, 0)
        self.segment = 0
        self.rows = 0
        self.rows_total = 0
        self._row = np.zeros(self.n)
        self._t0 = None
        self.dt = None
        self._dt_ns = None
        if dt is not None:
            self.set_dt(dt)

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
        self._dt_ns = self.dt * _NS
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
            Flat field vector (:func:`ship_dmd_forecast.bagio.schema.fields_from_message`).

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
        if self._te_extractor is not None and self._te_extractor.kind == kind:
            if self._te_extractor.check(fields) is None:
                te_value = self._te_extractor.one(fields)[0]
        topic = self.topics.get(kind)
        if topic is None:
            if te_value is not None:
                self.estimator.update(stamp_ns / _NS, te_value)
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
        values = np.array(topic.extractor.one(fields))
        if topic.last_values is not None and topic.wraps:
            for j in topic.wraps:
                values[j] += _TWO_PI * round((topic.last_values[j] - values[j]) / _TWO_PI)
        topic.samples.append((stamp_ns, values))
        topic.last_stamp = stamp_ns
        topic.last_values = values
        topic.accepted += 1
        if te_value is not None:
            self.estimator.update(stamp_ns / _NS, te_value)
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
        if self._t0 is None:
            if any(not t.samples for t in topics):
                return False
            self._t0 = max(t.samples[0][0] for t in topics)
            self.rows = 0
        stamp = self._t0 + int(round(self.rows * self._dt_ns))
        for topic in topics:
            if topic.last_stamp is None or topic.last_stamp < stamp:
                return False
        row = self._row
        for topic in topics:
            samples = topic.samples
            while len(samples) >= 2 and samples[1][0] <= stamp:
                samples.popleft()
            t_a, v_a = samples[0]
            if t_a > stamp:
                self.reset('overflow')
                return False
            if t_a == stamp:
                row[topic.columns] = v_a
            else:
                t_b, v_b = samples[1]
                weight = (stamp - t_a) / (t_b - t_a)
                row[topic.columns] = v_a + weight * (v_b - v_a)
        self.ring.push(stamp, row)
        self.rows += 1
        self.rows_total += 1
        return True


class ForecastSkill:
    """
    Live skill: NRMSE of earlier forecasts against what was then observed.

    Each forecast registered with :meth:`add` is compared, row by row, with the grid rows
    that arrive afterwards (:meth:`observe`). When all its steps have been observed, its
    NRMSE (:func:`ship_dmd_forecast.metrics.nrmse`, averaged over variables) is computed for
    every horizon of ``k = 1 .. waves`` encounter waves, over the first ``k`` waves of the
    forecast and normalised by the standard deviation of the observation over the same
    span: entry ``k - 1`` is the paper's NRMSE for ``NOW = k``. A variable constant over the
    span (infinite NRMSE unless forecast exactly) is left out of that average.
    :attr:`skill` is the mean over the last ``window`` completed forecasts. Storage is
    allocated once.

    Parameters
    ----------
    steps : int
        Forecast length in grid steps.
    n : int
        Variables.
    samples_per_wave : int
        Grid steps per encounter wave.
    max_pending : int
        Forecasts that can be awaiting observation at once.
    window : int
        Completed forecasts averaged in :attr:`skill`.

    """

    def __init__(self, steps, n, samples_per_wave, max_pending, window=10):
        """Set up; see the class documentation for the parameters."""
        self.steps = int(steps)
        self.n = int(n)
        self.samples_per_wave = int(samples_per_wave)
        self.waves = int(math.ceil(self.steps / self.samples_per_wave))
        self._forecast = np.zeros((max_pending, self.steps, self.n))
        self._observed = np.zeros((max_pending, self.steps, self.n))
        self._first = np.full(max_pending, -1, dtype=np.int64)
        self._history = np.full((window, self.waves), np.nan)
        self._history_pos = 0
        self.completed = 0
        self.dropped = 0
        self.segment = None

    def reset(self):
        """Drop pending forecasts (after a grid reset or re-grid); keep the history."""
        self.dropped += int(np.count_nonzero(self._first >= 0))
        self._first[:] = -1

    def add(self, first_index, forecast, segment=None):
        """Register a forecast whose first row is grid row ``first_index``."""
        if segment != self.segment:
            self.reset()
            self.segment = segment
        free = np.flatnonzero(self._first < 0)
        if free.size == 0:
            oldest = int(np.argmin(self._first))
            self._first[oldest] = -1
            self.dropped += 1
            free = np.array([oldest])
        slot = int(free[0])
        self._forecast[slot] = forecast
        self._first[slot] = first_index

    def observe(self, index, row, segment=None):
        """Compare grid row ``index`` with the pending forecasts covering it."""
        if segment != self.segment:
            self.reset()
            self.segment = segment
            return
        for slot in np.flatnonzero(self._first >= 0):
            offset = index - int(self._first[slot])
            if 0 <= offset < self.steps:
                self._observed[slot, offset] = row
                if offset == self.steps - 1:
                    self._complete(int(slot))

    def _complete(self, slot):
        from ship_dmd_forecast.metrics import nrmse
        spw = self.samples_per_wave
        scores = np.full(self.waves, np.nan)
        for wave in range(self.waves):
            pred = self._forecast[slot, :(wave + 1) * spw]
            true = self._observed[slot, :(wave + 1) * spw]
            if len(pred) >= 2:
                per_variable = nrmse(pred, true)
                finite = per_variable[np.isfinite(per_variable)]
                if finite.size:
                    scores[wave] = float(finite.mean())
        self._history[self._history_pos] = scores
        self._history_pos = (self._history_pos + 1) % len(self._history)
        self.completed += 1
        self._first[slot] = -1

    @property
    def skill(self):
        """Mean NRMSE per horizon (1 .. waves waves) of the last forecasts (NaN if none)."""
        done = self._history[np.isfinite(self._history).any(axis=1)]
        out = np.full(self.waves, np.nan)
        for wave in range(self.waves):
            column = done[:, wave]
            column = column[np.isfinite(column)]
            if column.size:
                out[wave] = float(column.mean())
        return out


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


def resample_topics(topics, variables, dt, max_gap_s):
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

    Returns
    -------
    GridSeries

    """
    resampler = GridResampler(variables, dt, capacity=1, max_gap_s=max_gap_s)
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
    return GridSeries(time=stamps_ns / _NS, values=values, names=resampler.names,
                      dt=float(dt), stamps_ns=stamps_ns,
                      segment=np.array(segment_out, dtype=int),
                      rejected=dict(resampler.rejected), resets=dict(resampler.resets))


def estimate_encounter_period(stamps_ns, values, smoothing=None):
    """
    Encounter period [s] of a whole record: median up-crossing period of ``values``.

    Uses :class:`EncounterPeriodEstimator` with the median over all crossing intervals of
    the record (``smoothing=None``), so online and offline estimates share one definition.

    Raises
    ------
    ValueError
        If fewer than three up-crossing intervals are found.

    """
    values = np.asarray(values, dtype=float)
    keep = np.isfinite(values)
    count = max(int(keep.sum()), 1)
    estimator = EncounterPeriodEstimator(smoothing=smoothing or count)
    for t, x in zip(np.asarray(stamps_ns)[keep], values[keep]):
        estimator.update(int(t) / _NS, float(x))
    if estimator.period is None:
        raise ValueError('fewer than three up-crossings: cannot estimate the encounter period')
    return estimator.period


def resample_bag(bag_path, variables, samples_per_wave=32, encounter_period_s=None,
                 max_gap_s=None, te_variable='pitch', topic_names=None):
    """
    Read a bag and resample it onto the DMD grid exactly as the forecaster node does.

    Parameters
    ----------
    bag_path : str or path-like
        rosbag2 directory (MCAP storage).
    variables : sequence of str
        State variables (registry names), in column order.
    samples_per_wave : int
        Grid steps per encounter wave (the paper uses 32).
    encounter_period_s : float, optional
        Encounter period [s]. ``None`` or 0: the bag's run metadata value
        (``mean_encounter_period_s`` or ``encounter_period_s``, at the top level or under
        ``run`` or ``simulation``) if present, else the median up-crossing period of
        ``te_variable`` over the whole record (:func:`estimate_encounter_period`).
    max_gap_s : float, optional
        Longest accepted interval between two messages of a topic [s]; default four grid
        steps.
    te_variable : str
        Variable used when the encounter period has to be estimated.
    topic_names : dict, optional
        ``kind -> topic`` when the bag does not use the default names of
        :data:`ship_dmd_forecast.bagio.schema.TOPICS`.

    Returns
    -------
    GridSeries

    """
    from ship_dmd_forecast.bagio.reader import read_bag
    needed = [resolve([v])[0].kind for v in variables]
    if not encounter_period_s:      # None or 0, as the node's encounter_period parameter
        encounter_period_s = None
    if encounter_period_s is None:
        needed.append(resolve([te_variable])[0].kind)
    bag = read_bag(bag_path, required=tuple(dict.fromkeys(needed)), topics=topic_names)
    topics = {kind: (data.stamps_ns, data.values) for kind, data in bag.topics.items()}
    if encounter_period_s is None:
        encounter_period_s = _metadata_period(bag)
    if encounter_period_s is None:
        te_var = resolve([te_variable])[0]
        if te_var.kind not in topics:
            raise ValueError(f'no {te_var.kind} messages to estimate the encounter period')
        stamps, fields = topics[te_var.kind]
        values = KindExtractor(te_var.kind, [te_var])(fields)[:, 0]
        encounter_period_s = estimate_encounter_period(stamps, values)
    if not (encounter_period_s > 0.0 and samples_per_wave >= 1):
        raise ValueError('need encounter_period_s > 0 and samples_per_wave >= 1')
    dt = encounter_period_s / samples_per_wave
    series = resample_topics(topics, variables, dt, max_gap_s or 4.0 * dt)
    series.encounter_period = float(encounter_period_s)
    return series


def _metadata_period(bag):
    """Return the mean encounter period [s] recorded in a bag's run metadata, or None."""
    metadata = getattr(bag, 'metadata', None) or {}
    for section in (metadata, metadata.get('simulation') or {}, metadata.get('run') or {}):
        for key in ('encounter_period_s', 'mean_encounter_period_s', 'mean_encounter_period',
                    'encounter_period'):
            value = section.get(key)
            if isinstance(value, (int, float)) and value > 0:
                return float(value)
    return None
