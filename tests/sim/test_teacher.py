"""The virtual teacher guides both free-driven flanges along its scripted path (SPEC 1, 13)."""


import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")
from geometry_msgs.msg import PointStamped  # noqa: E402
from rclpy.qos import QoSProfile  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

from ros_harness import ProcessGroup, wait_until  # noqa: E402
from wam_dmp_node.core import kinematics as kin  # noqa: E402
from wam_sim_bridge.core.teacher import MirrorPath  # noqa: E402


def _t(stamp):
    return stamp.sec + stamp.nanosec * 1e-9


# The free-drive cell runs in real time: a stall of the 500 Hz loop on a busy two-core machine
# shows as a transient path error. Up to two fresh attempts; a real regression fails them all.
@pytest.mark.flaky(reruns=2)
def test_teacher_path_followed_within_2_cm(tmp_path):
    group = ProcessGroup(tmp_path)
    context = rclpy.context.Context()
    rclpy.init(context=context)
    node = rclpy.create_node("teacher_test", context=context)
    executor = rclpy.executors.SingleThreadedExecutor(context=context)
    executor.add_node(node)
    states = {"left": [], "right": []}
    targets = {"left": [], "right": []}
    for arm in states:
        node.create_subscription(JointState, f"/{arm}/wam/joint_states",
                                 lambda m, a=arm: states[a].append((_t(m.header.stamp), np.array(m.position))),
                                 QoSProfile(depth=100))
        node.create_subscription(PointStamped, f"/{arm}/wam/teacher_target",
                                 lambda m, a=arm: targets[a].append(
                                     (_t(m.header.stamp), np.array([m.point.x, m.point.y, m.point.z]))),
                                 QoSProfile(depth=100))
    try:
        group.start("wam_sim_bridge", "sim_bridge")
        teacher = group.start("wam_sim_bridge", "virtual_teacher", ros_args=("-p", "duration:=5.0", "-p", "prepare_speed_fraction:=0.6"))
        assert wait_until(lambda: teacher.poll() is not None, 60.0,
                          poll=lambda: executor.spin_once(timeout_sec=0.01)), group.log(teacher)
        assert teacher.returncode == 0, group.log(teacher)
        executor.spin_once(timeout_sec=0.1)
        path = MirrorPath(duration=5.0)
        cell = kin.Cell()
        for b, arm in enumerate(("left", "right")):
            tt = np.array([t for t, _ in targets[arm]])
            xt = np.array([x for _, x in targets[arm]])
            assert len(tt) > 100  # the test subscriber may drop some under load; enough to align
            # The published targets are the scripted path: both hands, mirror images.
            np.testing.assert_allclose(xt[0], path.targets(0.0)[0][b], atol=0.02)
            js = [(t, q) for t, q in states[arm] if tt[0] <= t <= tt[0] + path.duration]
            q = np.array([q for _, q in js])
            x = kin.flange_positions(q, cell.base(arm))
            target_at = np.stack([np.interp([t for t, _ in js], tt, xt[:, i]) for i in range(3)], axis=-1)
            err = np.linalg.norm(x - target_at, axis=-1)
            print(f"{arm}: flange-to-path error mean {err.mean() * 1e3:.2f} mm, max {err.max() * 1e3:.2f} mm")
            assert err.max() < 0.02
            # It really travelled the path (not a hold at the start).
            assert np.linalg.norm(x[-1] - path.targets(path.duration)[0][b]) < 0.02
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=context)
        group.stop_all()
