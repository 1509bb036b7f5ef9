"""What a driver's client feels of the live sim bridge's 500 Hz: lateness, missing ticks, real-time factor.

Starts the installed ``sim_bridge`` (optionally the whole sim profile's load: rollout batches, the
recorder and the virtual teacher; two CPU hogs; or a flood of 1000 joint_trajectory commands a
second), subscribes to both arms' joint_states from this separate process and, for every message,
takes its DDS source time (when the bridge wrote it) and the middleware's receive time (rclpy
MessageInfo ``source_timestamp`` and ``received_timestamp``). Stamps are the ticks' sim times k dt,
so tick k's expected wall time is ``offset + k dt`` with the offset the earliest seen; lateness is
how much later than that a message was written (the targets) or received (reported beside: it adds
this subscriber's own scheduling on a loaded machine), p50 / p99 / max; a tick is missing when its
stamp never arrives, and the real-time factor is sim time over wall time.
Prints one line per scenario and writes benchmarks/results/joint_state_lateness.json.

Usage: python benchmarks/bench_joint_state_lateness.py [--seconds 30] [--scenarios idle,hogs,...]
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import random
import signal
import struct
import subprocess
import sys
import tempfile
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
RESULTS = ROOT / 'benchmarks' / 'results'
INSTALL = ROOT / 'ros_ws' / 'install'
ARMS = ('left', 'right')
TARGETS = {'idle': (2.5, 10.0), 'loaded': (4.0, None)}  # (p99 ms, max ms)
SCENARIOS = ('idle', 'idle_rt', 'profile', 'profile_rt', 'hogs', 'hogs_rt', 'flood', 'flood_rt')


def _exe(package: str, name: str) -> str:
    return str(INSTALL / package / 'lib' / package / name)


def _start(cmd: list[str]) -> subprocess.Popen:
    return subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)


def _stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=5)


def lateness_figures(received_ns: np.ndarray, stamps_ns: np.ndarray, dt: float) -> dict:
    """Lateness (ms) of each message against the tick grid, missing ticks and real-time factor."""
    ticks = np.round(stamps_ns * 1e-9 / dt).astype(np.int64)
    order = np.argsort(ticks)
    ticks, received = ticks[order], received_ns[order] * 1e-9
    expected = ticks * dt
    offset = np.min(received - expected)
    late_ms = (received - expected - offset) * 1e3
    span = int(ticks[-1] - ticks[0]) + 1
    return {
        'messages': int(len(ticks)),
        'missing_ticks': int(span - len(np.unique(ticks))),
        'lateness_p50_ms': float(np.percentile(late_ms, 50)),
        'lateness_p99_ms': float(np.percentile(late_ms, 99)),
        'lateness_max_ms': float(np.max(late_ms)),
        'real_time_factor': float((ticks[-1] - ticks[0]) * dt / (received[-1] - received[0])),
    }


def _recorded_missing_ticks(folder: pathlib.Path) -> dict:
    """Per arm: ticks between the first and last recorded joint_states that the recorder lacks."""
    from wam_dmp_node.core.files.mcap_reader import read_messages

    files = sorted(folder.glob('*.mcap'))
    missing = {}
    for arm in ARMS:
        stamps = [rec.message.header.stamp for rec in read_messages(files[-1], topics=[f'/{arm}/wam/joint_states'])]
        ticks = np.unique([round((s.sec + 1e-9 * s.nanosec) / 0.002) for s in stamps])
        missing[arm] = int(ticks[-1] - ticks[0] + 1 - len(ticks))
    return missing


def _rollout_request(srv_type):
    """A batch of 10 smooth one-second two-arm rollouts, as the learner's sim backend sends."""
    from builtin_interfaces.msg import Duration
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

    from wam_learning_msgs.msg import BimanualTrajectory

    req = srv_type.Request()
    t = np.linspace(0.0, 1.0, 101)
    s = 10 * t**3 - 15 * t**4 + 6 * t**5
    q0 = np.array([1.2, 0.5, 0.2, 1.5, 0.1, 0.2, 0.1])
    for _ in range(10):
        r = BimanualTrajectory()
        for arm, sign in (('left', 1.0), ('right', -1.0)):
            jt = JointTrajectory(joint_names=[f'wam_j{i}' for i in range(1, 8)])
            base = (
                q0 if arm == 'left' else q0 * np.array([-1, 1, -1, 1, -1, 1, -1]) + np.array([np.pi, 0, 0, 0, 0, 0, 0])
            )
            for ti, si in zip(t, s):
                jt.points.append(
                    JointTrajectoryPoint(
                        positions=(base + sign * 0.3 * si).tolist(),
                        time_from_start=Duration(sec=int(ti), nanosec=int(round((ti % 1) * 1e9)) % 1_000_000_000),
                    )
                )
            setattr(r, arm, jt)
        req.rollouts.append(r)
    req.sample_dt = 0.01
    return req


def run(scenario: str, seconds: float) -> dict:
    """Measure one scenario: idle, profile (rollouts + recorder + teacher) or hogs; ``_rt`` = SCHED_FIFO."""
    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState

    os.environ.setdefault('ROS_DOMAIN_ID', str(random.randint(1, 100)))
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    load, realtime = scenario.removesuffix('_rt'), scenario.endswith('_rt')
    bridge_args = ['--ros-args', '-p', f'realtime_priority:={50 if realtime else 0}']
    procs = [_start([_exe('wam_sim_bridge', 'sim_bridge'), *bridge_args])]
    context = rclpy.context.Context()
    rclpy.init(context=context)
    node = rclpy.create_node('joint_state_lateness_bench', context=context)
    samples = {a: [] for a in ARMS}
    qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    subscriptions = {}
    for arm in ARMS:

        def on_state(raw: bytes, info, arm=arm):
            # Serialized CDR: a 4-byte encapsulation header, then header.stamp (int32 sec, uint32
            # nanosec). Reading the stamp alone, and taking every waiting message in one callback,
            # keeps this instrument light on a loaded machine.
            while True:
                sec, nanosec = struct.unpack_from('<iI', raw, 4)
                samples[arm].append(
                    (info['source_timestamp'], info['received_timestamp'], sec * 1_000_000_000 + nanosec)
                )
                sub = subscriptions[arm]
                with sub.handle:
                    taken = sub.handle.take_message(sub.msg_type, True)
                if taken is None:
                    return
                raw, info = taken

        subscriptions[arm] = node.create_subscription(JointState, f'/{arm}/wam/joint_states', on_state, qos, raw=True)
    executor = rclpy.executors.SingleThreadedExecutor(context=context)
    executor.add_node(node)
    recording = tempfile.mkdtemp(prefix='lateness_bench_')
    try:
        deadline = time.monotonic() + 60.0
        while min(len(v) for v in samples.values()) < 500 and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        if min(len(v) for v in samples.values()) < 500:
            raise RuntimeError('sim_bridge joint_states did not arrive within 60 s')
        if load == 'profile':
            procs.append(
                _start(
                    [
                        _exe('wam_dmp_node', 'recorder'),
                        '--ros-args',
                        '-p',
                        f'output_dir:={recording}',
                        '-p',
                        'use_sim_time:=true',
                        '-p',
                        'autostart:=true',
                    ]
                )
            )
            procs.append(
                _start([_exe('wam_sim_bridge', 'virtual_teacher'), '--ros-args', '-p', f'duration:={seconds}'])
            )
            # The learner's part: batch after batch, from a process of its own (not this instrument).
            procs.append(_start([sys.executable, __file__, '--rollout-load', str(seconds + 5.0)]))
        elif load == 'hogs':
            procs += [_start([sys.executable, '-c', 'while 1: pass']) for _ in range(2)]
        elif load == 'flood':  # 1000 joint_trajectory commands a second on the left arm
            procs.append(_start([sys.executable, __file__, '--flood-load', str(seconds + 5.0)]))
        for arm in ARMS:
            samples[arm].clear()
        t0 = time.monotonic()
        while time.monotonic() - t0 < seconds:
            executor.spin_once(timeout_sec=0.01)
        for _ in range(20):  # the last messages still in the queue
            executor.spin_once(timeout_sec=0.005)
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=context)
        for proc in reversed(procs):
            _stop(proc)
    result = {'scenario': scenario, 'seconds': seconds, 'realtime_priority': realtime}
    if load == 'profile':
        result['recorder_missing_ticks'] = _recorded_missing_ticks(pathlib.Path(recording))
    for arm in ARMS:
        arr = np.array(samples[arm], dtype=np.int64)
        result[arm] = lateness_figures(arr[:, 0], arr[:, 2], 0.002)
        result[arm]['received'] = lateness_figures(arr[:, 1], arr[:, 2], 0.002)
    p99_target, max_target = TARGETS['idle' if load == 'idle' else 'loaded']
    result['target'] = f'p99 <= {p99_target} ms' + (f', max <= {max_target} ms' if max_target else ', no tick missing')
    result['met'] = all(result.get('recorder_missing_ticks', {}).get(a, 0) == 0 for a in ARMS) and all(
        result[a]['lateness_p99_ms'] <= p99_target
        and (result[a]['lateness_max_ms'] <= max_target if max_target else result[a]['missing_ticks'] == 0)
        for a in ARMS
    )
    return result


def describe(result: dict) -> str:
    parts = [f'{result["scenario"]:<10}']
    for arm in ARMS:
        f, r = result[arm], result[arm]['received']
        parts.append(
            f'{arm}: p50 {f["lateness_p50_ms"]:.2f} p99 {f["lateness_p99_ms"]:.2f} max {f["lateness_max_ms"]:.1f} ms '
            f'(received p99 {r["lateness_p99_ms"]:.2f} max {r["lateness_max_ms"]:.1f}), '
            f'{f["missing_ticks"]} missing, RTF {f["real_time_factor"]:.4f}'
        )
    if 'recorder_missing_ticks' in result:
        parts.append(f'recorder missing {result["recorder_missing_ticks"]}')
    parts.append(f'[{result["target"]}: {"met" if result["met"] else "MISSED"}]')
    return '  '.join(parts)


def rollout_load(seconds: float) -> None:
    """Send execute_rollouts batches back to back for ``seconds`` (the load of a sim-backend episode)."""
    import rclpy

    from wam_learning_msgs.srv import ExecuteRollouts

    rclpy.init()
    node = rclpy.create_node('rollout_load')
    client = node.create_client(ExecuteRollouts, '/sim_bridge/execute_rollouts')
    request = _rollout_request(ExecuteRollouts)
    end = time.monotonic() + seconds
    if client.wait_for_service(timeout_sec=30.0):
        while time.monotonic() < end:
            future = client.call_async(request)
            rclpy.spin_until_future_complete(node, future, timeout_sec=max(0.1, end - time.monotonic()))
    node.destroy_node()
    rclpy.try_shutdown()


def flood_load(seconds: float) -> None:
    """Publish 1000 joint_trajectory commands a second to the left arm: 9 of 10 invalid (NaN), 1 a small move."""
    import rclpy
    from trajectory_msgs.msg import JointTrajectory

    from wam_cell_description.kinematics import JOINT_NAMES
    from wam_cell_description.motion import sampled_min_jerk_move
    from wam_cell_description.ros.conversions import trajectory_msg
    from wam_sim_bridge.core.world import default_start

    rclpy.init()
    node = rclpy.create_node('flood_load')
    publisher = node.create_publisher(JointTrajectory, '/left/wam/joint_trajectory', 10)
    start = default_start()
    step = np.array([0.02, 0.02, 0.02, -0.02, 0.02, 0.02, 0.02])
    positions, velocities = sampled_min_jerk_move(start, start + step, 0.4, 0.02)
    valid = trajectory_msg(JOINT_NAMES, np.linspace(0.0, 0.4, len(positions)), positions, velocities)
    invalid = trajectory_msg(JOINT_NAMES, np.linspace(0.0, 0.4, len(positions)), positions, velocities)
    invalid.points[3].positions[2] = float('nan')
    end = time.monotonic() + seconds
    sent = 0
    while time.monotonic() < end:
        second = time.monotonic()
        for i in range(1000):
            publisher.publish(valid if i % 10 == 9 else invalid)
            sent += 1
            time.sleep(max(0.0, second + (i + 1) / 1000.0 - time.monotonic()))
    print(f'flood: {sent} commands in {seconds:g} s', file=sys.stderr)
    node.destroy_node()
    rclpy.try_shutdown()


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--seconds', type=float, default=30.0)
    parser.add_argument('--scenarios', default=','.join(SCENARIOS))
    parser.add_argument('--rollout-load', type=float, metavar='SECONDS', help=argparse.SUPPRESS)
    parser.add_argument('--flood-load', type=float, metavar='SECONDS', help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.rollout_load:
        rollout_load(args.rollout_load)
        return 0
    if args.flood_load:
        flood_load(args.flood_load)
        return 0
    results = []
    for scenario in args.scenarios.split(','):
        results.append(run(scenario, args.seconds))
        print(describe(results[-1]), flush=True)
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / 'joint_state_lateness.json').write_text(json.dumps(results, indent=2))
    return 0


if __name__ == '__main__':
    sys.exit(main())
