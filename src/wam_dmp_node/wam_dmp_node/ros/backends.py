"""Rollout backends of the learner (docs/design.md §9.3): planned trajectories in, measured trajectories out.

`kinematic` needs no backend (the reward uses the plan). `sim` sends whole batches to
the sim bridge's fast service; `robot` plays each rollout on the arms' trajectory
topics in real time and records their joint states, exactly as on the real WAMs.
Both are called from the learner's episode thread, never from an executor callback,
so they may block on futures that the node's executor completes.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from wam_cell_description.collision import first_contact
from wam_cell_description.kinematics import JOINT_NAMES, VELOCITY_LIMITS, Cell
from wam_cell_description.motion import sampled_min_jerk_move
from wam_cell_description.ros.conversions import (
    joint_state_arrays,
    sampled_trajectory_msg,
    stamp_seconds,
    trajectory_arrays,
    trajectory_duration,
)
from wam_cell_description.ros.qos import command_qos
from wam_cell_description.trajectory_validation import TrajectoryRejected, measured_start, validate_trajectory
from wam_dmp_node.core.learning.dmp import Rollouts
from wam_learning_msgs.msg import BimanualTrajectory
from wam_learning_msgs.srv import ExecuteRollouts, MoveToJoints

Trajectories = Mapping[str, Rollouts]
DISCOVERY_TIMEOUT = 10.0  # s, for a new subscription to match the driver's publisher
ARRIVAL_TIMEOUT = 3.0  # s after a move to the start pose has ended, for the arm to get there


class CollisionScreen:
    """Rollouts that would bring the arms (or an arm and the table) closer than ``clearance`` are not executed.

    The check uses the cell's capsules (docs/design.md §3.4) on the planned trajectories of the arms
    in the batch; each refusal is logged naming the links, the time and the distance.
    """

    def __init__(self, node: Node, cell: Cell, clearance: float) -> None:
        self.node, self.cell, self.clearance = node, cell, clearance

    def clear(self, trajectories: Trajectories, dt: float) -> np.ndarray:
        """A mask (K,) of the rollouts that keep the clearance."""
        contacts = first_contact({a: r.positions for a, r in trajectories.items()}, self.cell, dt, self.clearance)
        for contact in contacts:
            if contact is not None:
                self.node.get_logger().warning(
                    f'rollout {contact.rollout + 1}/{len(contacts)} not executed: {contact.describe()}'
                )
        return np.array([c is None for c in contacts], dtype=bool)


def _executed_where_clear(trajectories: Trajectories, clear: np.ndarray, execute) -> dict[str, Rollouts]:
    """``execute`` on the clear rollouts only; NaN (a rejected rollout, docs/design.md §5.3) for the others."""
    if clear.all():
        return execute(trajectories)
    out = {
        arm: Rollouts(*(np.full(np.shape(r.positions), np.nan) for _ in range(3))) for arm, r in trajectories.items()
    }
    if clear.any():
        subset = {
            arm: Rollouts(r.positions[clear], r.velocities[clear], r.accelerations[clear])
            for arm, r in trajectories.items()
        }
        for arm, measured in execute(subset).items():
            for key in ('positions', 'velocities', 'accelerations'):
                getattr(out[arm], key)[clear] = getattr(measured, key)
    return out


class BackendError(RuntimeError):
    """The backend cannot execute rollouts (bridge or driver gone, timeout): the episode fails."""


SIM_WALL_PER_SIMULATED_SECOND = 10.0  # the sim backend's wait: execute_timeout + this x simulated time


def _wait(future, timeout: float, alive=lambda: True, what: str = 'call', context=None) -> object:
    """Block this (non-executor) thread until the future is done, the timeout passes, or alive() fails.

    With ``context``, a context shut down meanwhile (the node stopping) ends the wait as well.
    """
    done = threading.Event()
    future.add_done_callback(lambda _: done.set())
    deadline = time.monotonic() + timeout
    while not done.wait(0.2):
        if time.monotonic() > deadline:
            future.cancel()
            raise BackendError(f'{what} timed out after {timeout:.1f} s')
        if context is not None and not context.ok():
            future.cancel()
            raise BackendError(f'{what}: the node is shutting down')
        try:
            server_there = alive()
        except Exception:  # noqa: BLE001 - the context went down between the check above and here
            if context is not None and not context.ok():
                future.cancel()
                raise BackendError(f'{what}: the node is shutting down') from None
            raise
        if not server_there:
            future.cancel()
            raise BackendError(f'{what}: the server went away')
    if future.exception() is not None:
        raise BackendError(f'{what} failed: {future.exception()}')
    return future.result()


def _derivative(values: np.ndarray, dt: float) -> np.ndarray:
    return np.gradient(values, dt, axis=-2)


def _rollout_msgs(trajectories: Trajectories, dt: float) -> list[BimanualTrajectory]:
    k = next(iter(trajectories.values())).positions.shape[0]
    batch = []
    for i in range(k):
        pair = BimanualTrajectory()
        for arm, rollouts in trajectories.items():
            setattr(pair, arm, sampled_trajectory_msg(JOINT_NAMES, dt, rollouts.positions[i], rollouts.velocities[i]))
        batch.append(pair)
    return batch


class SimBackend:
    """Batches through /sim_bridge/execute_rollouts, each rollout in its own physics world."""

    def __init__(self, node: Node, service: str, dt: float, timeout: float, screen: CollisionScreen) -> None:
        self.node, self.dt, self.timeout, self.screen = node, dt, timeout, screen
        self.client = node.create_client(ExecuteRollouts, service, callback_group=ReentrantCallbackGroup())
        self.service = service

    def close(self) -> None:
        self.node.destroy_client(self.client)

    def __call__(self, trajectories: Trajectories) -> dict[str, Rollouts]:
        # A colliding rollout is invalid like one over the limits: not executed, NaN.
        return _executed_where_clear(trajectories, self.screen.clear(trajectories, self.dt), self._execute)

    def _execute(self, trajectories: Trajectories) -> dict[str, Rollouts]:
        if not self.client.wait_for_service(timeout_sec=min(self.timeout, 5.0)):
            raise BackendError(f'{self.service} is not available')
        request = ExecuteRollouts.Request(rollouts=_rollout_msgs(trajectories, self.dt), sample_dt=self.dt)
        first = next(iter(trajectories.values()))
        simulated = first.positions.shape[0] * first.positions.shape[1] * self.dt
        # A slow or busy machine simulates slower than real time: the bound grows with the batch.
        timeout = self.timeout + SIM_WALL_PER_SIMULATED_SECOND * simulated
        response = _wait(
            self.client.call_async(request),
            timeout,
            self.client.service_is_ready,
            f'{self.service} ({len(request.rollouts)} rollouts)',
            self.node.context,
        )
        if not response.success:
            raise BackendError(f'{self.service} refused the batch: {response.message}')
        out = {}
        nt = next(iter(trajectories.values())).positions.shape[1]
        for arm in trajectories:
            positions, velocities = [], []
            for k, measured in enumerate(response.measured):
                if not response.valid[k]:
                    # Not executed: NaN makes its reward NaN, and the update rejects it (docs/design.md §5.3).
                    self.node.get_logger().warning(f'rollout {k} rejected by the sim: {response.rollout_messages[k]}')
                    positions.append(np.full((nt, 7), np.nan))
                    velocities.append(np.full((nt, 7), np.nan))
                    continue
                _, q, qd, _ = trajectory_arrays(getattr(measured, arm))
                if q.shape[0] != nt:
                    raise BackendError(f'rollout {k} {arm}: {q.shape[0]} measured samples, expected {nt}')
                positions.append(q)
                velocities.append(qd if qd is not None else _derivative(q, self.dt))
            q, qd = np.stack(positions), np.stack(velocities)
            out[arm] = Rollouts(q, qd, _derivative(qd, self.dt))
        return out


@dataclass
class _Recording:
    stamps: list
    positions: list
    velocities: list


class RobotBackend:
    """Each rollout in real time on /<arm>/wam/joint_trajectory; the reward uses the recorded joint_states.

    Before a rollout every arm's command is validated (docs/design.md §11) and the arms are moved
    slowly to its start pose. With dry_run the commands are validated and logged but
    not sent, and the plan stands in for the measurement.
    """

    def __init__(
        self,
        node: Node,
        streams: Node,
        dt: float,
        topics: Mapping[str, Mapping[str, str]],
        joint_names: Mapping[str, Sequence[str]],
        dry_run: bool,
        start_speed_fraction: float,
        settle_time: float,
        state_timeout: float,
        start_tolerance: float,
        screen: CollisionScreen,
        joint_move_services: Mapping[str, str] | None = None,
        start_move_timeout: float = 60.0,
    ) -> None:
        self.node, self.streams, self.dt, self.dry_run, self.screen = node, streams, dt, dry_run, screen
        self.start_move_timeout = start_move_timeout
        # The driver's names of each arm's joints, in Barrett order wam_j1..wam_j7.
        self.joint_names = {arm: list(joint_names[arm]) for arm in topics}
        self.start_speed_fraction, self.settle_time = start_speed_fraction, settle_time
        self.state_timeout, self.start_tolerance = state_timeout, start_tolerance
        self._lock = threading.Lock()
        self._latest: dict[str, tuple[float, np.ndarray, np.ndarray]] = {}
        self._recording: dict[str, _Recording] | None = None
        group = ReentrantCallbackGroup()
        # A best-effort subscription matches reliable and best-effort publishers alike, and
        # drivers differ; a late sample is useless to the recording anyway.
        state_qos = QoSProfile(depth=50, reliability=ReliabilityPolicy.BEST_EFFORT)
        # On the streams node (its own single-threaded executor): the node's multi-threaded one would
        # take 500 Hz states too slowly to record them (wam_cell_description.ros.node_main).
        self._subscriptions = [
            streams.create_subscription(
                JointState, names['joint_states'], lambda msg, arm=arm: self._on_state(arm, msg), state_qos
            )
            for arm, names in topics.items()
        ]
        self._publishers = {
            arm: node.create_publisher(JointTrajectory, names['joint_trajectory'], command_qos())
            for arm, names in topics.items()
        }
        # With the driver adapter, the move to a rollout's start goes through the driver's own joint move.
        self._joint_move = {
            arm: node.create_client(MoveToJoints, service, callback_group=group)
            for arm, service in (joint_move_services or {}).items()
            if arm in topics and service
        }

    def close(self) -> None:
        for client in self._joint_move.values():
            self.node.destroy_client(client)
        for subscription in self._subscriptions:
            self.streams.destroy_subscription(subscription)
        for publisher in self._publishers.values():
            self.node.destroy_publisher(publisher)

    def _on_state(self, arm: str, msg: JointState) -> None:
        try:
            q, qd = joint_state_arrays(msg, self.joint_names[arm])
        except ValueError:
            return  # not this arm's joints (a combined joint_states topic carries both arms)
        qd = np.zeros(7) if qd is None else qd
        now = time.monotonic()
        # The driver's stamp says when the state was measured; delivery latency would skew the reward.
        stamp = stamp_seconds(msg.header.stamp)
        with self._lock:
            self._latest[arm] = (now, q, qd)
            if self._recording is not None and arm in self._recording:
                rec = self._recording[arm]
                rec.stamps.append(stamp if stamp > 0 else self._ros_now())
                rec.positions.append(q)
                rec.velocities.append(qd)

    def measured(self, arm: str) -> np.ndarray:
        """The arm's latest measured positions; BackendError if its driver is silent.

        Before the first sample, discovery of the driver may take up to DISCOVERY_TIMEOUT.
        """
        with self._lock:
            first = arm not in self._latest
        wait = max(self.state_timeout, DISCOVERY_TIMEOUT) if first else self.state_timeout
        deadline = time.monotonic() + wait
        while True:
            with self._lock:
                latest = self._latest.get(arm)
            if latest is not None and time.monotonic() - latest[0] < self.state_timeout:
                return latest[1]
            if time.monotonic() > deadline:
                raise BackendError(f'no joint_states from the {arm} arm for {wait:.1f} s')
            time.sleep(0.02)

    def _validate(self, arm: str, msg: JointTrajectory, measured: np.ndarray | None) -> None:
        """docs/design.md §11 checks of one command; raises TrajectoryRejected with the reason."""
        t, q, qd, qdd = trajectory_arrays(msg)
        validate_trajectory(
            msg.joint_names,
            t,
            q,
            qd,
            qdd,
            measured,
            expected_names=self.joint_names[arm],
            start_tolerance=self.start_tolerance,
        )

    def _joint_move_to_start(self, starts: Mapping[str, np.ndarray]) -> None:
        """Each arm to its start pose through the driver's joint move; back when every arm is there."""
        for arm, start in starts.items():
            client = self._joint_move[arm]
            if not client.wait_for_service(timeout_sec=DISCOVERY_TIMEOUT):
                raise BackendError(f'{client.srv_name} is not available')
            reply = _wait(
                client.call_async(MoveToJoints.Request(positions=[float(x) for x in start])),
                self.start_move_timeout,
                client.service_is_ready,
                client.srv_name,
                self.node.context,
            )
            if not reply.success:
                raise BackendError(f'the move of the {arm} arm to the start pose was refused: {reply.message}')
        deadline = time.monotonic() + self.start_move_timeout
        for arm, start in starts.items():
            # Well inside the start tolerance, so the rollout's own start check cannot fail at its edge.
            while (gap := float(np.max(np.abs(self.measured(arm) - start)))) > 0.5 * self.start_tolerance:
                if time.monotonic() > deadline:
                    raise BackendError(
                        f'the {arm} arm did not reach the start pose in {self.start_move_timeout:g} s '
                        f'(off by {gap:.3f} rad)'
                    )
                time.sleep(0.02)

    def _move_to_start(self, starts: Mapping[str, np.ndarray]) -> None:
        """A slow straight joint-space move from the measured pose to each arm's start pose."""
        if self._joint_move:
            self._joint_move_to_start(starts)
            return
        moves, duration = {}, 0.0
        for arm, start in starts.items():
            current = measured_start(self.measured(arm))
            speed = VELOCITY_LIMITS * self.start_speed_fraction
            duration = max(duration, float(np.max(np.abs(start - current) / speed)), 0.5)
            moves[arm] = (current, start)
        commands = {}
        for arm, (current, start) in moves.items():
            q, qd = sampled_min_jerk_move(current, start, duration, self.dt)
            commands[arm] = sampled_trajectory_msg(self.joint_names[arm], duration / (len(q) - 1), q, qd)
            try:
                self._validate(arm, commands[arm], current)
            except TrajectoryRejected as error:
                raise BackendError(f'the move of the {arm} arm to the start pose is invalid: {error}') from error
        self._send_and_record(commands, duration)
        # A driver settles on its own time (latency, its tracking): give it a bounded while to arrive.
        deadline = time.monotonic() + ARRIVAL_TIMEOUT
        for arm, start in starts.items():
            while (gap := float(np.max(np.abs(self.measured(arm) - start)))) > self.start_tolerance:
                if time.monotonic() > deadline:
                    raise BackendError(f'the {arm} arm did not reach the start pose (off by {gap:.3f} rad)')
                time.sleep(0.02)

    def _send_and_record(self, commands: Mapping[str, JointTrajectory], duration: float) -> dict[str, _Recording]:
        with self._lock:
            self._recording = {arm: _Recording([], [], []) for arm in commands}
        # A driver's state and command sides can be different participants, matched at different
        # times: a command published before its subscriber is matched is lost.
        deadline = time.monotonic() + DISCOVERY_TIMEOUT
        while not all(self._publishers[arm].get_subscription_count() > 0 for arm in commands):
            if time.monotonic() > deadline:
                raise BackendError(f'no driver subscribes to the trajectory topics of {", ".join(commands)}')
            time.sleep(0.02)
        start, sent = time.monotonic(), self._ros_now()
        for arm, msg in commands.items():
            msg.header.stamp = self.node.get_clock().now().to_msg()
            self._publishers[arm].publish(msg)
        # The rollout lasts until the drivers' own stamps (sim time in the sim) have covered it: a
        # machine that runs the simulation slower than the wall clock must not cut it short.
        end = sent + duration + self.settle_time
        wall_bound = start + 10.0 * (duration + self.settle_time) + self.state_timeout
        while True:
            time.sleep(0.01)
            with self._lock:
                silent = [a for a in commands if (self._latest.get(a, (0,))[0] < time.monotonic() - self.state_timeout)]
                covered = all(self._recording[a].stamps and self._recording[a].stamps[-1] >= end for a in commands)
            if silent:
                raise BackendError(f'joint_states stopped during execution ({", ".join(silent)})')
            if covered:
                break
            if time.monotonic() > wall_bound:
                raise BackendError(
                    f"the drivers' stamps did not cover the {duration + self.settle_time:.2f} s "
                    "rollout (is their clock the node's? use_sim_time in the sim)"
                )
        with self._lock:
            recording, self._recording = self._recording, None
        for rec in recording.values():
            rec.stamps = [s - sent for s in rec.stamps]
        return recording

    def _ros_now(self) -> float:
        return self.node.get_clock().now().nanoseconds * 1e-9

    def __call__(self, trajectories: Trajectories) -> dict[str, Rollouts]:
        k = next(iter(trajectories.values())).positions.shape[0]
        nt = next(iter(trajectories.values())).positions.shape[1]
        grid = self.dt * np.arange(nt)
        out = {arm: (np.empty((k, nt, 7)), np.empty((k, nt, 7))) for arm in trajectories}
        clear = self.screen.clear(trajectories, self.dt)  # before anything moves
        for i in range(k):
            if not clear[i]:
                for arm in trajectories:
                    out[arm][0][i], out[arm][1][i] = np.nan, np.nan
                continue
            commands = {
                arm: sampled_trajectory_msg(self.joint_names[arm], self.dt, r.positions[i], r.velocities[i])
                for arm, r in trajectories.items()
            }
            try:
                for arm, msg in commands.items():
                    self._validate(arm, msg, None)
            except TrajectoryRejected as error:
                # Not executed: NaN makes its reward NaN, and the update rejects it (docs/design.md §5.3, 7.3).
                self.node.get_logger().warning(f'rollout {i + 1}/{k} not executed: {arm}: {error}')
                for arm in trajectories:
                    out[arm][0][i], out[arm][1][i] = np.nan, np.nan
                continue
            if self.dry_run:
                self.node.get_logger().info(f'dry run: rollout {i + 1}/{k} validated, not sent')
                for arm, r in trajectories.items():
                    out[arm][0][i], out[arm][1][i] = r.positions[i], r.velocities[i]
                continue
            self._move_to_start({arm: r.positions[i, 0] for arm, r in trajectories.items()})
            duration = trajectory_duration(next(iter(commands.values())))
            recording = self._send_and_record(commands, duration)
            for arm, rec in recording.items():
                if len(rec.stamps) < 2:
                    raise BackendError(f'no joint_states recorded from the {arm} arm during rollout {i}')
                stamps = np.asarray(rec.stamps)
                positions, velocities = np.asarray(rec.positions), np.asarray(rec.velocities)
                out[arm][0][i] = np.column_stack([np.interp(grid, stamps, positions[:, j]) for j in range(7)])
                out[arm][1][i] = np.column_stack([np.interp(grid, stamps, velocities[:, j]) for j in range(7)])
        return {arm: Rollouts(q, qd, _derivative(qd, self.dt)) for arm, (q, qd) in out.items()}
