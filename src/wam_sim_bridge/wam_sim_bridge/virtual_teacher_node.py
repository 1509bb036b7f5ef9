"""The ``virtual_teacher`` node: a scripted kinesthetic demonstration on the sim cell, on sim time.

Sequence (each wait bounded, failure = error log and exit code 1):
 1. wait for both arms' joint_states and the bridge's /clock (the node always runs on sim time);
 2. move both arms to the path start (left by IK, right by the exact joint mirror) with a slow
    joint_trajectory from the measured pose, and wait until they are there;
 3. send each hand's whole path at once on ``<ns>/teacher_path`` (nav_msgs/Path, world frame):
    the scripted motion (core.teacher.MirrorPath, mirror-symmetric about the cell plane
    x = l1 / 2) sampled at path_rate, stamped in sim time from ``lead_time`` after now, plus
    ``settle_time`` at its end point. The bridge's physics pulls each flange toward the path at
    every tick's sim time with a hand's spring-damper, so the demonstration is a function of
    sim time alone, however busy the machine;
 4. at the path's first tick the bridge puts the arms in free drive: the hands hold them (with
    release_by_service, ``hold_joint_pos`` false puts them in free drive before, through the
    driver's own service as on real arms);
 5. when sim time has passed the path: ``hold_joint_pos`` true when hold_at_end (default), log
    the flange-to-path error and exit 0.
"""

from __future__ import annotations

import math
import sys
import threading
import time
from functools import partial

import numpy as np
from nav_msgs.msg import Path
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_srvs.srv import SetBool
from trajectory_msgs.msg import JointTrajectory

from wam_cell_description import driver_interface as driver
from wam_cell_description import kinematics as kin
from wam_cell_description.kinematics import ARMS
from wam_cell_description.motion import min_jerk_move
from wam_cell_description.ros.conversions import joint_state_arrays, path_msg, trajectory_msg
from wam_cell_description.ros.node_main import run_node
from wam_cell_description.ros.parameters import declare, declare_cell
from wam_cell_description.ros.qos import command_qos
from wam_cell_description.trajectory_validation import measured_start

from .core.controller import interpolate
from .core.teacher import MirrorPath, start_configurations
from .sim_bridge_node import PATH_QOS

ARRIVED = 2e-3  # rad and rad/s: the arms are at the path start, at rest


class VirtualTeacherNode(Node):
    """Moves the sim arms like a person doing a two-hand kinesthetic demonstration."""

    def __init__(self) -> None:
        super().__init__('virtual_teacher')
        # The hand path is stamped in the bridge's simulated time.
        self.set_parameters([Parameter('use_sim_time', Parameter.Type.BOOL, True)])
        p = partial(declare, self)
        namespaces = list(
            p('namespaces', [driver.namespace(a) for a in ARMS], 'driver namespaces of the left and right arm')
        )
        cell = declare_cell(self)
        self.path = MirrorPath(
            left_start=np.array(p('left_start', [0.2, 0.5, 0.05], 'left hand path start, world frame (m)'), float),
            left_end=np.array(p('left_end', [0.36, 0.6, 0.3], 'left hand path end, world frame (m)'), float),
            arc_height=float(
                p('arc_height', 0.12, 'height of the vertical arc over the straight line (m)', low=-1.0, high=1.0)
            ),
            duration=float(
                p('duration', 6.0, 'time to guide the hands along the path (s, sim time)', low=0.1, high=100.0)
            ),
            cell=cell,
        )
        self.seed = np.array(
            p(
                'ik_seed',
                [1.2, 0.6, 0.0, 1.8, 0.0, 0.4, 0.0],
                'left arm IK seed and rest pose for the path start (rad)',
            ),
            float,
        )
        self.path_rate = float(
            p('path_rate', 100.0, 'samples per second of the sent hand path (Hz)', low=1.0, high=1000.0)
        )
        self.lead = float(
            p(
                'lead_time',
                3.0,
                'the path starts this long after it is sent (s, sim time): longer than the lag of this '
                "node's /clock on a loaded machine (1.6 s seen with a demo and a test run on two cores)",
                low=0.01,
                high=60.0,
            )
        )
        self.prepare_speed = float(
            p(
                'prepare_speed_fraction',
                0.3,
                'peak joint speed of the move to the path start, fraction of the limits',
                low=0.01,
                high=1.0,
            )
        )
        self.settle = float(
            p('settle_time', 0.5, 'keep pulling toward the path end this long after it (s)', low=0.0, high=60.0)
        )
        self.hold_at_end = bool(p('hold_at_end', True, 'hold the measured pose (hold_joint_pos true) at the end'))
        self.release_by_service = bool(
            p(
                'release_by_service',
                False,
                'put the arms in free drive by hold_joint_pos false before guiding (as on real arms); '
                'false: the bridge releases them at the path start',
            )
        )
        self.timeout = float(
            p('timeout', 60.0, 'longest wait for joint_states and /clock, and for each step (s)', low=0.1, high=3600.0)
        )
        if not (self.path_rate > 0 and self.lead > 0 and self.settle >= 0 and self.timeout > 0):
            raise ValueError('path_rate, lead_time and timeout must be positive, settle_time >= 0')
        self.bases = [cell.base(a) for a in ARMS]
        self._lock = threading.Lock()
        self._q: list[np.ndarray | None] = [None, None]
        self._qd: list[np.ndarray | None] = [None, None]
        cbg = ReentrantCallbackGroup()
        self.pub_path, self.pub_traj, self.hold_clients = [], [], []
        for b, ns in enumerate(namespaces):
            ns = '/' + ns.strip('/')
            self.create_subscription(
                JointState,
                f'{ns}/{driver.JOINT_STATES}',
                lambda m, b=b: self._on_state(b, m),
                # Depth 1: the newest state (start move, path error) is enough; the recorder keeps all.
                QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST),
                callback_group=cbg,
            )
            self.pub_path.append(self.create_publisher(Path, f'{ns}/{driver.TEACHER_PATH}', PATH_QOS))
            self.pub_traj.append(
                self.create_publisher(JointTrajectory, f'{ns}/{driver.JOINT_TRAJECTORY}', command_qos())
            )
            self.hold_clients.append(self.create_client(SetBool, f'{ns}/{driver.HOLD_JOINT_POS}', callback_group=cbg))
        self.exit_code: int | None = None
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._script, name='teacher_script', daemon=True)
        self._thread.start()

    def _sim_now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    # --- joint states ----------------------------------------------------------------------

    def _on_state(self, b: int, msg: JointState) -> None:
        try:
            q, qd = joint_state_arrays(msg, kin.JOINT_NAMES)
        except ValueError:
            return
        qd = np.zeros(7) if qd is None else qd
        with self._lock:
            self._q[b], self._qd[b] = q, qd

    def path_message(self, b: int, t0: float) -> Path:
        """Arm b's hand path from sim time t0: the scripted motion, then settle_time at its end."""
        n = int(np.ceil((self.path.duration + self.settle) * self.path_rate)) + 1
        t = np.arange(n) / self.path_rate
        targets = self.path.targets(t)[0][:, b]
        return path_msg(t0 + t, targets, 'world')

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
                raise RuntimeError(f'{ARMS[b]} hold_joint_pos service not available')
            future = client.call_async(SetBool.Request(data=hold))
            if not self._wait(future.done, 10.0) or not future.result().success:
                raise RuntimeError(f'{ARMS[b]} hold_joint_pos({hold}) failed')

    def _move_to(self, q_goal: np.ndarray) -> None:
        """Slow joint moves from the measured poses to q_goal (2, 7), waited for."""
        with self._lock:
            q_now = [measured_start(q) for q in self._q]
        longest = 0.0
        for b in range(2):
            move = min_jerk_move(q_now[b], q_goal[b], self.prepare_speed)
            t = np.linspace(0.0, move.times[-1], max(2, int(move.times[-1] / 0.02) + 1))
            q, qd, qdd = interpolate(move, t)
            self.pub_traj[b].publish(trajectory_msg(kin.JOINT_NAMES, t, q, qd, qdd))
            longest = max(longest, float(t[-1]))

        def arrived() -> bool:
            # At rest at the start: a demonstration that begins from a still-moving arm would carry
            # that motion into free drive.
            with self._lock:
                return all(
                    np.max(np.abs(self._q[b] - q_goal[b])) < ARRIVED and np.max(np.abs(self._qd[b])) < ARRIVED
                    for b in range(2)
                )

        if not self._wait(arrived, longest * 10.0 + self.timeout):
            raise RuntimeError('the arms did not reach the path start (trajectory rejected? see sim_bridge log)')

    def _end_errors(self) -> np.ndarray:
        """Distance (m) of each flange from its path's end point."""
        with self._lock:
            q = [q.copy() for q in self._q]
        ends = self.path.targets(self.path.duration)[0]
        return np.array([np.linalg.norm(kin.flange_positions(q[b], self.bases[b]) - ends[b]) for b in range(2)])

    def _script(self) -> None:
        try:
            if not self._wait(lambda: all(q is not None for q in self._q) and self._sim_now() > 0, self.timeout):
                raise RuntimeError('no joint_states from both arms or no /clock')
            # The states come from the bridge's physics process: its command side may be matched later.
            publishers = self.pub_traj + self.pub_path
            if not self._wait(lambda: all(pub.get_subscription_count() > 0 for pub in publishers), self.timeout):
                raise RuntimeError('the bridge does not subscribe to joint_trajectory and teacher_path')
            q_start = start_configurations(self.path, self.seed)
            self.get_logger().info('moving both arms to the path start')
            self._move_to(q_start)
            # On the path's own sample grid (a multiple of the control period): two demonstrations
            # then put the same targets on the same ticks from their start.
            if self.release_by_service:
                self._set_hold(False)
            t0 = math.ceil((self._sim_now() + self.lead) * self.path_rate) / self.path_rate
            end = t0 + self.path.duration + self.settle
            # The hands take hold of the flanges at the path start; the bridge lets the arms go
            # (free drive) at the path's first tick, so no service latency enters the demonstration.
            for b, publisher in enumerate(self.pub_path):
                publisher.publish(self.path_message(b, t0))
            self.get_logger().info(
                f'free drive: guiding both hands for {self.path.duration:g} s from sim time {t0:.3f} s'
            )
            # Sim time may run slower than the wall clock on a busy machine: bound the wait generously.
            if not self._wait(lambda: self._sim_now() >= end, 10.0 * (end - t0 + self.lead) + self.timeout):
                raise RuntimeError('sim time did not reach the end of the path')
            if self.hold_at_end:
                self._set_hold(True)
            errors = self._end_errors()
            self.get_logger().info(
                f'demonstration done: flanges {errors[0] * 1e3:.2f} / {errors[1] * 1e3:.2f} mm from the path end'
            )
            self.exit_code = 0
        except Exception as exc:
            if self._stop.is_set():  # shut down mid-script: no failure of the demonstration
                self.get_logger().info(f'virtual teacher stopped before the end ({exc})')
                return
            self.get_logger().error(f'virtual teacher failed: {type(exc).__name__}: {exc}')
            self.exit_code = 1

    def destroy_node(self) -> None:
        self._stop.set()
        self._thread.join(2.0)
        super().destroy_node()


def main(args=None) -> int:
    """Run the teacher: it ends by itself after the demonstration (0), on error (1), SIGINT/SIGTERM (0)."""
    # One executor thread: the script runs in its own thread and only waits on futures.
    return run_node(
        VirtualTeacherNode, args, make_executor=SingleThreadedExecutor, finished=lambda node: node.exit_code is not None
    )


if __name__ == '__main__':
    sys.exit(main())
