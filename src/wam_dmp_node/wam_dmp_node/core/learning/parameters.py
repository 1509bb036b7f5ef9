"""DMP parameter sets as exchanged between nodes: weights, gains, start, goal, timing.

A parameter set fully determines a trajectory (docs/design.md §4.4); `DmpParameterSet.model`
rebuilds the DmpModel that integrates it, without the demonstration it came from.
With a coordination matrix the weights are latent (42): per joint the forcing
weights are w_j = Σ_k Ω_jk θ_k, i.e. θ_full = (Ω ⊗ I_Nf) θ_latent.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from wam_dmp_node.core.learning.demonstration import Demonstration
from wam_dmp_node.core.learning.dmp import DmpConfig, DmpModel, Rollouts, basis_matrix, fit_dmp


@dataclass(frozen=True, eq=False)
class DmpParameterSet:
    """Everything needed to integrate one DMP (the DmpParameters message, as arrays)."""

    joint_names: tuple[str, ...]
    config: DmpConfig
    weights: np.ndarray
    start: np.ndarray
    start_velocity: np.ndarray
    goal: np.ndarray
    duration: float
    dt: float
    coordination: np.ndarray | None = None

    def __post_init__(self) -> None:
        names = tuple(self.joint_names)
        d = len(names)
        if d == 0 or not all(isinstance(n, str) and n for n in names) or len(set(names)) != d:
            raise ValueError(f'joint_names must be non-empty, unique strings, got {list(names)}')
        object.__setattr__(self, 'joint_names', names)
        for name in ('start', 'goal', 'start_velocity'):
            value = np.asarray(getattr(self, name), dtype=float).reshape(-1)
            if name == 'start_velocity' and value.size == 0:
                value = np.zeros(d)
            if value.size != d:
                raise ValueError(f'{name} has {value.size} values for {d} joints')
            object.__setattr__(self, name, value)
        for name in ('duration', 'dt'):
            value = float(getattr(self, name))
            if not np.isfinite(value) or value <= 0.0:
                raise ValueError(f'{name} must be a positive finite number, got {value}')
        if self.dt > self.duration:
            raise ValueError(f'dt {self.dt} exceeds the duration {self.duration}')
        steps = self.duration / self.dt
        if abs(steps - round(steps)) > 1e-6 * steps:
            raise ValueError(f'duration {self.duration} is not a whole number of dt {self.dt} steps')
        columns = d
        if self.coordination is not None:
            omega = np.asarray(self.coordination, dtype=float)
            if omega.ndim != 2 or omega.shape[0] != d or not 1 <= omega.shape[1] <= d:
                raise ValueError(f'coordination matrix must be {d} x r with 1 <= r <= {d}, got {omega.shape}')
            object.__setattr__(self, 'coordination', omega)
            columns = omega.shape[1]
        weights = np.asarray(self.weights, dtype=float).reshape(-1)
        expected = columns * self.config.num_basis
        if weights.size != expected:
            raise ValueError(
                f'expected {expected} weights ({columns} x {self.config.num_basis} basis), got {weights.size}'
            )
        object.__setattr__(self, 'weights', weights)
        for name in ('weights', 'start', 'goal', 'start_velocity'):
            if not np.all(np.isfinite(getattr(self, name))):
                raise ValueError(f'{name} contains NaN or inf')
        if self.coordination is not None and not np.all(np.isfinite(self.coordination)):
            raise ValueError('coordination matrix contains NaN or inf')

    @property
    def num_steps(self) -> int:
        """Nt = τ/dt samples (docs/design.md §4.4: t_i = i·dt, i = 0..Nt−1)."""
        return int(round(self.duration / self.dt))

    @property
    def joint_weights(self) -> np.ndarray:
        """Per-joint stacked weights θ[j·Nf + i] (the latent ones mapped through Ω)."""
        if self.coordination is None:
            return self.weights
        nf = self.config.num_basis
        return (self.coordination @ self.weights.reshape(-1, nf)).reshape(-1)

    def model(self) -> DmpModel:
        """The DmpModel that integrates this parameter set."""
        d, nt = len(self.joint_names), self.num_steps
        return DmpModel(
            config=self.config,
            y0=self.start,
            start_velocity=self.start_velocity,
            start_acceleration=np.zeros(d),
            goal=self.goal,
            tau=float(self.duration),
            dt=float(self.dt),
            num_steps=nt,
            joint_names=self.joint_names,
            H=basis_matrix(nt, self.dt, self.duration, self.config),
            theta0=self.joint_weights,
            target_forcing=np.zeros((nt, d)),
        )

    def integrate(self) -> Rollouts:
        """The trajectory (K = 1) of this parameter set."""
        return self.model().integrate(self.joint_weights)


def parameters_of(model: DmpModel, theta: np.ndarray | None = None) -> DmpParameterSet:
    """The parameter set of a fitted model (its fitted weights unless theta is given)."""
    weights = model.theta0 if theta is None else np.asarray(theta, dtype=float)
    return DmpParameterSet(
        joint_names=model.joint_names,
        config=model.config,
        weights=weights,
        start=model.y0,
        start_velocity=model.start_velocity,
        goal=model.goal,
        duration=model.tau,
        dt=model.dt,
    )


def fit_parameters(demo: Demonstration, config: DmpConfig) -> tuple[DmpParameterSet, float]:
    """Fit a demonstration (docs/design.md §4.3) and return its parameter set and the refit's RMS (rad)."""
    model = fit_dmp(demo, config)
    return parameters_of(model), model.fit_rms


def config_with_defaults(
    num_basis: int = 0,
    regularization: float = 0.0,
    alpha_z: float = 0.0,
    beta_z: float = 0.0,
    alpha_x: float = 0.0,
    amplitude_scaling: bool = False,
) -> DmpConfig:
    """A DmpConfig where 0 means the default of docs/design.md §4.2–4.3 (as in the service requests).

    A negative regularization asks for none (λ = 0), since 0 already means the default λ = 0.1.
    """
    base = DmpConfig()
    alpha_z = alpha_z or base.alpha_z
    lam = base.regularization if regularization == 0 else max(float(regularization), 0.0)
    return replace(
        base,
        num_basis=int(num_basis) or base.num_basis,
        regularization=lam,
        alpha_z=float(alpha_z),
        beta_z=float(beta_z) or alpha_z / 4.0,
        alpha_x=float(alpha_x) or base.alpha_x,
        amplitude_scaling=bool(amplitude_scaling),
    )
