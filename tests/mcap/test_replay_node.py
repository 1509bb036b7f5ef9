"""The replay node as a process: recorded timing, remap, and the trajectory mode (docs/design.md §10)."""

import numpy as np
from rclpy.qos import QoSProfile, QoSReliabilityPolicy
from ros_harness import wait_until
from ros_helpers import spin_for
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from wam_cell_description.kinematics import HOME, Cell, mirror_joint_map
from wam_cell_description.motion import sampled_min_jerk_move
from wam_dmp_node.core.files.mcap_writer import McapRecordingWriter

NAMES = [f'wam_j{i}' for i in range(1, 8)]
T0 = 1_750_000_000_000_000_000


def joint_state(k: int, ns: int, q, qd) -> dict:
    return {
        'header': {'stamp': {'sec': ns // 10**9, 'nanosec': ns % 10**9}, 'frame_id': str(k)},
        'name': NAMES,
        'position': list(q),
        'velocity': list(qd),
        'effort': [],
    }


def run_to_exit(processes, ros_node, proc, timeout: float) -> int:
    spin = lambda: ros_node.executor_for_test.spin_once(timeout_sec=0.01)  # noqa: E731
    assert wait_until(lambda: proc.poll() is not None, timeout, poll=spin), processes.log(proc)
    spin_for(ros_node, 0.3)
    return proc.returncode


def test_topics_mode_keeps_recorded_timing_and_remaps(processes, ros_node, tmp_path):
    # 500 Hz with a few longer gaps: the replay must follow the recording, not a fixed rate.
    gaps_ns = np.full(600, 2_000_000, dtype=np.int64)
    gaps_ns[::97] = 7_000_000
    log_ns = T0 + np.concatenate([[0], np.cumsum(gaps_ns)])
    path = tmp_path / 'demo.mcap'
    with McapRecordingWriter(path) as writer:
        writer.add_topic('/left/wam/joint_states', 'sensor_msgs/msg/JointState', [{'reliability': 'reliable'}])
        for k, ns in enumerate(log_ns.tolist()):
            q = np.sin(0.01 * k + np.arange(7))
            writer.write_message('/left/wam/joint_states', joint_state(k, ns, q, -q), ns)

    received = []
    ros_node.create_subscription(
        JointState,
        '/replay_test/joint_states',
        lambda msg, info: received.append((info['received_timestamp'], msg)),
        QoSProfile(depth=1000, reliability=QoSReliabilityPolicy.RELIABLE),
    )
    proc = processes.start(
        'wam_dmp_node',
        'replay',
        ros_args=(
            '-p',
            f'file:={path}',
            '-p',
            'rate:=1.0',
            '-p',
            'delay:=2.0',
            '-p',
            "remap:=['/left/wam/joint_states:=/replay_test/joint_states']",
        ),
    )
    assert run_to_exit(processes, ros_node, proc, 20.0) == 0
    # The replay waited for our acknowledgements: everything sent is in our reader's queue.
    wait_until(
        lambda: len(received) >= log_ns.size, 10.0, poll=lambda: ros_node.executor_for_test.spin_once(timeout_sec=0.01)
    )

    assert [int(m.header.frame_id) for _, m in received] == list(range(log_ns.size))
    for k, (_, msg) in enumerate(received):
        assert list(msg.position) == np.sin(0.01 * k + np.arange(7)).tolist()
    arrival = np.array([t for t, _ in received], dtype=np.int64)
    error_s = (np.diff(arrival) - np.diff(log_ns)) * 1e-9
    # Generous bound for a loaded CI machine; benchmarks/bench_recorder.py reports p50/p95.
    assert np.percentile(np.abs(error_s), 95) < 0.01


def test_trajectory_mode_reproduces_the_demo(processes, ros_node, tmp_path):
    dt, n = 0.01, 150
    t = dt * np.arange(n)
    demo = {
        arm: (0.3 * np.sin(t[:, None] + np.arange(7) + a), 0.3 * np.cos(t[:, None] + np.arange(7) + a))
        for a, arm in enumerate(['left', 'right'])
    }
    path = tmp_path / 'demo.mcap'
    with McapRecordingWriter(path) as writer:
        for arm in demo:
            writer.add_topic(f'/{arm}/wam/joint_states', 'sensor_msgs/msg/JointState')
        for k in range(n):
            ns = T0 + int(round(t[k] * 1e9))
            for arm, (q, qd) in demo.items():
                writer.write_message(f'/{arm}/wam/joint_states', joint_state(k, ns, q[k], qd[k]), ns)

    commands = {}
    for arm in demo:
        ros_node.create_subscription(
            JointTrajectory, f'/{arm}/wam/joint_trajectory', lambda msg, arm=arm: commands.setdefault(arm, msg), 10
        )
    # The left arm is away from the demonstration start, the right one already at it.
    measured = {'left': demo['left'][0][0] + 0.2, 'right': demo['right'][0][0]}
    state_pubs = {arm: ros_node.create_publisher(JointState, f'/{arm}/wam/joint_states', 10) for arm in demo}
    ros_node.create_timer(
        0.02,
        lambda: [
            pub.publish(JointState(name=NAMES, position=measured[arm].tolist())) for arm, pub in state_pubs.items()
        ],
    )
    proc = processes.start(
        'wam_dmp_node',
        'replay',
        ros_args=(
            '-p',
            f'file:={path}',
            '-p',
            'mode:=trajectory',
            '-p',
            'trajectory_dt:=0.05',
            '-p',
            'start_move_duration:=0.5',
            '-p',
            'wait_for_subscribers:=10.0',
        ),
    )
    assert run_to_exit(processes, ros_node, proc, 20.0) == 0

    assert set(commands) == {'left', 'right'}
    for arm, msg in commands.items():
        q, qd = demo[arm]
        assert list(msg.joint_names) == NAMES
        times = np.array([p.time_from_start.sec + p.time_from_start.nanosec * 1e-9 for p in msg.points])
        assert np.all(np.diff(times) > 0)
        points = msg.points
        shift = 0.0
        if arm == 'left':
            # A move from the measured pose comes first, at rest.
            assert np.allclose(points[0].positions, measured['left'])
            assert np.allclose(points[0].velocities, 0.0) and times[0] == 0.0
            # The move takes start_move_duration, or longer where half the velocity limits need it.
            from wam_cell_description.kinematics import VELOCITY_LIMITS

            shift = max(0.5, 1.5 * float(np.max(0.2 / (0.5 * VELOCITY_LIMITS))))
            points, times = points[1:], times[1:]
        demo_times = times - shift
        assert abs(demo_times[0]) < 1e-9 and abs(demo_times[-1] - t[-1]) < 1e-9
        # trajectory_dt apart; the last sample is always kept, at least half of it after.
        assert np.all(np.diff(demo_times)[:-1] >= 0.05 - 1e-9)
        assert np.diff(demo_times)[-1] >= 0.025 - 1e-9
        for p, ti in zip(points, demo_times):
            k = int(round(ti / dt))
            assert np.allclose(p.positions, q[k]) and np.allclose(p.velocities, qd[k])


def test_trajectory_mode_refuses_a_demonstration_that_brings_the_hands_together(processes, ros_node, tmp_path):
    cell, dt = Cell(), 0.01
    left = sampled_min_jerk_move(HOME, np.array([0.0, 1.4, 0.0, 0.2, 0.0, 0.0, 0.0]), 2.0, dt)[0]
    demo = {'left': left, 'right': mirror_joint_map(left, cell)}
    path = tmp_path / 'together.mcap'
    with McapRecordingWriter(path) as writer:
        for arm in demo:
            writer.add_topic(f'/{arm}/wam/joint_states', 'sensor_msgs/msg/JointState')
        for k in range(len(left)):
            ns = T0 + k * 10_000_000
            for arm, q in demo.items():
                writer.write_message(f'/{arm}/wam/joint_states', joint_state(k, ns, q[k], np.zeros(7)), ns)
    commands = []
    for arm in demo:
        ros_node.create_subscription(JointTrajectory, f'/{arm}/wam/joint_trajectory', commands.append, 10)
    proc = processes.start('wam_dmp_node', 'replay', ros_args=('-p', f'file:={path}', '-p', 'mode:=trajectory'))
    assert run_to_exit(processes, ros_node, proc, 20.0) != 0
    log = processes.log(proc)
    assert 'would collide' in log and 'left wam_link' in log and 'right wam_link' in log, log
    assert commands == []  # nothing reached the arms
