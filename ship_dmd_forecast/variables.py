# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
Registry of the state variables the forecaster can put in its DMD state.

Every variable is computed from the flat field vector of ONE input kind (see
:data:`ship_dmd_forecast.messages.FIELDS`), so it can be evaluated the moment a message
of that kind arrives, before resampling onto the DMD grid. Extractors are vectorised: they
take a ``(K, len(FIELDS[kind]))`` array of K messages and return K values.

Conventions (REP 103, SI units, radians)
----------------------------------------
- ``roll``, ``pitch``, ``yaw``: intrinsic z-y'-x'' Euler angles of the odometry quaternion
  (yaw about z up, then pitch about the new y, then roll about the new x). The quaternion is
  normalised first. ``yaw`` is returned wrapped to (-pi, pi] by :func:`extract`; it is
  declared ``wraps=True`` and the grid (:mod:`ship_dmd_forecast.grid`) unwraps it
  continuously from message to message, so a ship turning many circles has a yaw that keeps
  growing (about -2 pi per starboard circle) and is interpolated without 2 pi jumps.
- ``x``, ``y``, ``z``: position of the reference point in the odometry ``header.frame_id``
  (carriage frame for 5415M, earth frame for KCS).
- ``surge``, ``sway``, ``heave``: the carriage-frame position projected on the ship's
  heading axes, ``surge = x cos(yaw) + y sin(yaw)``, ``sway = -x sin(yaw) + y cos(yaw)``,
  ``heave = z`` (the paper's "carriage coordinate system, projected onto the ship axes").
- ``u``, ``v``, ``w`` [m/s] and ``p``, ``q``, ``r`` [rad/s]: body-axis twist (``base_link``:
  x forward, y to port, z up).
- ``drift_angle = atan2(v, u)`` [rad]: the angle from the ship's x axis to its velocity
  over ground, positive counter-clockwise about z up, i.e. positive when the ship slides to
  port. In a starboard turn the bow points into the turn and the ship slides outward (to
  port), so the drift angle is positive there; this is the same sign as the manoeuvring
  convention ``beta = atan(-v'/u)`` with ``v'`` positive to starboard (MMG, Yasukawa and
  Yoshimura 2015). It is 0 when the ship is at rest.
- ``speed = sqrt(u**2 + v**2)`` [m/s], horizontal speed over ground.
- ``rudder`` [rad]: position of the ``rudder`` joint, positive turning the ship to port.
- ``thrust`` [N], ``torque`` [N m]: propeller thrust and torque (WrenchStamped force.x and
  torque.x).

Plausibility limits (:data:`FIELD_LIMITS`) bound the magnitude of every raw field; a
message exceeding them, or whose quaternion norm is off by more than
:data:`QUATERNION_NORM_TOLERANCE`, is rejected as absurd by the grid.

"""
from dataclasses import dataclass
import math
from typing import Callable, Tuple

import numpy as np
from ship_dmd_forecast.messages import ArrayMath, euler_angles, FIELDS, ScalarMath

#: Plausibility bound on the magnitude of every raw field, in the field's SI unit. Values are
#: generous (a ship is not at 1e7 m nor at 100 m/s); they catch corrupt messages, not rare
#: physics.
FIELD_LIMITS = {
    'odometry': {'x': 1e7, 'y': 1e7, 'z': 1e4,
                 'qx': 1.5, 'qy': 1.5, 'qz': 1.5, 'qw': 1.5,
                 'u': 100.0, 'v': 100.0, 'w': 100.0,
                 'p': 20.0, 'q': 20.0, 'r': 20.0},
    'rudder': {'rudder': np.pi / 2},
    'propeller': {'thrust': 1e8, 'torque': 1e9},
}

#: Largest accepted deviation of the odometry quaternion's norm from 1.
QUATERNION_NORM_TOLERANCE = 0.1

_QUATERNION = ('qx', 'qy', 'qz', 'qw')


def _column(kind, field):
    return FIELDS[kind].index(field)


def _field(name):
    def extract(c, xp):
        """Return the field ``name``."""
        return c[name]
    return extract


def _roll(c, xp):
    return c['euler'][0]


def _pitch(c, xp):
    return c['euler'][1]


def _yaw(c, xp):
    return c['euler'][2]


def _surge(c, xp):
    yaw = c['euler'][2]
    return c['x'] * xp.cos(yaw) + c['y'] * xp.sin(yaw)


def _sway(c, xp):
    yaw = c['euler'][2]
    return -c['x'] * xp.sin(yaw) + c['y'] * xp.cos(yaw)


def _drift_angle(c, xp):
    return xp.atan2(c['v'], c['u'])


def _speed(c, xp):
    return xp.hypot(c['u'], c['v'])


@dataclass(frozen=True)
class Variable:
    """
    One state variable of the DMD and how to compute it.

    Attributes
    ----------
    name : str
        Registry key, also the label used in the forecast topics.
    kind : str
        Input kind it is computed from (``'odometry'``, ``'rudder'`` or ``'propeller'``).
    unit : str
        SI unit of the value.
    fields : tuple of str
        Fields of ``FIELDS[kind]`` the extractor reads (checked for NaN and limits).
    wraps : bool
        True for an angle that wraps at +-pi and must be unwrapped over time.
    description : str
        One line for documentation and diagnostics.
    extract : callable
        ``extract(columns, xp) -> values``: ``columns`` maps field names (and ``'euler'``,
        the roll, pitch, yaw triple) to scalars or arrays, ``xp`` is the scalar or the
        vectorised function set.

    """

    name: str
    kind: str
    unit: str
    fields: Tuple[str, ...]
    wraps: bool
    description: str
    extract: Callable


def _make_registry():
    pose = ('x', 'y') + _QUATERNION
    table = [
        ('x', 'odometry', 'm', ('x',), False, 'position x in the odometry frame',
         _field('x')),
        ('y', 'odometry', 'm', ('y',), False, 'position y in the odometry frame',
         _field('y')),
        ('z', 'odometry', 'm', ('z',), False, 'position z (up) in the odometry frame',
         _field('z')),
        ('surge', 'odometry', 'm', pose, False,
         'position projected on the heading axis, x cos(yaw) + y sin(yaw)', _surge),
        ('sway', 'odometry', 'm', pose, False,
         'position projected on the lateral axis, -x sin(yaw) + y cos(yaw)', _sway),
        ('heave', 'odometry', 'm', ('z',), False, 'heave, equal to z',
         _field('z')),
        ('roll', 'odometry', 'rad', _QUATERNION, False, 'roll, REP 103 z-y-x Euler angle',
         _roll),
        ('pitch', 'odometry', 'rad', _QUATERNION, False, 'pitch, REP 103 z-y-x Euler angle',
         _pitch),
        ('yaw', 'odometry', 'rad', _QUATERNION, True,
         'yaw, REP 103 z-y-x Euler angle, unwrapped continuously', _yaw),
        ('u', 'odometry', 'm/s', ('u',), False, 'surge velocity (body x)',
         _field('u')),
        ('v', 'odometry', 'm/s', ('v',), False, 'sway velocity (body y, to port)',
         _field('v')),
        ('w', 'odometry', 'm/s', ('w',), False, 'heave velocity (body z, up)',
         _field('w')),
        ('p', 'odometry', 'rad/s', ('p',), False, 'roll rate (body x)',
         _field('p')),
        ('q', 'odometry', 'rad/s', ('q',), False, 'pitch rate (body y)',
         _field('q')),
        ('r', 'odometry', 'rad/s', ('r',), False, 'yaw rate (body z)',
         _field('r')),
        ('drift_angle', 'odometry', 'rad', ('u', 'v'), False,
         'drift angle atan2(v, u), positive when sliding to port', _drift_angle),
        ('speed', 'odometry', 'm/s', ('u', 'v'), False, 'horizontal speed hypot(u, v)',
         _speed),
        ('rudder', 'rudder', 'rad', ('rudder',), False, 'rudder angle, positive to port',
         _field('rudder')),
        ('thrust', 'propeller', 'N', ('thrust',), False, 'propeller thrust',
         _field('thrust')),
        ('torque', 'propeller', 'N m', ('torque',), False, 'propeller torque',
         _field('torque')),
    ]
    return {row[0]: Variable(*row) for row in table}


#: All known variables by name.
REGISTRY = _make_registry()


def resolve(names):
    """
    Look variables up by name, in the given order.

    Parameters
    ----------
    names : sequence of str
        Variable names from :data:`REGISTRY`.

    Returns
    -------
    list of Variable

    Raises
    ------
    ValueError
        If ``names`` is empty, has duplicates or unknown names.

    """
    names = list(names)
    if not names:
        raise ValueError('the variable list is empty')
    unknown = [n for n in names if n not in REGISTRY]
    if unknown:
        raise ValueError(f'unknown variable(s) {unknown}; known: {sorted(REGISTRY)}')
    duplicates = sorted({n for n in names if names.count(n) > 1})
    if duplicates:
        raise ValueError(f'duplicate variable(s) {duplicates}')
    return [REGISTRY[n] for n in names]


def required_kinds(names):
    """Return the input kinds the variables ``names`` need, in first-use order."""
    kinds = []
    for var in resolve(names):
        if var.kind not in kinds:
            kinds.append(var.kind)
    return kinds


class KindExtractor:
    """
    Evaluate the variables of one input kind and check the fields they use.

    Parameters
    ----------
    kind : str
        Input kind.
    variables : sequence of Variable
        Variables of that kind, in output order.

    """

    def __init__(self, kind, variables):
        """Set up; see the class documentation for the parameters."""
        if kind not in FIELDS:
            raise ValueError(f'unknown input kind {kind!r}; expected one of {sorted(FIELDS)}')
        wrong = [v.name for v in variables if v.kind != kind]
        if wrong:
            raise ValueError(f'variables {wrong} are not computed from {kind!r}')
        self.kind = kind
        self.variables = list(variables)
        self.names = [v.name for v in self.variables]
        used = []
        for var in self.variables:
            for name in var.fields:
                if name not in used:
                    used.append(name)
        self.used_columns = np.array([_column(kind, f) for f in used], dtype=int)
        self.limits = np.array([FIELD_LIMITS[kind][f] for f in used], dtype=float)
        self._checks = [(_column(kind, f), FIELD_LIMITS[kind][f]) for f in used]
        self.checks_quaternion = any(f in _QUATERNION for f in used)
        self._quaternion_columns = ([_column(kind, f) for f in _QUATERNION]
                                    if self.checks_quaternion else [])
        self.needs_euler = any(v.extract in (_roll, _pitch, _yaw, _surge, _sway)
                               for v in self.variables)
        self.wraps = np.array([v.wraps for v in self.variables], dtype=bool)

    def check(self, fields):
        """
        Return why one field vector is unusable, or ``None`` when it is fine.

        Parameters
        ----------
        fields : sequence of float, length len(FIELDS[kind])
            One message's fields.

        Returns
        -------
        str or None
            ``'nonfinite'``, ``'absurd'`` or ``None``.

        """
        absurd = False
        for column, limit in self._checks:
            value = fields[column]
            if not -limit <= value <= limit:
                if value != value or value in (math.inf, -math.inf):
                    return 'nonfinite'
                absurd = True
        if absurd:
            return 'absurd'
        if self.checks_quaternion:
            qx, qy, qz, qw = (fields[i] for i in self._quaternion_columns)
            if abs(math.sqrt(qx * qx + qy * qy + qz * qz + qw * qw) - 1.0) > \
                    QUATERNION_NORM_TOLERANCE:
                return 'absurd'
        return None

    def _columns(self, values, xp):
        columns = dict(zip(FIELDS[self.kind], values))
        if self.needs_euler:
            columns['euler'] = euler_angles(columns['qx'], columns['qy'], columns['qz'],
                                            columns['qw'], xp)
        return columns

    def one(self, fields):
        """Evaluate the variables on one message's fields; return a list of floats."""
        columns = self._columns([float(v) for v in fields], ScalarMath)
        return [float(var.extract(columns, ScalarMath)) for var in self.variables]

    def __call__(self, fields):
        """Evaluate the variables on ``(K, nfields)`` fields; return ``(K, nvars)``."""
        fields = np.atleast_2d(np.asarray(fields, dtype=float))
        columns = self._columns(list(fields.T), ArrayMath)
        out = np.empty((fields.shape[0], len(self.variables)))
        for j, var in enumerate(self.variables):
            out[:, j] = var.extract(columns, ArrayMath)
        return out


def extract(names, kind, fields):
    """
    Evaluate the variables ``names`` of input kind ``kind`` on stacked field vectors.

    Angles that wrap (yaw) are returned wrapped; use :func:`numpy.unwrap` over time or the
    grid, which unwraps them message by message.

    Parameters
    ----------
    names : sequence of str
        Variables, all of input kind ``kind``.
    kind : str
        Input kind of ``fields``.
    fields : ndarray, shape (K, len(FIELDS[kind]))
        Field vectors of K messages.

    Returns
    -------
    ndarray, shape (K, len(names))
        Values in SI units.

    """
    return KindExtractor(kind, resolve(names))(fields)
