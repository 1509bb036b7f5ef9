"""The ``driver_adapter`` node: the cell's per-arm interface over a real WAM driver (docs/design.md §9.4).

Serves, per arm in ``/<arm>/wam``, what the sim bridge serves natively, so the learner, the
recorder, replay and the virtual teacher run unchanged on real arms:
  joint_states      sensor_msgs/JointState  the driver's, renamed wam_j1..wam_j7 (its stamps kept)
  pose              geometry_msgs/PoseStamped  the driver's flange pose, where it publishes one
  move_is_done      std_msgs/Bool  false while a trajectory is streamed or forwarded (status_rate)
  joint_trajectory  trajectory_msgs/JointTrajectory  validated (docs/design.md §11), then streamed as
                    the driver's real-time set-points at stream_rate (the WAM drivers) or sent as a
                    goal of the arm's joint_trajectory_controller's follow_joint_trajectory action
                    (ros2_control; its result ends the motion); an empty trajectory stops.
                    Publishers must offer a liveliness lease of at most command_lease: when one is
                    lost (the commanding node died), the motion stops.
  joint_move (wam_learning_msgs/srv/MoveToJoints), go_home (std_srvs/Trigger),
  hold_joint_pos (std_srvs/SetBool, false = free drive), gravity_comp (std_srvs/SetBool)
                    through the driver's services (ros2_control: a slow trajectory, and the
                    controller switched off for free drive).
The 500 Hz traffic (the relayed states, the set-point stream) runs on the ``driver_adapter_streams``
node, on a single-threaded executor of its own (wam_cell_description.ros.node_main.streams_node).
Streaming also stops when the driver's joint_states are silent for state_timeout (the node's clock:
sim time on the sim; or, for a relay that ran behind, when two states' stamps are further apart):
the WAM drivers then hold after their own command timeout; a ros2_control controller's goal is
canceled (it holds). Rejections go to ``/driver_adapter/rejections`` as well as the log.
"""

from __future__ import annotations

import functools
import sys
import threading
import time
from dataclasses import dataclass, field
from functools import partial

import numpy as np
from action_msgs.msg import GoalStatus
from geometry_msgs.msg import PoseStamped
from rclpy.action.client import ClientGoalHandle
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, String
from std_srvs.srv import SetBool, Trigger
from trajectory_msgs.msg import JointTrajectory

from wam_cell_description import driver_interface as driver
from wam_cell_description.collision import DEFAULT_CLEARANCE, first_contact
from wam_cell_description.kinematics import ARMS, HOME_IN_LIMITS, JOINT_NAMES, VELOCITY_LIMITS
from wam_cell_description.log_limits import RateLimitedLog
from wam_cell_description.motion import min_jerk_duration, sampled_min_jerk_move
from wam_cell_description.request_limits import RequestRefused
from wam_cell_description.ros.actions import OrderedActionClient
from wam_cell_description.ros.conversions import (
    interface_class,
    renamed_joint_state,
    trajectory_fields,
    trajectory_msg,
)
from wam_cell_description.ros.node_main import bounded_subscription, draining_subscription, run_node, streams_node
from wam_cell_description.ros.parameters import (
    COMMAND_LIMITS,
    MESSAGE_LIMITS,
    RequestLimits,
    checked_command,
    declare,
    declare_cell,
)
from wam_cell_description.ros.qos import command_qos
from wam_cell_description.ros.qos import state_qos as cell_state_qos
from wam_cell_description.trajectory_validation import (
    TrajectoryRejected,
    checked_joint_positions,
    validate_trajectory,
)
from wam_learning_msgs.srv import MoveToJoints

from .streaming import SetPointStream, stamp_gap, state_is_fresh

REJECTION_QOS = QoSProfile(
    depth=50,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
    history=HistoryPolicy.KEEP_LAST,
)
DRIVER_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
MOVE_DT = 0.01  # s between the points of a ros2_control joint move
COLLISION_DT = 0.02  # s between the samples of a motion checked against the collision model
STREAM_GAP = 0.05  # s beyond a WAM driver's command timeout before its joint move or home is called
# A ros2_control joint move starts where the arm stands: still to STANDING_TOLERANCE rad over
# STANDING_TIME s (steady clock), waited for at most STANDING_TIMEOUT s after its motion was stopped.
STANDING_TOLERANCE, STANDING_TIME, STANDING_TIMEOUT = 2e-3, 0.1, 3.0
RELAY_TAKE_LIMIT = 100  # states relayed per callback at most, so the stream's ticks are not held up


def _guarded(callback):
    """No exception leaves a callback: logged while the node runs, ignored once it shuts down.

    Shutting down includes destroy_node(): the streams thread stops after it, and a timer of the
    streams node may still use an entity of this node meanwhile.
    """

    @functools.wraps(callback)
    def run(self, *args):
        try:
            return callback(self, *args)
        except Exception as exc:  # noqa: BLE001
            if self.context.ok() and not self.closing:
                self.get_logger().error(f'{callback.__name__.strip("_")}: {type(exc).__name__}: {exc}')

    return run


@dataclass
class _Arm:
    name: str
    driver_joints: tuple
    lock: threading.Lock = field(default_factory=threading.Lock)
    measured: np.ndarray | None = None
    last_state: float | None = None  # node clock (s) of the latest state relayed
    last_stamp: float = 0.0  # the driver's stamp (s) of the latest state
    stream: SetPointStream | None = None
    started: float = 0.0  # node clock (s) of the stream's start
    last_set_point: float | None = None  # node clock (s) of the latest set-point sent
    goal: object | None = None  # ros2_control: the goal sent (its future until answered, then its handle)


class DriverAdapterNode(Node):
    """The cell's interface over Barrett's wam_node, WAM-ROS2 or a ros2_control cell."""

    def __init__(self) -> None:
        super().__init__('driver_adapter')
        self.closing = False
        p = partial(declare, self)
        self.spec = driver.driver_spec(
            str(p('driver_interface', 'barrett_wam_node', f'the driver: {", ".join(driver.DRIVERS)}'))
        )
        arm_names = list(p('arms', list(ARMS), 'arms in the cell (left, right or both)'))
        namespaces = list(
            p(
                'driver_namespaces',
                [driver.DEFAULT_DRIVER_NAMESPACES[a] for a in arm_names if a in driver.DEFAULT_DRIVER_NAMESPACES],
                "each arm's driver namespace (the WAM drivers; ros2_control names are the cell's)",
            )
        )
        if not arm_names or any(a not in ARMS for a in arm_names) or len(namespaces) != len(arm_names):
            raise ValueError(f'arms must be some of {ARMS}, with one driver namespace each')
        self.namespaces = dict(zip(arm_names, namespaces))
        self.stream_period = 1.0 / float(
            p(
                'stream_rate',
                self.spec.rate_hz,
                'set-points per second streamed to a WAM driver (Hz)',
                low=1.0,
                high=2000.0,
            )
        )
        self.state_timeout = float(
            p(
                'state_timeout',
                0.5,
                "silence of the driver's joint_states (s, node clock) that stops a motion",
                low=0.01,
                high=60.0,
            )
        )
        self.start_tolerance = float(
            p(
                'start_tolerance',
                0.05,
                "largest gap (rad) of a trajectory's first point from the measured pose",
                low=0.0,
                high=1.0,
            )
        )
        self.end_hold = float(
            p('end_hold', 0.2, 'the last point is streamed this long after the end (s)', low=0.0, high=10.0)
        )
        self.move_speed = float(
            p(
                'move_speed_fraction',
                0.1,
                'ros2_control joint_move/go_home peak speed, fraction of the limits',
                low=0.01,
                high=1.0,
            )
        )
        lease = float(
            p(
                'command_lease',
                8.0,
                'liveliness lease (s) a joint_trajectory publisher must offer; lost = stop',
                low=0.05,
                high=60.0,
            )
        )
        self.service_timeout = float(
            p('service_timeout', 60.0, "longest wait for a driver service's reply (s)", low=0.1, high=3600.0)
        )
        status_rate = float(p('status_rate', 50.0, 'move_is_done publish rate (Hz)', low=1.0, high=1000.0))
        self.cell = declare_cell(self)
        self.clearance = float(
            p(
                'collision_clearance',
                DEFAULT_CLEARANCE,
                'a motion bringing a link closer (m) to the table, or to the other arm while it stands, is refused',
                low=0.0,
                high=0.5,
            )
        )
        self.limits = RequestLimits(self, {**COMMAND_LIMITS, **MESSAGE_LIMITS})
        self.arms = {arm: _Arm(arm, self.spec.arm_joint_names(arm)) for arm in arm_names}
        self._drivers_group = ReentrantCallbackGroup()
        self.pub_reject = self.create_publisher(String, '/driver_adapter/rejections', REJECTION_QOS)
        # Per arm, a flood of commands logs a few lines a second; every rejection is on the topic.
        self._limited_log = RateLimitedLog()
        self.streams = streams_node(self)
        self._serve_states()
        self._serve_commands(lease)
        self._serve_services()
        # Every timer is on the streams node: each call of a timer of the multi-threaded node costs a
        # wait set over all of its entities, on the same interpreter as the 500 Hz relay (design §9.5).
        # The watchdog is on the node's clock: on sim time a stopped simulation moves no arm.
        # The stream's timer runs while an arm streams (a WAM driver's motion); it is reset under
        # _streaming when a stream starts, and canceled under it once no arm streams.
        self._streaming = threading.Lock()
        self._stream_timer = self.streams.create_timer(self.stream_period, self._stream_tick)
        self._stream_timer.cancel()
        self.streams.create_timer(1.0 / status_rate, self._publish_status)
        self.streams.create_timer(0.05, self._watchdog)
        self.get_logger().info(
            f'driver_adapter: {self.spec.name} for {", ".join(self.arms)} '
            f'({", ".join(self._resolve(a, self.spec.command) for a in self.arms)})'
        )

    def destroy_node(self) -> None:
        self.closing = True
        super().destroy_node()

    # --- names -----------------------------------------------------------------------------

    def _resolve(self, arm: str, name: str) -> str:
        return self.spec.resolve(arm, name, self.namespaces)

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    # --- states ----------------------------------------------------------------------------

    def _serve_states(self) -> None:
        # STATE_HISTORY seconds of states queue on each side: a relay held up that long loses none.
        state_qos = cell_state_qos(self.spec.rate_hz)
        self.pub_states = {
            arm: self.streams.create_publisher(JointState, driver.topic(arm, driver.JOINT_STATES), state_qos)
            for arm in self.arms
        }
        by_topic: dict[str, list[str]] = {}
        for arm in self.arms:
            by_topic.setdefault(self._resolve(arm, self.spec.joint_states), []).append(arm)
        for topic, arms in by_topic.items():
            relay = partial(self._on_driver_state, arms)
            draining_subscription(self.streams, JointState, topic, relay, state_qos, RELAY_TAKE_LIMIT)
        if self.spec.pose is not None:
            for arm in self.arms:
                publisher = self.streams.create_publisher(PoseStamped, driver.topic(arm, driver.POSE), state_qos)
                # Relayed as they came (serialized): nothing in a pose is renamed. The backlog too, as
                # the states' callbacks take theirs: one pose a cycle would fall behind them.
                draining_subscription(
                    self.streams,
                    PoseStamped,
                    self._resolve(arm, self.spec.pose),
                    publisher.publish,
                    state_qos,
                    RELAY_TAKE_LIMIT,
                    raw=True,
                )

    @_guarded
    def _on_driver_state(self, arms: list[str], msg: JointState) -> None:
        now, stamp = self._now(), msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
        for name in arms:
            arm = self.arms[name]
            try:
                relayed = renamed_joint_state(msg, arm.driver_joints, JOINT_NAMES)
            except ValueError:
                continue  # not this arm's joints
            with arm.lock:
                arm.measured = np.asarray(relayed.position, float)
                arm.last_state = now
                gap = stamp_gap(arm.last_stamp, stamp)
                arm.last_stamp = stamp
            self.pub_states[name].publish(relayed)
            if gap > self.state_timeout:
                # A silence the watchdog could not see: this relay was behind it (docs/design.md §9.4).
                self._stop(
                    name,
                    f"joint_states silent for {gap:.2f} s of the driver's time "
                    f'(not sent or lost; more than {self.state_timeout:g} s)',
                )

    # --- commands --------------------------------------------------------------------------

    def _serve_commands(self, lease: float) -> None:
        qos = command_qos(lease)
        group = MutuallyExclusiveCallbackGroup()  # an arm's commands in the order sent
        self.pub_driver, self.action_clients = {}, {}
        for arm in self.arms:
            bounded_subscription(
                self,
                JointTrajectory,
                driver.topic(arm, driver.JOINT_TRAJECTORY),
                lambda m, arm=arm: self._on_trajectory(arm, m),
                qos,
                self.limits,
                lambda reason, arm=arm: self._reject(arm, reason),
                callback_group=group,
                event_callbacks=SubscriptionEventCallbacks(
                    liveliness=lambda info, arm=arm: self._on_liveliness(arm, info)
                ),
            )
            if self.spec.trajectory_action is not None:
                action, action_type = self.spec.trajectory_action
                self.action_type = interface_class(action_type)
                self.action_clients[arm] = OrderedActionClient(
                    self, self.action_type, action.format(arm=arm), callback_group=ReentrantCallbackGroup()
                )
            else:
                self.pub_driver[arm] = self.create_publisher(
                    interface_class(self.spec.command_type), self._resolve(arm, self.spec.command), DRIVER_QOS
                )
        self.pub_status = {
            arm: self.create_publisher(Bool, driver.topic(arm, driver.MOVE_IS_DONE), 10) for arm in self.arms
        }

    def _reject(self, arm: str, reason: str) -> None:
        if (line := self._limited_log(arm, f'{arm}: trajectory rejected: {reason}')) is not None:
            self.get_logger().error(line)
        self.pub_reject.publish(String(data=f'{arm}: {reason}'))
        self._stop(arm, 'a command was rejected')

    def _on_trajectory(self, name: str, msg: JointTrajectory) -> None:
        arm = self.arms[name]
        try:
            if len(msg.points) == 0:
                self._stop(name, 'an empty trajectory (stop) arrived')
                return
            checked_command(msg, self.limits, 'joint_trajectory')
            with arm.lock:
                measured, fresh = arm.measured, state_is_fresh(arm.last_state, self._now(), self.state_timeout)
            if not fresh:
                raise RequestRefused(f'no joint_states from the {self.spec.name} driver for {self.state_timeout:g} s')
            names, times, pos, vel, acc = trajectory_fields(msg)
            traj = validate_trajectory(names, times, pos, vel, acc, measured, start_tolerance=self.start_tolerance)
            self._check_clear(name, traj.times, traj.positions)
            self._check_driver_listens(name)
        except (TrajectoryRejected, RequestRefused, ValueError) as exc:
            self._reject(name, str(exc))
            return
        except Exception as exc:  # noqa: BLE001
            self._reject(name, f'{type(exc).__name__}: {exc}')
            return
        if self.action_clients:
            self._forward(name, traj.times, traj.positions, traj.velocities, traj.accelerations)
        else:
            with self._streaming:
                with arm.lock:
                    arm.stream = SetPointStream(traj, measured, self.end_hold)
                    arm.started = self._now()
                self._stream_timer.reset()
            # The WAM drivers take the first command after a pause only as the start of streaming.
            self._publish_set_point(name, measured)
        accepted = f'{name}: {len(traj.times)} points over {traj.times[-1]:.3g} s to {self.spec.name}'
        if (line := self._limited_log(name, accepted)) is not None:
            self.get_logger().info(line)

    def _check_clear(self, name: str, times: np.ndarray, positions: np.ndarray) -> None:
        """RequestRefused when the arm's motion comes within the clearance of the table or the standing other arm.

        The other arm counts only while it stands: a moving arm's plan is not known here (the learner
        checks both arms' plans together before it sends them).
        """
        grid = np.arange(0.0, float(times[-1]) + COLLISION_DT, COLLISION_DT) if len(times) > 1 else np.zeros(1)
        path = np.column_stack([np.interp(grid, times, positions[:, j]) for j in range(7)])
        motions = {name: path[None]}
        for other, arm in self.arms.items():
            if other == name:
                continue
            with arm.lock:
                standing = arm.stream is None and arm.goal is None and arm.measured is not None
                if standing:
                    motions[other] = np.broadcast_to(arm.measured, path.shape)[None]
        (contact,) = first_contact(motions, self.cell, COLLISION_DT, self.clearance)
        if contact is not None:
            raise RequestRefused(f'the motion would collide: {contact.describe()}')

    def _check_driver_listens(self, name: str) -> None:
        """RequestRefused while the driver does not take the arm's commands (a command would be lost)."""
        if self.action_clients:
            client = self.action_clients[name]
            if not client.server_is_ready():
                raise RequestRefused(f'the {self.spec.name} driver does not serve {self._action_name(name)}')
            return
        publisher = self.pub_driver[name]
        if publisher.get_subscription_count() == 0:
            raise RequestRefused(f'the {self.spec.name} driver does not subscribe to {publisher.topic_name}')

    def _action_name(self, name: str) -> str:
        return self.spec.trajectory_action[0].format(arm=name)

    def _forward(self, name: str, times, positions, velocities=None, accelerations=None) -> None:
        """A trajectory to the arm's joint_trajectory_controller, in its joint names, as a goal of its action."""
        arm = self.arms[name]
        client = self.action_clients[name]
        goal = self.action_type.Goal(
            trajectory=trajectory_msg(arm.driver_joints, times, positions, velocities, accelerations)
        )
        with arm.lock:
            future = arm.goal = client.send_goal_async(goal)
        future.add_done_callback(lambda answered: self._on_goal_answer(name, answered))

    @_guarded
    def _on_goal_answer(self, name: str, future) -> None:
        arm = self.arms[name]
        handle: ClientGoalHandle = future.result()
        with arm.lock:
            current = arm.goal is future
            if current:
                arm.goal = handle if handle.accepted else None
        if not handle.accepted:
            if current:
                self._reject(name, f'{self._action_name(name)} rejected the goal')
            return
        if not current:  # stopped while the goal was on its way
            handle.cancel_goal_async()
            return
        handle.get_result_async().add_done_callback(lambda done: self._on_goal_result(name, handle, done))

    @_guarded
    def _on_goal_result(self, name: str, handle: ClientGoalHandle, future) -> None:
        arm = self.arms[name]
        with arm.lock:
            current = arm.goal is handle
            if current:
                arm.goal = None
        answer = future.result()
        if answer.status not in (GoalStatus.STATUS_SUCCEEDED, GoalStatus.STATUS_CANCELED) and current:
            reason = f'error {answer.result.error_code}: {answer.result.error_string}'
            self.get_logger().error(f'{name}: the controller ended the trajectory: {reason}')
            self.pub_reject.publish(String(data=f'{name}: {reason}'))

    def _publish_set_point(self, name: str, q: np.ndarray) -> None:
        command = self.pub_driver[name].msg_type()
        if hasattr(command, 'joint_states'):  # Barrett's RTJointPositions
            command.header.stamp = self.get_clock().now().to_msg()
            command.joint_states = [float(x) for x in q]
        else:  # WAM-ROS2's RTJointPos (float32)
            command.joints = [float(x) for x in q]
        command.rate_limits = [float(x) for x in VELOCITY_LIMITS]
        self.pub_driver[name].publish(command)
        with self.arms[name].lock:
            self.arms[name].last_set_point = self._now()

    @_guarded
    def _stream_tick(self) -> None:
        now = self._now()
        for name, arm in self.arms.items():
            with arm.lock:
                stream = arm.stream
                if stream is None:
                    continue
                fresh = state_is_fresh(arm.last_state, now, self.state_timeout)
                t = now - arm.started
                if fresh and stream.finished(t):
                    arm.stream = None
                    continue
            if not fresh:
                self._stop(name, f'joint_states silent for more than {self.state_timeout:g} s')
                continue
            self._publish_set_point(name, stream.at(t))
        with self._streaming:
            if all(arm.stream is None for arm in self.arms.values()):
                self._stream_timer.cancel()

    @_guarded
    def _watchdog(self) -> None:
        now = self._now()
        for name, arm in self.arms.items():
            with arm.lock:
                moving = arm.stream is not None or arm.goal is not None
                fresh = state_is_fresh(arm.last_state, now, self.state_timeout)
            if moving and not fresh:
                self._stop(name, f'joint_states silent for more than {self.state_timeout:g} s')

    @_guarded
    def _on_liveliness(self, name: str, info) -> None:
        if info.alive_count_change < 0:
            self._stop(name, 'a node commanding the arm lost its liveliness (it died or hangs)')

    def _stop(self, name: str, why: str) -> None:
        """Stop the arm's motion: no more set-points (the driver holds); a controller's goal is canceled."""
        arm = self.arms[name]
        with arm.lock:
            goal, was_moving = arm.goal, arm.stream is not None or arm.goal is not None
            arm.stream, arm.goal = None, None
        # A goal still on its way is canceled when its answer comes (_on_goal_answer).
        if isinstance(goal, ClientGoalHandle):
            goal.cancel_goal_async()
        if was_moving:
            self.get_logger().warning(f'{name}: motion stopped: {why}; the driver holds')

    @_guarded
    def _publish_status(self) -> None:
        for name, arm in self.arms.items():
            with arm.lock:
                done = arm.stream is None and arm.goal is None
            self.pub_status[name].publish(Bool(data=done))

    # --- services --------------------------------------------------------------------------

    def _serve_services(self) -> None:
        group = ReentrantCallbackGroup()  # a reply waits for the driver's, on another thread
        self._driver_clients = {}
        for arm in self.arms:
            for role, (name, type_name) in self.spec.services.items():
                self._driver_clients[arm, role] = self.create_client(
                    interface_class(type_name), self._resolve(arm, name), callback_group=self._drivers_group
                )
            for name, srv_type, handler in (
                (driver.JOINT_MOVE, MoveToJoints, self._joint_move),
                (driver.GO_HOME, Trigger, self._go_home),
                (driver.HOLD_JOINT_POS, SetBool, self._hold),
                (driver.GRAVITY_COMP, SetBool, self._gravity_comp),
            ):
                self.create_service(
                    srv_type,
                    driver.topic(arm, name),
                    lambda rq, rs, arm=arm, h=handler: self._answer(h, arm, rq, rs),
                    callback_group=group,
                )

    def _answer(self, handler, arm: str, request, response):
        try:
            success, message = handler(arm, request, response)
        except Exception as exc:  # noqa: BLE001 - no exception leaves a callback
            success, message = False, f'{type(exc).__name__}: {exc}'
        response.success, response.message = bool(success), message
        if success:  # one call site per severity: rclpy refuses a call site whose severity changes
            self.get_logger().info(f'{arm}: {message}')
        else:
            self.get_logger().error(f'{arm}: {message}')
        return response

    def _call(self, arm: str, role: str, request) -> object:
        """The driver's reply to ``request`` on its ``role`` service; RuntimeError when it does not answer."""
        client = self._driver_clients[arm, role]
        if not client.wait_for_service(timeout_sec=min(self.service_timeout, 5.0)):
            raise RuntimeError(f'{client.srv_name} is not available')
        done = threading.Event()
        future = client.call_async(request)
        future.add_done_callback(lambda _: done.set())
        if not done.wait(self.service_timeout):
            future.cancel()
            raise RuntimeError(f'{client.srv_name} did not answer within {self.service_timeout:g} s')
        return future.result()

    def _request(self, arm: str, role: str, **fields):
        client = self._driver_clients[arm, role]
        return client.srv_type.Request(**fields)

    def _streaming_over(self, arm: str) -> None:
        """Wait until a WAM driver has left streaming: its command timeout since the last set-point.

        A set-point still on its way when the driver's joint move starts would take the arm back into
        streaming, and the move would end where that stream times out.
        """
        with self.arms[arm].lock:
            last = self.arms[arm].last_set_point
        if last is None or self.spec.command_timeout is None:
            return
        end = last + self.spec.command_timeout + STREAM_GAP
        deadline = time.monotonic() + 10.0 * (self.spec.command_timeout + STREAM_GAP)
        while self._now() < end and time.monotonic() < deadline and self.context.ok():
            time.sleep(0.01)

    def _standing_pose(self, arm: str) -> np.ndarray:
        """The arm's measured pose once it stands, or after STANDING_TIMEOUT the latest one.

        A canceled goal leaves the arm braking, and the controller refuses a trajectory whose first
        point is not where the arm is when the goal arrives (docs/design.md §11).
        """
        window: list[tuple[float, np.ndarray]] = []
        deadline = time.monotonic() + STANDING_TIMEOUT
        while True:
            now = time.monotonic()
            with self.arms[arm].lock:
                window.append((now, self.arms[arm].measured))
            window = [(t, q) for t, q in window if t >= now - STANDING_TIME]
            still = np.all(np.ptp(np.array([q for _, q in window]), axis=0) < STANDING_TOLERANCE)
            if (still and now - window[0][0] >= 0.9 * STANDING_TIME) or now > deadline or not self.context.ok():
                return window[-1][1]
            time.sleep(0.01)

    def _move(self, arm: str, target: np.ndarray, what: str) -> tuple[bool, str]:
        """Move an arm to joint positions through the driver's joint move (ros2_control: a slow trajectory)."""
        with self.arms[arm].lock:
            start = self.arms[arm].measured
        if start is None:
            return False, f'no joint_states from the {self.spec.name} driver yet'
        # The drivers move in a straight line in joint space: its geometry does not depend on the timing.
        line = np.linspace(0.0, 1.0, 51)[:, None]
        try:
            self._check_clear(arm, line[:, 0], start + line * (target - start))
        except RequestRefused as exc:
            return False, f'{what} refused: {exc}'
        self._stop(arm, what)
        self._streaming_over(arm)
        if self.spec.controller is not None:
            try:
                self._check_driver_listens(arm)
            except RequestRefused as exc:
                return False, f'{what} refused: {exc}'
            start = self._standing_pose(arm)
            duration = min_jerk_duration(start, target, self.move_speed)
            q, qd = sampled_min_jerk_move(start, target, duration, MOVE_DT)
            self._forward(arm, np.linspace(0.0, duration, len(q)), q, qd)
            return True, f'{what} in {duration:.2f} s through the arm controller'
        role = 'go_home' if what == 'moving home' else 'joint_move'
        if role == 'go_home':
            reply = self._call(arm, role, self._request(arm, role))
        elif 'joint_state' in self._driver_clients[arm, role].srv_type.Request.get_fields_and_field_types():
            reply = self._call(
                arm,
                role,
                self._request(
                    arm, role, joint_state=JointState(name=list(self.arms[arm].driver_joints), position=list(target))
                ),
            )
        else:
            reply = self._call(arm, role, self._request(arm, role, joints=[float(x) for x in target]))
        accepted = getattr(reply, 'response', getattr(reply, 'success', True))
        return bool(accepted), f'{what}: {self._driver_clients[arm, role].srv_name} ' + (
            'accepted' if accepted else 'refused'
        )

    def _joint_move(self, arm: str, request, response) -> tuple[bool, str]:
        try:
            target = checked_joint_positions(request.positions)
        except ValueError as exc:
            return False, f'joint_move refused: {exc}'
        return self._move(arm, target, 'moving to joint positions')

    def _go_home(self, arm: str, request, response) -> tuple[bool, str]:
        return self._move(arm, HOME_IN_LIMITS, 'moving home')

    def _hold(self, arm: str, request, response) -> tuple[bool, str]:
        self._stop(arm, 'hold_joint_pos')
        if self.spec.controller is not None:
            controller = self.spec.controller.format(arm=arm)
            key = 'activate_controllers' if request.data else 'deactivate_controllers'
            reply = self._call(
                arm,
                'switch_controller',
                self._request(arm, 'switch_controller', **{key: [controller], 'strictness': 2}),
            )
            what = f'{controller} ' + ('activated (holding)' if request.data else 'deactivated (free drive)')
            return bool(reply.ok), what if reply.ok else f'switching {controller} refused'
        fields = self._driver_clients[arm, 'hold'].srv_type.Request.get_fields_and_field_types()
        reply = self._call(
            arm, 'hold', self._request(arm, 'hold', **{'data' if 'data' in fields else 'hold': bool(request.data)})
        )
        return bool(getattr(reply, 'success', True)), 'holding' if request.data else 'free drive'

    def _gravity_comp(self, arm: str, request, response) -> tuple[bool, str]:
        if self.spec.controller is not None:
            return False, 'the ros2_control cell has no gravity switch (its hardware always compensates)'
        fields = self._driver_clients[arm, 'gravity_comp'].srv_type.Request.get_fields_and_field_types()
        key = 'data' if 'data' in fields else 'gravity'
        reply = self._call(arm, 'gravity_comp', self._request(arm, 'gravity_comp', **{key: bool(request.data)}))
        return bool(getattr(reply, 'success', True)), f'gravity compensation {"on" if request.data else "off"}'


def main(args=None) -> int:
    """Run the adapter (wam_cell_description.ros.node_main.run_node): SIGINT and SIGTERM exit 0."""
    return run_node(DriverAdapterNode, args)


if __name__ == '__main__':
    sys.exit(main())
