"""The ``replay`` node: plays an MCAP demonstration back (docs/design.md §9.2, 10).

Mode ``topics`` republishes every recorded message (serialized bytes, unchanged) on its topic,
optionally remapped, with the recorded log-time spacing divided by ``rate``; a dedicated thread
publishes against absolute deadlines.  Mode ``trajectory`` turns each arm's recorded
``/<arm>/wam/joint_states`` into one trajectory_msgs/JointTrajectory on
``/<arm>/wam/joint_trajectory`` (subsampled every ``trajectory_dt``, with velocities), preceded
by a ``start_move_duration`` move from the arm's measured pose when it is elsewhere, so that the
arms reproduce the demonstration; a demonstration faster than the arm's velocity or acceleration
limits is slowed down uniformly (``time_scaling``, one factor for all arms) and the factor logged.
The node exits when done unless ``loop`` is set.
"""

from __future__ import annotations

import gc
import sys
import threading
import time
from functools import partial
from typing import Dict, List, Optional, Tuple

import numpy as np
from rclpy.duration import Duration as RclpyDuration
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSDurabilityPolicy, QoSProfile, QoSReliabilityPolicy
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from wam_cell_description import driver_interface as driver
from wam_cell_description.collision import DEFAULT_CLEARANCE, first_contact
from wam_cell_description.kinematics import ARMS, VELOCITY_LIMITS
from wam_cell_description.ros.conversions import joint_state_arrays, trajectory_duration, trajectory_msg
from wam_cell_description.ros.node_main import run_node
from wam_cell_description.ros.parameters import declare, declare_cell, declare_string_list
from wam_cell_description.ros.qos import command_qos
from wam_cell_description.trajectory_validation import DEFAULT_LIMIT_MARGIN, measured_start, slowest, time_scale_needed
from wam_dmp_node.core.files.demo_sources import common_origin, joint_state_samples
from wam_dmp_node.core.files.mcap_reader import read_info, read_messages
from wam_dmp_node.nodes.recorder_node import message_class

MODES = ('topics', 'trajectory')
ACK_TIMEOUT = 5.0  # s: the wait for reliable subscribers to acknowledge the last messages
START_MOVE_SPEED = 0.5  # fraction of the WAM velocity limits for the move to the demonstration's start


def parse_remap(rules: List[str]) -> Dict[str, str]:
    """``['from:=to', ...]`` -> {from: to}."""
    out = {}
    for rule in rules:
        source, sep, target = rule.partition(':=')
        if not sep or not source.strip() or not target.strip():
            raise ValueError(f"remap rule {rule!r} is not 'from:=to'")
        out[source.strip()] = target.strip()
    return out


def subsample_indices(t: np.ndarray, dt: float) -> np.ndarray:
    """Indices of samples at least ``dt`` apart, always keeping the first and the last."""
    keep = [0]
    for i in range(1, t.size - 1):
        if t[i] - t[keep[-1]] >= dt:
            keep.append(i)
    if t.size > 1:
        if t[-1] - t[keep[-1]] < 0.5 * dt and len(keep) > 1:
            keep[-1] = t.size - 1
        else:
            keep.append(t.size - 1)
    return np.asarray(keep)


class ReplayNode(Node):
    """Replays an MCAP recording as topics or as trajectory commands."""

    def __init__(self) -> None:
        super().__init__('replay')
        p = partial(declare, self)
        self.file = str(p('file', '', 'MCAP file to replay'))
        self.rate = float(p('rate', 1.0, 'playback speed factor (2.0 = twice as fast)', low=0.01, high=100.0))
        self.loop = bool(p('loop', False, 'start again at the end instead of exiting'))
        remap = declare_string_list(self, 'remap', None, "output topic remaps, 'from:=to'")
        self.start_offset = float(
            p('start_offset', 0.0, 'skip this many seconds at the start of the recording', low=0.0)
        )
        self.mode = str(p('mode', 'topics', 'topics: republish the recording; trajectory: command the arms'))
        topics = declare_string_list(self, 'topics', None, 'recorded topics to replay (empty = all)')
        self.wait_for_subscribers = float(
            p('wait_for_subscribers', 2.0, 'seconds to wait for a subscriber on each output topic', low=0.0, high=600.0)
        )
        self.delay = float(
            p(
                'delay',
                1.0,
                'pause after the subscribers appear, before playing (s); lets the '
                'subscribers finish matching so the first messages are not lost',
                low=0.0,
                high=600.0,
            )
        )
        self.queue_depth = int(p('queue_depth', 100, 'publisher history depth', low=1, high=100_000))
        self.arms = declare_string_list(self, 'arms', list(ARMS), 'arms commanded in trajectory mode')
        self.trajectory_dt = float(
            p('trajectory_dt', 0.02, 'spacing of the trajectory points (s)', low=0.002, high=1.0)
        )
        self.start_move_duration = float(
            p(
                'start_move_duration',
                3.0,
                'time to move from the measured pose to the demonstration start (s)',
                low=0.0,
                high=600.0,
            )
        )
        self.cell = declare_cell(self)
        self.clearance = float(
            p(
                'collision_clearance',
                DEFAULT_CLEARANCE,
                'trajectory mode: a demonstration bringing two links (or a link and the table) closer (m) is refused',
                low=0.0,
                high=0.5,
            )
        )
        self.time_scaling = bool(
            p(
                'time_scaling',
                True,
                'trajectory mode: slow a demonstration faster than the arm down uniformly (false: refuse it)',
            )
        )
        self.limit_margin = float(
            p(
                'limit_margin',
                DEFAULT_LIMIT_MARGIN,
                'time-scaled motions use at most this fraction of the velocity and acceleration limits',
                low=0.01,
                high=1.0,
            )
        )

        if not self.file:
            raise ValueError("parameter 'file' is required")
        if self.mode not in MODES:
            raise ValueError(f'mode must be one of {MODES}, got {self.mode!r}')
        self.remap = parse_remap(remap)
        self.info = read_info(self.file)
        self.topics = list(topics) or list(self.info.channels)
        unknown = [t for t in self.topics if t not in self.info.channels]
        if unknown:
            raise ValueError(f'{self.file} has no topics {unknown}')

        self.done = threading.Event()
        self.exit_code = 0
        self._stop = threading.Event()
        if self.mode == 'topics':
            self._prepare_topics()
            target = self._play_topics
        else:
            self._prepare_trajectories()
            target = self._play_trajectories
        self._thread = threading.Thread(target=self._run, args=(target,), daemon=True)
        self._thread.start()

    # ------------------------------------------------------------------ common
    def _run(self, target) -> None:
        try:
            target()
        except Exception as err:  # noqa: BLE001 -- report and exit instead of hanging
            if self._stop.is_set() or not self.context.ok():  # shut down mid-replay: no failure
                self.get_logger().info(f'replay stopped before the end ({err!r})')
                return
            self.get_logger().error(f'replay failed: {err!r}')
            self.exit_code = 1
        finally:
            self.done.set()

    def _out(self, topic: str) -> str:
        return self.remap.get(topic, topic)

    def _await_subscribers(self, publishers) -> None:
        deadline = time.monotonic() + self.wait_for_subscribers
        while not self._stop.is_set() and time.monotonic() < deadline:
            if all(pub.get_subscription_count() > 0 for pub in publishers):
                return
            time.sleep(0.02)
        missing = [pub.topic_name for pub in publishers if pub.get_subscription_count() == 0]
        if missing:
            self.get_logger().warning(f'no subscriber yet on {", ".join(missing)}')
        self._sleep_until(time.monotonic() + self.delay)

    def _sleep_until(self, deadline: float) -> bool:
        """Sleep until the monotonic ``deadline``; False when asked to stop."""
        while not self._stop.is_set():
            remaining = deadline - time.monotonic()
            if remaining <= 0.0:
                return True
            time.sleep(min(remaining, 0.05))
        return False

    def _wait_clock(self, seconds: float) -> bool:
        """Wait ``seconds`` on the node's clock (sim time under use_sim_time), bounded in wall time."""
        clock = self.get_clock()
        wall_bound = time.monotonic() + 10.0 * seconds + 5.0
        # Under use_sim_time the clock reads 0 until the first /clock message: no time to count from.
        while clock.now().nanoseconds == 0:
            if self._stop.is_set() or time.monotonic() > wall_bound:
                return False
            time.sleep(0.01)
        end = clock.now().nanoseconds + int(seconds * 1e9)
        while clock.now().nanoseconds < end:
            if self._stop.is_set() or time.monotonic() > wall_bound:
                return False
            time.sleep(0.01)
        return True

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)

    def destroy_node(self) -> None:
        self.stop()
        super().destroy_node()

    # ------------------------------------------------------------------ topics mode
    def _prepare_topics(self) -> None:
        messages = list(read_messages(self.file, topics=self.topics, decode=False))
        if not messages:
            raise ValueError(f'{self.file} holds no messages on {self.topics}')
        messages.sort(key=lambda m: m.log_time)
        first = messages[0].log_time + int(round(self.start_offset * 1e9))
        self._play_schedule: List[Tuple[float, int, bytes]] = []
        self._topic_publishers = {}
        for topic in self.topics:
            channel = self.info.channels[topic]
            profiles = channel.qos_profiles
            qos = QoSProfile(depth=self.queue_depth)
            if profiles:
                qos.reliability = QoSReliabilityPolicy.get_from_short_key(profiles[0]['reliability'])
                qos.durability = QoSDurabilityPolicy.get_from_short_key(profiles[0]['durability'])
            self._topic_publishers[topic] = self.create_publisher(
                message_class(channel.type_name), self._out(topic), qos
            )
        index = {t: i for i, t in enumerate(self.topics)}
        self._pub_list = [self._topic_publishers[t] for t in self.topics]
        for m in messages:
            if m.log_time >= first:
                self._play_schedule.append(((m.log_time - first) * 1e-9, index[m.topic], m.data))
        if not self._play_schedule:
            raise ValueError(f'start_offset {self.start_offset} s is past the recording end')
        self.get_logger().info(f'replaying {len(self._play_schedule)} messages of {self.file} at rate {self.rate:g}')

    def _play_topics(self) -> None:
        self._await_subscribers(self._pub_list)
        # The schedule is long-lived: keep the cyclic collector from pausing playback on it.
        gc.freeze()
        while not self._stop.is_set():
            start = time.monotonic() + 0.01
            for offset, pub_index, data in self._play_schedule:
                if not self._sleep_until(start + offset / self.rate):
                    return
                self._pub_list[pub_index].publish(data)
            if not self.loop:
                self._await_acks(self._pub_list)
                return

    def _await_acks(self, publishers) -> None:
        """Before exiting, give reliable subscribers a bounded time to acknowledge the last messages."""
        for pub in publishers:
            if not pub.wait_for_all_acked(RclpyDuration(seconds=ACK_TIMEOUT)):
                self.get_logger().warning(f'{pub.topic_name}: not every message acknowledged within {ACK_TIMEOUT:g} s')

    # ------------------------------------------------------------------ trajectory mode
    def _prepare_trajectories(self) -> None:
        self._demos = {}
        self._command_publishers = {}
        self._measured: Dict[str, Optional[np.ndarray]] = {}
        raw = {}
        for arm in self.arms:
            topic = driver.topic(arm, driver.JOINT_STATES)
            if topic not in self.info.channels:
                raise ValueError(f'{self.file} has no {topic}')
            raw[arm] = joint_state_samples(self.file, topic)
        # The arms keep their recorded relative timing: one origin, where every arm has samples.
        for arm, (t, q, qd, _, names) in common_origin(raw).items():
            topic = driver.topic(arm, driver.JOINT_STATES)
            keep = t >= self.start_offset
            if keep.sum() < 2:
                raise ValueError(f'fewer than 2 samples of {topic} after start_offset')
            t, q = t[keep] - t[keep][0], q[keep]
            qd = np.gradient(q, t, axis=0) if qd is None else qd[keep]
            idx = subsample_indices(t, self.trajectory_dt * self.rate)
            self._demos[arm] = (t[idx] / self.rate, q[idx], qd[idx] * self.rate, names)
            self._command_publishers[arm] = self.create_publisher(
                JointTrajectory, self._out(driver.topic(arm, driver.JOINT_TRAJECTORY)), command_qos()
            )
            self._measured[arm] = None
            self.create_subscription(JointState, topic, self._state_callback(arm, names), 10)
        self._scale_to_limits()
        self._check_clearance()

    def _check_clearance(self) -> None:
        """The replayed arms, on one time grid, keep the clearance from each other and the table; else refused."""
        end = max(t[-1] for t, *_ in self._demos.values())
        grid = np.arange(0.0, end + 0.5 * self.trajectory_dt, self.trajectory_dt)
        # An arm whose demonstration ended holds its last pose, as the driver does.
        sampled = {
            arm: np.column_stack([np.interp(grid, t, q[:, j]) for j in range(q.shape[1])])[None]
            for arm, (t, q, _, _) in self._demos.items()
        }
        (contact,) = first_contact(sampled, self.cell, self.trajectory_dt, self.clearance)
        if contact is not None:
            raise ValueError(f'the demonstration would collide, not replayed: {contact.describe()}')

    def _scale_to_limits(self) -> None:
        """Demonstrations are time-scaled, rollouts are not: one factor for every arm, so they stay in step."""
        scale = slowest(
            [time_scale_needed(t, q, qd, self.limit_margin, names) for t, q, qd, names in self._demos.values()]
        )
        if scale.factor <= 1.0:
            return
        if not self.time_scaling:
            raise ValueError(scale.refusal())
        for arm, (t, q, qd, names) in self._demos.items():
            self._demos[arm] = (t * scale.factor, q, qd / scale.factor, names)
        self.get_logger().info(
            f'demonstration time-scaled by {scale.factor:.3f} to stay within the limits: {scale.describe()}'
        )

    def _state_callback(self, arm: str, names: List[str]):
        def on_state(msg: JointState) -> None:
            if sorted(msg.name) == sorted(names):
                try:
                    self._measured[arm] = joint_state_arrays(msg, names)[0]
                except ValueError:
                    return

        return on_state

    def trajectory_for(self, arm: str, measured: Optional[np.ndarray]) -> JointTrajectory:
        """The command reproducing ``arm``'s demonstration, from ``measured`` if given."""
        t, q, qd, names = self._demos[arm]
        if measured is not None and np.max(np.abs(measured - q[0])) > 1e-3:
            # Long enough that the cubic move (peak speed 1.5 x mean) stays at half the limits.
            needed = 1.5 * float(np.max(np.abs(q[0] - measured) / (START_MOVE_SPEED * VELOCITY_LIMITS)))
            shift = max(self.start_move_duration, needed)
            t = np.concatenate([[0.0], shift + t])
            q = np.vstack([measured_start(measured), q])
            qd = np.vstack([np.zeros(len(names)), qd])
        # A zero header stamp means "start on receipt" (joint_trajectory_controller).
        return trajectory_msg(names, t, q, qd)

    def _play_trajectories(self) -> None:
        self._await_subscribers(list(self._command_publishers.values()))
        if not self._wait_clock(0.0):  # the clock runs (sim time: /clock arrived) before anything is sent
            return
        while not self._stop.is_set():
            deadline = time.monotonic() + self.wait_for_subscribers
            while (
                any(v is None for v in self._measured.values())
                and time.monotonic() < deadline
                and not self._stop.is_set()
            ):
                time.sleep(0.02)
            longest = 0.0
            for arm, pub in self._command_publishers.items():
                measured = self._measured[arm]
                if measured is None:
                    self.get_logger().warning(
                        f'no {arm} joint state; sending the demonstration without a move to start'
                    )
                msg = self.trajectory_for(arm, measured)
                longest = max(longest, trajectory_duration(msg))
                pub.publish(msg)
            self.get_logger().info(f'sent the demonstration to {", ".join(self._command_publishers)} ({longest:.2f} s)')
            if not self._wait_clock(longest + 0.5) or not self.loop:
                return
            for arm in self._measured:
                self._measured[arm] = None


def main(args: Optional[List[str]] = None) -> int:
    return run_node(ReplayNode, args, make_executor=SingleThreadedExecutor, finished=lambda node: node.done.is_set())


if __name__ == '__main__':
    sys.exit(main())
