"""Learning tasks of docs/design.md §8: named, YAML-parameterized rewards with synthetic demonstrations.

Every reward is vectorized over the batch: ``reward(trajectories)`` takes a
mapping arm -> Rollouts with arrays of shape (K, Nt, 7) and returns (K,).
NaN anywhere in a rollout's trajectory propagates to its reward, which the
policy update then rejects (docs/design.md §5.3).
"""

from __future__ import annotations

import os
from abc import ABC, abstractmethod
from typing import Any, Mapping

import numpy as np

from wam_cell_description.kinematics import ARMS, JOINT_NAMES, Cell, flange_positions
from wam_dmp_node.core.learning.demonstration import (
    Demonstration,
    min_jerk_demonstration,
    mirrored_demonstration,
    staggered_min_jerk,
)
from wam_dmp_node.core.learning.task_config import (
    TaskDefaults,
    check_steps,
    finite_array,
    step_indices,
    task_entry,
)


def accel_cost(accelerations: np.ndarray) -> np.ndarray:
    """sum_t ydd_j(t)^2 per joint (the eq 39 penalty before its weight): (K, Nt, d) -> (K, d)."""
    return np.einsum('ktd,ktd->kd', accelerations, accelerations)


def _min_jerk(spec: Mapping[str, Any]) -> Demonstration:
    """The thesis's min-jerk demonstration, or per-joint profiles when `windows` or `bumps` is given."""
    start = finite_array(spec['start'], 'demo.start', (7,))
    goal = finite_array(spec['goal'], 'demo.goal', (7,))
    duration, dt = float(spec.get('duration', 1.0)), float(spec.get('dt', 0.01))
    if 'windows' not in spec and 'bumps' not in spec:
        return min_jerk_demonstration(start, goal, duration=duration, dt=dt)
    windows = finite_array(spec.get('windows', [[0.0, 1.0]] * 7), 'demo.windows', (7, 2))
    bumps = finite_array(spec.get('bumps', [0.0] * 7), 'demo.bumps', (7,))
    return staggered_min_jerk(start, goal, windows, bumps, duration, dt)


class Task(ABC):
    """A named reward over the arms' trajectories with its defaults and synthetic demonstration."""

    name: str = ''

    def __init__(
        self,
        description: str,
        arms: tuple[str, ...],
        defaults: TaskDefaults,
        params: Mapping[str, Any],
        cell: Cell | None = None,
        robot_defaults: TaskDefaults | None = None,
    ) -> None:
        self.description = description
        self.arms = arms
        self.defaults = defaults
        self.robot_defaults = defaults if robot_defaults is None else robot_defaults
        self.params = dict(params)
        self.cell = Cell() if cell is None else cell

    @property
    def learners(self) -> tuple[str, ...]:
        """Arms whose DMP weights are learned; the others replay their demonstration."""
        return self.arms

    @abstractmethod
    def demonstrations(self) -> dict[str, Demonstration]:
        """Synthetic demonstration per arm."""

    @abstractmethod
    def reward(self, trajectories: Mapping[str, Any]) -> np.ndarray:
        """Reward per rollout, (K,), from arm -> Rollouts (K, Nt, 7)."""

    def check_trajectories(self, trajectories: Mapping[str, Any]) -> int:
        """Validate the batch and return K."""
        missing = [a for a in self.arms if a not in trajectories]
        if missing:
            raise ValueError(f'task {self.name!r} needs trajectories for arms {missing}')
        shapes = {a: np.shape(trajectories[a].positions) for a in self.arms}
        ks = {s[0] for s in shapes.values() if len(s) == 3}
        if len(ks) != 1 or any(len(s) != 3 or s[2] != 7 for s in shapes.values()):
            raise ValueError(f'expected (K, Nt, 7) positions per arm, got {shapes}')
        return ks.pop()

    def flange(self, arm: str, q: np.ndarray) -> np.ndarray:
        """Flange positions in the world frame of the cell (docs/design.md §3.2)."""
        return flange_positions(q, base=self.cell.base(arm))


class ViaPointTask(Task):
    """Thesis section 4, eq 39: R = mean_j(-|y_j(t1) - Q1_j| - c sum_t ydd_j(t)^2)."""

    name = 'via_point'

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.via_point = finite_array(self.params['via_point'], 'via_point', (7,))
        self.via_step = int(step_indices(self.params['via_step'], 'via_step')[0])
        self.accel_weight = float(self.params['accel_weight'])

    def demonstrations(self) -> dict[str, Demonstration]:
        return {'left': _min_jerk(self.params['demo'])}

    def reward(self, trajectories: Mapping[str, Any]) -> np.ndarray:
        self.check_trajectories(trajectories)
        roll = trajectories['left']
        check_steps(np.array([self.via_step]), roll.positions.shape[1], 'via_step')
        err = np.abs(roll.positions[:, self.via_step, :] - self.via_point)
        return np.mean(-err - self.accel_weight * accel_cost(roll.accelerations), axis=1)


class MidpointViaPointsTask(Task):
    """Thesis bimanual script: R = mean over via-points and axes of -|c(tg) - Qg|, c the flanges' midpoint."""

    name = 'midpoint_via_points'

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.via_steps = step_indices(self.params['via_steps'], 'via_steps')
        self.via_points = finite_array(self.params['via_points'], 'via_points', (self.via_steps.size, 3))
        self.accel_weight = float(self.params.get('accel_weight', 0.0))
        learners = self.params.get('learners', ['left'])
        learners = (learners,) if isinstance(learners, str) else tuple(learners)
        if not learners or any(a not in ARMS for a in learners) or len(set(learners)) != len(learners):
            raise ValueError(f"learners must be 'left', 'right' or both, got {learners!r}")
        self._learners = tuple(a for a in ARMS if a in learners)

    @property
    def learners(self) -> tuple[str, ...]:
        return self._learners

    def demonstrations(self) -> dict[str, Demonstration]:
        left = _min_jerk(self.params['demo'])
        return {'left': left, 'right': mirrored_demonstration(left)}

    def reward(self, trajectories: Mapping[str, Any]) -> np.ndarray:
        self.check_trajectories(trajectories)
        nt = trajectories['left'].positions.shape[1]
        check_steps(self.via_steps, nt, 'via_steps')
        mid = 0.5 * sum(self.flange(a, trajectories[a].positions[:, self.via_steps, :]) for a in ARMS)
        reward = -np.abs(mid - self.via_points).mean(axis=(1, 2))
        if self.accel_weight:
            acc = np.stack([accel_cost(trajectories[a].accelerations) for a in ARMS], axis=1)
            reward = reward - self.accel_weight * acc.mean(axis=(1, 2))
        return reward


class CircleTask(Task):
    """Thesis `rolloutcost`: follow a circle (center, normal, radius) with a path length of 2 pi R.

    R = -sum_{t < Nt-1} dist(p_t, circle) - w_L |L - 2 pi R| - w_a sum_{t >= warmup} |ydd_t|^2,
    dist the Euclidean distance from the flange to the circle.
    """

    name = 'circle'

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.center = finite_array(self.params['center'], 'center', (3,))
        normal = finite_array(self.params['normal'], 'normal', (3,))
        if np.linalg.norm(normal) < 1e-9:
            raise ValueError('circle normal must be non-zero')
        self.normal = normal / np.linalg.norm(normal)
        self.radius = float(self.params['radius'])
        if not self.radius > 0:
            raise ValueError(f'circle radius must be positive, got {self.radius}')
        self.warmup_step = int(step_indices(self.params['warmup_step'], 'warmup_step')[0])
        self.accel_weight = float(self.params['accel_weight'])
        self.length_weight = float(self.params['length_weight'])

    def demonstrations(self) -> dict[str, Demonstration]:
        spec = self.params['demo']
        c = finite_array(spec['center'], 'demo.center', (7,))
        a = finite_array(spec['a'], 'demo.a', (7,))
        b = finite_array(spec['b'], 'demo.b', (7,))
        duration, dt = float(spec.get('duration', 1.0)), float(spec.get('dt', 0.01))
        t = np.arange(int(round(duration / dt))) * dt
        # min-jerk phase closing the loop at the last sample, as min_jerk_demonstration
        motion_time = t[-1]
        u = t / motion_time
        s = 10 * u**3 - 15 * u**4 + 6 * u**5
        sd = (30 * u**2 - 60 * u**3 + 30 * u**4) / motion_time
        sdd = (60 * u - 180 * u**2 + 120 * u**3) / motion_time**2
        w = 2 * np.pi * s[:, None]
        q = c + a * np.sin(w) + b * (1 - np.cos(w))
        dq = 2 * np.pi * (a * np.cos(w) + b * np.sin(w))
        ddq = 4 * np.pi**2 * (-a * np.sin(w) + b * np.cos(w))
        return {
            'left': Demonstration(t, q, dq * sd[:, None], ddq * sd[:, None] ** 2 + dq * sdd[:, None], list(JOINT_NAMES))
        }

    def distance(self, p: np.ndarray) -> np.ndarray:
        """Euclidean distance of points (..., 3) to the circle."""
        v = p - self.center
        h = v @ self.normal
        rho = np.linalg.norm(v - h[..., None] * self.normal, axis=-1)
        return np.hypot(h, rho - self.radius)

    def reward(self, trajectories: Mapping[str, Any]) -> np.ndarray:
        self.check_trajectories(trajectories)
        roll = trajectories['left']
        p = self.flange('left', roll.positions)
        dist = self.distance(p[:, :-1]).sum(axis=1)
        length = np.linalg.norm(np.diff(p, axis=1), axis=-1).sum(axis=1)
        acc = roll.accelerations[:, self.warmup_step :, :]
        return (
            -dist
            - self.length_weight * np.abs(length - 2 * np.pi * self.radius)
            - self.accel_weight * np.einsum('ktd,ktd->k', acc, acc)
        )


class SymmetricViaPointsTask(Task):
    """docs/design.md §8: both flanges through via-points mirrored through the cell plane, plus an acceleration penalty.

    R = -mean_{arm, j, axis} |p_arm(t_j) - P_arm,j| - c mean_{arm, joint} sum_t ydd^2,
    P_right,j = mirror(P_left,j) through the symmetry plane n.p = offset (docs/design.md §7.1).
    """

    name = 'symmetric_via_points'

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.via_steps = step_indices(self.params['via_steps'], 'via_steps')
        left = finite_array(self.params['left_via_points'], 'left_via_points', (self.via_steps.size, 3))
        n, offset = self.cell.symmetry_plane
        right = left - 2.0 * np.outer(left @ n - offset, n)
        self.via_points = {'left': left, 'right': right}
        self.accel_weight = float(self.params['accel_weight'])

    def demonstrations(self) -> dict[str, Demonstration]:
        left = _min_jerk(self.params['demo'])
        return {'left': left, 'right': mirrored_demonstration(left)}

    def reward(self, trajectories: Mapping[str, Any]) -> np.ndarray:
        self.check_trajectories(trajectories)
        check_steps(self.via_steps, trajectories['left'].positions.shape[1], 'via_steps')
        err = np.stack(
            [
                np.abs(self.flange(a, trajectories[a].positions[:, self.via_steps, :]) - self.via_points[a]).mean(
                    axis=(1, 2)
                )
                for a in ARMS
            ],
            axis=1,
        )
        acc = np.stack([accel_cost(trajectories[a].accelerations) for a in ARMS], axis=1)
        return -err.mean(axis=1) - self.accel_weight * acc.mean(axis=(1, 2))


TASKS: dict[str, type[Task]] = {
    cls.name: cls for cls in (ViaPointTask, MidpointViaPointsTask, CircleTask, SymmetricViaPointsTask)
}


def get_task(
    name: str, config: str | os.PathLike | Mapping[str, Any] | None = None, cell: Cell | None = None, **overrides: Any
) -> Task:
    """Build task ``name`` from the YAML (path, loaded mapping, or the installed file).

    ``overrides`` replace learning defaults (TaskDefaults fields) or reward
    parameters (the task's ``params``) by name; unknown names raise ValueError.
    """
    if name not in TASKS:
        raise ValueError(f'unknown task {name!r}; known tasks: {", ".join(sorted(TASKS))}')
    description, arms, defaults, params = task_entry(name, config, overrides)
    return TASKS[name](description, arms, defaults['thesis'], params, cell, defaults['robot'])
