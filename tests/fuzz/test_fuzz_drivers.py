"""Property-based fuzzing of the drivers' side: the driver adapter, and the sim bridge as each driver.

The adapter's joint move and commands, the bridge's streamed set-points, joint move, controller
switch and controller action (follow_joint_trajectory), for each of the three drivers.

For each of the three drivers one bridge serves that driver's interface and one adapter serves the
cell's over it. After every example: both processes alive, the request answered within its bound, a
refused request moved nothing and an accepted one did what it should. Counts per interface go to the
suite's summary.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
import pytest
from fuzz_settings import ANSWER_BOUND, PER_POINT, examples, still
from hypothesis import example, given
from hypothesis import strategies as st
from ros_harness import ProcessGroup
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, String
from std_srvs.srv import SetBool
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from wam_cell_description import driver_interface as driver
from wam_cell_description.collision import DEFAULT_CLEARANCE, first_contact
from wam_cell_description.kinematics import ARMS, HOME_IN_LIMITS, JOINT_LOWER, JOINT_NAMES, JOINT_UPPER, Cell
from wam_cell_description.motion import min_jerk_duration, sampled_min_jerk_move
from wam_cell_description.ros.conversions import interface_class, joint_state_arrays, sampled_trajectory_msg
from wam_cell_description.ros.parameters import MESSAGE_LIMITS
from wam_cell_description.ros.qos import command_qos
from wam_learning_msgs.srv import MoveToJoints

MOVED = 2e-3  # rad: an arm moved
FLOATS = st.one_of(
    st.sampled_from([0.0, -0.0, 0.05, -0.05, 0.2, 3.0, 1e3, 1e308, -1e308, math.nan, math.inf, -math.inf]),
    st.floats(allow_nan=True, allow_infinity=True),
)
# A joint vector: near the arm's pose (valid), one joint replaced by a fuzzed value, or a fuzzed length.
OFFSETS = st.lists(st.floats(-0.1, 0.1), min_size=7, max_size=7).map(np.array)


@dataclass(repr=False)  # a failing example names its cell, not its whole state
class DriverCell:
    name: str
    spec: driver.DriverSpec
    node: object
    spin: object
    group: ProcessGroup
    procs: dict
    count: object
    positions: dict = field(default_factory=dict)
    stamps: dict = field(default_factory=dict)  # sim time of each arm's latest joint_states
    done: dict = field(default_factory=dict)  # each arm's latest move_is_done from the adapter
    rejections: list = field(default_factory=list)

    def __repr__(self) -> str:
        return f'DriverCell({self.name!r})'

    def sim_wait(self, seconds: float) -> None:
        """Wait ``seconds`` of sim time (the driver's stamps), bounded in wall time."""
        end = self.stamps['left'] + seconds
        assert self.wait_until(lambda: self.stamps['left'] >= end, 10.0 * seconds + 5.0), 'sim time stalled'

    def wait_until(self, predicate, timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        while not predicate():
            if time.monotonic() > deadline:
                return False
            self.spin()
        return True

    def spin_for(self, seconds: float) -> None:
        self.wait_until(lambda: False, seconds)

    def at_rest(self) -> dict:
        """Both arms' positions once they have settled (fuzz_settings.still) and the adapter moves neither.

        A joint move to where an arm stands leaves it still while the adapter's motion runs: a command
        sent then would end that motion, and the adapter would report it.
        """
        deadline = time.monotonic() + 15.0
        while True:
            if still(self.positions, self.stamps, self.wait_until) and all(self.done.get(arm) for arm in ARMS):
                return {arm: self.positions[arm].copy() for arm in ARMS}
            assert time.monotonic() < deadline, 'an arm did not settle'

    def reach(self, arm: str, goal: np.ndarray, tolerance: float, end: float, timeout: float) -> None:
        """``arm`` within ``tolerance`` of ``goal`` once its stamps pass ``end``, the motion's end (sim time).

        A goal near the start is within the tolerance from the first instant: without the end, the next
        example would start while the motion still runs (a randomized run saw the other arm move 2.5 mrad
        during a refused request).
        """
        off = lambda: float(np.max(np.abs(self.positions[arm] - goal)))  # noqa: E731
        reached = self.wait_until(lambda: self.stamps[arm] >= end and off() < tolerance, timeout)
        assert reached, f'{arm} {off():.4f} rad from {np.round(goal, 4).tolist()}; rejections {self.rejections[-3:]}'

    def moved(self, before: dict) -> float:
        return max(float(np.max(np.abs(self.positions[arm] - before[arm]))) for arm in ARMS)

    def unmoved(self, before: dict) -> None:
        """Both arms within MOVED of ``before``; else which joint moved how far, and the latest rejections."""
        moves = {arm: self.positions[arm] - before[arm] for arm in ARMS}
        if self.moved(before) >= MOVED:
            arm = max(ARMS, key=lambda a: float(np.max(np.abs(moves[a]))))
            joint = int(np.argmax(np.abs(moves[arm])))
            pytest.fail(
                f'{arm} {JOINT_NAMES[joint]} moved {moves[arm][joint]:+.4f} rad (from {before[arm][joint]:.4f}); '
                f'moves { ({a: np.round(m, 4).tolist() for a, m in moves.items()}) }; '
                f'latest rejections {self.rejections[-3:]}'
            )

    def alive(self) -> None:
        for name, proc in self.procs.items():
            assert proc.poll() is None, f'{name} died:\n{self.group.log(proc)[-3000:]}'

    def call(self, client, request, bound: float = ANSWER_BOUND):
        assert self.wait_until(client.service_is_ready, 10.0), client.srv_name
        started = time.monotonic()
        future = client.call_async(request)
        if not self.wait_until(future.done, bound):
            client.remove_pending_request(future)
            pytest.fail(f'{client.srv_name}: no answer within {bound:g} s to {str(request)[:300]}')
        return future.result(), time.monotonic() - started


@pytest.fixture(scope='module', params=list(driver.DRIVERS))
def driver_cell(request, tmp_path_factory, fuzz_counts):
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    name = request.param
    spec = driver.driver_spec(name)
    group = ProcessGroup(tmp_path_factory.mktemp(f'fuzz_{name}'))
    procs = {
        'sim_bridge': group.start(
            'wam_sim_bridge',
            'sim_bridge',
            ros_args=('-p', f'driver_interface:={name}', '-p', 'rollout_worker_process:=false'),
        ),
        'driver_adapter': group.start(
            'wam_driver_adapter',
            'driver_adapter',
            ros_args=('-p', f'driver_interface:={name}', '-p', 'use_sim_time:=true', '-p', 'move_speed_fraction:=0.5'),
        ),
    }
    context = rclpy.context.Context()
    rclpy.init(context=context)
    node = rclpy.create_node(f'fuzz_{name}', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    cell = DriverCell(name, spec, node, lambda: executor.spin_once(timeout_sec=0.02), group, procs, fuzz_counts)
    for arm in ARMS:

        def on_state(msg, arm=arm):
            cell.positions[arm] = joint_state_arrays(msg, JOINT_NAMES)[0]
            cell.stamps[arm] = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec

        node.create_subscription(JointState, driver.topic(arm, driver.JOINT_STATES), on_state, 10)
        node.create_subscription(
            Bool, driver.topic(arm, driver.MOVE_IS_DONE), lambda m, arm=arm: cell.done.__setitem__(arm, m.data), 10
        )
    for topic in ('/sim_bridge/rejections', '/driver_adapter/rejections'):
        node.create_subscription(String, topic, lambda m: cell.rejections.append(m.data), 100)
    cell.trajectories = {
        arm: node.create_publisher(JointTrajectory, driver.topic(arm, driver.JOINT_TRAJECTORY), command_qos())
        for arm in ARMS
    }
    cell.joint_move = {arm: node.create_client(MoveToJoints, driver.topic(arm, driver.JOINT_MOVE)) for arm in ARMS}
    cell.hold = {arm: node.create_client(SetBool, driver.topic(arm, driver.HOLD_JOINT_POS)) for arm in ARMS}
    namespaces = driver.DEFAULT_DRIVER_NAMESPACES
    cell.driver_command = {
        arm: node.create_publisher(interface_class(spec.command_type), spec.resolve(arm, spec.command, namespaces), 10)
        for arm in ARMS
    }
    if spec.controller is not None:
        from rclpy.action import ActionClient

        service, type_name = spec.services['switch_controller']
        cell.switch = node.create_client(interface_class(type_name), service)
        action, type_name = spec.trajectory_action
        cell.action = {arm: ActionClient(node, interface_class(type_name), action.format(arm=arm)) for arm in ARMS}
    try:
        logs = lambda: '\n'.join(group.log(p)[-2000:] for p in procs.values())  # noqa: E731
        assert cell.wait_until(lambda: len(cell.positions) == 2, 60.0), logs()
        assert cell.wait_until(lambda: all(p.get_subscription_count() > 0 for p in cell.trajectories.values()), 30.0)
        # The driver's own command topics too: a command published before its reader is matched is lost.
        assert cell.wait_until(lambda: all(p.get_subscription_count() > 0 for p in cell.driver_command.values()), 30.0)
        for arm in ARMS:  # ready: the adapter serves a joint move through the driver (it matched the driver)
            assert cell.wait_until(lambda arm=arm: _ready(cell, arm), 30.0), logs()
        yield cell
        cell.alive()
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=context)
        group.stop_all()


def _ready(cell: DriverCell, arm: str) -> bool:
    """One joint move to where the arm stands, answered with success."""
    response, _ = cell.call(cell.joint_move[arm], MoveToJoints.Request(positions=list(cell.positions[arm])), 10.0)
    return response.success


def _fuzzed(base: np.ndarray, replace: int | None, value: float, length: int) -> list[float]:
    """``base`` with joint ``replace`` set to ``value`` (None: unchanged), cut or padded to ``length``."""
    q = list(base)
    if replace is not None:
        q[replace] = value
    return (q + [0.0] * 9)[:length]


def _clear(arm: str, before: dict, target: np.ndarray) -> bool:
    """The straight joint move keeps the clearance from the table and the other (standing) arm."""
    line = np.linspace(0.0, 1.0, 51)[:, None]
    path = before[arm] + line * (np.clip(target, JOINT_LOWER, JOINT_UPPER) - before[arm])
    other = next(a for a in ARMS if a != arm)
    motions = {arm: path[None], other: np.broadcast_to(before[other], path.shape)[None]}
    return first_contact(motions, Cell(), 0.02, DEFAULT_CLEARANCE)[0] is None


def _valid(q: list[float]) -> bool:
    from wam_cell_description.trajectory_validation import checked_joint_positions

    try:
        checked_joint_positions(q)
    except ValueError:
        return False
    return True


def _near_home(offsets: np.ndarray) -> np.ndarray:
    """A pose near home, inside the joint limits (home rests on two of them)."""
    return np.clip(HOME_IN_LIMITS + offsets, JOINT_LOWER, JOINT_UPPER)


@examples(ci=2)
@given(
    arm=st.sampled_from(ARMS),
    offsets=OFFSETS,
    replace=st.one_of(st.none(), st.integers(0, 6)),
    value=FLOATS,
    length=st.sampled_from([7, 7, 7, 0, 6, 8]),
)
def test_adapter_joint_move(driver_cell, arm, offsets, replace, value, length):
    """The cell's joint_move through each driver: a valid target is reached, anything else moves nothing."""
    cell = driver_cell
    before = cell.at_rest()
    target = _fuzzed(_near_home(offsets), replace, value, length)
    valid = _valid(target)
    clear = valid and _clear(arm, before, np.asarray(target))
    # Barrett's joint move answers when the move has ended (the bridge moves at half the limits).
    duration = min_jerk_duration(before[arm], np.asarray(target), 0.5) if valid else 0.0
    sent = cell.stamps[arm]
    response, _ = cell.call(cell.joint_move[arm], MoveToJoints.Request(positions=target), ANSWER_BOUND + 3 * duration)
    cell.count(f'{cell.name}: {arm}/wam/joint_move', response.success)
    assert response.success == clear, response.message
    if clear:
        cell.reach(arm, np.clip(target, JOINT_LOWER, JOINT_UPPER), 0.01, sent + duration, 20.0)
    else:
        assert response.message
        cell.spin_for(0.3)
        cell.unmoved(before)
    cell.alive()


@examples(ci=1)  # and the two explicit ones: a move each on the controller
@given(
    arm=st.sampled_from(ARMS),
    offsets=OFFSETS,
    replace=st.one_of(st.none(), st.integers(0, 6)),
    value=FLOATS,
    length=st.sampled_from([7, 7, 0, 6, 14]),
    rate=st.sampled_from([None, 0.0, -1.0, math.nan, math.inf, 0.5]),
)
@example(arm='left', offsets=np.zeros(7), replace=4, value=1.24, length=7, rate=None)  # a joint at its limit
@example(arm='left', offsets=np.zeros(7), replace=2, value=2.1, length=7, rate=None)  # the upper arm turned: contact
def test_driver_command(driver_cell, arm, offsets, replace, value, length, rate):
    """The driver's own command, as a client of the driver would send it.

    A WAM driver's lone set-point only starts streaming (moves nothing), a bad one is refused; a
    controller's fuzzed trajectory is followed when valid and refused otherwise.
    """
    cell = driver_cell
    before = cell.at_rest()
    seen = len(cell.rejections)
    q = _fuzzed(before[arm], replace, value, length)
    spec = cell.spec
    interface = f'{cell.name}: {spec.command.format(arm=arm)}'
    if spec.controller is None:
        command = cell.driver_command[arm].msg_type()
        values = [float(x) for x in q]
        if hasattr(command, 'joint_states'):
            command.joint_states = values
        else:
            command.joints = [x if not math.isfinite(x) or abs(x) < 3e38 else math.copysign(3e38, x) for x in values]
        if rate is not None:
            command.rate_limits = [rate] * 7
        cell.driver_command[arm].publish(command)
        bad_rate = spec.uses_rate_limits and rate is not None and not (math.isfinite(rate) and rate > 0)
        accepted = _valid(q) and not bad_rate
        if accepted:
            # Past the driver's command timeout (sim time): the lone command started a stream that has
            # ended, so the next example's command is a first one again.
            cell.sim_wait(spec.command_timeout + 0.2)
        else:  # a refused command starts no stream
            assert cell.wait_until(lambda: len(cell.rejections) > seen, ANSWER_BOUND), f'{q} not refused'
            cell.spin_for(0.3)
        assert len(cell.rejections) == seen + (not accepted), cell.rejections[seen:]
        cell.unmoved(before)  # the first command of a stream is discarded, a bad one refused
        cell.count(interface, accepted)
    else:
        start = before[arm]
        goal = np.asarray(_fuzzed(_near_home(offsets), replace, value, 7))
        names = list(spec.arm_joint_names(arm))
        if length != 7:
            names = (names + names)[:length]
        duration = 0.8
        if _valid(list(goal)) and length == 7:
            # Slow enough for the velocity limits: a valid goal far away (a joint at its limit) is a valid
            # command only as a slow move (one randomized run sent one in 0.8 s and expected it followed).
            duration = min_jerk_duration(start, goal, 0.9, duration)
            positions, velocities = sampled_min_jerk_move(start, goal, duration, 0.02)
            msg = sampled_trajectory_msg(names, duration / (len(positions) - 1), positions, velocities)
        else:
            msg = sampled_trajectory_msg(names, 0.5, np.array([list(start[: len(names)]), list(goal[: len(names)])]))
        cell.driver_command[arm].publish(msg)
        accepted = _valid(list(goal)) and length == 7
        if accepted and _clear(arm, before, goal):
            _arrive(cell, arm, goal, duration, seen)
        elif accepted:
            # A trajectory controller screens no collisions (a real one neither): the arm goes until the
            # table or the other arm stops it (a randomized run: the elbow straightened near home). It is
            # taken back the same way, clear of them, for the next example.
            cell.sim_wait(duration + 0.5)
            assert len(cell.rejections) == seen, cell.rejections[seen:]
            back = min_jerk_duration(cell.positions[arm], start, 0.9, 0.8)
            positions, velocities = sampled_min_jerk_move(cell.positions[arm], start, back, 0.02)
            cell.driver_command[arm].publish(
                sampled_trajectory_msg(names, back / (len(positions) - 1), positions, velocities)
            )
            _arrive(cell, arm, start, back, seen)
        else:
            assert cell.wait_until(lambda: len(cell.rejections) > seen, ANSWER_BOUND), 'not refused'
            cell.spin_for(0.2)
            cell.unmoved(before)
        cell.count(interface, accepted)
    cell.alive()


def _arrive(cell: DriverCell, arm: str, goal: np.ndarray, duration: float, seen: int) -> None:
    """The arm, sent now on a move of ``duration``, reaches ``goal``; nothing refused since ``seen``."""
    cell.reach(arm, goal, 0.01, cell.stamps[arm] + duration, duration + 10.0)
    assert len(cell.rejections) == seen, cell.rejections[seen:]


def test_the_explicit_goals_are_the_kinds_they_stand_for():
    """The two explicit controller goals of test_driver_command: one clear of contact, one not (the model's)."""
    home = {arm: _near_home(np.zeros(7)) for arm in ARMS}
    at_limit = np.asarray(_fuzzed(home['left'], 4, 1.24, 7))
    turned = np.asarray(_fuzzed(home['left'], 2, 2.1, 7))
    assert at_limit[4] == JOINT_UPPER[4] and _valid(list(at_limit)) and _clear('left', home, at_limit)
    assert _valid(list(turned)) and not _clear('left', home, turned)


def test_a_driver_command_over_max_message_bytes_is_refused_unread(driver_cell):
    """Each driver's own command topic, on each arm: a message over the bound is refused, naming it."""
    cell = driver_cell
    spec = cell.spec
    for arm in ARMS:
        before = cell.at_rest()
        seen = len(cell.rejections)
        if spec.controller is None:
            command = cell.driver_command[arm].msg_type()
            values = command.joint_states if hasattr(command, 'joint_states') else command.joints
            values.frombytes(bytes(OVER_MESSAGE_BOUND))
        else:
            command = _adapter_command('bytes', before[arm], before[arm], spec.arm_joint_names(arm))
        cell.driver_command[arm].publish(command)
        assert cell.wait_until(lambda: len(cell.rejections) > seen, ANSWER_BOUND), f'{arm}: not refused'
        assert 'max_message_bytes' in cell.rejections[seen], cell.rejections[seen:]
        cell.spin_for(0.3)
        cell.unmoved(before)
        cell.count(f'{cell.name}: {spec.command.format(arm=arm)}', False)
    cell.alive()


CONTROLLER_NAMES = ['left_arm_position_controller', 'right_arm_position_controller', 'bogus', '', 'x' * 300]


@pytest.fixture(scope='module')
def controller_cell(driver_cell):
    """The driver cell when it is the ros2_control cell; the tests of its controller skip the others."""
    if driver_cell.spec.controller is None:
        pytest.skip('the WAM drivers have no controller manager or controller action')
    return driver_cell


@examples(ci=2)
@given(
    activate=st.lists(st.sampled_from(CONTROLLER_NAMES), max_size=3),
    deactivate=st.lists(st.sampled_from(CONTROLLER_NAMES), max_size=3),
    strictness=st.sampled_from([0, 1, 2, 2, -1, 2**31 - 1]),
)
def test_switch_controller(controller_cell, activate, deactivate, strictness):
    """The ros2_control cell's controller switch: unknown names refused under STRICT, else switched."""
    cell = controller_cell
    request = cell.switch.srv_type.Request(
        activate_controllers=activate, deactivate_controllers=deactivate, strictness=strictness
    )
    response, _ = cell.call(cell.switch, request)
    unknown = [n for n in activate + deactivate if n not in CONTROLLER_NAMES[:2]]
    assert response.ok == (not unknown or strictness != 2)
    cell.count(f'{cell.name}: /controller_manager/switch_controller', response.ok)
    restore = cell.switch.srv_type.Request(activate_controllers=CONTROLLER_NAMES[:2], strictness=2)
    assert cell.call(cell.switch, restore)[0].ok
    cell.alive()


ADAPTER_COMMANDS = ['valid', 'valid', 'stop', 'nan', 'fast', 'outside', 'names', 'far', 'forever', 'many', 'bytes']
OVER_MESSAGE_BOUND = MESSAGE_LIMITS['max_message_bytes'][0] + 4096  # bytes: a message refused unread


def _adapter_command(kind: str, q_now: np.ndarray, goal: np.ndarray, names=JOINT_NAMES) -> JointTrajectory:
    """A joint_trajectory of ``kind`` in ``names`` (the cell's by default), from the measured pose ``q_now``."""
    if kind == 'stop':
        return JointTrajectory(joint_names=list(names))
    if kind == 'bytes':  # one point whose positions alone are over max_message_bytes
        point = JointTrajectoryPoint()
        point.positions.frombytes(bytes(OVER_MESSAGE_BOUND))
        return JointTrajectory(joint_names=list(names), points=[point])
    start = q_now + 0.2 if kind == 'far' else q_now
    end = q_now + 1.0 if kind == 'fast' else goal
    positions, velocities = sampled_min_jerk_move(start, end, 0.8, 0.02)
    msg = sampled_trajectory_msg(names, 0.8 / (len(positions) - 1), positions, velocities)
    if kind == 'nan':
        msg.points[3].positions[2] = math.nan
    elif kind == 'outside':
        msg.points[-1].positions = [10.0] * 7
    elif kind == 'names':
        msg.joint_names = ['j1'] * 7
    elif kind == 'forever':
        msg.points[-1].time_from_start.sec = 2**31 - 1
    elif kind == 'many':
        msg = sampled_trajectory_msg(JOINT_NAMES, 0.01, np.tile(q_now, (30_001, 1)))
    return msg


@examples(ci=2)
@given(arm=st.sampled_from(ARMS), kind=st.sampled_from(ADAPTER_COMMANDS), offsets=OFFSETS)
@example(arm='left', kind='bytes', offsets=np.zeros(7))  # in CI too: refused unread, naming its limit
def test_adapter_joint_trajectory(driver_cell, arm, kind, offsets):
    """The cell's joint_trajectory through the adapter: a valid one is followed, a bad one refused, a stop stops."""
    cell = driver_cell
    before = cell.at_rest()
    goal = _near_home(offsets * 0.5)
    seen = len(cell.rejections)
    command = _adapter_command(kind, before[arm], goal)
    sent = cell.stamps[arm]
    cell.trajectories[arm].publish(command)
    interface = f'{cell.name}: {arm}/wam/joint_trajectory'
    if kind == 'valid':
        cell.reach(arm, goal, 0.02, sent + 0.8, 10.0)  # _adapter_command's moves take 0.8 s
        assert len(cell.rejections) == seen, cell.rejections[seen:]
    elif kind != 'stop':
        bound = ANSWER_BOUND + PER_POINT * len(command.points)
        assert cell.wait_until(lambda: len(cell.rejections) > seen, bound), f'{kind} not refused in {bound:g} s'
        if kind == 'bytes':
            assert 'max_message_bytes' in cell.rejections[seen], cell.rejections[seen:]
        cell.spin_for(0.3)
        cell.unmoved(before)
    cell.count(interface, kind in ('valid', 'stop'))
    if cell.spec.command_timeout is not None and kind in ('valid', 'stop'):
        cell.sim_wait(cell.spec.command_timeout + 0.2)  # the driver has left streaming (a refused one never began)
    cell.alive()


GOAL_KINDS = ['valid', 'valid', 'cancel', 'names', 'nan', 'outside', 'far', 'fast', 'empty']


@examples(ci=2)
@given(arm=st.sampled_from(ARMS), kind=st.sampled_from(GOAL_KINDS), offsets=OFFSETS)
@example(arm='left', kind='cancel', offsets=np.full(7, 0.1))  # every outcome in CI too: canceled,
@example(arm='right', kind='names', offsets=np.zeros(7))  # rejected,
@example(arm='left', kind='nan', offsets=np.zeros(7))  # aborted
def test_controller_action(controller_cell, arm, kind, offsets):
    """The ros2_control cell's follow_joint_trajectory: each goal answered, and as the controller would.

    A valid goal succeeds at its end, a canceled one holds short of it, another arm's joints are
    rejected, a bad trajectory is aborted moving nothing.
    """
    from action_msgs.msg import GoalStatus

    cell = controller_cell
    client = cell.action[arm]
    assert cell.wait_until(client.server_is_ready, 10.0)
    before = cell.at_rest()
    goal_q = _near_home(offsets)
    # The controller's joint names; for 'names' the other arm's (a goal of joints the controller lacks).
    names = list(cell.spec.arm_joint_names(next(a for a in ARMS if (a != arm) == (kind == 'names'))))
    shape = {'names': 'valid', 'cancel': 'valid', 'empty': 'stop'}.get(kind, kind)
    trajectory = _adapter_command(shape, before[arm], goal_q, names)
    sent = client.send_goal_async(interface_class(cell.spec.trajectory_action[1]).Goal(trajectory=trajectory))
    assert cell.wait_until(sent.done, ANSWER_BOUND), f'{kind}: goal not answered'
    handle = sent.result()
    interface = f'{cell.name}: {cell.spec.trajectory_action[0].format(arm=arm)}'
    if kind == 'names':
        assert not handle.accepted
        cell.spin_for(0.2)
        cell.unmoved(before)
        cell.count(interface, False)
        return
    assert handle.accepted, kind
    if kind == 'cancel':
        assert cell.wait_until(lambda: cell.moved(before) > 0.01, 5.0) or np.max(np.abs(goal_q - before[arm])) < 0.02
        handle.cancel_goal_async()
    done = handle.get_result_async()
    assert cell.wait_until(done.done, 10.0 * 0.8 + ANSWER_BOUND), f'{kind}: no result'
    status, result = done.result().status, done.result().result
    if kind == 'valid':
        assert status == GoalStatus.STATUS_SUCCEEDED and result.error_code == 0, result.error_string
        # The test's view of the arm comes a moment after the controller's end: waited for, bounded.
        off = lambda: float(np.max(np.abs(cell.positions[arm] - goal_q)))  # noqa: E731
        assert cell.wait_until(lambda: off() < 0.02, ANSWER_BOUND), f'{off():.4f} rad from the goal'
    elif kind == 'cancel':
        assert status in (GoalStatus.STATUS_CANCELED, GoalStatus.STATUS_SUCCEEDED), status  # a short move may end first
    else:
        assert status == GoalStatus.STATUS_ABORTED and result.error_code == result.INVALID_GOAL, (kind, status)
        assert result.error_string
        cell.spin_for(0.2)
        cell.unmoved(before)
    cell.count(interface, kind in ('valid', 'cancel'))
    cell.alive()
