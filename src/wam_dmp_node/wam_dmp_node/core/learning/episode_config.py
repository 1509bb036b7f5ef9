"""What an episode learns and how (docs/design.md §5–7, 9.2): its configuration and learning-curve records."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np

from wam_dmp_node.core.learning.tasks import ARMS, Task

ALGORITHMS = ('reps', 'wmlps', 'pi-bb', 'cma-es')
REGIMES = ('thesis', 'robot')
REDUCTIONS = ('none', 'coordination', 'symmetry')
ARM_DOFS = 7


@dataclass(frozen=True)
class EpisodeConfig:
    """What to learn and how. Zero (or None) means the task's default from config/tasks.yaml.

    sigma_f_sq, sigma_f_decay, regularization and center_forcing take None for
    the default, since zero / False are meaningful values for them (sigma_f_sq
    = 0 is the thesis code without Sigma_f). sigma0_sq is the initial variance
    of the searched weights: full or latent default depending on reduction.

    regime picks the defaults block: ``thesis`` (the task's, K = 72-75 rollouts per update) or
    ``robot`` (config/tasks.yaml `regimes.robot`: few rollouts, the previous update's re-used).
    explained_variance > 0 makes the coordination matrix adaptive (docs/design.md §6.2): r and
    Omega from the rewarded deviations each update, at most max_latent_dims (0: every joint);
    0 keeps the thesis form with latent_dims fixed. covariance_shrinkage λ: REPS/WMLPS covariance
    (1 − λ) Σ_weighted + λ pibb_decay Σ_previous (§5.1). None: the regime's default (reuse,
    explained_variance, covariance_shrinkage).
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
    regime: str = 'thesis'
    reuse: bool | None = None
    min_ess: float = 0.0
    explained_variance: float | None = None
    max_latent_dims: int = 0
    pibb_eliteness: float = 0.0
    pibb_decay: float = 0.0
    covariance_shrinkage: float | None = None
    task_params: Mapping[str, Any] = field(default_factory=dict)

    def resolve(self, task: Task) -> 'EpisodeConfig':
        """Fill defaults from ``task`` and validate (ValueError on bad values)."""
        if self.algorithm not in ALGORITHMS:
            raise ValueError(f'unknown algorithm {self.algorithm!r}; choose one of {", ".join(ALGORITHMS)}')
        if self.reduction not in REDUCTIONS:
            raise ValueError(f'unknown reduction {self.reduction!r}; choose one of {", ".join(REDUCTIONS)}')
        if self.regime not in REGIMES:
            raise ValueError(f'unknown regime {self.regime!r}; choose one of {", ".join(REGIMES)}')
        if self.algorithm == 'cma-es' and self.reduction != 'none':
            raise ValueError("cma-es searches the full weights: use reduction 'none'")
        if self.leader not in ARMS:
            raise ValueError(f'leader must be one of {ARMS}, got {self.leader!r}')
        for name in ('latent_dims', 'num_updates', 'rollouts_per_update', 'num_basis', 'seed', 'max_latent_dims'):
            value = getattr(self, name)
            if int(value) != value or value < 0:
                raise ValueError(f'{name} must be a non-negative integer, got {value!r}')
        for name in ('epsilon', 'sigma0_sq', 'wmlps_beta', 'min_ess', 'pibb_eliteness', 'pibb_decay'):
            value = getattr(self, name)
            if not np.isfinite(value) or value < 0:
                raise ValueError(f'{name} must be finite and >= 0 (0 = task default), got {value!r}')
        d = task.defaults if self.regime == 'thesis' else task.robot_defaults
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
        explained = float(d.explained_variance if self.explained_variance is None else self.explained_variance)
        if not 0.0 <= explained <= 1.0:
            raise ValueError(f'explained_variance must be in [0, 1] (0 = fixed latent_dims), got {explained}')
        adaptive = not full and explained > 0.0
        max_latent = int(self.max_latent_dims or dofs) if adaptive else 0
        if max_latent > dofs:
            raise ValueError(f'max_latent_dims {max_latent} exceeds the {dofs} learned joints of {task.name!r}')
        # The adaptive matrix starts on every joint (docs/design.md §6.2): a full-weight search at first.
        sigma0 = self.sigma0_sq or (d.sigma0_sq_full if full or adaptive else d.sigma0_sq_latent)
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
            # CMA-ES keeps its own update (docs/design.md §5.6)
            reuse=self.algorithm != 'cma-es' and bool(d.reuse if self.reuse is None else self.reuse),
            min_ess=float(self.min_ess or d.min_ess),
            explained_variance=explained if not full else 0.0,
            max_latent_dims=max_latent,
            pibb_eliteness=float(self.pibb_eliteness or d.pibb_eliteness),
            pibb_decay=float(self.pibb_decay or d.pibb_decay),
            covariance_shrinkage=float(
                d.covariance_shrinkage if self.covariance_shrinkage is None else self.covariance_shrinkage
            ),
            # tuples as lists, so a configuration equals its JSON round trip (checkpoints)
            task_params={k: list(v) if isinstance(v, tuple) else v for k, v in self.task_params.items()},
        )
        if resolved.rollouts_per_update < 2:
            raise ValueError(f'rollouts_per_update must be >= 2, got {resolved.rollouts_per_update}')
        if resolved.sigma_f_sq < 0 or not 0 < resolved.sigma_f_decay <= 1:
            raise ValueError('sigma_f_sq must be >= 0 and sigma_f_decay in (0, 1]')
        if resolved.min_ess > 1.0 or resolved.pibb_decay > 1.0:
            raise ValueError('min_ess and pibb_decay must be in (0, 1]')
        if not 0.0 <= resolved.covariance_shrinkage <= 1.0:
            raise ValueError(f'covariance_shrinkage must be in [0, 1], got {resolved.covariance_shrinkage}')
        if resolved.regularization < 0:
            raise ValueError(f'regularization must be >= 0, got {resolved.regularization}')
        return resolved

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly form (for checkpoints and result files)."""
        out = dataclasses.asdict(self)
        out['task_params'] = {k: list(v) if isinstance(v, tuple) else v for k, v in self.task_params.items()}
        return out

    @property
    def adaptive(self) -> bool:
        """Whether the coordination matrix adapts its r and Omega (a resolved configuration)."""
        return self.reduction != 'none' and bool(self.explained_variance)

    @property
    def method(self) -> str:
        """Short label, e.g. 'reps+coordination(r=2)' or 'pi-bb+coordination(ev=0.9)'."""
        label = self.algorithm if self.reduction == 'none' else f'{self.algorithm}+{self.reduction}'
        if self.adaptive:
            return f'{label}(ev={self.explained_variance:g})'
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
