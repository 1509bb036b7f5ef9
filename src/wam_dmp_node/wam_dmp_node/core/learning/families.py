"""Task families: random variants of a task drawn from a seed (docs/design.md §12.2).

A variant is what a user would bring to the cell instead of the task the defaults were tuned on:
another demonstration (goal, duration), other via-points at other steps, another number of basis
functions. `variant(family, seed)` is deterministic; the benchmarks tune on seeds
`TUNING_SEEDS` and report on `REPORT_SEEDS` only, so nothing reported was tuned on.

Each variant is an `EpisodeConfig`'s ``task`` / ``task_params`` / ``num_basis``; every other setting
stays the task's default.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from wam_cell_description.kinematics import ARMS, JOINT_LOWER, JOINT_UPPER
from wam_dmp_node.core.learning.tasks import get_task

TUNING_SEEDS = range(1000, 1020)
REPORT_SEEDS = range(0, 20)
NUM_BASIS_CHOICES = (10, 15, 20)
# Joint-space reach of a via-point from the demonstration (rad per joint), and Cartesian reach of the
# two-arm via-points from the demonstration's hands (m): offsets the demonstrations' arms can follow.
JOINT_REACH = 0.35
HAND_REACH = (0.04, 0.12)
LIMIT_MARGIN = 0.15  # rad kept from every joint limit by a variant's demonstration and via-point


@dataclass(frozen=True)
class Variant:
    """One member of a family: what `EpisodeConfig` takes for it."""

    family: str
    seed: int
    task: str
    num_basis: int
    task_params: dict[str, Any] = field(default_factory=dict)

    def config_fields(self) -> dict[str, Any]:
        """The `EpisodeConfig` keyword arguments of the variant."""
        return {'task': self.task, 'num_basis': self.num_basis, 'task_params': self.task_params}


def _inside_limits(q: np.ndarray) -> np.ndarray:
    lo, hi = JOINT_LOWER + LIMIT_MARGIN, JOINT_UPPER - LIMIT_MARGIN
    return np.clip(q, lo, hi)


def _duration(rng: np.random.Generator) -> float:
    """A duration of 0.8–1.5 s on the 10 ms grid."""
    return float(rng.integers(80, 151)) / 100.0


def _via_point(rng: np.random.Generator) -> Variant:
    """via_point: demo 0 → goal (0.5–1.5 rad per joint) in 0.8–1.5 s; the via-point within JOINT_REACH of it."""
    base = get_task('via_point')
    start = np.asarray(base.params['demo']['start'], dtype=float)
    goal = _inside_limits(start + rng.uniform(0.5, 1.5, 7))
    duration = _duration(rng)
    num_steps = int(round(duration * 100))
    via_step = int(rng.integers(int(0.25 * num_steps), int(0.75 * num_steps)))
    demo = {'start': start.tolist(), 'goal': goal.tolist(), 'duration': duration, 'dt': 0.01}
    demo_task = get_task('via_point', demo=demo)
    on_demo = demo_task.demonstrations()['left'].positions[via_step]
    via = _inside_limits(on_demo + rng.uniform(-JOINT_REACH, JOINT_REACH, 7))
    params = {'demo': demo, 'via_step': via_step, 'via_point': via.tolist()}
    return Variant('via_point', 0, 'via_point', int(rng.choice(NUM_BASIS_CHOICES)), params)


def _two_arm_demo(rng: np.random.Generator, task: str) -> dict[str, Any]:
    """The box lift of `task` with its goal moved by up to ±0.15 rad per joint and a 0.8–1.5 s duration."""
    demo = dict(get_task(task).params['demo'])
    goal = _inside_limits(np.asarray(demo['goal'], dtype=float) + rng.uniform(-0.15, 0.15, 7))
    return {**demo, 'goal': goal.tolist(), 'duration': _duration(rng), 'dt': 0.01}


def _via_steps(rng: np.random.Generator, num_steps: int) -> list[int]:
    """Three via steps in 15–90 % of the motion, at least a tenth of it apart."""
    while True:
        steps = np.sort(rng.integers(int(0.15 * num_steps), int(0.9 * num_steps), 3))
        if np.all(np.diff(steps) >= num_steps // 10):
            return steps.tolist()


def _hand_offsets(rng: np.random.Generator, count: int) -> np.ndarray:
    """`count` Cartesian offsets with lengths in HAND_REACH and uniform directions."""
    directions = rng.standard_normal((count, 3))
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    return directions * rng.uniform(*HAND_REACH, (count, 1))


def _midpoint_via_points(rng: np.random.Generator) -> Variant:
    """midpoint_via_points, both arms learning: the hands' midpoint through three offset via-points."""
    demo = _two_arm_demo(rng, 'midpoint_via_points')
    steps = _via_steps(rng, int(round(demo['duration'] * 100)))
    task = get_task('midpoint_via_points', demo=demo, via_steps=steps, via_points=np.zeros((3, 3)).tolist())
    demos = task.demonstrations()
    mid = 0.5 * sum(task.flange(a, demos[a].positions[steps]) for a in ARMS)
    params = {
        'learners': list(ARMS),
        'demo': demo,
        'via_steps': steps,
        'via_points': (mid + _hand_offsets(rng, 3)).tolist(),
    }
    return Variant('midpoint_via_points', 0, 'midpoint_via_points', int(rng.choice(NUM_BASIS_CHOICES)), params)


def _symmetric_via_points(rng: np.random.Generator) -> Variant:
    """symmetric_via_points: the left hand through three offset via-points, the right through their mirrors."""
    demo = _two_arm_demo(rng, 'symmetric_via_points')
    steps = _via_steps(rng, int(round(demo['duration'] * 100)))
    task = get_task('symmetric_via_points', demo=demo, via_steps=steps, left_via_points=np.zeros((3, 3)).tolist())
    left = task.flange('left', task.demonstrations()['left'].positions[steps])
    params = {'demo': demo, 'via_steps': steps, 'left_via_points': (left + _hand_offsets(rng, 3)).tolist()}
    return Variant('symmetric_via_points', 0, 'symmetric_via_points', int(rng.choice(NUM_BASIS_CHOICES)), params)


FAMILIES: dict[str, Callable[[np.random.Generator], Variant]] = {
    'via_point': _via_point,
    'midpoint_via_points': _midpoint_via_points,
    'symmetric_via_points': _symmetric_via_points,
}


def variant(family: str, seed: int) -> Variant:
    """Variant ``seed`` of ``family`` (one of FAMILIES), the same on every machine."""
    if family not in FAMILIES:
        raise ValueError(f'unknown task family {family!r}; choose one of {", ".join(FAMILIES)}')
    if int(seed) != seed or seed < 0:
        raise ValueError(f'a variant seed is a non-negative integer, got {seed!r}')
    rng = np.random.default_rng([int(seed), sorted(FAMILIES).index(family)])
    drawn = FAMILIES[family](rng)
    return Variant(drawn.family, int(seed), drawn.task, drawn.num_basis, drawn.task_params)
