"""3-D plot of both hands' paths and their fitted symmetry (thesis figures 1-3, docs/design.md §13)."""

from __future__ import annotations

import matplotlib

matplotlib.use('Agg')

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from mpl_toolkits.mplot3d.art3d import Poly3DCollection  # noqa: E402

from wam_dmp_node.core.learning.symmetry import Variety, _check_paths  # noqa: E402


def _plane_patch(n: np.ndarray, d: float, pts: np.ndarray, margin: float) -> np.ndarray:
    """Corners (4, 3) of the rectangle of the plane n.p = d covering the projected points."""
    helper = np.eye(3)[np.argmin(np.abs(n))]
    e1 = np.cross(n, helper)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(n, e1)
    origin = d * n
    uv = (pts - origin) @ np.stack([e1, e2]).T
    lo, hi = uv.min(axis=0) - margin, uv.max(axis=0) + margin
    corners = np.array([[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]])
    return origin + corners @ np.stack([e1, e2])


def plot_symmetry(
    p1: np.ndarray,
    p2: np.ndarray,
    variety: Variety | None,
    path: str,
    title: str = 'Symmetric trajectories',
    labels: tuple[str, str] = ('left', 'right'),
) -> None:
    """Write a PNG of both end-effector paths (m, world frame) with the fitted variety.

    A plane is drawn as a translucent patch, a line as a segment, a point as a
    star, a translation as an arrow; the image of path 1 is dashed so the
    fit quality is visible. ``variety=None`` plots the paths alone (no symmetry).
    """
    p1, p2 = _check_paths(p1, p2)
    pts = np.vstack([p1, p2])
    span = float(np.ptp(pts, axis=0).max()) or 0.1
    fig = plt.figure(figsize=(7.0, 6.0))
    ax = fig.add_subplot(projection='3d')
    for p, label, colour in ((p1, labels[0], 'tab:blue'), (p2, labels[1], 'tab:red')):
        ax.plot(*p.T, color=colour, lw=2.0, label=label)
        ax.scatter(*p[0], color=colour, marker='o', s=40, depthshade=False)
    ax.scatter([], [], [], color='k', marker='o', s=40, label='start')
    if variety is not None:
        mirrored = variety.mirror(p1)
        ax.plot(*mirrored.T, color='tab:blue', lw=1.0, ls='--', label=f'image of {labels[0]}')
        pts = np.vstack([pts, mirrored])
        name = f'{variety.kind} (RMS {variety.rms * 1e3:.2f} mm)'
        if variety.kind == 'plane':
            corners = _plane_patch(variety.A[0], float(variety.b[0]), pts, 0.2 * span)
            patch = Poly3DCollection([corners], alpha=0.25, facecolor='tab:green', edgecolor='tab:green')
            ax.add_collection3d(patch)
            ax.plot([], [], color='tab:green', lw=6, alpha=0.4, label=name)
            pts = np.vstack([pts, corners])
        elif variety.kind == 'line':
            u = np.cross(variety.A[0], variety.A[1])
            c = variety.A.T @ variety.b
            s = (pts - c) @ u
            seg = c + np.outer([s.min() - 0.2 * span, s.max() + 0.2 * span], u)
            ax.plot(*seg.T, color='tab:green', lw=2.5, label=name)
            pts = np.vstack([pts, seg])
        elif variety.kind == 'point':
            ax.scatter(*variety.b, color='tab:green', marker='*', s=200, depthshade=False, label=name)
            pts = np.vstack([pts, variety.b])
        else:
            tail = p1.mean(axis=0)
            ax.quiver(*tail, *variety.offset, color='tab:green', arrow_length_ratio=0.1, label=name)
            pts = np.vstack([pts, tail + variety.offset])
    else:
        ax.plot([], [], ' ', label='no symmetry found')
    # Equal aspect: a cube around everything drawn, so mirror images look mirrored.
    centre = (pts.max(axis=0) + pts.min(axis=0)) / 2.0
    half = max(float(np.ptp(pts, axis=0).max()) / 2.0, 0.05)
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)
    ax.set_zlim(centre[2] - half, centre[2] + half)
    ax.set_box_aspect((1.0, 1.0, 1.0))
    ax.set_xlabel('x (m)')
    ax.set_ylabel('y (m)')
    ax.set_zlabel('z (m)')
    ax.set_title(title)
    ax.legend(loc='upper left')
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
