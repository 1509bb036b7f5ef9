"""The ``sim_bridge`` node: two WAMs in PyBullet behind the WAM driver interface (docs/design.md §9.1, 9.2).

Per arm, in namespace ``<ns>`` (default ``/left/wam`` and ``/right/wam``):
  joint_states  sensor_msgs/JointState  wam_j1..wam_j7, position, velocity, effort (commanded torque)
  pose          geometry_msgs/PoseStamped  flange pose in the world (= left base) frame
  move_is_done  std_msgs/Bool          false while a trajectory or go_home runs (published at status_rate)
  joint_trajectory  trajectory_msgs/JointTrajectory  command; validated (docs/design.md §11), rejections logged
  teacher_path      nav_msgs/Path  a teaching hand's path (virtual teacher): flange targets in the
                    world frame with sim-time stamps; every control tick the physics pulls the
                    flange toward the path at that tick's sim time with a hand's spring-damper
                    (teacher_stiffness, teacher_damping), holding the first point before the
                    path starts, putting the arm in free drive at its first stamp and letting go
                    after its last; an empty path lets go
  teacher_wrench    geometry_msgs/WrenchStamped  world-frame force on the flange (an external push),
                    applied for teacher_force_timeout s of sim time after each message
  go_home (std_srvs/Trigger), hold_joint_pos (std_srvs/SetBool, false = free drive),
  gravity_comp (std_srvs/SetBool)
With ``driver_interface`` set to one of the real drivers (barrett_wam_node, wam_ros2,
geodude_ros2_control), the arms are served by that driver's names, types, rates, timeouts and
service replies instead (driver_emulation.py, docs/drivers.md), each WAM arm in its
``driver_namespaces`` entry; the teaching hand's topics stay in ``/<arm>/wam``.
Node-wide: ``/sim_bridge/execute_rollouts`` (wam_learning_msgs/srv/ExecuteRollouts), rejection
reasons on ``/sim_bridge/rejections`` (std_msgs/String "<arm>: <reason>", reliable, transient
local, depth 50: refused commands and dropped teacher paths and wrenches) and ``/clock`` (at
clock_rate) when use_sim_clock is true.

QoS: joint_states and pose are reliable, keep-last with 4 s of history (so a reliable reader
that was descheduled for a while still gets its repairs; a reader on default QoS matches), the
command topics reliable depth 10; teacher_path reliable depth 1; teacher_wrench is best effort
depth 1 (only the newest force matters); /clock is best effort depth 1 like Gazebo's. The command
topics and the wrench are taken on the ``sim_bridge_streams`` node, one callback at a time in the
order sent (wam_cell_description.ros.node_main.streams_node); services on the node's own threads.
Commands, paths and wrenches are taken serialized: one over ``max_message_bytes`` is refused before
it is converted (docs/design.md §11).

The physics + publish loop runs in a process of its own (physics_process.py): ticks on a fixed
grid, stamped with the tick's sim time, paced on wall deadlines; batch rollouts run in a worker
process with its own physics world, so neither they nor the service callbacks slow the live loop.
"""

from __future__ import annotations

import sys
import threading
from functools import partial

import numpy as np
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Path
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String
from std_srvs.srv import SetBool, Trigger
from trajectory_msgs.msg import JointTrajectory

from wam_cell_description import driver_interface as driver
from wam_cell_description import kinematics as kin
from wam_cell_description.log_limits import RateLimitedLog
from wam_cell_description.motion import min_jerk_move
from wam_cell_description.request_limits import RequestRefused
from wam_cell_description.ros.conversions import path_arrays, trajectory_fields
from wam_cell_description.ros.node_main import bounded_subscription, run_node, streams_node
from wam_cell_description.ros.parameters import (
    MESSAGE_LIMITS,
    RequestLimits,
    checked_command,
    declare,
    declare_cell,
)
from wam_cell_description.trajectory_validation import TrajectoryRejected, checked_joint_positions, validate_trajectory
from wam_learning_msgs.srv import MoveToJoints

from .core.controller import build_reference
from .core.rollouts import RolloutEngine, RolloutWorker
from .core.teacher import clipped_force
from .core.world import ARMS, CellWorld, default_start
from .driver_emulation import DriverEmulation
from .physics_process import HandPath, LoopConfig, PhysicsLoop
from .rollout_service import ROLLOUT_LIMITS, RolloutService

STATE_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
LATEST_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT, history=HistoryPolicy.KEEP_LAST)
# A hand path is sent once and must not be lost to a late match.
PATH_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
REJECTION_QOS = QoSProfile(
    depth=50,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
    history=HistoryPolicy.KEEP_LAST,
)
WORKSPACE_RADIUS = 3.0  # m around the world origin: a hand target outside is no hand
BRIDGE_LIMITS = {
    **ROLLOUT_LIMITS,
    **MESSAGE_LIMITS,
    'max_path_poses': (100_000, 'poses of one teacher_path'),
    'max_path_seconds': (120, 'duration of one teacher_path (s); it is sampled every tick'),
}


def checked_path(msg: Path, limits: RequestLimits) -> tuple[np.ndarray, np.ndarray]:
    """Sim-time stamps (N,) and positions (N, 3) of a hand path; ValueError when it is unusable."""
    n = len(msg.poses)
    limits.check('max_path_poses', n, 'teacher_path poses')
    times, points = path_arrays(msg)
    if not np.all(np.isfinite(points)):
        raise ValueError('non-finite position')
    if np.any(np.linalg.norm(points, axis=1) > WORKSPACE_RADIUS):
        raise ValueError(f'a target is more than {WORKSPACE_RADIUS} m from the world origin')
    if n > 1 and np.any(np.diff(times) <= 0):
        raise ValueError('stamps not strictly increasing')
    if n > 1:
        limits.check('max_path_seconds', times[-1] - times[0], 'teacher_path duration (s)')
    return times, points


class SimBridgeNode(Node):
    """PyBullet two-WAM cell serving the per-arm driver interface."""

    def __init__(self) -> None:
        super().__init__('sim_bridge')
        p = partial(declare, self)
        self.arm_names = list(p('arms', list(ARMS), 'arms in the cell (left, right or both)'))
        interface = str(
            p('driver_interface', driver.NATIVE, f'the interface served: {", ".join(driver.DRIVER_INTERFACES)}')
        )
        self.driver = None if interface == driver.NATIVE else driver.driver_spec(interface)
        driver_namespaces = list(
            p(
                'driver_namespaces',
                [driver.DEFAULT_DRIVER_NAMESPACES[a] for a in self.arm_names],
                "each arm's namespace of a real driver's per-arm names (driver_interface not native)",
            )
        )
        namespaces = list(
            p('namespaces', [driver.namespace(a) for a in self.arm_names], 'driver namespace of each arm')
        )
        self.rate = float(
            p('publish_rate', 500.0, 'control and joint_states/pose publish rate (Hz)', low=10.0, high=2000.0)
        )
        physics_rate = float(
            p('physics_rate', 1000.0, 'physics step rate (Hz), >= publish_rate', low=10.0, high=10000.0)
        )
        self.use_sim_clock = bool(p('use_sim_clock', True, 'stamp with simulation time and publish /clock'))
        clock_rate = float(
            p('clock_rate', 100.0, '/clock publish rate (Hz), at most publish_rate', low=1.0, high=2000.0)
        )
        gui = bool(p('gui', False, 'open the PyBullet GUI'))
        cell = declare_cell(self)
        initial = [
            float(x)
            for x in p('initial_positions', default_start().tolist(), 'start joint positions (rad): 7, or 7 per arm')
        ]
        self.start_tolerance = float(
            p(
                'start_tolerance',
                0.05,
                'largest joint gap between measured pose and first trajectory point (rad)',
                low=0.0,
                high=1.0,
            )
        )
        self.home_speed = float(
            p(
                'home_speed_fraction',
                0.5,
                'go_home peak joint speed as a fraction of the velocity limits',
                low=0.01,
                high=1.0,
            )
        )
        status_rate = float(p('status_rate', 50.0, 'move_is_done publish rate (Hz)', low=1.0, high=2000.0))
        force_timeout = float(
            p(
                'teacher_force_timeout',
                0.1,
                'a teacher wrench is applied this long after its message (s, sim time)',
                low=0.001,
                high=10.0,
            )
        )
        self.max_force = float(
            p('teacher_max_force', 100.0, 'teacher force norm is clipped to this (N)', low=0.0, high=2000.0)
        )
        hand_stiffness = float(
            p('teacher_stiffness', 1000.0, 'teaching hand spring toward teacher_path (N/m)', low=0.0, high=1e5)
        )
        hand_damping = float(
            p('teacher_damping', 40.0, 'teaching hand damper toward the path velocity (N s/m)', low=0.0, high=1e4)
        )
        max_lag = float(
            p('max_lag', 0.05, 'a loop further behind its wall schedule re-anchors it (s)', low=0.002, high=10.0)
        )
        priority = int(
            p('realtime_priority', 0, 'SCHED_FIFO priority of the physics loop (1-99); 0: normal', low=0, high=99)
        )
        self.rollout_timeout = float(
            p('rollout_timeout', 600.0, 'longest wait for one execute_rollouts batch (s)', low=1.0, high=86400.0)
        )
        self.limits = RequestLimits(self, BRIDGE_LIMITS)
        use_worker = bool(
            p('rollout_worker_process', True, 'run batch rollouts in a child process (false: in this process)')
        )
        if len(namespaces) != len(self.arm_names) or len(driver_namespaces) != len(self.arm_names):
            raise ValueError('need one namespace and one driver namespace per arm')
        if self.rate <= 0 or physics_rate < self.rate:
            raise ValueError('need 0 < publish_rate <= physics_rate')
        if not 0 < clock_rate <= self.rate or not 0 < status_rate <= self.rate:
            raise ValueError('clock_rate and status_rate must be in (0, publish_rate]')
        if not 0 <= priority <= 99 or not max_lag > 0:
            raise ValueError('realtime_priority must be in [0, 99] and max_lag positive')
        substeps = max(1, int(round(physics_rate / self.rate)))
        if len(initial) == 7:
            initial *= len(self.arm_names)
        if len(initial) != 7 * len(self.arm_names):
            raise ValueError('initial_positions needs 7 values, or 7 per arm')
        q0 = np.asarray(initial, float).reshape(len(self.arm_names), 7)
        world_kwargs = dict(cell=cell, arms=tuple(self.arm_names), time_step=1.0 / physics_rate, substeps=substeps)
        # Planning model: a single-arm world (the dynamics of an upright base do not depend on
        # where it stands) for the feed-forward of commanded trajectories.
        self._model = CellWorld(arms=('left',), floor=False, time_step=1.0 / physics_rate, substeps=substeps)
        self.dt = self._model.control_period
        self._model_lock = threading.Lock()
        self._gravity_comp = [True] * len(self.arm_names)
        self._closing = False  # set when the node shuts down: a batch cut short then is no error
        ns_list = ['/' + ns.strip('/') for ns in namespaces]
        self.driver_namespaces = dict(zip(self.arm_names, driver_namespaces))
        self._loop = PhysicsLoop(
            LoopConfig(
                world_kwargs=dict(world_kwargs, gui=gui),
                initial_positions=q0,
                topics=self._state_topics(ns_list),
                clock_topic=self.resolve_topic_name('/clock') if self.use_sim_clock else None,
                clock_every=max(1, int(round(self.rate / clock_rate))),
                status_every=max(1, int(round(self.rate / status_rate))),
                sim_stamps=self.use_sim_clock,
                hand_stiffness=hand_stiffness,
                hand_damping=hand_damping,
                max_force=self.max_force,
                force_ticks=max(1, int(round(force_timeout / self.dt))),
                max_lag=max_lag,
                realtime_priority=priority,
                joint_names=tuple(
                    kin.JOINT_NAMES if self.driver is None else self.driver.arm_joint_names(arm)
                    for arm in self.arm_names
                ),
            )
        )
        try:
            self._serve(ns_list, world_kwargs, use_worker)
        except BaseException:  # e.g. a shutdown during start-up: never leave the physics process behind
            self._loop.close()
            raise
        served = 'the cell interface' if self.driver is None else f'the {self.driver.name} interface'
        self.get_logger().info(
            f'sim_bridge: arms {self.arm_names} ({served}), {self.rate:g} Hz loop ({self._loop.scheduling}), '
            f'physics {physics_rate:g} Hz, sim clock {f"{clock_rate:g} Hz" if self.use_sim_clock else "off"}'
        )

    def _state_topics(self, ns_list: list[str]) -> dict[str, list[str | None]]:
        """Per kind (joint_states, pose, move_is_done), each arm's resolved topic or None."""
        resolve = self.resolve_topic_name
        if self.driver is None:
            kinds = (driver.JOINT_STATES, driver.POSE, driver.MOVE_IS_DONE)
            return {kind: [resolve(f'{ns}/{kind}') for ns in ns_list] for kind in kinds}
        names = {
            driver.JOINT_STATES: self.driver.joint_states,
            driver.POSE: self.driver.pose,
            driver.MOVE_IS_DONE: self.driver.status,
        }
        return {
            kind: [
                None if name is None else resolve(self.driver.resolve(arm, name, self.driver_namespaces))
                for arm in self.arm_names
            ]
            for kind, name in names.items()
        }

    def _serve(self, ns_list: list[str], world_kwargs: dict, use_worker: bool) -> None:
        """The node's side: rollout worker, subscriptions, services."""
        self._rollouts = RolloutWorker(**world_kwargs) if use_worker else RolloutEngine(**world_kwargs)
        self.exit_code: int | None = None

        cbg = ReentrantCallbackGroup()
        # Commands and the teaching hand's wrench, at up to 500 Hz each, on a single-threaded executor of
        # their own (wam_cell_description.ros.node_main): taken in the order sent, and not late.
        self.streams = streams_node(self)
        if self.driver is not None:
            self._emulation = DriverEmulation(self, self.streams, self.driver, self.driver_namespaces, cbg)
        for b, ns in enumerate(ns_list):
            if self.driver is None:
                self._serve_native_arm(b, ns, cbg)
            bounded_subscription(
                self.streams,
                WrenchStamped,
                f'{ns}/{driver.TEACHER_WRENCH}',
                lambda m, b=b: self._on_wrench(b, m),
                LATEST_QOS,
                self.limits,
                lambda reason, b=b: self._drop_teaching_input(b, f'teacher wrench dropped: {reason}'),
            )
            bounded_subscription(
                self,
                Path,
                f'{ns}/{driver.TEACHER_PATH}',
                lambda m, b=b: self._on_hand_path(b, m),
                PATH_QOS,
                self.limits,
                lambda reason, b=b: self._drop_teaching_input(b, f'teacher path dropped: {reason}'),
                callback_group=cbg,
            )
        self.pub_reject = self.create_publisher(String, '/sim_bridge/rejections', REJECTION_QOS)
        # Per arm, a flood of commands logs a few lines a second; every rejection is on the topic.
        self._limited_log = RateLimitedLog()
        # An arm a rollout does not command holds the live arm's pose.
        self._rollout_service = RolloutService(
            self,
            '/sim_bridge/execute_rollouts',
            self._rollouts,
            self.limits,
            self.arm_names,
            self.dt,
            self.rollout_timeout,
            lambda: {arm: self.measured(b) for b, arm in enumerate(self.arm_names)},
            lambda: self._closing,
            cbg,
        )
        self.create_timer(0.5, self._watch_loop, callback_group=cbg)

    def _serve_native_arm(self, b: int, ns: str, cbg) -> None:
        """The cell's own interface of one arm (driver_interface native)."""
        bounded_subscription(
            self.streams,
            JointTrajectory,
            f'{ns}/{driver.JOINT_TRAJECTORY}',
            lambda m, b=b: self._on_trajectory(b, m),
            STATE_QOS,
            self.limits,
            lambda reason, b=b: self._reject(b, reason),
        )
        self.create_service(
            Trigger, f'{ns}/{driver.GO_HOME}', lambda rq, rs, b=b: self._go_home(b, rs), callback_group=cbg
        )
        self.create_service(
            SetBool, f'{ns}/{driver.HOLD_JOINT_POS}', lambda rq, rs, b=b: self._hold(b, rq, rs), callback_group=cbg
        )
        self.create_service(
            SetBool,
            f'{ns}/{driver.GRAVITY_COMP}',
            lambda rq, rs, b=b: self._gravity_comp_srv(b, rq, rs),
            callback_group=cbg,
        )
        self.create_service(
            MoveToJoints,
            f'{ns}/{driver.JOINT_MOVE}',
            lambda rq, rs, b=b: self._joint_move(b, rq, rs),
            callback_group=cbg,
        )

    def _watch_loop(self) -> None:
        if self.exit_code is None and not self._loop.alive():
            self.get_logger().error(f'the physics process ended ({self._loop.exit_description()}); sim_bridge stops')
            self.exit_code = 1

    # --- model -------------------------------------------------------------------------------

    def _dynamics(self, q, qd, qdd):
        with self._model_lock:
            return self._model.inverse_dynamics(0, q, qd, qdd)

    def _gravity(self, q):
        with self._model_lock:
            return self._model.gravity(0, q)

    def measured(self, b: int) -> np.ndarray:
        """Arm b's joint positions at the latest physics tick."""
        return self._loop.positions()[b]

    def _track(self, b: int, traj, q_now: np.ndarray) -> None:
        gravity = None if self._gravity_comp[b] else self._gravity
        self._loop.send('track', b, build_reference(traj, q_now, self.dt, self._dynamics, gravity))

    # --- commands ----------------------------------------------------------------------------

    def _reject(self, b: int, reason: str, hold: bool = True) -> None:
        """Log and publish a rejected command; the arm holds unless ``hold`` is false (it is not this driver's)."""
        arm = self.arm_names[b]
        if (line := self._limited_log(arm, f'{arm}: trajectory rejected: {reason}')) is not None:
            self.get_logger().error(line)
        self.pub_reject.publish(String(data=f'{arm}: {reason}'))
        if hold:
            self._loop.send('hold', b)

    def track_command(self, b: int, msg: JointTrajectory, expected_names=tuple(kin.JOINT_NAMES)):
        """Validate one trajectory command (docs/design.md §11) and track it; TrajectoryRejected or RequestRefused."""
        checked_command(msg, self.limits, 'joint_trajectory')
        names, times, pos, vel, acc = trajectory_fields(msg)
        q_now = self.measured(b)
        traj = validate_trajectory(
            names, times, pos, vel, acc, q_now, expected_names=expected_names, start_tolerance=self.start_tolerance
        )
        self._track(b, traj, q_now)
        arm = self.arm_names[b]
        if (
            line := self._limited_log(arm, f'{arm}: tracking {len(times)} points over {traj.times[-1]:.3g} s')
        ) is not None:
            self.get_logger().info(line)
        return traj

    def _on_trajectory(self, b: int, msg: JointTrajectory, expected_names=tuple(kin.JOINT_NAMES)) -> None:
        try:
            self.track_command(b, msg, expected_names)
        except (TrajectoryRejected, RequestRefused) as exc:
            self._reject(b, str(exc))
        except Exception as exc:
            self._reject(b, f'{type(exc).__name__}: {exc}')

    # --- what every driver does (the emulations of driver_emulation.py use these too) ----------

    def move_to(self, b: int, target: np.ndarray) -> float:
        """A min-jerk move of arm b to ``target`` at home_speed_fraction; its duration (s)."""
        q_now = self.measured(b)
        move = min_jerk_move(q_now, target, self.home_speed)
        self._track(b, move, q_now)
        return float(move.times[-1])

    def hold(self, b: int) -> None:
        self._loop.send('hold', b)

    def free(self, b: int) -> str:
        """Free drive (Barrett idle); what it is, for a reply."""
        self._loop.send('free', b)
        return 'free drive (gravity compensated)' if self._gravity_comp[b] else 'free drive'

    def set_gravity_comp(self, b: int, on: bool) -> None:
        self._gravity_comp[b] = bool(on)
        self._loop.send('gravity_comp', b, bool(on))

    def stream(self, b: int, target: np.ndarray, rate_limits: np.ndarray | None) -> None:
        """A streamed set-point of the emulated driver (rate limits in rad/s)."""
        spec = self.driver
        ticks = None if spec.command_timeout is None else max(1, int(round(spec.command_timeout / self.dt)))
        per_tick = None if rate_limits is None else np.asarray(rate_limits, float) * self.dt
        self._loop.send('stream', b, np.asarray(target, float), per_tick, ticks, spec.first_command_executed)

    def moving(self, b: int) -> bool:
        return bool(self._loop.moving()[b])

    def _on_hand_path(self, b: int, msg: Path) -> None:
        try:
            times, points = checked_path(msg, self.limits)
            self._loop.send('hand_path', b, HandPath(times, points, self.dt) if len(times) else None)
        except ValueError as exc:
            self._drop_teaching_input(b, f'teacher path dropped: {exc}')

    def _drop_teaching_input(self, b: int, reason: str) -> None:
        """Log and publish a refused teaching-hand message; the arm keeps what it was doing."""
        arm = self.arm_names[b]
        self.get_logger().warn(f'{arm}: {reason}')
        self.pub_reject.publish(String(data=f'{arm}: {reason}'))

    def _on_wrench(self, b: int, msg: WrenchStamped) -> None:
        f = np.array([msg.wrench.force.x, msg.wrench.force.y, msg.wrench.force.z], float)
        if not np.all(np.isfinite(f)):
            self._drop_teaching_input(b, 'non-finite teacher wrench dropped')
            return
        self._loop.send('wrench', b, clipped_force(f, self.max_force))

    def _go_home(self, b: int, response):
        try:
            response.message = f'moving home in {self.move_to(b, default_start()):.2f} s'
            response.success = True
        except Exception as exc:
            response.success, response.message = False, f'{type(exc).__name__}: {exc}'
        return response

    def _joint_move(self, b: int, request, response):
        try:
            target = checked_joint_positions(request.positions)
            response.duration = self.move_to(b, target)
            response.success, response.message = True, f'moving in {response.duration:.2f} s'
        except ValueError as exc:
            response.success, response.message = False, str(exc)
        except Exception as exc:
            response.success, response.message = False, f'{type(exc).__name__}: {exc}'
        return response

    def _hold(self, b: int, request, response):
        try:
            if request.data:
                self.hold(b)
                response.message = 'holding the measured joint positions'
            else:
                response.message = self.free(b)
            response.success = True
        except Exception as exc:
            response.success, response.message = False, f'{type(exc).__name__}: {exc}'
        return response

    def _gravity_comp_srv(self, b: int, request, response):
        try:
            self.set_gravity_comp(b, request.data)
            response.success = True
            response.message = f'gravity compensation {"on" if request.data else "off"}'
        except Exception as exc:
            response.success, response.message = False, f'{type(exc).__name__}: {exc}'
        return response

    # --- shutdown ----------------------------------------------------------------------------

    def destroy_node(self) -> None:
        self._closing = True
        self._loop.close()
        self._rollouts.close()
        self._model.close()
        super().destroy_node()


def main(args=None) -> int:
    """Run the bridge (wam_cell_description.ros.node_main.run_node): SIGINT and SIGTERM exit 0."""
    return run_node(SimBridgeNode, args, finished=lambda node: node.exit_code is not None)


if __name__ == '__main__':
    sys.exit(main())
