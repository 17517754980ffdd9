# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
The validated options of an ADMD fit, shared by the forecaster class and the batch path.

:func:`_options` checks every keyword of :class:`ship_dmd_forecast.admd.ADMD` and
:func:`ship_dmd_forecast.dmd_forecast.forecast_windows` once and returns them as an
immutable :class:`_Options`, which the regression, the fit and the forecast read; a bad
value raises ``ValueError`` naming it.

Decisions (docs/decisions/admd-options.md):

* The defaults are the paper's method, bit for bit; every option beyond it is a keyword.
* ``True``/``False`` mean ``'paper'``/``'none'``; ``max_growth`` is accepted only with
  ``'clip'``.
* The delay-equivalent model stands in for the augmented state only with the exact
  pseudo-inverse and consecutive shifts (:attr:`_Options.uses_delay_model`): a truncated
  or regularised pseudo-inverse of ``M H`` is not ``H^+ M^+``.
"""
from dataclasses import dataclass

import numpy as np

from .augmentation import check_orders, history_length
from .dmd_stabilisation import DEFAULT_MAX_GROWTH, STABILIZATION_MODES


@dataclass(frozen=True)
class _Options:
    """Validated configuration of ``ADMD`` and ``forecast_windows``."""

    nde: int
    nts: int
    stabilize: str              # one of STABILIZATION_MODES
    delay_equivalent: bool      # requested; used only where the identity holds
    standardize: bool
    rank: object                # None, 'optimal', float in (0, 1) or int >= 1
    ridge: float                # Tikhonov weight relative to sigma_max^2
    shift_stride: int           # samples between time-shifted copies
    max_growth: float           # 'clip' only, else None
    history: int

    @property
    def exact_pinv(self):
        """Whether the regression is the paper's exact pseudo-inverse."""
        return self.rank is None and self.ridge == 0.0

    @property
    def uses_delay_model(self):
        """Whether the structural identity lets the pure-delay model stand in."""
        return self.delay_equivalent and self.exact_pinv and self.shift_stride == 1


_RANK_MESSAGE = "rank must be None, 'optimal', a float in (0, 1) or a positive integer, got "


def _options(nde, nts, stabilize, delay_equivalent, standardize, rank, ridge, shift_stride,
             max_growth):
    """Validate every option once and return them as :class:`_Options`."""
    check_orders(nde, nts, shift_stride)
    if stabilize is True or stabilize is False:
        mode = 'paper' if stabilize else 'none'
    elif isinstance(stabilize, str) and stabilize in STABILIZATION_MODES:
        mode = stabilize
    else:
        raise ValueError(f'stabilize must be True, False or one of {STABILIZATION_MODES}, '
                         f'got {stabilize!r}')
    if max_growth is None:
        growth = DEFAULT_MAX_GROWTH if mode == 'clip' else None
    elif mode != 'clip':
        raise ValueError(f"max_growth applies only to stabilize='clip', not {mode!r}")
    elif isinstance(max_growth, bool) or not isinstance(max_growth, (int, float, np.number)) \
            or not max_growth >= 1.0:
        raise ValueError(f'max_growth must be a number >= 1 (modal growth factor), '
                         f'got {max_growth!r}')
    else:
        growth = float(max_growth)
    if rank is None or (isinstance(rank, str) and rank == 'optimal'):
        pass
    elif isinstance(rank, (bool, np.bool_)):
        raise ValueError(_RANK_MESSAGE + repr(rank))
    elif isinstance(rank, (int, np.integer)):
        if rank < 1:
            raise ValueError(f'rank must be a positive integer, got {rank}')
        rank = int(rank)
    elif isinstance(rank, (float, np.floating)):
        if not 0.0 < rank < 1.0:
            raise ValueError(f'a float rank is an energy fraction in (0, 1), got {rank}')
        rank = float(rank)
    else:
        raise ValueError(_RANK_MESSAGE + repr(rank))
    if isinstance(ridge, bool) or not isinstance(ridge, (int, float, np.number)) or \
            not (np.isfinite(ridge) and ridge >= 0):
        raise ValueError(f'ridge must be a finite number >= 0 (relative to sigma_max^2), '
                         f'got {ridge!r}')
    return _Options(nde=int(nde), nts=int(nts), stabilize=mode,
                    delay_equivalent=bool(delay_equivalent), standardize=bool(standardize),
                    rank=rank, ridge=float(ridge), shift_stride=int(shift_stride),
                    max_growth=growth, history=history_length(nde, nts, shift_stride))
