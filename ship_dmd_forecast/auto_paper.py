# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
The paper's ADMD in :class:`ship_dmd_forecast.auto.AutoForecaster`'s short-history forecast.

On a short history the backtests that choose and combine ``auto``'s models start from two to
a few waves of training, so they judge fits other than the final ones, and ``auto`` forecast
worse than the paper's fixed ADMD at some leads up to about 32 waves (issue 22,
``docs/decisions/auto.md#short-history-paper``). :class:`PaperSetup` is that ADMD (the
paper's method, :class:`ship_dmd_forecast.admd.ADMD`, on the last ``niw`` waves, as
``method: paper`` runs it); :func:`with_paper` blends its forecast into ``auto``'s models'
for the stationary variables (not the drifting ones, positions, whose naive forecast is the
last value), with a weight per lead and variable that is the smaller of the history's,
:func:`paper_weight` (1 at the minimum history of 8 waves, falling linearly to 0 at
:data:`PAPER_END_WAVES`, from where nothing changes), and the backtests' evidence,
:func:`paper_evidence` (the inverse-MSE weight of the two on the calibration origins). The
blend is made before the climatological hand-over, the step bound and the calibration of
the band, so the band is calibrated on the backtests of the forecaster that is used.
"""
from dataclasses import dataclass

import numpy as np

from .admd import ADMD
from .augmentation import history_length
from .auto_selection import combination_weights, COMBINE_POOL_LEADS, pooled

#: History [waves] from which the paper's ADMD has no weight in ``auto``'s forecast: the
#: node's default history, where the backtests calibrate the selection.
PAPER_END_WAVES = 64
#: History [waves] at which the forecast is the paper's ADMD alone: ``auto``'s minimum.
PAPER_FULL_WAVES = 8


@dataclass(frozen=True)
class PaperSetup:
    """
    The paper's ADMD setup (Serani et al.; ``config/5415m.yaml``'s by default).

    Attributes
    ----------
    niw : int
        Training window [waves].
    nde, nts : int
        Time derivatives and time-shifted copies in the state.
    stabilize : bool
        The paper's stabilisation (``|lambda| > 1`` moved to the unit circle).

    """

    niw: int = 8
    nde: int = 2
    nts: int = 2
    stabilize: bool = True

    def forecasts(self, x, origins, samples_per_wave, steps, dt):
        """
        Forecast ``steps`` samples from every origin ``o`` (the model knows ``x[:o]``).

        The window is the last ``niw`` waves and the state's history before ``o`` (all of
        ``x[:o]`` if shorter). Returns (J, steps, n) in the units of ``x``.
        """
        window = self.niw * samples_per_wave + history_length(self.nde, self.nts)
        model = ADMD(nde=self.nde, nts=self.nts, stabilize=self.stabilize)
        return np.stack([model.fit(x[max(0, o - window):o], dt).forecast(steps)
                         for o in origins])


def paper_weight(length, lags, samples_per_wave):
    """
    Weight in [0, 1] of the paper's ADMD on a history of ``length`` samples.

    1 at ``auto``'s minimum of :data:`PAPER_FULL_WAVES` waves after the ``lags`` leading
    samples and one more sample, 0 from :data:`PAPER_END_WAVES` waves and the lags on (the
    node's window of that history), linear in the length between.
    """
    full = lags + 1 + PAPER_FULL_WAVES * samples_per_wave
    end = lags + PAPER_END_WAVES * samples_per_wave
    return float(np.clip((end - length) / (end - full), 0.0, 1.0))


def paper_evidence(composed, paper, observed, valid, samples_per_wave):
    """
    Inverse-MSE weight (H, n) of the paper's ADMD against ``auto``'s forecast on backtests.

    ``composed`` and ``paper`` (J, H, n) are the two forecasts from the final origin and the
    calibration origins, ``observed`` and ``valid`` (J-1, H, n / 1) the truth of the latter.
    The weight of the Bates-Granger combination of the two, pooled over
    :data:`~ship_dmd_forecast.auto_selection.COMBINE_POOL_LEADS` leads on either side; 1
    where no backtest reaches a lead (no evidence against the ADMD).
    """
    weight = combination_weights(np.stack([composed, paper]), observed, valid,
                                 samples_per_wave)[1]
    scored = pooled(np.sum(valid, axis=0, dtype=float),
                    COMBINE_POOL_LEADS * samples_per_wave // 32)       # (H, 1)
    return np.where(scored > 0, weight, 1.0)


def with_paper(setup, x, origins, composed, drifting, lags, samples_per_wave, dt,
               evidence=None, truth=None):
    """
    Blend the paper's ADMD into ``composed`` (J, H, n), the forecasts from ``origins``.

    The weight is the smaller of the history's (:func:`paper_weight`) and the backtests'
    ``evidence`` (H, n) (:func:`paper_evidence`; with ``truth``, the pair (observed, valid) of
    ``origins[1:]``, it is computed here), and 0 for the ``drifting`` (n,) variables: the ADMD
    standardises over its window, and a position leaves it (12 waves of ``kcs_basin``: median
    NRMSE of ``x`` at NOW 2 0.02 without the ADMD, 0.88 with it). Returns the blend
    (``composed`` itself where no weight is left) and the evidence (None if not computed).
    """
    weight = 0.0 if setup is None else (paper_weight(x.shape[0], lags, samples_per_wave)
                                        * ~np.asarray(drifting))
    if not np.any(weight):
        return composed, evidence
    paper = setup.forecasts(x, origins, samples_per_wave, composed.shape[1], dt)
    if truth is not None:
        evidence = paper_evidence(composed, paper, *truth, samples_per_wave)
    weight = weight if evidence is None else np.minimum(weight, evidence)
    return (1.0 - weight) * composed + weight * paper, evidence
