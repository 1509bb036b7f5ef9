"""Test-only reference forms of the coordination-matrix equations (docs/design.md §6).

Direct, unoptimized transcriptions of the thesis's `policyREPS` script, against which the
production code in wam_dmp_node.core.learning.coordination is checked.
"""

from __future__ import annotations

import numpy as np

from wam_dmp_node.core.learning.coordination import _check_omega


def latent_forcing(H: np.ndarray, omega: np.ndarray, theta: np.ndarray, xi: np.ndarray | None = None) -> np.ndarray:
    """f_i = Ω (I_r ⊗ h(x_i)ᵀ) θ + (I_d ⊗ h(x_i)ᵀ) ξ, shape (K, Nt, d) (42, docs/design.md §6).

    theta (K, r·Nf) or (r·Nf,); xi (K, d·Nf) joint-space exploration or None.
    """
    H = np.asarray(H, dtype=float)
    omega = _check_omega(omega)
    d, r = omega.shape
    nt, nf = H.shape
    theta = np.asarray(theta, dtype=float)
    if theta.ndim == 1:
        theta = theta[None, :]
    if theta.ndim != 2 or theta.shape[1] != r * nf:
        raise ValueError(f'theta must have shape (K, {r * nf}), got {theta.shape}')
    k = theta.shape[0]
    # (K, r, Nf) -> (Nf, K·r): one GEMM with H, then Ω per time step.
    z = H @ theta.reshape(k, r, nf).transpose(2, 0, 1).reshape(nf, k * r)  # (Nt, K·r)
    f = z.reshape(nt, k, r) @ omega.T  # (Nt, K, d)
    if xi is not None:
        xi = np.asarray(xi, dtype=float)
        if xi.ndim == 1:
            xi = xi[None, :]
        if xi.shape != (k, d * nf):
            raise ValueError(f'xi must have shape ({k}, {d * nf}), got {xi.shape}')
        f = f + (H @ xi.reshape(k, d, nf).transpose(2, 0, 1).reshape(nf, k * d)).reshape(nt, k, d)
    return f.transpose(1, 0, 2)


def stacked_basis(H: np.ndarray, latent_dims: int) -> np.ndarray:
    """Ψᵀ (Nt·r, r·Nf) with row block i = I_r ⊗ h(x_i)ᵀ (thesis `policyREPS` Psi')."""
    H = np.asarray(H, dtype=float)
    eye = np.eye(int(latent_dims))
    return np.concatenate([np.kron(eye, h[None, :]) for h in H], axis=0)


def projection_matrix_pinv_form(H: np.ndarray, omega_old: np.ndarray, omega_new: np.ndarray) -> np.ndarray:
    """M = (Ô Ψᵀ)⁺ (O Ψᵀ), O = I_Nt ⊗ Ω (thesis `policyREPS`); reference for `projection_matrix`."""
    omega_old, omega_new = _check_omega(omega_old), _check_omega(omega_new)
    nt = np.asarray(H).shape[0]
    psi_t = stacked_basis(H, omega_new.shape[1])
    eye = np.eye(nt)
    return np.linalg.pinv(np.kron(eye, omega_old) @ psi_t) @ (np.kron(eye, omega_new) @ psi_t)
