"""The ``sim_bridge`` node: two WAMs in PyBullet behind the WAM driver interface (SPEC 9.1, 9.2).

Per arm, in namespace ``<ns>`` (default ``/left/wam`` and ``/right/wam``):
  joint_states  sensor_msgs/JointState  wam_j1..wam_j7, position, velocity, effort (commanded torque)
  pose          geometry_msgs/PoseStamped  flange pose in the world (= left base) frame
  move_is_done  std_msgs/Bool          false while a trajectory or go_home runs (published at status_rate)
  joint_trajectory  trajectory_msgs/JointTrajectory  command; validated (SPEC 11), rejections logged
  teacher_target    geometry_msgs/PointStamped  where a teaching hand pulls the flange (virtual
                    teacher): a spring-damper (teacher_stiffness, teacher_damping) toward the target,
                    extrapolated at its velocity, computed every control tick from the simulated
                    flange state, so the hand's impedance is not delayed by the transport
  teacher_wrench    geometry_msgs/WrenchStamped  world-frame force on the flange (an external push);
                    both are applied for teacher_force_timeout s after each message, so a dead
                    teacher lets go
  go_home (std_srvs/Trigger), hold_joint_pos (std_srvs/SetBool, false = free drive),
  gravity_comp (std_srvs/SetBool)
Node-wide: ``/sim_bridge/execute_rollouts`` (wam_learning_msgs/srv/ExecuteRollouts), rejection
reasons on ``/sim_bridge/rejections`` (std_msgs/String "<arm>: <reason>", reliable, transient
local, depth 50) and ``/clock`` when use_sim_clock is true.

QoS: joint_states, pose and the command topics are reliable, keep-last depth 10 (what Barrett's
wam_node and ros2_control publish with, so a recorder or controller on default QoS matches and
a reliable recorder loses nothing); teacher_wrench is best effort depth 1 (only the newest force
matters); /clock is best effort depth 1 like Gazebo's.

The physics + publish loop runs in its own thread on absolute time.monotonic() deadlines (an
rclpy timer of 2 ms gave ~468 Hz here); batch rollouts run in a worker process with its own
physics world, so neither they nor the service callbacks slow the live 500 Hz.
"""

from __future__ import annotations

import gc
import math
import sys
import threading
import time

import numpy as np
from builtin_interfaces.msg import Duration, Time
from geometry_msgs.msg import PointStamped, PoseStamped, WrenchStamped
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, String
from std_srvs.srv import SetBool, Trigger
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
from wam_dmp_node.core import kinematics as kin
from wam_dmp_node.core.trajectory_validation import TrajectoryRejected, validate_trajectory
from wam_dmp_node.node_main import run_node
from wam_learning_msgs.msg import BimanualTrajectory
from wam_learning_msgs.srv import ExecuteRollouts

from .core.controller import ArmController, min_jerk_move
from .core.rollouts import ArmCommand, RolloutEngine, RolloutWorker
from .core.world import ARMS, CellWorld, default_start

STATE_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
LATEST_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT, history=HistoryPolicy.KEEP_LAST)
REJECTION_QOS = QoSProfile(
    depth=50,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
    history=HistoryPolicy.KEEP_LAST,
)


def trajectory_fields(msg: JointTrajectory):
    """(names, times, positions, velocities, accelerations) of a JointTrajectory as plain lists."""
    pts = msg.points
    return (
        list(msg.joint_names),
        [p.time_from_start.sec + p.time_from_start.nanosec * 1e-9 for p in pts],
        [list(p.positions) for p in pts],
        [list(p.velocities) for p in pts],
        [list(p.accelerations) for p in pts],
    )


def _duration(t: float) -> Duration:
    sec = math.floor(t)
    return Duration(sec=int(sec), nanosec=int(round((t - sec) * 1e9)) % 1_000_000_000)


def _stamp(t: float) -> Time:
    sec = math.floor(t)
    return Time(sec=int(sec), nanosec=min(int((t - sec) * 1e9), 999_999_999))


class SimBridgeNode(Node):
    """PyBullet two-WAM cell serving the per-arm driver interface."""

    def __init__(self) -> None:
        super().__init__("sim_bridge")
        p = self._param
        self.arm_names = list(p("arms", list(ARMS), "arms in the cell, names from core.world.ARMS"))
        namespaces = list(p("namespaces", [f"/{a}/wam" for a in self.arm_names], "driver namespace of each arm"))
        self.rate = float(p("publish_rate", 500.0, "control and joint_states/pose publish rate (Hz)"))
        physics_rate = float(p("physics_rate", 1000.0, "physics step rate (Hz), >= publish_rate"))
        self.use_sim_clock = bool(p("use_sim_clock", False, "stamp with simulation time and publish /clock"))
        gui = bool(p("gui", False, "open the PyBullet GUI"))
        cell = kin.Cell(
            l1=float(p("cell_l1", 0.985, "right base x in the left base frame (m), SPEC 3.2")),
            l2=float(p("cell_l2", 0.0, "right base y in the left base frame (m)")),
            l3=float(p("cell_l3", 0.0, "right base z in the left base frame (m)")),
            theta=float(p("cell_theta", 0.0, "right base rotation about z (rad)")),
        )
        initial = [float(x) for x in p(
            "initial_positions", default_start().tolist(), "start joint positions (rad): 7, or 7 per arm"
        )]
        self.start_tolerance = float(p(
            "start_tolerance", 0.05, "largest joint gap between measured pose and first trajectory point (rad)"
        ))
        self.home_speed = float(p(
            "home_speed_fraction", 0.5, "go_home peak joint speed as a fraction of the velocity limits"
        ))
        self.status_rate = float(p("status_rate", 50.0, "move_is_done publish rate (Hz)"))
        self.force_timeout = float(p(
            "teacher_force_timeout", 0.1, "a teacher wrench is applied this long after its message (s)"
        ))
        self.max_force = float(p("teacher_max_force", 300.0, "teacher force norm is clipped to this (N)"))
        self.hand_stiffness = float(p("teacher_stiffness", 1000.0, "teaching hand spring toward teacher_target (N/m)"))
        self.hand_damping = float(p("teacher_damping", 40.0, "teaching hand damper toward the target velocity (N s/m)"))
        self.rollout_timeout = float(p("rollout_timeout", 600.0, "longest wait for one execute_rollouts batch (s)"))
        use_worker = bool(p(
            "rollout_worker_process", True, "run batch rollouts in a child process (false: in this process)"
        ))
        if len(namespaces) != len(self.arm_names) or self.rate <= 0 or physics_rate < self.rate:
            raise ValueError("need one namespace per arm and 0 < publish_rate <= physics_rate")
        substeps = max(1, int(round(physics_rate / self.rate)))
        if len(initial) == 7:
            initial *= len(self.arm_names)
        if len(initial) != 7 * len(self.arm_names):
            raise ValueError("initial_positions needs 7 values, or 7 per arm")
        q0 = np.asarray(initial, float).reshape(len(self.arm_names), 7)
        world_kwargs = dict(cell=cell, arms=tuple(self.arm_names), time_step=1.0 / physics_rate, substeps=substeps)
        self.world = CellWorld(gui=gui, initial_positions=q0, **world_kwargs)
        self.dt = self.world.control_period
        # Planning model: a separate single-arm client (the dynamics of an upright
        # base do not depend on where it stands), so callbacks never touch the live world.
        self._model = CellWorld(arms=("left",), floor=False, time_step=1.0 / physics_rate, substeps=substeps)
        self._model_lock = threading.Lock()
        self.ctrl = [ArmController(self.dt, self._dynamics, self._gravity, q0[b]) for b in range(len(self.arm_names))]
        self._q, self._qd = self.world.states()
        self._tau = np.zeros_like(self._q)
        self._state_lock = threading.Lock()
        self._wrench = [(np.zeros(3), -math.inf) for _ in self.arm_names]
        # Per arm: target position, its velocity, its stamp (s) and when it arrived (monotonic s).
        self._hand = [(np.zeros(3), np.zeros(3), -math.inf, -math.inf) for _ in self.arm_names]
        self._rollouts = RolloutWorker(**world_kwargs) if use_worker else RolloutEngine(**world_kwargs)
        self._rollout_lock = threading.Lock()

        cbg = ReentrantCallbackGroup()
        self._rollout_group = MutuallyExclusiveCallbackGroup()
        self.pub_js, self.pub_pose, self.pub_done = [], [], []
        for b, ns in enumerate(namespaces):
            ns = "/" + ns.strip("/")
            self.pub_js.append(self.create_publisher(JointState, f"{ns}/joint_states", STATE_QOS))
            self.pub_pose.append(self.create_publisher(PoseStamped, f"{ns}/pose", STATE_QOS))
            self.pub_done.append(self.create_publisher(Bool, f"{ns}/move_is_done", STATE_QOS))
            self.create_subscription(
                JointTrajectory, f"{ns}/joint_trajectory", lambda m, b=b: self._on_trajectory(b, m), STATE_QOS,
                callback_group=cbg,
            )
            self.create_subscription(
                WrenchStamped, f"{ns}/teacher_wrench", lambda m, b=b: self._on_wrench(b, m), LATEST_QOS,
                callback_group=cbg,
            )
            self.create_subscription(
                PointStamped, f"{ns}/teacher_target", lambda m, b=b: self._on_hand_target(b, m), LATEST_QOS,
                callback_group=cbg,
            )
            self.create_service(Trigger, f"{ns}/go_home", lambda rq, rs, b=b: self._go_home(b, rs), callback_group=cbg)
            self.create_service(
                SetBool, f"{ns}/hold_joint_pos", lambda rq, rs, b=b: self._hold(b, rq, rs), callback_group=cbg
            )
            self.create_service(
                SetBool, f"{ns}/gravity_comp", lambda rq, rs, b=b: self._gravity_comp(b, rq, rs), callback_group=cbg
            )
        # One message per arm and topic, refilled every tick: publish() has copied it into the
        # middleware when it returns, and no per-tick objects means fewer garbage collections.
        self._js_msgs = [JointState(name=list(kin.JOINT_NAMES)) for _ in namespaces]
        self._pose_msgs = [PoseStamped() for _ in namespaces]
        for ps in self._pose_msgs:
            ps.header.frame_id = "world"
        self.pub_reject = self.create_publisher(String, "/sim_bridge/rejections", REJECTION_QOS)
        self.pub_clock = self.create_publisher(Clock, "/clock", LATEST_QOS) if self.use_sim_clock else None
        self.create_service(
            ExecuteRollouts, "/sim_bridge/execute_rollouts", self._execute_rollouts, callback_group=self._rollout_group
        )
        self._running = True
        self._loop_thread = threading.Thread(target=self._loop, name="sim_bridge_physics", daemon=True)
        self._loop_thread.start()
        self.get_logger().info(
            f"sim_bridge: arms {self.arm_names} in {namespaces}, {self.rate:g} Hz loop, physics "
            f"{physics_rate:g} Hz, sim clock {'on' if self.use_sim_clock else 'off'}"
        )

    def _param(self, name: str, default, description: str):
        return self.declare_parameter(name, default, ParameterDescriptor(description=description)).value

    # --- model -------------------------------------------------------------------------------

    def _dynamics(self, q, qd, qdd):
        with self._model_lock:
            return self._model.inverse_dynamics(0, q, qd, qdd)

    def _gravity(self, q):
        with self._model_lock:
            return self._model.gravity(0, q)

    def measured(self, b: int) -> np.ndarray:
        with self._state_lock:
            return self._q[b].copy()

    # --- live loop ---------------------------------------------------------------------------

    def _loop(self) -> None:
        period = self.dt
        status_every = max(1, int(round(self.rate / self.status_rate)))
        deadline = time.monotonic()
        tick = 0
        w = self.world
        try:
            while self._running:
                q, qd = w.states()
                tau = np.array([c.torque(q[b], qd[b]) for b, c in enumerate(self.ctrl)])
                w.apply_torques(tau)
                now = time.monotonic()
                for b, (force, t_rx) in enumerate(self._wrench):
                    if now - t_rx < self.force_timeout:
                        w.apply_flange_force(b, force)
                for b, (target, target_velocity, _, t_rx) in enumerate(self._hand):
                    if now - t_rx < self.force_timeout:
                        w.apply_flange_force(b, self._hand_force(b, target + target_velocity * (now - t_rx),
                                                                 target_velocity))
                with self._state_lock:
                    self._q, self._qd, self._tau = q, qd, tau
                poses = [w.flange_pose(b) for b in range(len(self.arm_names))]
                sim_t = w.time
                w.step()
                stamp = _stamp(sim_t) if self.use_sim_clock else self.get_clock().now().to_msg()
                self._publish(q, qd, tau, poses, stamp, tick % status_every == 0)
                if self.pub_clock is not None:
                    self.pub_clock.publish(Clock(clock=_stamp(w.time)))
                tick += 1
                deadline += period
                delay = deadline - time.monotonic()
                if delay > 0:
                    time.sleep(delay)
                elif delay < -0.5:
                    # Far behind (machine stalled): resynchronize instead of bursting; shorter
                    # lags (GIL held by a callback) are caught up so the mean rate holds.
                    self.get_logger().warn(f"physics loop {-delay * 1e3:.0f} ms behind; resynchronizing")
                    deadline = time.monotonic()
        except Exception as exc:  # the loop must never die silently
            self.get_logger().fatal(f"physics loop stopped: {type(exc).__name__}: {exc}")

    def _publish(self, q, qd, tau, poses, stamp, status: bool) -> None:
        for b, (js, ps) in enumerate(zip(self._js_msgs, self._pose_msgs)):
            js.header.stamp = stamp
            js.position, js.velocity, js.effort = q[b].tolist(), qd[b].tolist(), tau[b].tolist()
            self.pub_js[b].publish(js)
            ps.header.stamp = stamp
            pos, quat = poses[b]
            p, o = ps.pose.position, ps.pose.orientation
            (p.x, p.y, p.z), (o.x, o.y, o.z, o.w) = pos.tolist(), quat.tolist()
            self.pub_pose[b].publish(ps)
            if status:
                self.pub_done[b].publish(Bool(data=self.ctrl[b].move_is_done))

    # --- commands ----------------------------------------------------------------------------

    def _reject(self, b: int, reason: str) -> None:
        arm = self.arm_names[b]
        self.get_logger().error(f"{arm}: trajectory rejected: {reason}")
        self.pub_reject.publish(String(data=f"{arm}: {reason}"))
        self.ctrl[b].hold(self.measured(b))

    def _on_trajectory(self, b: int, msg: JointTrajectory) -> None:
        try:
            names, times, pos, vel, acc = trajectory_fields(msg)
            q_now = self.measured(b)
            traj = validate_trajectory(
                names, times, pos, vel, acc, q_now, start_tolerance=self.start_tolerance
            )
            self.ctrl[b].track(traj, q_now)
            self.get_logger().info(
                f"{self.arm_names[b]}: tracking {len(times)} points over {traj.times[-1]:.3g} s"
            )
        except TrajectoryRejected as exc:
            self._reject(b, str(exc))
        except Exception as exc:
            self._reject(b, f"{type(exc).__name__}: {exc}")

    def _on_hand_target(self, b: int, msg: PointStamped) -> None:
        x = np.array([msg.point.x, msg.point.y, msg.point.z], float)
        if not np.all(np.isfinite(x)):
            self.get_logger().warn(f"{self.arm_names[b]}: non-finite teacher target dropped")
            return
        stamp = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
        previous, _, previous_stamp, _ = self._hand[b]
        gap = stamp - previous_stamp
        velocity = (x - previous) / gap if 0.0 < gap < 0.1 else np.zeros(3)
        self._hand[b] = (x, velocity, stamp, time.monotonic())

    def _hand_force(self, b: int, target: np.ndarray, target_velocity: np.ndarray) -> np.ndarray:
        """Spring-damper of a teaching hand on the simulated flange, clipped to teacher_max_force."""
        x, v = self.world.flange_motion(b)
        f = self.hand_stiffness * (target - x) + self.hand_damping * (target_velocity - v)
        norm = float(np.linalg.norm(f))
        return f * (self.max_force / norm) if norm > self.max_force else f

    def _on_wrench(self, b: int, msg: WrenchStamped) -> None:
        f = np.array([msg.wrench.force.x, msg.wrench.force.y, msg.wrench.force.z], float)
        if not np.all(np.isfinite(f)):
            self.get_logger().warn(f"{self.arm_names[b]}: non-finite teacher wrench dropped")
            return
        norm = float(np.linalg.norm(f))
        if norm > self.max_force:
            f *= self.max_force / norm
        self._wrench[b] = (f, time.monotonic())

    def _go_home(self, b: int, response):
        try:
            q_now = self.measured(b)
            move = min_jerk_move(q_now, default_start(), self.home_speed)
            self.ctrl[b].track(move, q_now)
            response.success = True
            response.message = f"moving home in {move.times[-1]:.2f} s"
        except Exception as exc:
            response.success, response.message = False, f"{type(exc).__name__}: {exc}"
        return response

    def _hold(self, b: int, request, response):
        try:
            if request.data:
                self.ctrl[b].hold(self.measured(b))
                response.message = "holding the measured joint positions"
            else:
                self.ctrl[b].free()
                response.message = "free drive (gravity compensated)" if self.ctrl[b].gravity_comp else "free drive"
            response.success = True
        except Exception as exc:
            response.success, response.message = False, f"{type(exc).__name__}: {exc}"
        return response

    def _gravity_comp(self, b: int, request, response):
        try:
            self.ctrl[b].set_gravity_comp(request.data, self.measured(b))
            response.success = True
            response.message = f"gravity compensation {'on' if request.data else 'off'}"
        except Exception as exc:
            response.success, response.message = False, f"{type(exc).__name__}: {exc}"
        return response

    # --- batch rollouts ----------------------------------------------------------------------

    def _execute_rollouts(self, request, response):
        try:
            self._fill_rollouts(request, response)
        except Exception as exc:
            response.success = False
            response.message = f"{type(exc).__name__}: {exc}"
            response.measured, response.tracking_rms, response.valid, response.rollout_messages = [], [], [], []
            self.get_logger().error(f"execute_rollouts failed: {response.message}")
        return response

    def _fill_rollouts(self, request, response) -> None:
        if len(request.rollouts) == 0:
            raise ValueError("no rollouts in the request")
        sample_dt = float(request.sample_dt)
        if not math.isfinite(sample_dt) or sample_dt < 0:
            raise ValueError(f"sample_dt must be finite and >= 0, got {sample_dt}")
        batch = []
        for r in request.rollouts:
            rollout = {}
            for arm in ("left", "right"):
                traj = getattr(r, arm)
                if len(traj.points) > 0:  # an arm this cell lacks is rejected by the engine
                    rollout[arm] = ArmCommand(*trajectory_fields(traj))
            batch.append(rollout)
        hold = {arm: self.measured(b) for b, arm in enumerate(self.arm_names)}
        t0 = time.monotonic()
        with self._rollout_lock:
            if isinstance(self._rollouts, RolloutWorker):
                results = self._rollouts.run(batch, sample_dt, hold, timeout=self.rollout_timeout)
            else:
                results = self._rollouts.run(batch, sample_dt, hold)
        for res in results:
            out = BimanualTrajectory()
            if res.valid:
                for arm in self.arm_names:
                    jt = JointTrajectory()
                    jt.joint_names = list(kin.JOINT_NAMES)
                    q, v = res.positions[arm], res.velocities[arm]
                    jt.points = [
                        JointTrajectoryPoint(
                            positions=q[i].tolist(), velocities=v[i].tolist(), time_from_start=_duration(t)
                        )
                        for i, t in enumerate(res.times)
                    ]
                    setattr(out, arm, jt)
            response.measured.append(out)
            response.tracking_rms.append(float(res.tracking_rms) if res.valid else float("nan"))
            response.valid.append(bool(res.valid))
            response.rollout_messages.append(res.message)
        n_ok = sum(r.valid for r in results)
        response.success = True
        response.message = f"{n_ok}/{len(results)} rollouts executed in {time.monotonic() - t0:.2f} s"

    # --- shutdown ----------------------------------------------------------------------------

    def destroy_node(self) -> None:
        self._running = False
        if self._loop_thread.is_alive():
            self._loop_thread.join(2.0)
        self._rollouts.close()
        self._model.close()
        self.world.close()
        super().destroy_node()


def _bridge_with_frozen_heap() -> SimBridgeNode:
    node = SimBridgeNode()
    # The start-up heap (~65k objects: pybullet, scipy, rclpy) never becomes garbage; left in
    # the collector, each full collection walks it with the GIL held, a 40-60 ms stall of
    # the 500 Hz loop, and the objects of every rollout batch bring the next one closer.
    gc.freeze()
    return node


def main(args=None) -> int:
    """Jazzy main() idiom (wam_dmp_node.node_main.run_node): SIGINT and SIGTERM exit 0."""
    # Short GIL slices keep the physics thread on its deadlines while callbacks run.
    sys.setswitchinterval(5e-4)
    return run_node(_bridge_with_frozen_heap, args)


if __name__ == "__main__":
    sys.exit(main())
