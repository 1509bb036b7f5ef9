"""Pictures of a recorded or learned motion (docs/design.md §13): stick figures of both arms and joint plots.

The arms are drawn as the chain of their DH frame origins (base, shoulder, elbow, wrist, flange)
from the kinematics of the cell, above the table; a strip of frames equally spaced in time shows
the motion, the flange paths drawn faintly in every frame.
"""

from __future__ import annotations

from pathlib import Path
from typing import Mapping

import matplotlib

matplotlib.use('Agg')

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from wam_cell_description import driver_interface as driver  # noqa: E402
from wam_cell_description import kinematics as kin  # noqa: E402
from wam_dmp_node.core.files.demo_sources import load_mcap_demonstrations  # noqa: E402
from wam_dmp_node.core.files.mcap_reader import read_info  # noqa: E402
from wam_dmp_node.core.learning.demonstration import Demonstration  # noqa: E402

ARM_COLOURS = {'left': 'tab:blue', 'right': 'tab:orange'}
PLOT_DT = 0.01  # s between the samples the pictures are drawn from


def motion_topics(path: str | Path) -> dict[str, str]:
    """Arm -> the JointState topic to draw.

    A learned motion's executed samples, else its commanded ones, else the arm's joint states.
    """
    topics = set(read_info(path).channels)
    chosen = {}
    for arm in kin.ARMS:
        for topic in (f'/learned/{arm}/executed', f'/learned/{arm}/commanded', driver.topic(arm, driver.JOINT_STATES)):
            if topic in topics:
                chosen[arm] = topic
                break
    if not chosen:
        raise ValueError(f'{path} holds no joint states of an arm (topics: {", ".join(sorted(topics)) or "none"})')
    return chosen


def load_motion(path: str | Path) -> dict[str, Demonstration]:
    """Arm -> its motion in a recording or learned motion, on a common grid of PLOT_DT."""
    return load_mcap_demonstrations(path, motion_topics(path), PLOT_DT)


def arm_points(q: np.ndarray, base: np.ndarray) -> np.ndarray:
    """(..., 9, 3): the table under the base, the base, then DH frames 1..7's origins."""
    frames = kin.link_transforms(q, base)[..., :3, 3]
    below = base[:3, 3] + base[:3, 2] * -kin.BASE_HEIGHT
    lead = np.broadcast_to(np.stack([below, base[:3, 3]]), q.shape[:-1] + (2, 3))
    return np.concatenate([lead, frames], axis=-2)


def _save(fig: plt.Figure, path: str | Path, title: str) -> Path:
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def plot_stick_frames(
    motion: Mapping[str, Demonstration],
    path: str | Path,
    cell: kin.Cell | None = None,
    frames: int = 6,
    title: str = '',
) -> Path:
    """A PNG strip of ``frames`` stick figures of the arms, equally spaced over the motion."""
    if not 1 <= frames <= 24:
        raise ValueError(f'frames must be within 1..24, got {frames}')
    cell = kin.Cell() if cell is None else cell
    points = {arm: arm_points(demo.positions, cell.base(arm)) for arm, demo in motion.items()}
    t = next(iter(motion.values())).t
    picks = np.linspace(0, t.size - 1, frames).round().astype(int)
    every = np.concatenate([p.reshape(-1, 3) for p in points.values()])
    lo, hi = every.min(axis=0), every.max(axis=0)
    centre, half = (lo + hi) / 2, (hi - lo).max() / 2 + 0.05
    fig = plt.figure(figsize=(3.0 * frames, 3.6))
    for column, k in enumerate(picks):
        ax = fig.add_subplot(1, frames, column + 1, projection='3d')
        for arm, p in points.items():
            colour = ARM_COLOURS.get(arm, 'k')
            ax.plot(*p[:, -1].T, color=colour, alpha=0.25, lw=1)
            ax.plot(*p[k].T, '-o', color=colour, lw=3, ms=3, label=arm)
        ax.set_xlim(centre[0] - half, centre[0] + half)
        ax.set_ylim(centre[1] - half, centre[1] + half)
        ax.set_zlim(centre[2] - half, centre[2] + half)
        ax.set_box_aspect((1, 1, 1))
        ax.view_init(elev=25, azim=-90)  # from behind the bases, on the cell's plane of symmetry
        ax.set_xticklabels([])
        ax.set_yticklabels([])
        ax.set_zticklabels([])
        ax.set_title(f't = {t[k]:.2f} s', fontsize=9)
        if column == 0:
            ax.legend(loc='upper left', fontsize=8)
    return _save(fig, path, title)


def plot_joints(motion: Mapping[str, Demonstration], path: str | Path, title: str = '') -> Path:
    """A PNG of every joint's position over time, one panel per arm, with the joint limits' span."""
    fig, axes = plt.subplots(1, len(motion), figsize=(6.0 * len(motion), 3.8), squeeze=False, sharey=True)
    for ax, (arm, demo) in zip(axes[0], motion.items()):
        for j, name in enumerate(demo.joint_names):
            ax.plot(demo.t, demo.positions[:, j], label=name)
        ax.set_title(f'{arm} arm')
        ax.set_xlabel('time (s)')
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel('joint position (rad)')
    axes[0][-1].legend(loc='center left', bbox_to_anchor=(1.0, 0.5), fontsize=8)
    return _save(fig, path, title)


def plot_recording(
    source: str | Path, out_dir: str | Path, name: str | None = None, frames: int = 6, cell: kin.Cell | None = None
) -> tuple[Path, Path]:
    """``<name>_frames.png`` and ``<name>_joints.png`` of a recording in ``out_dir``; their paths."""
    source = Path(source)
    motion = load_motion(source)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    name = name or source.stem
    title = f'{source.name}: {", ".join(motion)}'
    return (
        plot_stick_frames(motion, out_dir / f'{name}_frames.png', cell, frames, title),
        plot_joints(motion, out_dir / f'{name}_joints.png', title),
    )
