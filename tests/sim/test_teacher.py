"""The virtual teacher's demonstration is a function of sim time: the same on a quiet and on a loaded machine.

Two demonstrations are recorded by the real recorder (on sim time) from the real bridge and teacher:
one on the machine as it is, one while two CPU hogs run. Their flange paths, tick by tick from the
path's start, agree within 1 mm; both follow the scripted path; both refit with a small error.
"""

import signal
import subprocess
import sys

import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')
from nav_msgs.msg import Path  # noqa: E402
from rclpy.time import Time  # noqa: E402
from ros_harness import resting_spin, wait_until  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

from wam_cell_description import kinematics as kin  # noqa: E402
from wam_dmp_node.core.files.demo_sources import demonstration_from_samples  # noqa: E402
from wam_dmp_node.core.files.mcap_reader import read_messages  # noqa: E402
from wam_dmp_node.core.learning.parameters import config_with_defaults, fit_parameters  # noqa: E402
from wam_sim_bridge.core.teacher import MirrorPath  # noqa: E402

ARMS = ('left', 'right')
DURATION, SETTLE, DT = 3.0, 0.5, 0.002
TEACHER_ARGS = ('-p', f'duration:={DURATION}', '-p', f'settle_time:={SETTLE}', '-p', 'prepare_speed_fraction:=0.6')


def _record(ros_node, cell_client, processes, folder, label: str) -> tuple[float, dict]:
    """One demonstration: (path start in sim time, arm -> recording file of it)."""
    spin = resting_spin(ros_node.executor_for_test)
    bridge = processes.start('wam_sim_bridge', 'sim_bridge')
    recorder = processes.start(
        'wam_dmp_node', 'recorder', ros_args=('-p', f'output_dir:={folder}', '-p', 'use_sim_time:=true')
    )
    states, paths = {}, []
    subs = [
        ros_node.create_subscription(JointState, f'/{a}/wam/joint_states', lambda m, a=a: states.__setitem__(a, m), 10)
        for a in ARMS
    ]
    subs.append(ros_node.create_subscription(Path, '/left/wam/teacher_path', paths.append, 10))
    client = cell_client(('record', 'stop'))
    try:
        assert wait_until(lambda: len(states) == 2, 60.0, spin), processes.log(bridge)
        assert client.wait_answering(client.clients, 60.0), processes.log(recorder)
        demo = folder / f'{label}.mcap'
        started = client.call('record', 30.0, path=str(demo), topics=[f'/{a}/wam/joint_states' for a in ARMS])
        assert started.success, processes.log(recorder)
        teacher = processes.start('wam_sim_bridge', 'virtual_teacher', ros_args=TEACHER_ARGS)
        assert wait_until(lambda: teacher.poll() is not None, 180.0, spin), processes.log(teacher)
        assert teacher.returncode == 0, processes.log(teacher)
        assert client.call('stop', 30.0).success, processes.log(recorder)
        assert wait_until(lambda: bool(paths), 5.0, spin)
        t0 = Time.from_msg(paths[-1].poses[0].header.stamp).nanoseconds * 1e-9
    finally:
        for sub in subs:
            ros_node.destroy_subscription(sub)
        for proc in (recorder, bridge):
            assert processes.stop(proc) == 0, processes.log(proc)
    return t0, demo


def _guided(demo, t0: float) -> dict:
    """Arm -> (ticks after the path start, positions, velocities) over the path and its settle time."""
    out = {}
    k0 = round(t0 / DT)
    for arm in ARMS:
        ticks, q, qd = [], [], []
        for rec in read_messages(demo, topics=[f'/{arm}/wam/joint_states']):
            stamp = rec.message.header.stamp
            k = round((stamp.sec + 1e-9 * stamp.nanosec) / DT) - k0
            if 0 <= k <= (DURATION + SETTLE) / DT:
                ticks.append(k)
                q.append(np.array(rec.message.position))
                qd.append(np.array(rec.message.velocity))
        out[arm] = (np.array(ticks), np.array(q), np.array(qd))
    return out


def _flange_ticks(guided: dict) -> dict:
    """Arm -> {tick after the path start: flange position}."""
    cell = kin.Cell()
    return {arm: dict(zip(ticks, kin.flange_positions(q, cell.base(arm)))) for arm, (ticks, q, _) in guided.items()}


def test_demonstration_is_the_same_under_two_cpu_hogs(ros_node, cell_client, processes, tmp_path):
    quiet_t0, quiet = _record(ros_node, cell_client, processes, tmp_path, 'quiet')
    hogs = [subprocess.Popen([sys.executable, '-c', 'while 1: pass']) for _ in range(2)]
    try:
        loaded_t0, loaded = _record(ros_node, cell_client, processes, tmp_path, 'loaded')
    finally:
        for hog in hogs:
            hog.send_signal(signal.SIGKILL)
            hog.wait(5)
    guided = {'quiet': _guided(quiet, quiet_t0), 'loaded': _guided(loaded, loaded_t0)}
    a, b = _flange_ticks(guided['quiet']), _flange_ticks(guided['loaded'])
    path = MirrorPath(duration=DURATION)
    n_ticks = int(round((DURATION + SETTLE) / DT)) + 1
    for i, arm in enumerate(ARMS):
        # The recorder lost nothing: every tick of the guided motion is in both files.
        assert len(a[arm]) == n_ticks and len(b[arm]) == n_ticks, (len(a[arm]), len(b[arm]), n_ticks)
        ticks = sorted(a[arm])
        xa, xb = np.array([a[arm][k] for k in ticks]), np.array([b[arm][k] for k in ticks])
        gap = np.linalg.norm(xa - xb, axis=1)
        print(f'{arm}: quiet vs loaded flange gap max {gap.max() * 1e3:.4f} mm')
        assert gap.max() < 1e-3
        # Both follow the scripted path (the hand's spring lags it a little) and reach its end.
        target = path.targets(np.array(ticks) * DT)[0][:, i]
        error = np.linalg.norm(xa - target, axis=1)
        print(f'{arm}: flange-to-path error mean {error.mean() * 1e3:.2f} mm, max {error.max() * 1e3:.2f} mm')
        assert error.max() < 0.02
        assert np.linalg.norm(xa[-1] - target[-1]) < 0.01
    # The guided motion as a demonstration (10 basis functions, 20 ms grid) refits closely.
    for label, arms in guided.items():
        for arm, (ticks, q, qd) in arms.items():
            demo = demonstration_from_samples(ticks * DT, q, kin.JOINT_NAMES, 0.02, qd)
            _, rms = fit_parameters(demo, config_with_defaults())
            print(f'{label} {arm}: refit RMS {rms:.5f} rad')
            assert rms <= 0.01
