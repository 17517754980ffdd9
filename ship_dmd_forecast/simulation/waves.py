# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
Linear (Airy) wave fields: regular waves and long- or short-crested JONSWAP irregular seas.

Conventions
-----------
REP 103 earth frame, z up, still free surface at ``z = 0``. A wave heading ``b`` [rad] is
the direction the waves travel *to*, measured counter-clockwise from the earth x axis.
Every component ``i`` has the phase

    theta_i(t, x, y) = k_i (x cos b + y sin b) - omega_i t + eps_i

and contributes ``a_i cos(theta_i)`` to the elevation (in a short-crested sea each component
has its own direction ``b_i`` in place of ``b``), so a simulator obtains the wave at a
body's actual position (never through the encounter frequency alone). Linear (Airy) wave
kinematics follow e.g. Newman (1977), *Marine Hydrodynamics*, MIT Press, and
DNV-RP-C205 (2010), *Environmental conditions and environmental loads*, sect. 3.2.

The JONSWAP spectrum is the DNV-RP-C205 (2010) sect. 3.5.5 form with the normalising
factor ``A_gamma = 1 - 0.287 ln(gamma)`` and the peak-width parameter 0.07 below and 0.09
above the peak frequency.

Short-crested seas use the cos-2s directional spreading of Longuet-Higgins, Cartwright &
Smith (1963, *Ocean Wave Spectra*, Prentice-Hall, pp. 111-136),
``D(b) = G(s) cos^(2s)((b - b0) / 2)`` on ``|b - b0| <= pi``, and the single-summation
method: every frequency component gets one direction drawn from ``D`` (e.g. Goda 2010,
*Random Seas and Design of Maritime Structures*, 3rd ed., sect. 2.3 and 11.2), so the field
is ergodic and no two components share a frequency. Goda gives ``s = 10`` (``s_max`` of
Mitsuyasu's spreading) for wind waves and 25 to 75 for swell.

"""
import math

import numpy as np

G_STANDARD = 9.80665
"""Standard gravity [m/s^2]."""

_CHUNK_ELEMENTS = 2 ** 21


def _dispersion_k(omega, depth, g):
    """
    Solve the linear dispersion relation ``omega^2 = g k tanh(k h)`` for ``k``.

    Parameters
    ----------
    omega : ndarray
        Angular frequencies [rad/s], positive.
    depth : float
        Water depth [m]; ``inf`` for deep water.
    g : float
        Gravity [m/s^2].

    Returns
    -------
    ndarray
        Wave numbers [rad/m].

    """
    omega = np.asarray(omega, dtype=float)
    k_deep = omega ** 2 / g
    if math.isinf(depth):
        return k_deep
    # Newton iteration on f(k) = g k tanh(k h) - omega^2, started from the larger of the
    # deep-water and shallow-water (omega / sqrt(g h)) estimates (f is convex in k).
    k = np.maximum(k_deep, omega / math.sqrt(g * depth))
    for _ in range(50):
        th = np.tanh(k * depth)
        f = g * k * th - omega ** 2
        df = g * th + g * k * depth * (1.0 - th ** 2)
        step = f / df
        k = k - step
        if np.all(np.abs(step) <= 1e-14 * np.abs(k)):
            break
    return k


class _LinearWaveField:
    """
    Superposition of long-crested linear components sharing one heading.

    Parameters
    ----------
    amplitudes : array_like
        Component amplitudes [m].
    omegas : array_like
        Component angular frequencies [rad/s] (absolute, earth-fixed).
    phases : array_like
        Component phases ``eps_i`` [rad].
    heading_rad : float
        Direction of travel [rad], counter-clockwise from the earth x axis (the principal
        direction of a short-crested sea).
    depth : float
        Water depth [m] (``inf`` for deep water).
    g : float
        Gravity [m/s^2].
    directions_rad : array_like, optional
        Per-component directions of travel [rad] (short-crested sea); default
        ``heading_rad`` for all.

    """

    def __init__(self, amplitudes, omegas, phases, heading_rad, depth=math.inf,
                 g=G_STANDARD, directions_rad=None):
        """Check the components and precompute wave numbers."""
        self.amplitudes = np.atleast_1d(np.asarray(amplitudes, dtype=float)).copy()
        self.omegas = np.atleast_1d(np.asarray(omegas, dtype=float)).copy()
        self.phases = np.atleast_1d(np.asarray(phases, dtype=float)).copy()
        n = self.amplitudes.size
        if self.omegas.size != n or self.phases.size != n:
            raise ValueError('amplitudes, omegas and phases must have the same length')
        if n == 0:
            raise ValueError('a wave field needs at least one component')
        if not (np.all(np.isfinite(self.amplitudes)) and np.all(self.amplitudes >= 0.0)):
            raise ValueError('amplitudes must be finite and non-negative')
        if not (np.all(np.isfinite(self.omegas)) and np.all(self.omegas > 0.0)):
            raise ValueError('omegas must be finite and positive')
        if not math.isfinite(heading_rad):
            raise ValueError('heading_rad must be finite')
        if not (depth > 0.0):
            raise ValueError('depth must be positive (inf for deep water)')
        if not (g > 0.0 and math.isfinite(g)):
            raise ValueError('g must be positive and finite')
        self.heading = float(heading_rad)
        if directions_rad is None:
            self.directions = np.full(n, self.heading)
        else:
            self.directions = np.atleast_1d(np.asarray(directions_rad, dtype=float)).copy()
            if self.directions.size != n or not np.all(np.isfinite(self.directions)):
                raise ValueError('directions_rad must be finite, one per component')
        self.depth = float(depth)
        self.g = float(g)
        self.wavenumbers = _dispersion_k(self.omegas, self.depth, self.g)
        self.kx = self.wavenumbers * np.cos(self.directions)
        self.ky = self.wavenumbers * np.sin(self.directions)

    @property
    def n_components(self):
        """int: Number of components."""
        return self.amplitudes.size

    def phase(self, t, x, y):
        """
        Component phases ``theta_i`` [rad] at the given times and positions.

        Parameters
        ----------
        t, x, y : array_like
            Time [s] and earth position [m]; broadcast together to shape ``S``.

        Returns
        -------
        ndarray, shape S + (n_components,)
            Phases [rad].

        """
        t, x, y = (np.asarray(a, dtype=float)[..., None] for a in (t, x, y))
        return self.kx * x + self.ky * y - self.omegas * t + self.phases

    def _depth_factors(self, z):
        """Return the horizontal and vertical velocity depth factors at ``z`` [m] (``z<=0``)."""
        kz = self.wavenumbers * z
        if math.isinf(self.depth):
            f = np.exp(kz)
            return f, f
        kh = self.wavenumbers * self.depth
        # cosh(k(z+h))/sinh(kh) and sinh(k(z+h))/sinh(kh), written with exponentials that
        # cannot overflow for large kh.
        e1 = np.exp(kz)
        e2 = np.exp(-2.0 * kh - kz)
        den = 1.0 - np.exp(-2.0 * kh)
        return (e1 + e2) / den, (e1 - e2) / den

    def _evaluate(self, func, shape_arrays):
        """Apply ``func`` over broadcast inputs in chunks to bound memory use."""
        arrays = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in shape_arrays))
        shape = arrays[0].shape
        flat = [a.reshape(-1) for a in arrays]
        m = flat[0].size
        chunk = max(1, _CHUNK_ELEMENTS // self.n_components)
        if m <= chunk:
            outs = func(*flat)
        else:
            parts = [func(*(a[i:i + chunk] for a in flat)) for i in range(0, m, chunk)]
            outs = tuple(np.concatenate([p[j] for p in parts]) for j in range(len(parts[0])))
        return tuple(o.reshape(shape) for o in outs)

    def elevation(self, t, x, y):
        """
        Free-surface elevation [m].

        Parameters
        ----------
        t, x, y : array_like
            Time [s] and earth position [m]; broadcast together.

        Returns
        -------
        ndarray or float
            Elevation ``sum_i a_i cos(theta_i)`` [m] with the broadcast shape.

        """
        def f(tt, xx, yy):
            return (np.cos(self.phase(tt, xx, yy)) @ self.amplitudes,)
        out = self._evaluate(f, (t, x, y))[0]
        return out[()] if out.ndim == 0 else out

    def slope(self, t, x, y):
        """
        Free-surface slopes ``(d eta/dx, d eta/dy)`` [-].

        Parameters
        ----------
        t, x, y : array_like
            Time [s] and earth position [m]; broadcast together.

        Returns
        -------
        tuple of ndarray
            Slopes along earth x and y [-].

        """
        def f(tt, xx, yy):
            s = np.sin(self.phase(tt, xx, yy))
            return (-(s @ (self.amplitudes * self.kx)), -(s @ (self.amplitudes * self.ky)))
        out = self._evaluate(f, (t, x, y))
        return tuple(o[()] if o.ndim == 0 else o for o in out)

    def orbital_velocity(self, t, x, y, z):
        """
        Fluid particle velocity of the undisturbed linear wave [m/s].

        Parameters
        ----------
        t, x, y, z : array_like
            Time [s] and earth position [m], ``z <= 0`` (z up, still surface at 0; for
            finite depth ``z >= -depth``). Broadcast together.

        Returns
        -------
        tuple of ndarray
            ``(u_x, u_y, u_z)`` [m/s] in the earth frame.

        Raises
        ------
        ValueError
            If any ``z`` is above the still surface or below the sea bed.

        """
        z_arr = np.asarray(z, dtype=float)
        if np.any(z_arr > 0.0) or np.any(z_arr < -self.depth):
            raise ValueError('z must lie between the sea bed and the still surface (z <= 0)')
        aw = self.amplitudes * self.omegas
        cb, sb = np.cos(self.directions), np.sin(self.directions)

        def f(tt, xx, yy, zz):
            th = self.phase(tt, xx, yy)
            fh, fv = self._depth_factors(zz[:, None])
            uh = aw * fh * np.cos(th)
            uz = np.sum(aw * fv * np.sin(th), axis=-1)
            return np.sum(uh * cb, axis=-1), np.sum(uh * sb, axis=-1), uz
        out = self._evaluate(f, (t, x, y, z_arr))
        return tuple(o[()] if o.ndim == 0 else o for o in out)

    def significant_height(self):
        """
        Spectral significant wave height ``4 sqrt(m0)`` [m] of the component set.

        Returns
        -------
        float
            ``4 sqrt(sum a_i^2 / 2)`` [m].

        """
        return 4.0 * math.sqrt(0.5 * float(np.sum(self.amplitudes ** 2)))


class RegularWave(_LinearWaveField):
    """
    A single linear (Airy) wave.

    Parameters
    ----------
    height_m : float
        Wave height, crest to trough [m] (amplitude ``height_m / 2``).
    omega_rad_s : float
        Angular frequency [rad/s].
    heading_rad : float
        Direction of travel [rad], counter-clockwise from the earth x axis.
    depth : float, optional
        Water depth [m]; ``inf`` (default) for deep water.
    g : float, optional
        Gravity [m/s^2].
    phase_rad : float, optional
        Phase ``eps`` [rad]; the elevation is ``H/2 cos(k (x cos b + y sin b) - omega t + eps)``.

    Attributes
    ----------
    k : float
        Wave number [rad/m] from ``omega^2 = g k tanh(k h)``.
    omega : float
        Angular frequency [rad/s].
    heading : float
        Direction of travel [rad].
    amplitude : float
        Amplitude [m].
    length : float
        Wave length ``2 pi / k`` [m].

    """

    def __init__(self, height_m, omega_rad_s, heading_rad, depth=math.inf, g=G_STANDARD,
                 phase_rad=0.0):
        """Check the inputs and solve the dispersion relation."""
        if not (math.isfinite(height_m) and height_m >= 0.0):
            raise ValueError('height_m must be finite and non-negative')
        if not (math.isfinite(omega_rad_s) and omega_rad_s > 0.0):
            raise ValueError('omega_rad_s must be finite and positive')
        super().__init__([0.5 * height_m], [omega_rad_s], [phase_rad], heading_rad,
                         depth=depth, g=g)
        self.height = float(height_m)
        self.amplitude = 0.5 * self.height
        self.omega = float(omega_rad_s)
        self.k = float(self.wavenumbers[0])
        self.length = 2.0 * math.pi / self.k

    @classmethod
    def from_length(cls, height_m, length_m, heading_rad, depth=math.inf, g=G_STANDARD,
                    phase_rad=0.0):
        """
        Build a regular wave from its length.

        Parameters
        ----------
        height_m : float
            Wave height [m].
        length_m : float
            Wave length [m].
        heading_rad : float
            Direction of travel [rad].
        depth : float, optional
            Water depth [m].
        g : float, optional
            Gravity [m/s^2].
        phase_rad : float, optional
            Phase [rad].

        Returns
        -------
        RegularWave
            Wave with ``omega = sqrt(g k tanh(k h))``, ``k = 2 pi / length_m``.

        """
        if not (math.isfinite(length_m) and length_m > 0.0):
            raise ValueError('length_m must be finite and positive')
        k = 2.0 * math.pi / length_m
        kh = k * depth
        omega = math.sqrt(g * k * (1.0 if math.isinf(kh) else math.tanh(kh)))
        return cls(height_m, omega, heading_rad, depth=depth, g=g, phase_rad=phase_rad)

    @property
    def period(self):
        """float: Wave period ``2 pi / omega`` [s]."""
        return 2.0 * math.pi / self.omega


class IrregularWave(_LinearWaveField):
    """
    Long-crested irregular sea as a sum of linear components (see module docstring).

    Parameters
    ----------
    amplitudes, omegas, phases : array_like
        Component amplitudes [m], angular frequencies [rad/s] and phases [rad].
    heading_rad : float
        Direction of travel [rad].
    depth : float, optional
        Water depth [m].
    g : float, optional
        Gravity [m/s^2].
    metadata : dict, optional
        Description of how the components were drawn (spectrum, seed, ...).
    directions_rad : array_like, optional
        Per-component directions [rad] of a short-crested sea.

    """

    def __init__(self, amplitudes, omegas, phases, heading_rad, depth=math.inf,
                 g=G_STANDARD, metadata=None, directions_rad=None):
        """Store the components and their drawing description."""
        super().__init__(amplitudes, omegas, phases, heading_rad, depth=depth, g=g,
                         directions_rad=directions_rad)
        self.metadata = dict(metadata or {})


def jonswap_spectrum(omega, hs, tp, gamma=3.3):
    """
    JONSWAP wave spectrum ``S(omega)`` [m^2 s/rad] in the DNV-RP-C205 (2010) form.

    ``S = A_gamma * 5/16 Hs^2 wp^4 w^-5 exp(-5/4 (w/wp)^-4) * gamma^exp(-(w-wp)^2 /
    (2 sigma^2 wp^2))`` with ``A_gamma = 1 - 0.287 ln(gamma)``, ``sigma = 0.07`` for
    ``w <= wp`` and ``0.09`` above (DNV-RP-C205, 2010, sect. 3.5.5). The normalising factor
    is approximate; :func:`jonswap_wave` rescales to the exact Hs.

    Parameters
    ----------
    omega : array_like
        Angular frequency [rad/s]; non-positive values give 0.
    hs : float
        Significant wave height [m].
    tp : float
        Peak period [s].
    gamma : float, optional
        Peak-enhancement factor [-] (DNV-RP-C205 recommends 1 to 7).

    Returns
    -------
    ndarray or float
        Spectral density [m^2 s/rad].

    """
    if not (hs > 0.0 and tp > 0.0 and gamma >= 1.0):
        raise ValueError('need hs > 0, tp > 0 and gamma >= 1')
    w = np.asarray(omega, dtype=float)
    wp = 2.0 * math.pi / tp
    out = np.zeros_like(w)
    pos = w > 0.0
    wpos = w[pos]
    sigma = np.where(wpos <= wp, 0.07, 0.09)
    a_gamma = 1.0 - 0.287 * math.log(gamma)
    s_pm = 5.0 / 16.0 * hs ** 2 * wp ** 4 * wpos ** -5.0 * np.exp(-1.25 * (wpos / wp) ** -4.0)
    peak = gamma ** np.exp(-0.5 * ((wpos - wp) / (sigma * wp)) ** 2)
    out[pos] = a_gamma * s_pm * peak
    return out[()] if out.ndim == 0 else out


def spreading_cos2s(angle, s):
    """
    Evaluate the cos-2s directional spreading ``D`` [1/rad] (Longuet-Higgins et al. 1963).

    Parameters
    ----------
    angle : array_like
        Direction relative to the principal direction [rad], in ``[-pi, pi]``.
    s : float
        Spreading parameter [-], positive (larger is narrower).

    Returns
    -------
    ndarray or float
        ``G(s) cos^(2s)(angle / 2)`` with ``G(s) = Gamma(s + 1) / (2 sqrt(pi)
        Gamma(s + 1/2))``, so that ``D`` integrates to one over ``[-pi, pi]``.

    """
    from scipy.special import gammaln
    a = np.asarray(angle, dtype=float)
    g_s = math.exp(gammaln(s + 1.0) - gammaln(s + 0.5)) / (2.0 * math.sqrt(math.pi))
    out = np.where(np.abs(a) <= math.pi, g_s * np.abs(np.cos(0.5 * a)) ** (2.0 * s), 0.0)
    return out[()] if out.ndim == 0 else out


def jonswap_wave(hs_m, tp_s, gamma, heading_rad, seed, n_components=256, omega_min=None,
                 omega_max=None, depth=math.inf, g=G_STANDARD, spreading_s=None):
    """
    Draw a long-crested or (with ``spreading_s``) short-crested JONSWAP sea.

    The band ``[omega_min, omega_max]`` is cut into ``n_components`` equal bins; each
    component's frequency is drawn uniformly inside its bin (so the record does not repeat
    with the bin width's period), its phase uniformly in ``[0, 2 pi)``, and its amplitude is
    ``sqrt(2 S(omega_i) d_omega)``. The amplitudes are finally rescaled so that
    ``4 sqrt(sum a_i^2 / 2) = hs_m`` exactly (compensating the truncation of the band and the
    approximate JONSWAP normalisation). With ``spreading_s`` every component then gets one
    direction drawn from the cos-2s spreading by inverse transform sampling (the long-crested
    draws come first, so a short-crested sea shares frequencies, phases and amplitudes with
    the long-crested sea of the same seed).

    Parameters
    ----------
    hs_m : float
        Significant wave height [m].
    tp_s : float
        Peak period [s].
    gamma : float
        Peak-enhancement factor [-].
    heading_rad : float
        Direction of travel [rad], counter-clockwise from the earth x axis.
    seed : int
        Seed of :func:`numpy.random.default_rng`.
    n_components : int, optional
        Number of components.
    omega_min, omega_max : float, optional
        Band limits [rad/s]; defaults ``0.5 wp`` and ``4 wp`` (``wp = 2 pi / tp_s``), which
        hold more than 99.9 % of the JONSWAP variance for gamma 1 to 7.
    depth : float, optional
        Water depth [m].
    g : float, optional
        Gravity [m/s^2].
    spreading_s : float, optional
        Spreading parameter ``s`` of :func:`spreading_cos2s`; ``None`` for a long-crested
        sea.

    Returns
    -------
    IrregularWave
        The component set, with its drawing parameters in ``metadata``.

    """
    if not (math.isfinite(hs_m) and hs_m > 0.0):
        raise ValueError('hs_m must be positive')
    if not (math.isfinite(tp_s) and tp_s > 0.0):
        raise ValueError('tp_s must be positive')
    if not (math.isfinite(gamma) and gamma >= 1.0):
        raise ValueError('gamma must be >= 1')
    n_components = int(n_components)
    if n_components < 1:
        raise ValueError('n_components must be >= 1')
    wp = 2.0 * math.pi / tp_s
    w_lo = 0.5 * wp if omega_min is None else float(omega_min)
    w_hi = 4.0 * wp if omega_max is None else float(omega_max)
    if not (0.0 < w_lo < w_hi and math.isfinite(w_hi)):
        raise ValueError('need 0 < omega_min < omega_max')
    rng = np.random.default_rng(seed)
    dw = (w_hi - w_lo) / n_components
    edges = w_lo + dw * np.arange(n_components)
    omegas = edges + dw * rng.random(n_components)
    phases = 2.0 * math.pi * rng.random(n_components)
    amps = np.sqrt(2.0 * jonswap_spectrum(omegas, hs_m, tp_s, gamma) * dw)
    m0 = 0.5 * float(np.sum(amps ** 2))
    if m0 <= 0.0:
        raise ValueError('the band holds no spectral energy; widen omega_min/omega_max')
    amps *= hs_m / (4.0 * math.sqrt(m0))
    meta = {'spectrum': 'JONSWAP (DNV-RP-C205 2010, 3.5.5)', 'hs_m': float(hs_m),
            'tp_s': float(tp_s), 'gamma': float(gamma), 'seed': seed,
            'n_components': n_components, 'omega_min': w_lo, 'omega_max': w_hi}
    directions = None
    if spreading_s is not None:
        if not (math.isfinite(spreading_s) and spreading_s > 0.0):
            raise ValueError('spreading_s must be positive')
        grid = np.linspace(-math.pi, math.pi, 4001)
        cdf = np.concatenate([[0.0], np.cumsum(0.5 * (spreading_cos2s(grid[1:], spreading_s)
                                                      + spreading_cos2s(grid[:-1],
                                                                        spreading_s))
                                               * np.diff(grid))])
        cdf /= cdf[-1]
        directions = heading_rad + np.interp(rng.random(n_components), cdf, grid)
        meta.update(spreading='cos-2s (Longuet-Higgins et al. 1963), single summation',
                    spreading_s=float(spreading_s))
    return IrregularWave(amps, omegas, phases, heading_rad, depth=depth, g=g, metadata=meta,
                         directions_rad=directions)


def encounter_frequency(omega, speed, relative_heading, depth=math.inf, g=G_STANDARD):
    """
    Encounter frequency ``omega_e = omega - k U cos(mu)`` [rad/s].

    Parameters
    ----------
    omega : array_like
        Absolute wave frequency [rad/s].
    speed : float or array_like
        Ship speed over ground [m/s].
    relative_heading : float or array_like
        Angle ``mu`` [rad] between the wave direction of travel and the ship's velocity
        (0 = following seas, pi = head seas).
    depth : float, optional
        Water depth [m] (deep water by default, ``k = omega^2 / g``).
    g : float, optional
        Gravity [m/s^2].

    Returns
    -------
    ndarray or float
        Signed encounter frequency [rad/s]; negative for waves that overtake the ship.

    """
    w = np.asarray(omega, dtype=float)
    k = _dispersion_k(np.abs(w), float(depth), float(g))
    out = w - k * np.asarray(speed, dtype=float) * np.cos(relative_heading)
    return out[()] if np.ndim(out) == 0 else out
