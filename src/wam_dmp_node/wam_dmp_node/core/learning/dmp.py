"""Discrete DMPs: basis, regularized fitting and batch integration (docs/design.md §4.2–4.5).

Time is normalized by τ = Nt·dt (the thesis uses τ = 1 with T = 0:dt:1−dt).
Integration is the semi-implicit Euler scheme of docs/design.md §4.4 (thesis 14–16), which
is linear in the forcing term and time-invariant; the model therefore precomputes its impulse
response once (one Euler run; the response to a kick at step m is the same sequence shifted by m,
so the Nt x Nt response matrix is Toeplitz) and generates any batch of rollouts with a few matrix
products.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from scipy.linalg import toeplitz

from wam_dmp_node.core.learning.demonstration import Demonstration

# Below this |g − y0| the (g − y0) amplitude factor of (11) is ill-conditioned.
_MIN_AMPLITUDE = 1e-6


@dataclass(frozen=True)
class DmpConfig:
    """DMP hyper-parameters; defaults from the thesis main script (docs/design.md §4.2–4.3)."""

    num_basis: int = 10
    alpha_z: float = 12.0
    beta_z: float = 3.0
    alpha_x: float = 2.5
    regularization: float = 0.1
    amplitude_scaling: bool = False

    def __post_init__(self) -> None:
        if int(self.num_basis) != self.num_basis or self.num_basis < 2:
            raise ValueError(f'num_basis must be an integer >= 2, got {self.num_basis}')
        for name in ('alpha_z', 'beta_z', 'alpha_x'):
            value = getattr(self, name)
            if not np.isfinite(value) or value <= 0.0:
                raise ValueError(f'{name} must be positive, got {value}')
        if not np.isfinite(self.regularization) or self.regularization < 0.0:
            raise ValueError(f'regularization must be >= 0, got {self.regularization}')


@dataclass(frozen=True, eq=False)
class Rollouts:
    """A batch of K integrated trajectories, each array of shape (K, Nt, d)."""

    positions: np.ndarray
    velocities: np.ndarray
    accelerations: np.ndarray


def basis_matrix(num_steps: int, dt: float, tau: float, config: DmpConfig) -> np.ndarray:
    """H (Nt, Nf), H_ij = h_j(x_i) with x_i = exp(−α_x i·dt/τ) (docs/design.md §4.2, (29–33)).

    Centers C_j = exp(−α_x j/(Nf+1)), widths D_j = ((C_{j+1} − C_j)/0.55)²,
    D_Nf = D_{Nf−1}; h_j(x) = x φ_j(x)/Σ_k φ_k(x), φ_j(x) = exp(−(x − C_j)²/D_j)
    (the corrected (32) of docs/design.md §4.6).
    """
    if num_steps < 1 or not (dt > 0.0 and tau > 0.0):
        raise ValueError(f'need num_steps >= 1, dt > 0, tau > 0; got {num_steps}, {dt}, {tau}')
    nf = config.num_basis
    x = np.exp(-config.alpha_x * dt * np.arange(num_steps) / tau)
    centers = np.exp(-config.alpha_x * np.arange(1, nf + 1) / (nf + 1))
    widths = (np.diff(centers) / 0.55) ** 2
    widths = np.append(widths, widths[-1])
    log_phi = -((x[:, None] - centers[None, :]) ** 2) / widths[None, :]
    # Normalizing in log space keeps Σφ from underflowing far from all centers.
    phi = np.exp(log_phi - log_phi.max(axis=1, keepdims=True))
    return x[:, None] * phi / phi.sum(axis=1, keepdims=True)


def regularized_pinv(H: np.ndarray, lam: float) -> np.ndarray:
    """A = Σ_k s_k/(s_k² + λ²) v_k u_kᵀ, the Tikhonov pseudo-inverse (docs/design.md §4.3, `pesos`)."""
    H = np.asarray(H, dtype=float)
    if H.ndim != 2:
        raise ValueError(f'H must be 2-D, got shape {H.shape}')
    if not np.isfinite(lam) or lam < 0.0:
        raise ValueError(f'lam must be >= 0, got {lam}')
    u, s, vt = np.linalg.svd(H, full_matrices=False)
    denom = s**2 + lam**2
    gain = np.divide(s, denom, out=np.zeros_like(s), where=denom > 0.0)
    return (vt.T * gain) @ u.T


def _euler_steps(
    y0: np.ndarray,
    yd0: np.ndarray,
    ydd0: np.ndarray,
    goal: np.ndarray,
    forcing: np.ndarray,
    tau: float,
    dt: float,
    config: DmpConfig,
) -> Rollouts:
    """docs/design.md §4.4 on a batch (K, Nt, d); used to build the model's impulse response."""
    k, nt, d = forcing.shape
    pos = np.empty((k, nt, d))
    vel = np.empty((k, nt, d))
    acc = np.empty((k, nt, d))
    pos[:, 0], vel[:, 0], acc[:, 0] = y0, yd0, ydd0
    az, bz, tau2 = config.alpha_z, config.beta_z, tau * tau
    for i in range(1, nt):
        acc[:, i] = (az * (bz * (goal - pos[:, i - 1]) - tau * vel[:, i - 1]) + forcing[:, i - 1]) / tau2
        vel[:, i] = vel[:, i - 1] + dt * acc[:, i]
        pos[:, i] = pos[:, i - 1] + dt * vel[:, i]
    return Rollouts(pos, vel, acc)


def _lower_toeplitz(column: np.ndarray) -> np.ndarray:
    """L[i, m] = column[i − m] for i >= m, else 0."""
    return toeplitz(column, np.zeros_like(column))


@dataclass(frozen=True, eq=False)
class DmpModel:
    """A fitted d-DOF DMP (docs/design.md §4.2–4.5); build it with `fit_dmp`.

    theta0 stacks joints in blocks, θ[j·Nf + i] = w_{i,j} (34–35).
    """

    config: DmpConfig
    y0: np.ndarray
    start_velocity: np.ndarray
    start_acceleration: np.ndarray
    goal: np.ndarray
    tau: float
    dt: float
    num_steps: int
    joint_names: tuple[str, ...]
    H: np.ndarray
    theta0: np.ndarray
    target_forcing: np.ndarray
    fit_rms: float = float('nan')
    # Impulse response of docs/design.md §4.4: state_i = free_i + Σ_m L[i, m] f_m per joint,
    # L[i, m] = h[i − m] (zero above the diagonal); h per position, velocity, acceleration.
    _free: Rollouts = field(init=False, repr=False)
    _kick: tuple[np.ndarray, np.ndarray, np.ndarray] = field(init=False, repr=False)
    _basis_response: tuple[np.ndarray, np.ndarray, np.ndarray] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        nt, d = self.num_steps, self.num_dofs
        free = _euler_steps(
            self.y0,
            self.start_velocity,
            self.start_acceleration,
            self.goal,
            np.zeros((1, nt, d)),
            self.tau,
            self.dt,
            self.config,
        )
        zero = np.zeros(1)
        kick = np.zeros((1, nt, 1))
        kick[0, 0, 0] = 1.0
        unit = _euler_steps(zero, zero, zero, zero, kick, self.tau, self.dt, self.config)
        # Exactly the columns of an Euler run per kick: before its kick a run is exact zeros.
        h = tuple(a[0, :, 0].copy() for a in (unit.positions, unit.velocities, unit.accelerations))
        object.__setattr__(self, '_free', Rollouts(free.positions[0], free.velocities[0], free.accelerations[0]))
        object.__setattr__(self, '_kick', h)
        # One Nt x Nt matrix at a time: the basis response is all integrate() needs.
        object.__setattr__(self, '_basis_response', tuple(_lower_toeplitz(c) @ self.H for c in h))

    @cached_property
    def _impulse(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The three Nt x Nt response matrices L, built on the first integrate_forcing()."""
        return tuple(_lower_toeplitz(c) for c in self._kick)

    @property
    def num_dofs(self) -> int:
        """d, the number of joints."""
        return int(self.y0.size)

    @property
    def num_params(self) -> int:
        """d·Nf, the length of θ."""
        return self.num_dofs * self.config.num_basis

    @property
    def t(self) -> np.ndarray:
        """Sample times i·dt, i = 0..Nt−1."""
        return self.dt * np.arange(self.num_steps)

    @property
    def amplitude(self) -> np.ndarray:
        """Per-joint factor on the forcing term: (g − y0) if amplitude_scaling, else 1 (docs/design.md §4.2)."""
        if self.config.amplitude_scaling:
            return self.goal - self.y0
        return np.ones(self.num_dofs)

    def _weights(self, theta: np.ndarray) -> np.ndarray:
        """θ (K, d·Nf) or (d·Nf,) as one (Nf, K·d) matrix, scaled by `amplitude`."""
        theta = np.asarray(theta, dtype=float)
        if theta.ndim == 1:
            theta = theta[None, :]
        if theta.ndim != 2 or theta.shape[1] != self.num_params:
            raise ValueError(f'theta must have shape (K, {self.num_params}) or ({self.num_params},), got {theta.shape}')
        k, nf = theta.shape[0], self.config.num_basis
        w = theta.reshape(k, self.num_dofs, nf).transpose(2, 0, 1) * self.amplitude
        return w.reshape(nf, k * self.num_dofs)

    def _batch(self, columns: np.ndarray) -> np.ndarray:
        """(Nt, K·d) -> (K, Nt, d): one GEMM per output beats K small products."""
        return columns.reshape(self.num_steps, -1, self.num_dofs).transpose(1, 0, 2)

    def forcing(self, theta: np.ndarray) -> np.ndarray:
        """f_i = (I_d ⊗ h(x_i)ᵀ) θ (12, 36), scaled by `amplitude`; shape (K, Nt, d)."""
        return self._batch(self.H @ self._weights(theta))

    def integrate_forcing(self, forcing: np.ndarray) -> Rollouts:
        """Integrate forcing terms (K, Nt, d) by docs/design.md §4.4, f_{i−1} driving step i.

        Exact linear form of the semi-implicit Euler loop; a (Nt, d) input is
        treated as K = 1.
        """
        f = np.asarray(forcing, dtype=float)
        if f.ndim == 2:
            f = f[None]
        if f.ndim != 3 or f.shape[1:] != (self.num_steps, self.num_dofs):
            raise ValueError(f'forcing must have shape (K, {self.num_steps}, {self.num_dofs}), got {f.shape}')
        cols = f.transpose(1, 0, 2).reshape(self.num_steps, -1)
        free = (self._free.positions, self._free.velocities, self._free.accelerations)
        return Rollouts(*(self._batch(L @ cols) + base for base, L in zip(free, self._impulse)))

    def integrate(self, theta: np.ndarray) -> Rollouts:
        """Rollouts of parameter vectors θ, (K, d·Nf) or (d·Nf,) (docs/design.md §4.4–4.5)."""
        w = self._weights(theta)
        free = (self._free.positions, self._free.velocities, self._free.accelerations)
        return Rollouts(*(self._batch(G @ w) + base for base, G in zip(free, self._basis_response)))


def target_forcing(demo: Demonstration, tau: float, config: DmpConfig) -> np.ndarray:
    """f_i = τ²ÿ_i − α_z(β_z(g − y_i) − τẏ_i), g = last demo position (docs/design.md §4.2), (Nt, d)."""
    g = demo.positions[-1]
    return tau**2 * demo.accelerations - config.alpha_z * (config.beta_z * (g - demo.positions) - tau * demo.velocities)


def fit_dmp(demo: Demonstration, config: DmpConfig | None = None) -> DmpModel:
    """Fit W = A F with A the Tikhonov pseudo-inverse of H (docs/design.md §4.3, thesis `pesos`)."""
    config = DmpConfig() if config is None else config
    if not demo.is_uniform:
        raise ValueError('demonstration samples are not equally spaced; resample() it first')
    if demo.num_steps < 3:
        raise ValueError(f'need at least 3 samples to fit a DMP, got {demo.num_steps}')
    dt, tau = demo.dt, demo.duration
    y0, g = demo.positions[0], demo.positions[-1]
    f_target = target_forcing(demo, tau, config)
    f = f_target
    if config.amplitude_scaling:
        amp = g - y0
        bad = np.flatnonzero(np.abs(amp) < _MIN_AMPLITUDE)
        if bad.size:
            names = [demo.joint_names[j] for j in bad]
            raise ValueError(f'amplitude_scaling needs g != y0; joints {names} have |g - y0| < {_MIN_AMPLITUDE}')
        f = f_target / amp
    H = basis_matrix(demo.num_steps, dt, tau, config)
    w = regularized_pinv(H, config.regularization) @ f  # (Nf, d)
    model = DmpModel(
        config=config,
        y0=y0.copy(),
        start_velocity=demo.velocities[0].copy(),
        start_acceleration=demo.accelerations[0].copy(),
        goal=g.copy(),
        tau=tau,
        dt=dt,
        num_steps=demo.num_steps,
        joint_names=demo.joint_names,
        H=H,
        theta0=w.T.ravel(),
        target_forcing=f_target,
    )
    refit = model.integrate(model.theta0).positions[0]
    object.__setattr__(model, 'fit_rms', float(np.sqrt(np.mean((refit - demo.positions) ** 2))))
    return model
