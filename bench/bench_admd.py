# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
Single refit (fit + 128-step forecast) against its LAPACK floor and PyDMD, interleaved.

For every setup (NIW, NDE, NTS) and n variables, each window is run in turn (order rotated
from window to window, all in this process, one BLAS thread) by:

* ``ADMD``: :class:`ship_dmd_forecast.admd.ADMD` configured once (``--stabilize``, the
  paper's by default), ``fit(window, dt).forecast(128)``;
* ``floor``: the LAPACK calls of the same sizes on the same data, a thin QR of the training
  matrix ADMD regresses (the pure-delay matrix where the structural identity holds) plus a
  full ``eig`` of its operator, i.e. the paper's method without any other work; for a wide
  window (fewer snapshots than state rows, e.g. NIW 4, NTS 16 with n = 11: 127 for 187)
  the operator is the reduced ``r x r`` one, ``Q^T X' R^-1`` of ``X^ = Q R``, whose ``eig``
  is what exact DMD needs there;
* ``PyDMD``: ``HankelDMD(d=max(NTS, NDE+1)+1, svd_rank=-1, exact=True, opt=-1)`` (``DMD``
  for NDE = NTS = 0) on the same standardised window, eigenvalues stabilised as
  ``--stabilize`` asks and the horizon reconstructed. PyDMD has no derivative
  augmentation; for NDE > 0 its delay model gives the same forecast (structural identity
  of :mod:`ship_dmd_forecast.admd`; ``max rel diff`` checks it on every setup).

Printed per setup: medians per call [us], ``ADMD / floor`` and ``PyDMD / ADMD`` (the
medians of the per-round ratios over ``--rounds`` rounds), the batched
:func:`ship_dmd_forecast.admd.forecast_windows` per window, and the largest relative
difference to PyDMD. ``--profile`` adds where ADMD's (8, 2, 2), n = 7 time goes.

Usage: ``make bench`` or ``python bench/bench_admd.py [--windows 40] [--rounds 3]
[--stabilize paper|none|clip] [--profile]``.
"""
import argparse
import cProfile
import os
import pstats
import statistics
import time
import warnings

# One BLAS thread for all: small matrices, and threads only contend on 2 cores.
os.environ.setdefault('OPENBLAS_NUM_THREADS', '1')

import numpy as np  # noqa: E402  (after the thread setting)

from ship_dmd_forecast.admd import ADMD, forecast_windows  # noqa: E402, I100
from ship_dmd_forecast.dmd_fit import _standardise, _state  # noqa: E402
from ship_dmd_forecast.dmd_options import _options  # noqa: E402

SETUPS = ((8, 0, 0), (8, 2, 2), (8, 4, 2), (4, 0, 8), (8, 0, 16),
          (4, 0, 16))                                                     # (NIW, NDE, NTS)
SAMPLES_PER_WAVE = 32
STEPS = 128
DT = 0.5


def ship_like_series(length, n, seed):
    """Return noisy, weakly nonlinear multi-frequency signals (length, n)."""
    rng = np.random.default_rng(seed)
    t = np.arange(length) * DT
    columns = []
    for i in range(n):
        base = sum(rng.uniform(0.2, 1.0) * np.sin(w * t + rng.uniform(0, 2 * np.pi))
                   for w in (0.39, 0.42, 0.25, 1.1))
        columns.append(base + 0.1 * base ** 2 + 0.05 * rng.standard_normal(length))
    return np.column_stack(columns)


def windows_of(series, niw, nde, nts, count, seed):
    """Draw ``count`` random windows of NIW waves plus the augmentation history."""
    length = SAMPLES_PER_WAVE * niw + max(nts, nde + 1 if nde > 0 else 0)
    starts = np.random.default_rng(seed).integers(0, series.shape[0] - length, count)
    return np.stack([series[s:s + length] for s in starts])


def admd_call(nde, nts, stabilize):
    """Return one ADMD fit + forecast per window, configured once."""
    model = ADMD(nde=nde, nts=nts, stabilize=stabilize)
    return lambda window: model.fit(window, DT).forecast(STEPS)


def floor_inputs(window, nde, nts):
    """Return the training matrix ADMD regresses and its operator (the floor's inputs)."""
    options = _options(nde, nts, 'paper', True, True, None, 0.0, 1, None)
    xs, _, _ = _standardise(window[None], options.history)
    state, _ = _state(xs, DT, nde, nts, True)
    before, after = state[0, :-1], state[0, 1:]
    if before.shape[0] < before.shape[1]:                      # wide: the reduced operator
        orthonormal, triangular = np.linalg.qr(before.T)
        operator = orthonormal.T @ np.linalg.solve(triangular.T, after).T
        return np.ascontiguousarray(before.T), operator
    operator = np.linalg.lstsq(before, after, rcond=None)[0].T
    return np.ascontiguousarray(before), operator


def floor_call(inputs):
    """Run the LAPACK floor: thin QR of the training matrix and ``eig`` of the operator."""
    matrix, operator = inputs
    np.linalg.qr(matrix)
    return np.linalg.eig(operator)


def pydmd_call(nde, nts, stabilize):
    """Return a PyDMD call doing the same work on the same standardised window."""
    from pydmd import DMD, HankelDMD
    history = max(nts, nde + 1 if nde > 0 else 0)

    def call(window):
        mean = window[history:].mean(axis=0)
        scale = window[history:].std(axis=0)
        if history == 0:
            model = DMD(svd_rank=-1, exact=True, opt=-1)
        else:
            model = HankelDMD(svd_rank=-1, exact=True, opt=-1, d=history + 1)
        with warnings.catch_warnings():
            warnings.simplefilter('ignore')
            model.fit(((window - mean) / scale).T)
            if stabilize in ('paper', True):
                eigs = model.operator.eigenvalues
                model.operator._eigenvalues = eigs / np.maximum(np.abs(eigs), 1.0)
            model.dmd_time['tend'] += STEPS * model.dmd_time['dt']
            return model.reconstructed_data.real.T[-STEPS:] * scale + mean
    return call


def run_setup(series, niw, nde, nts, count, rounds, stabilize):
    """Time ADMD, the floor and PyDMD interleaved; return the printed figures."""
    windows = windows_of(series, niw, nde, nts, count, seed=niw + nde + nts)
    inputs = [floor_inputs(w, nde, nts) for w in windows]
    ours, theirs = admd_call(nde, nts, stabilize), pydmd_call(nde, nts, stabilize)
    calls = (lambda i: ours(windows[i]), lambda i: floor_call(inputs[i]),
             lambda i: theirs(windows[i]))
    for call in calls:                                  # warm-up
        call(0)
    medians = []
    for _ in range(rounds):
        times = [[], [], []]
        for i in range(count):
            for k in range(3):
                which = (i + k) % 3
                start = time.perf_counter()
                calls[which](i)
                times[which].append(time.perf_counter() - start)
        medians.append([statistics.median(t) for t in times])
    admd_s, floor_s, pydmd_s = (statistics.median(m[k] for m in medians) for k in range(3))
    to_floor = statistics.median(m[0] / m[1] for m in medians)
    to_pydmd = statistics.median(m[2] / m[0] for m in medians)
    start = time.perf_counter()
    forecast_windows(windows, DT, STEPS, nde, nts, stabilize=stabilize)
    batch_s = (time.perf_counter() - start) / count
    diff = max(np.abs(ours(w) - theirs(w)).max() / np.abs(theirs(w)).max() for w in windows)
    return admd_s, floor_s, to_floor, pydmd_s, to_pydmd, batch_s, diff


def main():
    """Run the benchmark and print one line per setup."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[1])
    parser.add_argument('--windows', type=int, default=40, help='windows per setup')
    parser.add_argument('--rounds', type=int, default=3, help='interleaved rounds')
    parser.add_argument('--stabilize', default='paper', choices=('paper', 'none', 'clip'))
    parser.add_argument('--profile', action='store_true', help='profile ADMD (8, 2, 2), n = 7')
    args = parser.parse_args()
    print(f'load average at start: {os.getloadavg()[0]:.2f}; stabilize={args.stabilize!r}, '
          f'{args.windows} windows x {args.rounds} rounds, one BLAS thread')
    print(f'{"n":>3} {"NIW":>3} {"NDE":>3} {"NTS":>3} {"ADMD us":>8} {"floor us":>8} '
          f'{"/floor":>6} {"PyDMD us":>8} {"PyDMD/":>6} {"batch us":>8} {"max rel diff":>12}')
    for n in (7, 11):
        series = ship_like_series(6000, n, seed=n)
        for niw, nde, nts in SETUPS:
            ours, floor, to_floor, pydmd, to_pydmd, batch, diff = run_setup(
                series, niw, nde, nts, args.windows, args.rounds, args.stabilize)
            print(f'{n:>3} {niw:>3} {nde:>3} {nts:>3} {ours * 1e6:>8.0f} {floor * 1e6:>8.0f} '
                  f'{to_floor:>6.2f} {pydmd * 1e6:>8.0f} {to_pydmd:>6.1f} '
                  f'{batch * 1e6:>8.0f} {diff:>12.1e}', flush=True)
    print(f'load average at end: {os.getloadavg()[0]:.2f}')
    if args.profile:
        windows = windows_of(ship_like_series(6000, 7, 7), 8, 2, 2, 400, 1)
        call = admd_call(2, 2, args.stabilize)
        profiler = cProfile.Profile()
        profiler.enable()
        for window in windows:
            call(window)
        profiler.disable()
        pstats.Stats(profiler).sort_stats('tottime').print_stats(12)


if __name__ == '__main__':
    main()
