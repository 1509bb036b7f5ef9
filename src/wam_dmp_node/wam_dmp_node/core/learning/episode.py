"""The learning episode loop (docs/design.md §5, 6, 7.3, 9.3): sample, integrate, execute, reward, update.

One `Episode.step()` is one policy update of the thesis's `policy`/`policyREPS`
scripts: N_k rollouts are sampled from N(mu, Sigma), turned into forcing terms
(full weights, eq 40; or a coordination matrix, eq 42 plus the Sigma_f
exploration of docs/design.md §6; or the leader arm of a symmetric pair with the
follower derived by its mirror, docs/design.md §7.3), integrated (docs/design.md §4.4), optionally
executed by a backend, rewarded, and the policy is updated by REPS or WMLPS;
then Omega is re-estimated and the policy projected (45-47), and the mean is
evaluated for the learning curve.
"""

from __future__ import annotations

import dataclasses
import json
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np

from wam_dmp_node.core.learning import coordination
from wam_dmp_node.core.learning.demonstration import Demonstration
from wam_dmp_node.core.learning.dmp import DmpConfig, Rollouts, fit_dmp
from wam_dmp_node.core.learning.policy import GaussianPolicy, repair_spd, reps_weights, wmlps_weights
from wam_dmp_node.core.learning.symmetry import FollowerMap, choose_variety, fit_all
from wam_dmp_node.core.learning.tasks import ARMS, Task, get_task

ALGORITHMS = ('reps', 'wmlps')
REDUCTIONS = ('none', 'coordination', 'symmetry')
ARM_DOFS = 7
STATE_VERSION = 1
MIN_EIGENVALUE = 1e-8  # covariance floor after the projection (47), as the policy update's (docs/design.md §5.1)

Trajectories = dict[str, Rollouts]
Executor = Callable[[Trajectories], Mapping[str, Rollouts]]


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


def _stack(demos: list[Demonstration], names: list[str]) -> Demonstration:
    """Joint-wise concatenation of per-arm demonstrations (the stacked 14-DOF system of docs/design.md §6)."""
    if len(demos) == 1:
        return demos[0]
    return Demonstration(
        demos[0].t,
        np.hstack([d.positions for d in demos]),
        np.hstack([d.velocities for d in demos]),
        np.hstack([d.accelerations for d in demos]),
        names,
    )


def _finite_stats(values: np.ndarray) -> tuple[float, float, float]:
    ok = values[np.isfinite(values)]
    if ok.size == 0:
        return float('nan'), float('nan'), float('nan')
    return float(ok.mean()), float(ok.std()), float(ok.max())


class Episode:
    """A policy-search episode on one task (docs/design.md §5–7), deterministic for a seed.

    demonstrations: arm -> Demonstration (e.g. from a recording); default the
    task's synthetic ones. execute: a backend turning planned trajectories
    (arm -> Rollouts) into measured ones (docs/design.md §9.3); default identity (the
    kinematic backend). The reward of the mean goes through it as well.
    """

    def __init__(
        self,
        config: EpisodeConfig,
        demonstrations: Mapping[str, Demonstration] | None = None,
        execute: Executor | None = None,
    ) -> None:
        self.task = get_task(config.task, **dict(config.task_params))
        self.config = config.resolve(self.task)
        self.execute = execute
        cfg = self.config
        demos = dict(self.task.demonstrations() if demonstrations is None else demonstrations)
        self._check_demos(demos)
        self.demonstrations = {arm: demos[arm] for arm in self.task.arms}
        if cfg.reduction == 'symmetry':
            self.learners: tuple[str, ...] = (cfg.leader,)
            self.follower: str | None = next(a for a in ARMS if a != cfg.leader)
        else:
            self.learners, self.follower = self.task.learners, None
        self.replayed = tuple(a for a in self.task.arms if a not in self.learners and a != self.follower)
        names = [f'{arm}/{n}' for arm in self.learners for n in self.demonstrations[arm].joint_names]
        d = self.task.defaults
        dmp_config = DmpConfig(
            num_basis=cfg.num_basis,
            alpha_z=d.alpha_z,
            beta_z=d.beta_z,
            alpha_x=d.alpha_x,
            regularization=cfg.regularization,
        )
        self.model = fit_dmp(_stack([self.demonstrations[a] for a in self.learners], names), dmp_config)
        self.follower_map: FollowerMap | None = None
        if self.follower is not None:
            self.follower_map = self._follower_map()
        if cfg.reduction == 'none':
            self.omega: np.ndarray | None = None
            mean0 = self.model.theta0
        else:
            self.omega = coordination.init_coordination(
                self.model.target_forcing, cfg.latent_dims, center=cfg.center_forcing
            )
            mean0 = coordination.latent_weights(self.model, self.omega)
        self.policy = GaussianPolicy.isotropic(mean0, cfg.sigma0_sq)
        self.schedule = coordination.ExplorationSchedule(cfg.sigma_f_sq, cfg.sigma_f_decay)
        self.rng = np.random.default_rng(cfg.seed)
        self.records: list[UpdateRecord] = []
        self.last_rewards: np.ndarray = np.zeros(0)
        self.last_valid: np.ndarray = np.zeros(0, dtype=bool)
        self._elapsed = 0.0
        self.demo_reward = float(self.task.reward(self._demo_trajectories())[0])
        self.initial_reward = self.mean_reward()

    # -- set-up -------------------------------------------------------------

    def _check_demos(self, demos: Mapping[str, Demonstration]) -> None:
        missing = [a for a in self.task.arms if a not in demos]
        if missing:
            raise ValueError(f'task {self.task.name!r} needs demonstrations for arms {missing}')
        first = demos[self.task.arms[0]]
        for arm in self.task.arms:
            demo = demos[arm]
            if demo.num_dofs != ARM_DOFS:
                raise ValueError(f'the {arm} demonstration has {demo.num_dofs} joints, expected {ARM_DOFS}')
            if demo.t.shape != first.t.shape or not np.allclose(demo.t, first.t):
                raise ValueError("both arms' demonstrations must share one time grid; resample them first")

    def _follower_map(self) -> FollowerMap:
        """Fit the demo's symmetry (48) and build the follower's derivation (docs/design.md §7.3)."""
        leader, follower = self.config.leader, self.follower
        p = {a: self.task.flange(a, self.demonstrations[a].positions) for a in ARMS}
        fits = fit_all(p[leader], p[follower])
        tol = self.task.defaults.symmetry_tolerance
        variety = choose_variety(fits, tolerance=tol)
        if variety is None:
            best = min(fits.values(), key=lambda v: v.rms)
            raise ValueError(
                f'the demonstration is not symmetric: best fit {best.kind} has RMS {best.rms:.4f} m > tolerance {tol} m'
            )
        self.variety = variety
        return FollowerMap(variety, self.task.cell, self.demonstrations[follower].positions, leader=leader)

    def _demo_trajectories(self) -> Trajectories:
        return {
            a: Rollouts(d.positions[None], d.velocities[None], d.accelerations[None])
            for a, d in self.demonstrations.items()
        }

    # -- rollouts -----------------------------------------------------------

    def _full_weights(self, theta: np.ndarray, xi: np.ndarray | None) -> np.ndarray:
        """Joint-space weights (K, d*Nf) of latent weights: (Omega kron I_Nf) theta + xi.

        H times that is eq 42's f_i = Omega (I_r kron h(x_i)^T) theta plus the Sigma_f term of
        docs/design.md §6, so the rollouts integrate through the model's cheap basis response.
        """
        if self.omega is None:
            return theta
        full = theta @ np.kron(self.omega, np.eye(self.config.num_basis)).T
        return full if xi is None else full + xi

    def _assemble(self, planned: Rollouts) -> tuple[Trajectories, np.ndarray]:
        """Per-arm trajectories from the learned (stacked) system, replayed demos and the follower."""
        k = planned.positions.shape[0]
        out: Trajectories = {}
        for i, arm in enumerate(self.learners):
            cols = slice(i * ARM_DOFS, (i + 1) * ARM_DOFS)
            out[arm] = Rollouts(
                planned.positions[..., cols], planned.velocities[..., cols], planned.accelerations[..., cols]
            )
        for arm in self.replayed:
            demo = self.demonstrations[arm]
            out[arm] = Rollouts(
                *(np.broadcast_to(a, (k,) + a.shape) for a in (demo.positions, demo.velocities, demo.accelerations))
            )
        valid = np.ones(k, dtype=bool)
        if self.follower is not None:
            q, valid = self.follower_map.derive(out[self.config.leader].positions)
            out[self.follower] = self._follower_rollouts(q)
        return out, np.asarray(valid, dtype=bool)

    def _follower_rollouts(self, q: np.ndarray) -> Rollouts:
        """Follower velocities/accelerations by backward differences.

        That is the relation the DMP integration (docs/design.md §4.4) itself satisfies, so the
        exact joint map reproduces the mirrored derivatives.
        """
        demo = self.demonstrations[self.follower]
        dt = self.model.dt
        vel = np.empty_like(q)
        vel[:, 0] = demo.velocities[0]
        vel[:, 1:] = np.diff(q, axis=1) / dt
        acc = np.empty_like(q)
        acc[:, 0] = demo.accelerations[0]
        acc[:, 1:] = np.diff(vel, axis=1) / dt
        return Rollouts(q, vel, acc)

    def _rewards(self, planned: Rollouts) -> tuple[np.ndarray, np.ndarray]:
        """Rewards (K,) and validity; invalid rollouts are not executed and get NaN (docs/design.md §5.3, 7.3)."""
        trajectories, valid = self._assemble(planned)
        rewards = np.full(valid.size, np.nan)
        if not valid.any():
            return rewards, valid
        if not valid.all():
            trajectories = {
                a: Rollouts(r.positions[valid], r.velocities[valid], r.accelerations[valid])
                for a, r in trajectories.items()
            }
        if self.execute is not None:
            trajectories = dict(self.execute(trajectories))
        rewards[valid] = self.task.reward(trajectories)
        return rewards, valid

    def _mean_planned(self) -> Rollouts:
        return self.model.integrate(self.mean_joint_weights())

    def mean_reward(self) -> float:
        """Reward of the policy mean mu (the thesis's learning-curve value), through `execute`."""
        return float(self._rewards(self._mean_planned())[0][0])

    def mean_joint_weights(self) -> np.ndarray:
        """Joint-space DMP weights (d*Nf,) of the policy mean, latent ones mapped through Omega (42)."""
        return self._full_weights(self.policy.mean[None], None)[0]

    def mean_trajectories(self) -> Trajectories:
        """Planned trajectories of the mean, arm -> Rollouts of shape (1, Nt, 7)."""
        return self._assemble(self._mean_planned())[0]

    # -- the loop -----------------------------------------------------------

    @property
    def done(self) -> bool:
        return len(self.records) >= self.config.num_updates

    def step(self) -> UpdateRecord:
        """One policy update (thesis `policyREPS` loop body) and its learning-curve record."""
        start = time.perf_counter()
        cfg = self.config
        k = len(self.records)
        n = cfg.rollouts_per_update
        theta = self.policy.sample(self.rng, n)
        xi = None
        if self.omega is not None and self.schedule.at(k) > 0:
            xi = self.schedule.sample(self.rng, k, n, self.model.num_params)
        weights_full = self._full_weights(theta, xi)
        rewards, valid = self._rewards(self.model.integrate(weights_full))
        if cfg.algorithm == 'reps':
            weights, info = reps_weights(rewards, cfg.epsilon)
        else:
            weights, info = wmlps_weights(rewards, cfg.wmlps_beta)
        updated = self.policy.update(theta, weights)
        if self.omega is not None and updated is not self.policy:
            forcing = self.model.forcing(weights_full)
            omega = coordination.reestimate(
                forcing, weights, cfg.latent_dims, center=cfg.center_forcing, reference=self.omega
            )
            m = coordination.projection_matrix(self.omega, omega, cfg.num_basis)
            mean, cov = coordination.project(updated.mean, updated.cov, m)
            updated = GaussianPolicy(mean, repair_spd(cov, MIN_EIGENVALUE))
            self.omega = omega
        self.policy = updated
        self.last_rewards, self.last_valid = rewards, valid
        mean_reward = self.mean_reward()
        self._elapsed += time.perf_counter() - start
        s_mean, s_std, s_best = _finite_stats(rewards)
        record = UpdateRecord(
            update=k + 1,
            rollouts=(k + 1) * n,
            mean_reward=mean_reward,
            sample_mean=s_mean,
            sample_std=s_std,
            sample_best=s_best,
            eta=float(info.eta),
            kl=float(info.kl),
            ess=float(info.ess),
            eta_at_bound=bool(info.eta_at_bound),
            num_valid=int(info.num_valid),
            elapsed=self._elapsed,
        )
        self.records.append(record)
        return record

    def run(
        self, progress: Callable[[UpdateRecord], None] | None = None, should_stop: Callable[[], bool] | None = None
    ) -> list[UpdateRecord]:
        """Step until num_updates (continuing after a resume) or until should_stop() is true."""
        while not self.done:
            if should_stop is not None and should_stop():
                break
            record = self.step()
            if progress is not None:
                progress(record)
        return self.records

    # -- checkpoints --------------------------------------------------------

    def state_dict(self) -> dict[str, Any]:
        """Everything a bit-identical resume needs: config, demos, mu, Sigma, Omega, RNG state, records."""
        return {
            'version': STATE_VERSION,
            'config': self.config.to_dict(),
            'demonstrations': {
                a: {
                    't': d.t.copy(),
                    'positions': d.positions.copy(),
                    'velocities': d.velocities.copy(),
                    'accelerations': d.accelerations.copy(),
                    'joint_names': list(d.joint_names),
                }
                for a, d in self.demonstrations.items()
            },
            'mean': self.policy.mean.copy(),
            'cov': self.policy.cov.copy(),
            'omega': None if self.omega is None else self.omega.copy(),
            'rng': self.rng.bit_generator.state,
            'records': [r.to_dict() for r in self.records],
            'elapsed': self._elapsed,
        }

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        """Restore a state_dict() of an episode with the same configuration."""
        if state.get('version') != STATE_VERSION:
            raise ValueError(f'unsupported checkpoint version {state.get("version")!r}')
        saved = EpisodeConfig(**state['config']).resolve(self.task)
        if saved != self.config:
            raise ValueError('checkpoint was written by an episode with a different configuration')
        mean = np.asarray(state['mean'], dtype=float)
        if mean.shape != self.policy.mean.shape:
            raise ValueError(f'checkpoint mean has shape {mean.shape}, expected {self.policy.mean.shape}')
        self.policy = GaussianPolicy(mean, np.asarray(state['cov'], dtype=float))
        self.omega = None if state['omega'] is None else np.asarray(state['omega'], dtype=float)
        self.rng.bit_generator.state = state['rng']
        self.records = [UpdateRecord(**r) for r in state['records']]
        self._elapsed = float(state['elapsed'])

    @classmethod
    def from_state(cls, state: Mapping[str, Any], execute: Executor | None = None) -> 'Episode':
        """Rebuild an episode (with its stored demonstrations) and restore its state."""
        demos = {
            a: Demonstration(
                np.asarray(d['t']),
                np.asarray(d['positions']),
                np.asarray(d['velocities']),
                np.asarray(d['accelerations']),
                list(d['joint_names']),
            )
            for a, d in state['demonstrations'].items()
        }
        episode = cls(EpisodeConfig(**state['config']), demonstrations=demos, execute=execute)
        episode.load_state_dict(state)
        return episode

    def save_checkpoint(self, path: str | Path) -> Path:
        """Write state_dict() to an .npz (arrays exact; the rest as JSON), atomically."""
        path = Path(path)
        state = self.state_dict()
        arrays = {'mean': state['mean'], 'cov': state['cov']}
        if state['omega'] is not None:
            arrays['omega'] = state['omega']
        for arm, demo in state['demonstrations'].items():
            for key in ('t', 'positions', 'velocities', 'accelerations'):
                arrays[f'demo/{arm}/{key}'] = demo[key]
        meta = {k: state[k] for k in ('version', 'config', 'rng', 'records', 'elapsed')}
        meta['joint_names'] = {a: d['joint_names'] for a, d in state['demonstrations'].items()}
        tmp = path.with_name(path.name + '.tmp')
        with open(tmp, 'wb') as fh:
            np.savez(fh, meta=np.array(json.dumps(meta)), **arrays)
        tmp.replace(path)
        return path


def load_checkpoint(path: str | Path, execute: Executor | None = None) -> Episode:
    """Resume an episode from `Episode.save_checkpoint`."""
    with np.load(Path(path), allow_pickle=False) as data:
        meta = json.loads(str(data['meta']))
        demos = {
            arm: {key: data[f'demo/{arm}/{key}'] for key in ('t', 'positions', 'velocities', 'accelerations')}
            | {'joint_names': names}
            for arm, names in meta['joint_names'].items()
        }
        state = {
            **{k: meta[k] for k in ('version', 'config', 'rng', 'records', 'elapsed')},
            'demonstrations': demos,
            'mean': data['mean'],
            'cov': data['cov'],
            'omega': data['omega'] if 'omega' in data.files else None,
        }
    return Episode.from_state(state, execute=execute)
