# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
The paper's statistical assessment of ADMD (sections 4 and 5) on uniform grid series.

Design of the study, as implemented here:

* **Windows.** From each series ``--samples`` forecast origins ``t0`` are drawn without
  replacement with ``numpy.random.default_rng(seed)``, uniformly among the grid indices that
  leave room for the longest past window (``32 max(NIW)`` samples plus the largest history
  the augmentation needs) and the longest future (``32 max(NOW)`` samples). Every setup
  uses the same origins, so setups are compared on identical windows (paired samples). A
  window of setup (NIW, NDE, NTS) is the ``32 NIW + p`` grid samples before ``t0``
  (``p = history_length(NDE, NTS)``); its truth is the ``32 NOW`` samples from ``t0`` on.
* **One fit serves all NOW.** For every (window, NIW, NDE, NTS) the model is fitted once
  and forecasts ``32 max(NOW)`` steps; each NOW scores the first ``32 NOW`` of them.
* **Metrics** (:func:`ship_dmd_forecast.metrics.all_metrics`) are computed per window and
  per variable on *standardised* variables, as in the paper: every variable is centred and
  scaled with the mean and standard deviation of its whole grid series (one transform per
  bag, identical for all setups, so it cannot favour one). NRMSE, NAMMAE and R are
  invariant to this affine map; AAM is not (it compares values, not deviations) and is
  therefore only meaningful on the standardised variables. A window's score is the mean
  over variables (the paper's averaged metrics); medians and quartiles are over windows.
* **Baselines** on the same windows: persistence (last value held; stored with NIW = NDE =
  NTS = 0) and the pure-delay (Hankel) DMD, ``ADMD(nde=0, nts=q)`` with ``q = 16`` shifts
  by default (half an encounter wave, the longest delay of the paper's list, fixed before
  looking at results rather than selected). Standard DMD is the cell NDE = NTS = 0.
* **Best setups** are reported two ways: in-sample, as the paper does (the setup with the
  lowest median NRMSE on all windows), and held out, where the setup is chosen on the
  even-numbered windows and scored on the odd-numbered ones, which removes the optimism
  of picking the best of many setups on the data it is scored on. Claims about
  improvements use the held-out numbers.
* **Past/future cross-correlation** (figure 5): :func:`max_cross_correlation`.
* **Shared fits.** Setups that are the same model by the structural identity of the core
  (ADMD(NDE, NTS) with shifts equals the pure-delay DMD with ``history_length`` lags on a
  long enough window; NDE = 0 with NTS shifts *is* that pure-delay model) are fitted once
  per window (:func:`fit_key`, :func:`plan_tasks`); the tests check that this changes no
  score beyond rounding. In the default design this leaves 61 (n = 7) or 71 (n = 11) of
  the 100 fits per window, and removes the most expensive ones.

The work is split into tasks of one (bag, NIW, NDE, NTS, chunk of windows) each. A task
depends only on its inputs, and chunks have a fixed size, so results do not depend on the
number of workers or on the scheduler (in-process, process pool or Dask).
"""
from concurrent.futures import as_completed, ProcessPoolExecutor
import contextlib
from dataclasses import dataclass, field
import math
import multiprocessing
import os
import sys
import time
from typing import NamedTuple

import numpy as np
from scipy import stats

from ..admd import ADMD, constant_channels, forecast_windows
from ..augmentation import history_length
from ..blas import limit_blas_threads
from ..metrics import all_metrics

#: The paper's full-factorial levels.
DEFAULT_NIW = (1, 2, 4, 8)
DEFAULT_NOW = (1, 2, 4)
DEFAULT_NDE = (0, 1, 2, 3, 4)
DEFAULT_NTS = (0, 2, 4, 8, 16)
#: Random windows per series (the paper's 1001).
DEFAULT_SAMPLES = 1001
#: Grid samples per encounter wave (the paper's 32).
DEFAULT_SAMPLES_PER_WAVE = 32
#: Shifts of the pure-delay (Hankel) DMD baseline: half an encounter wave.
DEFAULT_HANKEL_SHIFTS = 16
#: Metric names in the order of the stored arrays.
METRICS = ('nrmse', 'r', 'aam', 'nammae')
#: Metrics for which a lower value is better.
LOWER_IS_BETTER = {'nrmse': True, 'r': False, 'aam': False, 'nammae': True}
#: Windows per task. Fixed, so that results never depend on how the work is distributed.
CHUNK_WINDOWS = 128
#: Relative deviation below which a channel counts as constant when standardising.
CONSTANT_TOLERANCE = 1e-12

DMD = 'admd'
HANKEL = 'hankel'
PERSISTENCE = 'persistence'


@dataclass(frozen=True)
class Series:
    """
    One uniformly sampled record ready for the study.

    Attributes
    ----------
    label : str
        Short name of the record (the bag's folder name), used in tables and figures.
    values : ndarray, shape (K, n)
        Variables on the uniform grid, physical units.
    names : tuple of str
        Variable names, length n.
    dt : float
        Grid step [s] (encounter period / samples per wave).
    encounter_period : float
        Mean encounter period ``T_e`` [s] used to build the grid.
    time : ndarray, shape (K,), optional
        Grid times [s]; defaults to ``dt * arange(K)``.
    source : dict
        Provenance of the record (bag path, hashes, sidecar metadata).

    """

    label: str
    values: np.ndarray
    names: tuple
    dt: float
    encounter_period: float
    time: np.ndarray = None
    source: dict = field(default_factory=dict)

    def __post_init__(self):
        """Validate shapes and finiteness."""
        values = np.asarray(self.values, dtype=float)
        if values.ndim != 2 or values.shape[1] == 0:
            raise ValueError(f'series {self.label!r}: values must be (K, n) with n >= 1, '
                             f'got shape {values.shape}')
        if len(self.names) != values.shape[1]:
            raise ValueError(f'series {self.label!r}: {len(self.names)} names for '
                             f'{values.shape[1]} variables')
        if not np.isfinite(values).all():
            raise ValueError(f'series {self.label!r}: values contain NaN or inf')
        if not (np.isfinite(self.dt) and self.dt > 0):
            raise ValueError(f'series {self.label!r}: dt must be positive, got {self.dt!r}')
        object.__setattr__(self, 'values', values)
        object.__setattr__(self, 'names', tuple(str(name) for name in self.names))
        if self.time is None:
            object.__setattr__(self, 'time', self.dt * np.arange(values.shape[0]))
        else:
            object.__setattr__(self, 'time', np.asarray(self.time, dtype=float))


@dataclass(frozen=True)
class StudyDesign:
    """
    Levels of the full-factorial design and the sampling of windows.

    Attributes
    ----------
    niw, now, nde, nts : tuple of int
        Input waves, output waves, derivatives and time shifts to combine.
    samples : int
        Random windows per series.
    seed : int
        Seed of the window draw.
    samples_per_wave : int
        Grid samples per encounter wave.
    hankel_shifts : int
        Shifts ``q`` of the pure-delay DMD baseline.
    stabilize : bool
        Stabilise positive growth rates (the paper's correction).

    """

    niw: tuple = DEFAULT_NIW
    now: tuple = DEFAULT_NOW
    nde: tuple = DEFAULT_NDE
    nts: tuple = DEFAULT_NTS
    samples: int = DEFAULT_SAMPLES
    seed: int = 0
    samples_per_wave: int = DEFAULT_SAMPLES_PER_WAVE
    hankel_shifts: int = DEFAULT_HANKEL_SHIFTS
    stabilize: bool = True

    def __post_init__(self):
        """Normalise the levels to sorted unique tuples and validate them."""
        for name in ('niw', 'now', 'nde', 'nts'):
            levels = getattr(self, name)
            try:
                levels = tuple(sorted({int(level) for level in levels}))
            except (TypeError, ValueError):
                raise ValueError(f'{name} levels must be integers, got {levels!r}') from None
            if not levels:
                raise ValueError(f'{name} needs at least one level')
            object.__setattr__(self, name, levels)
        if min(self.niw) < 1 or min(self.now) < 1:
            raise ValueError('NIW and NOW levels must be positive numbers of waves')
        for nde in self.nde:
            for nts in self.nts + (self.hankel_shifts,):
                history_length(nde, nts)     # raises ValueError outside 0..4 / 0..16
        if int(self.samples) < 1:
            raise ValueError(f'samples must be positive, got {self.samples}')
        if int(self.samples_per_wave) < 2:
            raise ValueError(f'samples_per_wave must be at least 2, got '
                             f'{self.samples_per_wave}')
        object.__setattr__(self, 'samples', int(self.samples))
        object.__setattr__(self, 'seed', int(self.seed))
        object.__setattr__(self, 'samples_per_wave', int(self.samples_per_wave))
        object.__setattr__(self, 'hankel_shifts', int(self.hankel_shifts))
        object.__setattr__(self, 'stabilize', bool(self.stabilize))

    @property
    def setups(self):
        """All (NIW, NDE, NTS) fits of the design, in a fixed order."""
        return [(niw, nde, nts) for niw in self.niw for nde in self.nde for nts in self.nts]

    @property
    def max_history(self):
        """Largest augmentation history over the design and the Hankel baseline [samples]."""
        return max([history_length(nde, nts) for nde in self.nde for nts in self.nts]
                   + [history_length(0, self.hankel_shifts)])

    def as_dict(self):
        """Return the design as plain JSON-ready values."""
        return {'niw': list(self.niw), 'now': list(self.now), 'nde': list(self.nde),
                'nts': list(self.nts), 'samples': self.samples, 'seed': self.seed,
                'samples_per_wave': self.samples_per_wave,
                'hankel_shifts': self.hankel_shifts, 'stabilize': self.stabilize}


def draw_origins(length, past, future, samples, seed, label='series'):
    """
    Draw random forecast origins on a grid of ``length`` samples.

    Parameters
    ----------
    length : int
        Number of grid samples K.
    past : int
        Samples needed before an origin (longest window including history).
    future : int
        Samples needed from the origin on (longest horizon).
    samples : int
        Number of origins to draw.
    seed : int
        Seed of ``numpy.random.default_rng``.
    label : str, optional
        Name of the series, for error messages.

    Returns
    -------
    ndarray of int, shape (samples,)
        Origins ``t0`` (index of the first future sample), in draw order, distinct.

    Raises
    ------
    ValueError
        If the series is too short for one window, or has fewer admissible origins than
        ``samples``.

    """
    first, last = past, length - future        # admissible t0 in [first, last]
    available = last - first + 1
    if available < 1:
        raise ValueError(
            f'{label}: too short for the requested windows: {length} grid samples, but a '
            f'window needs {past} past and {future} future samples')
    if available < samples:
        raise ValueError(
            f'{label}: too short for {samples} distinct windows: only {available} '
            f'admissible origins ({length} grid samples, {past} past + {future} future per '
            f'window); lower --samples or the largest --niw/--now')
    rng = np.random.default_rng(seed)
    return first + rng.choice(available, size=samples, replace=False)


def max_cross_correlation(past, future):
    """
    Maximum over lags of the normalised cross-correlation of past and future, per variable.

    For one variable with past segment ``a`` (length ``La``) and future segment ``b``
    (length ``Lb``), both centred on their own means,

    ``R_ab(tau) = sum_k a[k + tau] b[k] / sqrt(sum_k a[k]^2 sum_k b[k]^2)``

    over every lag ``tau`` with a non-empty overlap (``-(Lb - 1) .. La - 1``, segments
    zero-padded outside; MATLAB's ``xcov(a, b, 'coeff')``). ``|R_ab| <= 1`` by the
    Cauchy-Schwarz inequality; the result is the signed maximum over lags. A constant
    segment gives 0.

    Parameters
    ----------
    past : ndarray, shape (..., La, n)
        Past (training) samples.
    future : ndarray, shape (..., Lb, n)
        Future (test) samples.

    Returns
    -------
    ndarray, shape (..., n)
        Maximum normalised cross-correlation [-] per variable.

    """
    a = np.asarray(past, dtype=float)
    b = np.asarray(future, dtype=float)
    a = a - a.mean(axis=-2, keepdims=True)
    b = b - b.mean(axis=-2, keepdims=True)
    la, lb = a.shape[-2], b.shape[-2]
    size = 1 << (la + lb - 1).bit_length()
    spectrum = np.fft.rfft(a, size, axis=-2) * np.conj(np.fft.rfft(b, size, axis=-2))
    full = np.fft.irfft(spectrum, size, axis=-2)
    # lags 0..La-1 at the start, negative lags -(Lb-1)..-1 at the end of the circular result
    lags = np.concatenate((full[..., :la, :], full[..., size - lb + 1:, :]), axis=-2)
    norm = np.sqrt((a ** 2).sum(axis=-2) * (b ** 2).sum(axis=-2))
    best = lags.max(axis=-2)
    return np.where(norm > 0, best / np.where(norm > 0, norm, 1.0), 0.0)


def standardisation(values):
    """
    Return the mean and deviation used to standardise a series for the metrics.

    Parameters
    ----------
    values : ndarray, shape (K, n)
        The whole grid series, physical units.

    Returns
    -------
    mean, scale : ndarray, shape (n,)
        Per-variable mean and standard deviation (physical units); a constant variable
        keeps scale 1.

    """
    mean = values.mean(axis=0)
    scale = values.std(axis=0)
    constant = scale <= CONSTANT_TOLERANCE * np.maximum(np.abs(mean), 1.0)
    return mean, np.where(constant, 1.0, scale)


class Task(NamedTuple):
    """
    One unit of work: one fit of a chunk of one series' windows.

    ``(niw, nde, nts)`` is the setup passed to the core; ``cells`` lists every (NDE, NTS)
    of that NIW whose scores this fit provides (see :func:`plan_tasks`).
    """

    bag: int
    niw: int
    nde: int
    nts: int
    start: int
    stop: int
    cells: tuple


def _window_indices(origins, length):
    """Return the grid indices (B, length) of the ``length`` samples before each origin."""
    return origins[:, None] + np.arange(-length, 0)[None, :]


def evaluate_chunk(payload, task, spw, nows, stabilize):
    """
    Fit and score one task; the pure function every scheduler runs.

    Parameters
    ----------
    payload : dict
        ``values`` (K, n), ``dt`` [s], ``origins`` (B,), ``mean`` and ``scale`` (n,) of
        the metric standardisation.
    task : Task
        Setup and window range.
    spw : int
        Samples per wave.
    nows : tuple of int
        Horizons [waves] to score.
    stabilize : bool
        Stabilise positive growth rates.

    Returns
    -------
    ndarray, shape (len(nows), 4, stop - start, n)
        Metrics (order of :data:`METRICS`) per horizon, window and variable.

    """
    values = payload['values']
    origins = payload['origins'][task.start:task.stop]
    mean, scale = payload['mean'], payload['scale']
    length = spw * task.niw + history_length(task.nde, task.nts)
    windows = values[_window_indices(origins, length)]
    steps = spw * max(nows)
    forecast = forecast_windows(windows, payload['dt'], steps, task.nde, task.nts,
                                stabilize=stabilize)
    truth = values[origins[:, None] + np.arange(steps)[None, :]]
    return _score((forecast - mean) / scale, (truth - mean) / scale, spw, nows)


def _score(forecast, truth, spw, nows):
    """Metrics of standardised forecasts (B, steps, n) for every horizon."""
    out = np.empty((len(nows), len(METRICS)) + (forecast.shape[0], forecast.shape[2]))
    for i, now in enumerate(nows):
        with np.errstate(invalid='ignore', divide='ignore'):
            scores = all_metrics(forecast[:, :spw * now], truth[:, :spw * now])
        for j, name in enumerate(METRICS):
            out[i, j] = scores[name]
    return out


def persistence_scores(payload, spw, nows):
    """
    Score the persistence baseline (last value held) on every window of a payload.

    Pearson's R is undefined for a constant forecast and is stored as NaN (rounding in the
    standardisation would otherwise leave a meaningless coefficient on some windows).
    """
    values, origins = payload['values'], payload['origins']
    steps = spw * max(nows)
    last = values[origins - 1]
    forecast = np.repeat(last[:, None, :], steps, axis=1)
    truth = values[origins[:, None] + np.arange(steps)[None, :]]
    mean, scale = payload['mean'], payload['scale']
    scores = _score((forecast - mean) / scale, (truth - mean) / scale, spw, nows)
    scores[:, METRICS.index('r')] = np.nan
    return scores


@dataclass
class BagResult:
    """
    Scores of one series.

    Attributes
    ----------
    series : Series
        The record.
    origins : ndarray of int, shape (B,)
        Forecast origins (grid indices), in draw order; window ``w`` is ``origins[w]``.
    mean, scale : ndarray, shape (n,)
        Metric standardisation (physical units).
    scores : dict
        ``(method, niw, nde, nts) -> ndarray (len(now), 4, B, n)``, metrics per horizon,
        metric (:data:`METRICS`), window and variable, standardised variables.
    xcorr : dict
        ``(niw, now) -> ndarray (B, n)``, :func:`max_cross_correlation` of the NIW-wave past
        and NOW-wave future.
    modal : ModalResult or None
        Modal analysis, when requested.

    """

    series: Series
    origins: np.ndarray
    mean: np.ndarray
    scale: np.ndarray
    scores: dict = field(default_factory=dict)
    xcorr: dict = field(default_factory=dict)
    modal: object = None

    def cell(self, method, niw, now, nde, nts, design):
        """Return the metrics (4, B, n) of one cell at horizon ``now`` [waves]."""
        return self.scores[(method, niw, nde, nts)][design.now.index(now)]


@dataclass
class StudyResult:
    """Scores of every series of a study, with the design and the run's timing."""

    design: StudyDesign
    bags: list
    runtime_s: float = 0.0
    workers: int = 1
    scheduler: str = 'in-process'


class Progress:
    """
    Minimal progress bar on a terminal; silent when the stream is not a TTY.

    Parameters
    ----------
    total : int
        Number of steps.
    label : str
        Text before the bar.
    stream : file, optional
        Output stream (default ``sys.stderr``).
    enabled : bool or None, optional
        Force on or off; ``None`` shows the bar only when ``stream`` is a TTY.

    """

    def __init__(self, total, label='study', stream=None, enabled=None):
        self.stream = sys.stderr if stream is None else stream
        isatty = getattr(self.stream, 'isatty', lambda: False)
        self.enabled = isatty() if enabled is None else bool(enabled)
        self.total = max(int(total), 1)
        self.label = label
        self.done = 0
        self.start = time.monotonic()
        self._last = -1.0

    def update(self, steps=1):
        """Advance by ``steps`` and redraw at most ten times a second."""
        self.done += steps
        now = time.monotonic()
        if self.enabled and (now - self._last > 0.1 or self.done >= self.total):
            self._last = now
            fraction = min(self.done / self.total, 1.0)
            bar = '#' * int(30 * fraction)
            elapsed = now - self.start
            self.stream.write(f'\r{self.label} [{bar:<30}] {100 * fraction:5.1f}% '
                              f'{elapsed:6.1f} s')
            if self.done >= self.total:
                self.stream.write('\n')
            self.stream.flush()


_WORKER_PAYLOADS = {}
#: Environment variables that fix the thread count of the BLAS/LAPACK builds numpy uses.
_BLAS_THREAD_VARIABLES = ('OPENBLAS_NUM_THREADS', 'OMP_NUM_THREADS', 'MKL_NUM_THREADS')


@contextlib.contextmanager
def single_blas_thread():
    """
    Run the block with one BLAS/LAPACK thread, and let child processes inherit that.

    The study runs many small factorisations; a multi-threaded BLAS gains nothing on them
    and, on a loaded machine, its spinning threads slowed stacked ``eig`` calls by two
    orders of magnitude. The environment variables reach processes started inside the
    block (pool workers); this process is limited with :func:`limit_blas_threads` (the
    limit stays after the block: the study's processes do nothing else).
    """
    saved = {name: os.environ.get(name) for name in _BLAS_THREAD_VARIABLES}
    limit_blas_threads(1)
    os.environ.update(dict.fromkeys(_BLAS_THREAD_VARIABLES, '1'))
    try:
        yield
    finally:
        for name, value in saved.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value


def _init_worker(payloads):
    """Process-pool initialiser: keep the payloads (BLAS threads fixed by the environment)."""
    _WORKER_PAYLOADS.clear()
    _WORKER_PAYLOADS.update(payloads)


def _pool_task(task, spw, nows, stabilize):
    """Run one task in a pool worker."""
    return evaluate_chunk(_WORKER_PAYLOADS[task.bag], task, spw, nows, stabilize)


def fit_key(niw, nde, nts, n, samples_per_wave=DEFAULT_SAMPLES_PER_WAVE):
    """
    Return the model a setup amounts to, as a hashable key; equal keys are fitted once.

    * ``nde = 0, nts = q``: the augmented matrix ``[X; S]`` is the pure-delay (Hankel)
      matrix with ``q`` lags, rows reordered, so it is that model exactly: key
      ``('delay', niw, q)``.
    * ``nde >= 1, nts >= 1``: every derivative row is a fixed combination of the lagged
      rows, and the core (:mod:`ship_dmd_forecast.admd`, structural identity) fits the
      pure-delay model with ``p = history_length(nde, nts)`` lags whenever the window has
      at least ``n (p + 1) + 1`` training samples: key ``('delay', niw, p)``.
    * Anything else (no shifts, or too short a window for the identity) is its own model.

    Setups sharing a key give the same forecast up to rounding (the tests check 1e-9);
    see :func:`plan_tasks` for the windows where the identity cannot be used.

    Parameters
    ----------
    niw, nde, nts : int
        The setup.
    n : int
        Number of variables.
    samples_per_wave : int, optional
        Grid samples per wave.

    Returns
    -------
    tuple
        ``('delay', niw, p)`` or ``('cell', niw, nde, nts)``.

    """
    p = history_length(nde, nts)
    if nts > 0 and (nde == 0 or samples_per_wave * niw - 1 >= n * (p + 1)):
        return ('delay', niw, p)
    return ('cell', niw, nde, nts)


def plan_tasks(design, payloads, share_equivalent=True):
    """
    All tasks of a design, most expensive first (the order never affects results).

    Parameters
    ----------
    design : StudyDesign
        The design.
    payloads : dict
        ``bag index -> payload`` (see :func:`evaluate_chunk`).
    share_equivalent : bool, optional
        Fit setups that amount to the same model (:func:`fit_key`) once per chunk, with
        the pure-delay member (NDE 0) as the representative when there is one. A chunk
        holding a window with a constant channel is fitted setup by setup: there the
        delay matrix is rank deficient and the core fits each setup's own augmented
        matrix, which the identity no longer equates. (Other exact rank deficiencies of
        the delay matrix, which noisy records do not produce, are not detected.)

    Returns
    -------
    list of Task
        Chunks of :data:`CHUNK_WINDOWS` windows.

    """
    spw = design.samples_per_wave
    cells = [(nde, nts) for nde in design.nde for nts in design.nts]
    if not (0 in design.nde and design.hankel_shifts in design.nts):
        cells.append((0, design.hankel_shifts))
    tasks = []
    for bag, payload in payloads.items():
        n = payload['values'].shape[1]
        for niw in design.niw:
            groups = {}
            for nde, nts in cells:
                key = fit_key(niw, nde, nts, n, spw) if share_equivalent else (nde, nts)
                groups.setdefault(key, []).append((nde, nts))
            origins = payload['origins']
            training = payload['values'][_window_indices(origins, spw * niw)]
            degenerate = constant_channels(training).any(axis=-1)
            for start in range(0, design.samples, CHUNK_WINDOWS):
                stop = min(start + CHUNK_WINDOWS, design.samples)
                split = degenerate[start:stop].any()
                for members in groups.values():
                    # the pure-delay member (NDE 0) first: it is the shared model itself
                    members = sorted(members, key=lambda cell: cell[0] != 0)
                    parts = [(member,) for member in members] if split else [tuple(members)]
                    for part in parts:
                        tasks.append(Task(bag, niw, part[0][0], part[0][1], start, stop,
                                          part))

    def cost(task):
        size = 1 + history_length(task.nde, task.nts)
        return -task.niw * size * size
    return sorted(tasks, key=cost)


def run_study(series, design, workers=1, scheduler=None, progress=None, modal=True,
              modal_waves=8, modal_setup=(0, 0), share_equivalent=True):
    """
    Run the full-factorial study on one or several series.

    Parameters
    ----------
    series : sequence of Series
        Records to evaluate (one combined result).
    design : StudyDesign
        Levels and sampling.
    workers : int, optional
        Processes of the local pool; 1 runs in this process (default).
    scheduler : str or dask.distributed.Client, optional
        Dask scheduler address (``tcp://host:port``) or client; overrides ``workers``.
    progress : bool or None, optional
        Progress bar: ``None`` shows it on a terminal only.
    modal : bool, optional
        Also run :func:`modal_analysis` on every series (default True).
    modal_waves : int, optional
        Waves per modal-analysis window (the paper's 8).
    modal_setup : tuple of int, optional
        (NDE, NTS) of the modal analysis; (0, 0) is standard DMD, as in the paper.
    share_equivalent : bool, optional
        Fit setups the core computes identically once (see :func:`plan_tasks`).

    Returns
    -------
    StudyResult
        Scores of every cell, baseline and window.

    Raises
    ------
    ValueError
        If a series is too short for the design.

    """
    with single_blas_thread():
        return _run_study(list(series), design, workers, scheduler, progress, modal,
                          modal_waves, modal_setup, share_equivalent)


def _run_study(series, design, workers, scheduler, progress, modal, modal_waves, modal_setup,
               share_equivalent):
    """Body of :func:`run_study`, with BLAS threads already limited."""
    start_time = time.monotonic()
    spw = design.samples_per_wave
    past = spw * max(design.niw) + design.max_history
    future = spw * max(design.now)
    payloads, bags = {}, []
    for index, record in enumerate(series):
        origins = draw_origins(record.values.shape[0], past, future, design.samples,
                               design.seed, label=record.label)
        mean, scale = standardisation(record.values)
        payloads[index] = {'values': record.values, 'dt': float(record.dt),
                           'origins': origins, 'mean': mean, 'scale': scale}
        bags.append(BagResult(series=record, origins=origins, mean=mean, scale=scale))
    tasks = plan_tasks(design, payloads, share_equivalent)
    bar = Progress(len(tasks) + (len(series) if modal else 0), enabled=progress)
    args = (spw, design.now, design.stabilize)
    results = {}
    label = 'in-process'
    if scheduler is not None:
        from .distributed import run_tasks_dask
        label = str(scheduler) if isinstance(scheduler, str) else 'dask client'
        results = run_tasks_dask(tasks, payloads, args, scheduler, bar.update)
    elif workers is None or workers <= 1:
        for task in tasks:
            results[task] = evaluate_chunk(payloads[task.bag], task, *args)
            bar.update()
    else:
        label = f'process pool ({workers})'
        context = multiprocessing.get_context('spawn')     # fresh workers, inherited env
        with ProcessPoolExecutor(workers, mp_context=context, initializer=_init_worker,
                                 initargs=(payloads,)) as pool:
            futures = {pool.submit(_pool_task, task, *args): task for task in tasks}
            for future in as_completed(futures):
                results[futures[future]] = future.result()
                bar.update()
    _assemble(bags, design, tasks, results)
    for index, bag in enumerate(bags):
        bag.scores[(PERSISTENCE, 0, 0, 0)] = persistence_scores(payloads[index], *args[:2])
        for niw in design.niw:
            for now in design.now:
                windows = payloads[index]['values'][_window_indices(bag.origins, spw * niw)]
                truth = payloads[index]['values'][bag.origins[:, None]
                                                  + np.arange(spw * now)[None, :]]
                bag.xcorr[(niw, now)] = max_cross_correlation(windows, truth)
        if modal:
            bag.modal = modal_analysis(bag.series, waves=modal_waves, samples=design.samples,
                                       seed=design.seed, nde=modal_setup[0],
                                       nts=modal_setup[1], stabilize=design.stabilize,
                                       samples_per_wave=spw)
            bar.update()
    return StudyResult(design=design, bags=bags, runtime_s=time.monotonic() - start_time,
                       workers=None if scheduler is not None else max(int(workers or 1), 1),
                       scheduler=label)


def _assemble(bags, design, tasks, results):
    """Stack task results into per-cell arrays (Hankel baseline aliased when in the design)."""
    for bag_index, bag in enumerate(bags):
        chunks = {}
        for task in tasks:
            if task.bag == bag_index:
                for cell in task.cells:
                    chunks.setdefault((task.niw,) + cell, []).append(task)
        for (niw, nde, nts), parts in chunks.items():
            parts.sort(key=lambda t: t.start)
            stacked = np.concatenate([results[t] for t in parts], axis=2)
            if nde in design.nde and nts in design.nts:
                bag.scores[(DMD, niw, nde, nts)] = stacked
            if nde == 0 and nts == design.hankel_shifts:
                bag.scores[(HANKEL, niw, 0, nts)] = stacked


# ----------------------------------------------------------------------------- modal analysis

@dataclass
class ModalResult:
    """
    Modal tables of many windows, padded to a common number of rows with NaN.

    Attributes
    ----------
    frequency, growth_rate, participation : ndarray, shape (B, k)
        Per window, modes sorted by frequency ascending [rad/s], [1/s], [-].
    shapes : ndarray, shape (B, k, n)
        Magnitudes of the physical mode-shape components (unit norm per mode).
    names : tuple of str
        Variable names.
    dt : float
        Grid step [s].
    waves, nde, nts : int
        Window length [waves] and setup.

    """

    frequency: np.ndarray
    growth_rate: np.ndarray
    participation: np.ndarray
    shapes: np.ndarray
    names: tuple
    dt: float
    waves: int
    nde: int
    nts: int

    @property
    def nyquist(self):
        """Nyquist frequency of the grid [rad/s]."""
        return math.pi / self.dt

    def oscillatory(self):
        """Mask (B, k) of modes with a frequency strictly between 0 and Nyquist."""
        f = self.frequency
        with np.errstate(invalid='ignore'):
            return (f > 1e-9 * self.nyquist) & (f < (1 - 1e-9) * self.nyquist)

    def dominant_oscillatory(self):
        """
        Per window, the oscillatory mode of largest participation.

        Returns
        -------
        frequency : ndarray, shape (B,)
            Its frequency [rad/s] (NaN if a window has no oscillatory mode).
        row : ndarray of int, shape (B,)
            Its row in the window's table (-1 if none).

        """
        weights = np.where(self.oscillatory(), self.participation, -np.inf)
        row = np.argmax(weights, axis=1)
        found = np.isfinite(weights[np.arange(len(row)), row])
        frequency = np.where(found, self.frequency[np.arange(len(row)), row], np.nan)
        return frequency, np.where(found, row, -1)

    def rank_summary(self):
        """
        Median and quartiles per mode rank (the paper's frequency-sorted index).

        Returns
        -------
        dict
            ``frequency``, ``growth_rate``, ``participation``: arrays (3, k) of the 25th,
            50th and 75th percentiles over windows; ``shapes`` (3, k, n); ``count`` (k,)
            windows that have a mode of that rank.

        """
        def q(a):
            with np.errstate(invalid='ignore'):
                return np.nanpercentile(a, (25, 50, 75), axis=0)
        count = np.isfinite(self.frequency).sum(axis=0)
        keep = count > 0
        return {'frequency': q(self.frequency[:, keep]),
                'growth_rate': q(self.growth_rate[:, keep]),
                'participation': q(self.participation[:, keep]),
                'shapes': q(self.shapes[:, keep]), 'count': count[keep]}


def modal_analysis(series, waves=8, samples=DEFAULT_SAMPLES, seed=0, nde=0, nts=0,
                   stabilize=True, samples_per_wave=DEFAULT_SAMPLES_PER_WAVE):
    """
    Modal analysis over random windows, as in the paper's section 5.3.

    Parameters
    ----------
    series : Series
        The record.
    waves : int, optional
        Past waves per window (default 8).
    samples : int, optional
        Number of random windows (default 1001).
    seed : int, optional
        Seed of the window draw.
    nde, nts : int, optional
        Setup; (0, 0) is standard DMD, as in the paper.
    stabilize : bool, optional
        Stabilise positive growth rates before reporting them.
    samples_per_wave : int, optional
        Grid samples per encounter wave.

    Returns
    -------
    ModalResult
        Tables of every window.

    """
    length = samples_per_wave * waves + history_length(nde, nts)
    origins = draw_origins(series.values.shape[0], length, 0, samples, seed,
                           label=series.label)
    windows = series.values[_window_indices(origins, length)]
    tables = [ADMD(nde=nde, nts=nts, stabilize=stabilize).fit(window, series.dt).modes()
              for window in windows]
    k = max(len(table.frequency) for table in tables)
    n = series.values.shape[1]
    out = {name: np.full((samples, k), np.nan)
           for name in ('frequency', 'growth_rate', 'participation')}
    shapes = np.full((samples, k, n), np.nan)
    for i, table in enumerate(tables):
        rows = len(table.frequency)
        out['frequency'][i, :rows] = table.frequency
        out['growth_rate'][i, :rows] = table.growth_rate
        out['participation'][i, :rows] = table.participation
        magnitude = np.abs(np.asarray(table.shapes))
        norm = np.linalg.norm(magnitude, axis=1, keepdims=True)
        shapes[i, :rows] = magnitude / np.where(norm > 0, norm, 1.0)
    return ModalResult(shapes=shapes, names=series.names, dt=series.dt, waves=waves,
                       nde=nde, nts=nts, **out)


# ------------------------------------------------------------------------------ summaries

def window_scores(bag, key, now, design, metric='nrmse'):
    """Per-window score (mean over variables) of one cell at horizon ``now``, shape (B,)."""
    values = bag.scores[key][design.now.index(now), METRICS.index(metric)]
    return values.mean(axis=-1)


def _quartiles(values):
    """Median and quartiles of finite values, with the count of non-finite ones."""
    finite = values[np.isfinite(values)]
    if finite.size == 0:
        return {'median': None, 'q1': None, 'q3': None, 'nonfinite': int(values.size)}
    q1, median, q3 = np.percentile(finite, (25, 50, 75))
    return {'median': float(median), 'q1': float(q1), 'q3': float(q3),
            'nonfinite': int(values.size - finite.size)}


def _median(values):
    finite = values[np.isfinite(values)]
    return float(np.median(finite)) if finite.size else math.inf


def _admd_keys(design, include_dmd=True):
    return [(DMD, niw, nde, nts) for niw in design.niw for nde in design.nde
            for nts in design.nts if include_dmd or (nde, nts) != (0, 0)]


def _best(bag, keys, now, design, windows):
    """Key with the lowest median NRMSE over ``windows`` (ties: first in design order)."""
    medians = [_median(window_scores(bag, key, now, design)[windows]) for key in keys]
    return keys[int(np.argmin(medians))], float(min(medians))


def _describe(key):
    method, niw, nde, nts = key
    return {'method': method, 'niw': niw, 'nde': nde, 'nts': nts}


def headline(bag, design, windows_select=None, windows_score=None):
    """
    Best ADMD versus DMD, pure-delay DMD and persistence at every horizon.

    Each family's best setup (ADMD over NIW, NDE, NTS with (NDE, NTS) != (0, 0); DMD and
    Hankel DMD over NIW) is chosen by median NRMSE on ``windows_select`` and scored on
    ``windows_score`` (both all windows by default: the paper's in-sample choice).

    Returns
    -------
    list of dict
        One entry per NOW with each family's setup, median NRMSE and quartiles, and the
        relative reduction of median NRMSE of the best ADMD [%].

    """
    count = len(bag.origins)
    select = np.arange(count) if windows_select is None else windows_select
    score = np.arange(count) if windows_score is None else windows_score
    families = {
        'best_admd': _admd_keys(design, include_dmd=False),
        'dmd': [(DMD, niw, 0, 0) for niw in design.niw] if (0 in design.nde and
                                                            0 in design.nts) else [],
        'hankel': [(HANKEL, niw, 0, design.hankel_shifts) for niw in design.niw],
        'persistence': [(PERSISTENCE, 0, 0, 0)],
    }
    rows = []
    for now in design.now:
        row = {'now': now}
        chosen = {}
        for family, keys in families.items():
            if not keys:
                continue
            key, _ = _best(bag, keys, now, design, select)
            values = window_scores(bag, key, now, design)[score]
            chosen[family] = values
            row[family] = dict(_describe(key), nrmse=_quartiles(values))
        if 'best_admd' in chosen:
            admd = chosen['best_admd']
            improvement, tests = {}, {}
            for family in ('dmd', 'hankel', 'persistence'):
                if family not in chosen:
                    continue
                base = _median(chosen[family])
                improvement[family] = float(100.0 * (1.0 - _median(admd) / base))
                finite = np.isfinite(admd) & np.isfinite(chosen[family])
                diff = admd[finite] - chosen[family][finite]
                if np.count_nonzero(diff) > 0:
                    test = stats.wilcoxon(admd[finite], chosen[family][finite],
                                          alternative='less')
                    tests[family] = {'wilcoxon_p_less': float(test.pvalue),
                                     'fraction_windows_better': float(np.mean(diff < 0))}
            row['improvement_pct'] = improvement
            row['paired_tests'] = tests
        rows.append(row)
    return rows


def metric_consistency(bag, design):
    """
    Spearman rank correlation across setups of the median metrics, per horizon.

    Over every ADMD cell (NIW, NDE, NTS, standard DMD included) at one NOW, the medians of
    an error metric (NRMSE, NAMMAE; lower is better) should rank setups opposite to the
    medians of an agreement metric (R, AAM; higher is better): a negative correlation.

    Returns
    -------
    dict
        ``{now: {'nrmse~r': rho, 'nrmse~aam': rho, 'nammae~r': rho, 'nammae~aam': rho,
        'nrmse~nammae': rho, 'r~aam': rho}}``.

    """
    keys = _admd_keys(design)
    out = {}
    for now in design.now:
        medians = {metric: np.array([_median(window_scores(bag, key, now, design, metric))
                                     for key in keys]) for metric in METRICS}
        row = {}
        for a, b in (('nrmse', 'r'), ('nrmse', 'aam'), ('nammae', 'r'), ('nammae', 'aam'),
                     ('nrmse', 'nammae'), ('r', 'aam')):
            rho = stats.spearmanr(medians[a], medians[b]).statistic if len(keys) > 2 else None
            row[f'{a}~{b}'] = None if rho is None or not np.isfinite(rho) else float(rho)
        out[now] = row
    return out


def modal_summary(modal):
    """JSON-ready summary of a :class:`ModalResult`."""
    if modal is None:
        return None
    ranks = modal.rank_summary()
    frequency, _ = modal.dominant_oscillatory()
    return {
        'windows': int(modal.frequency.shape[0]), 'waves': modal.waves,
        'nde': modal.nde, 'nts': modal.nts,
        'dominant_oscillatory_frequency_rad_s': _quartiles(frequency),
        'ranks': [{'rank': i,
                   'windows': int(ranks['count'][i]),
                   'frequency_rad_s': list(map(float, ranks['frequency'][:, i])),
                   'growth_rate_1_s': list(map(float, ranks['growth_rate'][:, i])),
                   'participation': list(map(float, ranks['participation'][:, i])),
                   'shape_median': dict(zip(modal.names,
                                            map(float, ranks['shapes'][1, i])))}
                  for i in range(len(ranks['count']))],
        'percentiles': [25, 50, 75],
    }


def summarize_bag(bag, design):
    """Summary of one series: every cell, best setups, baselines, consistency, modes."""
    names = bag.series.names
    cells = []
    for key in sorted(bag.scores, key=lambda k: (k[0], k[1], k[2], k[3])):
        for now in design.now:
            per = bag.scores[key][design.now.index(now)]
            entry = dict(_describe(key), now=now)
            for j, metric in enumerate(METRICS):
                entry[metric] = _quartiles(per[j].mean(axis=-1))
            with np.errstate(invalid='ignore'):
                entry['nrmse_median_by_variable'] = {
                    name: float(np.nanmedian(per[0][:, i])) for i, name in enumerate(names)}
            cells.append(entry)
    best = []
    for niw in design.niw:
        for now in design.now:
            keys = [(DMD, niw, nde, nts) for nde in design.nde for nts in design.nts]
            key, value = _best(bag, keys, now, design, np.arange(len(bag.origins)))
            best.append(dict(_describe(key), now=now, median_nrmse=value))
    count = len(bag.origins)
    select, score = np.arange(0, count, 2), np.arange(1, count, 2)
    return {
        'label': bag.series.label,
        'variables': list(names),
        'windows': count,
        'dt_s': float(bag.series.dt),
        'encounter_period_s': float(bag.series.encounter_period),
        'grid_samples': int(bag.series.values.shape[0]),
        'source': bag.series.source,
        'cells': cells,
        'best_setup_per_niw_now': best,
        'headline_in_sample': headline(bag, design),
        'headline_held_out': headline(bag, design, select, score) if count >= 4 else None,
        'metric_consistency_spearman': metric_consistency(bag, design),
        'modal_analysis': modal_summary(bag.modal),
    }


def summarize(result):
    """JSON-ready summary of a whole study (one entry per series)."""
    return {
        'design': result.design.as_dict(),
        'conventions': {
            'metrics': 'per window and variable on variables standardised with the mean and '
                       'deviation of their whole grid series; window score = mean over '
                       'variables; medians and quartiles over windows',
            'persistence': 'stored with niw = nde = nts = 0',
            'hankel': f'pure-delay DMD, ADMD(nde=0, nts={result.design.hankel_shifts})',
            'best_admd': 'lowest median NRMSE over NIW, NDE, NTS with (NDE, NTS) != (0, 0)',
            'held_out': 'setups chosen on even-numbered windows, scored on odd-numbered ones',
            'improvement_pct': '100 (1 - median NRMSE of best ADMD / median of baseline)',
        },
        'runtime_s': result.runtime_s,
        'workers': result.workers,
        'scheduler': result.scheduler,
        'bags': {bag.series.label: summarize_bag(bag, result.design) for bag in result.bags},
    }


# ------------------------------------------------------------------------------ tidy table

def table_columns(result):
    """Column names of the tidy table (variables: union over series, in first-seen order)."""
    names = []
    for bag in result.bags:
        names += [name for name in bag.series.names if name not in names]
    head = ['bag', 'window', 'origin_index', 'origin_time_s', 'method', 'niw', 'now', 'nde',
            'nts'] + list(METRICS)
    per = [f'{metric}:{name}' for metric in METRICS + ('max_xcorr',) for name in names]
    return head + per, names


def write_table(result, path):
    """
    Write the tidy table: one row per window and setup, CSV.

    Columns: ``bag, window, origin_index, origin_time_s, method, niw, now, nde, nts``, the
    four metrics averaged over variables, then ``<metric>:<variable>`` per variable and
    ``max_xcorr:<variable>`` (:func:`max_cross_correlation` of the NIW-wave past and the
    NOW-wave future; empty for persistence). A variable absent from a series is empty.

    Parameters
    ----------
    result : StudyResult
        The study.
    path : str or path-like
        Output file.

    Returns
    -------
    int
        Number of data rows.

    """
    columns, names = table_columns(result)
    rows = 0
    with open(path, 'w', encoding='utf-8') as stream:
        stream.write(','.join(columns) + '\n')
        for bag in result.bags:
            label = bag.series.label.replace(',', '_').replace('%', '%%')
            index = {name: i for i, name in enumerate(bag.series.names)}
            ident = np.column_stack((np.arange(len(bag.origins)), bag.origins,
                                     bag.series.time[bag.origins]))
            for key in sorted(bag.scores):
                method, niw, nde, nts = key
                for i, now in enumerate(result.design.now):
                    per = bag.scores[key][i]                       # (4, B, n)
                    blocks = [ident, per.mean(axis=-1).T]
                    fmt = [f'{label},%d,%d,%.6f,{method},{niw},{now},{nde},{nts}',
                           ','.join(['%.6g'] * len(METRICS))]
                    xcorr = bag.xcorr.get((niw, now)) if method != PERSISTENCE else None
                    for j in range(len(METRICS) + 1):
                        present = []
                        for name in names:
                            if name not in index or (j == len(METRICS) and xcorr is None):
                                fmt.append('')
                                continue
                            fmt.append('%.6g')
                            source = xcorr if j == len(METRICS) else per[j]
                            present.append(source[:, index[name]])
                        if present:
                            blocks.append(np.column_stack(present))
                    np.savetxt(stream, np.hstack(blocks), fmt=','.join(fmt))
                    rows += len(bag.origins)
    return rows
