"""Rollout backends of the learner (docs/design.md §9.3): planned trajectories in, measured trajectories out.

`kinematic` needs no backend (the reward uses the plan). `sim` splits each batch among
the rollout workers' fast services (the sim bridge's, rollout_worker nodes'); `robot`
plays each rollout on the arms' trajectory topics in real time and records their joint
states, exactly as on the real WAMs.
Both are called from the learner's episode thread, never from an executor callback,
so they may block on futures that the node's executor completes.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass, field
from functools import partial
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
from wam_cell_description.ros.node_main import draining_subscription
from wam_cell_description.ros.qos import command_qos
from wam_cell_description.trajectory_validation import TrajectoryRejected, measured_start, validate_trajectory
from wam_dmp_node.core.learning.dmp import Rollouts
from wam_dmp_node.core.learning.worker_pool import BatchAssembly, WorkerPool, rollout_servers
from wam_learning_msgs.msg import BimanualTrajectory
from wam_learning_msgs.srv import ExecuteRollouts, MoveToJoints

Trajectories = Mapping[str, Rollouts]
DISCOVERY_TIMEOUT = 10.0  # s, for a new subscription to match the driver's publisher
ARRIVAL_TIMEOUT = 3.0  # s after a move to the start pose has ended, for the arm to get there
STATE_TAKE_LIMIT = 100  # states taken per callback at most (the streams node's other callbacks wait meanwhile)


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


SIM_WALL_PER_SIMULATED_SECOND = 10.0  # a new worker's wait: execute_timeout + this x simulated time
NEW_CLIENT_WAIT = 2.0  # s in all, for the clients of newly seen rollout servers to match them
SERVER_WAIT = 5.0  # s, at a batch's start, for a rollout server to be there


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


def _rollout_msg(trajectories: Trajectories, dt: float, i: int) -> BimanualTrajectory:
    """Rollout ``i`` of the batch as a command message."""
    pair = BimanualTrajectory()
    for arm, rollouts in trajectories.items():
        setattr(pair, arm, sampled_trajectory_msg(JOINT_NAMES, dt, rollouts.positions[i], rollouts.velocities[i]))
    return pair


def _rollout_msgs(trajectories: Trajectories, dt: float) -> list[BimanualTrajectory]:
    k = next(iter(trajectories.values())).positions.shape[0]
    return [_rollout_msg(trajectories, dt, i) for i in range(k)]


@dataclass
class _Call:
    """One share out at one worker."""

    indices: list[int]
    future: object
    sent: float
    late_at: float  # monotonic time after which its rollouts go to free workers too
    failed_at: float  # after which the worker counts as failed for this batch
    late: bool = False
    answered_at: float = 0.0

    def answered(self, wake: threading.Event) -> None:
        self.answered_at = time.monotonic()
        wake.set()


@dataclass
class _Batch:
    """One batch in flight: its assembly, requests, the shares out and the workers out of it."""

    assembly: BatchAssembly
    trajectories: Trajectories
    dt: float
    seconds: float  # simulated per rollout
    arms: list[str]
    nt: int
    calls: dict[str, _Call] = field(default_factory=dict)
    failed: dict[str, str] = field(default_factory=dict)
    wake: threading.Event = field(default_factory=threading.Event)
    msgs: dict[int, BimanualTrajectory] = field(default_factory=dict)

    def msg(self, i: int) -> BimanualTrajectory:
        """Rollout ``i``'s message, built when first sent: a worker starts on its share while the next is built."""
        if i not in self.msgs:
            self.msgs[i] = _rollout_msg(self.trajectories, self.dt, i)
        return self.msgs[i]

    def cancel_all(self) -> None:
        for call in self.calls.values():
            call.future.cancel()


class SimBackend:
    """Batches split among rollout workers: every ExecuteRollouts server listed or, with ``discover``, found.

    docs/design.md §9.3, docs/scaling.md §2: each batch is split in proportion to the workers' measured throughput
    (core.learning.worker_pool), the shares go out at once and come back in the batch's order. A
    worker that refuses, fails, goes away or misses its share's deadline has that share re-sent to
    the others; only when none is left does the batch fail. The servers are looked up again
    before every batch, so one that joins mid-episode takes part from the next batch.
    """

    def __init__(
        self,
        node: Node,
        services: Sequence[str],
        dt: float,
        timeout: float,
        screen: CollisionScreen,
        discover: bool = False,
        straggler_factor: float = 3.0,
        straggler_slack: float = 5.0,
    ) -> None:
        self.node, self.dt, self.timeout, self.screen = node, dt, timeout, screen
        self.services, self.discover = list(services), discover
        if not self.services and not discover:
            raise ValueError('the sim backend needs a rollout service, or discovery')
        self.pool = WorkerPool(timeout, SIM_WALL_PER_SIMULATED_SECOND, straggler_factor, straggler_slack)
        self._group = ReentrantCallbackGroup()
        self._clients: dict[str, object] = {}
        self._first = True

    def close(self) -> None:
        for client in self._clients.values():
            self.node.destroy_client(client)
        self._clients.clear()

    def __call__(self, trajectories: Trajectories) -> dict[str, Rollouts]:
        # A colliding rollout is invalid like one over the limits: not executed, NaN.
        return _executed_where_clear(trajectories, self.screen.clear(trajectories, self.dt), self.execute)

    def _client(self, name: str):
        if name not in self._clients:
            self._clients[name] = self.node.create_client(ExecuteRollouts, name, callback_group=self._group)
        return self._clients[name]

    def _ready(self, wait: bool = False) -> list[str]:
        """The servers answering now, listed ones first.

        With ``wait``, waits (bounded) for one at least, and on the first batch for every listed one.
        """
        deadline = time.monotonic() + min(self.timeout, SERVER_WAIT)
        while True:
            names = rollout_servers(self.services, self.node.get_service_names_and_types(), self.discover)
            # Servers just seen on the graph: their new clients match them within moments (one that
            # does not, e.g. a killed worker the graph still lists, costs at most this budget).
            budget = time.monotonic() + NEW_CLIENT_WAIT
            new = [self._client(name) for name in names if name not in self._clients]
            while new and time.monotonic() < budget:
                time.sleep(0.01)
                new = [client for client in new if not client.service_is_ready()]
            ready = [name for name in names if self._client(name).service_is_ready()]
            listed = all(name in ready for name in self.services)
            if not wait or (ready and (listed or not self._first)) or time.monotonic() > deadline:
                self._first = self._first and not wait
                return ready
            time.sleep(0.05)

    def execute(self, trajectories: Trajectories) -> dict[str, Rollouts]:
        """The batch executed by the workers, without the collision screen; BackendError when none is left."""
        k, nt = next(iter(trajectories.values())).positions.shape[:2]
        seconds = nt * self.dt  # simulated per rollout: a slow machine simulates slower than real time
        batch = _Batch(BatchAssembly(k), trajectories, self.dt, seconds, list(trajectories), nt)
        while not batch.assembly.done:
            if not self.node.context.ok():
                batch.cancel_all()
                raise BackendError('the sim backend: the node is shutting down')
            if batch.assembly.pending:
                out = set(batch.calls) | set(batch.failed)
                # Discovery is waited for at a batch's start only: once a worker failed, whoever is left goes on.
                free = [w for w in self._ready(wait=not out) if w not in out]
                if not free and not batch.calls:
                    why = '; '.join(f'{w}: {reason}' for w, reason in batch.failed.items()) or 'none is available'
                    raise BackendError(f'no rollout worker left for {len(batch.assembly.pending)} rollouts ({why})')
                if free:
                    self._send(batch, batch.assembly.pending, free, 're-sent' if batch.failed else 'sent')
            batch.wake.wait(0.05)
            batch.wake.clear()
            now = time.monotonic()
            for worker, call in list(batch.calls.items()):
                if call.future.done():
                    self._answered(batch, worker, call)
                elif now > call.failed_at or not self._clients[worker].service_is_ready():
                    why = f'timed out after {call.failed_at - call.sent:.1f} s' if now > call.failed_at else 'gone'
                    self._give_up(batch, worker, why)
                elif not batch.assembly.open(worker):  # others did its rollouts: it is only late
                    self._give_up(batch, worker, None)
                elif now > call.late_at and not call.late:
                    # Its rollouts go to the first workers that are free as well; the first answer counts.
                    spare = [w for w in self._ready() if w not in batch.calls and w not in batch.failed]
                    if spare:
                        call.late = True
                        self._send(batch, batch.assembly.open(worker), spare, f'late on {worker}, also sent')
        out = {}
        for arm in trajectories:
            q = np.stack([np.full((nt, 7), np.nan) if r is None else r[arm][0] for r in batch.assembly.results])
            qd = np.stack([np.full((nt, 7), np.nan) if r is None else r[arm][1] for r in batch.assembly.results])
            out[arm] = Rollouts(q, qd, _derivative(qd, self.dt))
        return out

    def _send(self, batch: _Batch, indices: Sequence[int], workers: Sequence[str], what: str) -> None:
        """Split ``indices`` among ``workers`` in proportion to their rates and send each its share."""
        shares = self.pool.split(indices, workers)
        for worker, share in shares.items():
            batch.assembly.assign(worker, share)
            request = ExecuteRollouts.Request(rollouts=[batch.msg(i) for i in share], sample_dt=self.dt)
            late, failed = self.pool.deadlines(worker, len(share) * batch.seconds)
            now = time.monotonic()
            future = self._client(worker).call_async(request)
            call = _Call([int(i) for i in share], future, now, now + late, now + failed)
            future.add_done_callback(lambda _, call=call: call.answered(batch.wake))
            batch.calls[worker] = call
        self.node.get_logger().info(
            f'{what} {len(indices)} rollouts: ' + ', '.join(f'{w} {len(i)}' for w, i in shares.items())
        )

    def _answered(self, batch: _Batch, worker: str, call: _Call) -> None:
        """Take a worker's answer; a refusal, failure or malformed answer gives its open rollouts back."""
        del batch.calls[worker]
        if call.future.exception() is not None:
            reason = f'the call failed: {call.future.exception()}'
        elif not call.future.result().success:
            reason = f'refused: {call.future.result().message}'
        else:
            try:
                results = self._measured(call.future.result(), call.indices, batch.nt, batch.arms, worker)
            except BackendError as error:
                reason = f'a malformed answer: {error}'
            else:
                batch.assembly.complete(worker, call.indices, results)
                self.pool.record(worker, len(call.indices) * batch.seconds, call.answered_at - call.sent)
                return
        self._give_up(batch, worker, reason)

    def _give_up(self, batch: _Batch, worker: str, reason: str | None) -> None:
        """Stop waiting for ``worker`` in this batch; with a reason it failed, without one it was only late."""
        call = batch.calls.pop(worker, None)
        if call is not None and not call.future.done():
            call.future.cancel()
            self._clients[worker].remove_pending_request(call.future)  # an answer after this is dropped
        back = batch.assembly.fail(worker)
        if reason is not None or (call is not None and call.late):
            self.pool.forget(worker)  # sized and timed as a newcomer next time
        if reason is not None:
            batch.failed[worker] = reason
            self.node.get_logger().warning(f'{worker} failed ({reason}): {len(back)} of its rollouts to re-send')

    def _measured(self, response, indices: Sequence[int], nt: int, arms: Sequence[str], worker: str) -> list:
        """Per rollout of a share, arm -> (q, qd), or None for one the sim rejected; BackendError if malformed."""
        fields = (response.measured, response.valid, response.rollout_messages)
        if any(len(f) != len(indices) for f in fields):
            raise BackendError(f'{len(response.measured)} measured rollouts for a share of {len(indices)}')
        results = []
        for index, measured, valid, message in zip(indices, *fields):
            if not valid:
                # Not executed: NaN makes its reward NaN, and the update rejects it (docs/design.md §5.3).
                self.node.get_logger().warning(f'rollout {index} rejected by the sim ({worker}): {message}')
                results.append(None)
                continue
            executed = {}
            for arm in arms:
                _, q, qd, _ = trajectory_arrays(getattr(measured, arm))
                if q.shape[0] != nt:
                    raise BackendError(f'rollout {index} {arm}: {q.shape[0]} measured samples, expected {nt}')
                executed[arm] = (q, qd if qd is not None else _derivative(q, self.dt))
            results.append(executed)
        return results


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
            draining_subscription(
                streams, JointState, names['joint_states'], partial(self._on_state, arm), state_qos, STATE_TAKE_LIMIT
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
        # The node's clock (sim time on the sim): a simulation that runs slow is not a silent driver.
        now = self._ros_now()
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
            if latest is not None and self._ros_now() - latest[0] < self.state_timeout:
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
        silent_since = None  # the clock reading of the first check that found an arm silent
        while True:
            time.sleep(0.01)
            with self._lock:
                now = self._ros_now()
                silent = [a for a in commands if self._latest.get(a, (0,))[0] < now - self.state_timeout]
                covered = all(self._recording[a].stamps and self._recording[a].stamps[-1] >= end for a in commands)
            # The streams thread sets the clock, then takes the states that waited with it: a check between
            # the two, after that thread was held, sees a silence that is not there. A later clock reading
            # comes from a later pass of that thread, after those states (docs/design.md §9.3).
            if not silent:
                silent_since = None
            elif silent_since is None:
                silent_since = now
            elif now > silent_since:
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
