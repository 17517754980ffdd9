# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
Active heave compensation of a deck point: a linear MPC solved with OSQP.

:class:`HeaveCompensator` moves an actuator (a gangway or crane-tip cylinder) so that the
point's vertical motion plus the actuator's position, the *residual*, stays small. Each
:meth:`HeaveCompensator.step` takes the measured point motion, optionally a preview (the
forecast point motion at ``dt, 2 dt, ..., horizon_s`` ahead) and its band, and returns the
actuator command (position, velocity, acceleration) for the next ``dt``.

Decisions (details in docs/control.md):

- Actuator model: position and velocity states with a piecewise-constant acceleration
  input (a triple integrator whose jerk is not limited), plus an optional first-order lag
  from the commanded to the actual position. The QP is built once (P and A sparse); a step
  updates q and the bounds and warm-starts from the last solution. OSQP sees it in units of
  the limits (positions / S, velocities / V, accelerations / A, cost / S^2), so its
  tolerances are fractions of the limits and a Froude-scaled model gets the full-scale
  solution (with tolerances in metres a 1:85 model's perfect preview lost to no preview;
  docs/control.md, section 3).
- Limits are hard: they bound every step of the QP, and the returned acceleration is then
  projected onto the interval that keeps the next state inside the stroke, the velocity
  limit and the braking envelope (``|p + v|v|/(2A) + v dt/2| <= S``), which is invariant;
  a solver failure returns the braking command of that interval and is counted.
- No preview: the point motion is predicted from the (delayed) measurements alone,
  extrapolated with a decaying velocity (``'extrapolate'``, the default) or held
  (``'hold'``).
- Band: each lead's preview is blended with the no-preview prediction, with the weight that
  minimises the mean square error of the blend given both predictions' error moments,
  scored online against the measurements as they arrive (causal). Today's band, relative
  to the band's usual width, scales the preview's error, so a band wider than usual hands
  that lead to the no-preview prediction.
"""
import math

import numpy as np
import osqp
import scipy.sparse as sparse

#: Half-width of a 90 % band of a normal variable, in standard deviations.
Z90 = 1.6448536269514722

#: No-preview models of the point motion.
NO_PREVIEW_MODELS = ('extrapolate', 'hold')

#: OSQP settings (tolerances as fractions of the limits, the QP being solved in their units;
#: the limits do not rest on them, see the module notes).
SOLVER_SETTINGS = {'eps_abs': 1e-3, 'eps_rel': 1e-3, 'max_iter': 4000, 'polishing': False,
                   'verbose': False, 'warm_starting': True, 'check_termination': 10}

_ACCEPTED = ('solved', 'solved inaccurate')


def node_steps(steps, fine_steps, max_nodes):
    """
    Return the QP's node steps in units of dt: ``fine_steps`` ones, then a coarser multiple.

    The steps sum to at least ``steps`` (the last node may reach past the horizon; its lead
    is clamped to the horizon's last preview value).
    """
    fine = min(steps, fine_steps)
    rest = steps - fine
    if rest == 0:
        return np.ones(fine, dtype=int)
    coarse = max(1, -(-rest // max(1, max_nodes - fine)))
    return np.concatenate([np.ones(fine, dtype=int), np.full(-(-rest // coarse), coarse)])


def _positive(name, value, allow_zero=False):
    value = float(value)
    if not math.isfinite(value) or value < 0.0 or (value == 0.0 and not allow_zero):
        raise ValueError(f'{name} must be a finite {"non-negative" if allow_zero else "positive"}'
                         f' number, got {value!r}')
    return value


class HeaveCompensator:
    """
    Linear MPC of a heave-compensating actuator at a deck point, solved with OSQP.

    Parameters
    ----------
    dt : float
        Control step [s].
    horizon_s : float
        Prediction horizon [s]; ``N = round(horizon_s / dt)`` steps (at least 2).
    stroke : float
        Position limit S [m]: ``|position| <= S``.
    velocity : float
        Velocity limit V [m/s].
    acceleration : float
        Acceleration limit A [m/s^2].
    latency_s : float, optional
        Age of each measurement when it reaches :meth:`step` [s]; the no-preview model
        predicts over it. A preview is taken as given at the leads from now.
    actuator_lag_s : float, optional
        Time constant [s] of a first-order lag from the commanded to the actual position,
        ``y[k+1] = e y[k] + (1 - e) p[k+1]``, ``e = exp(-dt / lag)``; the residual is
        ``z + y``. 0: no lag.
    no_preview : {'extrapolate', 'hold'}, optional
        Point motion predicted without a preview (and by the band blend):
        ``z + w tau (1 - exp(-lead / tau))`` with ``w`` the measured velocity (backward
        difference) and ``tau = extrapolation_s``, lead counted from the measurement; or
        the last measurement held.
    extrapolation_s : float, optional
        Decay time of the extrapolated velocity [s].
    error_memory_s : float, optional
        Time constant [s] of the online error moments of the band blend (exponential
        forgetting once that many steps are scored); default ``10 horizon_s``.
    effort : float, optional
        Weight of the effort terms, ``effort S^2 sum((a/A)^2 + (da/A)^2 + (v/V)^2)``
        against the residual's ``sum((z + y)^2)`` [m^2].
    fine_steps, max_nodes : int, optional
        The QP's time grid: ``fine_steps`` steps of ``dt``, then equal steps of a multiple
        of ``dt`` so that the grid has at most ``max_nodes`` nodes (the residual of each
        node weighted by its step). Only the first step is executed.
    solver_settings : dict, optional
        OSQP settings overriding :data:`SOLVER_SETTINGS`.

    Attributes
    ----------
    counters : dict of str to int
        ``steps``, ``solver_failures`` (safe command returned), ``inaccurate`` (OSQP
        solved inaccurate, used), ``projected`` (acceleration moved by more than 1e-3 A
        onto the safe interval), ``clipped`` (final guard acted; should stay 0).
    weights : ndarray or None
        The band blend's weight of the preview at the QP's nodes in the last step (None
        without a band).

    Notes
    -----
    How ``lower`` and ``upper`` are used: to blend the preview with the no-preview
    prediction, lead by lead (no constraint tightening: the limits are the actuator's and
    stay hard). At the QP's node leads ``L`` the compensator scores, as each measurement
    arrives, the predictions it made ``L`` steps (plus the latency) earlier: the no-preview
    error ``e_n`` always, and where a band was given the preview's error ``e_f`` and the
    band's standard deviation ``s = (upper - lower) / (2 Z90)``. Running means (then
    exponentially forgetting, ``error_memory_s``) give ``E[e_n^2]``, ``E[e_f^2]``,
    ``E[s^2]`` and ``E[e_n e_f]``; the last three start from a calibrated band
    (``E[e_f^2] = E[s^2]``) uncorrelated with ``e_n``, worth one horizon of samples. With
    today's band ``s``, the preview's error variance is ``E[e_f^2] s^2 / E[s^2]`` (the
    measured error, scaled by how much wider or narrower this band is than usual) and its
    covariance with the no-preview error ``rho sqrt(var_n var_f)``, ``rho`` the measured
    correlation. The prediction is ``no-preview + w (preview - no-preview)`` with the
    minimum-variance ``w = (var_n - cov) / (var_n + var_f - 2 cov)``, clipped to [0, 1].
    So a lead where the preview has been the better prediction keeps it, unless today's
    band is much wider than usual; an infinite band (no forecast at that lead) drops it.
    Before the no-preview prediction has been scored at a lead, the preview is used as
    given there.

    Raises
    ------
    ValueError
        If a parameter is not finite and positive (non-negative for latency, lag, effort).

    """

    def __init__(self, dt, horizon_s, stroke, velocity, acceleration, latency_s=0.0,
                 actuator_lag_s=0.0, no_preview='extrapolate', extrapolation_s=1.0,
                 error_memory_s=None, effort=1e-3, fine_steps=20, max_nodes=60,
                 solver_settings=None):
        """Check the parameters and build the QP once."""
        self.dt = _positive('dt', dt)
        self.horizon_s = _positive('horizon_s', horizon_s)
        self.stroke = _positive('stroke', stroke)
        self.velocity = _positive('velocity', velocity)
        self.acceleration = _positive('acceleration', acceleration)
        self.latency_s = _positive('latency_s', latency_s, allow_zero=True)
        self.actuator_lag_s = _positive('actuator_lag_s', actuator_lag_s, allow_zero=True)
        self.extrapolation_s = _positive('extrapolation_s', extrapolation_s)
        self.effort = _positive('effort', effort, allow_zero=True)
        if no_preview not in NO_PREVIEW_MODELS:
            raise ValueError(f'no_preview must be one of {NO_PREVIEW_MODELS}, got {no_preview!r}')
        self.no_preview = no_preview
        self.steps = int(round(self.horizon_s / self.dt))
        if self.steps < 2:
            raise ValueError(f'horizon_s must hold at least 2 steps of dt, got {horizon_s!r}')
        self.error_memory_s = (10.0 * self.horizon_s if error_memory_s is None
                               else _positive('error_memory_s', error_memory_s))
        self.leads_s = self.dt * np.arange(1, self.steps + 1)
        if int(fine_steps) < 1 or int(max_nodes) < 2:
            raise ValueError(f'fine_steps >= 1 and max_nodes >= 2 needed, got {fine_steps}, '
                             f'{max_nodes}')
        self.node_steps = node_steps(self.steps, int(fine_steps), int(max_nodes))
        self.nodes = len(self.node_steps)
        # lead index of each node into the preview
        self._node_index = np.minimum(np.cumsum(self.node_steps), self.steps) - 1
        self.settings = dict(SOLVER_SETTINGS, **(solver_settings or {}))
        self.counters = {'steps': 0, 'solver_failures': 0, 'inaccurate': 0, 'projected': 0,
                         'clipped': 0}
        self._lag = math.exp(-self.dt / self.actuator_lag_s) if self.actuator_lag_s else None
        self._build()
        self.reset()

    # -- the QP ----------------------------------------------------------------------------
    def _build(self):
        """Build P, A, the constant bounds and the OSQP workspace (variables: a, p, v[, y])."""
        n, steps = self.nodes, self.node_steps
        h = self.dt * steps                              # node step lengths [s]
        eye, zero = sparse.identity(n, format='csc'), sparse.csc_matrix((n, n))
        shift = sparse.eye(n, k=-1, format='csc')        # row k picks entry k - 1
        diag = sparse.diags
        blocks = 4 if self._lag is not None else 3
        self._slices = [slice(i * n, (i + 1) * n) for i in range(blocks)]
        # dynamics rows: p[k+1] = p[k] + h v[k] + h^2/2 a[k]; v[k+1] = v[k] + h a[k]
        rows = [[diag(-0.5 * h * h), eye - shift, -diag(h) @ shift],
                [diag(-h), zero, eye - shift]]
        if self._lag is not None:
            # y[k+1] = e y[k] + (1 - e) p[k+1], e = exp(-h / lag)
            decay = np.exp(-h / self.actuator_lag_s)
            rows = [r + [zero] for r in rows]
            rows.append([zero, diag(decay - 1.0), zero, eye - diag(decay) @ shift])
            self._lag_first = decay[0]
        dynamics = sparse.bmat(rows, format='csc')
        bounds = sparse.block_diag([eye, eye, eye])
        if self._lag is not None:
            bounds = sparse.hstack([bounds, sparse.csc_matrix((3 * n, n))])
        self._A = sparse.vstack([dynamics, bounds], format='csc')
        self._dynamics_rows = dynamics.shape[0]
        limit = np.concatenate([np.full(n, self.acceleration), np.full(n, self.stroke),
                                np.full(n, self.velocity)])
        self._l = np.concatenate([np.zeros(self._dynamics_rows), -limit])
        self._u = np.concatenate([np.zeros(self._dynamics_rows), limit])
        # cost 1/2 x'Px + q'x: residual sum(h/dt (z + r)^2) on r = y (lag) or p, effort
        self._node_weight = steps.astype(float)
        weight = diag(self._node_weight)
        scale = self.effort * self.stroke ** 2
        difference = eye - shift
        effort_a = (scale / self.acceleration ** 2) * (weight + difference.T @ difference)
        effort_v = (scale / self.velocity ** 2) * weight
        blocks_p = [effort_a, weight if self._lag is None else zero, effort_v]
        if self._lag is not None:
            blocks_p.append(weight)
        self._P = (2.0 * sparse.block_diag(blocks_p, format='csc')).tocsc()
        self._q = np.zeros(self._A.shape[1])
        self._rate_weight = 2.0 * scale / self.acceleration ** 2
        # the solver sees the QP in units of the limits: x = D x', rows divided by their
        # limit, cost by S^2, so its tolerances are fractions of the limits at any scale
        # (columns a, p, v[, y]; rows: dynamics of p, v[, y], then the bounds of a, p, v)
        units = [self.acceleration, self.stroke, self.velocity, self.stroke][:blocks]
        self._column_scale = np.repeat(units, n)
        self._row_scale = 1.0 / np.repeat(units[1:] + units[:3], n)
        column, row = sparse.diags(self._column_scale), sparse.diags(self._row_scale)
        self._l, self._u = self._row_scale * self._l, self._row_scale * self._u
        self._solver = osqp.OSQP()
        self._solver.setup(sparse.triu(column @ self._P @ column / self.stroke ** 2,
                                       format='csc'),
                           self._q, (row @ self._A @ column).tocsc(), self._l, self._u,
                           **self.settings)

    @property
    def _residual_slice(self):
        return self._slices[-1] if self._lag is not None else self._slices[1]

    def reset(self, position=0.0, velocity=0.0):
        """
        Set the actuator state (the last command) and forget the measurements.

        Raises
        ------
        ValueError
            If the state is outside the limits' braking envelope.

        """
        position, velocity = float(position), float(velocity)
        if not (math.isfinite(position) and math.isfinite(velocity)
                and self._viable(position, velocity)):
            raise ValueError(f'state ({position}, {velocity}) is outside the limits')
        self.position, self.velocity_state, self.acceleration_state = position, velocity, 0.0
        self.actual_position = position
        self._measured = None          # (value, previous value) of the point motion [m]
        self.weights = None
        # the predictions at the node leads of the last steps, scored when their target
        # time is measured: no-preview, preview, band sd (NaN: none)
        rows = self.steps + int(round(self.latency_s / self.dt)) + 1
        self._made = np.full((3, rows, self.nodes), np.nan)
        self._made_count = 0
        # running moments at the node leads: E[e_n^2] (count 'n'); E[e_f^2], E[s^2],
        # E[e_n e_f] over the steps with a band (count 'f')
        self._moments = {k: np.zeros(self.nodes) for k in ('nn', 'n', 'ff', 'ss', 'nf', 'f')}

    # -- predictions -----------------------------------------------------------------------
    def predict_without_preview(self):
        """
        Return the no-preview prediction of the point motion at the leads [m].

        Raises
        ------
        ValueError
            Before the first measurement.

        """
        if self._measured is None:
            raise ValueError('no measurement yet')
        value, previous = self._measured
        if self.no_preview == 'hold' or previous is None:
            return np.full(self.steps, value)
        rate = (value - previous) / self.dt
        lead = self.leads_s + self.latency_s
        tau = self.extrapolation_s
        return value + rate * tau * (1.0 - np.exp(-lead / tau))

    def band_weights(self, sd):
        """
        Return the blend weight of the preview at the QP's nodes (class notes).

        Parameters
        ----------
        sd : ndarray, shape (nodes,)
            The band as a standard deviation at the node leads [m], ``(upper - lower) /
            (2 Z90)``; inf where there is no forecast.

        """
        m = self._moments
        var_n = np.where(m['n'] > 0, m['nn'], np.inf)
        scored = m['f'] > 0
        with np.errstate(invalid='ignore', over='ignore', divide='ignore'):
            # the measured mean square error, scaled by (today's band / its rms)^2
            var_f = np.where(scored, m['ff'] * sd * sd / np.maximum(m['ss'], 1e-300),
                             sd * sd)
            rho = np.where(scored, m['nf'] / np.sqrt(m['nn'] * m['ff']), 0.0)
            cov = np.clip(np.nan_to_num(rho), -1.0, 1.0) * np.sqrt(var_n * var_f)
            gap = var_n + var_f - 2.0 * cov
            weight = np.where(gap > 0.0, (var_n - cov) / gap, 1.0)
        weight = np.where(np.isinf(var_n), 1.0, weight)
        return np.clip(np.where(np.isinf(sd), 0.0, weight), 0.0, 1.0)

    def _score(self, z):
        """Score the predictions whose target time ``z`` measures; update the moments."""
        leads = self._node_index + 1 + int(round(self.latency_s / self.dt))
        made = self._made_count - leads               # the step each prediction was made
        rows = made % self._made.shape[1]
        no_preview, preview, sd = self._made[:, rows, np.arange(self.nodes)] * np.where(
            made >= 0, 1.0, np.nan)
        error_n, error_f = z - no_preview, z - preview
        m, memory = self._moments, self.error_memory_s / self.dt
        seen = np.isfinite(error_n)
        m['n'] += seen
        alpha = np.where(seen, 1.0 / np.minimum(np.maximum(m['n'], 1.0), memory), 0.0)
        m['nn'] += alpha * (np.nan_to_num(error_n * error_n) - m['nn'])
        banded = seen & np.isfinite(error_f) & np.isfinite(sd)
        first = banded & (m['f'] == 0)
        # prior: one horizon of samples of a calibrated band, uncorrelated with e_n
        m['ss'] = np.where(first, sd * sd, m['ss'])
        m['ff'] = np.where(first, sd * sd, m['ff'])
        m['f'] += np.where(first, self.steps, 0) + banded
        alpha = np.where(banded, 1.0 / np.minimum(np.maximum(m['f'], 1.0), memory), 0.0)
        for key, value in (('ff', error_f * error_f), ('ss', sd * sd),
                           ('nf', error_n * error_f)):
            m[key] += alpha * (np.nan_to_num(value) - m[key])

    def _remember(self, no_preview, preview, sd):
        row = self._made_count % self._made.shape[1]
        self._made[0, row] = no_preview
        self._made[1, row] = np.nan if preview is None else preview
        self._made[2, row] = np.nan if sd is None else sd
        self._made_count += 1

    def _vector(self, name, values, infinite=0.0):
        """Return ``values`` checked: the length, finite (or ``infinite`` where allowed)."""
        values = np.asarray(values, dtype=float)
        if values.shape != (self.steps,):
            raise ValueError(f'{name} must have shape ({self.steps},), got {values.shape}')
        if not np.all(np.isfinite(values) | (values == infinite)):
            raise ValueError(f'{name} holds NaN or inf')
        return values

    # -- control ---------------------------------------------------------------------------
    def step(self, z_measured, preview=None, lower=None, upper=None):
        """
        Take one measurement (and a preview) and return the command for the next ``dt``.

        Parameters
        ----------
        z_measured : float
            Measured vertical motion of the point [m], ``latency_s`` old.
        preview : array_like, shape (N,), optional
            Predicted point motion [m] at ``leads_s`` from now; None: no preview.
        lower, upper : array_like, shape (N,), optional
            Band of the preview at the same leads [m] (both or neither, with a preview);
            ``-inf`` / ``inf`` where there is no forecast. Used as the class notes say.

        Returns
        -------
        (float, float, float)
            Actuator position [m], velocity [m/s] and acceleration [m/s^2] over the next
            step; always within the limits.

        Raises
        ------
        ValueError
            On a non-finite measurement, a preview or band of the wrong length or with NaN
            (or inf in the preview, ``+inf`` in ``lower``, ``-inf`` in ``upper``), a band
            without preview or with ``lower > upper``.

        """
        z_measured = float(z_measured)
        if not math.isfinite(z_measured):
            raise ValueError(f'z_measured must be finite, got {z_measured!r}')
        if (lower is None) != (upper is None) or (lower is not None and preview is None):
            raise ValueError('lower and upper come together, and only with a preview')
        if preview is not None:
            preview = self._vector('preview', preview)
        if lower is not None:
            lower = self._vector('lower', lower, -np.inf)
            upper = self._vector('upper', upper, np.inf)
            if np.any(lower > upper):
                raise ValueError('lower exceeds upper')
        self._observe(z_measured)
        self._score(z_measured)
        nodes = self._node_index
        own = predicted = self.predict_without_preview()[nodes]
        ahead = sd = self.weights = None
        if preview is not None:
            ahead = predicted = preview[nodes]
            if lower is not None:
                sd = (upper[nodes] - lower[nodes]) / (2.0 * Z90)
                self.weights = self.band_weights(sd)
                predicted = own + self.weights * (ahead - own)
        self._remember(own, ahead, sd)
        self.counters['steps'] += 1
        return self._command(self._solve(predicted))

    def _observe(self, z):
        previous = None if self._measured is None else self._measured[0]
        self._measured = (z, previous)

    def _solve(self, predicted):
        """Return the QP's first acceleration for ``predicted`` at the nodes, or None."""
        dt, p0, v0 = self.dt, self.position, self.velocity_state
        q = self._q
        q[:] = 0.0
        q[self._residual_slice] = 2.0 * self._node_weight * predicted
        q[0] = -self._rate_weight * self.acceleration_state
        q *= self._column_scale / self.stroke ** 2
        first = np.zeros(self._dynamics_rows)
        n = self.nodes
        first[0], first[n] = p0 + dt * v0, v0
        if self._lag is not None:
            first[2 * n] = self._lag_first * self.actual_position
        first *= self._row_scale[:self._dynamics_rows]
        self._l[:self._dynamics_rows] = first
        self._u[:self._dynamics_rows] = first
        self._solver.update(q=q, l=self._l, u=self._u)
        try:
            result = self._solver.solve(raise_error=False)
            status = result.info.status
        except (ValueError, RuntimeError):
            status = 'error'
        if status not in _ACCEPTED or result.x is None or not np.all(np.isfinite(result.x)):
            self.counters['solver_failures'] += 1
            return None
        if status != 'solved':
            self.counters['inaccurate'] += 1
        return float(result.x[0]) * self.acceleration

    # -- safety ----------------------------------------------------------------------------
    def _braking(self, position, velocity):
        """Return the upper and lower reach of braking at full acceleration [m]."""
        ahead = max(velocity, 0.0)
        behind = min(velocity, 0.0)
        return (position + ahead * ahead / (2.0 * self.acceleration) + 0.5 * ahead * self.dt,
                position - behind * behind / (2.0 * self.acceleration) + 0.5 * behind * self.dt)

    def _viable(self, position, velocity, slack=1e-9):
        reach_up, reach_down = self._braking(position, velocity)
        bound = self.stroke * (1.0 + slack)
        return (abs(velocity) <= self.velocity * (1.0 + slack)
                and reach_up <= bound and reach_down >= -bound)

    def safe_interval(self):
        """
        Return the accelerations [m/s^2] that keep the next state within the limits.

        The next state keeps the stroke, the velocity limit and the braking envelope, which
        full braking preserves, so the interval is never empty from a state inside it.
        """
        dt, p0, v0, a_max = self.dt, self.position, self.velocity_state, self.acceleration

        def next_state(a):
            return p0 + dt * v0 + 0.5 * dt * dt * a, v0 + dt * a

        def up_ok(a):           # increasing in a: the envelope's upper side and +V
            p, v = next_state(a)
            return v <= self.velocity and self._braking(p, v)[0] <= self.stroke

        def down_ok(a):         # decreasing in a: the lower side and -V
            p, v = next_state(a)
            return v >= -self.velocity and self._braking(p, v)[1] >= -self.stroke

        return self._bisect(up_ok, a_max, -a_max), self._bisect(down_ok, -a_max, a_max)

    @staticmethod
    def _bisect(ok, bad_end, good_end, iterations=60):
        """Return the end of the ``ok`` set toward ``bad_end`` (``ok`` is monotone)."""
        if ok(bad_end):
            return bad_end
        if not ok(good_end):
            return good_end
        for _ in range(iterations):
            middle = 0.5 * (bad_end + good_end)
            if ok(middle):
                good_end = middle
            else:
                bad_end = middle
        return good_end

    def _command(self, acceleration):
        """Project ``acceleration`` (None: brake) onto the safe interval; advance the state."""
        a_high, a_low = self.safe_interval()
        if a_low > a_high:               # unreachable from a viable state; brake regardless
            a_low = a_high = min(max(-self.velocity_state / self.dt, -self.acceleration),
                                 self.acceleration)
        if acceleration is None:
            acceleration = -self.velocity_state / self.dt
        projected = min(max(acceleration, a_low), a_high)
        if abs(projected - acceleration) > 1e-3 * self.acceleration:
            self.counters['projected'] += 1
        dt = self.dt
        position = self.position + dt * self.velocity_state + 0.5 * dt * dt * projected
        velocity = self.velocity_state + dt * projected
        guarded = (min(max(position, -self.stroke), self.stroke),
                   min(max(velocity, -self.velocity), self.velocity),
                   min(max(projected, -self.acceleration), self.acceleration))
        if guarded != (position, velocity, projected):
            self.counters['clipped'] += 1
        self.position, self.velocity_state, self.acceleration_state = guarded
        if self._lag is not None:
            self.actual_position = (self._lag * self.actual_position
                                    + (1.0 - self._lag) * self.position)
        else:
            self.actual_position = self.position
        return guarded
