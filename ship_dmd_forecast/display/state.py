# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
What the bridge display shows: the thread-safe state behind the page, ROS-free.

The ROS node (:mod:`ship_dmd_forecast.ros.bridge_display`) feeds it from its topics; the HTTP
server (:mod:`ship_dmd_forecast.display.server`) reads :meth:`DisplayState.snapshot` from its
own threads, once per update and client. Every value leaves in display units (radians as
degrees, metres as metres), with its unit; nothing in a snapshot is NaN or inf (JSON ``null``
instead), so the page never has to guess.

Forecast age is counted on the ship's clock: the newest observed input stamp less the
forecast's origin stamp, plus the wall time since that newest input arrived (so a display
whose inputs stop still sees its forecast age); the forecast is stale beyond
``stale_after_waves`` encounter periods (docs/bridge_display.md).
"""
import collections
import json
import math
import re
import threading
import time

from ship_dmd_forecast.variables import resolve

#: Display unit and factor from each SI unit of :mod:`ship_dmd_forecast.variables`.
DISPLAY_UNITS = {'rad': ('deg', 180.0 / math.pi), 'rad/s': ('deg/s', 180.0 / math.pi)}
#: Diagnostic levels (diagnostic_msgs/DiagnosticStatus) as words.
LEVELS = {0: 'OK', 1: 'WARN', 2: 'ERROR', 3: 'STALE'}
#: Most observed points per variable in one snapshot (the page is a few hundred pixels wide).
MAX_POINTS = 240
#: Decimals of the times [s] and of the values (display units) that leave for the page.
TIME_DECIMALS, VALUE_DECIMALS = 3, 4
#: A series' place in a snapshot before its JSON, encoded once, is put in (:func:`_raw`).
_PLACE = re.compile(r'"\\u0000(\d+)\\u0000"')


def display_unit(si_unit):
    """Return ``(unit, factor)`` turning a value in ``si_unit`` into the display unit."""
    return DISPLAY_UNITS.get(si_unit, (si_unit, 1.0))


def _finite(value, decimals=VALUE_DECIMALS):
    """Return ``value`` rounded to ``decimals``, or None if it is None or not finite."""
    if value is None or not math.isfinite(value):
        return None
    return round(value, decimals)


class DisplayState:
    """
    The latest observations, forecast, band, calm-window answer and health, for the page.

    Parameters
    ----------
    variables : sequence of str
        Variables to show, names of :data:`ship_dmd_forecast.variables.REGISTRY`.
    waves_shown : float
        Encounter waves of observations kept before the newest one, > 0.
    stale_after_waves : float
        Forecast age, in encounter periods, beyond which the forecast is stale, > 0.
    clock : callable, optional
        Monotonic wall clock [s] (default :func:`time.monotonic`; tests pass their own).

    Raises
    ------
    ValueError
        If a variable is unknown or a duration is not positive.

    """

    def __init__(self, variables, waves_shown=3.0, stale_after_waves=2.0, clock=time.monotonic):
        """Set up an empty state; see the class documentation."""
        self.variables = resolve(variables)
        for name, value in (('waves_shown', waves_shown),
                            ('stale_after_waves', stale_after_waves)):
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f'{name} must be a positive number, got {value!r}')
        self.waves_shown = float(waves_shown)
        self.stale_after_waves = float(stale_after_waves)
        self._clock = clock
        self._lock = threading.Lock()
        # display-ready [time, value] pairs per variable: a snapshot only slices them
        self._observed = {v.name: collections.deque() for v in self.variables}
        self._factor = {v.name: display_unit(v.unit)[1] for v in self.variables}
        self._newest_stamp = None       # ship clock [s] of the newest observation
        self._newest_arrival = None     # wall clock [s] when it arrived
        self._forecast = None           # {'stamp', 'dt', 'values': {name: [...]}}
        self._bands = {}                # 'lower'/'upper' -> same layout as the forecast
        self._period = None
        self._quiescence = None
        self._health = None
        self.rejected = 0

    # -- inputs (ROS thread) ---------------------------------------------------------------
    def observe(self, stamp_s, values):
        """
        Add one observation.

        Parameters
        ----------
        stamp_s : float
            Header stamp of the input message [s, ship clock].
        values : dict
            ``name -> value`` in SI units, for some of the shown variables; non-finite
            values are dropped and counted in :attr:`rejected`.

        """
        now = self._clock()
        stamp_s = _finite(stamp_s, TIME_DECIMALS)
        if stamp_s is None:
            with self._lock:
                self.rejected += len(values)
            return
        with self._lock:
            went_back = False
            for name, value in values.items():
                series = self._observed.get(name)
                if series is None:
                    continue
                value = _finite(value * self._factor[name])
                if value is None:
                    self.rejected += 1
                    continue
                if series and stamp_s == series[-1][0]:
                    self.rejected += 1      # a duplicate
                    continue
                if series and stamp_s < series[-1][0]:
                    series.clear()      # the replay or the ship's clock went back: start anew
                    went_back = True
                series.append((stamp_s, value, f'[{stamp_s!r},{value!r}]'))
            if went_back or self._newest_stamp is None or stamp_s > self._newest_stamp:
                self._newest_stamp = stamp_s
                self._newest_arrival = now
            self._trim()

    def _trim(self):
        if self._period is None or self._newest_stamp is None:
            keep_from = -math.inf
        else:
            keep_from = self._newest_stamp - self.waves_shown * self._period
        for series in self._observed.values():
            while series and series[0][0] < keep_from:
                series.popleft()
            while len(series) > 20 * MAX_POINTS:       # no period yet: bound the memory
                series.popleft()

    def forecast(self, band, stamp_s, dt_s, series):
        """
        Keep the newest forecast trajectory, or one side of its band.

        Parameters
        ----------
        band : {'forecast', 'lower', 'upper'}
            Which trajectory this is.
        stamp_s : float
            Its origin, the last observed grid sample [s, ship clock].
        dt_s : float
            Lead step [s]; lead ``k`` (from 0) is ``(k + 1) dt_s`` after ``stamp_s``.
        series : dict
            ``name -> sequence`` of the values at the leads, SI units; names not shown are
            ignored.

        """
        if band not in ('forecast', 'lower', 'upper'):
            raise ValueError(f'unknown band {band!r}')
        stamp_s, dt_s = float(stamp_s), float(dt_s)
        times = [_finite(stamp_s + (k + 1) * dt_s, TIME_DECIMALS)
                 for k in range(max(len(x) for x in series.values()) if series else 0)]
        kept = {name: [[t, _finite(float(x) * factor)] for t, x in zip(times, series[name])]
                for name, factor in self._factor.items() if name in series}
        entry = {'stamp': stamp_s, 'values': kept,
                 'json': {name: json.dumps(pairs, separators=(',', ':'))
                          for name, pairs in kept.items()}}
        with self._lock:
            if band == 'forecast':
                self._forecast = entry
            else:
                self._bands[band] = entry

    def encounter_period(self, period_s):
        """Set the encounter period in use [s] (ignored unless finite and positive)."""
        if math.isfinite(period_s) and period_s > 0:
            with self._lock:
                self._period = float(period_s)
                self._trim()

    def health(self, level, message, values):
        """Set the forecaster's last diagnostics: level (0..3), message, ``key -> str``."""
        with self._lock:
            self._health = {'level': int(level), 'message': _text(message),
                            'values': _texts(values), 'arrival': self._clock()}

    def quiescence(self, stamp_s, level, message, values):
        """Set the last ``~/quiescence`` answer (docs/quiescence.md): level, message, keys."""
        with self._lock:
            self._quiescence = {'stamp': float(stamp_s), 'level': int(level),
                                'message': _text(message), 'values': _texts(values),
                                'arrival': self._clock()}

    # -- output (HTTP threads) ---------------------------------------------------------------
    def snapshot(self):
        """Return what the page shows now, as a dict (docs/bridge_display.md)."""
        return json.loads(self.snapshot_json())

    def snapshot_json(self):
        """
        Return what the page shows now, as JSON text (docs/bridge_display.md).

        The series are encoded once, when they arrive, and put in as they are: a snapshot
        costs the small dict around them (bench/bench_display.py).
        """
        fragments = []

        def raw(text):
            fragments.append(text)
            return f'\0{len(fragments) - 1}\0'

        view = self._view(raw)
        return _PLACE.sub(lambda m: fragments[int(m.group(1))],
                          json.dumps(view, separators=(',', ':'), allow_nan=False))

    def _view(self, raw):
        now = self._clock()
        with self._lock:
            age = self._forecast_age(now)
            stale_after = (None if self._period is None
                           else self.stale_after_waves * self._period)
            return {
                'now_stamp_s': _finite(self._now_stamp(now), TIME_DECIMALS),
                'encounter_period_s': _finite(self._period),
                'forecast_age_s': _finite(age),
                'stale_after_s': _finite(stale_after),
                'forecast_stale': (self._forecast is None or age is None or stale_after is None
                                   or age > stale_after),
                'variables': [self._variable(v, raw) for v in self.variables],
                'quiescence': self._quiescence_view(now, stale_after),
                'health': self._health_view(now, age),
            }

    def _now_stamp(self, now):
        if self._newest_stamp is None:
            return None
        return self._newest_stamp + (now - self._newest_arrival)

    def _forecast_age(self, now):
        current = self._now_stamp(now)
        if self._forecast is None or current is None:
            return None
        return max(0.0, current - self._forecast['stamp'])

    def _variable(self, var, raw):
        observed = self._observed[var.name]
        step = max(1, math.ceil(len(observed) / MAX_POINTS))
        shown = list(observed)[::-1][::step][::-1]
        view = {'name': var.name, 'unit': display_unit(var.unit)[0],
                'description': var.description,
                'observed': raw('[' + ','.join(entry[2] for entry in shown) + ']')}
        forecast = self._forecast
        if forecast is not None and var.name in forecast['values']:
            shift = self._unwrap_shift(var, observed, forecast['values'][var.name])
            bands = [self._bands.get(side) for side in ('lower', 'upper')]
            if all(b is not None and b['stamp'] == forecast['stamp']
                   and var.name in b['values'] for b in bands):
                view['lower'], view['upper'] = (_series(b, var.name, shift, raw) for b in bands)
            view['forecast'] = _series(forecast, var.name, shift, raw)
        return view

    def _unwrap_shift(self, var, observed, forecast):
        """Return the turns (display unit) that put an unwrapped angle's forecast by the data."""
        if not var.wraps or not observed or not forecast or forecast[0][1] is None:
            return 0.0
        turn = 2 * math.pi * self._factor[var.name]
        return turn * round((observed[-1][1] - forecast[0][1]) / turn)

    def _quiescence_view(self, now, stale_after):
        """Return the answer; its leads count from its origin, ``age_s`` before now."""
        q = self._quiescence
        if q is None:
            return {'state': 'absent', 'message': 'no ~/quiescence received', 'stale': True}
        values = q['values']
        state = values.get('state') or q['message'].split(':')[0]
        current = self._now_stamp(now)
        age = None if current is None else max(0.0, current - q['stamp'])
        view = {'state': state, 'message': q['message'], 'age_s': _finite(age),
                'stamp_s': _finite(q['stamp'], TIME_DECIMALS),
                'stale': age is None or stale_after is None or age > stale_after}
        for key in ('t_op_s', 'confidence', 'dt_s', 'horizon_s', 'p_window',
                    'expected_start_s', 'seconds_to_window', 'p_next_window', 'p_go_now'):
            view[key] = _number(values.get(key))
        for key in ('limits', 'binding_limit', 'reason'):
            view[key] = values.get(key, '')
        for key in ('p_within', 'p_complete'):
            view[key] = [_number(x) for x in values.get(key, '').split(',') if x.strip()]
        return view

    def _health_view(self, now, age):
        h = self._health
        view = {'forecast_age_s': _finite(age)}
        if h is None:
            view.update(status='NO DIAGNOSTICS', message='no /diagnostics from the forecaster')
            return view
        values = h['values']
        skill = sorted((int(k.rsplit('_', 1)[1]), _number(v)) for k, v in values.items()
                       if k.startswith('skill_nrmse_now_') and k.rsplit('_', 1)[1].isdigit())
        view.update(status=LEVELS.get(h['level'], str(h['level'])), message=h['message'],
                    age_s=_finite(now - h['arrival']),
                    encounter_period_s=_number(values.get('encounter_period_s')),
                    encounter_period_estimate_s=_number(
                        values.get('encounter_period_estimate_s')),
                    skill_nrmse=[[waves, x] for waves, x in skill],
                    method=values.get('method', ''), choice=values.get('choice', ''),
                    forecasts_published=_number(values.get('forecasts_published')))
        return view


def _number(text):
    """Return a finite float from a diagnostic value string, or None (``none``, garbage)."""
    try:
        return _finite(float(text))
    except (TypeError, ValueError):
        return None


def _series(entry, name, shift, raw):
    """Return the placed JSON of one forecast series, moved by ``shift`` (display unit)."""
    if not shift:
        return raw(entry['json'][name])
    return [[t, None if x is None else _finite(x + shift)] for t, x in entry['values'][name]]


def _text(value):
    """Return ``value`` as a string without NUL characters (they mark places in a snapshot)."""
    return str(value).replace('\0', '')


def _texts(values):
    """Return ``key -> value`` as strings without NUL characters."""
    return {_text(k): _text(v) for k, v in values.items()}
