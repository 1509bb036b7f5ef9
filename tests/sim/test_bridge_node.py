"""The sim_bridge node as a process: rate, command rejection (docs/design.md §11), rollouts service, shutdown."""

import functools
import signal
import time

import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')
from builtin_interfaces.msg import Duration  # noqa: E402
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from ros_harness import ProcessGroup, wait_until  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import String  # noqa: E402
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint  # noqa: E402

from wam_bringup.cell_client import wait_answered  # noqa: E402
from wam_cell_description import kinematics as kin  # noqa: E402
from wam_learning_msgs.msg import BimanualTrajectory  # noqa: E402
from wam_learning_msgs.srv import ExecuteRollouts  # noqa: E402

NAMES = list(kin.JOINT_NAMES)


def _dur(t):
    return Duration(sec=int(t), nanosec=int(round((t - int(t)) * 1e9)))


class Client:
    def __init__(self):
        self.context = rclpy.context.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node('sim_bridge_test', context=self.context)
        self.executor = rclpy.executors.SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.states = {'left': [], 'right': []}
        self.rejections = []
        for arm in self.states:
            self.node.create_subscription(
                JointState,
                f'/{arm}/wam/joint_states',
                lambda m, a=arm: self.states[a].append((time.monotonic(), np.array(m.position))),
                QoSProfile(depth=100),
            )
        self.node.create_subscription(
            String,
            '/sim_bridge/rejections',
            lambda m: self.rejections.append(m.data),
            QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL),
        )
        self.pub = self.node.create_publisher(JointTrajectory, '/left/wam/joint_trajectory', 10)
        self.rollouts = self.node.create_client(ExecuteRollouts, '/sim_bridge/execute_rollouts')

    def spin(self, seconds):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.01)

    def call(self, request, timeout=30.0):
        future = self.rollouts.call_async(request)
        assert wait_until(future.done, timeout, poll=lambda: self.executor.spin_once(timeout_sec=0.01))
        return future.result()

    def close(self):
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)


@pytest.fixture(scope='module')
def bridge(tmp_path_factory):
    group = ProcessGroup(tmp_path_factory.mktemp('sim_bridge'))
    proc = group.start('wam_sim_bridge', 'sim_bridge')
    client = Client()
    try:
        assert wait_until(
            lambda: len(client.states['left']) > 50 and len(client.states['right']) > 50,
            30.0,
            poll=lambda: client.executor.spin_once(timeout_sec=0.05),
        ), group.log(proc)
        # A command published before the bridge's reader is matched is lost (a run under two CPU hogs
        # lost the first one: no rejection came).
        assert wait_until(
            lambda: client.pub.get_subscription_count() > 0,
            30.0,
            poll=lambda: client.executor.spin_once(timeout_sec=0.05),
        ), group.log(proc)
        poll = lambda: client.executor.spin_once(timeout_sec=0.01)  # noqa: E731
        # Readiness is an answer (a reply sent before the server's writer matches this client is lost).
        refused = functools.partial(ExecuteRollouts.Request, sample_dt=0.01)  # no rollouts
        assert wait_answered(client.rollouts, refused, 30.0, lambda p, t: wait_until(p, t, poll=poll)), group.log(proc)
        yield group, proc, client
    finally:
        client.close()
        group.stop_all()


def test_joint_states_on_the_sim_time_grid(bridge):
    """Stamps are the ticks' sim times k * 2 ms, increasing; and sim time advances (rates are benchmarks)."""
    _, _, client = bridge
    stamps = {'left': [], 'right': []}
    for arm in stamps:
        client.node.create_subscription(
            JointState,
            f'/{arm}/wam/joint_states',
            lambda m, a=arm: stamps[a].append(m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec),
            QoSProfile(depth=1000),
        )
    assert wait_until(lambda: min(len(s) for s in stamps.values()) >= 200, 60.0, poll=lambda: client.spin(0.05))
    for arm, ns in stamps.items():
        ns = np.array(ns, dtype=np.int64)
        assert np.all(ns % 2_000_000 == 0), arm
        assert np.all(np.diff(ns) > 0), arm
        assert ns[-1] - ns[0] >= 199 * 2_000_000


def _traj(times, positions, velocities=None):
    msg = JointTrajectory(joint_names=NAMES)
    for i, t in enumerate(times):
        pt = JointTrajectoryPoint(positions=[float(x) for x in positions[i]], time_from_start=_dur(t))
        if velocities is not None:
            pt.velocities = [float(x) for x in velocities[i]]
        msg.points.append(pt)
    return msg


def _bad_commands(q):
    far = q.copy()
    far[0] += 0.3
    out_of_limits = q.copy()
    out_of_limits[5] = 1.7
    msgs = {}
    m = _traj([0.0, 1.0], [q, q])
    m.joint_names = []
    msgs['joint names empty'] = m
    m = _traj([0.0, 1.0], [q, q])
    m.joint_names = NAMES[:6] + ['elbow']
    msgs['unknown joint names'] = m
    m = _traj([0.0, 1.0], [q, q])
    m.points = []
    msgs['no points'] = m
    msgs['not strictly increasing'] = _traj([0.0, 1.0, 1.0], [q, q, q])
    m = _traj([0.0, 1.0], [q, q])
    m.points[1].positions = list(q[:6])
    msgs['array sizes wrong'] = m
    m = _traj([0.0, 1.0], [q, q])
    m.points[1].positions = [float('nan')] * 7
    msgs['NaN/inf'] = m
    msgs['outside the joint limits'] = _traj([0.0, 5.0], [q, out_of_limits])
    msgs['velocity over the limit'] = _traj([0.0, 1.0], [q, q], velocities=[np.zeros(7), np.full(7, 3.0)])
    msgs['first point too far'] = _traj([0.0, 2.0], [far, far])
    return msgs


@pytest.mark.parametrize('reason', list(_bad_commands(np.zeros(7))))
def test_invalid_command_rejected_with_reason_and_arm_holds(bridge, reason):
    group, proc, client = bridge
    q = client.states['left'][-1][1]
    n_rej = len(client.rejections)
    mark = time.monotonic()
    client.pub.publish(_bad_commands(q)[reason])
    assert wait_until(
        lambda: len(client.rejections) > n_rej, 10.0, poll=lambda: client.executor.spin_once(timeout_sec=0.01)
    )
    assert client.rejections[-1].startswith('left:') and reason in client.rejections[-1]
    client.spin(0.5)
    moved = max(np.abs(p - q).max() for t, p in client.states['left'] if t > mark)
    assert moved < 1e-3
    assert reason in group.log(proc)  # logged with its reason too


def _rollout(q_left, duration=1.0):
    t = np.linspace(0.0, duration, 51)
    s = t / duration
    amp = 0.3 * s**3 * (10 - 15 * s + 6 * s**2)
    left = _traj(t, [q_left + a for a in amp])
    right_q = kin.mirror_joint_map(q_left)
    right = _traj(t, [right_q - a for a in amp])
    return BimanualTrajectory(left=left, right=right)


def test_execute_rollouts_returns_measured_trajectories(bridge):
    _, _, client = bridge
    req = ExecuteRollouts.Request(sample_dt=0.02)
    q = np.array([1.2, 0.5, 0.2, 1.5, 0.1, 0.2, 0.1])
    bad = _rollout(q)
    bad.left.points[2].positions = [float('inf')] * 7
    req.rollouts = [_rollout(q), bad, BimanualTrajectory(left=_rollout(q).left)]
    res = client.call(req)
    assert res.success, res.message
    assert list(res.valid) == [True, False, True]
    assert 'NaN/inf' in res.rollout_messages[1]
    assert len(res.measured[0].left.points) == 51 and len(res.measured[0].right.points) == 51
    assert res.tracking_rms[0] < 0.01 and res.tracking_rms[2] < 0.01
    end = np.array(res.measured[0].left.points[-1].positions)
    np.testing.assert_allclose(end, q + 0.3, atol=0.01)


@pytest.mark.parametrize('sample_dt, rollouts, words', [(0.01, [], 'no rollouts'), (-1.0, None, 'sample_dt')])
def test_malformed_rollout_request_fails_with_message(bridge, sample_dt, rollouts, words):
    _, _, client = bridge
    req = ExecuteRollouts.Request(sample_dt=sample_dt)
    req.rollouts = rollouts if rollouts is not None else [_rollout(np.array([1.2, 0.5, 0.2, 1.5, 0.1, 0.2, 0.1]))]
    res = client.call(req)
    assert not res.success and words in res.message


def test_sigterm_exits_cleanly(tmp_path):
    group = ProcessGroup(tmp_path)
    try:
        proc = group.start(
            'wam_sim_bridge', 'sim_bridge', ros_args=('-p', 'arms:=[left]', '-p', 'namespaces:=[/solo/wam]')
        )
        assert wait_until(lambda: 'sim_bridge: arms' in group.log(proc), 30.0)
        assert group.stop(proc, signal.SIGTERM, timeout=10.0) == 0
    finally:
        group.stop_all()
