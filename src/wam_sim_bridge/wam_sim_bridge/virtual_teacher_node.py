"""The ``virtual_teacher`` node: a scripted kinesthetic demonstration on the sim cell (SPEC 1, 13).

Sequence (each wait bounded, failure = error log and exit code 1):
 1. wait for both arms' joint_states;
 2. move both arms to the path start (left by IK, right by the exact joint mirror) with a slow
    joint_trajectory from the measured pose, and wait until they are there;
 3. put the arms in free drive itself (``hold_joint_pos`` false);
 4. guide both flanges along the scripted path (core.teacher.MirrorPath: a two-hand motion
    mirror-symmetric about the cell plane x = l1 / 2): the hands' current targets go out on
    ``<ns>/teacher_target`` (geometry_msgs/PointStamped, world frame) at target_rate, and the
    bridge pulls each flange toward its target with a hand's spring-damper (its
    teacher_stiffness, teacher_damping), as a person's hands would;
 5. after the path: stop pushing, ``hold_joint_pos`` true when hold_at_end (default), log the
    path error and exit 0.
"""

from __future__ import annotations

import sys
import threading
import time

import numpy as np
from geometry_msgs.msg import PointStamped
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.executors import MultiThreadedExecutor
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_srvs.srv import SetBool
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
from wam_dmp_node.core import kinematics as kin
from wam_dmp_node.node_main import run_node

from .core.controller import interpolate, min_jerk_move
from .core.teacher import MirrorPath, start_configurations
from .sim_bridge_node import STATE_QOS, _duration

ARMS = ("left", "right")


class VirtualTeacherNode(Node):
    """Moves the sim arms like a person doing a two-hand kinesthetic demonstration."""

    def __init__(self) -> None:
        super().__init__("virtual_teacher")
        p = self._param
        namespaces = list(p("namespaces", [f"/{a}/wam" for a in ARMS], "driver namespaces of the left and right arm"))
        cell = kin.Cell(
            l1=float(p("cell_l1", 0.985, "right base x in the left base frame (m), SPEC 3.2")),
            l2=float(p("cell_l2", 0.0, "right base y in the left base frame (m)")),
            l3=float(p("cell_l3", 0.0, "right base z in the left base frame (m)")),
            theta=float(p("cell_theta", 0.0, "right base rotation about z (rad)")),
        )
        self.path = MirrorPath(
            left_start=np.array(p("left_start", [0.2, 0.5, 0.05], "left hand path start, world frame (m)"), float),
            left_end=np.array(p("left_end", [0.36, 0.6, 0.3], "left hand path end, world frame (m)"), float),
            arc_height=float(p("arc_height", 0.12, "height of the vertical arc over the straight line (m)")),
            duration=float(p("duration", 6.0, "time to guide the hands along the path (s)")),
            cell=cell,
        )
        self.seed = np.array(p(
            "ik_seed", [1.2, 0.6, 0.0, 1.8, 0.0, 0.4, 0.0], "left arm IK seed and rest pose for the path start (rad)"
        ), float)
        target_rate = float(p("target_rate", 200.0, "rate of the hand targets sent while guiding (Hz)"))
        self.prepare_speed = float(p(
            "prepare_speed_fraction", 0.3, "peak joint speed of the move to the path start, fraction of the limits"
        ))
        self.settle = float(p("settle_time", 0.5, "keep pulling toward the path end this long after it (s)"))
        self.hold_at_end = bool(p("hold_at_end", True, "hold the measured pose (hold_joint_pos true) at the end"))
        self.timeout = float(p("timeout", 60.0, "longest wait for both arms' joint_states (s)"))
        self.bases = [cell.base(a) for a in ARMS]
        self._lock = threading.Lock()
        self._q: list[np.ndarray | None] = [None, None]
        self._guide_t0: float | None = None
        self._errors: list[float] = []
        cbg = ReentrantCallbackGroup()
        self.pub_target, self.pub_traj, self.hold_clients = [], [], []
        for b, ns in enumerate(namespaces):
            ns = "/" + ns.strip("/")
            self.create_subscription(
                JointState, f"{ns}/joint_states", lambda m, b=b: self._on_state(b, m),
                # Depth 1: only the newest state matters (for the path error and the start move).
                QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST),
                callback_group=cbg,
            )
            # The bridge pulls each flange toward these targets with the hand's spring-damper.
            self.pub_target.append(self.create_publisher(PointStamped, f"{ns}/teacher_target", STATE_QOS))
            self.pub_traj.append(self.create_publisher(JointTrajectory, f"{ns}/joint_trajectory", STATE_QOS))
            self.hold_clients.append(self.create_client(SetBool, f"{ns}/hold_joint_pos", callback_group=cbg))
        self.create_timer(1.0 / target_rate, self._send_targets, callback_group=cbg)
        self.exit_code: int | None = None
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._script, name="teacher_script", daemon=True)
        self._thread.start()

    def _param(self, name: str, default, description: str):
        return self.declare_parameter(name, default, ParameterDescriptor(description=description)).value

    # --- joint states -> spring forces ---------------------------------------------------

    def _on_state(self, b: int, msg: JointState) -> None:
        try:
            idx = [list(msg.name).index(n) for n in kin.JOINT_NAMES]
            q = np.asarray(msg.position, float)[idx]
        except (ValueError, IndexError):
            return
        with self._lock:
            self._q[b] = q

    def _send_targets(self) -> None:
        """While guiding: where both hands are along the path now, and how far the flanges are from it."""
        with self._lock:
            t0, q = self._guide_t0, list(self._q)
        if t0 is None:
            return
        t = time.monotonic() - t0
        xt, _ = self.path.targets(t)
        stamp = self.get_clock().now().to_msg()
        for b, publisher in enumerate(self.pub_target):
            pt = PointStamped()
            pt.header.stamp, pt.header.frame_id = stamp, "world"
            pt.point.x, pt.point.y, pt.point.z = (float(c) for c in xt[b])
            publisher.publish(pt)
            if t <= self.path.duration and q[b] is not None:
                error = float(np.linalg.norm(kin.flange_positions(q[b], self.bases[b]) - xt[b]))
                with self._lock:
                    self._errors.append(error)

    # --- the script ----------------------------------------------------------------------

    def _wait(self, predicate, timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline and not self._stop.is_set():
            if predicate():
                return True
            time.sleep(0.02)
        return predicate()

    def _set_hold(self, hold: bool) -> None:
        for b, client in enumerate(self.hold_clients):
            if not client.wait_for_service(timeout_sec=10.0):
                raise RuntimeError(f"{ARMS[b]} hold_joint_pos service not available")
            future = client.call_async(SetBool.Request(data=hold))
            if not self._wait(future.done, 10.0) or not future.result().success:
                raise RuntimeError(f"{ARMS[b]} hold_joint_pos({hold}) failed")

    def _move_to(self, q_goal: np.ndarray) -> None:
        """Slow joint moves from the measured poses to q_goal (2, 7), waited for."""
        with self._lock:
            q_now = [q.copy() for q in self._q]
        longest = 0.0
        for b in range(2):
            move = min_jerk_move(q_now[b], q_goal[b], self.prepare_speed)
            t = np.linspace(0.0, move.times[-1], max(2, int(move.times[-1] / 0.02) + 1))
            q, qd, qdd = interpolate(move, t)
            msg = JointTrajectory(joint_names=list(kin.JOINT_NAMES))
            msg.points = [
                JointTrajectoryPoint(
                    positions=q[i].tolist(), velocities=qd[i].tolist(), accelerations=qdd[i].tolist(),
                    time_from_start=_duration(float(ti)),
                )
                for i, ti in enumerate(t)
            ]
            self.pub_traj[b].publish(msg)
            longest = max(longest, float(t[-1]))

        def arrived() -> bool:
            with self._lock:
                return all(np.max(np.abs(self._q[b] - q_goal[b])) < 5e-3 for b in range(2))

        if not self._wait(arrived, longest + 10.0):
            raise RuntimeError("the arms did not reach the path start (trajectory rejected? see sim_bridge log)")

    def _script(self) -> None:
        try:
            if not self._wait(lambda: all(q is not None for q in self._q), self.timeout):
                raise RuntimeError("no joint_states from both arms")
            q_start = start_configurations(self.path, self.seed)
            self.get_logger().info("moving both arms to the path start")
            self._move_to(q_start)
            self._set_hold(False)
            self.get_logger().info(f"free drive: guiding both hands for {self.path.duration:g} s")
            with self._lock:
                self._guide_t0 = time.monotonic()
            self._wait(lambda: False, self.path.duration + self.settle)
            with self._lock:
                self._guide_t0 = None
                errors = np.array(self._errors)
            if self.hold_at_end:
                self._set_hold(True)
            if errors.size:
                self.get_logger().info(
                    f"demonstration done: flange-to-path error mean {errors.mean() * 1e3:.2f} mm, "
                    f"max {errors.max() * 1e3:.2f} mm"
                )
            self.exit_code = 0
        except Exception as exc:
            self.get_logger().error(f"virtual teacher failed: {type(exc).__name__}: {exc}")
            self.exit_code = 1

    def destroy_node(self) -> None:
        self._stop.set()
        self._thread.join(2.0)
        super().destroy_node()


def main(args=None) -> int:
    """Jazzy main() idiom; ends by itself after the demonstration (0), on error (1), SIGINT/SIGTERM (0)."""
    return run_node(VirtualTeacherNode, args, make_executor=lambda: MultiThreadedExecutor(num_threads=3),
                    finished=lambda node: node.exit_code is not None)


if __name__ == "__main__":
    sys.exit(main())
