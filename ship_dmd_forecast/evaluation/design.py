# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
Design of the study: the records, the factorial levels and the sampling of windows.

A :class:`Series` is one record on the uniform grid and a :class:`StudyDesign` the levels
of the full factorial with the window draw. :func:`draw_origins` draws the forecast origins
that every setup shares and :func:`window_indices` cuts the windows before them;
:func:`standardisation` is the one transform of a series under which windows are scored,
and :func:`max_cross_correlation` the past/future similarity of a window (figure 5).
"""
from dataclasses import dataclass, field

import numpy as np

from ..admd import constant_channels
from ..augmentation import history_length
from ..config import SAMPLES_PER_WAVE

#: The paper's full-factorial levels.
DEFAULT_NIW = (1, 2, 4, 8)
DEFAULT_NOW = (1, 2, 4)
DEFAULT_NDE = (0, 1, 2, 3, 4)
DEFAULT_NTS = (0, 2, 4, 8, 16)
#: Random windows per series (the paper's 1001).
DEFAULT_SAMPLES = 1001
#: Shifts of the pure-delay (Hankel) DMD baseline: half an encounter wave.
DEFAULT_HANKEL_SHIFTS = 16
#: Metric names in the order of the stored arrays.
METRICS = ('nrmse', 'r', 'aam', 'nammae')
#: Waves of history before every origin for the methods that use a long past (auto, VAR,
#: AR, window mean); the origins are drawn with this past for every method.
DEFAULT_HISTORY_WAVES = 64
#: Every method of the study: the ADMD grid, its baselines, the auto forecaster and the
#: linear limit (not causal).
ALL_METHODS = ('admd', 'hankel', 'persistence', 'periodic_persistence', 'channel_ar', 'var',
               'window_mean', 'auto', 'limit')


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
    methods : tuple of str
        Methods to score (subset of :data:`ALL_METHODS`, default all); the drawn origins
        do not depend on it.
    history_waves : int
        Waves of past the long-history methods see (:data:`DEFAULT_HISTORY_WAVES`); a series
        too short for it and ``samples`` windows gets the longest whole number of waves
        that fits (:func:`ship_dmd_forecast.evaluation.methods.history_waves`).
    paper_setup : tuple of int or None
        The paper's (configured) fixed setup (NIW, NDE, NTS) that ``auto`` is tested
        against, if it is a cell of the design.

    """

    niw: tuple = DEFAULT_NIW
    now: tuple = DEFAULT_NOW
    nde: tuple = DEFAULT_NDE
    nts: tuple = DEFAULT_NTS
    samples: int = DEFAULT_SAMPLES
    seed: int = 0
    samples_per_wave: int = SAMPLES_PER_WAVE
    hankel_shifts: int = DEFAULT_HANKEL_SHIFTS
    stabilize: bool = True
    methods: tuple = ALL_METHODS
    history_waves: int = DEFAULT_HISTORY_WAVES
    paper_setup: tuple = None

    def __post_init__(self):
        """Normalise the levels to sorted unique tuples and validate them."""
        methods = (self.methods,) if isinstance(self.methods, str) else tuple(self.methods)
        unknown = sorted(set(methods) - set(ALL_METHODS))
        if unknown or not methods:
            raise ValueError(f'methods must be a non-empty subset of {list(ALL_METHODS)}, '
                             f'got {list(methods)}')
        object.__setattr__(self, 'methods', tuple(m for m in ALL_METHODS if m in methods))
        if isinstance(self.history_waves, bool) or int(self.history_waves) < 1:
            raise ValueError(f'history_waves must be a positive integer, got '
                             f'{self.history_waves!r}')
        object.__setattr__(self, 'history_waves', int(self.history_waves))
        if self.paper_setup is not None:
            object.__setattr__(self, 'paper_setup', tuple(int(v) for v in self.paper_setup))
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
                'hankel_shifts': self.hankel_shifts, 'stabilize': self.stabilize,
                'methods': list(self.methods), 'history_waves': self.history_waves,
                'paper_setup': None if self.paper_setup is None else list(self.paper_setup)}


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


def window_indices(origins, length):
    """Return the grid indices (B, length) of the ``length`` samples before each origin."""
    return origins[:, None] + np.arange(-length, 0)[None, :]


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
        Per-variable mean and standard deviation (physical units); a variable that the
        core treats as constant (:func:`ship_dmd_forecast.admd.constant_channels`) keeps
        scale 1.

    """
    mean = values.mean(axis=0)
    scale = values.std(axis=0)
    return mean, np.where(constant_channels(values), 1.0, scale)
