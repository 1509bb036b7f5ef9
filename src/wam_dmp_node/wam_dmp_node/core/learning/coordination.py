"""Coordination-matrix dimensionality reduction (docs/design.md §6, thesis §5.1, `policyREPS`).

Forcing terms are generated in r latent dimensions through Ω (d×r, orthonormal
columns), f_i = Ω (I_r ⊗ h(x_i)ᵀ) θ (42). Unlike the thesis code, rollouts add
joint-space exploration (I_d ⊗ h(x_i)ᵀ) ξ, ξ ~ N(0, σ_f² I) (eq 43's Σ_f), so
the re-estimated Ω (45) can leave its initial span (docs/design.md §6).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from wam_dmp_node.core.learning.dmp import DmpModel


def _principal_directions(
    forcing: np.ndarray, latent_dims: int, center: bool, reference: np.ndarray | None
) -> np.ndarray:
    """First r left singular vectors of F̄ (d×Nt), optionally row-centred (44).

    Signs are fixed (largest-magnitude entry positive, or positive overlap
    with `reference`) so that Ω is reproducible; the span is what matters.
    """
    f = np.asarray(forcing, dtype=float)
    if f.ndim != 2:
        raise ValueError(f'forcing must have shape (Nt, d), got {f.shape}')
    d = f.shape[1]
    if int(latent_dims) != latent_dims or not 1 <= latent_dims <= d:
        raise ValueError(f'latent_dims must be an integer in [1, d={d}], got {latent_dims}')
    if not np.all(np.isfinite(f)):
        raise ValueError('forcing contains non-finite values')
    fbar = f.T
    if center:
        fbar = fbar - fbar.mean(axis=1, keepdims=True)
    u = np.linalg.svd(fbar, full_matrices=False)[0][:, : int(latent_dims)]
    if reference is None:
        pivots = u[np.argmax(np.abs(u), axis=0), np.arange(u.shape[1])]
    else:
        if reference.shape != u.shape:
            raise ValueError(f'reference must have shape {u.shape}, got {reference.shape}')
        pivots = np.sum(reference * u, axis=0)
    return u * np.where(pivots < 0.0, -1.0, 1.0)


def init_coordination(forcing: np.ndarray, latent_dims: int, center: bool = False) -> np.ndarray:
    """Ω (d, r) from the demo forcing terms (Nt, d) by SVD of F̄ (44); centring off by default (docs/design.md §4.6)."""
    return _principal_directions(forcing, latent_dims, center, None)


def latent_weights(model: DmpModel, omega: np.ndarray, forcing: np.ndarray | None = None) -> np.ndarray:
    """θ0 (r·Nf,): least-squares fit by the basis of z_i = Ω⁺ f_i (docs/design.md §6, thesis `policyREPS`).

    `forcing` (Nt, d) defaults to the model's fitted forcing H W (the thesis's
    new_f); since it lies in span(H), θ0 is then (Ω⁺ ⊗ I_Nf) θ_model.
    Blocks follow the θ stacking: θ[a·Nf + i] is basis i of latent dimension a.
    """
    omega = _check_omega(omega, model.num_dofs)
    f = model.forcing(model.theta0)[0] if forcing is None else np.asarray(forcing, dtype=float)
    if f.shape != (model.num_steps, model.num_dofs):
        raise ValueError(f'forcing must have shape ({model.num_steps}, {model.num_dofs}), got {f.shape}')
    z = f @ np.linalg.pinv(omega).T  # (Nt, r)
    w = np.linalg.lstsq(model.H, z, rcond=None)[0]  # (Nf, r)
    return w.T.ravel()


def _check_omega(omega: np.ndarray, num_dofs: int | None = None) -> np.ndarray:
    omega = np.asarray(omega, dtype=float)
    if omega.ndim != 2 or omega.shape[1] > omega.shape[0]:
        raise ValueError(f'Omega must have shape (d, r) with r <= d, got {omega.shape}')
    if num_dofs is not None and omega.shape[0] != num_dofs:
        raise ValueError(f'Omega has {omega.shape[0]} rows for {num_dofs} joints')
    if not np.all(np.isfinite(omega)):
        raise ValueError('Omega contains non-finite values')
    return omega


def reestimate(
    forcings: np.ndarray,
    weights: np.ndarray,
    latent_dims: int,
    center: bool = False,
    reference: np.ndarray | None = None,
) -> np.ndarray:
    """Ω_new from F_w = Σ d_k F_k / Σ d_k (45), the rollouts' forcing terms (K, Nt, d).

    Rollouts with zero weight (e.g. rejected ones) are left out. `reference`
    (the previous Ω) only fixes column signs.
    """
    f = np.asarray(forcings, dtype=float)
    d = np.asarray(weights, dtype=float)
    if f.ndim != 3 or d.shape != (f.shape[0],):
        raise ValueError(f'forcings (K, Nt, d) and weights (K,) mismatch: {f.shape}, {d.shape}')
    if not np.all(np.isfinite(d)) or np.any(d < 0.0) or d.sum() <= 0.0:
        raise ValueError('weights must be finite, non-negative and not all zero')
    keep = d > 0.0
    fw = np.tensordot(d[keep], f[keep], axes=1) / d[keep].sum()
    ref = None if reference is None else _check_omega(reference, f.shape[2])
    return _principal_directions(fw, latent_dims, center, ref)


def deviation_directions(
    deviations: np.ndarray, weights: np.ndarray, explained_variance: float, max_dims: int | None = None
) -> np.ndarray:
    """Omega (d, r) of the adaptive coordination matrix (docs/design.md §6.2).

    The eigenvectors of G = Σ_k d_k Σ_t δ_k(t) δ_k(t)ᵀ / Σ_k d_k, δ_k(t) the forcing of rollout k
    minus the forcing of the policy mean (K, Nt, d): the joint-space directions along which the
    rollouts that the update favours departed from the mean. r is the fewest leading directions
    that explain ``explained_variance`` of G's trace (at most ``max_dims``). Eigenvector signs
    are fixed as in (44); the span is what matters.
    """
    f = np.asarray(deviations, dtype=float)
    d = np.asarray(weights, dtype=float)
    if f.ndim != 3 or d.shape != (f.shape[0],):
        raise ValueError(f'deviations (K, Nt, d) and weights (K,) mismatch: {f.shape}, {d.shape}')
    if not np.all(np.isfinite(f)) or not np.all(np.isfinite(d)) or np.any(d < 0.0) or d.sum() <= 0.0:
        raise ValueError('deviations must be finite and weights finite, non-negative and not all zero')
    if not 0.0 < explained_variance <= 1.0:
        raise ValueError(f'explained_variance must be in (0, 1], got {explained_variance}')
    dofs = f.shape[2]
    limit = dofs if max_dims is None else int(max_dims)
    if not 1 <= limit <= dofs:
        raise ValueError(f'max_dims must be in [1, {dofs}], got {max_dims}')
    gram = np.einsum('k,kti,ktj->ij', d / d.sum(), f, f)
    values, vectors = np.linalg.eigh(0.5 * (gram + gram.T))
    values, vectors = np.maximum(values[::-1], 0.0), vectors[:, ::-1]
    total = values.sum()
    if total <= 0.0:
        r = 1
    else:
        r = int(np.searchsorted(np.cumsum(values) / total, explained_variance - 1e-12) + 1)
    u = vectors[:, : min(r, limit)]
    pivots = u[np.argmax(np.abs(u), axis=0), np.arange(u.shape[1])]
    return u * np.where(pivots < 0.0, -1.0, 1.0)


def projection_matrix(omega_old: np.ndarray, omega_new: np.ndarray, num_basis: int) -> np.ndarray:
    """M = (Ω̂ᵀ Ω) ⊗ I_Nf, new → old latent weights (docs/design.md §6; exact for orthonormal Ω̂)."""
    omega_old, omega_new = _check_omega(omega_old), _check_omega(omega_new)
    if omega_old.shape != omega_new.shape:
        raise ValueError(f'Omega shapes differ: {omega_old.shape} vs {omega_new.shape}')
    return np.kron(omega_old.T @ omega_new, np.eye(int(num_basis)))


def project(mean_hat: np.ndarray, cov_hat: np.ndarray, M: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """μ = M⁺ μ̂, Σ = M⁺ (Σ̂ + (Mμ − μ̂)(Mμ − μ̂)ᵀ) M⁺ᵀ (46–47), minimizing KL(p̂ ‖ N(Mμ, MΣMᵀ))."""
    mean_hat = np.asarray(mean_hat, dtype=float)
    cov_hat = np.asarray(cov_hat, dtype=float)
    M = np.asarray(M, dtype=float)
    n = mean_hat.size
    if mean_hat.ndim != 1 or cov_hat.shape != (n, n) or M.shape[0] != n:
        raise ValueError(f'shapes mismatch: mean {mean_hat.shape}, cov {cov_hat.shape}, M {M.shape}')
    m_pinv = np.linalg.pinv(M)
    mean = m_pinv @ mean_hat
    resid = M @ mean - mean_hat
    cov = m_pinv @ (cov_hat + np.outer(resid, resid)) @ m_pinv.T
    return mean, 0.5 * (cov + cov.T)


@dataclass(frozen=True)
class ExplorationSchedule:
    """σ_f² decaying per update: σ_f²(u) = sigma_f_sq · decay^u (docs/design.md §6)."""

    sigma_f_sq: float = 100.0
    decay: float = 0.9

    def __post_init__(self) -> None:
        if not np.isfinite(self.sigma_f_sq) or self.sigma_f_sq < 0.0:
            raise ValueError(f'sigma_f_sq must be >= 0, got {self.sigma_f_sq}')
        if not 0.0 < self.decay <= 1.0:
            raise ValueError(f'decay must be in (0, 1], got {self.decay}')

    def at(self, update_index: int) -> float:
        """σ_f² for update `update_index` (0-based)."""
        if int(update_index) != update_index or update_index < 0:
            raise ValueError(f'update_index must be a non-negative integer, got {update_index}')
        return float(self.sigma_f_sq * self.decay ** int(update_index))

    def sample(self, rng: np.random.Generator, update_index: int, num_samples: int, num_params: int) -> np.ndarray:
        """ξ ~ N(0, σ_f² I), shape (K, d·Nf), for update `update_index`."""
        return np.sqrt(self.at(update_index)) * rng.standard_normal((int(num_samples), int(num_params)))
