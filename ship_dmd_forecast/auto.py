# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
The recommended forecaster: ADMD-family models chosen per horizon wave by backtests.

:class:`AutoForecaster` fits a small set of linear delay models (the DMD family in companion
form) and a naive forecast on the given history, scores them by rolling-origin backtests
inside that history, and returns per horizon wave and variable the incumbent model (the
inverse-MSE combination of two long-memory VARs) unless another candidate is better by a
clear margin, with split-conformal prediction intervals calibrated on the same backtests.
:meth:`AutoForecaster.refit` refits the chosen models on a new history and keeps the
selection and calibration.

Measurements below: median over random held-out windows (64 waves of history, 4 after) of
the NRMSE averaged over variables at NOW = 1/2/4 waves, on the committed bags, development
seeds 3-6 (30-40 windows; never seed 0), with ``bench/bench_auto.py``-style scoring; the
bench also runs on bags simulated with another simulator seed (``--bag-root``). They were
taken on point-interpolated grid rows, before step means became the grid's default
(:mod:`ship_dmd_forecast.grid`, ``grid_sampling``); the choices were not re-tuned after it.

Decisions and their reasons:

* **Candidates** (:data:`DEFAULT_CANDIDATES`, strides in units of ``samples_per_wave / 32``):
  first the delay model a practitioner writes, a VAR with lags
  ``0, 2, ..., 32`` (one wave of memory) trained on all the past: exactly the study's VAR
  baseline (:class:`ship_dmd_forecast.baselines.VAR` defaults) on the same window. All the
  past against the last 60 waves: 0.319/0.494/0.717 against 0.307/0.457/0.696 (5415M),
  0.423/0.515/0.724 against 0.414/0.519/0.717 (noisy), 0.033/0.056/0.136 against
  0.033/0.055/0.135 (KCS), seed 3: a tie within the noise of 40 windows, so the longer,
  steadier training that equals the baseline is kept (32 waves is clearly worse:
  KCS 0.081/0.166/0.553). Third the paper's best 5415M setup ADMD(NIW 8, NDE 2, NTS 2) in
  its delay-equivalent form (lags 0..3 on the last 8 waves, the structural identity of
  :mod:`ship_dmd_forecast.admd`), which adapts fast to a changing sea; last the naive
  forecast (below). All are least-squares VARs with intercept and a tiny relative ridge
  (1e-6, see :mod:`ship_dmd_forecast.baselines`): a least-squares VAR with Hankel delays
  is ADMD(NDE 0, NTS q) in companion form. Larger ridges were worse everywhere (1e-4:
  5415M 0.419/0.544/0.800, KCS 0.082/0.136/0.271). Stabilised (``stabilize='clip'``) ADMD
  candidates were not added: every candidate costs selection noise and fit time, and the
  margin rule below rarely leaves the incumbent anyway. Second in the list (before the
  ADMD setup), a **longer memory**, lags ``0, 2, ..., 48`` (1.5 waves) on all the past.
  Alone (seed 3 / seed 4): 5415M 0.353/0.574/0.922 and 0.385/0.552/0.751 against the
  one-wave VAR's 0.405/0.625/0.922 and 0.412/0.507/0.785; noisy 0.411/0.671/0.939 and
  0.440/0.561/0.769 against 0.407/0.639/0.908 and 0.466/0.595/0.812; KCS 0.013/0.025/0.091
  against 0.019/0.042/0.146. Better mostly, not everywhere (noisy seed 3, 5415M seed 4 at
  NOW 2), so it does not replace the one-wave VAR: the two are combined (below). Its lags
  contain the one-wave VAR's as leading columns, so both share one Gram matrix and one
  Cholesky factorisation per origin: the leading block of the factor is the factor of the
  nested model's normal matrix (the penalty of a column depends on that column only).
  That, and a running sum instead of ``np.cumsum`` over the origins, keeps the KCS fit near
  the old budget although the long model has 276 unknowns per equation.
* **Incumbent: inverse-MSE combination** of the first :data:`DEFAULT_COMBINE` (2)
  candidates, the two VARs (Bates & Granger 1969): weights per lead and variable
  proportional to the inverse backtest mean square error, pooled over
  :data:`COMBINE_POOL_LEADS` (8/32 of a wave) leads on either side, so the weights vary
  smoothly with the lead and the combined forecast has no jump at a horizon-wave boundary.
  Measured against the one-wave VAR (= the study's baseline) and the two alternatives, the
  long VAR as incumbent and plain margin selection among the three candidates:
  combination 5415M 0.364/0.569/0.893 (seed 3), 0.370/0.513/0.751 (seed 4); noisy
  0.403/0.661/0.932, 0.464/0.561/0.798; KCS 0.014/0.030/0.110, 0.014/0.032/0.116. The long
  VAR as incumbent had the larger gains on KCS and the larger losses on noisy 5415M (seed
  3: 0.411/0.670/0.939); selection with the one-wave VAR as incumbent almost never left it
  on 5415M (no gain). The combination is the hedge: on 18 bag-seed-NOW cells it lost to
  the baseline 4 times by at most 3 % (noisy seed 3 NOW 2 and 4), the long VAR 6 times by
  up to 7 %. Weights from the error covariance (the minimum-variance combination of the
  same paper) were no better (5415M seed 4 0.389/0.532/0.761, noisy seed 3
  0.398/0.676/0.944) and are noisier to estimate (Smith & Wallis 2009); not used. The
  weights come from the same backtests that score the combination, a slight optimism in
  its selection loss shared with every other choice made on them.
* **Naive forecast per variable.** The window mean for a stationary variable, the last value
  for a drifting one (a position in the earth or carriage frame), whichever has the lower
  backtest error over all leads.
* **Rolling-origin backtests, strictly from the past.** Origins ``o`` (the model knows
  ``x[0:o]``) are spaced by one wave, counted back from the end of the history, from the
  middle of the usable history (at least 2 waves of training) to its end. At an origin every
  candidate is fitted on one-step pairs whose target lies before ``o`` only; the naive
  forecasts use ``x[0:o]``. The forecast of lead ``h`` from origin ``o`` is scored where
  ``o + h <= T``. Per candidate, the Gram matrix of every training window is a difference
  of prefix sums of one-wave segment Gram matrices (one batched product), the normal
  equations of all origins are solved in one batch, and all forecasts are iterated in one
  batch in the candidate's own lag layout. One-wave spacing (half a wave before) halves the
  solves and recursions; KCS (11 variables, 64 waves) fit 131 ms to 57 ms.
* **Conservative selection per horizon wave and variable** (Diebold & Mariano 1995). The
  loss of a candidate at an origin is the log of its mean square error over the wave, per
  variable (a geometric mean: robust to the few origins where a model runs away, as the
  study's medians are); only origins whose whole wave lies in the history count. Another
  candidate replaces the incumbent only if its mean loss is lower by more than
  :data:`DEFAULT_MARGIN` (3) Newey-West (1987) standard errors of the loss difference
  (Bartlett weights up to the lag of origins that share targets). Per variable, because a
  model may be good for motions and bad for a drifting position at the same lead (noisy
  5415M, wave 4: VAR relative errors 0.5 on heave, roll and pitch, 4-5 on sway).
  Measured: plain selection by the lowest mean square error (the previous rule) was up to
  0.09 worse than the VAR at NOW 4 (noisy 5415M seed 4: 0.733 against 0.686); with the log
  loss, margin 1: 0.670 (clean) and 0.669 (noisy) against VAR 0.646/0.686; margin 2:
  0.651/0.682, but seed 6 clean 0.775 against 0.717. The effective number of origins is
  small (about 28 overlapping ones for wave 4) and the Newey-West error underestimates the
  uncertainty, hence 3.
* **Ill-posed fits must beat the naive forecast in plain mean square error.** The log loss
  that ranks the models discounts the origins where a model runs away, which is right for a
  well-posed fit, where they are rare. With fewer than :data:`OVERFIT_RATIO` training rows
  per regressor (a 25-lag VAR of 7 variables has 176 regressors; 8 waves give 256 rows) they
  are common, so such a model is used at a wave only if its arithmetic backtest mean square
  error is below the naive forecast's. On 64 waves no default candidate is ill-posed and
  nothing changes. Measured: on 9 waves of weakly predictable AR(1) data the median ratio of
  auto's error to the window mean's is 1.15 without this rule and below 1.1 with it
  (``test_auto.py``); applying the plain-error rule to every fit instead made clean 5415M at
  NOW 4 worse than the VAR (0.887 against 0.852, 1001 windows of the study), because a
  long-memory model's mean error is dominated by a few windows where its median is better.
* **Bounded forecasts: growing fits are damped** (:func:`free_growth`, :func:`damped`). A
  least-squares VAR is not stable by construction, and the backtests cannot warn of an
  unstable final fit when the data that make it unstable are the last waves of the
  history. On the 5415M bags this happens in windows that end a few waves after the
  record's largest rudder excursions (at or near the 35 deg limit, where the autopilot
  loop is no longer linear): eigenvalues up to ``|lambda|`` 1.067 per step, and forecasts
  off by 10^3 deviations at NOW 4 (committed bag, windows ending at samples 9660 and 9667;
  NRMSE at NOW 4 2186 and 709, the study's VAR baseline likewise). So every forecast of
  every candidate, at the backtest origins as in the final fit, is checked: the growth of
  its model's free response over the horizon, from the centred last samples, in units of
  each variable's deviation up to the origin and with drifting variables by their
  increments (the mean square over the last half of the horizon over that over the first
  half). Measured on 40 final fits each (seed 11) of the clean 5415M, KCS turning circle and
  basin bags (as the root-mean-square ratio over a second horizon, the same for a dominant
  mode): 0.6 to 1.9 for the two VARs; 1.6e3 to 1.1e4 in the runaways above, 4.4 to 5.1 in
  milder ones (bags of simulator seeds 777 and 4242). Above :data:`MAX_GROWTH` (2) every
  mode of the forecast is slowed by one factor ``rho`` so that the growth becomes 2 (what a
  companion matrix with eigenvalues ``rho lambda`` gives; increments of drifting variables,
  so a position keeps its last value). The intervals are calibrated on the damped
  backtest forecasts of the chosen forecaster, the forecaster that is used: with the final
  forecasts damped alone, an origin of the backtests inside such an episode kept its
  runaway residual, and the recency weights below put it into the band (half-width 8e3
  deviations at NOW 3 in the window ending at 9788; 2.84 calibrated on damped backtests).
  The selection and the combination weights judge the models as fitted, undamped, so a
  model that ran away at an origin pays for it: choosing on the damped backtests raised
  the median NRMSE at NOW 4 where it changed anything (noisy 5415M 0.792 -> 0.796,
  ``kcs_basin`` 0.319 -> 0.325, development windows below). Measured against neither damping nor
  recency weights (windows of seeds 11-14 on the committed bags, 15-16 on bags of
  simulator seeds 777 and 4242, 40 each): NOW 1/2/4 NRMSE of the windows above
  10.3/40.8/2186 -> 3.36/2.53/2.73 and 2.91/8.96/709 -> 1.32/1.48/2.34, seed 777
  6.14/19.7/853 -> 2.67/1.99/2.65; every median within 0.001; coverage in the intervals
  notes.
  Tried, not used (final forecasts only): the growth per variable (relative to its own
  first horizon, or to all variables') damped 56 and 21 of the 80 KCS windows and cut KCS
  coverage at NOW 4 to 0.843 and 0.892 (the forced variables of the turning circle persist
  while the others decay); damping drifting variables toward their last value froze a KCS
  position forecast (0.211 -> 0.243 at NOW 4); capping the growth per lead, ``min(1, 2 /
  rate^j)``, left the runaways worse (2186 -> 3.36 against 2.58). The eigenvalues
  themselves (clipping only the unstable ones, as ``ADMD(stabilize='clip')``) would need
  the eigen-decomposition of a 343-539-dimensional companion matrix per fit. Cost: one
  batched free recursion of ``steps`` samples per model in use, from the final origin and
  the calibration origins (about half of the backtest origins; timings in
  ``bench/bench_auto.py``).
* **Optional shrinkage** (``shrink=True``): ``naive + alpha (f - naive)`` with ``alpha`` the
  least-squares factor over the backtests per lead (pooled within +-4/32 of a wave) and
  variable, clipped to [0, 1] (forecast combination, Bates & Granger 1969). Off by
  default: on development windows it lowered the backtest error but raised the held-out
  error at NOW 4 on the turning circle (0.17 against 0.13).
* **Intervals: normalised split conformal** (Vovk, Gammerman & Shafer 2005; Lei, G'Sell,
  Rinaldo, Tibshirani & Wasserman 2018, locally weighted variant) on the backtest residuals
  of the final forecaster, **from origins whose training has at least**
  :data:`CALIBRATION_FRACTION` **(3/4) of the final fit's one-step pairs**. Reason: errors
  shrink as the training grows, so early origins made the band too wide. On KCS the
  normalised square error fell from 1.7 at origins with half the training to 0.3 near the
  end, and the final forecast's was 0.25 (seed 3); coverage was 0.99. A fitted power law
  in the training length, extrapolated to the final fit, over-corrected (KCS coverage
  0.78-0.82, seed 6). Residuals are divided by a per-lead, per-variable scale (their root
  mean square over those origins), pooled over the leads of a horizon wave per variable
  (``N`` scores), and the ``ceil((N + 1) level)``-th smallest is the half-width factor
  (infinite if that exceeds ``N``, e.g. at wave 4 of a history of only 8 waves). The
  interval is the forecast plus or minus that factor times the lead's scale. **Each
  backtest score is normalised by the scale of the other origins** (leave one origin out,
  ``sqrt((S - r_j^2) / (m - 1))``): a new residual is divided by a scale that does not
  contain it, so the calibration scores must be too, else they are under-dispersed (an
  in-sample ratio ``|r_j| / s`` is at most ``sqrt(m)``, and with ``m`` of 8-16 origins per
  lead its 90 % quantile is well below that of a t-like out-of-sample ratio); the scale
  used for the interval is still the full one. Measured (seeds 3 and 4, all bags): coverage
  0.857-0.918 against 0.830-0.900 with the in-sample scale, about +0.02 at every NOW, no
  tuned factor. A finite-sample rank that counts the new forecast as one more *origin*
  (a block of ``N / m`` scores set to infinity, ``ceil((N + N / m) level)``; valid for
  exchangeable origins) over-covered: 0.93-0.97 (seeds 3 and 8, all bags, ``m`` = 12-15
  origins per wave); not used. **Origins are weighted by recency**: the weight halves every
  :data:`RECENCY_HALF_LIFE` (8) waves before the newest origin scored at a lead, in the
  scale, in each score's leave-one-out scale and in the quantile, which is the smallest
  score whose cumulative weight reaches ``level (W + 1)`` (the new forecast counts as one
  more score of the newest origin's weight; weighted conformal prediction for a drifting
  distribution, Barber, Candes, Ramdas & Tibshirani 2023). Reason: in an irregular sea the
  error scale drifts with the wave groups, so the most recent backtests say most about the
  next forecast. With unit weights this is the rule above. Half of the 16-wave calibration
  span keeps an effective sample of about 14 of 16 origins (Kish); with the block-out
  scales below, 16 waves gave the same within 0.006. Measured with the growth damping
  below applied to the final forecasts only (40 windows per seed; committed bags seeds
  11-14, bags of simulator seeds 777 and 4242 seeds 15-16; coverage at NOW 1/2/4):
  5415M 0.880/0.876/0.873 -> 0.893/0.884/0.879, noisy 0.880/0.877/0.872 ->
  0.889/0.884/0.878, seed 777 0.856/0.865/0.868 -> 0.866/0.870/0.873, seed 4242
  0.919/0.906/0.882 -> 0.926/0.912/0.884, short-crested 0.895/0.902/0.901 ->
  0.898/0.904/0.904, ``kcs_irregular`` 0.897/0.896/0.883 -> 0.902/0.901/0.887, KCS turning
  circle 0.907/0.903/0.895 -> 0.906/0.899/0.893, ``kcs_basin`` 0.925/0.929/0.928 ->
  0.926/0.928/0.927 (seeds 777 and 4242: 0.930-0.933, against 0.931-0.936 unweighted).
  The final design (calibrated on damped backtests) against neither damping nor weights:
  5415M 0.879/0.874/0.869 -> 0.894/0.884/0.878, noisy 0.880/0.876/0.869 ->
  0.890/0.884/0.878, seed 777 0.856/0.862/0.862 -> 0.864/0.868/0.869, seed 4242
  0.919/0.905/0.880 -> 0.925/0.912/0.883, KCS turning circle 0.908/0.903/0.897 ->
  0.899/0.892/0.887, ``kcs_basin`` 0.925/0.929/0.928 -> 0.926/0.928/0.927. Recency
  weights with the block-out scales below: the basin at NOW 4 0.945-0.949 (half-lives 8
  and 16); not used. Overlapping
  backtests are not exchangeable in the strict sense; coverage is checked on held-out data
  in ``bench/bench_auto.py`` and on independent replications in ``test/test_auto.py``.
* **Tried for NOW 4 coverage, not used: block-out scales** (h-block, Burman, Chow & Nolan
  1994). A new forecast at lead ``h`` is scored against origins at least
  ``d = ceil(h / stride)`` strides before it, while each calibration score was normalised
  by all other origins, including neighbours whose trajectories overlap it; leaving out of
  each score's scale the origins within ``d - 1`` strides (``d = 1``: the leave-one-out
  rule, unchanged at wave 1) is the same gap without a tuned factor. Measured (40 windows
  each of seeds 11-14, the committed bags; ``kcs_irregular`` seeds 11-13 only, NOW 4
  0.877 -> 0.904): coverage at NOW 2/4 5415M 0.871/0.868 ->
  0.877/0.889, noisy 0.878/0.873 -> 0.885/0.896, short-crested 0.902/0.901 ->
  0.906/0.912, KCS turning circle 0.909/0.900 -> 0.915/0.914, but ``kcs_basin``
  0.925/0.917 -> 0.932/0.938 (all four seeds 0.934-0.942 at NOW 4), above the 0.93
  ceiling; forecasts unchanged. On bags of simulator seed 777 (window seeds 15 and 16,
  40 windows each) the same at NOW 4: 5415M 0.871/0.856 -> 0.895/0.874, KCS turning
  circle 0.889/0.858 -> 0.908/0.882, ``kcs_basin`` 0.924/0.914 -> 0.941/0.938. The basin
  run over-covers already at wave 1 (0.925, where the rule is a no-op), so the band is not
  too narrow everywhere in the same way, and a rule that only widens long leads cannot
  serve both; not used. (Seed 0 was not run.)
* **Tried for the noisy 5415M bag, not used.** Its sensor noise is white on the grid (lag-1
  autocorrelation within +-0.02) and small: 4.3 % of the standard deviation on heave, 3.1 %
  pitch, 2.7 % yaw, below 1 % elsewhere; scoring the clean signal against the noisy truth
  gives a median NRMSE of only 0.026 at NOW 1. Yet auto's NOW 1 error rises from 0.353 to
  0.393 (seeds 11-14, 160 windows), on every variable (surge 0.57 -> 0.62, sway 0.56 ->
  0.67, heave 0.13 -> 0.17, roll 0.18 -> 0.20, pitch 0.18 -> 0.20, yaw 0.30 -> 0.35,
  rudder 0.30 -> 0.34; roll's own noise is 0.4 %), so it is the information lost in the
  noisy regressors of the other channels (a two-sample difference of pitch is 22 % noise),
  not noise fitted in a few channels. The least-squares VAR is already the consistent
  one-step predictor of the noisy series from its noisy past, so an errors-in-variables
  correction (total least squares) targets the wrong quantity. Measured: ridge 1e-3 on
  every candidate, NOW 1/2/4 noisy 0.449/0.585/0.815 against 0.393/0.581/0.815, clean
  0.435/0.572/0.799 against 0.353/0.536/0.785 (same windows); the one-wave VAR at lag
  stride 1 (33 lags, more samples near the origin to average the noise) in place of
  stride 2: noisy seed 11 0.390 against 0.385 at NOW 1 at 4x the fit time (stopped there).
  The point-interpolated grid kept the raw 20 Hz noise (heave 0.040 m on the grid against
  the sensor's 0.05 m); averaging the about 10 raw samples of each 0.51 s grid step cuts
  the white noise by about 3 before any model sees it, which the grid now does by default
  (``grid_sampling='mean'``; measured there, not here).
* **Refit** (:meth:`AutoForecaster.refit`): one Gram matrix and one Cholesky factorisation
  per chosen group of nested models (the combination refits both VARs from one Gram of
  the long one), a few times the VAR baseline's fit, so a node can run :meth:`fit` every
  few waves and :meth:`refit` every wave; timings of both against the VAR in the same run
  are printed by ``bench/bench_auto.py``.
* **Held-out check** (``bench/bench_auto.py --windows 30``, after the choices above; seed 6
  on the committed bags, seed 7 on bags simulated with simulator seed 777): auto against
  the VAR baseline, 5415M 0.338/0.554/0.861 against 0.368/0.559/0.863 and (new sea)
  0.364/0.566/0.877 against 0.362/0.562/0.865; noisy 0.356/0.591/0.906 against
  0.365/0.578/0.919 and 0.401/0.580/0.888 against 0.412/0.567/0.908; KCS
  0.013/0.030/0.127 against 0.020/0.044/0.152 and 0.012/0.027/0.103 against
  0.017/0.039/0.139. Coverage 0.859-0.917 (lowest: 5415M at NOW 4). Seed 9, 60 windows:
  auto beat the VAR on 60-98 % of windows at every NOW on 5415M, noisy 5415M, KCS and the
  new-sea 5415M (paired Wilcoxon p <= 0.03 everywhere); against ADMD(8,4,0) at NOW 4 it
  was 2 % better on the committed 5415M (0.843 against 0.860) and 17 % on the new sea.
  Standalone KCS timing (11 variables, 64 waves, one BLAS thread): fit 58 ms, refit 8 ms,
  VAR baseline 3 ms.
* **Determinism.** No randomness; the same history gives the same forecast bit for bit.
"""
from dataclasses import dataclass
import math

import numpy as np
from scipy.linalg import lapack

from .admd import ModalTable
from .baselines import lag_rows, modal_table, recursive_forecast
from .baselines import penalised_normal_equations
from .validation import check_int, check_ridge, check_steps, validated_snapshots

#: Leads pooled on either side, in 32nds of a wave, for shrinkage.
POOL_LEADS = 4
#: Training rows per regressor below which a least-squares fit counts as ill-posed: its
#: expected out-of-sample mean square error exceeds the noise by ``p / (m - p - 1)``, more
#: than half at fewer than 3 rows per regressor (e.g. Hastie, Tibshirani & Friedman 2009,
#: sec. 7.3).
OVERFIT_RATIO = 3.0
#: Fewest waves of training at the first backtest origin.
MIN_TRAINING_WAVES = 2
#: Default selection margin: another candidate replaces the incumbent (the combination)
#: in a horizon wave only if its mean backtest loss is lower by more than this many
#: standard errors of the loss difference (Diebold & Mariano 1995).
DEFAULT_MARGIN = 3.0
#: Default number of leading candidates combined by inverse backtest error into the
#: incumbent (Bates & Granger 1969).
DEFAULT_COMBINE = 2
#: Leads pooled on either side, in 32nds of a wave, for the combination weights.
COMBINE_POOL_LEADS = 8
#: Backtest origins calibrate the intervals if their training is at least this fraction of
#: the final fit's.
CALIBRATION_FRACTION = 0.75
#: Waves back from the newest calibration origin over which an origin's weight halves.
RECENCY_HALF_LIFE = 8.0
#: Largest growth of a model's free response over the horizon that its forecast keeps
#: undamped (the cap of ``ADMD(stabilize='clip')``'s default ``max_growth``).
MAX_GROWTH = 2.0


@dataclass(frozen=True)
class Candidate:
    """
    One delay model of the candidate set.

    Attributes
    ----------
    nts : int
        Lagged copies ``q`` beyond lag 0.
    lag_stride : int
        Lag stride in 32nds of a wave (scaled to ``samples_per_wave``).
    training_waves : float or None
        Training window in waves (most recent); None: all the past.
    ridge : float
        Relative ridge penalty (:func:`ship_dmd_forecast.baselines.solve_lagged`).

    """

    nts: int
    lag_stride: int
    training_waves: float = None
    ridge: float = 1e-6

    def describe(self, samples_per_wave):
        """Return the candidate in words."""
        stride = self.stride(samples_per_wave)
        training = ('all the past' if self.training_waves is None
                    else f'the last {self.training_waves:g} waves')
        return (f'VAR lags 0..{self.nts * stride} step {stride} on {training}, '
                f'ridge {self.ridge:g}')

    def stride(self, samples_per_wave):
        """Return the lag stride in samples."""
        return max(1, round(self.lag_stride * samples_per_wave / 32))


#: The default candidate set (see the module notes); the combination of the first two is the
#: incumbent of the selection, and the naive forecast is always added.
DEFAULT_CANDIDATES = (
    Candidate(nts=16, lag_stride=2),
    Candidate(nts=24, lag_stride=2),
    Candidate(nts=3, lag_stride=1, training_waves=8),
)


def _prefix_means(x, origins):
    """Mean of ``x[:o]`` for every origin ``o``, (J, n)."""
    return np.cumsum(x, axis=0)[origins - 1] / origins[:, None]


def _pooled(values, radius):
    """Sum ``values`` (..., H, n) over leads within ``radius`` of each lead."""
    cumulative = np.cumsum(values, axis=-2)
    cumulative = np.concatenate([np.zeros_like(cumulative[..., :1, :]), cumulative], axis=-2)
    leads = values.shape[-2]
    upper = np.minimum(np.arange(leads) + radius + 1, leads)
    lower = np.maximum(np.arange(leads) - radius, 0)
    return cumulative[..., upper, :] - cumulative[..., lower, :]


def newey_west_variance(differences, bandwidth):
    """
    Return the variance of the mean of a dependent series (Newey & West 1987).

    Parameters
    ----------
    differences : ndarray, shape (..., J)
        The series (here: loss differences per backtest origin), in time order.
    bandwidth : int
        Autocovariances up to this lag enter with Bartlett weights ``1 - k / (L + 1)``.

    Returns
    -------
    ndarray, shape (...)
        Long-run variance divided by ``J`` (non-negative by construction).

    """
    count = differences.shape[-1]
    centred = differences - differences.mean(axis=-1, keepdims=True)
    total = np.sum(centred ** 2, axis=-1) / count
    for lag in range(1, min(bandwidth, count - 1) + 1):
        weight = 1.0 - lag / (bandwidth + 1.0)
        total = total + 2.0 * weight * np.sum(centred[..., lag:] * centred[..., :-lag],
                                              axis=-1) / count
    return np.maximum(total, 0.0) / count


def free_growth(tails, coefficients, lags, steps, spread, drifting):
    """
    Return the growth of lagged models' free responses over a horizon, batched.

    Each model's recursion without intercept is run for ``steps`` samples from its centred
    tail. The response is taken as it is for a stationary variable and as its increments for
    a drifting one (whose naive forecast is the last value: an integrated velocity grows
    linearly, its increments do not), each divided by its ``spread``. The growth is the
    mean square of the response over the last half of the horizon divided by that over the
    first half, the square of the root-mean-square ratio over half the horizon: about 1 or
    less for a model whose slowest modes are nearly periodic or decaying,
    ``|lambda|^steps`` where an unstable eigenvalue ``lambda`` of the companion matrix
    dominates.

    Parameters
    ----------
    tails : ndarray, shape (B, max(lags) + 1, n)
        The last samples before each forecast minus the mean of the model's data.
    coefficients : ndarray, shape (B, 1 + n len(lags), n)
        As :func:`ship_dmd_forecast.baselines.solve_lagged`.
    lags : ndarray of int
        The models' lags.
    steps : int
        Forecast horizon [samples], at least 2.
    spread : ndarray, shape (B, n)
        Positive deviation per variable (of its increments for a drifting one).
    drifting : ndarray of bool, shape (n,)
        Variables measured by their increments.

    Returns
    -------
    ndarray, shape (B,)
        The growth factors (1 where a response is zero).

    """
    free = coefficients.copy()
    free[:, 0] = 0.0
    response = recursive_forecast(tails, free, lags, steps)
    increments = np.diff(np.concatenate([tails[:, -1:], response], axis=1), axis=1)
    response = np.where(drifting, increments, response) / spread[:, None, :]
    half = steps // 2
    first = np.mean(response[:, :half] ** 2, axis=(1, 2))
    last = np.mean(response[:, steps - half:] ** 2, axis=(1, 2))
    return np.where(first > 0, last / np.where(first > 0, first, 1.0), 1.0)


def damped(forecasts, anchors, growth, drifting):
    """
    Scale the modes of forecasts whose free response grows above MAX_GROWTH, batched.

    Where ``growth`` (:func:`free_growth`) exceeds :data:`MAX_GROWTH`, the deviation from
    the anchor (of a stationary variable) or the increments (of a drifting one, starting
    from its anchor, the last value) at lead ``j`` are multiplied by ``rho^j``,
    ``rho = (MAX_GROWTH / growth)^(1 / steps)``: what scaling every eigenvalue of the
    companion matrix by ``rho`` does to a free response, whose growth over the horizon then
    becomes :data:`MAX_GROWTH`.

    Parameters
    ----------
    forecasts : ndarray, shape (B, steps, n)
        The models' forecasts.
    anchors : ndarray, shape (B, n)
        The naive forecasts: window mean or, for drifting variables, last value.
    growth : ndarray, shape (B,)
        The models' growth over the horizon ``steps``.
    drifting : ndarray of bool, shape (n,)
        Variables whose increments are scaled.

    Returns
    -------
    ndarray, shape (B, steps, n)
        The damped forecasts (``forecasts`` itself if no growth exceeds the cap).

    """
    if not np.any(growth > MAX_GROWTH):
        return forecasts
    steps = forecasts.shape[1]
    ratio = np.minimum(1.0, MAX_GROWTH / growth)[:, None, None]
    factor = ratio ** (np.arange(1, steps + 1)[None, :, None] / steps)     # (B, steps, 1)
    anchors = anchors[:, None, :]
    increments = np.diff(np.concatenate([anchors, forecasts], axis=1), axis=1)
    return np.where(drifting, anchors + np.cumsum(factor * increments, axis=1),
                    anchors + factor * (forecasts - anchors))


class AutoForecaster:
    """
    Forecaster that selects ADMD-family models per horizon wave by backtests.

    Parameters
    ----------
    samples_per_wave : int, optional
        Samples per encounter wave on the grid (default 32).
    now : int, optional
        Longest forecast horizon in waves (default 4); backtests cover ``now`` waves.
    candidates : sequence of Candidate, optional
        Delay models to choose from (default :data:`DEFAULT_CANDIDATES`); the combination of
        the first ``combine`` (else the first) is the incumbent, and the naive forecast
        (window mean or last value per variable) is always a candidate too.
    level : float, optional
        Default coverage of :meth:`interval` (default 0.9).
    shrink : bool, optional
        Shrink every candidate toward the naive forecast per lead and variable by a factor
        fitted on the backtests (default False, see the module notes).
    margin : float, optional
        Standard errors by which another candidate's mean backtest loss must undercut the
        incumbent's to replace it in a horizon wave (default :data:`DEFAULT_MARGIN`; 0 is
        plain selection by the lowest backtest error).
    combine : int, optional
        Number of leading candidates whose inverse-MSE combination is the incumbent
        (default :data:`DEFAULT_COMBINE`; 0 or 1: no combination, the first candidate is
        the incumbent).

    Attributes
    ----------
    history : int
        Leading samples that only feed lags (the largest candidate lag).
    steps : int
        Longest forecast, ``now * samples_per_wave``.
    choice : tuple of str
        After :meth:`fit`: per horizon wave, the model used, its shrinkage and its
        backtest error, in words.
    selected : ndarray of int, shape (now,)
        After :meth:`fit`: index of the candidate used per horizon wave
        (``len(candidates)`` is the naive forecast, ``len(candidates) + 1`` the
        combination).
    weights : ndarray, shape (combine, steps, n)
        After :meth:`fit` with a combination: its weights per member, lead and variable.
    shrinkage : ndarray, shape (steps, n)
        After :meth:`fit`: the factor ``alpha`` applied per lead step and variable (1 for
        a model without shrinkage, 0 for the naive forecast).
    backtest_error : ndarray, shape (M, now, n)
        After :meth:`fit`: backtest mean square error of every candidate per horizon wave
        relative to the naive forecast's (per variable; rows as :attr:`selected`, ``M`` of
        them; the naive forecast's is 1 by definition), geometric mean over the origins
        whose wave lies in the history.
    standard_error : ndarray, shape (M, now, n)
        After :meth:`fit`: Newey-West standard error of every candidate's backtest error
        minus the incumbent's (0 for the incumbent, the combination by default).
    naive_last : ndarray of bool, shape (n,)
        After :meth:`fit`: where the naive forecast is the last value (else the window
        mean).
    origins : ndarray of int
        After :meth:`fit`: the backtest origins (samples known to the model), ascending.
    growth : ndarray, shape (len(candidates),)
        After :meth:`fit` or :meth:`refit`: growth of each candidate's free response over
        the horizon (:func:`free_growth`) in its final fit (NaN for a candidate that the
        chosen forecaster does not use); a forecast whose growth exceeds
        :data:`MAX_GROWTH` is damped (:func:`damped`).

    """

    def __init__(self, samples_per_wave=32, now=4, candidates=None, level=0.9, shrink=False,
                 margin=DEFAULT_MARGIN, combine=DEFAULT_COMBINE):
        self.samples_per_wave = check_int('samples_per_wave', samples_per_wave, 2)
        self.now = check_int('now', now, 1)
        self.candidates = tuple(DEFAULT_CANDIDATES if candidates is None else candidates)
        if not self.candidates or not all(isinstance(c, Candidate) for c in self.candidates):
            raise ValueError('candidates must be a non-empty sequence of Candidate')
        for candidate in self.candidates:
            check_int('nts', candidate.nts, 0)
            check_int('lag_stride', candidate.lag_stride, 1)
            check_ridge(candidate.ridge)
            if candidate.training_waves is not None and not candidate.training_waves > 0:
                raise ValueError(f'training_waves must be positive or None: {candidate}')
        self.level = self._check_level(level)
        self.shrink = bool(shrink)
        if isinstance(margin, bool) or not np.isscalar(margin) or not margin >= 0:
            raise ValueError(f'margin must be a number >= 0, got {margin!r}')
        self.margin = float(margin)
        self.combine = check_int('combine', combine, 0)
        if self.combine > len(self.candidates):
            raise ValueError(f'combine = {combine} exceeds the {len(self.candidates)} '
                             'candidates')
        if self.combine == 1:
            self.combine = 0
        spw = self.samples_per_wave
        self._lags = [np.arange(c.nts + 1) * c.stride(spw) for c in self.candidates]
        self.history = int(max(lags[-1] for lags in self._lags))
        self.steps = self.now * spw
        self._stride = spw
        self._windows = [None if c.training_waves is None
                         else self._stride * max(1, round(c.training_waves * spw / self._stride))
                         for c in self.candidates]
        self._hosts = [self._host(c) for c in range(len(self.candidates))]
        # the naive forecast is len(candidates), the combination (if any) the one after
        self._incumbent = len(self.candidates) + 1 if self.combine else 0
        self.weights = None
        self.dt = None
        self.choice = None
        self.selected = None
        self.shrinkage = None
        self.backtest_error = None
        self.standard_error = None
        self.origins = None
        self.naive_last = None
        self.growth = None
        self._state = None

    def __repr__(self):
        """Return the configuration."""
        return (f'AutoForecaster(samples_per_wave={self.samples_per_wave}, now={self.now}, '
                f'candidates={self.candidates!r}, level={self.level}, margin={self.margin})')

    @staticmethod
    def _check_level(level):
        if isinstance(level, bool) or not np.isscalar(level) or not 0 < level < 1:
            raise ValueError(f'level must be a number in (0, 1), got {level!r}')
        return float(level)

    @property
    def minimum_samples(self):
        """Fewest snapshots :meth:`fit` accepts: history, 8 waves of training and room."""
        spw = self.samples_per_wave
        return self.history + 1 + max(8 * spw, MIN_TRAINING_WAVES * spw + self.steps
                                      + self._stride)

    def _backtest_origins(self, length):
        """Origins from the middle of the usable history to its end, last one ``length``."""
        first = self.history + 1 + max(MIN_TRAINING_WAVES * self.samples_per_wave,
                                       math.ceil((length - self.history - 1 - self.steps) / 2))
        return length - self._stride * np.arange((length - first) // self._stride + 1)

    def _rows(self, x, c):
        """Lagged rows of candidate ``c``; row ``r`` has target ``x[history + 1 + r]``."""
        top = int(self._lags[c][-1])
        return lag_rows(x[self.history - top:], self._lags[c])

    def _prefix_grams(self, rows, counts):
        """Gram matrices of ``rows[:c]`` for every ``c`` in ``counts`` (descending by stride)."""
        lowest = int(counts[-1])
        width = rows.shape[1]
        segments = rows[lowest:int(counts[0])].reshape(len(counts) - 1, self._stride, width)
        grams = np.empty((len(counts), width, width))
        grams[0] = rows[:lowest].T @ rows[:lowest]
        grams[1:] = np.swapaxes(segments, 1, 2) @ segments
        for k in range(1, len(counts)):      # a running sum (np.cumsum on axis 0 is slower)
            grams[k] += grams[k - 1]
        return grams[::-1]

    def _host(self, c):
        """Return the candidate whose regression has ``c``'s as its leading columns."""
        best = c
        for d, other in enumerate(self.candidates):
            lags = self._lags[d]
            if (self._windows[d] == self._windows[c] and other.ridge == self.candidates[c].ridge
                    and len(lags) > len(self._lags[best])
                    and np.array_equal(lags[:len(self._lags[c])], self._lags[c])):
                best = d
        return best

    def _solve_hosted(self, gram, n, wanted):
        """
        Solve the candidates ``wanted`` that share the host Gram matrices ``gram`` (B, ...).

        One Cholesky factorisation per matrix: the leading block of the host's factor is the
        factor of a nested candidate's normal matrix (same penalty on shared columns).
        """
        host = self._hosts[wanted[0]]
        normal, cross = penalised_normal_equations(gram, n, self.candidates[host].ridge)
        sizes = [1 + n * len(self._lags[c]) for c in wanted]
        out = {c: np.empty((gram.shape[0], size, n)) for c, size in zip(wanted, sizes)}
        for b in range(gram.shape[0]):
            # normal[b] is symmetric: its transpose is the Fortran-ordered matrix, no copy
            factor, info = lapack.dpotrf(normal[b].T, lower=1, clean=0)
            for c, size in zip(wanted, sizes):
                if info == 0:
                    out[c][b] = lapack.dpotrs(factor[:size, :size], cross[b, :size],
                                              lower=1)[0]
                else:            # not numerically positive definite: LU as the baselines
                    out[c][b] = np.linalg.solve(normal[b, :size, :size], cross[b, :size])
        return out

    def _fit_candidates(self, x, origins):
        """
        Fit every candidate at every origin (descending; the model knows ``x[0:o]``).

        Returns
        -------
        list of ndarray, shape (J, 1 + n (nts + 1), n)
            Per candidate the coefficients at every origin (:func:`solve_lagged` layout).

        """
        n = x.shape[1]
        counts = origins - 1 - self.history            # one-step pairs known at each origin
        out = [None] * len(self.candidates)
        for host in sorted(set(self._hosts)):
            window = self._windows[host]
            gram = self._prefix_grams(self._rows(x, host), counts)
            if window is not None:        # training rows since ``window`` samples before o
                back = window // self._stride
                if back < len(origins):   # else every origin trains on all it knows
                    gram[:len(origins) - back] -= gram[back:].copy()
            wanted = [c for c, h in enumerate(self._hosts) if h == host]
            for c, coefficients in self._solve_hosted(gram, n, wanted).items():
                out[c] = coefficients
        return out

    def _forecast_candidates(self, x, origins, coefficients):
        """Forecast every candidate from every origin, (C, J, steps, n)."""
        out = np.empty((len(self.candidates), len(origins), self.steps, x.shape[1]))
        for c, lags in enumerate(self._lags):
            out[c] = recursive_forecast(self._tails(x, origins, c), coefficients[c], lags,
                                        self.steps)
        return out

    def _tails(self, x, origins, c):
        """Return the samples that candidate ``c``'s lags reach before every origin."""
        top = int(self._lags[c][-1])
        return np.stack([x[o - top - 1:o] for o in origins])

    def fit(self, snapshots, dt):
        """
        Fit all candidates, backtest them, and calibrate selection, shrinkage and intervals.

        Parameters
        ----------
        snapshots : array_like, shape (T, n)
            Uniformly sampled variables, oldest first, SI units, ``T >= minimum_samples``
            (8 waves plus the lag history for the default ``now``; 64 waves is typical).
        dt : float
            Sample step [s].

        Returns
        -------
        AutoForecaster
            ``self``.

        Raises
        ------
        ValueError
            On a non-2-D, empty, too short or non-finite array, or a bad ``dt``.

        """
        x = self._validated(snapshots, dt)
        length, n = x.shape
        spw, steps = self.samples_per_wave, self.steps
        origins = self._backtest_origins(length)
        coefficients = self._fit_candidates(x, origins)
        forecasts = self._forecast_candidates(x, origins, coefficients)
        # Backtests: origins[1:], truth x[o + h - 1] for lead h where it exists.
        index = origins[1:, None] + np.arange(steps)
        valid = (index < length)[..., None]                                   # (J-1, H, 1)
        truth = np.where(valid, x[np.minimum(index, length - 1)], 0.0)
        anchors = self._anchors(x, origins, truth, valid)                     # (J, n)
        truth = valid * (truth - anchors[1:, None])
        if self.combine:
            forecasts = self._combined(forecasts, truth + valid * anchors[1:, None], valid)
        anomaly = forecasts[:, 1:] - anchors[None, 1:, None]
        radius = POOL_LEADS * spw // 32
        alpha = _pooled(np.sum(valid * truth * anomaly, axis=1), radius) / np.maximum(
            _pooled(np.sum(valid * anomaly ** 2, axis=1), radius), np.finfo(float).tiny)
        alpha = np.clip(alpha, 0.0, 1.0) if self.shrink else np.ones_like(alpha)  # (C, H, n)
        # rows: the candidates, the naive forecast, the combination (if any)
        errors = self._with_naive(valid * (truth - alpha[:, None] * anomaly),
                                  truth[None])                                # (M, J-1, H, n)
        self._select(errors, origins[1:], length)
        choice, lead, variable = self._lead_choice()                         # (H, n) each
        # the selection and the combination weights judge the models as fitted; the
        # intervals and the forecast are those of the damped forecasts of the models in use,
        # from the final origin and the calibration origins (module notes)
        rows = np.concatenate([[0], 1 + np.flatnonzero(
            self._calibration_origins(origins[1:], length))])
        count = len(self.candidates)
        growth, damped_forecasts = self._damp(
            x, origins[rows], [c[rows] for c in coefficients], forecasts[:count, rows],
            anchors[rows], self._used())
        self.growth = growth[:, 0]
        if self.combine:
            damped_forecasts = np.concatenate(
                [damped_forecasts, self._combination(damped_forecasts)[None]])
        backtests = rows[1:] - 1
        anomaly = damped_forecasts[:, 1:] - anchors[None, rows[1:], None]
        errors = self._with_naive(valid[backtests] * (truth[backtests] - alpha[:, None] * anomaly),
                                  truth[None, backtests])
        alpha = self._with_naive(alpha, np.zeros((1, steps, n)))
        self.shrinkage = alpha[choice, lead, variable]
        residuals = np.moveaxis(errors, 1, 0)[:, choice, lead, variable]      # (J', H, n)
        self._calibrate(residuals, valid[backtests], origins[rows[1:]])
        final = self._with_naive(damped_forecasts[:, 0], np.zeros((1, steps, n)))
        final = final[choice, lead, variable]
        self.dt = float(dt)
        self.origins = origins[::-1].copy()
        self._state = {'forecast': anchors[0] + self.shrinkage * (final - anchors[0]),
                       'coefficients': [coefficient[0] for coefficient in coefficients],
                       'x': x}
        self.choice = tuple(self._describe(wave) for wave in range(self.now))
        return self

    def _with_naive(self, models, naive):
        """Insert the naive row at index ``len(candidates)`` (before the combination)."""
        count = len(self.candidates)
        return np.concatenate([models[:count], naive, models[count:]])

    def _combined(self, forecasts, truth, valid):
        """
        Append the inverse-MSE combination of the first ``combine`` candidates, (C+1, J, H, n).

        Weights per lead and variable, proportional to the inverse backtest mean square error
        pooled over :data:`COMBINE_POOL_LEADS` leads on either side (smooth in the lead, so
        the combined forecast has no jump at a wave boundary); stored in :attr:`weights`.
        """
        members = forecasts[:self.combine]
        radius = COMBINE_POOL_LEADS * self.samples_per_wave // 32
        error = valid * (truth - members[:, 1:])                             # (k, J-1, H, n)
        square = _pooled(np.sum(error ** 2, axis=1), radius)                  # (k, H, n)
        weights = 1.0 / np.maximum(square, np.finfo(float).tiny)
        self.weights = weights / weights.sum(axis=0)                          # (k, H, n)
        return np.concatenate([forecasts, self._combination(forecasts)[None]])

    def _combination(self, forecasts):
        """Combine the first ``combine`` rows of ``forecasts`` (C, J, H, n) by the weights."""
        return np.einsum('khn,kjhn->jhn', self.weights, forecasts[:self.combine])

    def refit(self, snapshots, dt):
        """
        Refit the models chosen by the last :meth:`fit` on new snapshots, without backtests.

        The selection per horizon wave, the naive forecast's kind per variable, the
        shrinkage and the interval calibration of the last :meth:`fit` are kept; only the
        chosen delay models are fitted again (one least-squares fit each, on the training
        rows :meth:`fit` would use for its final model) and the naive forecast is taken
        from the new snapshots. On the snapshots of the last :meth:`fit` the forecast is
        that fit's forecast (up to rounding). Meant for a node that runs :meth:`fit` every
        few waves and :meth:`refit` on every new wave in between.

        Parameters
        ----------
        snapshots : array_like, shape (T, n)
            As in :meth:`fit`, the same ``n`` variables.
        dt : float
            Sample step [s].

        Returns
        -------
        AutoForecaster
            ``self``.

        Raises
        ------
        ValueError
            Before a :meth:`fit`, on a different number of variables, or as :meth:`fit`.

        """
        state = self._fitted()
        x = self._validated(snapshots, dt)
        n = x.shape[1]
        if n != state['x'].shape[1]:
            raise ValueError(f'refit got {n} variables, the last fit had '
                             f'{state["x"].shape[1]}')
        count = len(self.candidates)
        final = np.zeros((count + 1 + bool(self.combine), self.steps, n))
        coefficients = list(state['coefficients'])
        chosen = self._used()
        for host in sorted({self._hosts[c] for c in chosen}):
            rows = self._rows(x, host)
            if self._windows[host] is not None:
                rows = rows[-self._windows[host]:]
            wanted = sorted(c for c in chosen if self._hosts[c] == host)
            for c, solution in self._solve_hosted((rows.T @ rows)[None], n, wanted).items():
                coefficients[c] = solution[0]
                top = int(self._lags[c][-1])
                final[c] = recursive_forecast(x[None, -top - 1:], coefficients[c][None],
                                              self._lags[c], self.steps)[0]
        anchor = np.where(self.naive_last, x[-1], x.mean(axis=0))
        growth, damped_final = self._damp(
            x, np.array([x.shape[0]]), [coefficients[c][None] for c in range(count)],
            final[:count, None], anchor[None], chosen)
        self.growth = growth[:, 0]
        final[:count] = damped_final[:, 0]
        if self.combine:
            final[count + 1] = self._combination(final[:, None])[0]
        final = final[self._lead_choice()]
        self.dt = float(dt)
        self._state = {'forecast': anchor + self.shrinkage * (final - anchor),
                       'coefficients': coefficients, 'x': x}
        self.choice = tuple(self._describe(wave) for wave in range(self.now))
        return self

    def _used(self):
        """Return the candidates the chosen forecaster uses, ascending."""
        count = len(self.candidates)
        used = set(self.selected[self.selected < count].tolist())
        if np.any(self.selected == count + 1):
            used.update(range(self.combine))
        return sorted(used)

    def _calibration_origins(self, origins, length):
        """Backtest origins whose training is close to the final fit's (see the notes)."""
        # training pairs of the all-the-past models at each origin, relative to the final fit
        return ((origins - 1.0 - self.history) / (length - 1.0 - self.history)
                >= CALIBRATION_FRACTION)

    def _damp(self, x, origins, coefficients, forecasts, anchors, wanted):
        """
        Damp the forecasts of the candidates ``wanted`` whose fits grow too much.

        ``forecasts[c, j]`` is candidate ``c``'s forecast from origin ``origins[j]`` (the
        model knows ``x[:o]``) with coefficients ``coefficients[c][j]``, and ``anchors[j]``
        the naive forecast there. Returns the growth (:func:`free_growth`), (C, J), NaN for
        the candidates not wanted, and the forecasts with every one whose growth exceeds
        :data:`MAX_GROWTH` scaled by :func:`damped` (see the module notes). Means and
        deviations are those of ``x[:o]``.
        """
        drifting = self.naive_last
        # running sums of x - x[0] (of the increments for drifting variables): the mean
        # and deviation of every prefix without cancellation against a large offset
        values = np.where(drifting, np.diff(x, axis=0, prepend=x[:1]), x - x[0])
        counts = np.maximum(np.where(drifting, origins[:, None] - 1.0, 1.0 * origins[:, None]),
                            1.0)
        first = np.cumsum(values, axis=0)[origins - 1]
        second = np.cumsum(values ** 2, axis=0)[origins - 1]
        spread = np.sqrt(np.maximum(second / counts - (first / counts) ** 2, 0.0))
        spread = np.where(spread > 0, spread, 1.0)
        means = _prefix_means(x, origins)
        growth = np.full((len(self.candidates), len(origins)), np.nan)
        out = forecasts.copy()
        for c in wanted:
            growth[c] = free_growth(self._tails(x, origins, c) - means[:, None],
                                    coefficients[c], self._lags[c], self.steps, spread,
                                    drifting)
            out[c] = damped(forecasts[c], anchors, growth[c], drifting)
        return growth, out

    def _lead_choice(self):
        """Index arrays (candidate, lead, variable), each (steps, n), of the choice."""
        choice = np.repeat(self.selected, self.samples_per_wave, axis=0)
        lead, variable = np.indices(choice.shape)
        return choice, lead, variable

    def _validated(self, snapshots, dt):
        x = validated_snapshots(snapshots, dt, 0, batch=False)
        if x.shape[0] < self.minimum_samples:
            raise ValueError(f'snapshots have T = {x.shape[0]} samples; AutoForecaster(now='
                             f'{self.now}) needs at least {self.minimum_samples}')
        return x

    def _anchors(self, x, origins, truth, valid):
        """Choose per variable the naive forecast (window mean or last value) by backtest."""
        means = _prefix_means(x, origins)                                      # (J, n)
        last = x[origins - 1]
        error_mean = np.sum(valid * (truth - means[1:, None]) ** 2, axis=(0, 1))
        error_last = np.sum(valid * (truth - last[1:, None]) ** 2, axis=(0, 1))
        self.naive_last = error_last < error_mean                              # (n,)
        return np.where(self.naive_last, last, means)

    def _select(self, errors, origins, length):
        """Choose per wave and variable the incumbent unless another wins by the margin."""
        spw, count = self.samples_per_wave, errors.shape[0]
        squares = errors ** 2
        squares = squares.reshape(count, squares.shape[1], self.now, spw, -1).sum(axis=3)
        n = squares.shape[-1]
        self.backtest_error = np.zeros((count, self.now, n))
        self.standard_error = np.zeros((count, self.now, n))
        self.selected = np.zeros((self.now, n), dtype=int)
        ill_posed = self._ill_posed(length, n, count)
        for wave in range(self.now):
            inside = origins + (wave + 1) * spw <= length                     # whole wave seen
            per_origin = squares[:, inside, wave]                             # (C+1, J', n)
            # log mean square error per origin: a geometric mean, robust to the few
            # origins where a model runs away (the study scores medians)
            loss = np.log(np.maximum(per_origin, np.finfo(float).tiny))
            loss = loss - loss[len(self.candidates)].mean(axis=0)           # naive: 0
            mean = loss.mean(axis=1)                                          # (M, n)
            top = self._incumbent
            # origins whose waves share targets or dynamics: up to wave + 1 strides apart
            bandwidth = math.ceil((wave + 1) * spw / self._stride)
            error = np.sqrt(newey_west_variance(np.swapaxes(loss - loss[top], 1, 2),
                                                bandwidth))
            better = mean + np.where(error > 0, self.margin * error, 0.0) < mean[top]
            better[top] = True
            chosen = np.argmin(np.where(better, mean, np.inf), axis=0)
            # an ill-posed model (fewer than OVERFIT_RATIO training rows per regressor) must
            # also beat the naive forecast in plain mean square error: the log loss discounts
            # the runaway origins that such a fit makes common
            plain = per_origin.mean(axis=1)                                   # (M, n)
            naive = len(self.candidates)
            runaway = (plain[chosen, np.arange(n)] > plain[naive]) & ill_posed[chosen]
            self.selected[wave] = np.where(runaway, naive, chosen)
            self.backtest_error[:, wave] = np.exp(mean)
            self.standard_error[:, wave] = error

    def _ill_posed(self, length, n, count):
        """Return per row of the backtest errors whether its final fit has too few rows."""
        pairs = length - 1 - self.history
        ratio = [min(pairs, window or pairs) / (1.0 + n * len(lags))
                 for lags, window in zip(self._lags, self._windows)]
        rows = ratio + [np.inf]                                         # the naive forecast
        if count > len(rows):                                           # the combination
            rows.append(min(ratio[:self.combine]))
        return np.array(rows) < OVERFIT_RATIO

    def _calibrate(self, residuals, valid, origins):
        """
        Store per-lead scales and sorted, weighted conformal scores per horizon wave.

        ``residuals`` (J, H, n) and ``valid`` (J, H, 1) of the calibration ``origins``
        (descending; :meth:`_calibration_origins`).
        """
        spw, now = self.samples_per_wave, self.now
        tiny = np.finfo(float).tiny
        # weights halve every RECENCY_HALF_LIFE waves before the newest origin scored at a
        # lead (origins descend): the error scale drifts with the sea (see the module notes)
        newest = origins[np.argmax(valid, axis=0)]                           # (H, 1)
        age = (newest[None] - origins[:, None, None]) / spw
        weight = np.where(valid, 0.5 ** (age / RECENCY_HALF_LIFE), 0.0)      # (J, H, 1)
        residuals = np.where(valid, residuals, 0.0)
        mass = np.sum(weight, axis=0)                                        # (H, 1)
        total = np.sum(weight * residuals ** 2, axis=0)                      # (H, n)
        scale = np.sqrt(total / np.maximum(mass, tiny))
        # each origin's score is normalised by the scale of the other origins, as a new
        # residual is by a scale that does not contain it (see the module notes)
        others = np.sqrt(np.maximum(total - weight * residuals ** 2, 0.0)
                         / np.maximum(mass - weight, tiny))
        scores = np.where(valid, np.abs(residuals) / np.where(others > 0, others, 1.0), np.inf)
        shape = (scores.shape[0], now, spw, -1)
        pooled = scores.reshape(shape).transpose(1, 3, 0, 2)
        pooled = pooled.reshape(now, pooled.shape[1], -1)                    # (now, n, N)
        weights = np.broadcast_to(weight, scores.shape).reshape(shape).transpose(1, 3, 0, 2)
        order = np.argsort(pooled, axis=-1, kind='stable')
        self._scale = scale
        self._scores = np.take_along_axis(pooled, order, axis=-1)
        self._cumulative = np.cumsum(np.take_along_axis(
            weights.reshape(pooled.shape), order, axis=-1), axis=-1)

    def _describe(self, wave):
        chosen = self.selected[wave]
        parts = []
        for c in np.unique(chosen):
            variables = np.flatnonzero(chosen == c)
            if c == len(self.candidates):
                name = 'naive forecast (window mean, or last value of drifting variables)'
            elif c == len(self.candidates) + 1:
                name = ('inverse-MSE combination of ' + ' and '.join(
                    m.describe(self.samples_per_wave) for m in self.candidates[:self.combine]))
            else:
                name = self.candidates[c].describe(self.samples_per_wave)
            alpha = self.shrinkage[wave * self.samples_per_wave:
                                   (wave + 1) * self.samples_per_wave, variables]
            if c != len(self.candidates) and not np.all(alpha == 1):
                name += (f', shrunk toward the naive forecast by factors {alpha.min():.2f}..'
                         f'{alpha.max():.2f}')
            combination = c == len(self.candidates) + 1
            for m in range(self.combine) if combination else [c]:
                if m < len(self.candidates) and self.growth[m] > MAX_GROWTH:
                    which = f'member {m + 1}' if combination else 'model'
                    name += (f' ({which} damped: its free response grows '
                             f'{self.growth[m]:.3g}x over the horizon)')
            error = self.backtest_error[c, wave, variables].mean()
            parts.append(f'{name} for variables {", ".join(map(str, variables))} (backtest '
                         f'mean square error {error:.3f} relative to the naive forecast)')
        return f'wave {wave + 1}: ' + '; '.join(parts)

    def _fitted(self):
        if self._state is None:
            raise ValueError('call fit() before forecast(), interval() or modes()')
        return self._state

    def _check(self, steps):
        check_steps(steps)
        if steps > self.steps:
            raise ValueError(f'steps = {steps} exceeds now * samples_per_wave = {self.steps}')
        return int(steps)

    def forecast(self, steps):
        """
        Forecast the ``steps`` samples after the last snapshot.

        Parameters
        ----------
        steps : int
            Number of future samples, at most ``now * samples_per_wave``.

        Returns
        -------
        ndarray, shape (steps, n)
            Forecast in the units of the fitted snapshots.

        """
        steps = self._check(steps)
        return self._fitted()['forecast'][:steps].copy()

    def interval(self, steps, level=None):
        """
        Split-conformal prediction interval of every forecast sample.

        Parameters
        ----------
        steps : int
            Number of future samples, at most ``now * samples_per_wave``.
        level : float, optional
            Nominal coverage in (0, 1) (default: the constructor's ``level``).

        Returns
        -------
        lo, hi : ndarray, shape (steps, n)
            Bounds in the units of the snapshots; ``lo <= forecast <= hi``. Infinite where
            the backtests are too few for ``level`` (``level (W + 1) > W`` for the total
            weight ``W`` of a horizon wave's scores; unweighted, ``ceil((N + 1) level) > N``).

        """
        steps = self._check(steps)
        level = self.level if level is None else self._check_level(level)
        forecast = self._fitted()['forecast'][:steps]
        # the smallest score whose cumulative weight reaches level (W + 1): the new forecast
        # counts as one more score with the newest origin's weight, 1
        needed = level * (self._cumulative[..., -1] + 1.0)                  # (now, n)
        index = np.sum(self._cumulative < needed[..., None], axis=-1)
        usable = index < self._scores.shape[-1]
        factor = np.where(usable, np.take_along_axis(
            self._scores, np.minimum(index, self._scores.shape[-1] - 1)[..., None],
            axis=-1)[..., 0], np.inf)
        factor = np.repeat(factor, self.samples_per_wave, axis=0)[:steps]
        with np.errstate(invalid='ignore'):          # inf * 0 (a constant channel): inf
            half = np.where(np.isinf(factor), np.inf, factor * self._scale[:steps])
        return forecast - half, forecast + half

    def modes(self, wave=1):
        """
        Return the modal table of the model used in horizon wave ``wave`` (1-based).

        The model is the one chosen for most variables in that wave. The table is the
        eigen-analysis of the VAR's companion matrix fitted on the whole
        history (:func:`ship_dmd_forecast.baselines.modal_table`), before shrinkage; it is
        empty when the window mean is used.

        Returns
        -------
        ModalTable
            As :class:`ship_dmd_forecast.admd.ModalTable`.

        """
        state = self._fitted()
        wave = check_int('wave', wave, 1)
        if wave > self.now:
            raise ValueError(f'wave must be in 1..{self.now}, got {wave}')
        counts = np.bincount(self.selected[wave - 1], minlength=len(self.candidates) + 1)
        chosen = int(np.argmax(counts))
        if chosen == len(self.candidates) + 1:      # the combination: its heaviest member
            leads = slice((wave - 1) * self.samples_per_wave, wave * self.samples_per_wave)
            chosen = int(np.argmax(self.weights[:, leads].mean(axis=(1, 2))))
        x = state['x']
        if chosen == len(self.candidates):
            empty = np.zeros(0)
            return ModalTable(eigenvalue=empty.astype(complex), frequency=empty,
                              growth_rate=empty, participation=empty,
                              shapes=np.zeros((0, x.shape[1]), dtype=complex))
        window = self._windows[chosen]
        top = int(self._lags[chosen][-1])
        training = x if window is None else x[-(window + top + 1):]
        return modal_table(state['coefficients'][chosen], self._lags[chosen], training,
                           self.dt)
