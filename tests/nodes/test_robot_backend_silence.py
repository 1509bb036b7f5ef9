"""The robot backend's silence check on sim time (docs/design.md §9.3).

The test is the simulation: it publishes /clock and one arm's joint_states and spins the backend's
streams node itself, one callback at a time, so each case orders the clock and the states exactly.
"""

import threading

import pytest
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from ros_harness import wait_until
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from wam_cell_description.kinematics import JOINT_NAMES
from wam_cell_description.ros.node_main import streams_node
from wam_dmp_node.ros.backends import BackendError, RobotBackend

STATE_TIMEOUT = 0.2  # s of sim time
DURATION = 0.5  # s of sim time: the rollout the backend waits out
STEP = 0.01  # s of sim time per published state
BEST_EFFORT = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)


class _Simulation:
    def __init__(self, ros_node, topic: str) -> None:
        self.owner = Node(
            'silence_test_learner',
            context=ros_node.context,
            parameter_overrides=[Parameter('use_sim_time', value=True)],
            start_parameter_services=False,
        )
        self.streams = streams_node(self.owner)
        self.executor = SingleThreadedExecutor(context=ros_node.context)
        self.executor.add_node(self.streams)
        names = {'joint_states': f'{topic}/joint_states', 'joint_trajectory': f'{topic}/joint_trajectory'}
        self.backend = RobotBackend(
            self.owner, self.streams, 0.002, {'left': names}, {'left': JOINT_NAMES}, False, 0.1, 0.0,
            STATE_TIMEOUT, 0.05, None,
        )  # fmt: skip
        self.clock = ros_node.create_publisher(Clock, '/clock', BEST_EFFORT)
        self.states = ros_node.create_publisher(JointState, names['joint_states'], BEST_EFFORT)
        ros_node.create_subscription(JointTrajectory, names['joint_trajectory'], lambda _: None, 10)
        assert wait_until(lambda: self.clock.get_subscription_count() and self.states.get_subscription_count(), 10.0)
        self.time = 0.0
        self.checks = 0
        ros_now = self.backend._ros_now

        def counted() -> float:
            self.checks += 1
            return ros_now()

        self.backend._ros_now = counted

    def _sim_nanoseconds(self) -> int:
        return self.owner.get_clock().now().nanoseconds

    def set_clock(self, seconds: float) -> None:
        """Publish the clock and spin the streams node until the backend's node reads it."""
        message = Clock()
        message.clock.sec, message.clock.nanosec = int(seconds), round((seconds % 1.0) * 1e9)
        target = message.clock.sec * 10**9 + message.clock.nanosec

        def published_and_spun() -> None:
            self.clock.publish(message)
            self.executor.spin_once(timeout_sec=0.02)

        assert wait_until(lambda: self._sim_nanoseconds() == target, 10.0, published_and_spun)

    def send_state(self, seconds: float) -> None:
        """Publish a state stamped ``seconds`` and spin until the backend has recorded it."""
        message = JointState(name=list(JOINT_NAMES), position=[0.0] * 7, velocity=[0.0] * 7)
        message.header.stamp.sec, message.header.stamp.nanosec = int(seconds), round((seconds % 1.0) * 1e9)
        recorded = lambda: self.backend._recording and self.backend._recording['left'].stamps  # noqa: E731
        taken = lambda: recorded() and abs(recorded()[-1] - seconds) < 1e-6  # noqa: E731

        def published_and_spun() -> None:
            self.states.publish(message)
            self.executor.spin_once(timeout_sec=0.02)

        assert wait_until(taken, 10.0, published_and_spun)

    def step(self, with_state: bool = True) -> None:
        self.time = round(self.time + STEP, 6)
        self.set_clock(self.time)
        if with_state:
            self.send_state(self.time)

    def start_rollout(self) -> dict:
        """``_send_and_record`` of one arm in a thread; its outcome in the returned dict."""
        outcome: dict = {}
        command = JointTrajectory(joint_names=list(JOINT_NAMES))

        def run() -> None:
            try:
                outcome['recording'] = self.backend._send_and_record({'left': command}, DURATION)
            except BackendError as error:
                outcome['error'] = str(error)

        self.set_clock(1.0)
        self.time = 1.0
        outcome['thread'] = threading.Thread(target=run, daemon=True)
        outcome['thread'].start()
        assert wait_until(lambda: self.backend._recording is not None, 10.0)
        return outcome

    def close(self) -> None:
        self.backend.close()
        self.executor.shutdown()
        self.streams.destroy_node()
        self.owner.destroy_node()


@pytest.fixture
def simulation(ros_node, request):
    sim = _Simulation(ros_node, f'/silence_test_{request.node.name.replace("[", "_").rstrip("]")}/left')
    yield sim
    sim.close()


def test_silent_joint_states_fail_the_rollout(simulation):
    outcome = simulation.start_rollout()
    for _ in range(10):
        simulation.step()
    # The states stop; the clock goes on past state_timeout: the rollout fails, naming the arm.
    while outcome['thread'].is_alive() and simulation.time < 1.0 + DURATION:
        simulation.step(with_state=False)
        outcome['thread'].join(timeout=0.02)
    outcome['thread'].join(timeout=10.0)
    assert outcome.get('error') == 'joint_states stopped during execution (left)', outcome
    assert simulation.time - 1.1 > STATE_TIMEOUT


def test_states_taken_after_a_held_clock_jump_are_not_silence(simulation):
    outcome = simulation.start_rollout()
    for _ in range(10):
        simulation.step()
    # The streams thread was held: it takes the clock, now past state_timeout since the last state, and
    # the backend checks before the thread takes the state that waited with it.
    simulation.time = round(simulation.time + 2 * STATE_TIMEOUT, 6)
    simulation.set_clock(simulation.time)
    checks = simulation.checks
    held = lambda: simulation.checks >= checks + 5 or not outcome['thread'].is_alive()  # noqa: E731
    assert wait_until(held, 10.0), 'the backend did not check meanwhile'
    assert 'error' not in outcome, outcome
    simulation.send_state(simulation.time)
    while outcome['thread'].is_alive() and simulation.time < 1.0 + 2 * DURATION:
        simulation.step()
        outcome['thread'].join(timeout=0.001)
    outcome['thread'].join(timeout=10.0)
    assert 'error' not in outcome, outcome
    assert outcome['recording']['left'].stamps[-1] >= DURATION
