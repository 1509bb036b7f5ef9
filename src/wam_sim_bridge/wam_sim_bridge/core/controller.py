"""Joint trajectory tracking for the simulated WAMs (docs/design.md §9.1, 11).

A command is interpolated once, on the control grid, into a ``Reference``:
desired positions, velocities and the inverse-dynamics feed-forward torque
M(q_d) qdd_d + C(q_d, qd_d) qd_d + g(q_d) from the physics engine's own model.
Each control tick then adds a saturated joint PD on the tracking error
(libbarrett's joint_position_control gains and signal limits, docs/design.md
§3.3) and clips the total to the joint effort limits. Free drive
is gravity compensation with light viscous damping, so external forces move
the arm as in Barrett's ``idle()`` teach mode.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
from scipy.interpolate import CubicHermiteSpline, CubicSpline

from wam_cell_description.trajectory_validation import ValidTrajectory
from wam_cell_description.urdf import EFFORT_LIMITS, FEEDBACK_LIMITS

# libbarrett wam7w.conf joint PID gains (the integral term is left out: the
# feed-forward carries the model, and an integrator would wind up on the stops).
KP = np.array([900.0, 2500.0, 600.0, 500.0, 50.0, 50.0, 8.0])
KD = np.array([10.0, 20.0, 5.0, 2.0, 0.5, 0.5, 0.05])
# Free-drive viscous damping (Nm s/rad): enough to settle a released arm, light
# enough that a hand (the virtual teacher) moves it freely.
FREE_DAMPING = np.array([1.0, 1.0, 0.5, 0.5, 0.05, 0.05, 0.01])

# Inverse-dynamics function (q, qd, qdd) -> tau of one arm.
DynamicsFn = Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]


def _quintic(t: np.ndarray, p: np.ndarray, v: np.ndarray, a: np.ndarray, s: np.ndarray):
    """Piecewise quintic Hermite through (p, v, a) at knots t, evaluated at s (clipped to [t0, tN])."""
    i = np.clip(np.searchsorted(t, s, side='right') - 1, 0, len(t) - 2)
    h = (t[i + 1] - t[i])[:, None]
    u = ((s - t[i])[:, None]) / h
    p0, p1, v0, v1, a0, a1 = p[i], p[i + 1], v[i] * h, v[i + 1] * h, a[i] * h**2, a[i + 1] * h**2
    dp = p1 - p0
    c3 = 10 * dp - 6 * v0 - 4 * v1 - 1.5 * a0 + 0.5 * a1
    c4 = -15 * dp + 8 * v0 + 7 * v1 + 1.5 * a0 - a1
    c5 = 6 * dp - 3 * v0 - 3 * v1 - 0.5 * a0 + 0.5 * a1
    q = p0 + u * (v0 + u * (a0 / 2 + u * (c3 + u * (c4 + u * c5))))
    qd = v0 + u * (a0 + u * (3 * c3 + u * (4 * c4 + u * 5 * c5)))
    qdd = a0 + u * (6 * c3 + u * (12 * c4 + u * 20 * c5))
    return q, qd / h, qdd / h**2


def interpolate(traj: ValidTrajectory, sample_times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Positions, velocities, accelerations (M, d) of a command at ``sample_times``.

    Quintic Hermite when velocities and accelerations are given, cubic
    Hermite with velocities, else a cubic spline through the positions with
    zero end velocities (clamped rather than natural, so the arm starts and
    stops at rest). Past the last point the reference holds it at rest.
    """
    t, p = traj.times, traj.positions
    s = np.asarray(sample_times, dtype=float)
    if len(t) == 1:
        q = np.broadcast_to(p[0], (len(s), p.shape[1])).copy()
        return q, np.zeros_like(q), np.zeros_like(q)
    inside = np.clip(s, t[0], t[-1])
    if traj.velocities is not None and traj.accelerations is not None:
        q, qd, qdd = _quintic(t, p, traj.velocities, traj.accelerations, inside)
    else:
        spline = (
            CubicHermiteSpline(t, p, traj.velocities, axis=0)
            if traj.velocities is not None
            else CubicSpline(t, p, axis=0, bc_type='clamped')
        )
        q, qd, qdd = spline(inside), spline(inside, 1), spline(inside, 2)
    after = s > t[-1]
    q[after] = p[-1]
    qd[after] = 0.0
    qdd[after] = 0.0
    return q, qd, qdd


def with_start(traj: ValidTrajectory, q_start: np.ndarray) -> ValidTrajectory:
    """Prepend the measured pose at rest at t = 0 when the first point is later (the JTC bridge segment)."""
    if traj.times[0] <= 0.0:
        return traj
    zero = np.zeros((1, traj.positions.shape[1]))
    return ValidTrajectory(
        np.concatenate([[0.0], traj.times]),
        np.vstack([np.asarray(q_start, float)[None, :], traj.positions]),
        None if traj.velocities is None else np.vstack([zero, traj.velocities]),
        None if traj.accelerations is None else np.vstack([zero, traj.accelerations]),
    )


@dataclass
class Reference:
    """A command sampled on the control grid: tick k is at k * dt."""

    q: np.ndarray  # (N, 7) desired positions
    qd: np.ndarray  # (N, 7) desired velocities
    ff: np.ndarray  # (N, 7) feed-forward torques

    def __len__(self) -> int:
        return len(self.q)


def build_reference(
    traj: ValidTrajectory,
    q_start: np.ndarray,
    dt: float,
    dynamics: DynamicsFn,
    gravity: Callable[[np.ndarray], np.ndarray] | None = None,
    ff_stride: int = 5,
) -> Reference:
    """Sample ``traj`` (bridged from ``q_start``) every ``dt`` with its inverse-dynamics feed-forward.

    The feed-forward is evaluated every ``ff_stride`` ticks and cubic-
    interpolated in between (the reference is smooth, so this costs nothing
    in accuracy and saves engine calls). ``gravity`` given: its torque is
    subtracted, i.e. gravity compensation off.
    """
    full = with_start(traj, q_start)
    n = int(np.floor(full.times[-1] / dt + 1e-9)) + 1
    ticks = np.arange(n) * dt
    q, qd, qdd = interpolate(full, ticks)
    coarse = np.unique(np.concatenate([np.arange(0, n, max(1, int(ff_stride))), [n - 1]]))
    tau = np.array([dynamics(q[k], qd[k], qdd[k]) for k in coarse])
    if gravity is not None:
        tau -= np.array([gravity(q[k]) for k in coarse])
    ff = tau if len(coarse) == n else CubicSpline(coarse, tau, axis=0)(np.arange(n))
    return Reference(q, qd, ff)


def feedback_torque(q_des: np.ndarray, qd_des: np.ndarray, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
    """Saturated joint PD, element-wise over any leading arm dimension."""
    return np.clip(KP * (q_des - q) + KD * (qd_des - qd), -FEEDBACK_LIMITS, FEEDBACK_LIMITS)


class ArmController:
    """Live controller of one arm: hold, track, free drive, gravity compensation on/off (docs/design.md §9.1).

    Commands and :meth:`torque` come from the one physics loop (physics_process.py), between ticks.
    """

    HOLD, TRACK, FREE, STREAM = 'hold', 'track', 'free', 'stream'

    def __init__(self, gravity: Callable[[np.ndarray], np.ndarray], q0: np.ndarray):
        self._gravity = gravity
        self.gravity_comp = True
        self.mode = self.HOLD
        self._ref: Reference | None = None
        self._tick = 0
        self._stream: _Stream | None = None
        self._set_hold(np.asarray(q0, float))

    def _set_hold(self, q: np.ndarray) -> None:
        self._hold_q = q.copy()
        self._hold_ff = self._gravity(q) if self.gravity_comp else np.zeros(7)
        self.mode = self.HOLD
        self._ref = None
        self._stream = None

    def hold(self, q_now: np.ndarray) -> None:
        """Hold the given (measured) pose, cancelling any trajectory."""
        self._set_hold(np.asarray(q_now, float))

    def free(self) -> None:
        """Gravity-compensated free drive (Barrett ``idle()``)."""
        self.mode = self.FREE
        self._ref = None
        self._stream = None

    def set_gravity_comp(self, on: bool) -> None:
        """Switch the gravity term; a running trajectory keeps the feed-forward it was planned with."""
        self.gravity_comp = bool(on)
        if self.mode == self.HOLD:
            self._set_hold(self._hold_q)

    def track(self, ref: Reference) -> None:
        """Start tracking a reference sampled on the control grid (:func:`build_reference`)."""
        self._ref, self._tick = ref, 0
        self._stream = None
        self.mode = self.TRACK

    def stream(
        self, target: np.ndarray, rate_limits: np.ndarray | None, timeout_ticks: int | None, first_executed: bool
    ) -> None:
        """A streamed set-point (a WAM driver's real-time joint position command).

        Outside streaming, the first command only starts it unless ``first_executed`` (the WAM
        drivers discard it); the set-point then moves toward each target, at most ``rate_limits``
        (rad per tick) when given. ``timeout_ticks`` without a command, the arm holds where it is.
        """
        target = np.asarray(target, float)
        if self._stream is None:
            start = self._hold_q if self.mode == self.HOLD else None
            self._stream = _Stream(start, None, rate_limits, timeout_ticks, 0)
            self._ref = None
            self.mode = self.STREAM
            if not first_executed:
                return
        self._stream.target, self._stream.rate_limits, self._stream.idle_ticks = target, rate_limits, 0
        self._stream.timeout_ticks = timeout_ticks

    @property
    def move_is_done(self) -> bool:
        """True unless a trajectory is being tracked or set-points streamed."""
        return self.mode not in (self.TRACK, self.STREAM)

    def torque(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """Joint torques for this tick; advances a tracked trajectory by one tick."""
        if self.mode == self.TRACK:
            ref, k = self._ref, self._tick
            tau = ref.ff[k] + feedback_torque(ref.q[k], ref.qd[k], q, qd)
            self._tick += 1
            if self._tick >= len(ref):
                self._set_hold(ref.q[-1])
        elif self.mode == self.STREAM:
            tau = self._stream_torque(q, qd)
        elif self.mode == self.HOLD:
            tau = self._hold_ff + feedback_torque(self._hold_q, np.zeros(7), q, qd)
        else:
            g = self._gravity(q) if self.gravity_comp else 0.0
            tau = g - FREE_DAMPING * qd
        return np.clip(tau, -EFFORT_LIMITS, EFFORT_LIMITS)

    def _stream_torque(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        s = self._stream
        if s.set_point is None:
            s.set_point = np.asarray(q, float).copy()
        s.idle_ticks += 1
        if s.timeout_ticks is not None and s.idle_ticks > s.timeout_ticks:
            self._set_hold(np.asarray(q, float))  # the driver's command timeout: hold the measured pose
            return self._hold_ff + feedback_torque(self._hold_q, np.zeros(7), q, qd)
        if s.target is not None:
            step = s.target - s.set_point
            if s.rate_limits is not None:
                step = np.clip(step, -s.rate_limits, s.rate_limits)
            s.set_point = s.set_point + step
        g = self._gravity(s.set_point) if self.gravity_comp else np.zeros(7)
        return g + feedback_torque(s.set_point, np.zeros(7), q, qd)


@dataclass
class _Stream:
    set_point: np.ndarray | None  # None: the measured pose at the next tick
    target: np.ndarray | None
    rate_limits: np.ndarray | None  # rad per tick
    timeout_ticks: int | None
    idle_ticks: int
