"""Clearance of the two arms from each other and from the table (docs/design.md §3.4).

Each arm is the chain of capsules of its URDF: the mounting housing, then link i from the
origin of DH frame i-1 to that of frame i with radius ``LINK_RADII[i]`` (a zero-length link is
a sphere at its joint). The distance of two capsules is that of their axis segments less both
radii; of a capsule from the table, the height of its lower end above the table top less its
radius. Trajectories are checked at every sample, batched over rollouts and samples.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping

import numpy as np

from .kinematics import ARMS, BASE_HEIGHT, Cell, link_transforms
from .urdf import BASE_RADIUS, LINK_RADII

LINK_NAMES = ('wam_base',) + tuple(f'wam_link{i + 1}' for i in range(7))
RADII = np.array((BASE_RADIUS,) + tuple(LINK_RADII))
# The housing capsule's axis, in the base frame: the cylinder from the table to 0.12 m below the
# shoulder, less the capsule's rounded ends.
_HOUSING = np.array([[0.0, 0.0, -BASE_HEIGHT + BASE_RADIUS], [0.0, 0.0, -0.12]])
DEFAULT_CLEARANCE = 0.03  # m between any two surfaces


@dataclass(frozen=True)
class Contact:
    """The closest approach that breaks the clearance: which links, when, how close (m, surface to surface)."""

    rollout: int
    sample: int
    time: float
    first: str
    second: str
    distance: float
    clearance: float

    def describe(self) -> str:
        return (
            f'{self.first} and {self.second} come {self.distance:.3f} m close at t = {self.time:.2f} s '
            f'(clearance {self.clearance:g} m)'
        )


def capsule_axes(q: np.ndarray, base: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Start and end points (..., 8, 3) of an arm's capsule axes, housing first, in the world frame."""
    frames = link_transforms(q, base)
    origins = frames[..., :3, 3]  # DH frames 1..7
    shoulder = np.broadcast_to(base[:3, 3], origins.shape[:-2] + (1, 3))
    housing = (_HOUSING @ base[:3, :3].T + base[:3, 3]).astype(float)
    housing = np.broadcast_to(housing, origins.shape[:-2] + (2, 3))
    starts = np.concatenate([housing[..., :1, :], shoulder, origins[..., :-1, :]], axis=-2)
    ends = np.concatenate([housing[..., 1:, :], origins], axis=-2)
    return starts, ends


def segment_distances(p1: np.ndarray, q1: np.ndarray, p2: np.ndarray, q2: np.ndarray) -> np.ndarray:
    """Distance between segments [p1, q1] and [p2, q2], broadcast over leading axes (..., 3) -> (...).

    The closest points s, t in [0, 1] of the two lines, clamped to the segments in turn
    (Ericson, Real-Time Collision Detection, 2005, §5.1.9); degenerate segments are points.
    """
    d1, d2, r = q1 - p1, q2 - p2, p1 - p2
    a = np.einsum('...i,...i', d1, d1)
    e = np.einsum('...i,...i', d2, d2)
    f = np.einsum('...i,...i', d2, r)
    c = np.einsum('...i,...i', d1, r)
    b = np.einsum('...i,...i', d1, d2)
    eps = 1e-12
    first_is_point, second_is_point = a <= eps, e <= eps
    safe_a, safe_e = np.where(first_is_point, 1.0, a), np.where(second_is_point, 1.0, e)
    denom = a * e - b * b
    safe_denom = np.where(denom > eps, denom, 1.0)
    # Closest points of the two lines (s = 0 for parallel ones), then t for that s.
    s = np.where(denom > eps, np.clip((b * f - c * e) / safe_denom, 0.0, 1.0), 0.0)
    t = (b * s + f) / safe_e
    # t outside [0, 1]: clamp it and take the s closest to that end of the second segment.
    t_clamped = np.clip(t, 0.0, 1.0)
    s = np.where(t != t_clamped, np.clip((b * t_clamped - c) / safe_a, 0.0, 1.0), s)
    # A point against a segment, or two points.
    s = np.where(second_is_point, np.clip(-c / safe_a, 0.0, 1.0), s)
    t_clamped = np.where(second_is_point, 0.0, t_clamped)
    s = np.where(first_is_point, 0.0, s)
    t_clamped = np.where(first_is_point & ~second_is_point, np.clip(f / safe_e, 0.0, 1.0), t_clamped)
    closest1 = p1 + s[..., None] * d1
    closest2 = p2 + t_clamped[..., None] * d2
    return np.linalg.norm(closest1 - closest2, axis=-1)


def first_contact(
    trajectories: Mapping[str, np.ndarray], cell: Cell, dt: float, clearance: float = DEFAULT_CLEARANCE
) -> list[Contact | None]:
    """Per rollout, the first sample where two arms or an arm and the table come closer than ``clearance``.

    ``trajectories`` maps each arm of the cell to joint positions (K, Nt, 7) on one time grid of
    step ``dt``; an arm alone is checked against the table only. The contact reported is the
    closest pair at the first sample that breaks the clearance; None where none does.
    """
    arms = [a for a in ARMS if a in trajectories]
    axes = {a: capsule_axes(np.asarray(trajectories[a], dtype=float), cell.base(a)) for a in arms}
    k, nt = np.shape(trajectories[arms[0]])[:2]
    names, gaps = [], []
    for arm in arms:  # every link but the housing against the table
        starts, ends = axes[arm]
        lowest = np.minimum(starts[..., 1:, 2], ends[..., 1:, 2])
        gaps.append(lowest - RADII[1:] - cell.table_height)
        names += [(f'{arm} {n}', 'the table') for n in LINK_NAMES[1:]]
    if len(arms) == 2:
        (s1, e1), (s2, e2) = axes['left'], axes['right']
        dist = segment_distances(s1[..., :, None, :], e1[..., :, None, :], s2[..., None, :, :], e2[..., None, :, :])
        gaps.append((dist - RADII[:, None] - RADII[None, :]).reshape(k, nt, -1))
        names += [(f'left {a}', f'right {b}') for a in LINK_NAMES for b in LINK_NAMES]
    gap = np.concatenate(gaps, axis=-1)  # (K, Nt, pairs)
    too_close = gap < clearance
    out: list[Contact | None] = []
    for rollout in range(k):
        samples = np.flatnonzero(too_close[rollout].any(axis=-1))
        if samples.size == 0:
            out.append(None)
            continue
        sample = int(samples[0])
        pair = int(np.argmin(gap[rollout, sample]))
        first, second = names[pair]
        distance = float(gap[rollout, sample, pair])
        out.append(Contact(rollout, sample, sample * dt, first, second, distance, clearance))
    return out
