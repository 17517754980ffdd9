# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
Units of the figures: every axis says its unit, and angles are shown in degrees.

Values stay SI (radians) everywhere else; only a figure converts, through
:func:`display_unit`, so ``values * scale`` is what its axis ``axis_label(name)`` says.
"""
import math

from ship_dmd_forecast.variables import REGISTRY

#: SI units shown in another unit: (shown unit, factor from SI).
_SHOWN = {'rad': ('deg', 180.0 / math.pi), 'rad/s': ('deg/s', 180.0 / math.pi)}


def display_unit(name, unit=None):
    """
    Return ``(scale, unit)`` that turn an SI value of ``name`` into the value shown.

    Parameters
    ----------
    name : str
        A variable of :data:`ship_dmd_forecast.variables.REGISTRY`, or any other name.
    unit : str, optional
        The SI unit, for names outside the registry (default: the registry's, else ``-``).

    Returns
    -------
    (float, str)
        Factor and shown unit: radians become degrees, rad/s become deg/s.

    """
    if unit is None:
        unit = REGISTRY[name].unit if name in REGISTRY else '-'
    shown, scale = _SHOWN.get(unit, (unit, 1.0))
    return scale, shown


def axis_label(name, unit=None):
    """Return ``'name [unit]'`` with the shown unit of :func:`display_unit`."""
    return f'{name} [{display_unit(name, unit)[1]}]'
