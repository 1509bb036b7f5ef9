"""Fast batch rollouts of the two-arm cell in a private physics world (docs/design.md §9.3 "sim" backend).

One ``CellWorld`` is created once and reused: each rollout first restores the
world's state as it was built (so no contact point or solver cache of an earlier
rollout carries over), sets the joint states to its start (the first commanded
point, at rest), then runs the same PD + inverse-dynamics tracking as the live
cell as fast as the engine steps. An arm without a command holds the pose it was
given. So a rollout is a pure function of its command, its held poses and the
world's settings: the same in any batch, in any order, on any worker with the
same CPU architecture and wheels (docs/scaling.md).
"""

from __future__ import annotations

import multiprocessing as mp
import os
from dataclasses import dataclass, field
from typing import Mapping, Sequence

import numpy as np

from wam_cell_description.trajectory_validation import TrajectoryRejected, ValidTrajectory, validate_trajectory
from wam_cell_description.urdf import EFFORT_LIMITS, FEEDBACK_LIMITS

from .controller import KD, KP, build_reference
from .world import ARMS, CellWorld, default_start


@dataclass
class ArmCommand:
    """Raw per-arm command fields (as in trajectory_msgs/JointTrajectory), validated by the engine."""

    joint_names: Sequence[str]
    times: Sequence[float]
    positions: Sequence[Sequence[float]]
    velocities: Sequence[Sequence[float]] | None = None
    accelerations: Sequence[Sequence[float]] | None = None


@dataclass
class RolloutResult:
    """Measured samples of one rollout; ``valid`` False means it was rejected (``message``)."""

    valid: bool
    message: str = ''
    times: np.ndarray = field(default_factory=lambda: np.zeros(0))
    positions: dict[str, np.ndarray] = field(default_factory=dict)  # arm -> (M, 7)
    velocities: dict[str, np.ndarray] = field(default_factory=dict)
    tracking_rms: float = float('nan')


class RolloutEngine:
    """Executes batches of two-arm rollouts in its own physics world."""

    def __init__(self, world: CellWorld | None = None, **world_kwargs) -> None:
        self.world = world if world is not None else CellWorld(**world_kwargs)
        self.dt = self.world.control_period
        self.steps = 0  # physics steps taken, for rate measurements
        self._built = self.world.snapshot()

    def close(self) -> None:
        self.world.close()

    def run(
        self,
        rollouts: Sequence[Mapping[str, ArmCommand | None]],
        sample_dt: float = 0.0,
        hold_positions: Mapping[str, np.ndarray] | None = None,
    ) -> list[RolloutResult]:
        """Run each rollout (arm -> command or None) and sample it every ``sample_dt`` (0: at the command's times)."""
        if not np.isfinite(sample_dt) or sample_dt < 0:
            raise ValueError(f'sample_dt must be finite and >= 0, got {sample_dt}')
        if 0 < sample_dt < self.dt:
            raise ValueError(f'sample_dt {sample_dt} is shorter than the control period {self.dt}')
        return [self._run_one(r, sample_dt, hold_positions or {}) for r in rollouts]

    def _run_one(self, rollout: Mapping[str, ArmCommand | None], sample_dt: float, hold: Mapping[str, np.ndarray]):
        w = self.world
        unknown = [a for a in rollout if a not in w.arms]
        if unknown:
            return RolloutResult(False, f'unknown arms {unknown}')
        trajs: dict[int, ValidTrajectory] = {}
        try:
            for arm, cmd in rollout.items():
                if cmd is not None and len(cmd.times) > 0:
                    trajs[w.index(arm)] = validate_trajectory(
                        cmd.joint_names, cmd.times, cmd.positions, cmd.velocities, cmd.accelerations, None
                    )
        except TrajectoryRejected as exc:
            return RolloutResult(False, f'{arm}: {exc}')
        if not trajs:
            return RolloutResult(False, 'no arm has a trajectory')
        n_arms = len(w.arms)
        q0 = np.empty((n_arms, 7))
        for b, arm in enumerate(w.arms):
            q0[b] = trajs[b].positions[0] if b in trajs else np.asarray(hold.get(arm, default_start()), float)
        # resetJointState alone leaves the previous rollout's contact manifolds and their warm-start
        # impulses in the world: results then differ in the last bits with the batch's order.
        w.restore(self._built)
        w.reset(q0)
        # Every arm gets a reference over the rollout's full length; commanded arms
        # start at their first point, the others hold.
        end = max(t.times[-1] for t in trajs.values())
        n = int(np.floor(end / self.dt + 1e-9)) + 1
        Q = np.empty((n, n_arms, 7))
        QD = np.empty_like(Q)
        FF = np.empty_like(Q)
        for b in range(n_arms):
            traj = trajs.get(b, ValidTrajectory(np.array([0.0]), q0[b][None, :], None, None))
            if traj.times[-1] < end:
                traj = ValidTrajectory(
                    np.append(traj.times, end),
                    np.vstack([traj.positions, traj.positions[-1]]),
                    None if traj.velocities is None else np.vstack([traj.velocities, np.zeros(7)]),
                    None if traj.accelerations is None else np.vstack([traj.accelerations, np.zeros(7)]),
                )
            ref = build_reference(traj, q0[b], self.dt, lambda q, qd, qdd, b=b: w.inverse_dynamics(b, q, qd, qdd))
            Q[:, b], QD[:, b], FF[:, b] = ref.q[:n], ref.qd[:n], ref.ff[:n]
        logq = np.empty_like(Q)
        logv = np.empty_like(Q)
        states, apply_torques, step = w.states, w.apply_torques, w.step
        for k in range(n):
            q, qd = states()
            logq[k], logv[k] = q, qd
            fb = np.clip(KP * (Q[k] - q) + KD * (QD[k] - qd), -FEEDBACK_LIMITS, FEEDBACK_LIMITS)
            apply_torques(np.clip(FF[k] + fb, -EFFORT_LIMITS, EFFORT_LIMITS))
            step()
        self.steps += n * w.substeps
        cmd_idx = sorted(trajs)
        err = Q[:, cmd_idx] - logq[:, cmd_idx]
        rms = float(np.sqrt(np.mean(err**2)))
        if sample_dt > 0:
            times = np.arange(int(np.floor(end / sample_dt + 1e-9)) + 1) * sample_dt
        else:
            times = trajs[cmd_idx[0]].times
        ticks = np.arange(n) * self.dt
        res = RolloutResult(True, '', times, tracking_rms=rms)
        for b, arm in enumerate(w.arms):
            res.positions[arm] = _resample(ticks, logq[:, b], times)
            res.velocities[arm] = _resample(ticks, logv[:, b], times)
        return res


def _resample(ticks: np.ndarray, values: np.ndarray, times: np.ndarray) -> np.ndarray:
    """Linear interpolation of (n, 7) tick samples at ``times``."""
    idx = np.clip(np.searchsorted(ticks, times, side='right') - 1, 0, len(ticks) - 1)
    nxt = np.minimum(idx + 1, len(ticks) - 1)
    span = np.where(nxt > idx, ticks[nxt] - ticks[idx], 1.0)
    frac = np.clip((times - ticks[idx]) / span, 0.0, 1.0)[:, None]
    return values[idx] * (1 - frac) + values[nxt] * frac


def _worker_main(conn, world_kwargs: dict, niceness: int) -> None:
    """Rollout worker process: owns a RolloutEngine, serves batches over a pipe."""
    if niceness:
        os.nice(niceness)  # in the bridge: the live cell's 500 Hz loop keeps priority on a busy machine
    engine = RolloutEngine(**world_kwargs)
    try:
        while True:
            msg = conn.recv()
            if msg is None:
                break
            rollouts, sample_dt, hold = msg
            try:
                conn.send(('ok', engine.run(rollouts, sample_dt, hold)))
            except Exception as exc:  # reported to the caller, the worker keeps serving
                conn.send(('error', f'{type(exc).__name__}: {exc}'))
    except (EOFError, KeyboardInterrupt):
        pass
    finally:
        engine.close()


class RolloutWorker:
    """A RolloutEngine in a child process, so batch rollouts run on another core than the live cell."""

    def __init__(self, niceness: int = 19, **world_kwargs) -> None:
        self._kwargs = world_kwargs
        self._niceness = int(niceness)
        self._ctx = mp.get_context('spawn')
        self._proc = None
        self._conn = None
        # Started now, not by the first batch: its start-up (imports, a physics world) takes
        # seconds on a busy machine, and a caller's first request must not pay for it.
        self._ensure()

    def _ensure(self) -> None:
        if self._proc is None or not self._proc.is_alive():
            parent, child = self._ctx.Pipe()
            self._proc = self._ctx.Process(target=_worker_main, args=(child, self._kwargs, self._niceness), daemon=True)
            self._proc.start()
            child.close()
            self._conn = parent

    def run(self, rollouts, sample_dt: float = 0.0, hold_positions=None, timeout: float = 600.0) -> list[RolloutResult]:
        """Same as :meth:`RolloutEngine.run`, in the worker; raises RuntimeError on a worker failure or timeout."""
        self._ensure()
        try:
            self._conn.send((list(rollouts), float(sample_dt), dict(hold_positions or {})))
            if not self._conn.poll(timeout):
                self.close()
                raise RuntimeError(f'rollout worker gave no answer within {timeout} s')
            status, payload = self._conn.recv()
        except (EOFError, OSError, BrokenPipeError) as exc:
            self.close()
            raise RuntimeError(f'rollout worker died: {exc}') from exc
        if status != 'ok':
            raise ValueError(payload)
        return payload

    def close(self) -> None:
        """Stop the worker process (bounded wait, then kill)."""
        if self._proc is None:
            return
        try:
            self._conn.send(None)
        except (OSError, BrokenPipeError):
            pass
        self._proc.join(5.0)
        if self._proc.is_alive():
            self._proc.kill()
            self._proc.join(5.0)
        self._conn.close()
        self._proc = None


__all__ = ['ARMS', 'ArmCommand', 'RolloutEngine', 'RolloutResult', 'RolloutWorker']
