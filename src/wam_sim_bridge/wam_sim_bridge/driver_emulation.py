"""The sim bridge as one of the real WAM drivers (docs/drivers.md): its names, types, timeouts and replies.

The two WAM drivers stream: each arm subscribes to the driver's real-time joint position command
and serves its joint-move, home, gravity and hold services; the set-point follows the commands
(rate-limited where the driver uses the rate limits), the first command after a pause only starts
streaming, and after the driver's command timeout of sim time without a command the arm holds
where it is. The ros2_control cell has a joint_trajectory_controller per arm (its
``joint_trajectory`` topic; an empty trajectory stops and holds) and the controller manager's
switch and list services, and each controller's ``follow_joint_trajectory`` action (a goal is
accepted while the controller is active and its joints are the arm's, aborted with INVALID_GOAL when
the trajectory is refused, by a newer command or by a deactivation, canceled holding where the arm is,
succeeded within the goal tolerance of its last point; no feedback is published); free drive is a
deactivated controller. The command streams and topics are
taken on the bridge's ``sim_bridge_streams`` node (wam_cell_description.ros.node_main.streams_node):
through the bridge's multi-threaded executor they fell behind on a loaded machine, and a set-point
taken late ended a joint move that had started after it.
"""

from __future__ import annotations

import math
import threading
import time

import numpy as np
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.qos import QoSProfile, ReliabilityPolicy
from trajectory_msgs.msg import JointTrajectory

from controller_manager_msgs.msg import ControllerState
from wam_cell_description.driver_interface import DriverSpec
from wam_cell_description.ros.conversions import interface_class, streamed_values
from wam_cell_description.ros.node_main import bounded_subscription
from wam_cell_description.trajectory_validation import checked_joint_positions

from .core.world import default_start

COMMAND_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
STRICT = 2  # controller_manager_msgs/srv/SwitchController strictness
JTC_TYPE = 'joint_trajectory_controller/JointTrajectoryController'
BLOCKING_WALL_FACTOR = 10.0  # a blocking move's reply waits at most this x its duration (+5 s) of wall time
GOAL_TOLERANCE = 0.01  # rad: geodude's controllers' goal tolerance (geodude_ros2_controllers.yaml)


class DriverEmulation:
    """One real driver's interface for every arm of the bridge."""

    def __init__(self, bridge, streams, spec: DriverSpec, namespaces, callback_group) -> None:
        self.bridge, self.spec = bridge, spec
        self.log = bridge.get_logger()
        resolve = lambda arm, name: spec.resolve(arm, name, namespaces)  # noqa: E731
        for b, arm in enumerate(bridge.arm_names):
            if spec.controller is not None:
                bounded_subscription(
                    streams,
                    JointTrajectory,
                    resolve(arm, spec.command),
                    lambda m, b=b: self._on_controller_trajectory(b, m),
                    COMMAND_QOS,
                    bridge.limits,
                    lambda reason, b=b: self._refuse_controller_trajectory(b, reason),
                )
                continue
            bounded_subscription(
                streams,
                interface_class(spec.command_type),
                resolve(arm, spec.command),
                lambda m, b=b: self._on_stream(b, m),
                COMMAND_QOS,
                bridge.limits,
                lambda reason, b=b: bridge._reject(b, f'{spec.command}: {reason}'),
            )
            for role, (name, type_name) in spec.services.items():
                handler = getattr(self, f'_{role}')
                bridge.create_service(
                    interface_class(type_name),
                    resolve(arm, name),
                    lambda rq, rs, b=b, h=handler: self._answer(h, b, rq, rs),
                    callback_group=callback_group,
                )
        if spec.controller is not None:
            self.controllers = {spec.controller.format(arm=arm): b for b, arm in enumerate(bridge.arm_names)}
            self.active = {name: True for name in self.controllers}
            self.commands = [0] * len(bridge.arm_names)  # commands taken per arm: a newer one preempts a goal
            # Per arm, one at a time: taking a command, a canceled goal's hold (which must not undo a newer one).
            self.command_locks = [threading.Lock() for _ in bridge.arm_names]
            self.accepted: dict[bytes, int] = {}  # goal id -> the arm's command count when it was accepted
            action_name, action_type = spec.trajectory_action
            self.action_type = interface_class(action_type)
            self.action_servers = [
                ActionServer(
                    bridge,
                    self.action_type,
                    action_name.format(arm=arm),
                    execute_callback=lambda goal, b=b: self._execute_goal(b, goal),
                    goal_callback=lambda request, b=b: self._on_goal(b, request),
                    handle_accepted_callback=lambda goal, b=b: self._on_accepted(b, goal),
                    cancel_callback=lambda _: CancelResponse.ACCEPT,
                    callback_group=callback_group,
                )
                for b, arm in enumerate(bridge.arm_names)
            ]
            for role, (name, type_name) in spec.services.items():
                handler = getattr(self, f'_{role}')
                bridge.create_service(
                    interface_class(type_name),
                    name,
                    lambda rq, rs, h=handler: self._answer(h, None, rq, rs),
                    callback_group=callback_group,
                )

    def _answer(self, handler, b, request, response):
        """No exception leaves a callback: a failure is logged and answered as the driver would (false)."""
        try:
            return handler(b, request, response)
        except Exception as exc:  # noqa: BLE001
            self.log.error(f'{handler.__name__.strip("_")}: {type(exc).__name__}: {exc}')
            for field in ('success', 'response', 'ok'):
                if hasattr(response, field):
                    setattr(response, field, False)
            return response

    def _arm(self, b: int) -> str:
        return self.bridge.arm_names[b]

    # --- the WAM drivers -------------------------------------------------------------------

    def _on_stream(self, b: int, msg) -> None:
        try:
            values, rates = streamed_values(msg)
            target = checked_joint_positions(values)
            rate_limits = None
            if self.spec.uses_rate_limits and len(rates) == 7:
                rate_limits = np.asarray(rates, float)
                if not np.all(np.isfinite(rate_limits) & (rate_limits > 0)):
                    raise ValueError('rate limits must be finite and positive')
            self.bridge.stream(b, target, rate_limits)
        except Exception as exc:  # noqa: BLE001
            self.bridge._reject(b, f'{self.spec.command}: {exc}')

    def _wait_move(self, b: int, duration: float, interrupted=lambda: False) -> bool:
        """Block until the move has ended (as libbarrett's blocking moveTo does); True if interrupted() ended it.

        The physics takes the move at its next tick: first wait for it to start, then to end.
        """
        deadline = time.monotonic() + BLOCKING_WALL_FACTOR * duration + 5.0
        started = time.monotonic() + 5.0
        while not self.bridge.moving(b) and time.monotonic() < min(started, deadline):
            time.sleep(0.002)
        while self.bridge.moving(b) and time.monotonic() < deadline:
            if interrupted():
                return True
            time.sleep(0.01)
        return False

    def _joint_move(self, b: int, request, response):
        values = request.joint_state.position if hasattr(request, 'joint_state') else request.joints
        try:
            target = checked_joint_positions(values)
        except ValueError as exc:
            self.log.error(f'{self._arm(b)}: joint move refused: {exc}')
            if hasattr(response, 'response'):
                response.response = False
            return response
        duration = self.bridge.move_to(b, target)
        self.log.info(f'{self._arm(b)}: moving to the commanded joint positions in {duration:.2f} s')
        if self.spec.joint_move_blocks:
            self._wait_move(b, duration)
        if hasattr(response, 'response'):
            response.response = True
        return response

    def _go_home(self, b: int, request, response):
        duration = self.bridge.move_to(b, default_start())
        if self.spec.joint_move_blocks:
            self._wait_move(b, duration)
        if hasattr(response, 'success'):
            response.success = True
        return response

    def _gravity_comp(self, b: int, request, response):
        on = request.data if hasattr(request, 'data') else request.gravity
        self.bridge.set_gravity_comp(b, bool(on))
        if hasattr(response, 'success'):
            response.success = True
        return response

    def _hold(self, b: int, request, response):
        on = request.data if hasattr(request, 'data') else request.hold
        if on:
            self.bridge.hold(b)
        else:
            self.bridge.free(b)
        if hasattr(response, 'success'):
            response.success = True
        return response

    def _idle(self, b: int, request, response):
        self.bridge.free(b)
        response.success = True
        return response

    def _velocity_limit(self, b: int, request, response):
        limit = float(request.velocity_limit)
        if math.isfinite(limit) and limit > 0:
            self.log.info(f'{self._arm(b)}: safety velocity limit {limit:g} m/s (not simulated)')
        else:
            self.log.error(f'{self._arm(b)}: velocity limit {limit} refused')
        return response

    # --- the ros2_control cell -------------------------------------------------------------

    def _on_controller_trajectory(self, b: int, msg: JointTrajectory) -> None:
        arm = self._arm(b)
        name = self.spec.controller.format(arm=arm)
        if not self.active[name]:
            # An inactive controller does not take the arm: it stays in free drive.
            self.bridge._reject(b, f'{name} is not active: trajectory dropped', hold=False)
            return
        with self.command_locks[b]:
            self.commands[b] += 1
            if len(msg.points) == 0:
                self.bridge.hold(b)  # an empty trajectory stops the controller's motion
                self.log.info(f'{name}: empty trajectory, holding')
                return
            self.bridge._on_trajectory(b, msg, expected_names=self.spec.arm_joint_names(arm))

    def _refuse_controller_trajectory(self, b: int, reason: str) -> None:
        """A command refused unread: like an invalid one, it ends the arm's motion and goal, and the arm holds."""
        with self.command_locks[b]:
            self.commands[b] += 1
            self.bridge._reject(b, f'{self.spec.controller.format(arm=self._arm(b))}: {reason}')

    def _on_goal(self, b: int, request) -> GoalResponse:
        """The controller's admission of a goal: active, and the arm's joints."""
        name = self.spec.controller.format(arm=self._arm(b))
        joints = set(request.trajectory.joint_names)
        if not self.active[name] or joints != set(self.spec.arm_joint_names(self._arm(b))):
            self.log.error(f'{name}: goal rejected ({"inactive" if not self.active[name] else "not its joints"})')
            return GoalResponse.REJECT
        return GoalResponse.ACCEPT

    def _on_accepted(self, b: int, goal) -> None:
        """An accepted goal preempts the arm's running one at once, as the controller does, then executes.

        At acceptance, not in the execute callback: those block executor threads until their motion
        ends, and older goals must free theirs before the newer one can run.
        """
        with self.command_locks[b]:
            self.commands[b] += 1
            self.accepted[bytes(goal.goal_id.uuid)] = self.commands[b]
        goal.execute()

    def _execute_goal(self, b: int, goal):
        """Track the goal's trajectory to its end, a cancel, a newer command or a deactivation."""
        result_type = self.action_type.Result
        arm = self._arm(b)
        name = self.spec.controller.format(arm=arm)
        result = result_type()
        with self.command_locks[b]:
            mine = self.accepted.pop(bytes(goal.goal_id.uuid), None)
            if mine != self.commands[b]:  # a newer command came before this goal ran
                result.error_code, result.error_string = result_type.INVALID_GOAL, 'preempted by a newer command'
                goal.abort()
                return result
            try:
                traj = self.bridge.track_command(b, goal.request.trajectory, self.spec.arm_joint_names(arm))
            except Exception as exc:  # noqa: BLE001 - the controller's refusal is the goal's result
                result.error_code, result.error_string = result_type.INVALID_GOAL, str(exc)
                # The arm keeps its reference, as under a controller that never took the goal.
                self.bridge._reject(b, f'{name}/follow_joint_trajectory: {exc}', hold=False)
                goal.abort()
                return result
        ended = lambda: goal.is_cancel_requested or self.commands[b] != mine or not self.active[name]  # noqa: E731
        if self._wait_move(b, float(traj.times[-1]), ended):
            with self.command_locks[b]:
                superseded = self.commands[b] != mine or not self.active[name]
                if not superseded:
                    self.bridge.hold(b)
            if not superseded:
                goal.canceled()
                result.error_string = 'canceled: holding'
                return result
            result.error_code = result_type.INVALID_GOAL
            result.error_string = 'preempted by a newer command' if self.active[name] else f'{name} deactivated'
            goal.abort()
            return result
        gap = float(np.max(np.abs(self.bridge.measured(b) - traj.positions[-1])))
        if gap > GOAL_TOLERANCE:
            result.error_code = result_type.GOAL_TOLERANCE_VIOLATED
            result.error_string = f'{gap:.4f} rad from the last point (goal tolerance {GOAL_TOLERANCE} rad)'
            goal.abort()
            return result
        result.error_code = result_type.SUCCESSFUL
        goal.succeed()
        return result

    def _switch_controller(self, b, request, response):
        activate = list(request.activate_controllers) + list(request.start_controllers)
        deactivate = list(request.deactivate_controllers) + list(request.stop_controllers)
        unknown = [n for n in activate + deactivate if n not in self.controllers]
        if unknown and request.strictness == STRICT:
            self.log.error(f'switch_controller: unknown controllers {unknown}')
            response.ok = False
            return response
        for name in deactivate:
            if name in self.controllers and self.active[name]:
                self.active[name] = False
                self.bridge.free(self.controllers[name])
        for name in activate:
            if name in self.controllers and not self.active[name]:
                self.active[name] = True
                self.bridge.hold(self.controllers[name])
        response.ok = True
        return response

    def _list_controllers(self, b, request, response):
        for name, index in self.controllers.items():
            joints = self.spec.arm_joint_names(self._arm(index))
            response.controller.append(
                ControllerState(
                    name=name,
                    state='active' if self.active[name] else 'inactive',
                    type=JTC_TYPE,
                    claimed_interfaces=[f'{j}/position' for j in joints] if self.active[name] else [],
                    required_command_interfaces=[f'{j}/position' for j in joints],
                    required_state_interfaces=[f'{j}/{k}' for j in joints for k in ('position', 'velocity')],
                )
            )
        return response
