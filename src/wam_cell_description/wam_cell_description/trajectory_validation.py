"""Validation of joint trajectory commands before execution (docs/design.md §11).

Shared by the sim bridge and the learner's robot backend. ROS-free: it works
on the fields of a trajectory_msgs/JointTrajectory already unpacked into
sequences. A command is rejected, with the reason, when its joint names are
empty, unknown or not the arm's set; it has no points; time_from_start is not
strictly increasing; an array has the wrong size; any value is NaN/inf; a
position is outside the joint limits; a velocity is over the limit (given, or
implied by consecutive positions); or the first point is too far from the
measured pose (the caller must move to the start first). Checks follow the
order of joint_trajectory_controller's ``validate_trajectory_msg`` and OWD's
``AddTrajectory`` (docs/design.md §11).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from . import kinematics as kin

# Relative slack on velocity limits: a spline through valid samples may
# overshoot the sampled velocity by rounding, not by design.
VELOCITY_TOLERANCE = 1e-6
# Slack on the joint limits (rad): an arm held at a limit measures a hair beyond it (2e-7 rad in the
# sim), and a command that starts at the measured pose must not be refused for that.
POSITION_TOLERANCE = 1e-6
# Max |q_first - q_measured| per joint (rad); OWD's ``closeto`` uses 0.1-0.4.
DEFAULT_START_TOLERANCE = 0.05


class TrajectoryRejected(ValueError):
    """A trajectory command failed validation; ``str(exc)`` is the reason."""


@dataclass(frozen=True)
class ValidTrajectory:
    """A validated command with its columns in the expected joint order."""

    times: np.ndarray  # (N,) seconds from start, strictly increasing, >= 0
    positions: np.ndarray  # (N, d)
    velocities: np.ndarray | None  # (N, d) or None
    accelerations: np.ndarray | None  # (N, d) or None


def _point_array(
    name: str, rows: Sequence[Sequence[float]], n_points: int, d: int, optional: bool
) -> np.ndarray | None:
    """(N, d) array of a per-point field; None when optional and empty in every point."""
    sizes = [len(r) for r in rows]
    if len(rows) != n_points:
        raise TrajectoryRejected(f'{name}: {len(rows)} rows for {n_points} points')
    if optional and all(s == 0 for s in sizes):
        return None
    for i, s in enumerate(sizes):
        if s != d:
            raise TrajectoryRejected(f'array sizes wrong: point {i} has {s} {name} for {d} joints')
    arr = np.asarray(rows, dtype=float).reshape(n_points, d)
    if not np.all(np.isfinite(arr)):
        i, j = np.argwhere(~np.isfinite(arr))[0]
        raise TrajectoryRejected(f'NaN/inf in {name} at point {i}, joint {j}')
    return arr


def validate_trajectory(
    joint_names: Sequence[str],
    times: Sequence[float],
    positions: Sequence[Sequence[float]],
    velocities: Sequence[Sequence[float]] | None,
    accelerations: Sequence[Sequence[float]] | None,
    measured_positions: np.ndarray | None,
    expected_names: Sequence[str] = kin.JOINT_NAMES,
    lower: np.ndarray = kin.JOINT_LOWER,
    upper: np.ndarray = kin.JOINT_UPPER,
    velocity_limits: np.ndarray = kin.VELOCITY_LIMITS,
    start_tolerance: float = DEFAULT_START_TOLERANCE,
) -> ValidTrajectory:
    """Check a command (docs/design.md §11) and return it reordered to ``expected_names``.

    ``times`` are the points' time_from_start in seconds; ``velocities`` and
    ``accelerations`` are per-point lists, each all empty (absent) or all of
    the joint count. ``measured_positions`` in ``expected_names`` order, or
    None to skip the start check (a rollout that starts at its first point).
    Raises TrajectoryRejected with the reason.
    """
    names = list(joint_names)
    expected = list(expected_names)
    d = len(expected)
    if not names:
        raise TrajectoryRejected('joint names empty')
    unknown = [n for n in names if n not in expected]
    if unknown:
        raise TrajectoryRejected(f'unknown joint names {unknown}; expected {expected}')
    if len(set(names)) != len(names) or len(names) != d:
        raise TrajectoryRejected(f"joint names {names} are not the arm's set {expected}")
    n = len(times)
    if n == 0 or len(positions) == 0:
        raise TrajectoryRejected('no points')
    t = np.asarray(times, dtype=float)
    if not np.all(np.isfinite(t)):
        raise TrajectoryRejected('NaN/inf in time_from_start')
    if t[0] < 0:
        raise TrajectoryRejected(f'negative time_from_start {t[0]:.6g} s at point 0')
    steps = np.diff(t)
    if np.any(steps <= 0):
        i = int(np.argmax(steps <= 0)) + 1
        raise TrajectoryRejected(
            f'time_from_start not strictly increasing at point {i} ({t[i - 1]:.6g} s then {t[i]:.6g} s)'
        )
    order = [names.index(e) for e in expected]
    q = _point_array('positions', positions, n, d, optional=False)[:, order]
    v = None if velocities is None else _point_array('velocities', velocities, n, d, optional=True)
    a = None if accelerations is None else _point_array('accelerations', accelerations, n, d, optional=True)
    v = None if v is None else v[:, order]
    a = None if a is None else a[:, order]
    lower, upper = np.asarray(lower, float), np.asarray(upper, float)
    bad = (q < lower - POSITION_TOLERANCE) | (q > upper + POSITION_TOLERANCE)
    if bad.any():
        i, j = np.argwhere(bad)[0]
        raise TrajectoryRejected(
            f'position outside the joint limits: point {i} {expected[j]} = {q[i, j]:.6g} rad '
            f'not in [{lower[j]:.6g}, {upper[j]:.6g}]'
        )
    vmax = np.asarray(velocity_limits, float) * (1.0 + VELOCITY_TOLERANCE)
    if v is not None and np.any(np.abs(v) > vmax):
        i, j = np.argwhere(np.abs(v) > vmax)[0]
        raise TrajectoryRejected(
            f'velocity over the limit: point {i} {expected[j]} = {v[i, j]:.6g} rad/s, limit {velocity_limits[j]:.6g}'
        )
    if n > 1:
        implied = np.abs(np.diff(q, axis=0)) / steps[:, None]
        if np.any(implied > vmax):
            i, j = np.argwhere(implied > vmax)[0]
            raise TrajectoryRejected(
                f'velocity over the limit: {expected[j]} moves at {implied[i, j]:.6g} rad/s between points '
                f'{i} and {i + 1}, limit {velocity_limits[j]:.6g}'
            )
    if measured_positions is not None:
        measured = np.asarray(measured_positions, dtype=float)
        gap = np.abs(q[0] - measured)
        if np.any(gap > start_tolerance):
            j = int(np.argmax(gap))
            raise TrajectoryRejected(
                f'first point too far from the measured pose: {expected[j]} differs by {gap[j]:.4g} rad '
                f'(tolerance {start_tolerance:.4g}); move to the start first'
            )
        if t[0] > 0 and np.any(gap / t[0] > vmax):
            j = int(np.argmax(gap / t[0] / vmax))
            raise TrajectoryRejected(
                f'velocity over the limit: reaching the first point moves {expected[j]} at '
                f'{gap[j] / t[0]:.6g} rad/s, limit {velocity_limits[j]:.6g}'
            )
    return ValidTrajectory(t, q, v, a)


def checked_joint_positions(values: Sequence[float]) -> np.ndarray:
    """Seven finite joint positions within the joint limits (to POSITION_TOLERANCE), clipped into them.

    ValueError naming what is wrong otherwise.
    """
    if len(values) != 7:
        raise ValueError(f'need 7 joint positions, got {len(values)}')
    q = np.asarray(values, dtype=float)
    if not np.all(np.isfinite(q)):
        raise ValueError('a joint position is not finite')
    outside = np.flatnonzero((q < kin.JOINT_LOWER - POSITION_TOLERANCE) | (q > kin.JOINT_UPPER + POSITION_TOLERANCE))
    if outside.size:
        j = int(outside[0])
        raise ValueError(
            f'joint {j + 1} position {q[j]:.4g} rad is outside [{kin.JOINT_LOWER[j]:g}, {kin.JOINT_UPPER[j]:g}]'
        )
    return np.clip(q, kin.JOINT_LOWER, kin.JOINT_UPPER)


def measured_start(
    measured: np.ndarray, lower: np.ndarray = kin.JOINT_LOWER, upper: np.ndarray = kin.JOINT_UPPER
) -> np.ndarray:
    """A measured pose as the first point of a command from it: clipped into the joint limits.

    An arm holding a pose on a limit (the start-up pose has J2 and J4 on theirs) reads a hair
    beyond it; the command must still start inside, within the start tolerance of the arm.
    """
    return np.clip(np.asarray(measured, dtype=float), lower, upper)


DEFAULT_LIMIT_MARGIN = 0.9  # time-scaled motions use at most this fraction of each limit


@dataclass(frozen=True)
class TimeScale:
    """The uniform time-scale factor a motion needs, and what sets it."""

    factor: float  # >= 1: multiply every time by this (velocities / factor, accelerations / factor^2)
    joint: str  # the joint whose peak sets the factor
    kind: str  # "velocity" or "acceleration"
    peak: float  # that joint's peak |velocity| (rad/s) or |acceleration| (rad/s^2), unscaled
    limit: float  # its limit

    def describe(self) -> str:
        unit = 'rad/s' if self.kind == 'velocity' else 'rad/s^2'
        return (
            f'{self.joint} reaches {self.peak:.4g} {unit} ({self.kind} limit {self.limit:.4g} {unit}, '
            f'margin {self.margin_used:.2f})'
        )

    def refusal(self) -> str:
        """Why a demonstration is refused when time scaling is off."""
        return f'the demonstration is faster than the arm: {self.describe()}; set time_scaling true to slow it down'

    @property
    def margin_used(self) -> float:
        return self.peak / self.limit


def time_scale_needed(
    times: np.ndarray,
    positions: np.ndarray,
    velocities: np.ndarray | None = None,
    margin: float = DEFAULT_LIMIT_MARGIN,
    joint_names: Sequence[str] = kin.JOINT_NAMES,
    velocity_limits: np.ndarray = kin.VELOCITY_LIMITS,
    acceleration_limits: np.ndarray = kin.ACCELERATION_LIMITS,
) -> TimeScale:
    r"""Smallest factor s >= 1 such that the motion played s times slower stays within ``margin`` of the limits.

    Uniform time scaling t' = s t divides velocities by s and accelerations by s^2, so

    .. math:: s = \max\Big(1, \max_j \frac{|\dot q_j|}{m \, \dot q_{j,max}},
              \max_j \sqrt{\frac{|\ddot q_j|}{m \, \ddot q_{j,max}}}\Big)

    Velocities are the larger of the given ones and those implied by consecutive positions;
    accelerations are the differences of those velocities over the point spacing.
    """
    t = np.asarray(times, float)
    q = np.asarray(positions, float)
    if t.ndim != 1 or q.shape[0] != t.size or t.size < 2 or np.any(np.diff(t) <= 0):
        raise ValueError('need two or more points with strictly increasing times')
    if not 0 < margin <= 1:
        raise ValueError(f'margin must be in (0, 1], got {margin}')
    v = np.gradient(q, t, axis=0)
    if velocities is not None:
        v = np.where(np.abs(velocities) > np.abs(v), velocities, v)
    a = np.gradient(v, t, axis=0)
    v_ratio = np.max(np.abs(v), axis=0) / (margin * np.asarray(velocity_limits, float))
    a_ratio = np.sqrt(np.max(np.abs(a), axis=0) / (margin * np.asarray(acceleration_limits, float)))
    jv, ja = int(np.argmax(v_ratio)), int(np.argmax(a_ratio))
    if v_ratio[jv] >= a_ratio[ja]:
        return TimeScale(
            max(1.0, float(v_ratio[jv])),
            joint_names[jv],
            'velocity',
            float(np.max(np.abs(v[:, jv]))),
            float(velocity_limits[jv]),
        )
    return TimeScale(
        max(1.0, float(a_ratio[ja])),
        joint_names[ja],
        'acceleration',
        float(np.max(np.abs(a[:, ja]))),
        float(acceleration_limits[ja]),
    )


def slowest(scales: Sequence[TimeScale]) -> TimeScale:
    """The scale of several arms' motions played together: one factor, so they stay in step."""
    return max(scales, key=lambda s: s.factor)
