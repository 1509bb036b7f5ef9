"""The learning episode loop (docs/design.md §5, 6, 7.3, 9.3): sample, integrate, execute, reward, update.

One `Episode.step()` is one policy update of the thesis's `policy`/`policyREPS`
scripts: N_k rollouts are sampled from N(mu, Sigma), turned into forcing terms
(full weights, eq 40; or a coordination matrix, eq 42 plus the Sigma_f
exploration of docs/design.md §6; or the leader arm of a symmetric pair with the
follower derived by its mirror, docs/design.md §7.3), integrated (docs/design.md §4.4),
executed by a backend, rewarded, and the policy is updated by REPS or WMLPS;
then Omega is re-estimated and the policy projected (45-47).

One backend call per update (docs/design.md §9.3): the batch that is executed
holds the rollouts of the policy the next update starts from and that policy's
mean, whose reward is the learning-curve value of the update just made. The
first update's rollouts go with the initial mean in a call of their own.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from typing import Any, Callable, Mapping

import numpy as np
import scipy.linalg

from wam_dmp_node.core.learning import coordination
from wam_dmp_node.core.learning.backend import KINEMATIC, Backend, Trajectories
from wam_dmp_node.core.learning.demonstration import Demonstration
from wam_dmp_node.core.learning.dmp import DmpConfig, Rollouts, fit_dmp
from wam_dmp_node.core.learning.episode_config import ARM_DOFS, EpisodeConfig, UpdateRecord
from wam_dmp_node.core.learning.policy import (
    GaussianPolicy,
    UpdateInfo,
    importance_weights,
    pibb_weights,
    repair_spd,
    reps_weights,
    wmlps_weights,
)
from wam_dmp_node.core.learning.symmetry import FollowerMap, choose_variety, fit_all
from wam_dmp_node.core.learning.tasks import ARMS, get_task

STATE_VERSION = 3
MIN_EIGENVALUE = 1e-8  # covariance floor after the projection (47), as the policy update's (docs/design.md §5.1)


@dataclass(frozen=True)
class Batch:
    """The rollouts of one policy, executed and rewarded: what its update is computed from.

    theta: sampled (latent) weights (K, p); weights_full: joint-space weights with
    the Sigma_f term (K, d*Nf); rewards (K,), NaN where not valid (docs/design.md §5.3);
    log_proposal (K,): log density of weights_full under the distribution they were drawn
    from, for their re-use by the next update (docs/design.md §5.4; zeros when not re-used).
    """

    theta: np.ndarray
    weights_full: np.ndarray
    rewards: np.ndarray
    valid: np.ndarray
    log_proposal: np.ndarray


BATCH_FIELDS = tuple(f.name for f in dataclasses.fields(Batch))
ROLLOUT_FIELDS = tuple(f.name for f in dataclasses.fields(Rollouts))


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
    task's synthetic ones. The backend that executes the rollouts (and the
    mean) is an argument of `step` / `run`: the episode holds none.
    """

    def __init__(
        self,
        config: EpisodeConfig,
        demonstrations: Mapping[str, Demonstration] | None = None,
    ) -> None:
        self.task = get_task(config.task, **dict(config.task_params))
        self.config = config.resolve(self.task)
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
        # Adaptive coordination explores around an anchor in joint-weight space (docs/design.md §6.2).
        self.anchor: np.ndarray | None = None
        if cfg.reduction == 'none':
            self.omega: np.ndarray | None = None
            mean0 = self.model.theta0
        elif cfg.adaptive:  # every joint (or the demo's first max_latent_dims directions) until the first update
            self.omega = coordination.init_coordination(self.model.target_forcing, cfg.max_latent_dims)
            self.anchor = self.model.theta0.copy()
            mean0 = np.zeros(self.omega.shape[1] * cfg.num_basis)
        else:
            self.omega = coordination.init_coordination(
                self.model.target_forcing, cfg.latent_dims, center=cfg.center_forcing
            )
            mean0 = coordination.latent_weights(self.model, self.omega)
        self.policy = GaussianPolicy.isotropic(mean0, cfg.sigma0_sq)
        self.es = self._cma_es(mean0) if cfg.algorithm == 'cma-es' else None
        self.schedule = coordination.ExplorationSchedule(cfg.sigma_f_sq, cfg.sigma_f_decay)
        self.rng = np.random.default_rng(cfg.seed)
        self.records: list[UpdateRecord] = []
        self.last_rewards: np.ndarray = np.zeros(0)
        self.last_valid: np.ndarray = np.zeros(0, dtype=bool)
        self._elapsed = 0.0
        self.demo_reward = float(self.task.reward(self._demo_trajectories())[0])
        self._batch: Batch | None = None  # the executed rollouts the next update starts from
        self._previous: Batch | None = None  # the update before's, re-used by this one (docs/design.md §5.4)
        self.initial_reward = float('nan')  # reward of the initial mean, measured with the first batch
        self.mean_measured: Trajectories | None = None  # the mean as last executed

    # -- set-up -------------------------------------------------------------

    def _cma_es(self, mean0: np.ndarray):
        """CMA-ES (the `cma` package) on the same weights: population K, σ = σ0, x0 = the demo's (§5.6)."""
        import cma

        options = {
            'popsize': self.config.rollouts_per_update,
            'seed': self.config.seed + 1,
            'verbose': -9,
            'tolfun': 0,
            'tolx': 0,
            'tolstagnation': 10**9,
            'tolfunhist': 0,
            'tolflatfitness': 10**9,
        }
        return cma.CMAEvolutionStrategy(mean0, float(np.sqrt(self.config.sigma0_sq)), options)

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
        full = theta @ self._lift().T
        if self.anchor is not None:
            full = full + self.anchor
        return full if xi is None else full + xi

    def _lift(self) -> np.ndarray:
        """Omega kron I_Nf: latent weights to joint-space weights (42)."""
        return np.kron(self.omega, np.eye(self.config.num_basis))

    def _latent(self, weights_full: np.ndarray) -> np.ndarray:
        """Latent coordinates of joint-space weights: the least-squares inverse of `_full_weights`."""
        if self.omega is None:
            return weights_full
        offset = weights_full if self.anchor is None else weights_full - self.anchor
        return offset @ self._lift()  # Omega has orthonormal columns

    def _log_proposal(self, update: int, weights_full: np.ndarray) -> np.ndarray:
        """Log density of joint-space weights under update ``update``'s sampling distribution (§5.4).

        That is N(a + A mu, A Sigma A^T + sigma_f^2 I) with A = Omega kron I_Nf (orthonormal columns):
        a deviation A z + b, b orthogonal to span(A), has density N(z; mu, Sigma + sigma_f^2 I) times
        N(b; 0, sigma_f^2 I), so no d*Nf-square matrix is factorized. Constants common to every
        density of the same dimension are dropped; only ratios are used.
        """
        if self.omega is None:
            return self.policy.log_density(weights_full)
        sigma_f_sq = self.schedule.at(update)
        # A floor keeps the density proper when sigma_f = 0 (the thesis form): off the span, ratios vanish.
        floor = max(sigma_f_sq, 1e-9 * float(np.mean(np.diag(self.policy.cov))))
        lift = self._lift()
        deviation = weights_full - self.mean_joint_weights()
        z = deviation @ lift
        off_span = deviation - z @ lift.T
        cov = self.policy.cov + floor * np.eye(lift.shape[1])
        factor = scipy.linalg.cho_factor(cov, lower=True)
        mahalanobis = np.sum(z * scipy.linalg.cho_solve(factor, z.T).T, axis=1)
        log_det = 2.0 * np.sum(np.log(np.diag(factor[0]))) + (lift.shape[0] - lift.shape[1]) * np.log(floor)
        return -0.5 * (mahalanobis + np.sum(off_span**2, axis=1) / floor + log_det)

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

    def _sample(self, update: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Latent weights of update ``update``'s rollouts, their joint-space weights (with Sigma_f), log densities."""
        n = self.config.rollouts_per_update
        if self.es is not None:
            theta = np.asarray(self.es.ask(), dtype=float)
        else:
            theta = self.policy.sample(self.rng, n)
        xi = None
        if self.omega is not None and self.schedule.at(update) > 0:
            xi = self.schedule.sample(self.rng, update, n, self.model.num_params)
        full = self._full_weights(theta, xi)
        log_proposal = self._log_proposal(update, full) if self.config.reuse else np.zeros(n)
        return theta, full, log_proposal

    def _execute(
        self, backend: Backend, samples: tuple[np.ndarray, np.ndarray, np.ndarray] | None
    ) -> tuple[Batch | None, float]:
        """One backend call: the rollouts of ``samples`` (if any) and the policy mean; the batch and the mean's reward.

        Invalid rollouts are not executed and get NaN (docs/design.md §5.3, 7.3); so does an invalid mean.
        """
        parts = [self._assemble(self.model.integrate(w)) for w in ([samples[1]] if samples else [])]
        parts.append(self._assemble(self._mean_planned()))
        valid = np.concatenate([v for _, v in parts])
        rewards = np.full(valid.size, np.nan)
        self.mean_measured = None
        if valid.any():
            sent = {
                arm: Rollouts(
                    *(np.concatenate([getattr(p[arm], key) for p, _ in parts])[valid] for key in ROLLOUT_FIELDS)
                )
                for arm in self.task.arms
            }
            measured = dict(backend(sent))
            rewards[valid] = self.task.reward(measured)
            if valid[-1]:
                self.mean_measured = {
                    a: Rollouts(*(getattr(r, key)[-1:] for key in ROLLOUT_FIELDS)) for a, r in measured.items()
                }
        batch = None
        if samples is not None:
            batch = Batch(samples[0], samples[1], rewards[:-1], valid[:-1], samples[2])
        return batch, float(rewards[-1])

    def _mean_planned(self) -> Rollouts:
        return self.model.integrate(self.mean_joint_weights())

    def mean_joint_weights(self) -> np.ndarray:
        """Joint-space DMP weights (d*Nf,) of the policy mean, latent ones mapped through Omega (42)."""
        mean = np.asarray(self.es.mean, dtype=float) if self.es is not None else self.policy.mean
        return self._full_weights(mean[None], None)[0]

    def mean_trajectories(self) -> Trajectories:
        """Planned trajectories of the mean, arm -> Rollouts of shape (1, Nt, 7)."""
        return self._assemble(self._mean_planned())[0]

    # -- the loop -----------------------------------------------------------

    @property
    def resumable(self) -> bool:
        """Whether `state_dict` holds all of the episode (not for cma-es, whose state is the optimizer's)."""
        return self.es is None

    @property
    def done(self) -> bool:
        return len(self.records) >= self.config.num_updates

    def step(self, backend: Backend = KINEMATIC) -> UpdateRecord:
        """One policy update (thesis `policyREPS` loop body) and its learning-curve record."""
        start = time.perf_counter()
        cfg = self.config
        k = len(self.records)
        if self._batch is None:  # the first update: its rollouts go with the initial mean
            self._batch, self.initial_reward = self._execute(backend, self._sample(k))
        batch = self._batch
        if self.es is not None:
            info = self._tell_cma(batch)
        else:
            theta, full, rewards, base = self._update_data(batch, k)
            if cfg.algorithm == 'reps':
                weights, info = reps_weights(rewards, cfg.epsilon, base=base)
            elif cfg.algorithm == 'wmlps':
                weights, info = wmlps_weights(rewards, cfg.wmlps_beta, base=base)
            else:
                weights, info = pibb_weights(rewards, cfg.pibb_eliteness, base=base)
            self.policy = self._updated_policy(theta, full, weights)
        self._previous = batch if cfg.reuse else None
        self.last_rewards, self.last_valid = batch.rewards, batch.valid
        last = k + 1 >= cfg.num_updates
        self._batch, mean_reward = self._execute(backend, None if last else self._sample(k + 1))
        self._elapsed += time.perf_counter() - start
        s_mean, s_std, s_best = _finite_stats(batch.rewards)
        record = UpdateRecord(
            update=k + 1,
            rollouts=(k + 1) * cfg.rollouts_per_update,
            mean_reward=mean_reward,
            sample_mean=s_mean,
            sample_std=s_std,
            sample_best=s_best,
            eta=float(info.eta),
            kl=float(info.kl),
            ess=float(info.ess),
            eta_at_bound=bool(info.eta_at_bound),
            # this update's own rollouts: re-used ones were counted by the update before
            num_valid=int(np.isfinite(batch.rewards).sum()),
            elapsed=self._elapsed,
        )
        self.records.append(record)
        return record

    def _update_data(self, batch: Batch, update: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray | None]:
        """This update's rollouts and, when re-use is on, the update before's with importance weights (§5.4).

        Returns latent weights, joint-space weights, rewards and the base weights q (None: all ones).
        The old rollouts' latent weights are their coordinates under the current Omega.
        """
        previous = self._previous
        if previous is None:
            return batch.theta, batch.weights_full, batch.rewards, None
        ok = np.isfinite(previous.rewards)
        log_target = self._log_proposal(update, previous.weights_full[ok])
        q = importance_weights(log_target, previous.log_proposal[ok], self.config.min_ess)
        if q is None:
            return batch.theta, batch.weights_full, batch.rewards, None
        full = np.vstack([batch.weights_full, previous.weights_full[ok]])
        theta = np.vstack([batch.theta, self._latent(previous.weights_full[ok])])
        rewards = np.concatenate([batch.rewards, previous.rewards[ok]])
        return theta, full, rewards, np.concatenate([np.ones(batch.rewards.size), q])

    def _updated_policy(self, theta: np.ndarray, full: np.ndarray, weights: np.ndarray) -> GaussianPolicy:
        """The policy after one update from weighted rollouts: (5.1) for REPS/WMLPS, (5.5) for PI^BB, then Omega."""
        cfg = self.config
        if cfg.algorithm == 'pi-bb':
            usable = (weights > 0.0) & np.all(np.isfinite(theta), axis=1)
            if not usable.any():
                return self.policy
            mean = weights[usable] @ theta[usable] / weights[usable].sum()
            updated = GaussianPolicy(mean, cfg.pibb_decay * self.policy.cov)
        else:
            # Fewer rollouts than weights: the weighted estimate alone would collapse (§5.4).
            prior = cfg.pibb_decay * self.policy.cov if cfg.covariance_shrinkage else None
            updated = self.policy.update(theta, weights, shrinkage=cfg.covariance_shrinkage, shrink_to=prior)
        if self.omega is None or updated is self.policy:
            return updated
        if cfg.adaptive:
            return self._adapt_coordination(updated, full, weights)
        forcing = self.model.forcing(full)
        omega = coordination.reestimate(
            forcing, weights, cfg.latent_dims, center=cfg.center_forcing, reference=self.omega
        )
        m = coordination.projection_matrix(self.omega, omega, cfg.num_basis)
        mean, cov = coordination.project(updated.mean, updated.cov, m)
        self.omega = omega
        return GaussianPolicy(mean, repair_spd(cov, MIN_EIGENVALUE))

    def _adapt_coordination(self, updated: GaussianPolicy, full: np.ndarray, weights: np.ndarray) -> GaussianPolicy:
        """Omega and r from the reward-weighted deviations of the rollouts (docs/design.md §6.2).

        The new mean is kept exactly, as the new anchor (latent mean 0); the covariance is pushed
        onto the new span, and its directions that the old span did not hold get the old mean
        latent variance, so a direction found by the Sigma_f exploration is explored from then on.
        """
        cfg = self.config
        usable = (weights > 0.0) & np.all(np.isfinite(full), axis=1)
        old_mean = self.model.forcing(self.mean_joint_weights())[0]
        new_anchor = self._full_weights(updated.mean[None], None)[0]
        omega = coordination.deviation_directions(
            self.model.forcing(full[usable]) - old_mean, weights[usable], cfg.explained_variance, cfg.max_latent_dims
        )
        lift_old, lift_new = self._lift(), np.kron(omega, np.eye(cfg.num_basis))
        carry = lift_new.T @ lift_old
        cov = carry @ updated.cov @ carry.T
        new_directions = np.eye(carry.shape[0]) - carry @ carry.T
        cov = cov + float(np.mean(np.diag(updated.cov))) * new_directions
        self.omega, self.anchor = omega, new_anchor
        return GaussianPolicy(np.zeros(carry.shape[0]), repair_spd(cov, MIN_EIGENVALUE))

    def _tell_cma(self, batch: Batch) -> UpdateInfo:
        """CMA-ES's own update from this update's rollouts (no re-use, §5.6); invalid ones rank last."""
        cost = -batch.rewards
        finite = np.isfinite(cost)
        worst = cost[finite].max() + 1.0 if finite.any() else 1.0
        self.es.tell(list(batch.theta), list(np.where(finite, cost, worst)))
        return UpdateInfo(float('nan'), float('nan'), float('nan'), False, int(finite.sum()))

    def run(
        self,
        backend: Backend = KINEMATIC,
        progress: Callable[[UpdateRecord], None] | None = None,
        should_stop: Callable[[], bool] | None = None,
    ) -> list[UpdateRecord]:
        """Step until num_updates (continuing after a resume) or until should_stop() is true."""
        while not self.done:
            if should_stop is not None and should_stop():
                break
            record = self.step(backend)
            if progress is not None:
                progress(record)
        return self.records

    # -- checkpoints --------------------------------------------------------

    def state_dict(self) -> dict[str, Any]:
        """Everything a bit-identical resume needs: config, demos, mu, Sigma, Omega, RNG state, records, batches.

        A cma-es episode has no such state of its own (the optimizer's is the `cma` package's):
        ValueError, so no checkpoint that cannot be resumed is ever written.
        """
        if self.es is not None:
            raise ValueError("a cma-es episode cannot be checkpointed: its state is the optimizer's own")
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
            'anchor': None if self.anchor is None else self.anchor.copy(),
            'rng': self.rng.bit_generator.state,
            'records': [r.to_dict() for r in self.records],
            'elapsed': self._elapsed,
            'initial_reward': self.initial_reward,
            'batch': None if self._batch is None else {k: v.copy() for k, v in vars(self._batch).items()},
            'previous': None if self._previous is None else {k: v.copy() for k, v in vars(self._previous).items()},
        }

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        """Restore a state_dict() of an episode with the same configuration."""
        if state.get('version') != STATE_VERSION:
            raise ValueError(f'unsupported checkpoint version {state.get("version")!r}')
        saved = EpisodeConfig(**state['config']).resolve(self.task)
        if saved != self.config:
            raise ValueError('checkpoint was written by an episode with a different configuration')
        mean = np.asarray(state['mean'], dtype=float)
        omega = None if state['omega'] is None else np.asarray(state['omega'], dtype=float)
        # An adaptive coordination matrix changes r, and with it the policy's dimension.
        expected = self.policy.mean.shape if not self.config.adaptive else (omega.shape[1] * self.config.num_basis,)
        if mean.shape != expected:
            raise ValueError(f'checkpoint mean has shape {mean.shape}, expected {expected}')
        self.policy = GaussianPolicy(mean, np.asarray(state['cov'], dtype=float))
        self.omega = omega
        self.anchor = None if state.get('anchor') is None else np.asarray(state['anchor'], dtype=float)
        self.rng.bit_generator.state = state['rng']
        self.records = [UpdateRecord(**r) for r in state['records']]
        self._elapsed = float(state['elapsed'])
        self.initial_reward = float(state['initial_reward'])
        batch = state['batch']
        self._batch = None if batch is None else Batch(**{k: np.asarray(batch[k]) for k in BATCH_FIELDS})
        previous = state.get('previous')
        self._previous = None if previous is None else Batch(**{k: np.asarray(previous[k]) for k in BATCH_FIELDS})

    @classmethod
    def from_state(cls, state: Mapping[str, Any]) -> 'Episode':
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
        episode = cls(EpisodeConfig(**state['config']), demonstrations=demos)
        episode.load_state_dict(state)
        return episode
