"""The cell's frames (docs/design.md §3.5): the tf tree of :func:`urdf.cell_urdf` from the kinematics.

With A_i = Rz(q_i) F_i (:data:`kinematics.DH_FIXED_PARTS`), URDF link ``wam_link{i}`` is DH frame
i-1 turned by q_i, so the joint ``wam_j{i}`` carries its parent to it by F_{i-1} Rz(q_i) (F_0 = I),
and the fixed joint to ``wam_flange`` by F_7. The bases and the flanges are fixed (``/tf_static``);
the seven joints of each arm move (``/tf``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from . import kinematics as kin

WORLD_FRAME = 'world'  # the left base frame (kinematics.Cell)
LINKS: tuple[str, ...] = ('wam_base', *(f'wam_link{i}' for i in range(1, 8)), 'wam_flange')


def frame_name(arm: str, link: str) -> str:
    """The cell's name of one arm's link or joint: ``left_wam_link3``, ``right_wam_j1``."""
    if arm not in kin.ARMS:
        raise ValueError(f'arm must be one of {kin.ARMS}, got {arm!r}')
    return f'{arm}_{link}'


@dataclass(frozen=True)
class FrameTransform:
    """The pose of ``child`` in ``parent`` (4x4, or a batch of them over leading dimensions)."""

    parent: str
    child: str
    matrix: np.ndarray


def static_transforms(cell: kin.Cell | None = None) -> list[FrameTransform]:
    """The cell's fixed transforms: world -> each base, each ``wam_link7`` -> its flange."""
    cell = kin.Cell() if cell is None else cell
    out = []
    for arm in kin.ARMS:
        out.append(FrameTransform(WORLD_FRAME, frame_name(arm, 'wam_base'), cell.base(arm)))
        out.append(FrameTransform(frame_name(arm, 'wam_link7'), frame_name(arm, 'wam_flange'), kin.DH_FIXED_PARTS[6]))
    return out


def joint_transforms(arm: str, q: np.ndarray) -> list[FrameTransform]:
    """One arm's seven moving transforms F_{i-1} Rz(q_i) for joint positions ``q`` (..., 7)."""
    q = np.asarray(q, dtype=float)
    if q.ndim == 0 or q.shape[-1] != 7:
        raise ValueError(f'joint positions must have shape (..., 7), got {q.shape}')
    c, s = np.cos(q), np.sin(q)
    rz = np.zeros(q.shape + (4, 4))
    rz[..., 0, 0], rz[..., 0, 1], rz[..., 1, 0], rz[..., 1, 1] = c, -s, s, c
    rz[..., 2, 2] = rz[..., 3, 3] = 1.0
    out = []
    for i in range(7):
        parent = frame_name(arm, LINKS[i])
        matrix = rz[..., i, :, :] if i == 0 else kin.DH_FIXED_PARTS[i - 1] @ rz[..., i, :, :]
        out.append(FrameTransform(parent, frame_name(arm, LINKS[i + 1]), matrix))
    return out


def _joint_origins() -> tuple[np.ndarray, np.ndarray]:
    fixed = np.concatenate([np.eye(4)[None], kin.DH_FIXED_PARTS[:6]])
    return fixed[:, :3, 3].copy(), Rotation.from_matrix(fixed[:, :3, :3]).as_quat()


# Joint i moves its child by F_{i-1} Rz(q_i): the translation is F_{i-1}'s, the rotation F_{i-1}'s then q_i about z.
JOINT_TRANSLATIONS, _JOINT_ORIGIN_QUATERNIONS = _joint_origins()


@dataclass(frozen=True)
class ArmFrames:
    """One arm's seven moving transforms as tf carries them: fixed frames and translations, rotations of q."""

    arm: str

    @property
    def parents(self) -> tuple[str, ...]:
        return tuple(frame_name(self.arm, link) for link in LINKS[:7])

    @property
    def children(self) -> tuple[str, ...]:
        return tuple(frame_name(self.arm, link) for link in LINKS[1:8])

    @staticmethod
    def quaternions(q: np.ndarray) -> np.ndarray:
        """(..., 7, 4) rotations (x, y, z, w) of the joint transforms: quat(F_{i-1}) * quat(Rz(q_i))."""
        q = np.asarray(q, dtype=float)
        half = q / 2.0
        z, w = np.sin(half), np.cos(half)
        a = _JOINT_ORIGIN_QUATERNIONS
        # Hamilton product a * (0, 0, z, w).
        return np.stack(
            [
                a[:, 0] * w + a[:, 1] * z,
                a[:, 1] * w - a[:, 0] * z,
                a[:, 2] * w + a[:, 3] * z,
                a[:, 3] * w - a[:, 2] * z,
            ],
            axis=-1,
        )
