"""Rollouts per second with 1 and 2 rollout workers over DDS (docs/scaling.md; target: 2 workers >= 1.7x one).

K = 75 one-second two-arm rollouts go through the learner's sim backend
(wam_dmp_node.ros.backends.SimBackend.execute: conversion, split, the ExecuteRollouts calls,
reassembly) to ``rollout_worker`` processes (no 500 Hz loop), first to one worker (the baseline),
then split between two, alternating, in the same run. Also measured, for the scaling model of
docs/scaling.md: the engine's own rate in this process (the compute per rollout), the wall time of
a one-rollout batch (the per-batch overhead) and the serialized bytes per rollout each way. With
``--netns`` (root only) the same two-worker batch runs again with each worker in a network
namespace of its own on a bridge, over UDP (no shared memory), discovery on the subnet.
Prints the figures and ratios and writes benchmarks/results/workers.json.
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
import threading
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
INSTALL = ROOT / 'ros_ws' / 'install'
RESULTS = ROOT / 'benchmarks' / 'results'
DT = 0.01  # the learner's sample period: 101 samples of a 1 s rollout
TARGET = 1.7
NETNS = ('wambench1', 'wambench2')
BRIDGE = 'wambr0'


def _exe(package: str, name: str) -> str:
    return str(INSTALL / package / 'lib' / package / name)


def _start(cmd: list[str], env: dict | None = None) -> subprocess.Popen:
    return subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True, env=env)


def _stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=5)


def batch(k: int, seconds: float = 1.0, seed: int = 0) -> dict:
    """K smooth two-arm rollouts of ``seconds`` around a mirrored pair of poses, as the learner sends them."""
    from wam_cell_description import kinematics as kin
    from wam_dmp_node.core.learning.dmp import Rollouts

    rng = np.random.default_rng(seed)
    t = np.arange(int(round(seconds / DT)) + 1) * DT / seconds
    s = t**3 * (10 - 15 * t + 6 * t**2)
    q_left = np.array([1.2, 0.5, 0.2, 1.5, 0.1, 0.2, 0.1])
    amp = rng.uniform(-0.3, 0.3, (k, 7)) * np.minimum(1.0, kin.VELOCITY_LIMITS / 0.75) * min(1.0, seconds)
    left = q_left + s[None, :, None] * amp[:, None, :]
    right = np.stack([kin.mirror_joint_map(x) for x in left])
    out = {}
    for arm, q in (('left', left), ('right', right)):
        qd = np.gradient(q, DT, axis=1)
        out[arm] = Rollouts(q, qd, np.gradient(qd, DT, axis=1))
    return out


class Client:
    """An rclpy node spun in a thread, with one sim backend per worker set."""

    def __init__(self) -> None:
        import rclpy
        from rclpy.executors import MultiThreadedExecutor

        self.context = rclpy.context.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node('bench_workers', context=self.context)
        self.executor = MultiThreadedExecutor(num_threads=4, context=self.context)
        self.executor.add_node(self.node)
        self.thread = threading.Thread(target=self.executor.spin, daemon=True)
        self.thread.start()

    def backend(self, services: list[str]):
        from wam_dmp_node.ros.backends import SimBackend

        return SimBackend(self.node, services, DT, 60.0, screen=None)

    def close(self) -> None:
        import rclpy

        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


def _timed(backend, trajectories) -> tuple[float, dict]:
    t0 = time.perf_counter()
    out = backend.execute(trajectories)
    return time.perf_counter() - t0, out


def _max_difference(a: dict, b: dict) -> float:
    return max(float(np.max(np.abs(a[arm].positions - b[arm].positions))) for arm in a)


def engine_rate(trajectories: dict) -> float:
    """Rollouts per second of the rollout engine alone, in this process (no DDS, no split)."""
    from wam_sim_bridge.core.rollouts import ArmCommand, RolloutEngine

    from wam_cell_description.kinematics import JOINT_NAMES

    k, nt = trajectories['left'].positions.shape[:2]
    times = np.arange(nt) * DT
    commands = [
        {arm: ArmCommand(JOINT_NAMES, times, r.positions[i], r.velocities[i]) for arm, r in trajectories.items()}
        for i in range(k)
    ]
    engine = RolloutEngine()
    try:
        engine.run(commands[:2], DT)
        t0 = time.perf_counter()
        engine.run(commands, DT)
        return k / (time.perf_counter() - t0)
    finally:
        engine.close()


def transfer_bytes(trajectories: dict, backend) -> dict:
    """Serialized bytes per rollout: the request's BimanualTrajectory and the measured one of the answer."""
    from rclpy.serialization import serialize_message

    from wam_dmp_node.ros.backends import _rollout_msgs

    one = {arm: type(r)(r.positions[:1], r.velocities[:1], r.accelerations[:1]) for arm, r in trajectories.items()}
    request = _rollout_msgs(one, DT)[0]
    from wam_learning_msgs.srv import ExecuteRollouts

    client = backend._client(backend.services[0])
    future = client.call_async(ExecuteRollouts.Request(rollouts=[request], sample_dt=DT))
    deadline = time.monotonic() + 30
    while not future.done() and time.monotonic() < deadline:
        time.sleep(0.01)
    response = future.result()
    return {'request': len(serialize_message(request)), 'answer': len(serialize_message(response.measured[0]))}


def _wait_ready(backend, timeout: float = 60.0) -> None:
    deadline = time.monotonic() + timeout
    while not all(backend._client(s).service_is_ready() for s in backend.services):
        if time.monotonic() > deadline:
            raise RuntimeError(f'workers {backend.services} not up within {timeout} s')
        time.sleep(0.1)


def measure(client: Client, one: list[str], two: list[str], k: int, repeats: int) -> dict:
    """Median rollouts/s of one and of two workers, alternating, on the same batch; results compared."""
    trajectories = batch(k)
    single, double = client.backend(one), client.backend(two)
    _wait_ready(double)
    # Warm-up: first calls (discovery of the answer path, imports in the workers) and first rates.
    _, reference = _timed(single, trajectories)
    _, split = _timed(double, trajectories)
    walls = {1: [], 2: []}
    for _ in range(repeats):
        wall, out1 = _timed(single, trajectories)
        walls[1].append(wall)
        wall, out2 = _timed(double, trajectories)
        walls[2].append(wall)
    difference = max(_max_difference(reference, x) for x in (split, out1, out2))
    tiny = batch(1, seconds=0.02)
    overhead = float(np.median([_timed(single, tiny)[0] for _ in range(10)]))
    sizes = transfer_bytes(trajectories, single)
    rates = {n: k / float(np.median(w)) for n, w in walls.items()}
    return {
        'rollouts_per_s_1': rates[1],
        'rollouts_per_s_2': rates[2],
        'ratio': rates[2] / rates[1],
        'walls_1': walls[1],
        'walls_2': walls[2],
        'batch_overhead_s': overhead,
        'bytes_per_rollout': sizes,
        'max_difference_rad': difference,
        'rates_measured_by_backend': double.pool.rates,
    }


def _sh(*cmd: str) -> None:
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def _netns_up() -> None:
    _netns_down()
    _sh('ip', 'link', 'add', BRIDGE, 'type', 'bridge')
    _sh('ip', 'addr', 'add', '10.77.0.1/24', 'dev', BRIDGE)
    _sh('ip', 'link', 'set', BRIDGE, 'up')
    for n, ns in enumerate(NETNS, start=2):
        _sh('ip', 'netns', 'add', ns)
        _sh('ip', 'link', 'add', f'{ns}h', 'type', 'veth', 'peer', 'name', 'eth0', 'netns', ns)
        _sh('ip', 'link', 'set', f'{ns}h', 'master', BRIDGE)
        _sh('ip', 'link', 'set', f'{ns}h', 'up')
        _sh('ip', 'netns', 'exec', ns, 'ip', 'addr', 'add', f'10.77.0.{n}/24', 'dev', 'eth0')
        _sh('ip', 'netns', 'exec', ns, 'ip', 'link', 'set', 'eth0', 'up')
        _sh('ip', 'netns', 'exec', ns, 'ip', 'link', 'set', 'lo', 'up')
        _sh('ip', 'netns', 'exec', ns, 'ip', 'route', 'add', 'default', 'dev', 'eth0')


def _netns_down() -> None:
    for ns in NETNS:
        subprocess.run(['ip', 'netns', 'del', ns], stderr=subprocess.DEVNULL)
    subprocess.run(['ip', 'link', 'del', BRIDGE], stderr=subprocess.DEVNULL)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--rollouts', type=int, default=75)
    parser.add_argument('--repeats', type=int, default=5)
    parser.add_argument('--netns', action='store_true', help='also run the workers in network namespaces (root)')
    args = parser.parse_args()
    os.environ.setdefault('ROS_DOMAIN_ID', str(random.randint(161, 200)))
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    load_before = os.getloadavg()
    result: dict = {'rollouts': args.rollouts, 'rollout_seconds': 1.0, 'target_ratio': TARGET}
    result['engine_rollouts_per_s'] = engine_rate(batch(args.rollouts))
    names = ['/bench_w1', '/bench_w2']
    workers = [_start([_exe('wam_sim_bridge', 'rollout_worker'), '--ros-args', '-r', f'__ns:={n}']) for n in names]
    client = Client()
    try:
        result['shared_memory'] = measure(
            client,
            [f'{names[0]}/execute_rollouts'],
            [f'{n}/execute_rollouts' for n in names],
            args.rollouts,
            args.repeats,
        )
    finally:
        client.close()
        for proc in workers:
            _stop(proc)
    if args.netns:
        result['network_namespaces'] = netns_run(args, names)
    result['load_average_before'] = load_before
    result['load_average_after'] = os.getloadavg()
    report(result)
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / 'workers.json').write_text(json.dumps(result, indent=2))
    return 0


def netns_run(args, names: list[str]) -> dict:
    """The same measurement with each worker in its own network namespace: UDP over a bridge, subnet discovery."""
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='SUBNET', FASTDDS_BUILTIN_TRANSPORTS='UDPv4')
    os.environ.update(ROS_AUTOMATIC_DISCOVERY_RANGE='SUBNET', FASTDDS_BUILTIN_TRANSPORTS='UDPv4')
    _netns_up()
    workers = []
    try:
        for ns, name in zip(NETNS, names):
            cmd = ['ip', 'netns', 'exec', ns, _exe('wam_sim_bridge', 'rollout_worker'), '--ros-args', '-r']
            workers.append(_start([*cmd, f'__ns:={name}'], env))
        client = Client()
        try:
            return measure(
                client,
                [f'{names[0]}/execute_rollouts'],
                [f'{n}/execute_rollouts' for n in names],
                args.rollouts,
                args.repeats,
            )
        finally:
            client.close()
    finally:
        for proc in workers:
            _stop(proc)
        _netns_down()


def report(result: dict) -> None:
    print(f'{result["rollouts"]} one-second two-arm rollouts per batch')
    print(f'rollout engine alone, in process: {result["engine_rollouts_per_s"]:.1f} rollouts/s')
    for label, key in (
        ('shared memory (one host)', 'shared_memory'),
        ('network namespaces (UDP)', 'network_namespaces'),
    ):
        if key not in result:
            continue
        r = result[key]
        print(
            f'{label}: 1 worker {r["rollouts_per_s_1"]:.1f} rollouts/s, 2 workers {r["rollouts_per_s_2"]:.1f} '
            f'rollouts/s, ratio {r["ratio"]:.2f} (target >= {TARGET}); one-rollout batch '
            f'{1e3 * r["batch_overhead_s"]:.1f} ms; bytes per rollout {r["bytes_per_rollout"]["request"]} out, '
            f'{r["bytes_per_rollout"]["answer"]} back; max difference 1 vs 2 workers {r["max_difference_rad"]:.1e} rad'
        )
    print(f'load average before {result["load_average_before"]}, after {result["load_average_after"]}')


if __name__ == '__main__':
    sys.exit(main())
