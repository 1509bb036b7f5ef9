"""Barrett WAM 7-DOF kinematics and the two-arm cell (docs/design.md §3).

Standard DH model of the thesis's appendix ``WAM`` script (= the WAM manual
table), batched over any leading dimensions, plus damped least-squares
position IK and the cell geometry of the thesis's ``change_ref``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

ARMS: tuple[str, str] = ('left', 'right')  # the world frame is the left arm's base frame
JOINT_NAMES: tuple[str, ...] = tuple(f'wam_j{i}' for i in range(1, 8))

# docs/design.md §3.1 DH table: A_i = Rz(q_i) Tz(d_i) Tx(a_i) Rx(alpha_i).
DH_ALPHA = np.array([-np.pi / 2, np.pi / 2, -np.pi / 2, np.pi / 2, -np.pi / 2, np.pi / 2, 0.0])
DH_A = np.array([0.0, 0.0, 0.045, -0.045, 0.0, 0.0, 0.0])
DH_D = np.array([0.0, 0.0, 0.55, 0.0, 0.3, 0.0, 0.06])

JOINT_LOWER = np.array([-2.6, -2.0, -2.8, -0.9, -4.76, -1.6, -3.0])
JOINT_UPPER = np.array([2.6, 2.0, 2.8, 3.1, 1.24, 1.6, 3.0])
VELOCITY_LIMITS = np.array([0.75, 0.75, 2.0, 2.0, 2.5, 2.5, 2.5])
# The WAM driver's working joint accelerations: each velocity limit reached in 0.75 s (rad/s^2).
ACCELERATION_LIMITS = VELOCITY_LIMITS / 0.75
# libbarrett's home rests on the J2 and J4 stops; its J4 = 3.13 is 0.03 rad past
# the manual's 3.1, so within_limits(HOME) is False and IK clips it on entry.
HOME = np.array([0.0, -2.0, 0.0, 3.13, 0.0, 0.0, 0.0])
# Where the cell's go_home moves an arm: libbarrett's home clipped into the limits (J4 3.13 -> 3.1).
HOME_IN_LIMITS = np.clip(HOME, JOINT_LOWER, JOINT_UPPER)
# The mounting housing reaches this far below the shoulder (DH frame 0) to the table (docs/design.md §3.3).
BASE_HEIGHT = 0.346

# Inertial parameters as printed in the thesis's WAM script (L{i}.m, L{i}.r,
# L{i}.I): COM in the DH link frame, inertia about the COM as
# [Ixx Iyy Izz Ixy Iyz Ixz]. Transcribed verbatim; note that link 7's printed
# Iyz (-1721e-5) exceeds its diagonal terms, so that tensor is not positive
# definite -- consumers needing a physical tensor should use its diagonal.
LINK_MASSES = np.array([8.3936, 4.8487, 1.7251, 1.0912, 0.3067, 0.4278, 1.3])
LINK_COMS = np.array(
    [
        [0.0003506, 0.1326795, 0.0006286],
        [-0.000223, -0.02139, 0.01337],
        [-0.0387565, 0.21791, 0.0000252],
        [0.01175, -0.0001, 0.1359],
        [0.000058, 0.02838, 0.00019],
        [-0.00003, -0.01486, 0.0256],
        [-0.000, -0.0001823, -0.2847],
    ]
)
LINK_INERTIAS = np.array(
    [
        [0.095157, 0.092032, 0.059291, 0.000246, -0.000963, -0.000095],
        [29327e-6, 20781e-6, 22807e-6, -43e-6, 1349e-6, -129e-6],
        [56662e-6, 3158e-6, 56806e-6, -2321e-6, -17e-6, 8e-6],
        [18891e-6, 19341e-6, 2027e-6, -1e-6, -1721e-6, 18e-6],
        [321e-6, 172e-6, 351e-6, 0.0, 0.0, 0.0],
        [604e-6, 269e-6, 507e-6, 0.0, -62e-6, 0.0],
        [21e-4, 22e-4, 42e-4, -1e-5, -1721e-5, 18e-5],
    ]
)

_SIN_ALPHA = np.sin(DH_ALPHA)
_COS_ALPHA = np.cos(DH_ALPHA)


def _fixed_parts() -> np.ndarray:
    c, s = np.cos(DH_ALPHA), np.sin(DH_ALPHA)
    F = np.tile(np.eye(4), (7, 1, 1))
    F[:, 1, 1], F[:, 1, 2], F[:, 2, 1], F[:, 2, 2] = c, -s, s, c
    F[:, 0, 3], F[:, 2, 3] = DH_A, DH_D
    return F


# F_i = Tz(d_i) Tx(a_i) Rx(alpha_i), the part of A_i = Rz(q_i) F_i that does not move (shape (7, 4, 4)).
DH_FIXED_PARTS = _fixed_parts()
DH_FIXED_PARTS.setflags(write=False)


def _as_q(q: np.ndarray) -> np.ndarray:
    q = np.asarray(q, dtype=float)
    if q.ndim == 0 or q.shape[-1] != 7:
        raise ValueError(f'joint array must have shape (..., 7), got {q.shape}')
    return q


def _as_base(base: np.ndarray | None) -> np.ndarray:
    if base is None:
        return np.eye(4)
    base = np.asarray(base, dtype=float)
    if base.shape != (4, 4):
        raise ValueError(f'base transform must be (4, 4), got {base.shape}')
    return base


def _dh_matrices(q: np.ndarray) -> np.ndarray:
    """Per-joint DH transforms A_i (docs/design.md §3.1), shape (..., 7, 4, 4)."""
    cq, sq = np.cos(q), np.sin(q)
    A = np.zeros(q.shape + (4, 4))
    A[..., 0, 0] = cq
    A[..., 0, 1] = -sq * _COS_ALPHA
    A[..., 0, 2] = sq * _SIN_ALPHA
    A[..., 0, 3] = DH_A * cq
    A[..., 1, 0] = sq
    A[..., 1, 1] = cq * _COS_ALPHA
    A[..., 1, 2] = -cq * _SIN_ALPHA
    A[..., 1, 3] = DH_A * sq
    A[..., 2, 1] = _SIN_ALPHA
    A[..., 2, 2] = _COS_ALPHA
    A[..., 2, 3] = DH_D
    A[..., 3, 3] = 1.0
    return A


def link_transforms(q: np.ndarray, base: np.ndarray | None = None) -> np.ndarray:
    """Cumulative transforms base -> frame i, i = 1..7 (docs/design.md §3.1), shape (..., 7, 4, 4)."""
    q = _as_q(q)
    A = _dh_matrices(q)
    T = np.empty_like(A)
    T[..., 0, :, :] = _as_base(base) @ A[..., 0, :, :]
    for i in range(1, 7):
        T[..., i, :, :] = T[..., i - 1, :, :] @ A[..., i, :, :]
    return T


def forward_kinematics(q: np.ndarray, base: np.ndarray | None = None) -> np.ndarray:
    """Flange pose (docs/design.md §3.1; thesis ``fkine``), shape (..., 4, 4)."""
    return link_transforms(q, base)[..., 6, :, :]


def flange_positions(q: np.ndarray, base: np.ndarray | None = None) -> np.ndarray:
    """Flange position, shape (..., 3)."""
    return forward_kinematics(q, base)[..., :3, 3]


def jacobian(q: np.ndarray, base: np.ndarray | None = None) -> np.ndarray:
    """Geometric flange Jacobian [Jv; Jw], shape (..., 6, 7).

    Column i is [z_{i-1} x (o_7 - o_{i-1}); z_{i-1}] with frame 0 the base.
    """
    q = _as_q(q)
    base = _as_base(base)
    T = link_transforms(q, base)
    z = np.empty(q.shape + (3,))
    o = np.empty(q.shape + (3,))
    z[..., 0, :] = base[:3, 2]
    o[..., 0, :] = base[:3, 3]
    z[..., 1:, :] = T[..., :6, :3, 2]
    o[..., 1:, :] = T[..., :6, :3, 3]
    p = T[..., 6, :3, 3]
    J = np.empty(q.shape[:-1] + (6, 7))
    J[..., :3, :] = np.swapaxes(np.cross(z, p[..., None, :] - o), -1, -2)
    J[..., 3:, :] = np.swapaxes(z, -1, -2)
    return J


def within_limits(q: np.ndarray, margin: float = 0.0) -> np.ndarray:
    """True where every joint lies in [JOINT_LOWER + margin, JOINT_UPPER - margin]; shape (...)."""
    q = _as_q(q)
    return np.all((q >= JOINT_LOWER + margin) & (q <= JOINT_UPPER - margin), axis=-1)


class IkResult(NamedTuple):
    """Outcome of :func:`inverse_kinematics`: joints, reached (error < tol), position error (m)."""

    q: np.ndarray
    success: bool | np.ndarray
    error: float | np.ndarray


@dataclass(frozen=True)
class IkSettings:
    """Damped least-squares IK settings: position tolerance (m), iterations, initial damping, null-space gain."""

    tol: float = 1e-5
    max_iters: int = 200
    damping: float = 0.05
    null_gain: float = 0.1

    def __post_init__(self) -> None:
        if not (self.tol > 0 and self.damping > 0 and self.max_iters >= 1):
            raise ValueError('IK tol and damping must be positive and max_iters >= 1')


def _ik_batch(
    targets: np.ndarray,
    q0: np.ndarray,
    q_rest: np.ndarray | None,
    base: np.ndarray,
    settings: IkSettings,
    min_iters: int,
) -> tuple[np.ndarray, np.ndarray]:
    """Damped least-squares position IK on a batch (B, 3) of independent targets.

    Levenberg-Marquardt style: each element keeps its own damping, which
    shrinks on an accepted (error-reducing) step and grows on a rejected one,
    so far targets take robust damped steps and near ones converge
    quadratically. Joints at a limit whose step points outward are removed
    from the Jacobian (limit-aware DLS) and the result is clipped. The
    null-space term k (q_rest - q) uses the exact projector I - J^+ J so it
    does not disturb the converged position.
    """
    tol, damping, null_gain = settings.tol, settings.damping, settings.null_gain
    B = targets.shape[0]
    q = np.clip(q0, JOINT_LOWER, JOINT_UPPER)
    err_vec = targets - flange_positions(q, base)
    err = np.linalg.norm(err_vec, axis=-1)
    lam = np.full(B, float(damping))
    lam_min, lam_max = damping * 1e-3, 1e3
    use_null = np.full(B, q_rest is not None)
    eye3 = np.eye(3)
    eye7 = np.eye(7)
    at_edge = 1e-9
    max_step = 0.5  # rad; bounds a step taken from a badly conditioned Jacobian
    for it in range(settings.max_iters):
        work = (err >= tol) & (lam < lam_max)
        if it < min_iters:
            work |= lam < lam_max
        idx = np.flatnonzero(work)
        if idx.size == 0:
            break
        qi, ei, li = q[idx], err_vec[idx], lam[idx]
        Jv = jacobian(qi, base)[:, :3, :]
        mask = np.ones_like(qi)
        for _ in range(3):
            Jm = Jv * mask[:, None, :]
            JJt = Jm @ np.swapaxes(Jm, -1, -2) + (li**2)[:, None, None] * eye3
            dq = np.einsum('bij,bi->bj', Jm, np.linalg.solve(JJt, ei[..., None])[..., 0])
            if q_rest is not None:
                null = eye7 - np.linalg.pinv(Jm, rcond=1e-8) @ Jm
                z = null_gain * (q_rest[idx] - qi) * mask
                dq += use_null[idx, None] * np.einsum('bij,bj->bi', null, z)
            blocked = ((qi <= JOINT_LOWER + at_edge) & (dq < 0)) | ((qi >= JOINT_UPPER - at_edge) & (dq > 0))
            blocked &= mask > 0
            if not blocked.any():
                break
            mask[blocked] = 0.0
        dq *= np.minimum(1.0, max_step / np.maximum(np.abs(dq).max(axis=-1), 1e-300))[:, None]
        q_try = np.clip(qi + dq, JOINT_LOWER, JOINT_UPPER)
        ev_try = targets[idx] - flange_positions(q_try, base)
        e_try = np.linalg.norm(ev_try, axis=-1)
        accept = (e_try < err[idx]) | (e_try < tol)
        acc, rej = idx[accept], idx[~accept]
        q[acc], err_vec[acc], err[acc] = q_try[accept], ev_try[accept], e_try[accept]
        lam[acc] = np.maximum(lam[acc] * 0.5, lam_min)
        lam[rej] *= 4.0
        use_null[acc] = q_rest is not None
        # A rejected step may be the null-space pull's fault: retry task-only.
        use_null[rej] = False
    return q, err


def _check_targets(targets: np.ndarray) -> np.ndarray:
    targets = np.asarray(targets, dtype=float)
    if targets.ndim == 0 or targets.shape[-1] != 3:
        raise ValueError(f'target positions must have shape (..., 3), got {targets.shape}')
    if not np.all(np.isfinite(targets)):
        raise ValueError('target positions must be finite')
    return targets


def inverse_kinematics(
    target_position: np.ndarray,
    q_init: np.ndarray,
    q_rest: np.ndarray | None = None,
    base: np.ndarray | None = None,
    settings: IkSettings = IkSettings(),
    restarts: int = 6,
) -> IkResult:
    """Position-only damped least-squares IK of the flange, within joint limits.

    ``target_position`` (3,) or a batch (..., 3) with ``q_init``/``q_rest``
    broadcastable to (..., 7). Targets not reached from ``q_init`` are retried
    from up to ``restarts`` other seeds (q_rest, HOME, then fixed pseudo-random
    configurations), since limit-bound local minima depend on the seed (e.g. an
    elbow that must fold the other way); the lowest error wins. ``success`` is
    true only when the final FK position is within ``tol`` metres of the target.
    """
    targets = _check_targets(target_position)
    batch = targets.shape[:-1]
    flat = targets.reshape(-1, 3)
    n = flat.shape[0]
    q0 = np.broadcast_to(_as_q(q_init), batch + (7,)).reshape(n, 7)
    rest = None if q_rest is None else np.broadcast_to(_as_q(q_rest), batch + (7,)).reshape(n, 7)
    if restarts < 0:
        raise ValueError(f'restarts must be >= 0, got {restarts}')
    tol = settings.tol
    base = _as_base(base)
    q, err = _ik_batch(flat, q0, rest, base, settings, 0)
    seeds = ([] if rest is None else [rest]) + [np.broadcast_to(HOME, (n, 7))]
    rng = np.random.default_rng(0)
    while len(seeds) < restarts:
        seeds.append(np.broadcast_to(rng.uniform(JOINT_LOWER, JOINT_UPPER), (n, 7)))
    for seed in seeds[:restarts]:
        idx = np.flatnonzero(err >= tol)
        if idx.size == 0:
            break
        sub_rest = None if rest is None else rest[idx]
        q_s, e_s = _ik_batch(flat[idx], seed[idx], sub_rest, base, settings, 0)
        better = e_s < err[idx]
        q[idx[better]], err[idx[better]] = q_s[better], e_s[better]
    q, err = q.reshape(batch + (7,)), err.reshape(batch)
    ok = err < tol
    if not batch:
        return IkResult(q, bool(ok), float(err))
    return IkResult(q, ok, err)


def ik_path(
    targets: np.ndarray,
    q_init: np.ndarray,
    q_rest: np.ndarray | None = None,
    base: np.ndarray | None = None,
    settings: IkSettings = IkSettings(),
    stop_on_failure: bool = False,
) -> tuple[np.ndarray, bool | np.ndarray, float | np.ndarray]:
    """IK along a Cartesian path, each step warm-started from the previous one (docs/design.md §7.3).

    ``targets`` (Nt, 3) or a batch (..., Nt, 3); ``q_init`` (7,) or (..., 7);
    ``q_rest`` None, (7,), (Nt, 7) or (..., Nt, 7): the null-space posture
    pulled toward at each step (at least one null-space step is taken per
    sample so the posture tracks it). Returns q (..., Nt, 7), success (all
    samples within tol) and the max position error (m). With
    ``stop_on_failure`` a path is abandoned at its first missed sample (its
    later joints repeat the last solution and its error is that miss), which
    saves the iterations of rollouts that are invalid anyway.
    """
    targets = _check_targets(targets)
    if targets.ndim < 2 or targets.shape[-2] < 1:
        raise ValueError(f'path targets must have shape (..., Nt, 3), got {targets.shape}')
    batch, Nt = targets.shape[:-2], targets.shape[-2]
    B = int(np.prod(batch, dtype=int))
    q = np.broadcast_to(_as_q(q_init), batch + (7,)).reshape(B, 7).copy()
    rest = None
    if q_rest is not None:
        q_rest = _as_q(q_rest)
        if q_rest.ndim == 1:
            q_rest = q_rest[None, :]
        rest = np.broadcast_to(q_rest, batch + (Nt, 7)).reshape(B, Nt, 7)
    base = _as_base(base)
    flat = targets.reshape(B, Nt, 3)
    out = np.empty((B, Nt, 7))
    errs = np.zeros((B, Nt))
    alive = np.arange(B)
    for t in range(Nt):
        rest_t = None if rest is None else rest[alive, t]
        q[alive], errs[alive, t] = _ik_batch(flat[alive, t], q[alive], rest_t, base, settings, 1)
        out[:, t] = q
        if stop_on_failure:
            alive = alive[errs[alive, t] < settings.tol]
    max_err = errs.max(axis=-1).reshape(batch)
    ok = max_err < settings.tol
    out = out.reshape(batch + (Nt, 7))
    if not batch:
        return out, bool(ok), float(max_err)
    return out, ok, max_err


def _rot_z(theta: float) -> np.ndarray:
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


@dataclass(frozen=True)
class Cell:
    """Two-arm cell of docs/design.md §3.2 (thesis ``change_ref``): world = left base frame."""

    l1: float = 0.985
    l2: float = 0.0
    l3: float = 0.0
    theta: float = 0.0
    table_height: float = -BASE_HEIGHT  # z of the table top both bases stand on (world frame)

    def __post_init__(self) -> None:
        if not np.isfinite([self.l1, self.l2, self.l3, self.theta, self.table_height]).all():
            raise ValueError('cell parameters must be finite')
        if np.hypot(np.hypot(self.l1, self.l2), self.l3) < 1e-6:
            raise ValueError('the two bases must not coincide')

    @property
    def right_base(self) -> np.ndarray:
        """T = [Rz(theta), (l1, l2, l3)]: right base in the world frame (thesis (49))."""
        T = np.eye(4)
        T[:3, :3] = _rot_z(self.theta)
        T[:3, 3] = (self.l1, self.l2, self.l3)
        return T

    def base(self, arm: str) -> np.ndarray:
        """Base transform of ``'left'`` (identity) or ``'right'``."""
        if arm == 'left':
            return np.eye(4)
        if arm == 'right':
            return self.right_base
        raise ValueError(f"arm must be 'left' or 'right', got {arm!r}")

    @property
    def symmetry_plane(self) -> tuple[np.ndarray, float]:
        """Perpendicular bisector of the two base origins as (unit normal n, offset): n.p = offset.

        For the default cell this is x = l1 / 2.
        """
        t = np.array([self.l1, self.l2, self.l3])
        n = t / np.linalg.norm(t)
        return n, float(n @ t / 2.0)

    @property
    def has_joint_mirror(self) -> bool:
        """True when a joint map realizes the reflection through symmetry_plane.

        That needs the bisector to be vertical (l3 = 0), so the reflection
        commutes with the base yaw joint.
        """
        return abs(self.l3) < 1e-12


# Linear part of the joint mirror map (docs/design.md §3.2): velocities and accelerations map by these signs.
MIRROR_SIGNS = np.array([-1.0, 1.0, -1.0, 1.0, -1.0, 1.0, -1.0])


def mirror_joint_map(q: np.ndarray, cell: Cell | None = None) -> np.ndarray:
    """Joint-space mirror of docs/design.md §3.2: q_R = (pi - q1, q2, -q3, q4, -q5, q6, -q7).

    Puts the right flange at the reflection of the left flange through the
    cell's symmetry plane. For a cell whose bisector normal lies at yaw phi and
    whose right base is yawed by theta, q1 maps to pi + 2 phi - theta - q1
    (phi = theta = 0 for the default cell). q1 is wrapped into (-pi, pi]
    (same pose, and the only branch that can lie within the J1 limits). The
    map is an involution, so it also takes right joints to left joints.
    """
    q = _as_q(q)
    cell = Cell() if cell is None else cell
    if not cell.has_joint_mirror:
        raise ValueError("the cell's bases are at different heights: no joint-space mirror exists")
    phi = np.arctan2(cell.l2, cell.l1)
    out = q * MIRROR_SIGNS
    q1 = np.pi + 2.0 * phi - cell.theta - q[..., 0]
    out[..., 0] = np.pi - np.mod(np.pi - q1, 2.0 * np.pi)
    return out
