"""What an episode learns and how (docs/design.md §5–7, 9.2): its configuration and learning-curve records."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np

from wam_dmp_node.core.learning.tasks import ARMS, Task

ALGORITHMS = ('reps', 'wmlps')
REDUCTIONS = ('none', 'coordination', 'symmetry')
ARM_DOFS = 7


@dataclass(frozen=True)
class EpisodeConfig:
    """What to learn and how. Zero (or None) means the task's default from config/tasks.yaml.

    sigma_f_sq, sigma_f_decay, regularization and center_forcing take None for
    the default, since zero / False are meaningful values for them (sigma_f_sq
    = 0 is the thesis code without Sigma_f). sigma0_sq is the initial variance
    of the searched weights: full or latent default depending on reduction.
    """

    task: str = 'via_point'
    algorithm: str = 'reps'
    reduction: str = 'none'
    latent_dims: int = 0
    num_updates: int = 0
    rollouts_per_update: int = 0
    epsilon: float = 0.0
    sigma0_sq: float = 0.0
    sigma_f_sq: float | None = None
    sigma_f_decay: float | None = None
    num_basis: int = 0
    regularization: float | None = None
    center_forcing: bool | None = None
    wmlps_beta: float = 0.0
    leader: str = 'left'
    seed: int = 0
    task_params: Mapping[str, Any] = field(default_factory=dict)

    def resolve(self, task: Task) -> 'EpisodeConfig':
        """Fill defaults from ``task`` and validate (ValueError on bad values)."""
        if self.algorithm not in ALGORITHMS:
            raise ValueError(f'unknown algorithm {self.algorithm!r}; choose one of {", ".join(ALGORITHMS)}')
        if self.reduction not in REDUCTIONS:
            raise ValueError(f'unknown reduction {self.reduction!r}; choose one of {", ".join(REDUCTIONS)}')
        if self.leader not in ARMS:
            raise ValueError(f'leader must be one of {ARMS}, got {self.leader!r}')
        for name in ('latent_dims', 'num_updates', 'rollouts_per_update', 'num_basis', 'seed'):
            value = getattr(self, name)
            if int(value) != value or value < 0:
                raise ValueError(f'{name} must be a non-negative integer, got {value!r}')
        for name in ('epsilon', 'sigma0_sq', 'wmlps_beta'):
            value = getattr(self, name)
            if not np.isfinite(value) or value < 0:
                raise ValueError(f'{name} must be finite and >= 0 (0 = task default), got {value!r}')
        d = task.defaults
        if self.reduction == 'symmetry':
            if task.arms != ARMS:
                raise ValueError(f'symmetric learning needs a two-arm task; {task.name!r} uses {task.arms}')
            dofs, latent_default = ARM_DOFS, d.leader_latent_dims
        else:
            dofs, latent_default = ARM_DOFS * len(task.learners), d.latent_dims
        latent = int(self.latent_dims or latent_default) if self.reduction != 'none' else 0
        if self.reduction != 'none' and latent > dofs:
            raise ValueError(f'latent_dims {latent} exceeds the {dofs} learned joints of {task.name!r}')
        full = self.reduction == 'none'
        sigma0 = self.sigma0_sq or (d.sigma0_sq_full if full else d.sigma0_sq_latent)
        resolved = dataclasses.replace(
            self,
            latent_dims=latent,
            num_updates=int(self.num_updates or d.num_updates),
            rollouts_per_update=int(self.rollouts_per_update or d.rollouts_per_update),
            epsilon=float(self.epsilon or d.epsilon),
            sigma0_sq=float(sigma0),
            sigma_f_sq=float(d.sigma_f_sq if self.sigma_f_sq is None else self.sigma_f_sq),
            sigma_f_decay=float(d.sigma_f_decay if self.sigma_f_decay is None else self.sigma_f_decay),
            num_basis=int(self.num_basis or d.num_basis),
            regularization=float(d.regularization if self.regularization is None else self.regularization),
            center_forcing=bool(d.center_forcing if self.center_forcing is None else self.center_forcing),
            wmlps_beta=float(self.wmlps_beta or d.wmlps_beta),
            # tuples as lists, so a configuration equals its JSON round trip (checkpoints)
            task_params={k: list(v) if isinstance(v, tuple) else v for k, v in self.task_params.items()},
        )
        if resolved.rollouts_per_update < 2:
            raise ValueError(f'rollouts_per_update must be >= 2, got {resolved.rollouts_per_update}')
        if resolved.sigma_f_sq < 0 or not 0 < resolved.sigma_f_decay <= 1:
            raise ValueError('sigma_f_sq must be >= 0 and sigma_f_decay in (0, 1]')
        if resolved.regularization < 0:
            raise ValueError(f'regularization must be >= 0, got {resolved.regularization}')
        return resolved

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly form (for checkpoints and result files)."""
        out = dataclasses.asdict(self)
        out['task_params'] = {k: list(v) if isinstance(v, tuple) else v for k, v in self.task_params.items()}
        return out

    @property
    def method(self) -> str:
        """Short label, e.g. 'reps+coordination(r=2)'."""
        label = self.algorithm if self.reduction == 'none' else f'{self.algorithm}+{self.reduction}'
        return f'{label}(r={self.latent_dims})' if self.latent_dims else label


@dataclass(frozen=True)
class UpdateRecord:
    """One point of the learning curve (docs/design.md §5, 9.2 EpisodeProgress)."""

    update: int
    rollouts: int
    mean_reward: float
    sample_mean: float
    sample_std: float
    sample_best: float
    eta: float
    kl: float
    ess: float
    eta_at_bound: bool
    num_valid: int
    elapsed: float

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)
