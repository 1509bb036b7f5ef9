"""joint_states rate of the live sim bridge per arm (SPEC 12: 500 Hz +- 1 %).

Starts the installed ``sim_bridge`` executable, subscribes to both arms'
joint_states from a separate process (this one) and counts messages over a
window, optionally while batches of rollouts run on /sim_bridge/execute_rollouts.
Prints the rates and writes benchmarks/results/joint_state_rate.json.
Usage: python benchmarks/bench_joint_state_rate.py [--seconds 10] [--with-rollouts]
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import random
import signal
import subprocess
import sys
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"
TARGET = 500.0


def _rollout_request(srv_type, seconds: float = 1.0):
    """A batch of 10 smooth two-arm rollouts for background load."""
    import numpy as np
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
    from wam_learning_msgs.msg import BimanualTrajectory
    from builtin_interfaces.msg import Duration

    req = srv_type.Request()
    t = np.linspace(0.0, seconds, 101)
    s = 10 * (t / seconds) ** 3 - 15 * (t / seconds) ** 4 + 6 * (t / seconds) ** 5
    q0 = np.array([1.2, 0.5, 0.2, 1.5, 0.1, 0.2, 0.1])
    for _ in range(10):
        r = BimanualTrajectory()
        for arm, sign in (("left", 1.0), ("right", -1.0)):
            jt = JointTrajectory(joint_names=[f"wam_j{i}" for i in range(1, 8)])
            base = q0.copy()
            if arm == "right":
                base = base * np.array([-1, 1, -1, 1, -1, 1, -1]) + np.array([np.pi, 0, 0, 0, 0, 0, 0])
            for ti, si in zip(t, s):
                jt.points.append(
                    JointTrajectoryPoint(
                        positions=(base + sign * 0.3 * si).tolist(),
                        time_from_start=Duration(sec=int(ti), nanosec=int((ti % 1) * 1e9)),
                    )
                )
            setattr(r, arm, jt)
        req.rollouts.append(r)
    req.sample_dt = 0.01
    return req


def run(seconds: float = 10.0, with_rollouts: bool = False) -> dict:
    """Measure joint_states rates per arm over ``seconds``; returns the figures."""
    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState

    os.environ.setdefault("ROS_DOMAIN_ID", str(random.randint(1, 100)))
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    exe = ROOT / "ros_ws" / "install" / "wam_sim_bridge" / "lib" / "wam_sim_bridge" / "sim_bridge"
    proc = subprocess.Popen([str(exe)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    context = rclpy.context.Context()
    rclpy.init(context=context)
    node = rclpy.create_node("joint_state_rate_bench", context=context)
    counts = {"left": 0, "right": 0}
    qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
    for arm in counts:
        node.create_subscription(
            JointState, f"/{arm}/wam/joint_states", lambda m, a=arm: counts.__setitem__(a, counts[a] + 1), qos
        )
    executor = rclpy.executors.SingleThreadedExecutor(context=context)
    executor.add_node(node)
    client = None
    try:
        deadline = time.monotonic() + 30.0
        while min(counts.values()) < 500 and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        if min(counts.values()) < 500:
            raise RuntimeError("sim_bridge joint_states did not arrive within 30 s")
        future = None
        if with_rollouts:
            from wam_learning_msgs.srv import ExecuteRollouts

            client = node.create_client(ExecuteRollouts, "/sim_bridge/execute_rollouts")
            client.wait_for_service(timeout_sec=10.0)
            request = _rollout_request(ExecuteRollouts)
        start_counts = dict(counts)
        t0 = time.monotonic()
        batches = 0
        while time.monotonic() - t0 < seconds:
            if with_rollouts and (future is None or future.done()):
                batches += future is not None
                future = client.call_async(request)
            executor.spin_once(timeout_sec=0.01)
        elapsed = time.monotonic() - t0
        rates = {a: (counts[a] - start_counts[a]) / elapsed for a in counts}
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=context)
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=5)
    result = {
        "seconds": elapsed,
        "target_hz": TARGET,
        "rates_hz": rates,
        "within_1_percent": all(abs(r - TARGET) <= 0.01 * TARGET for r in rates.values()),
        "with_rollouts": with_rollouts,
        "rollout_batches_completed": batches,
    }
    return result


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--with-rollouts", action="store_true")
    args = parser.parse_args()
    result = run(args.seconds, args.with_rollouts)
    for arm, rate in result["rates_hz"].items():
        print(f"{arm}: {rate:.1f} Hz ({(rate / TARGET - 1) * 100:+.2f} % vs {TARGET:g} Hz)")
    print(f"within 1 %: {result['within_1_percent']}  (rollout batches during the window: "
          f"{result['rollout_batches_completed']})")
    RESULTS.mkdir(parents=True, exist_ok=True)
    name = "joint_state_rate_with_rollouts.json" if args.with_rollouts else "joint_state_rate.json"
    (RESULTS / name).write_text(json.dumps(result, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
