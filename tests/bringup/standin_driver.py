"""A stand-in for real WAM drivers in tests: two arms, no physics, the driver's topic names.

It publishes each arm's JointState at `rate` Hz (on one combined topic when both arms
share it, as a ros2_control joint_state_broadcaster does) and follows every
JointTrajectory it receives exactly, interpolating the points in time (cubic Hermite
with the given velocities), then holds the last point.
"""

import sys
import threading
import time

import numpy as np
import rclpy
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor
from rclpy.node import Node
from scipy.interpolate import CubicHermiteSpline
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

ARMS = ('left', 'right')


class StandInDriver(Node):
    def __init__(self) -> None:
        super().__init__('standin_driver')
        p = lambda name, value: self.declare_parameter(name, value).value  # noqa: E731
        state_topics = dict(zip(ARMS, p('joint_state_topics', ['/joint_states', '/joint_states'])))
        command_topics = dict(
            zip(
                ARMS,
                p(
                    'trajectory_topics',
                    ['/left_arm_controller/joint_trajectory', '/right_arm_controller/joint_trajectory'],
                ),
            )
        )
        self.names = {arm: list(p(f'joint_names_{arm}', [f'{arm}_j{i}' for i in range(1, 8)])) for arm in ARMS}
        self.position = {
            arm: np.array(p(f'initial_{arm}', [0.1, -0.1, 0.1, 0.3, 0.1, 0.1, 0.1]), float) for arm in ARMS
        }
        self.velocity = {arm: np.zeros(7) for arm in ARMS}
        self.rate = float(p('rate', 250.0))
        self.commands = {arm: None for arm in ARMS}
        self.received = {arm: 0 for arm in ARMS}
        self._lock = threading.Lock()
        self.publishers_by_topic = {
            topic: self.create_publisher(JointState, topic, 10) for topic in set(state_topics.values())
        }
        self.state_topics = state_topics
        for arm, topic in command_topics.items():
            self.create_subscription(JointTrajectory, topic, lambda msg, arm=arm: self.on_command(arm, msg), 10)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self.loop, daemon=True)
        self._thread.start()

    def on_command(self, arm: str, msg: JointTrajectory) -> None:
        order = [list(msg.joint_names).index(n) for n in self.names[arm]]
        t = np.array([p.time_from_start.sec + 1e-9 * p.time_from_start.nanosec for p in msg.points])
        q = np.array([p.positions for p in msg.points])[:, order]
        qd = np.array([p.velocities for p in msg.points])[:, order]
        with self._lock:
            start_q = self.position[arm].copy()
            if t[0] > 0:  # the driver starts from where it is, like joint_trajectory_controller
                t, q, qd = np.r_[0.0, t], np.vstack([start_q, q]), np.vstack([np.zeros(7), qd])
            self.commands[arm] = (time.monotonic(), CubicHermiteSpline(t, q, qd, axis=0), t[-1])
            self.received[arm] += 1

    def loop(self) -> None:
        period, next_time = 1.0 / self.rate, time.monotonic()
        while not self._stop.is_set():
            now = time.monotonic()
            with self._lock:
                for arm, command in self.commands.items():
                    if command is not None:
                        start, spline, end = command
                        s = min(now - start, end)
                        self.position[arm], self.velocity[arm] = spline(s), spline(s, 1) if s < end else np.zeros(7)
                        if s >= end:
                            self.commands[arm] = None
                states = {arm: (self.position[arm].copy(), self.velocity[arm].copy()) for arm in ARMS}
            stamp = self.get_clock().now().to_msg()
            for topic, publisher in self.publishers_by_topic.items():
                arms = [arm for arm in ARMS if self.state_topics[arm] == topic]
                msg = JointState()
                msg.header.stamp = stamp
                msg.name = [n for arm in arms for n in self.names[arm]]
                msg.position = np.concatenate([states[arm][0] for arm in arms]).tolist()
                msg.velocity = np.concatenate([states[arm][1] for arm in arms]).tolist()
                msg.effort = [0.0] * (7 * len(arms))
                publisher.publish(msg)
            next_time += period
            self._stop.wait(max(next_time - time.monotonic(), 0.0))

    def destroy_node(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)
        super().destroy_node()


def main() -> int:
    rclpy.init()
    node = StandInDriver()
    executor = MultiThreadedExecutor()
    executor.add_node(node)
    try:
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
