"""Learning tasks of docs/design.md §8: named, YAML-parameterized rewards with synthetic demonstrations.

Every reward is vectorized over the batch: ``reward(trajectories)`` takes a
mapping arm -> Rollouts with arrays of shape (K, Nt, 7) and returns (K,).
NaN anywhere in a rollout's trajectory propagates to its reward, which the
policy update then rejects (docs/design.md §5.3).
"""

from __future__ import annotations

import dataclasses
import os
from abc import ABC, abstractmethod
from pathlib import Path
from typing import Any, Mapping

import numpy as np
import yaml
from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

from wam_cell_description.kinematics import ARMS, JOINT_NAMES, Cell, flange_positions, mirror_joint_map
from wam_dmp_node.core.learning.demonstration import Demonstration, min_jerk_demonstration

CONFIG_NAME = 'tasks.yaml'
PACKAGE = 'wam_dmp_node'
# Linear part of the joint mirror map (docs/design.md §3.2): velocities and accelerations map by signs.
MIRROR_SIGNS = np.array([-1.0, 1.0, -1.0, 1.0, -1.0, 1.0, -1.0])


@dataclasses.dataclass(frozen=True)
class TaskDefaults:
    """Learning defaults of a task (config/tasks.yaml); zero request fields fall back to these."""

    num_updates: int
    rollouts_per_update: int
    epsilon: float
    sigma0_sq_full: float
    sigma0_sq_latent: float
    num_basis: int
    alpha_z: float
    beta_z: float
    alpha_x: float
    regularization: float
    latent_dims: int
    leader_latent_dims: int
    sigma_f_sq: float
    sigma_f_decay: float
    center_forcing: bool
    wmlps_beta: float
    symmetry_tolerance: float


DEFAULT_FIELDS = frozenset(f.name for f in dataclasses.fields(TaskDefaults))


def config_path() -> Path:
    """Locate tasks.yaml: $WAM_TASKS_CONFIG, the installed share/wam_dmp_node/config, else the source tree."""
    candidates = []
    if os.environ.get('WAM_TASKS_CONFIG'):
        candidates.append(Path(os.environ['WAM_TASKS_CONFIG']))
    try:
        candidates.append(Path(get_package_share_directory(PACKAGE)) / 'config' / CONFIG_NAME)
    except PackageNotFoundError:
        pass
    # A plain checkout (the core runs without ROS): src/wam_dmp_node/config next to the package.
    candidates.append(Path(__file__).resolve().parents[3] / 'config' / CONFIG_NAME)
    for path in candidates:
        if path.is_file():
            return path
    raise FileNotFoundError(f'{CONFIG_NAME} not found; looked in: ' + ', '.join(map(str, candidates)))


def load_config(path: str | os.PathLike | None = None) -> dict[str, Any]:
    """Read and minimally check the task YAML."""
    path = Path(path) if path is not None else config_path()
    with open(path, encoding='utf-8') as fh:
        data = yaml.safe_load(fh)
    if not isinstance(data, dict) or not isinstance(data.get('tasks'), dict):
        raise ValueError(f"{path}: expected a mapping with a 'tasks' section")
    return data


def _vec(value: Any, name: str, shape: tuple[int, ...]) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.shape != shape or not np.isfinite(arr).all():
        raise ValueError(f'{name} must be a finite array of shape {shape}, got {np.shape(value)}')
    return arr


def _steps(value: Any, name: str) -> np.ndarray:
    steps = np.atleast_1d(np.asarray(value))
    if steps.ndim != 1 or steps.size == 0 or not np.issubdtype(steps.dtype, np.integer) or (steps < 0).any():
        raise ValueError(f'{name} must be non-negative integer step indices, got {value!r}')
    return steps.astype(int)


def _check_steps(steps: np.ndarray, nt: int, name: str) -> None:
    if steps.max() >= nt:
        raise ValueError(f'{name} {steps.tolist()} beyond the trajectory length {nt}')


def accel_cost(accelerations: np.ndarray) -> np.ndarray:
    """sum_t ydd_j(t)^2 per joint (the eq 39 penalty before its weight): (K, Nt, d) -> (K, d)."""
    return np.einsum('ktd,ktd->kd', accelerations, accelerations)


def mirrored_demonstration(demo: Demonstration) -> Demonstration:
    """The other arm's demonstration through the exact joint mirror map of docs/design.md §3.2."""
    return Demonstration(
        demo.t,
        mirror_joint_map(demo.positions),
        demo.velocities * MIRROR_SIGNS,
        demo.accelerations * MIRROR_SIGNS,
        list(JOINT_NAMES),
    )


def _min_jerk(spec: Mapping[str, Any]) -> Demonstration:
    """The thesis's min-jerk demonstration, or per-joint profiles when `windows` or `bumps` is given."""
    start = _vec(spec['start'], 'demo.start', (7,))
    goal = _vec(spec['goal'], 'demo.goal', (7,))
    duration, dt = float(spec.get('duration', 1.0)), float(spec.get('dt', 0.01))
    if 'windows' not in spec and 'bumps' not in spec:
        return min_jerk_demonstration(start, goal, duration=duration, dt=dt)
    windows = _vec(spec.get('windows', [[0.0, 1.0]] * 7), 'demo.windows', (7, 2))
    bumps = _vec(spec.get('bumps', [0.0] * 7), 'demo.bumps', (7,))
    return staggered_min_jerk(start, goal, windows, bumps, duration, dt)


def staggered_min_jerk(
    start: np.ndarray, goal: np.ndarray, windows: np.ndarray, bumps: np.ndarray, duration: float = 1.0, dt: float = 0.01
) -> Demonstration:
    """Joints moving on different smooth profiles, as a recorded motion (a stand-in for the thesis's FullData).

    Joint j moves in its own window [a_j, b_j] of the motion time T = (Nt-1) dt,
    u_j = clip((t/T - a_j)/(b_j - a_j), 0, 1):
    q_j = start_j + (goal_j - start_j)(10u^3 - 15u^4 + 6u^5) + c_j 64 u^3 (1-u)^3,
    a min-jerk transition plus an excursion of height c_j that returns; both
    have zero velocity and acceleration at the window ends, so the profile is C2.
    Windows [0, 1] and c = 0 give the thesis's min-jerk demonstration.
    """
    a, b = windows[:, 0], windows[:, 1]
    if np.any(a < 0.0) or np.any(b > 1.0) or np.any(b - a <= 0.0):
        raise ValueError(f'demo.windows must satisfy 0 <= start < end <= 1 per joint, got {windows.tolist()}')
    num_steps = int(round(duration / dt))
    if not (dt > 0.0 and duration > 0.0) or num_steps < 3 or not np.isclose(num_steps * dt, duration, rtol=1e-9):
        raise ValueError(f'duration/dt must be an integer >= 3, got {duration}/{dt}')
    t = dt * np.arange(num_steps)
    motion_time = (num_steps - 1) * dt
    s = t[:, None] / motion_time
    u = np.clip((s - a) / (b - a), 0.0, 1.0)
    rate = ((s > a) & (s < b)) / ((b - a) * motion_time)  # du/dt, zero outside the window
    amp = goal - start
    y = start + amp * (10 * u**3 - 15 * u**4 + 6 * u**5) + bumps * 64 * u**3 * (1 - u) ** 3
    dy_du = amp * 30 * u**2 * (1 - u) ** 2 + bumps * 192 * u**2 * (1 - u) ** 2 * (1 - 2 * u)
    d2y_du2 = amp * 60 * u * (1 - u) * (1 - 2 * u) + bumps * 384 * u * (1 - u) * (1 - 5 * u + 5 * u**2)
    return Demonstration(t, y, dy_du * rate, d2y_du2 * rate**2, list(JOINT_NAMES))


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
    ) -> None:
        self.description = description
        self.arms = arms
        self.defaults = defaults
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
        self.via_point = _vec(self.params['via_point'], 'via_point', (7,))
        self.via_step = int(_steps(self.params['via_step'], 'via_step')[0])
        self.accel_weight = float(self.params['accel_weight'])

    def demonstrations(self) -> dict[str, Demonstration]:
        return {'left': _min_jerk(self.params['demo'])}

    def reward(self, trajectories: Mapping[str, Any]) -> np.ndarray:
        self.check_trajectories(trajectories)
        roll = trajectories['left']
        _check_steps(np.array([self.via_step]), roll.positions.shape[1], 'via_step')
        err = np.abs(roll.positions[:, self.via_step, :] - self.via_point)
        return np.mean(-err - self.accel_weight * accel_cost(roll.accelerations), axis=1)


class MidpointViaPointsTask(Task):
    """Thesis bimanual script: R = mean over via-points and axes of -|c(tg) - Qg|, c the flanges' midpoint."""

    name = 'midpoint_via_points'

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.via_steps = _steps(self.params['via_steps'], 'via_steps')
        self.via_points = _vec(self.params['via_points'], 'via_points', (self.via_steps.size, 3))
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
        _check_steps(self.via_steps, nt, 'via_steps')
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
        self.center = _vec(self.params['center'], 'center', (3,))
        normal = _vec(self.params['normal'], 'normal', (3,))
        if np.linalg.norm(normal) < 1e-9:
            raise ValueError('circle normal must be non-zero')
        self.normal = normal / np.linalg.norm(normal)
        self.radius = float(self.params['radius'])
        if not self.radius > 0:
            raise ValueError(f'circle radius must be positive, got {self.radius}')
        self.warmup_step = int(_steps(self.params['warmup_step'], 'warmup_step')[0])
        self.accel_weight = float(self.params['accel_weight'])
        self.length_weight = float(self.params['length_weight'])

    def demonstrations(self) -> dict[str, Demonstration]:
        spec = self.params['demo']
        c = _vec(spec['center'], 'demo.center', (7,))
        a = _vec(spec['a'], 'demo.a', (7,))
        b = _vec(spec['b'], 'demo.b', (7,))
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
        self.via_steps = _steps(self.params['via_steps'], 'via_steps')
        left = _vec(self.params['left_via_points'], 'left_via_points', (self.via_steps.size, 3))
        n, offset = self.cell.symmetry_plane
        right = left - 2.0 * np.outer(left @ n - offset, n)
        self.via_points = {'left': left, 'right': right}
        self.accel_weight = float(self.params['accel_weight'])

    def demonstrations(self) -> dict[str, Demonstration]:
        left = _min_jerk(self.params['demo'])
        return {'left': left, 'right': mirrored_demonstration(left)}

    def reward(self, trajectories: Mapping[str, Any]) -> np.ndarray:
        self.check_trajectories(trajectories)
        _check_steps(self.via_steps, trajectories['left'].positions.shape[1], 'via_steps')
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
    data = config if isinstance(config, Mapping) else load_config(config)
    entry = data['tasks'].get(name)
    if not isinstance(entry, Mapping):
        raise ValueError(f'task {name!r} is missing from the task configuration')
    merged = {**data.get('defaults', {}), **entry.get('defaults', {})}
    params = dict(entry.get('params', {}))
    for key, value in overrides.items():
        if key in DEFAULT_FIELDS:
            merged[key] = value
        elif key in params:
            params[key] = value
        else:
            raise ValueError(
                f'task {name!r} has no parameter {key!r}; known: {", ".join(sorted(DEFAULT_FIELDS | set(params)))}'
            )
    missing = DEFAULT_FIELDS - set(merged)
    if missing:
        raise ValueError(f'task {name!r} lacks defaults {sorted(missing)}')
    casts = {'int': int, 'float': float, 'bool': bool}
    defaults = TaskDefaults(**{f.name: casts[f.type](merged[f.name]) for f in dataclasses.fields(TaskDefaults)})
    arms = tuple(entry.get('arms', ['left']))
    if not arms or any(a not in ARMS for a in arms):
        raise ValueError(f'task {name!r}: arms must be among {ARMS}, got {arms}')
    return TASKS[name](str(entry.get('description', '')).strip(), arms, defaults, params, cell)
