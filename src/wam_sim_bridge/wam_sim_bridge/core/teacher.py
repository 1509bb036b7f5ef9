"""Scripted kinesthetic demonstration: a two-hand path and the spring that pulls each flange along it.

The default path moves the left hand from ``left_start`` to ``left_end`` on a
vertical arc with a minimum-jerk timing; the right hand follows the mirror
image through the cell's symmetry plane (x = l1 / 2, docs/design.md §3.2), i.e. the
plane variety of the thesis's §5.2.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from wam_cell_description import kinematics as kin
from wam_cell_description.geometry import reflect
from wam_cell_description.motion import min_jerk


@dataclass(frozen=True)
class MirrorPath:
    """Left-hand arc and its mirror; ``positions``/``velocities`` at times t (s) -> (..., 2, 3) [left, right]."""

    left_start: np.ndarray = field(default_factory=lambda: np.array([0.2, 0.5, 0.05]))
    left_end: np.ndarray = field(default_factory=lambda: np.array([0.36, 0.6, 0.3]))
    arc_height: float = 0.12
    duration: float = 6.0
    cell: kin.Cell = field(default_factory=kin.Cell)

    def __post_init__(self) -> None:
        if not (self.duration > 0 and np.isfinite(self.duration)):
            raise ValueError('duration must be positive')
        for v in (self.left_start, self.left_end):
            if np.shape(v) != (3,) or not np.all(np.isfinite(v)):
                raise ValueError('path end points must be finite 3-vectors')

    def _phase(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Minimum-jerk phase u(t) in [0, 1] and du/dt."""
        u, du, _ = min_jerk(np.asarray(t, float) / self.duration)
        return u, du / self.duration

    def left(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Left target position and velocity at t, each (..., 3)."""
        u, du = self._phase(t)
        a, b = np.asarray(self.left_start, float), np.asarray(self.left_end, float)
        up = np.array([0.0, 0.0, 1.0])
        p = a + u[..., None] * (b - a) + (self.arc_height * np.sin(np.pi * u))[..., None] * up
        v = du[..., None] * ((b - a) + (self.arc_height * np.pi * np.cos(np.pi * u))[..., None] * up)
        return p, v

    def targets(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Positions and velocities (..., 2, 3) of both hands at t."""
        n, off = self.cell.symmetry_plane
        p, v = self.left(t)
        pr, vr = reflect(p, n, off), reflect(v, n, 0.0)
        return np.stack([p, pr], axis=-2), np.stack([v, vr], axis=-2)


def start_configurations(path: MirrorPath, q_seed: np.ndarray) -> np.ndarray:
    """Joint poses (2, 7) with both flanges at the path start.

    Left by IK, right by the joint mirror (docs/design.md §3.2).
    """
    ik = kin.inverse_kinematics(path.left_start, q_seed, q_rest=q_seed)
    if not ik.success:
        raise ValueError(f'path start {path.left_start} is out of reach (IK error {ik.error:.3g} m)')
    q_right = kin.mirror_joint_map(ik.q, path.cell)
    if not kin.within_limits(q_right):
        raise ValueError('the mirrored start pose of the right arm violates its joint limits')
    return np.stack([ik.q, q_right])


def clipped_force(force: np.ndarray, max_norm: float) -> np.ndarray:
    """``force`` scaled down to ``max_norm`` if its norm is over it; finite ``force`` gives a finite result.

    The norm is taken of the force divided by its largest component, so a force whose norm overflows
    (components near 1e308) is still a push of ``max_norm`` in its direction, not of zero.
    """
    force = np.asarray(force, float)
    largest = float(np.max(np.abs(force)))
    if largest == 0.0:
        return force
    direction = force / largest
    length = float(np.linalg.norm(direction))
    if largest * length <= max_norm:
        return force
    return direction * (max_norm / length)
