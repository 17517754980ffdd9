# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
Modes of a fitted DMD operator: eigen-solvers, mode scaling, amplitudes, the modal table.

The linear algebra that turns a fitted operator (or its reduced form) into modes, and the
modes into the table that :meth:`ship_dmd_forecast.admd.ADMD.modes` returns:

- :class:`ModalTable`: conjugate pairs merged, sorted by frequency, with growth rates,
  participations and physical mode shapes; :func:`_modal_table` builds it from a fit that
  holds every mode;
- :func:`_eigenvalues`: eigenvalues only (``geev`` without vectors, called directly for
  the node's single window);
- :func:`_unit_physical` and :func:`_amplitudes`: modes scaled to unit physical norm and
  the least-squares modal coordinates of the last snapshot (``b`` of ``Phi mu^j b``);
- :func:`_svd`: the thin SVD of a stack, with scipy's ``gesvd`` where ``gesdd`` fails.

Decisions (docs/decisions/admd-shortcuts.md):

* Modes are scaled so that their physical rows have unit norm, so that participations
  compare across setups; an exact mode that vanishes (``lambda = 0``) is replaced by the
  projected eigenvector.
* The modal table drops every eigenvalue that is exactly zero (``ln 0`` has no frequency).
* A window on which LAPACK's ``gesdd`` fails to converge is redone with ``gesvd``.
"""
from dataclasses import dataclass

import numpy as np
import scipy.linalg
from scipy.linalg import lapack

_GEEV = lapack.get_lapack_funcs('geev', dtype=np.float64)


@dataclass(frozen=True)
class ModalTable:
    """
    Modes of a fitted ADMD model, conjugate pairs merged, sorted by frequency.

    Attributes
    ----------
    eigenvalue : ndarray, shape (k,)
        Discrete-time eigenvalue used in the forecast (after stabilisation), one per row;
        for a merged pair the member with positive imaginary part.
    frequency : ndarray, shape (k,)
        Modal frequency ``|Im omega|`` [rad/s], ascending.
    growth_rate : ndarray, shape (k,)
        ``Re omega`` [1/s]; zero or negative with stabilisation.
    participation : ndarray, shape (k,)
        Mean square of the modal coordinate over the training window, ``<|q|^2>``, from
        projecting the standardised training snapshots on the modes (sum over a pair).
        Modes are scaled so that their physical part has unit norm.
    shapes : ndarray, shape (k, n)
        Mode shapes restricted to the ``n`` physical (standardised) variables.

    """

    eigenvalue: np.ndarray
    frequency: np.ndarray
    growth_rate: np.ndarray
    participation: np.ndarray
    shapes: np.ndarray

    def as_array(self):
        """Return ``[frequency, growth_rate, participation]`` as a (k, 3) float array."""
        return np.column_stack((self.frequency, self.growth_rate, self.participation))


def _svd(matrices, compute_uv=True):
    """Thin SVD of a stack of matrices, falling back to ``gesvd`` where ``gesdd`` fails."""
    try:
        return np.linalg.svd(matrices, full_matrices=False, compute_uv=compute_uv)
    except np.linalg.LinAlgError:
        parts = [scipy.linalg.svd(matrix, full_matrices=False, compute_uv=compute_uv,
                                  lapack_driver='gesvd') for matrix in matrices]
        if not compute_uv:
            return np.stack(parts)
        return tuple(np.stack(arrays) for arrays in zip(*parts))


def _eigenvalues(matrices):
    """Eigenvalues only of real matrices (b, N, N), LAPACK ``geev`` without vectors."""
    if matrices.shape[0] == 1:               # the node's single window: skip numpy's wrapper
        real, imaginary, _, _, info = _GEEV(matrices[0], compute_vl=0, compute_vr=0)
        if info == 0:
            return (real + 1j * imaginary)[None]
    return np.linalg.eigvals(matrices)


def _amplitudes(modes, last):
    """Least-squares modal coordinates of the last snapshots, ``modes (b, N, r)``."""
    if modes.shape[1] == modes.shape[2]:
        try:
            return np.linalg.solve(modes, last[..., None])[..., 0]
        except np.linalg.LinAlgError:
            pass
    return (np.linalg.pinv(modes) @ last[..., None])[..., 0]


def _unit_physical(modes, physical, basis_modes=None):
    """Scale mode columns to unit physical norm; replace vanished exact modes."""
    full = np.linalg.norm(modes, axis=1, keepdims=True)
    if basis_modes is not None:
        # An exact mode vanishes only for lambda = 0, where the projected mode is the
        # eigenvector.
        vanished = full < 1e-10 * full.max(axis=2, keepdims=True)
        modes = np.where(vanished, basis_modes, modes)
        full = np.linalg.norm(modes, axis=1, keepdims=True)
    scale = np.linalg.norm(modes[:, :physical], axis=1, keepdims=True)
    return modes / np.where(scale > 1e-12 * full, scale, full)


def _modal_table(fit, dt):
    """
    Return the :class:`ModalTable` of the first window of ``fit``, fitted with every mode.

    Parameters
    ----------
    fit : ship_dmd_forecast.dmd_fit._Fit
        A fit with ``modal=True`` (modes and state of every window).
    dt : float
        Sample step [s].

    Returns
    -------
    ModalTable

    """
    rank = int(fit.rank[0])
    lam = fit.eigenvalues[0, :rank]
    modes = fit.modes[0, :, :rank]
    coordinates = np.linalg.pinv(modes) @ fit.state[0].T          # q_k, (r, m)
    participation = np.mean(np.abs(coordinates) ** 2, axis=1)
    keep = (lam.imag >= 0) & (lam != 0)
    participation = np.where(lam.imag > 0, 2.0, 1.0) * participation
    omega = np.log(lam[keep]) / dt
    order = np.argsort(np.abs(omega.imag), kind='stable')
    n = fit.physical_modes.shape[1]
    return ModalTable(eigenvalue=lam[keep][order], frequency=np.abs(omega.imag)[order],
                      growth_rate=omega.real[order],
                      participation=participation[keep][order],
                      shapes=modes[:n, keep][:, order].T)
