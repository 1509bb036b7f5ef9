"""Each real driver's profile end to end, against the sim bridge serving that driver's interface.

For Barrett's wam_node, WAM-ROS2 and the geodude ros2_control cell: the bridge's interface is the
driver's (names and types from the upstream facts, its rate); `cell <profile>` runs the driver
adapter, dmp, learner and recorder on it; a kinesthetic demonstration is recorded in free drive
(released through the driver's own service), a robot-backend episode of two updates runs through
the adapter and the driver's command stream, and the demonstration is replayed onto the arms.
Then the adapter's safety stops: a cancel (empty trajectory) and a SIGKILLed commanding node each
stop a motion, and the driver holds. Silent joint_states stop it too, on the system clock, as on a
real cell: the bridge stamps like a real driver, the adapter runs alone, and its physics is stopped.
"""

import os
import re
import signal
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from driver_facts import served_by
from rclpy.action import get_action_server_names_and_types_by_node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from ros_harness import resting_spin, wait_until
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory

from wam_cell_description.driver_interface import DEFAULT_DRIVER_NAMESPACES, driver_spec
from wam_cell_description.kinematics import HOME_IN_LIMITS, JOINT_NAMES
from wam_cell_description.motion import sampled_min_jerk_move
from wam_cell_description.ros.conversions import interface_class, sampled_trajectory_msg
from wam_cell_description.ros.qos import command_qos
from wam_dmp_node.core.files.demo_sources import load_joint_state_demo
from wam_dmp_node.core.files.mcap_reader import read_messages
from wam_sim_bridge.core.teacher import MirrorPath, start_configurations

HERE = Path(__file__).resolve().parent
ARMS = ('left', 'right')
DRIVERS = ('barrett_wam_node', 'wam_ros2', 'geodude_ros2_control')
TEACHING = (2.0, 0.2)  # s: the teacher's guided motion and its settling at the end
GUIDING = re.compile(r'guiding both hands for [0-9.]+ s from sim time ([0-9.]+) s')
SILENCE = (1.5, 3.0)  # s: the adapter's state_timeout in the silence test, and how long its driver is stopped
TEACHER_IK_SEED = np.array([1.2, 0.6, 0.0, 1.8, 0.0, 0.4, 0.0])  # the virtual teacher's default ik_seed
# The test's readers of 500 Hz streams keep only the newest message: one process spinning one callback
# at a time would otherwise fall behind on a loaded machine and read old states.
NEWEST = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)
BRIDGE_NODES = ('sim_bridge', 'sim_bridge_streams', 'sim_bridge_physics')  # the nodes of the bridge's process
GRAPH_NOISE = (
    '/_action/',
    '/rosout',
    '/parameter_events',
    '/clock',
    '/sim_bridge/',
    '/wam/teacher_',
    '/left/wam/',
    '/right/wam/',
)


def _graph(node, names: tuple[str, ...]) -> dict:
    """Map section -> {name: type} of the given nodes, without the cell's own and ROS's own names."""
    out = {'publishes': {}, 'subscribes': {}, 'services': {}, 'actions': {}}
    for name in names:
        for section, query in (
            ('publishes', node.get_publisher_names_and_types_by_node),
            ('subscribes', node.get_subscriber_names_and_types_by_node),
            ('services', node.get_service_names_and_types_by_node),
            ('actions', lambda n, ns: get_action_server_names_and_types_by_node(node, n, ns)),
        ):
            try:
                found = query(name, '/')
            except Exception:  # noqa: BLE001 - not discovered yet
                found = []
            for topic, types in found:
                if any(noise in topic for noise in GRAPH_NOISE) or topic.startswith(f'/{name}/'):
                    continue
                out[section][topic] = types[0]
    return out


class _Arms:
    """The arms' relayed joint_states (/<arm>/wam/joint_states, served by the adapter)."""

    def __init__(self, node) -> None:
        self.latest: dict = {}
        self.stamps: dict = {}  # the newest relayed stamp (s)
        self.driver_now = 0.0  # the newest stamp of the driver's own left joint_states (s): sim time, not relayed
        self.last_command = float('nan')  # driver_now when the driver's last left command was seen
        self.targets: dict = {}  # arm -> positions whose closest approach is kept in ``closest``
        self.closest: dict = {}
        # Every state, not the newest at each spin: on a loaded machine the test spins seldom, and an
        # approach it did not see would not count (a queue of 0.2 s per arm).
        deep = QoSProfile(depth=100, reliability=ReliabilityPolicy.BEST_EFFORT)
        for arm in ARMS:
            node.create_subscription(JointState, f'/{arm}/wam/joint_states', lambda m, arm=arm: self._on(arm, m), deep)

    def _on(self, arm: str, msg: JointState) -> None:
        self.latest[arm] = np.array(msg.position)
        self.stamps[arm] = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
        if arm in self.targets:
            self.closest[arm] = min(self.closest[arm], self.gap(arm, self.targets[arm]))

    def watch(self, targets: dict) -> None:
        """Keep each arm's closest approach to ``targets[arm]`` from now on, in ``closest``."""
        self.closest = {arm: np.inf for arm in targets}
        self.targets = dict(targets)

    def gap(self, arm: str, q: np.ndarray) -> float:
        return float(np.max(np.abs(self.latest[arm] - q)))


@pytest.mark.parametrize('interface', DRIVERS)
def test_profile_against_the_bridge_in_the_drivers_interface(ros_node, cell_client, processes, tmp_path, interface):
    spin = resting_spin(ros_node.executor_for_test)
    spec = driver_spec(interface)
    arms = _Arms(ros_node)
    # The driver side, seen by the test: its joint_states and command stream.
    driver_stamps, commands = [], []

    def _driver_state(stamp: float) -> None:
        driver_stamps.append(stamp)
        arms.driver_now = stamp

    state_topic = spec.resolve('left', spec.joint_states, DEFAULT_DRIVER_NAMESPACES)
    ros_node.create_subscription(
        JointState,
        state_topic,
        lambda m: _driver_state(m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec),
        NEWEST,
    )
    ros_node.create_subscription(
        interface_class(spec.command_type),
        spec.resolve('left', spec.command, DEFAULT_DRIVER_NAMESPACES),
        lambda m: (commands.append(m), setattr(arms, 'last_command', arms.driver_now)),
        NEWEST,
    )
    # One worker-free bridge (its only child process is the physics loop, stopped below), its arms
    # where the teacher's hands take them and its moves at full speed: a short test.
    initial = start_configurations(MirrorPath(), TEACHER_IK_SEED).ravel()
    bridge = processes.start(
        'wam_sim_bridge',
        'sim_bridge',
        ros_args=(
            *('-p', f'driver_interface:={interface}', '-p', 'rollout_worker_process:=false'),
            *('-p', f'initial_positions:={initial.tolist()}', '-p', 'home_speed_fraction:=1.0'),
        ),
    )
    sim = ('use_sim_time=true',)
    sets = [f'{node}.{s}' for node in ('driver_adapter', 'learner', 'recorder') for s in sim]
    sets += [
        f'learner.output_dir={tmp_path / "episodes"}',
        f'recorder.output_dir={tmp_path}',
        'driver_adapter.move_speed_fraction=1.0',
        'learner.settle_time=0.1',
        # The learner hears its arms through the adapter's relay, which a loaded machine can hold for a
        # second (one CI run); its silence check has its own test (tests/nodes/test_robot_backend_silence.py).
        'learner.state_timeout=5.0',
    ]
    cell = processes.start('wam_bringup', 'cell', interface, *[a for s in sets for a in ('--set', s)])
    # The node killed in the safety stops, started now so that it is ready then.
    commander = processes.start_command(
        [sys.executable, str(HERE / 'trajectory_commander.py'), 'left', '0', '-0.6', '30.0'], 'commander', stdin=True
    )
    logs = lambda: processes.log(bridge)[-3000:] + processes.log(cell)[-6000:]  # noqa: E731
    client = cell_client(('record', 'stop', 'learn'))
    assert wait_until(lambda: len(arms.latest) == 2, 60.0, spin), logs()
    assert client.wait_answering(client.clients, 60.0), logs()

    # The bridge serves the driver's names and types, at its rate.
    expected = served_by(interface)
    assert wait_until(lambda: _graph(ros_node, BRIDGE_NODES) == expected, 20.0, spin), (
        _graph(ros_node, BRIDGE_NODES),
        expected,
    )
    # The rate, from a reliable reader that keeps every message (the others keep the newest only).
    rate_stamps = []
    rate_reader = ros_node.create_subscription(
        JointState, state_topic, lambda m: rate_stamps.append(m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec), 100
    )
    assert wait_until(
        lambda: len(rate_stamps) > 50, 10.0, lambda: ros_node.executor_for_test.spin_once(timeout_sec=0.05)
    )
    ros_node.destroy_subscription(rate_reader)
    assert np.median(np.diff(rate_stamps[:50])) == pytest.approx(1.0 / spec.rate_hz, abs=1e-6)

    # Kinesthetic teaching in free drive, released by the driver's service, recorded through the adapter.
    demo = tmp_path / 'teach.mcap'
    teacher = processes.start(
        'wam_sim_bridge',
        'virtual_teacher',
        ros_args=(
            *('-p', f'duration:={TEACHING[0]}', '-p', f'settle_time:={TEACHING[1]}'),
            *('-p', 'prepare_speed_fraction:=0.6'),
            *('-p', 'lead_time:=1.0', '-p', 'release_by_service:=true'),
        ),
    )
    # The teacher reports when its hands take the arms (sim time, lead_time ahead); record from then
    # (a fresh clone with the hypervisor taking half the machine took over 0.6 s of sim time to start
    # the recording) to the path's end.
    guiding = lambda: GUIDING.search(processes.log(teacher))  # noqa: E731
    assert wait_until(guiding, 120.0, spin), processes.log(teacher) + logs()
    first_pull = float(guiding().group(1))
    path_end = first_pull + TEACHING[0] + TEACHING[1]
    started = client.call('record', path=str(demo))
    assert started.success, started.message
    # Stopped once the adapter has relayed the path's end: what has arrived by the stop is recorded.
    assert wait_until(lambda: min(arms.stamps.values()) >= path_end + 0.1, 60.0, spin)
    assert client.call('stop').success
    assert wait_until(lambda: teacher.poll() is not None, 120.0, spin), processes.log(teacher)
    assert teacher.returncode == 0, processes.log(teacher) + logs()
    stamps = [m.message.header.stamp for m in read_messages(demo, topics=['/left/wam/joint_states'])]
    seconds = np.array([s.sec + 1e-9 * s.nanosec for s in stamps])
    recorded = [seconds[0], seconds[-1]]
    # Nothing lost on the way through the adapter to the recorder: every tick of the driver is there.
    assert np.max(np.diff(seconds)) < 1.5 / spec.rate_hz, np.sort(np.diff(seconds))[-5:]
    # The recorder takes a moment to start: the demonstration may lack the pull's first instants.
    assert recorded[0] <= first_pull + 0.3 and recorded[1] >= path_end - 0.05, (recorded, first_pull, path_end)
    assert 'free drive' in processes.log(cell), logs()

    # A robot-backend episode through the adapter and the driver's command interface.
    streamed, tracked = len(commands), processes.log(bridge).count('tracking')
    response = client.call(
        'learn',
        task='midpoint_via_points',
        demo_file=str(demo),
        backend='robot',
        num_updates=2,
        rollouts_per_update=2,
        seed=3,
    )
    assert response.accepted, response.message
    result = client.wait_result(response.episode_id, 240.0)
    assert result.state == 'succeeded', f'{result.message}\n{logs()}'
    assert result.updates_done == 2 and np.all(np.isfinite(result.mean_rewards))
    if spec.trajectory_action is None:
        # Streamed set-points, one per tick (counted by a reader that keeps the newest: a lower bound).
        assert len(commands) - streamed > 50, f'{len(commands) - streamed} set-points\n{logs()}'
    else:
        # The controller's goals, one per move and rollout, each tracked by the emulated controller.
        assert processes.log(bridge).count('tracking') - tracked >= 4, logs()

    # Replay the demonstration onto the arms from where the episode left them: through its start to its end.
    demos = {arm: load_joint_state_demo(demo, f'/{arm}/wam/joint_states')[1] for arm in ARMS}
    assert all(arms.gap(a, demos[a][-1]) < 0.3 and arms.gap(a, demos[a][0]) > 0.1 for a in ARMS)
    arms.watch({a: demos[a][0] for a in ARMS})
    replay = processes.start(
        'wam_dmp_node',
        'replay',
        ros_args=(
            *('-p', f'file:={demo}', '-p', 'mode:=trajectory', '-p', 'use_sim_time:=true'),
            *('-p', 'start_move_duration:=1.0'),
        ),
    )

    assert wait_until(lambda: replay.poll() is not None, 120.0, spin), processes.log(replay)
    assert replay.returncode == 0, processes.log(replay) + logs()
    # Within the start tolerance: a streamed set-point is followed with a lag.
    passed_start = {a for a in ARMS if arms.closest[a] < 0.05}
    assert passed_start == set(ARMS), f'closest to the start {arms.closest}\n{processes.log(replay)}\n{logs()}'
    assert all(arms.gap(a, demos[a][-1]) < 0.02 for a in ARMS), (
        f'{ {a: arms.gap(a, demos[a][-1]) for a in ARMS} }\n{processes.log(replay)}\n{logs()}'
    )

    # Home through the driver's own service, both arms at once.
    homes = [ros_node.create_client(Trigger, f'/{arm}/wam/go_home') for arm in ARMS]
    assert wait_until(lambda: all(h.service_is_ready() for h in homes), 10.0, spin)
    futures = [h.call_async(Trigger.Request()) for h in homes]
    assert wait_until(lambda: all(f.done() for f in futures), 60.0, spin), logs()
    assert all(f.result().success for f in futures), [f.result() for f in futures]
    assert wait_until(lambda: all(arms.gap(a, HOME_IN_LIMITS) < 0.01 for a in ARMS), 60.0, spin), logs()
    _safety_stops(ros_node, processes, cell, commander, arms, spin, logs)
    assert processes.stop(cell) == 0, logs()
    assert processes.stop(bridge) == 0, logs()


def _spin_for(seconds: float, spin) -> None:
    wait_until(lambda: False, seconds, spin)


def _stopped_short(
    arms: _Arms, spin, start: np.ndarray, goal: np.ndarray, stopped, logs, note: str = '', settle: float = 1.5
) -> None:
    """The adapter stopped the motion (stopped() true), the left arm holds still, well before the goal.

    Judged on the relayed states' stamps (the driver's time): on a loaded machine they reach the test
    late, so the stop's time is also taken from the driver's own joint_states, which are not relayed (one
    fresh-clone run saw the arm move 0.013 rad in the window; a lagging relay is suspected, not proven:
    the message now tells the lag and when the last set-point reached the driver).
    """
    assert wait_until(stopped, 15.0, spin), logs()  # a dead commander's lease: 6 s
    # The driver's own command timeout (0.5 s at most) then holds; ``settle`` (1.5 s) covers it.
    lag = arms.driver_now - arms.stamps['left']
    seen = max(arms.stamps['left'], arms.driver_now)
    assert wait_until(lambda: arms.stamps['left'] >= seen + settle, 30.0, spin), 'sim time stalled'
    before, held_from = arms.latest['left'].copy(), arms.stamps['left']
    assert wait_until(lambda: arms.stamps['left'] >= held_from + 0.6, 30.0, spin), 'sim time stalled'
    moved = float(np.max(np.abs(arms.latest['left'] - before)))
    progress = float(np.max(np.abs(arms.latest['left'] - start)) / np.max(np.abs(goal - start)))
    assert moved < 2e-3 and progress < 0.6, (
        f'moved {moved} rad in 0.6 s, {progress:.0%} of the way; the relay {lag:.3f} s behind the driver at the '
        f'stop (sim {seen:.3f} s), the last set-point seen at sim {arms.last_command:.3f} s{note}\n{logs()}'
    )


def _logged_anew(processes, proc, text: str):
    """A check of whether ``proc`` has logged ``text`` since this call."""
    seen = processes.log(proc).count(text)
    return lambda: processes.log(proc).count(text) > seen


def _left_commands(ros_node, spin):
    publisher = ros_node.create_publisher(JointTrajectory, '/left/wam/joint_trajectory', command_qos())
    assert wait_until(lambda: publisher.get_subscription_count() > 0, 10.0, spin)
    return publisher


def _slow_move(
    publisher, arms: _Arms, spin, logs, processes, adapter, duration: float = 6.0
) -> tuple[np.ndarray, np.ndarray]:
    """A slow move of the left joint 1 through the adapter (``adapter``: the process that runs it).

    Sent again only while the adapter has neither taken it (its log) nor moved the arm: a first command
    can be refused before the adapter matched its driver. A command sent again after the adapter took
    the first would start where the arm was and be refused, stopping the motion: under two CPU hogs
    and another test's cell, the test saw the arm move a second after the adapter had started it.
    """
    start = arms.latest['left'].copy()
    goal = start.copy()
    goal[0] += 0.6
    q, qd = sampled_min_jerk_move(start, goal, duration, 0.01)
    taken = _logged_anew(processes, adapter, f'left: {len(q)} points over')
    for _ in range(4):
        publisher.publish(sampled_trajectory_msg(JOINT_NAMES, duration / (len(q) - 1), q, qd))
        if wait_until(lambda: taken() or arms.gap('left', start) > 2e-3, 5.0, spin):
            break
    assert wait_until(lambda: arms.gap('left', start) > 0.02, 20.0, spin), logs()
    return start, goal


def _safety_stops(ros_node, processes, cell, commander, arms, spin, logs) -> None:
    """Cancel, a dead commanding node: each stops the motion and the driver holds."""
    publisher = _left_commands(ros_node, spin)

    # Cancel: an empty trajectory.
    start, goal = _slow_move(publisher, arms, spin, logs, processes, cell)
    stopped = _logged_anew(processes, cell, 'motion stopped: an empty trajectory')
    publisher.publish(JointTrajectory(joint_names=list(JOINT_NAMES)))
    _stopped_short(arms, spin, start, goal, stopped, logs)

    # The commanding node dies (SIGKILL) mid-motion: its liveliness lease runs out.
    assert wait_until(lambda: 'ready' in processes.log(commander), 30.0, spin), processes.log(commander)
    start = arms.latest['left'].copy()
    commander.stdin.write(b'go\n')
    commander.stdin.flush()
    assert wait_until(lambda: 'sent' in processes.log(commander), 30.0, spin), processes.log(commander)
    assert wait_until(lambda: arms.gap('left', start) > 0.02, 20.0, spin), logs()
    stopped = _logged_anew(processes, cell, 'lost its liveliness')
    os.kill(commander.pid, signal.SIGKILL)
    commander.wait(5)
    goal = start.copy()
    goal[0] -= 0.6
    _stopped_short(arms, spin, start, goal, stopped, logs)


@pytest.mark.parametrize('interface', DRIVERS)
def test_silent_joint_states_stop_the_motion(ros_node, processes, interface):
    """On the system clock, as on a real cell: the driver's physics stopped for 3 s stops a motion.

    The bridge stamps its states with the system clock and publishes no /clock, as a real driver; the
    adapter runs alone on the system clock. On sim time a stopped simulation moves no arm, and stops
    nothing (the profile test above).
    """
    spin = resting_spin(ros_node.executor_for_test)
    spec = driver_spec(interface)
    arms = _Arms(ros_node)
    ros_node.create_subscription(
        JointState,
        spec.resolve('left', spec.joint_states, DEFAULT_DRIVER_NAMESPACES),
        lambda m: setattr(arms, 'driver_now', m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec),
        NEWEST,
    )
    bridge = processes.start(
        'wam_sim_bridge',
        'sim_bridge',
        ros_args=(
            *('-p', f'driver_interface:={interface}', '-p', 'rollout_worker_process:=false'),
            *('-p', 'use_sim_clock:=false', '-p', 'home_speed_fraction:=1.0'),
        ),
    )
    # A silence of 1.5 s (the real cells' 0.5 s is the default): on the system clock, a loaded test
    # machine holds up the stand-in driver itself for half a second at times.
    adapter = processes.start(
        'wam_driver_adapter',
        'driver_adapter',
        ros_args=('-p', f'driver_interface:={interface}', '-p', f'state_timeout:={SILENCE[0]}'),
    )
    logs = lambda: processes.log(bridge)[-3000:] + processes.log(adapter)[-6000:]  # noqa: E731
    assert wait_until(lambda: len(arms.latest) == 2, 60.0, spin), logs()
    publisher = _left_commands(ros_node, spin)
    children = Path(f'/proc/{bridge.pid}/task/{bridge.pid}/children').read_text().split()
    # The spawned processes of a worker-free bridge: the physics loop and multiprocessing's resource tracker.
    physics = [int(p) for p in children if b'spawn_main' in Path(f'/proc/{p}/cmdline').read_bytes()]
    assert len(physics) == 1, children
    start, goal = _slow_move(publisher, arms, spin, logs, processes, adapter)
    stopped = _logged_anew(processes, adapter, 'joint_states silent')
    at_stop = float(np.max(np.abs(arms.latest['left'] - start)) / np.max(np.abs(goal - start)))
    os.kill(physics[0], signal.SIGSTOP)
    try:
        _spin_for(SILENCE[1], spin)
    finally:
        os.kill(physics[0], signal.SIGCONT)
        resumed = time.time()
    # The set-points streamed until the stop (state_timeout of them), queued while the physics was
    # stopped, are taken when it resumes: the arm goes there at the driver's rate limits, then holds.
    # The hold is judged from then (the driver's stamps are the system clock's), 3 s on.
    assert wait_until(lambda: arms.driver_now > resumed, 30.0, spin), logs()
    note = f'; {at_stop:.0%} of the way when the physics was stopped'
    _stopped_short(arms, spin, start, goal, stopped, logs, note, settle=3.0)
    assert processes.stop(adapter) == 0, logs()
    assert processes.stop(bridge) == 0, logs()
