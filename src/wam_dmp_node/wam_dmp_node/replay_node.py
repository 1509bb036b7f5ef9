"""The ``replay`` node: plays an MCAP demonstration back (SPEC 9.2, 10).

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
from typing import Dict, List, Optional, Tuple

import numpy as np
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSDurabilityPolicy, QoSProfile, QoSReliabilityPolicy
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from wam_cell_description.kinematics import VELOCITY_LIMITS
from wam_cell_description.trajectory_validation import (DEFAULT_LIMIT_MARGIN, measured_start, slowest,
                                                     time_scale_needed)
from wam_dmp_node.core.mcap_io import load_joint_state_demo, read_info, read_messages
from wam_cell_description.ros.conversions import joint_state_arrays, trajectory_duration, trajectory_msg
from wam_cell_description.ros.node_main import run_node
from wam_dmp_node.recorder_node import message_class
from wam_cell_description import driver_interface as driver

MODES = ('topics', 'trajectory')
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
        p = self.declare_parameter
        self.file = str(p('file', '', ParameterDescriptor(
            description='MCAP file to replay')).value)
        self.rate = float(p('rate', 1.0, ParameterDescriptor(
            description='playback speed factor (2.0 = twice as fast)')).value)
        self.loop = bool(p('loop', False, ParameterDescriptor(
            description='start again at the end instead of exiting')).value)
        remap = p('remap', Parameter.Type.STRING_ARRAY, ParameterDescriptor(
            description="output topic remaps, 'from:=to'")).value or []
        self.start_offset = float(p('start_offset', 0.0, ParameterDescriptor(
            description='skip this many seconds at the start of the recording')).value)
        self.mode = str(p('mode', 'topics', ParameterDescriptor(
            description='topics: republish the recording; trajectory: command the arms'))
            .value)
        topics = p('topics', Parameter.Type.STRING_ARRAY, ParameterDescriptor(
            description='recorded topics to replay (empty = all)')).value or []
        self.wait_for_subscribers = float(p('wait_for_subscribers', 2.0, ParameterDescriptor(
            description='seconds to wait for a subscriber on each output topic')).value)
        self.delay = float(p('delay', 1.0, ParameterDescriptor(
            description='pause after the subscribers appear, before playing (s); lets the '
                        'subscribers finish matching so the first messages are not lost'))
            .value)
        self.queue_depth = int(p('queue_depth', 100, ParameterDescriptor(
            description='publisher history depth')).value)
        self.arms = list(p('arms', ['left', 'right'], ParameterDescriptor(
            description='arms commanded in trajectory mode')).value)
        self.trajectory_dt = float(p('trajectory_dt', 0.02, ParameterDescriptor(
            description='spacing of the trajectory points (s)')).value)
        self.start_move_duration = float(p('start_move_duration', 3.0, ParameterDescriptor(
            description='time to move from the measured pose to the demonstration start (s)'))
            .value)
        self.time_scaling = bool(p('time_scaling', True, ParameterDescriptor(
            description='trajectory mode: slow a demonstration faster than the arm down uniformly '
                        '(false: refuse it)')).value)
        self.limit_margin = float(p('limit_margin', DEFAULT_LIMIT_MARGIN, ParameterDescriptor(
            description='time-scaled motions use at most this fraction of the velocity and '
                        'acceleration limits')).value)

        if not self.file:
            raise ValueError("parameter 'file' is required")
        if not self.rate > 0.0:
            raise ValueError(f'rate must be positive, got {self.rate}')
        if self.start_offset < 0.0:
            raise ValueError(f'start_offset must be >= 0, got {self.start_offset}')
        if self.mode not in MODES:
            raise ValueError(f'mode must be one of {MODES}, got {self.mode!r}')
        if self.delay < 0.0:
            raise ValueError(f'delay must be >= 0, got {self.delay}')
        if not self.trajectory_dt > 0.0:
            raise ValueError(f'trajectory_dt must be positive, got {self.trajectory_dt}')
        if not 0.0 < self.limit_margin <= 1.0:
            raise ValueError(f'limit_margin must be in (0, 1], got {self.limit_margin}')
        self.remap = parse_remap(list(remap))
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
        end = clock.now().nanoseconds + int(seconds * 1e9)
        wall_bound = time.monotonic() + 10.0 * seconds + 5.0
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
                qos.reliability = QoSReliabilityPolicy.get_from_short_key(
                    profiles[0]['reliability'])
                qos.durability = QoSDurabilityPolicy.get_from_short_key(
                    profiles[0]['durability'])
            self._topic_publishers[topic] = self.create_publisher(
                message_class(channel.type_name), self._out(topic), qos)
        index = {t: i for i, t in enumerate(self.topics)}
        self._pub_list = [self._topic_publishers[t] for t in self.topics]
        for m in messages:
            if m.log_time >= first:
                self._play_schedule.append(((m.log_time - first) * 1e-9, index[m.topic], m.data))
        if not self._play_schedule:
            raise ValueError(f'start_offset {self.start_offset} s is past the recording end')
        self.get_logger().info(f'replaying {len(self._play_schedule)} messages of {self.file} at '
                               f'rate {self.rate:g}')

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
                return

    # ------------------------------------------------------------------ trajectory mode
    def _prepare_trajectories(self) -> None:
        self._demos = {}
        self._command_publishers = {}
        self._measured: Dict[str, Optional[np.ndarray]] = {}
        for arm in self.arms:
            topic = driver.topic(arm, driver.JOINT_STATES)
            if topic not in self.info.channels:
                raise ValueError(f'{self.file} has no {topic}')
            t, q, qd, _, names = load_joint_state_demo(self.file, topic)
            keep = t >= self.start_offset
            if keep.sum() < 2:
                raise ValueError(f'fewer than 2 samples of {topic} after start_offset')
            t, q = t[keep] - t[keep][0], q[keep]
            qd = np.gradient(q, t, axis=0) if qd is None else qd[keep]
            idx = subsample_indices(t, self.trajectory_dt * self.rate)
            self._demos[arm] = (t[idx] / self.rate, q[idx], qd[idx] * self.rate, names)
            self._command_publishers[arm] = self.create_publisher(
                JointTrajectory, self._out(driver.topic(arm, driver.JOINT_TRAJECTORY)), 10)
            self._measured[arm] = None
            self.create_subscription(JointState, topic, self._state_callback(arm, names), 10)
        self._scale_to_limits()

    def _scale_to_limits(self) -> None:
        """Demonstrations are time-scaled, rollouts are not: one factor for every arm, so they stay in step."""
        scale = slowest([time_scale_needed(t, q, qd, self.limit_margin, names)
                         for t, q, qd, names in self._demos.values()])
        if scale.factor <= 1.0:
            return
        if not self.time_scaling:
            raise ValueError(scale.refusal())
        for arm, (t, q, qd, names) in self._demos.items():
            self._demos[arm] = (t * scale.factor, q, qd / scale.factor, names)
        self.get_logger().info(f'demonstration time-scaled by {scale.factor:.3f} to stay within the '
                               f'limits: {scale.describe()}')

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
        while not self._stop.is_set():
            deadline = time.monotonic() + self.wait_for_subscribers
            while (any(v is None for v in self._measured.values())
                   and time.monotonic() < deadline and not self._stop.is_set()):
                time.sleep(0.02)
            longest = 0.0
            for arm, pub in self._command_publishers.items():
                measured = self._measured[arm]
                if measured is None:
                    self.get_logger().warning(f'no {arm} joint state; sending the demonstration '
                                              'without a move to start')
                msg = self.trajectory_for(arm, measured)
                longest = max(longest, trajectory_duration(msg))
                pub.publish(msg)
            self.get_logger().info(f'sent the demonstration to {", ".join(self._command_publishers)} '
                                   f'({longest:.2f} s)')
            if not self._wait_clock(longest + 0.5) or not self.loop:
                return
            for arm in self._measured:
                self._measured[arm] = None


def main(args: Optional[List[str]] = None) -> int:
    return run_node(ReplayNode, args, make_executor=SingleThreadedExecutor,
                    finished=lambda node: node.done.is_set())


if __name__ == '__main__':
    sys.exit(main())
