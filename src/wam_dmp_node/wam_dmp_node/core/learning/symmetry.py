"""Bimanual symmetry: mirror varieties, their fit, and the follower arm map (docs/design.md §7, thesis 5.2).

A variety V = {p : A p = b} with orthonormal rows A (m = 1 plane, 2 line,
3 point) mirrors p to p - 2 A^T (A p - b) (docs/design.md §7.1). A translation
p -> p + c (the thesis's "direct" symmetry) is handled alongside. The fit
minimizes the sum of squared mirror residuals, thesis (48) with the squared
norm of the docs/design.md §4.6 errata, from closed-form seeds and the thesis's
midpoint-curve starts (50), refined by least squares with an analytic
Jacobian on a minimal parametrization.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
from scipy.optimize import least_squares

from wam_cell_description import kinematics as kin
from wam_cell_description.geometry import reflect

KINDS: tuple[str, ...] = ('plane', 'line', 'point', 'translation')
_CONSTRAINTS = {'plane': 1, 'line': 2, 'point': 3}

# Preference among fits of similar residual, simplest first. Mirror varieties
# rank by their number of constraints m (plane 1, line 2, point 3): a larger
# invariant set is the weaker assumption. The translation ranks last: it fixes
# all three components of the displacement (3 parameters, like the point) and
# is a direct, not a mirror, symmetry; when it ties with a plane (both hands
# moving in parallel planes) the plane is the one the cell's joint map can use.
SIMPLICITY_ORDER: tuple[str, ...] = ('plane', 'line', 'point', 'translation')


@dataclass(frozen=True)
class Variety:
    """A fitted symmetry (docs/design.md §7.1).

    kind, A (m, 3), b (m,), offset (3,) for a translation, RMS residual (m).
    """

    kind: str
    A: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    b: np.ndarray = field(default_factory=lambda: np.zeros(0))
    offset: np.ndarray = field(default_factory=lambda: np.zeros(3))
    rms: float = float('nan')

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f'variety kind must be one of {KINDS}, got {self.kind!r}')
        A = np.asarray(self.A, dtype=float).reshape(-1, 3)
        b = np.asarray(self.b, dtype=float).reshape(-1)
        m = _CONSTRAINTS.get(self.kind, 0)
        if A.shape != (m, 3) or b.shape != (m,):
            raise ValueError(f'a {self.kind} needs A of shape ({m}, 3) and b of shape ({m},)')
        if m and not np.allclose(A @ A.T, np.eye(m), atol=1e-8):
            raise ValueError('the rows of A must be orthonormal')
        object.__setattr__(self, 'A', A)
        object.__setattr__(self, 'b', b)
        object.__setattr__(self, 'offset', np.asarray(self.offset, dtype=float).reshape(3))

    @property
    def m(self) -> int:
        """Number of equations defining the variety (0 for a translation)."""
        return self.A.shape[0]

    def mirror(self, p: np.ndarray) -> np.ndarray:
        """Mirror image of points (..., 3): p - 2 A^T (A p - b), or p + c for a translation (§7.1)."""
        p = np.asarray(p, dtype=float)
        if p.ndim == 0 or p.shape[-1] != 3:
            raise ValueError(f'points must have shape (..., 3), got {p.shape}')
        if self.kind == 'translation':
            return p + self.offset
        return reflect(p, self.A, self.b)

    def residual_rms(self, p1: np.ndarray, p2: np.ndarray) -> float:
        """sqrt(mean_t ||mirror(p1_t) - p2_t||^2) in metres."""
        return float(np.sqrt(np.mean(np.sum((self.mirror(p1) - p2) ** 2, axis=-1))))


def _check_paths(p1: np.ndarray, p2: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    p1, p2 = np.asarray(p1, dtype=float), np.asarray(p2, dtype=float)
    if p1.ndim != 2 or p1.shape[1] != 3 or p1.shape != p2.shape:
        raise ValueError(f'paths must both have shape (Nt, 3), got {p1.shape} and {p2.shape}')
    if p1.shape[0] < 2:
        raise ValueError('paths need at least 2 samples')
    if not (np.all(np.isfinite(p1)) and np.all(np.isfinite(p2))):
        raise ValueError('paths must be finite')
    return p1, p2


def _tangent_basis(v: np.ndarray) -> np.ndarray:
    """Two orthonormal vectors (2, 3) orthogonal to the unit vector v."""
    helper = np.eye(3)[np.argmin(np.abs(v))]
    e1 = np.cross(v, helper)
    e1 /= np.linalg.norm(e1)
    return np.stack([e1, np.cross(v, e1)])


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def _make_plane(n: np.ndarray, d: float, rms: float) -> Variety:
    n = _unit(n)
    if d < 0:
        n, d = -n, -d
    return Variety('plane', n[None, :], np.array([d]), rms=rms)


def _make_line(c: np.ndarray, u: np.ndarray, rms: float) -> Variety:
    A = _tangent_basis(_unit(u))
    return Variety('line', A, A @ c, rms=rms)


def _fit_plane(p1: np.ndarray, p2: np.ndarray, seeds: list[np.ndarray]) -> Variety:
    """Plane mirror of (48): r_t = p1_t - 2 n (n.p1_t - d) - p2_t over n = unit(n0 + a e1 + b e2), d."""
    diff = p1 - p2

    def solve(n0: np.ndarray) -> tuple[float, np.ndarray, float]:
        E = _tangent_basis(n0)

        def unpack(x):
            v = n0 + x[:2] @ E
            nv = np.linalg.norm(v)
            return v / nv, nv

        def res(x):
            n, _ = unpack(x)
            return (diff - 2.0 * np.outer(p1 @ n - x[2], n)).ravel()

        def jac(x):
            n, nv = unpack(x)
            s = p1 @ n - x[2]
            dn = (E - np.outer(E @ n, n)) / nv  # rows: dn/da, dn/db
            # d r_t / d n = -2 (s_t I + n p1_t^T); contracted with each dn row.
            J = np.empty((p1.shape[0], 3, 3))
            for k in range(2):
                J[:, :, k] = -2.0 * (s[:, None] * dn[k] + np.outer(p1 @ dn[k], n))
            J[:, :, 2] = 2.0 * n
            return J.reshape(-1, 3)

        n_init = _unit(n0)
        x0 = np.array([0.0, 0.0, n_init @ (p1 + p2).mean(axis=0) / 2.0])
        sol = least_squares(res, x0, jac=jac, method='lm', xtol=1e-14, ftol=1e-14, gtol=1e-14)
        n, _ = unpack(sol.x)
        return float(np.sum(sol.fun**2)), n, float(sol.x[2])

    best = min((solve(_unit(s)) for s in seeds), key=lambda r: r[0])
    return _make_plane(best[1], best[2], float(np.sqrt(best[0] / p1.shape[0])))


def _fit_line(p1: np.ndarray, p2: np.ndarray, seeds: list[tuple[np.ndarray, np.ndarray]]) -> Variety:
    """Line mirror of (48): r_t = 2 (c + u u^T (p1_t - c)) - p1_t - p2_t.

    Minimal parameters: u = unit(u0 + a e1 + b e2) and c = c0 + g e1 + h e2
    (moving c along the line changes nothing).
    """
    s = p1 + p2

    def solve(c0: np.ndarray, u0: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
        E = _tangent_basis(u0)

        def unpack(x):
            v = u0 + x[:2] @ E
            nv = np.linalg.norm(v)
            return v / nv, nv, c0 + x[2:] @ E

        def res(x):
            u, _, c = unpack(x)
            w = p1 - c
            return (2.0 * (c + np.outer(w @ u, u)) - s).ravel()

        def jac(x):
            u, nv, c = unpack(x)
            w = p1 - c
            wu = w @ u
            du = (E - np.outer(E @ u, u)) / nv
            P = np.eye(3) - np.outer(u, u)
            J = np.empty((p1.shape[0], 3, 4))
            for k in range(2):
                # d(u u^T w)/du . du_k = (u^T w) du_k + u (w^T du_k)
                J[:, :, k] = 2.0 * (wu[:, None] * du[k] + np.outer(w @ du[k], u))
                J[:, :, 2 + k] = 2.0 * (P @ E[k])
            return J.reshape(-1, 4)

        sol = least_squares(res, np.zeros(4), jac=jac, method='lm', xtol=1e-14, ftol=1e-14, gtol=1e-14)
        u, _, c = unpack(sol.x)
        return float(np.sum(sol.fun**2)), c, u

    best = min((solve(c, _unit(u)) for c, u in seeds), key=lambda r: r[0])
    return _make_line(best[1], best[2], float(np.sqrt(best[0] / p1.shape[0])))


def _midpoint_samples(mid: np.ndarray, parts: int, starts: int) -> list[np.ndarray]:
    """Thesis starts (50): the midpoint curve in `parts` uniform parts, one point from each.

    Start j takes, in every part, the sample at fraction (j + 1/2) / starts of it.
    """
    Nt = mid.shape[0]
    bounds = np.linspace(0, Nt, parts + 1)
    picks = []
    for j in range(starts):
        frac = (j + 0.5) / starts
        idx = np.minimum((bounds[:-1] + frac * (bounds[1:] - bounds[:-1])).astype(int), Nt - 1)
        picks.append(mid[idx])
    return picks


def fit_variety(p1: np.ndarray, p2: np.ndarray, kind: str, starts: int = 3) -> Variety:
    """Fit the mirror variety of one type minimizing (48) with squared norms (docs/design.md §7.2).

    p1, p2: (Nt, 3) end-effector paths in the world frame. ``starts`` is the
    number of thesis-style midpoint starts added to the closed-form seeds.
    Point and translation have exact closed forms; plane and line are refined
    by Levenberg-Marquardt with an analytic Jacobian from every seed.
    """
    p1, p2 = _check_paths(p1, p2)
    if kind not in KINDS:
        raise ValueError(f'kind must be one of {KINDS}, got {kind!r}')
    if starts < 0:
        raise ValueError('starts must be >= 0')
    mid = (p1 + p2) / 2.0
    diff = p2 - p1
    centred = mid - mid.mean(axis=0)
    if kind == 'translation':
        v = Variety('translation', offset=diff.mean(axis=0))
        return replace(v, rms=v.residual_rms(p1, p2))
    if kind == 'point':
        # mirror(p) = 2c - p, so (48) is linear in c: the midpoint mean.
        v = Variety('point', np.eye(3), mid.mean(axis=0))
        return replace(v, rms=v.residual_rms(p1, p2))
    if kind == 'plane':
        # Exact mirror: differences are all along n, midpoints lie in the plane.
        seeds = [np.linalg.svd(diff, full_matrices=False)[2][0], np.linalg.svd(centred, full_matrices=False)[2][-1]]
        for a, b, c in _midpoint_samples(mid, 3, starts):
            n = np.cross(b - a, c - a)
            if np.linalg.norm(n) > 1e-9:
                seeds.append(n)
        return _fit_plane(p1, p2, seeds)
    # Line: midpoints lie on it, differences are orthogonal to it.
    c0 = mid.mean(axis=0)
    line_seeds = [
        (c0, np.linalg.svd(centred, full_matrices=False)[2][0]),
        (c0, np.linalg.svd(diff, full_matrices=False)[2][-1]),
    ]
    for a, b in _midpoint_samples(mid, 2, starts):
        if np.linalg.norm(b - a) > 1e-9:
            line_seeds.append((a, b - a))
    return _fit_line(p1, p2, line_seeds)


def fit_all(p1: np.ndarray, p2: np.ndarray, starts: int = 3) -> dict[str, Variety]:
    """Fit every kind (docs/design.md §7.2): {'plane', 'line', 'point', 'translation'} -> Variety."""
    return {kind: fit_variety(p1, p2, kind, starts) for kind in KINDS}


def choose_variety(
    fits: dict[str, Variety],
    tolerance: float = 0.005,
    slack: float = 0.001,
    order: tuple[str, ...] = SIMPLICITY_ORDER,
) -> Variety | None:
    """Pick the symmetry (docs/design.md §7.2).

    None when no fit has RMS <= tolerance (m), else the simplest kind (``order``) whose RMS is
    within ``slack`` (m) of the best one.
    """
    if not fits:
        raise ValueError('no fits to choose from')
    unknown = set(fits) - set(order)
    if unknown:
        raise ValueError(f'fits of unranked kinds: {sorted(unknown)}')
    best = min(v.rms for v in fits.values())
    if not best <= tolerance:
        return None
    for kind in order:
        if kind in fits and fits[kind].rms <= min(tolerance, best + slack):
            return fits[kind]
    return None


class FollowerMap:
    """Derives the follower arm's joint trajectory from the leader's (docs/design.md §7.3).

    variety: the fitted symmetry (leader path -> follower path, world frame);
    follower_rest (Nt, 7): the follower's demonstrated joints, the IK's
    null-space posture; plane_tolerance: (offset m, normal rad) within which a
    plane counts as the cell's symmetry plane and the exact joint map is used.
    """

    def __init__(
        self,
        variety: Variety,
        cell: kin.Cell,
        follower_rest: np.ndarray,
        leader: str = 'left',
        plane_tolerance: tuple[float, float] = (1e-3, np.deg2rad(1.0)),
        ik_tol: float = 1e-4,
    ) -> None:
        if leader not in ('left', 'right'):
            raise ValueError(f"leader must be 'left' or 'right', got {leader!r}")
        rest = np.asarray(follower_rest, dtype=float)
        if rest.ndim != 2 or rest.shape[1] != 7 or rest.shape[0] < 1:
            raise ValueError(f'follower_rest must have shape (Nt, 7), got {rest.shape}')
        self.variety = variety
        self.cell = cell
        self.follower_rest = rest
        self.leader = leader
        self.follower = 'right' if leader == 'left' else 'left'
        self.ik_tol = float(ik_tol)
        self.uses_joint_map = self._is_cell_plane(*plane_tolerance)

    def _is_cell_plane(self, offset_tol: float, angle_tol: float) -> bool:
        v = self.variety
        if v.kind != 'plane' or not self.cell.has_joint_mirror:
            return False
        n_cell, d_cell = self.cell.symmetry_plane
        n, d = v.A[0], float(v.b[0])
        if n @ n_cell < 0:
            n, d = -n, -d
        angle = np.arccos(np.clip(n @ n_cell, -1.0, 1.0))
        return bool(angle <= angle_tol and abs(d - d_cell) <= offset_tol)

    def derive(self, leader_q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Follower joints (K, Nt, 7) and validity (K,) for leader rollouts (K, Nt, 7).

        A rollout is invalid when the follower leaves its joint limits (joint
        map) or the IK misses the mirrored path by more than ``ik_tol``.
        """
        q = np.asarray(leader_q, dtype=float)
        single = q.ndim == 2
        if single:
            q = q[None]
        if q.ndim != 3 or q.shape[2] != 7:
            raise ValueError(f'leader joints must have shape (K, Nt, 7), got {np.shape(leader_q)}')
        Nt = q.shape[1]
        if self.follower_rest.shape[0] not in (1, Nt):
            raise ValueError(f'follower_rest has {self.follower_rest.shape[0]} samples, the rollouts {Nt}')
        if self.uses_joint_map:
            follower = kin.mirror_joint_map(q, self.cell)
            valid = np.all(kin.within_limits(follower), axis=-1)
        else:
            targets = self.variety.mirror(kin.flange_positions(q, self.cell.base(self.leader)))
            base = self.cell.base(self.follower)
            rest = np.broadcast_to(self.follower_rest, (Nt, 7))
            # Solve the first sample with seed restarts; the path then warm-starts from it.
            ik = kin.IkSettings(tol=self.ik_tol)
            start = kin.inverse_kinematics(targets[:, 0], rest[0], q_rest=rest[0], base=base, settings=ik)
            follower, ok, _ = kin.ik_path(targets, start.q, q_rest=rest, base=base, settings=ik, stop_on_failure=True)
            valid = np.asarray(ok) & np.all(kin.within_limits(follower), axis=-1)
        if single:
            return follower[0], valid[0]
        return follower, valid
