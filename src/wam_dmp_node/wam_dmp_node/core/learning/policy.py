"""Episodic policy search over DMP weights: REPS and WMLPS (docs/design.md §5).

Rollout weights come from `reps_weights` (thesis (6), `REPS` script) or
`wmlps_weights` (thesis (1)–(2), `policy` script); `GaussianPolicy.update`
turns them into the weighted mean and covariance of docs/design.md §5.1.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import brentq


@dataclass(frozen=True)
class UpdateInfo:
    """Per-update report (docs/design.md §5.1, 5.3): temperature, KL of the weights, ESS, rejections."""

    eta: float
    kl: float
    ess: float
    eta_at_bound: bool
    num_valid: int
    rejected: list[tuple[int, str]] = field(default_factory=list)


def _split_rewards(rewards: np.ndarray) -> tuple[np.ndarray, np.ndarray, list[tuple[int, str]]]:
    """Validate the reward vector; NaN/inf rollouts are rejected with a reason (docs/design.md §5.3)."""
    r = np.asarray(rewards, dtype=float)
    if r.ndim != 1 or r.size == 0:
        raise ValueError(f'rewards must be a non-empty 1-D array, got shape {r.shape}')
    valid = np.isfinite(r)
    rejected = [(int(k), f'reward is {float(r[k])}') for k in np.flatnonzero(~valid)]
    return r, valid, rejected


def _weight_stats(valid_weights: np.ndarray) -> tuple[float, float]:
    """Discrete KL Σ p log(N p) against the uniform over the N valid rollouts, and ESS = 1/Σp²."""
    positive = valid_weights[valid_weights > 0.0]
    p = positive / positive.sum()
    return float(np.sum(p * np.log(valid_weights.size * p))), float(1.0 / np.sum(p**2))


def _logsumexp(a: np.ndarray) -> float:
    """Log Σ exp(a), shifted by the maximum (the dual is evaluated in every Brent step: no overhead)."""
    top = a.max()
    return float(top + np.log(np.exp(a - top).sum()))


def reps_dual(
    eta: float, normalized_rewards: np.ndarray, epsilon: float, log_base: np.ndarray | None = None
) -> tuple[float, float]:
    """g(η) of thesis (6) in log-sum-exp form and its derivative g'(η) = ε − KL(p_η ‖ q).

    q is the distribution the rollouts stand for: uniform, or the self-normalized importance
    weights exp(log_base) of re-used rollouts (docs/design.md §5.4), g(η) = εη + η log Σ q_k e^{R_k/η}.
    """
    a = normalized_rewards - normalized_rewards.max()
    log_q = np.full(a.size, -np.log(a.size)) if log_base is None else log_base - _logsumexp(log_base)
    lse = _logsumexp(a / eta + log_q)
    g = epsilon * eta + eta * lse + normalized_rewards.max()
    p = np.exp(a / eta + log_q - lse)
    return float(g), float(epsilon + lse - np.dot(p, a) / eta)


def _base_weights(base: np.ndarray | None, size: int) -> np.ndarray:
    """Importance weights q_k ≥ 0 of the rollouts (ones when none are re-used)."""
    if base is None:
        return np.ones(size)
    q = np.asarray(base, dtype=float)
    if q.shape != (size,) or not np.all(np.isfinite(q)) or np.any(q < 0.0):
        raise ValueError(f'base weights must be {size} finite non-negative values')
    return q


def reps_weights(
    rewards: np.ndarray,
    epsilon: float = 0.5,
    eta_bounds: tuple[float, float] = (5e-4, 100.0),
    base: np.ndarray | None = None,
) -> tuple[np.ndarray, UpdateInfo]:
    """REPS rollout weights d_k = q_k exp((R'_k − max R')/η*) (docs/design.md §5.1, 5.4, thesis (6)).

    Rewards are rescaled to [0, 1]; η* minimizes the convex dual g on
    `eta_bounds`. Since g'(η) = ε − KL(p_η ‖ q) is increasing, η* is the
    bracketed root of g' (Brent), or the bound where g' does not change sign.
    q is uniform, or ``base``: the importance weights of re-used rollouts.
    Rejected (non-finite) rollouts and those with q_k = 0 get weight 0;
    identical rewards give the weights q with η reported at the upper bound.
    """
    if not np.isfinite(epsilon) or epsilon <= 0.0:
        raise ValueError(f'epsilon must be positive, got {epsilon}')
    lo, hi = float(eta_bounds[0]), float(eta_bounds[1])
    if not (0.0 < lo < hi < np.inf):
        raise ValueError(f'eta_bounds must satisfy 0 < lo < hi < inf, got {eta_bounds}')
    r, valid, rejected = _split_rewards(rewards)
    q = _base_weights(base, r.size)
    valid &= q > 0.0
    weights = np.zeros(r.size)
    num_valid = int(valid.sum())
    if num_valid == 0:
        return weights, UpdateInfo(float('nan'), 0.0, 0.0, False, 0, rejected)
    rv, log_q = r[valid], np.log(q[valid])
    spread = rv.max() - rv.min()
    if spread <= 0.0:
        weights[valid] = q[valid]
        kl, ess = _weight_stats(weights[valid])
        return weights, UpdateInfo(hi, kl, ess, False, num_valid, rejected)
    rn = (rv - rv.min()) / spread

    def slope(eta: float) -> float:
        return reps_dual(eta, rn, epsilon, log_q)[1]

    if slope(lo) >= 0.0:
        eta = lo
    elif slope(hi) <= 0.0:
        eta = hi
    else:
        eta = brentq(slope, lo, hi, xtol=1e-14, rtol=1e-12, maxiter=200)
    log_w = (rn - rn.max()) / eta + log_q
    weights[valid] = np.exp(log_w - log_w.max())
    kl, ess = _weight_stats(weights[valid])
    return weights, UpdateInfo(float(eta), kl, ess, eta in (lo, hi), num_valid, rejected)


def wmlps_weights(
    rewards: np.ndarray, beta: float = 1.0, base: np.ndarray | None = None
) -> tuple[np.ndarray, UpdateInfo]:
    """WMLPS weights d_k = q_k exp(β(R_k − max R)) (docs/design.md §5.2; β = 1 is the thesis's exp(R_k)).

    q as in `reps_weights`: ones, or the importance weights of re-used rollouts (§5.4).
    """
    if not np.isfinite(beta) or beta <= 0.0:
        raise ValueError(f'beta must be positive, got {beta}')
    return _exponential_weights(rewards, beta, 1.0 / beta, base, rescale=False)


def pibb_weights(
    rewards: np.ndarray, eliteness: float = 10.0, base: np.ndarray | None = None
) -> tuple[np.ndarray, UpdateInfo]:
    """PI^BB weights d_k = q_k exp(h (R_k − max R)/(max R − min R)) (Stulp & Sigaud 2013; docs/design.md §5.5).

    h, the eliteness, sets how much the best rollouts dominate; identical rewards give the weights q.
    """
    if not np.isfinite(eliteness) or eliteness <= 0.0:
        raise ValueError(f'eliteness must be positive, got {eliteness}')
    return _exponential_weights(rewards, eliteness, 1.0 / eliteness, base, rescale=True)


def _exponential_weights(
    rewards: np.ndarray, gain: float, eta: float, base: np.ndarray | None, rescale: bool
) -> tuple[np.ndarray, UpdateInfo]:
    """d_k = q_k exp(gain (R_k − max R)), R rescaled to [0, 1] first if ``rescale``."""
    r, valid, rejected = _split_rewards(rewards)
    q = _base_weights(base, r.size)
    valid &= q > 0.0
    weights = np.zeros(r.size)
    num_valid = int(valid.sum())
    if num_valid == 0:
        return weights, UpdateInfo(eta, 0.0, 0.0, False, 0, rejected)
    rv = r[valid]
    spread = rv.max() - rv.min()
    if rescale:
        rv = (rv - rv.min()) / spread if spread > 0.0 else np.zeros_like(rv)
    log_w = gain * (rv - rv.max()) + np.log(q[valid])
    weights[valid] = np.exp(log_w - log_w.max())
    kl, ess = _weight_stats(weights[valid])
    return weights, UpdateInfo(eta, kl, ess, False, num_valid, rejected)


def importance_weights(log_target: np.ndarray, log_proposal: np.ndarray, min_ess: float) -> np.ndarray | None:
    """q_k = min(1, p_new(θ_k)/p_old(θ_k)) of re-used rollouts, or None when their ESS is below ``min_ess`` × K.

    (docs/design.md §5.4.) Truncated at 1, an old rollout never counts for more than a new one
    (truncated importance sampling, Ionides 2008); the floor on the effective sample size
    (Σq)²/Σq² keeps an update from resting on one or two old rollouts the policy has left.
    """
    log_q = np.asarray(log_target, dtype=float) - np.asarray(log_proposal, dtype=float)
    if log_q.ndim != 1 or log_q.size == 0 or not np.all(np.isfinite(log_q)):
        return None
    log_q = np.minimum(log_q, 0.0)
    ess = np.exp(2.0 * _logsumexp(log_q) - _logsumexp(2.0 * log_q))
    return np.exp(log_q) if ess >= min_ess * log_q.size else None


def repair_spd(cov: np.ndarray, min_eigenvalue: float) -> np.ndarray:
    """Symmetrize and floor the eigenvalues at min_eigenvalue (docs/design.md §5.1)."""
    sym = 0.5 * (cov + cov.T)
    vals, vecs = np.linalg.eigh(sym)
    if vals.min() >= min_eigenvalue:
        return sym
    return (vecs * np.maximum(vals, min_eigenvalue)) @ vecs.T


def weighted_gaussian(
    samples: np.ndarray, weights: np.ndarray, min_eigenvalue: float = 1e-8, repair: bool = True
) -> tuple[np.ndarray, np.ndarray]:
    """μ = Σ d_k θ_k / Σ d_k, Σ = Σ d_k (θ_k − μ)(θ_k − μ)ᵀ / Z, Z = ((Σd)² − Σd²)/Σd (docs/design.md §5.1).

    Needs at least two rollouts with positive weight (otherwise Z = 0).
    """
    x = np.asarray(samples, dtype=float)
    d = np.asarray(weights, dtype=float)
    if x.ndim != 2 or d.shape != (x.shape[0],):
        raise ValueError(f'samples (K, n) and weights (K,) mismatch: {x.shape}, {d.shape}')
    if not np.all(np.isfinite(d)) or np.any(d < 0.0):
        raise ValueError('weights must be finite and non-negative')
    if not (min_eigenvalue > 0.0):
        raise ValueError(f'min_eigenvalue must be positive, got {min_eigenvalue}')
    keep = d > 0.0
    if keep.sum() < 2:
        raise ValueError(f'need at least 2 rollouts with positive weight, got {int(keep.sum())}')
    x, d = x[keep], d[keep]
    if not np.all(np.isfinite(x)):
        raise ValueError('samples with positive weight must be finite')
    # Rescaling by the max weight keeps the sums O(1) without changing μ or Σ.
    d = d / d.max()
    total = d.sum()
    mean = d @ x / total
    centered = x - mean
    z = (total**2 - np.sum(d**2)) / total
    cov = (centered.T * d) @ centered / z
    return mean, repair_spd(cov, min_eigenvalue) if repair else cov


@dataclass(frozen=True, eq=False)
class GaussianPolicy:
    """θ ~ N(mean, cov) over DMP (or latent) weights (docs/design.md §5)."""

    mean: np.ndarray
    cov: np.ndarray
    _factor: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        mean = np.asarray(self.mean, dtype=float)
        cov = np.asarray(self.cov, dtype=float)
        if mean.ndim != 1 or cov.shape != (mean.size, mean.size):
            raise ValueError(f'mean (n,) and cov (n, n) mismatch: {mean.shape}, {cov.shape}')
        if not (np.all(np.isfinite(mean)) and np.all(np.isfinite(cov))):
            raise ValueError('mean and cov must be finite')
        if not np.allclose(cov, cov.T, rtol=1e-10, atol=1e-12 * max(1.0, np.abs(cov).max())):
            raise ValueError('cov must be symmetric')
        cov = 0.5 * (cov + cov.T)
        vals, vecs = np.linalg.eigh(cov)
        if vals.min() <= 0.0:
            raise ValueError(f'cov must be positive definite (min eigenvalue {vals.min():.3g})')
        object.__setattr__(self, 'mean', mean)
        object.__setattr__(self, 'cov', cov)
        # Eigen-factor rather than Cholesky: robust for badly conditioned but SPD cov.
        object.__setattr__(self, '_factor', vecs * np.sqrt(vals))

    @classmethod
    def isotropic(cls, mean: np.ndarray, variance: float) -> 'GaussianPolicy':
        """N(μ0, σ0² I) (docs/design.md §5: σ0² = 5000 full weights, 1000 latent in the thesis)."""
        mean = np.asarray(mean, dtype=float)
        if not np.isfinite(variance) or variance <= 0.0:
            raise ValueError(f'variance must be positive, got {variance}')
        return cls(mean, variance * np.eye(mean.size))

    @property
    def dim(self) -> int:
        """n, the number of parameters."""
        return int(self.mean.size)

    def log_density(self, samples: np.ndarray) -> np.ndarray:
        """Log N(θ_k; μ, Σ) of samples (K, n), up to the constant −n/2 log 2π (ratios only need that)."""
        x = np.atleast_2d(np.asarray(samples, dtype=float)) - self.mean
        scale = np.linalg.norm(self._factor, axis=0)  # the factor is V diag(√λ): its columns' norms are √λ
        z = (x @ self._factor) / scale**2
        return -0.5 * np.sum(z * z, axis=1) - np.sum(np.log(scale))

    def sample(self, rng: np.random.Generator, num_samples: int) -> np.ndarray:
        """Draw (K, n) samples."""
        if int(num_samples) != num_samples or num_samples < 1:
            raise ValueError(f'num_samples must be a positive integer, got {num_samples}')
        z = rng.standard_normal((int(num_samples), self.dim))
        return self.mean + z @ self._factor.T

    def update(
        self,
        samples: np.ndarray,
        weights: np.ndarray,
        min_eigenvalue: float = 1e-8,
        shrinkage: float = 0.0,
        shrink_to: np.ndarray | None = None,
    ) -> 'GaussianPolicy':
        """Weighted ML update (docs/design.md §5.1); unchanged if < 2 rollouts carry weight (docs/design.md §5.3).

        With ``shrinkage`` λ > 0 the covariance is (1 − λ) Σ_weighted + λ ``shrink_to`` (§5.4), positive
        definite since ``shrink_to`` is.
        """
        x = np.asarray(samples, dtype=float)
        d = np.asarray(weights, dtype=float)
        if x.ndim != 2 or x.shape[1] != self.dim or d.shape != (x.shape[0],):
            raise ValueError(f'samples must be (K, {self.dim}) with weights (K,), got {x.shape}, {d.shape}')
        if not np.all(np.isfinite(d)) or np.any(d < 0.0):
            raise ValueError('weights must be finite and non-negative')
        # A rollout whose parameters are non-finite cannot be averaged in (docs/design.md §5.3).
        usable = (d > 0.0) & np.all(np.isfinite(x), axis=1)
        if usable.sum() < 2:
            return self
        if shrinkage:
            mean, cov = weighted_gaussian(x[usable], d[usable], min_eigenvalue, repair=False)
            return GaussianPolicy(mean, (1.0 - shrinkage) * cov + shrinkage * np.asarray(shrink_to, dtype=float))
        mean, cov = weighted_gaussian(x[usable], d[usable], min_eigenvalue)
        return GaussianPolicy(mean, cov)
