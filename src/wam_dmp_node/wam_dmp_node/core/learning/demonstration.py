"""Demonstration matrix and preprocessing (docs/design.md §4.1; the thesis's Q matrix).

A demonstration holds, per arm, samples at times t_i of joint positions,
velocities and accelerations. Helpers derive missing derivatives, resample,
and build the synthetic demonstrations of the tasks (the thesis's min-jerk one,
staggered per-joint profiles, the other arm's mirror).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np
from scipy.interpolate import CubicSpline, UnivariateSpline, make_interp_spline

from wam_cell_description.kinematics import JOINT_NAMES, MIRROR_SIGNS, mirror_joint_map
from wam_cell_description.motion import min_jerk

# Relative tolerance on sample spacing for a demonstration to count as uniform.
_UNIFORM_RTOL = 1e-6


def _default_joint_names(num_dofs: int) -> tuple[str, ...]:
    """Barrett wam_node naming (docs/design.md §3.1)."""
    return tuple(f'wam_j{j + 1}' for j in range(num_dofs))


@dataclass(frozen=True, eq=False)
class Demonstration:
    """Samples (t_i, y_i, ẏ_i, ÿ_i), i = 0..Nt-1, of d joints (docs/design.md §4.1)."""

    t: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray
    accelerations: np.ndarray
    joint_names: tuple[str, ...]

    def __post_init__(self) -> None:
        t = np.asarray(self.t, dtype=float)
        if t.ndim != 1 or t.size < 2:
            raise ValueError(f't must be 1-D with at least 2 samples, got shape {t.shape}')
        if not np.all(np.isfinite(t)):
            raise ValueError('t contains non-finite values')
        if np.any(np.diff(t) <= 0.0):
            raise ValueError('t must be strictly increasing')
        object.__setattr__(self, 't', t)
        shape = None
        for name in ('positions', 'velocities', 'accelerations'):
            arr = np.asarray(getattr(self, name), dtype=float)
            if arr.ndim != 2 or arr.shape[0] != t.size or arr.shape[1] < 1:
                raise ValueError(f'{name} must have shape (Nt={t.size}, d), got {arr.shape}')
            if shape is not None and arr.shape != shape:
                raise ValueError(f'{name} has shape {arr.shape}, expected {shape}')
            if not np.all(np.isfinite(arr)):
                raise ValueError(f'{name} contains non-finite values')
            shape = arr.shape
            object.__setattr__(self, name, arr)
        names = tuple(self.joint_names)
        if len(names) != shape[1]:
            raise ValueError(f'{len(names)} joint names for {shape[1]} joints')
        if not all(isinstance(n, str) and n for n in names):
            raise ValueError('joint names must be non-empty strings')
        if len(set(names)) != len(names):
            raise ValueError(f'joint names must be unique, got {names}')
        object.__setattr__(self, 'joint_names', names)

    @property
    def num_steps(self) -> int:
        """Nt, the number of samples."""
        return int(self.t.size)

    @property
    def num_dofs(self) -> int:
        """d, the number of joints."""
        return int(self.positions.shape[1])

    @property
    def dt(self) -> float:
        """Mean sample spacing (the spacing itself when uniform)."""
        return float((self.t[-1] - self.t[0]) / (self.num_steps - 1))

    @property
    def duration(self) -> float:
        """Nt·dt: the thesis's τ, whose time grid is T = 0:dt:τ−dt (Nt = τ/dt samples)."""
        return self.num_steps * self.dt

    @property
    def is_uniform(self) -> bool:
        """Whether the samples are equally spaced (required for DMP fitting)."""
        return bool(np.allclose(np.diff(self.t), self.dt, rtol=_UNIFORM_RTOL, atol=0.0))


def from_positions(
    t: Sequence[float] | np.ndarray,
    positions: np.ndarray,
    joint_names: Sequence[str] | None = None,
    method: str = 'spline',
    smoothing: float | None = None,
) -> Demonstration:
    """Demonstration from positions only; derivatives as in docs/design.md §4.1.

    method='spline': derivatives of a quintic spline through the samples, or,
    with `smoothing` = s, of a quintic smoothing spline whose summed squared
    residual per joint is at most s (scipy UnivariateSpline).
    method='central': second-order central differences (np.gradient).
    """
    t = np.asarray(t, dtype=float)
    y = np.asarray(positions, dtype=float)
    if y.ndim == 1:
        y = y[:, None]
    if t.ndim != 1 or y.ndim != 2 or y.shape[0] != t.size:
        raise ValueError(f'positions must have shape (Nt={t.size}, d), got {y.shape}')
    if not np.all(np.isfinite(y)) or not np.all(np.isfinite(t)):
        raise ValueError('t and positions must be finite')
    if np.any(np.diff(t) <= 0.0):
        raise ValueError('t must be strictly increasing')
    names = _default_joint_names(y.shape[1]) if joint_names is None else tuple(joint_names)
    if method == 'spline':
        if smoothing is None:
            if t.size < 6:
                raise ValueError('an interpolating quintic spline needs at least 6 samples')
            spline = make_interp_spline(t, y, k=5, axis=0)
            yd, ydd = spline(t, 1), spline(t, 2)
        else:
            if smoothing < 0.0:
                raise ValueError(f'smoothing must be >= 0, got {smoothing}')
            if t.size < 6:
                raise ValueError('a quintic smoothing spline needs at least 6 samples')
            splines = [UnivariateSpline(t, y[:, j], k=5, s=smoothing) for j in range(y.shape[1])]
            y = np.column_stack([s(t) for s in splines])
            yd = np.column_stack([s.derivative(1)(t) for s in splines])
            ydd = np.column_stack([s.derivative(2)(t) for s in splines])
    elif method == 'central':
        if t.size < 3:
            raise ValueError('central differences need at least 3 samples')
        yd = np.gradient(y, t, axis=0, edge_order=2)
        ydd = np.gradient(yd, t, axis=0, edge_order=2)
    else:
        raise ValueError(f"method must be 'spline' or 'central', got {method!r}")
    return Demonstration(t, y, yd, ydd, names)


def resample(demo: Demonstration, dt: float) -> Demonstration:
    """Resample to a fixed dt on [t_0, t_end] (docs/design.md §4.1).

    Positions, velocities and accelerations are each interpolated by a cubic
    spline, so recorded derivatives are kept rather than re-derived.
    """
    if not np.isfinite(dt) or dt <= 0.0:
        raise ValueError(f'dt must be positive, got {dt}')
    span = demo.t[-1] - demo.t[0]
    # The small slack keeps t_end when span is an exact multiple of dt.
    n = int(np.floor(span / dt + 1e-9)) + 1
    if n < 2:
        raise ValueError(f'dt={dt} leaves fewer than 2 samples over {span} s')
    t_new = demo.t[0] + dt * np.arange(n)
    channels = [
        CubicSpline(demo.t, arr, axis=0)(t_new) for arr in (demo.positions, demo.velocities, demo.accelerations)
    ]
    return Demonstration(t_new, *channels, demo.joint_names)


def min_jerk_demonstration(
    start: Sequence[float] | np.ndarray,
    goal: Sequence[float] | np.ndarray,
    duration: float = 1.0,
    dt: float = 0.01,
    joint_names: Sequence[str] | None = None,
) -> Demonstration:
    """The thesis's min-jerk demonstration (`min_jerk_trajectory` script).

    Nt = duration/dt samples at t = 0:dt:duration−dt. The thesis steps
    `min_jerk_step` with remaining time τ − i·dt, so the goal is reached at
    the last sample, t = (Nt−1)·dt: the samples lie on the quintic
    y0 + (g−y0)(10s³ − 15s⁴ + 6s⁵), s = t/((Nt−1)·dt).
    """
    y0 = np.atleast_1d(np.asarray(start, dtype=float))
    g = np.atleast_1d(np.asarray(goal, dtype=float))
    if y0.ndim != 1 or y0.shape != g.shape:
        raise ValueError(f'start and goal must be 1-D of equal length, got {y0.shape}, {g.shape}')
    if not (np.all(np.isfinite(y0)) and np.all(np.isfinite(g))):
        raise ValueError('start and goal must be finite')
    if not (dt > 0.0 and duration > 0.0):
        raise ValueError(f'duration and dt must be positive, got {duration}, {dt}')
    num_steps = int(round(duration / dt))
    if num_steps < 3 or not np.isclose(num_steps * dt, duration, rtol=1e-9):
        raise ValueError(f'duration/dt must be an integer >= 3, got {duration}/{dt}')
    t = dt * np.arange(num_steps)
    motion_time = (num_steps - 1) * dt
    s = (t / motion_time)[:, None]
    amp = (g - y0)[None, :]
    u, du, ddu = min_jerk(s)
    y = y0 + amp * u
    yd = amp * du / motion_time
    ydd = amp * ddu / motion_time**2
    names = _default_joint_names(y0.size) if joint_names is None else tuple(joint_names)
    return Demonstration(t, y, yd, ydd, names)


def mirrored_demonstration(demo: Demonstration) -> Demonstration:
    """The other arm's demonstration through the exact joint mirror map of docs/design.md §3.2."""
    return Demonstration(
        demo.t,
        mirror_joint_map(demo.positions),
        demo.velocities * MIRROR_SIGNS,
        demo.accelerations * MIRROR_SIGNS,
        list(JOINT_NAMES),
    )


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
