"""The live cell's physics loop in a process of its own: a steady 500 Hz on sim time.

The loop owns the live PyBullet world, one controller per arm and the publishers of
everything that runs at the control rate (joint_states, pose, move_is_done, /clock). It
shares no interpreter with the node that serves services and subscriptions, so neither
a callback, a garbage collection of the node's heap, nor the middleware's executor
thread can hold it up; the node talks to it over a pipe (commands) and reads the
latest joint state from shared memory.

Time: tick k simulates [k dt, (k+1) dt]; its messages are stamped k dt (sim time) and
/clock reads (k+1) dt after it. Ticks are paced on wall deadlines t0 + k dt; a tick
that is late runs at once (no sleep) until the loop is on schedule again, and a stall
longer than ``max_lag`` re-anchors the schedule instead of bursting. Simulated time
never skips a tick: when the machine stalls, sim time stalls with it.

The teaching hand (virtual teacher) is evaluated here, per tick, as a function of sim
time: a path of flange targets with sim-time stamps, sampled on the control grid when
it arrives, and a spring-damper toward it. So a demonstration does not depend on how
fast the machine delivers messages.
"""

from __future__ import annotations

import gc
import math
import multiprocessing as mp
import os
import signal
import threading
import time
from dataclasses import dataclass

import numpy as np
import rclpy
from geometry_msgs.msg import PoseStamped
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from scipy.interpolate import CubicSpline
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool

from wam_cell_description import driver_interface as driver
from wam_cell_description.ros.conversions import fill_joint_state, fill_pose, stamp_msg
from wam_cell_description.ros.qos import state_qos as cell_state_qos

from .core.controller import ArmController
from .core.teacher import clipped_force
from .core.world import CellWorld

# Layout of the shared state block: a sequence counter, per arm its joint positions (7), then per
# arm 1.0 while a move (trajectory, streamed set-points) runs.
_SEQ = 0
_HEADER = 1


@dataclass(frozen=True)
class LoopConfig:
    """Everything the physics process needs, picklable for a spawned process."""

    world_kwargs: dict
    initial_positions: np.ndarray  # (n_arms, 7)
    # kind -> per-arm resolved topic names (joint_states, pose, move_is_done); None: not published.
    # Arms with the same joint_states topic share one message (a ros2_control joint_state_broadcaster).
    topics: dict
    clock_topic: str | None  # resolved /clock, or None for no clock
    clock_every: int  # publish /clock every this many ticks
    status_every: int  # publish move_is_done every this many ticks
    sim_stamps: bool  # stamp with sim time (else with the tick's scheduled wall time)
    hand_stiffness: float
    hand_damping: float
    max_force: float
    force_ticks: int  # a teacher wrench is applied for this many ticks
    max_lag: float  # s behind schedule before the schedule is re-anchored
    realtime_priority: int  # SCHED_FIFO priority of the loop thread; 0 = normal scheduling
    joint_names: tuple  # per arm, the joint names of its joint_states


class HandPath:
    r"""A teaching hand's targets on the control grid: position and velocity per tick.

    .. math:: f = K (x_d(t) - x) + D (\dot x_d(t) - \dot x), \; |f| \le f_{max}

    Before the first stamp the hand holds the path's first point; at it the arm goes into free
    drive (on that tick, however late the path's messages came); after the last it lets go.
    Sampled by the node when the path arrives, so the loop only indexes it.
    """

    def __init__(self, times: np.ndarray, points: np.ndarray, dt: float) -> None:
        first = int(math.ceil(times[0] / dt - 1e-9))
        last = int(math.floor(times[-1] / dt + 1e-9))
        ticks = np.arange(first, last + 1) * dt
        if len(times) >= 2:
            spline = CubicSpline(times, points, axis=0, bc_type='clamped')
            self.positions, self.velocities = spline(ticks), spline(ticks, 1)
        else:
            self.positions, self.velocities = points[:1].copy(), np.zeros((1, 3))
        self.first, self.last = first, last

    def target(self, tick: int) -> tuple[np.ndarray, np.ndarray] | None:
        """(position, velocity) at ``tick``, or None once the path has ended."""
        if tick > self.last:
            return None
        i = max(0, tick - self.first)
        return self.positions[i], self.velocities[i]


class PhysicsLoop:
    """Parent-side handle of the physics process: commands in, the latest state out."""

    def __init__(self, config: LoopConfig, ready_timeout: float = 60.0) -> None:
        """Start the physics process and wait (bounded) until its loop runs."""
        self.n_arms = len(config.initial_positions)
        ctx = mp.get_context('spawn')
        self._shared = ctx.RawArray('d', _HEADER + self.n_arms * 8)
        # Callbacks of a multi-threaded executor send concurrently; a Connection is not thread-safe.
        self._send_lock = threading.Lock()
        self._conn, child = ctx.Pipe()
        self._proc = ctx.Process(
            target=_main, args=(child, config, self._shared), name='sim_bridge_physics', daemon=True
        )
        self._proc.start()
        child.close()
        try:
            if not self._conn.poll(ready_timeout):
                raise RuntimeError(f'the physics process did not start within {ready_timeout} s')
            status, detail = self._conn.recv()
            if status != 'ready':
                raise RuntimeError(f'the physics process failed to start: {detail}')
        except BaseException:  # a failure, or a shutdown while waiting: never leave the process behind
            self.close()
            raise
        self.scheduling = detail

    def alive(self) -> bool:
        return self._proc is not None and self._proc.is_alive()

    def exit_description(self) -> str:
        """How the physics process ended: its exit code, or the signal that ended it."""
        code = None if self._proc is None else self._proc.exitcode
        if code is None:
            return 'still running'
        if code < 0:
            return f'killed by signal {signal.Signals(-code).name}'
        return f'exit code {code}'

    def send(self, *command) -> None:
        """Queue a command for the loop (applied at the start of its next tick)."""
        with self._send_lock:
            self._conn.send(command)

    def positions(self) -> np.ndarray:
        """Joint positions (n_arms, 7) of the latest tick: a consistent snapshot."""
        shared = self._shared
        while True:
            before = shared[_SEQ]
            block = np.frombuffer(shared, dtype=float).copy()
            if before == shared[_SEQ] and int(before) % 2 == 0:
                return block[_HEADER : _HEADER + self.n_arms * 7].reshape(self.n_arms, 7)

    def moving(self) -> np.ndarray:
        """Per arm, True while a move runs (move_is_done false) at the latest tick."""
        return np.frombuffer(self._shared, dtype=float)[_HEADER + self.n_arms * 7 :] > 0.5

    def close(self, timeout: float = 5.0) -> None:
        """Stop the loop (bounded wait, then kill)."""
        if self._proc is None:
            return
        try:
            self._conn.send(('stop',))
        except (OSError, BrokenPipeError):
            pass
        self._proc.join(timeout)
        if self._proc.is_alive():
            self._proc.kill()
            self._proc.join(timeout)
        self._conn.close()
        self._proc = None


# --- the child process -------------------------------------------------------------------


def _set_realtime(priority: int) -> str:
    if priority <= 0:
        return 'normal scheduling'
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
        return f'SCHED_FIFO priority {priority}'
    except (PermissionError, OSError) as exc:
        return f'normal scheduling (SCHED_FIFO {priority} refused: {exc})'


def _main(conn, config: LoopConfig, shared) -> None:
    """Entry of the physics process.

    A terminal's Ctrl-C is the node's business (it stops us by pipe, after its own clean-up);
    SIGTERM (Process.terminate(), also at the node's exit) ends the loop cleanly.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    try:
        loop = _Loop(config, shared, stop)
    except Exception as exc:
        conn.send(('error', f'{type(exc).__name__}: {exc}'))
        return
    try:
        loop.run(conn)
    except (BrokenPipeError, EOFError):
        pass  # the node is gone: nothing left to serve
    finally:
        loop.close()


class _Loop:
    def __init__(self, config: LoopConfig, shared, stop: threading.Event) -> None:
        self.stop = stop
        self.config = config
        self.shared = shared
        self.world = CellWorld(initial_positions=config.initial_positions, **config.world_kwargs)
        self.dt = self.world.control_period
        self.model = CellWorld(
            arms=('left',), floor=False, time_step=self.world.time_step, substeps=self.world.substeps
        )
        q0 = np.asarray(config.initial_positions, float)
        self.ctrl = [ArmController(self._gravity, q0[b]) for b in range(len(q0))]
        self.hand: list[HandPath | None] = [None] * len(q0)
        self.wrench: list[tuple[np.ndarray, int]] = [(np.zeros(3), -1)] * len(q0)
        self.tick = 0
        self.context = rclpy.context.Context()
        rclpy.init(args=[], context=self.context)
        self.node = rclpy.create_node(
            'sim_bridge_physics',
            context=self.context,
            use_global_arguments=False,
            start_parameter_services=False,
            enable_rosout=True,
        )
        # A reliable writer can only repair what its history still holds (ros.qos.STATE_HISTORY): a
        # reader that was descheduled for a while (the recorder while rollout batches run on two slow
        # cores) catches up without a gap. The cost is latency under load: repairing a long backlog
        # holds the writer while the loop publishes (docs/design.md §12 has the figures).
        state_qos = cell_state_qos(1.0 / self.dt)
        latest_qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT, history=HistoryPolicy.KEEP_LAST)
        self._make_messages(state_qos, latest_qos)
        self.scheduling = _set_realtime(config.realtime_priority)
        # The start-up heap (pybullet, scipy, rclpy) never becomes garbage: keep it out of
        # every collection, so a full collection cannot stall a tick.
        gc.freeze()

    def _make_messages(self, state_qos, latest_qos) -> None:
        node, topics = self.node, self.config.topics
        # One joint_states message per topic; each arm fills its slice of it.
        state_topics = list(dict.fromkeys(topics[driver.JOINT_STATES]))
        self.pub_js = [node.create_publisher(JointState, t, state_qos) for t in state_topics]
        self.js_slices = []
        names_by_topic: dict[str, list] = {t: [] for t in state_topics}
        for b, t in enumerate(topics[driver.JOINT_STATES]):
            start = len(names_by_topic[t])
            names_by_topic[t].extend(self.config.joint_names[b])
            self.js_slices.append((state_topics.index(t), slice(start, start + 7)))
        self.js_msgs = [JointState(name=names_by_topic[t]) for t in state_topics]
        self.js_values = [np.zeros((3, len(names_by_topic[t]))) for t in state_topics]
        self.pub_pose = [
            None if t is None else node.create_publisher(PoseStamped, t, state_qos) for t in topics[driver.POSE]
        ]
        self.pub_done = [
            None if t is None else node.create_publisher(Bool, t, state_qos) for t in topics[driver.MOVE_IS_DONE]
        ]
        self.pub_clock = (
            node.create_publisher(Clock, self.config.clock_topic, latest_qos) if self.config.clock_topic else None
        )
        # One message per topic, refilled every tick: publish() has copied it into the
        # middleware when it returns, and no per-tick objects means fewer collections.
        self.pose_msgs = [PoseStamped() for _ in self.pub_pose]
        for ps in self.pose_msgs:
            ps.header.frame_id = 'world'
        self.done_msg = Bool()
        self.clock_msg = Clock()

    def _gravity(self, q):
        return self.model.gravity(0, q)

    # --- commands ----------------------------------------------------------------------

    def _handle(self, command: tuple) -> bool:
        """Apply one command from the node; False means stop."""
        kind = command[0]
        if kind == 'stop':
            return False
        b = command[1]
        if kind == 'track':
            self.ctrl[b].track(command[2])
        elif kind == 'stream':
            self.ctrl[b].stream(*command[2:])
        elif kind == 'hold':
            self.ctrl[b].hold(self._q[b])
        elif kind == 'free':
            self.ctrl[b].free()
        elif kind == 'gravity_comp':
            self.ctrl[b].set_gravity_comp(command[2])
        elif kind == 'wrench':
            self.wrench[b] = (np.asarray(command[2], float), self.tick + self.config.force_ticks)
        elif kind == 'hand_path':
            path = self.hand[b] = command[2]
            if path is not None and self.tick > path.first:
                self.ctrl[b].free()
                self.node.get_logger().warn(
                    f'teacher path of arm {b} arrived {(self.tick - path.first) * self.dt:.3f} s after its start'
                )
        return True

    def _hand_force(self, b: int, target: np.ndarray, target_velocity: np.ndarray) -> np.ndarray:
        x, v = self.world.flange_motion(b)
        f = self.config.hand_stiffness * (target - x) + self.config.hand_damping * (target_velocity - v)
        return clipped_force(f, self.config.max_force)

    # --- the loop ----------------------------------------------------------------------

    def run(self, conn) -> None:
        conn.send(('ready', self.scheduling))
        self.node.get_logger().info(f'physics loop: {1.0 / self.dt:g} Hz, {self.scheduling}')
        cfg, w, dt = self.config, self.world, self.dt
        n_arms = len(self.ctrl)
        view = np.frombuffer(self.shared, dtype=float)
        positions_view = view[_HEADER : _HEADER + n_arms * 7].reshape(n_arms, 7)
        moving_view = view[_HEADER + n_arms * 7 :]
        self._q, _ = w.states()
        anchor_wall, anchor_tick = time.monotonic(), 0
        wall_epoch = time.time() - anchor_wall
        while not self.stop.is_set():
            while conn.poll():
                try:
                    command = conn.recv()
                except EOFError:
                    return
                if not self._handle(command):
                    return
            q, qd = w.states()
            self._q = q
            tau = np.array([c.torque(q[b], qd[b]) for b, c in enumerate(self.ctrl)])
            w.apply_torques(tau)
            k = self.tick
            for b in range(n_arms):
                force, until = self.wrench[b]
                if k < until:
                    w.apply_flange_force(b, force)
                path = self.hand[b]
                if path is not None:
                    if k == path.first:  # the hand takes the arm: free drive from the path's first tick
                        self.ctrl[b].free()
                    target = path.target(k)
                    if target is None:
                        self.hand[b] = None
                    else:
                        w.apply_flange_force(b, self._hand_force(b, *target))
            view[_SEQ] += 1
            positions_view[:] = q
            moving_view[:] = [not c.move_is_done for c in self.ctrl]
            view[_SEQ] += 1
            poses = [w.flange_pose(b) for b in range(n_arms)]
            w.step()
            scheduled = anchor_wall + (k - anchor_tick) * dt
            stamp_s = k * dt if cfg.sim_stamps else wall_epoch + scheduled
            self._publish(q, qd, tau, poses, stamp_s, k % cfg.status_every == 0)
            self.tick = k + 1
            if self.pub_clock is not None and self.tick % cfg.clock_every == 0:
                self.clock_msg.clock = stamp_msg(self.tick * dt)
                self.pub_clock.publish(self.clock_msg)
            deadline = anchor_wall + (self.tick - anchor_tick) * dt
            delay = deadline - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            elif delay < -cfg.max_lag:
                anchor_wall, anchor_tick = time.monotonic(), self.tick

    def _publish(self, q, qd, tau, poses, stamp_s: float, status: bool) -> None:
        stamp = stamp_msg(stamp_s)
        for b, (index, columns) in enumerate(self.js_slices):
            self.js_values[index][:, columns] = q[b], qd[b], tau[b]
        for js, values, publisher in zip(self.js_msgs, self.js_values, self.pub_js):
            fill_joint_state(js, stamp, *values)
            publisher.publish(js)
        for b, ps in enumerate(self.pose_msgs):
            if self.pub_pose[b] is not None:
                fill_pose(ps, stamp, *poses[b])
                self.pub_pose[b].publish(ps)
            if status and self.pub_done[b] is not None:
                self.done_msg.data = self.ctrl[b].move_is_done
                self.pub_done[b].publish(self.done_msg)

    def close(self) -> None:
        try:
            self.node.destroy_node()
            rclpy.try_shutdown(context=self.context)
        finally:
            self.model.close()
            self.world.close()
