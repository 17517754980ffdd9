# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""ADMD against known linear systems, PyDMD, and its own structural identities."""
import warnings

import numpy as np
import pytest
import scipy.linalg

from ship_dmd_forecast.admd import ADMD, forecast_windows, Persistence
from ship_dmd_forecast.dmd_fit import _fit
from ship_dmd_forecast.dmd_options import _options


def _rotation_system(rng, radii, angles):
    """Random orthogonal similarity of 2x2 rotation-scaling blocks: known eigenvalues."""
    blocks = [r * np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
              for r, a in zip(radii, angles)]
    basis, _ = np.linalg.qr(rng.standard_normal((2 * len(radii),) * 2))
    matrix = basis @ scipy.linalg.block_diag(*blocks) @ basis.T
    eigenvalues = np.concatenate([r * np.exp([1j * a, -1j * a]) for r, a in zip(radii, angles)])
    return matrix, eigenvalues


def _simulate(matrix, x0, length):
    x = np.empty((length, x0.size))
    x[0] = x0
    for k in range(1, length):
        x[k] = matrix @ x[k - 1]
    return x


def _ship_like(rng, length, n=7, dt=0.5, noise=0.05):
    """Noisy multi-frequency signals with a quadratic coupling (not exactly linear)."""
    t = np.arange(length) * dt
    columns = []
    for i in range(n):
        base = np.sin(0.41 * t + i) + 0.4 * np.sin(0.23 * t + 2 * i) + 0.2 * np.cos(1.1 * t)
        columns.append(base + 0.1 * base ** 2 + noise * rng.standard_normal(length))
    return np.column_stack(columns)


def test_known_linear_system_eigenvalues_and_forecast():
    rng = np.random.default_rng(0)
    matrix, eigenvalues = _rotation_system(rng, [0.99, 0.97, 0.995, 0.98], [0.2, 0.5, 0.9, 1.4])
    x = _simulate(matrix, rng.standard_normal(8), 200 + 128)
    model = ADMD(standardize=False).fit(x[:200], dt=0.1)
    found = np.sort_complex(model.eigenvalues)
    np.testing.assert_allclose(found, np.sort_complex(eigenvalues), atol=1e-10)
    forecast = model.forecast(128)
    scale = np.abs(x[200:]).max()
    np.testing.assert_allclose(forecast, x[200:], atol=1e-10 * scale, rtol=0)


def test_stable_system_unchanged_by_stabilisation():
    rng = np.random.default_rng(1)
    matrix, _ = _rotation_system(rng, [0.99, 0.95], [0.3, 0.8])
    x = _simulate(matrix, rng.standard_normal(4), 300)
    plain = ADMD(stabilize=False, standardize=False).fit(x, 0.2).forecast(256)
    stable = ADMD(stabilize=True, standardize=False).fit(x, 0.2).forecast(256)
    np.testing.assert_array_equal(plain, stable)


def test_growing_mode_is_bounded_by_stabilisation():
    rng = np.random.default_rng(2)
    matrix, _ = _rotation_system(rng, [1.02, 0.97], [0.3, 0.8])   # one growing pair
    x = _simulate(matrix, rng.standard_normal(4), 200)
    raw = ADMD(stabilize=False, standardize=False).fit(x, 0.2)
    assert np.abs(raw.eigenvalues).max() == pytest.approx(1.02, abs=1e-9)
    model = ADMD(stabilize=True, standardize=False).fit(x, 0.2)
    assert np.abs(model.eigenvalues).max() <= 1.0 + 1e-12
    # stabilised: the growing pair keeps its phase, and its magnitude becomes exactly 1
    raw_growing = raw.eigenvalues[np.abs(raw.eigenvalues) > 1]
    stab_growing = model.eigenvalues[np.isclose(np.abs(model.eigenvalues), 1.0)]
    np.testing.assert_allclose(np.sort(np.angle(raw_growing)), np.sort(np.angle(stab_growing)),
                               atol=1e-12)
    long = model.forecast(5000)
    assert np.abs(long).max() < 5 * np.abs(x).max()
    assert np.abs(raw.forecast(5000)).max() > 1e10   # without it the forecast diverges
    table = model.modes()
    assert np.all(table.growth_rate <= 1e-12)


@pytest.mark.parametrize('nts', [0, 2, 4, 8])
def test_equals_pydmd_hankel_dmd_on_noisy_data(nts):
    import pydmd
    rng = np.random.default_rng(nts)
    window = _ship_like(rng, 32 * 4 + nts, n=5)
    dt = 0.5
    steps = 96
    ours = ADMD(nde=0, nts=nts, stabilize=False).fit(window, dt).forecast(steps)
    # PyDMD on the same standardisation (training rows = after the nts history rows)
    mean = window[nts:].mean(axis=0)
    scale = window[nts:].std(axis=0)
    reference_model = pydmd.HankelDMD(svd_rank=-1, exact=True, opt=-1, d=nts + 1)
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')
        reference_model.fit(((window - mean) / scale).T)
        reference_model.dmd_time['tend'] += steps * reference_model.dmd_time['dt']
        reference = reference_model.reconstructed_data.real.T[-steps:] * scale + mean
    np.testing.assert_allclose(ours, reference, rtol=0, atol=1e-9 * np.abs(reference).max())


@pytest.mark.parametrize('nde,nts', [(1, 1), (2, 2), (4, 2), (2, 4), (3, 8)])
def test_structural_identity_with_pure_delay_model(nde, nts):
    rng = np.random.default_rng(7 + nde + nts)
    window = _ship_like(rng, 32 * 8 + max(nts, nde + 1), n=4)
    dt = 0.5
    paper = ADMD(nde, nts, stabilize=False, delay_equivalent=False).fit(window, dt)
    delay = ADMD(0, max(nts, nde + 1), stabilize=False).fit(window, dt)
    default = ADMD(nde, nts, stabilize=False).fit(window, dt)
    scale = np.abs(window).max()
    np.testing.assert_allclose(paper.forecast(128), delay.forecast(128), atol=1e-9 * scale)
    np.testing.assert_allclose(default.forecast(128), delay.forecast(128), atol=1e-12 * scale)
    # the paper's matrix is rank deficient by n * (1 + nde + nts) - n * (p + 1)
    assert paper.rank == 4 * (max(nts, nde + 1) + 1)
    np.testing.assert_allclose(np.sort_complex(paper.eigenvalues),
                               np.sort_complex(delay.eigenvalues), atol=1e-8)


def test_forecast_invariant_to_unit_change():
    rng = np.random.default_rng(11)
    window = _ship_like(rng, 32 * 8 + 3)
    base = ADMD(2, 2).fit(window, 0.5).forecast(128)
    changed = window.copy()
    changed[:, 2] = 1000.0 * changed[:, 2] + 57.3      # e.g. m -> mm with an offset
    rescaled = ADMD(2, 2).fit(changed, 0.5).forecast(128)
    np.testing.assert_allclose(rescaled[:, 2], 1000.0 * base[:, 2] + 57.3, rtol=1e-8)
    others = [0, 1, 3, 4, 5, 6]
    np.testing.assert_allclose(rescaled[:, others], base[:, others], rtol=1e-8, atol=1e-10)


@pytest.mark.parametrize('nde,nts', [(0, 0), (2, 0), (2, 2)])
def test_constant_channel_forecast_is_constant(nde, nts):
    rng = np.random.default_rng(5)
    window = _ship_like(rng, 32 * 4 + 3, n=3)
    window[:, 1] = 4.2
    forecast = ADMD(nde, nts).fit(window, 0.5).forecast(64)
    assert np.all(np.isfinite(forecast))
    np.testing.assert_allclose(forecast[:, 1], 4.2, rtol=0, atol=1e-12)


def test_modal_table_of_two_known_oscillations():
    dt = 0.25
    t = np.arange(400) * dt
    x = np.column_stack([3.0 * np.cos(0.4 * t), 3.0 * np.sin(0.4 * t),
                         0.5 * np.cos(1.3 * t), 0.5 * np.sin(1.3 * t)])
    table = ADMD(standardize=False).fit(x, dt).modes()
    assert table.frequency.shape == (2,)               # two conjugate pairs, merged
    np.testing.assert_allclose(table.frequency, [0.4, 1.3], rtol=1e-9)
    np.testing.assert_allclose(table.growth_rate, 0.0, atol=1e-9)
    # a circular mode of radius a has <|q|^2> = a^2 per member, 2 a^2 merged (unit shapes)
    np.testing.assert_allclose(table.participation, [2 * 9.0 / 2, 2 * 0.25 / 2], rtol=1e-8)
    assert np.argmax(table.participation) == 0
    assert table.shapes.shape == (2, 4)
    np.testing.assert_allclose(np.abs(table.shapes[0, 2:]), 0.0, atol=1e-9)
    assert table.as_array().shape == (2, 3)


def test_batch_equals_single_window_fits():
    rng = np.random.default_rng(21)
    windows = np.stack([_ship_like(rng, 32 * 4 + 5) for _ in range(6)])
    windows[3, :, 4] = -1.0                      # a degenerate window in the batch
    batch = forecast_windows(windows, 0.5, 64, nde=4, nts=2)
    for w, forecast in zip(windows, batch):
        np.testing.assert_allclose(forecast, ADMD(4, 2).fit(w, 0.5).forecast(64),
                                   rtol=1e-10, atol=1e-10)


def _exact_dmd(window, nts):
    """Textbook exact DMD (Tu et al. 2014) of the standardised Hankel state, by SVD and eig."""
    mean = window[nts:].mean(axis=0)
    scale = window[nts:].std(axis=0)
    xs = (window - mean) / scale
    states = np.array([np.concatenate([xs[k - lag] for lag in range(nts + 1)])
                       for k in range(nts, len(window))]).T          # (N, m), x_k first
    before, after = states[:, :-1], states[:, 1:]
    u, s, vh = np.linalg.svd(before, full_matrices=False)
    keep = s > max(before.shape) * np.finfo(float).eps * s[0]
    u, s, vh = u[:, keep], s[keep], vh[keep]
    reduced_map = after @ vh.T / s
    lam, w = np.linalg.eig(u.T @ reduced_map)
    modes = reduced_map @ w
    amplitudes = np.linalg.lstsq(modes, states[:, -1], rcond=None)[0]
    return lam, modes[:window.shape[1]], amplitudes, mean, scale


def _exact_dmd_forecast(window, nts, steps, stabilize):
    """Forecast of :func:`_exact_dmd`, ``lambda / |lambda|`` where ``|lambda| > 1`` if asked."""
    lam, modes, amplitudes, mean, scale = _exact_dmd(window, nts)
    if stabilize:
        lam = lam / np.maximum(np.abs(lam), 1.0)
    powers = lam[None, :] ** np.arange(1, steps + 1)[:, None]
    return ((powers * amplitudes) @ modes.T).real * scale + mean


@pytest.mark.parametrize('nts,steps', [(8, 64), (12, 96), (8, 32 * 24)])
def test_wide_windows_equal_textbook_exact_dmd(nts, steps):
    # one wave of 32 samples of 7 variables: r = 31 snapshots for N = 7 (nts + 1) states, so
    # the fit is the companion recurrence; the longest horizon grows a moved mode past the
    # recurrence's limit and takes the modal form of the QR basis
    rng = np.random.default_rng(40 + nts)
    window = _ship_like(rng, 32 + nts)
    fit = _fit(window[None], 0.5, _options(
        0, nts, 'paper', True, True, None, 0.0, 1, None))
    assert fit.recurrences is not None and fit.corrections is not None
    free = ADMD(0, nts, stabilize=False).fit(window, 0.5)
    assert free.rank == 31 and np.any(np.abs(free.eigenvalues) > 1.0)   # some are moved
    np.testing.assert_allclose(np.sort_complex(free.eigenvalues),
                               np.sort_complex(_exact_dmd(window, nts)[0]), atol=1e-9)
    scale = np.abs(window).max()
    for stabilize in (True, False):
        expected = _exact_dmd_forecast(window, nts, steps, stabilize)
        ours = ADMD(0, nts, stabilize=stabilize).fit(window, 0.5).forecast(steps)
        bound = scale if stabilize else np.abs(expected).max()
        np.testing.assert_allclose(ours, expected, rtol=0, atol=1e-8 * bound)


@pytest.mark.parametrize('waves', [1, 2])
def test_svd_failure_falls_back_to_gesvd(monkeypatch, waves):
    # 1 wave: wide, rank-deficient augmented matrix (SVD basis); 2 waves: full-rank QR route
    rng = np.random.default_rng(8)
    window = _ship_like(rng, 32 * waves + 3, n=12)
    expected = ADMD(2, 2).fit(window, 0.5).forecast(32)

    def failing_svd(*args, **kwargs):
        raise np.linalg.LinAlgError('SVD did not converge')

    monkeypatch.setattr(np.linalg, 'svd', failing_svd)
    fallback = ADMD(2, 2).fit(window, 0.5).forecast(32)
    np.testing.assert_allclose(fallback, expected, rtol=1e-8, atol=1e-8 * np.abs(expected).max())


def test_persistence_baseline():
    window = np.arange(20.0).reshape(10, 2)
    forecast = Persistence().fit(window, 1.0).forecast(3)
    np.testing.assert_array_equal(forecast, [[18.0, 19.0]] * 3)


@pytest.mark.parametrize('snapshots,dt,message', [
    (np.zeros((4, 2)), 0.5, 'at least'),                 # too short for (2, 2)
    (np.zeros((40, 0)), 0.5, 'no variables'),
    (np.zeros(40), 0.5, 'array'),
    (np.full((40, 2), np.nan), 0.5, 'NaN'),
    (np.full((40, 2), np.inf), 0.5, 'NaN or inf'),
    (np.zeros((40, 2)), 0.0, 'dt'),
    (np.zeros((40, 2)), np.nan, 'dt'),
])
def test_bad_input_raises_value_error(snapshots, dt, message):
    with pytest.raises(ValueError, match=message):
        ADMD(2, 2).fit(snapshots, dt)


def test_bad_configuration_and_calls():
    with pytest.raises(ValueError, match='nde'):
        ADMD(nde=5)
    with pytest.raises(ValueError, match='nts'):
        ADMD(nts=17)
    with pytest.raises(ValueError, match='fit'):
        ADMD().forecast(3)
    model = ADMD().fit(np.random.default_rng(0).standard_normal((20, 2)), 1.0)
    for steps in (0, -1, 2.5, True):
        with pytest.raises(ValueError, match='steps'):
            model.forecast(steps)
    with pytest.raises(ValueError, match='array'):
        forecast_windows(np.zeros((20, 2)), 1.0, 4)
