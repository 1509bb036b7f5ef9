"""Rollouts per second with 1 and 2 rollout workers over DDS (docs/scaling.md; target: 2 workers >= 1.7x one).

K = 75 one-second two-arm rollouts go through the learner's sim backend
(wam_dmp_node.ros.backends.SimBackend.execute: conversion, split, the ExecuteRollouts calls,
reassembly) to ``rollout_worker`` processes (no 500 Hz loop), first to one worker (the baseline),
then split between two, alternating, in the same run. Also measured, for the scaling model of
docs/scaling.md: the engine's own rate in this process (the compute per rollout), the wall time of
a one-rollout batch (the per-batch overhead), the conversions per rollout on each side and the
serialized bytes per rollout each way. As root (unless ``--no-netns``) the same measurement runs
again with each worker in a network namespace of its own on a bridge, over UDP (no shared
memory), discovery on the subnet, and counts the bytes on the links. Prints the figures, the
ratios and the scaling model's predictions and writes benchmarks/results/workers.json.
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
    """Rollouts per second of the rollout engine alone, in this process (no DDS, no split), best of 3."""
    from wam_cell_description.kinematics import JOINT_NAMES
    from wam_sim_bridge.core.rollouts import ArmCommand, RolloutEngine

    k, nt = trajectories['left'].positions.shape[:2]
    times = np.arange(nt) * DT
    commands = [
        {arm: ArmCommand(JOINT_NAMES, times, r.positions[i], r.velocities[i]) for arm, r in trajectories.items()}
        for i in range(k)
    ]
    engine = RolloutEngine()
    try:
        engine.run(commands[:2], DT)
        return 1.0 / _per_rollout(lambda: engine.run(commands, DT), k)
    finally:
        engine.close()


def _per_rollout(function, k: int, repeats: int = 3) -> float:
    """Best-of-``repeats`` seconds of ``function()`` divided by ``k``."""
    best = float('inf')
    for _ in range(repeats):
        t0 = time.perf_counter()
        function()
        best = min(best, time.perf_counter() - t0)
    return best / k


def conversion_costs(trajectories: dict) -> dict:
    """Seconds per rollout of what surrounds the physics, each measured alone in this process.

    ``learner``: the request's messages, their serialization, the answer's deserialization and its
    arrays (SimBackend, serial in the learner); ``worker``: the request's deserialization, the
    commands, the answer's messages and serialization, and the pipe to the physics process (in
    each worker, in parallel). Bytes: one serialized rollout each way.
    """
    import pickle

    from rclpy.serialization import deserialize_message, serialize_message

    from wam_cell_description.kinematics import JOINT_NAMES
    from wam_cell_description.ros.conversions import trajectory_fields, trajectory_msg
    from wam_dmp_node.ros.backends import SimBackend, _rollout_msgs
    from wam_learning_msgs.msg import BimanualTrajectory
    from wam_learning_msgs.srv import ExecuteRollouts
    from wam_sim_bridge.core.rollouts import ArmCommand, RolloutResult

    k, nt = trajectories['left'].positions.shape[:2]
    times = np.arange(nt) * DT
    msgs = _rollout_msgs(trajectories, DT)
    request = ExecuteRollouts.Request(rollouts=msgs, sample_dt=DT)
    request_bytes = serialize_message(request)

    def answer_msgs():
        return [
            BimanualTrajectory(
                **{
                    arm: trajectory_msg(JOINT_NAMES, times, r.positions[i], r.velocities[i])
                    for arm, r in trajectories.items()
                }
            )
            for i in range(k)
        ]

    answer = ExecuteRollouts.Response(
        success=True, measured=answer_msgs(), tracking_rms=[0.0] * k, valid=[True] * k, rollout_messages=[''] * k
    )
    answer_bytes = serialize_message(answer)
    backend = SimBackend.__new__(SimBackend)  # only its answer parser, no node
    backend.dt = DT

    def commands():
        return [{arm: ArmCommand(*trajectory_fields(getattr(m, arm))) for arm in trajectories} for m in msgs]

    sent = commands()
    results = [
        RolloutResult(
            True,
            '',
            times,
            {arm: r.positions[i] for arm, r in trajectories.items()},
            {arm: r.velocities[i] for arm, r in trajectories.items()},
            0.0,
        )
        for i in range(k)
    ]

    def pipe():  # the commands to the physics process and its results back
        return pickle.loads(pickle.dumps(sent)), pickle.loads(pickle.dumps(results))

    learner = {
        'request_messages': _per_rollout(lambda: _rollout_msgs(trajectories, DT), k),
        'serialize_request': _per_rollout(lambda: serialize_message(request), k),
        'deserialize_answer': _per_rollout(lambda: deserialize_message(answer_bytes, ExecuteRollouts.Response), k),
        'answer_arrays': _per_rollout(lambda: backend._measured(answer, range(k), nt, list(trajectories), ''), k),
    }
    worker = {
        'deserialize_request': _per_rollout(lambda: deserialize_message(request_bytes, ExecuteRollouts.Request), k),
        'commands': _per_rollout(commands, k),
        'answer_messages': _per_rollout(answer_msgs, k),
        'serialize_answer': _per_rollout(lambda: serialize_message(answer), k),
        'pipe_pickle': _per_rollout(pipe, k),
    }
    return {
        'learner_s_per_rollout': learner,
        'worker_s_per_rollout': worker,
        'learner_total': sum(learner.values()),
        'worker_total': sum(worker.values()),
        'bytes_per_rollout': {'request': len(request_bytes) / k, 'answer': len(answer_bytes) / k},
    }


GIGABIT = 125e6  # bytes/s on the learner's link
MODEL_WORKERS = (1, 2, 8, 32, 128)


def model(k: int, compute: float, costs: dict, measured: dict, bandwidth: float | None, wire: float) -> dict:
    """Predicted wall seconds of a batch and speed-up over one worker, per number of workers N.

    T(N) = o + n c_call + K (s_L + w / B) + ceil(K / n) (c + s_W), n = min(N, K): the batch's fixed
    overhead o, the learner's own work per call c_call, its conversions s_L (serial), each share's
    compute and conversions in parallel, and every rollout's w bytes across the learner's one link
    of B bytes/s (B None: shared memory, no transfer term). docs/scaling.md.
    """
    s_l, s_w = costs['learner_total'], costs['worker_total']
    per_byte = 0.0 if bandwidth is None else wire / bandwidth
    walls = {}
    for n_workers in MODEL_WORKERS:
        n = min(n_workers, k)
        walls[n_workers] = (
            measured['batch_overhead_s']
            + n * measured['call_cpu_s']
            + k * (s_l + per_byte)
            + int(np.ceil(k / n)) * (compute + s_w)
        )
    return {str(n): {'wall_s': w, 'rollouts_per_s': k / w, 'speedup': walls[1] / w} for n, w in walls.items()}


def _wait_ready(backend, timeout: float = 60.0) -> None:
    deadline = time.monotonic() + timeout
    while not all(backend._client(s).service_is_ready() for s in backend.services):
        if time.monotonic() > deadline:
            raise RuntimeError(f'workers {backend.services} not up within {timeout} s')
        time.sleep(0.1)


def measure(client: Client, one: list[str], two: list[str], k: int, repeats: int) -> dict:
    """Median rollouts/s of one and of two workers, alternating, on the same batch; results compared.

    One backend serves both settings (its list of services switched between batches): a service
    answers every client it has, so a second backend's clients would receive, and deserialize,
    the first one's answers too. Each setting keeps its own measured rates: a worker alone on two
    cores is faster than beside another, and rates from one setting would unbalance the other's split.
    """
    from wam_dmp_node.core.learning.worker_pool import WorkerPool

    trajectories = batch(k)
    backend = client.backend(two)
    _wait_ready(backend)
    pools = {len(s): WorkerPool(60.0, 10.0) for s in (one, two)}

    def run(services: list[str], batch_: dict) -> tuple[float, dict]:
        backend.services, backend.pool = services, pools[len(services)]
        return _timed(backend, batch_)

    # Warm-up: first calls (the answer path, the workers' physics processes) and first rates.
    _, reference = run(one, trajectories)
    _, split = run(two, trajectories)
    walls = {1: [], 2: []}
    for _ in range(repeats):
        wall, out1 = run(one, trajectories)
        walls[1].append(wall)
        wall, out2 = run(two, trajectories)
        walls[2].append(wall)
    difference = max(_max_difference(reference, x) for x in (split, out1, out2))
    tiny = batch(1, seconds=0.02)
    overhead = float(np.median([run(one, tiny)[0] for _ in range(10)]))
    # The learner's own work per call, which adds up with the number of workers: the CPU time of two
    # tiny rollouts sent to two workers less that of the same sent to one.
    pair = batch(2, seconds=0.02)
    cpu = {}
    for services in (one, two):
        start = time.process_time()
        for _ in range(10):
            run(services, pair)
        cpu[len(services)] = (time.process_time() - start) / 10
    call_cpu = max(0.0, cpu[2] - cpu[1])
    rates = {n: k / float(np.median(w)) for n, w in walls.items()}
    return {
        'rollouts_per_s_1': rates[1],
        'rollouts_per_s_2': rates[2],
        'ratio': rates[2] / rates[1],
        'best_ratio': min(walls[1]) / min(walls[2]),
        'walls_1': walls[1],
        'walls_2': walls[2],
        'batch_overhead_s': overhead,
        'call_cpu_s': call_cpu,
        'rollouts_executed': k * (2 + 2 * repeats) + 50,
        'max_difference_rad': difference,
        'rates_measured_by_backend': dict(pools[len(two)].rates),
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
    parser.add_argument('--repeats', type=int, default=7)
    parser.add_argument('--no-netns', action='store_true', help='skip the run in network namespaces (needs root)')
    parser.add_argument('--netns-part', action='store_true', help=argparse.SUPPRESS)
    args = parser.parse_args()
    names = ['/bench_w1', '/bench_w2']
    os.environ.setdefault('ROS_DOMAIN_ID', str(random.randint(161, 200)))
    if args.netns_part:
        print(json.dumps(netns_part(args, names)))
        return 0
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    load_before = os.getloadavg()
    k = args.rollouts
    result: dict = {'rollouts': k, 'rollout_seconds': 1.0, 'target_ratio': TARGET}
    result['engine_rollouts_per_s'] = engine_rate(batch(k))
    result['costs'] = conversion_costs(batch(k))
    workers = [_start([_exe('wam_sim_bridge', 'rollout_worker'), '--ros-args', '-r', f'__ns:={n}']) for n in names]
    client = Client()
    try:
        result['shared_memory'] = measure(
            client, [f'{names[0]}/execute_rollouts'], [f'{n}/execute_rollouts' for n in names], k, args.repeats
        )
    finally:
        client.close()
        for proc in workers:
            _stop(proc)
    if not args.no_netns and os.geteuid() == 0:
        result['network_namespaces'] = netns_run(args, names)
    compute = 1.0 / result['engine_rollouts_per_s']
    local = result['shared_memory']
    result['model_shared_memory'] = model(k, compute, result['costs'], local, None, 0.0)
    # Across machines: the overhead and the bytes on the links as measured between namespaces, if they were.
    remote = result.get('network_namespaces', local)
    wire = sum(remote.get('wire_bytes_per_rollout', result['costs']['bytes_per_rollout']).values())
    result['model_gigabit'] = model(k, compute, result['costs'], remote, GIGABIT, wire)
    result['model_gigabit_bytes_per_rollout'] = wire
    result['load_average_before'] = load_before
    result['load_average_after'] = os.getloadavg()
    report(result)
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / 'workers.json').write_text(json.dumps(result, indent=2))
    return 0


def _veth_bytes() -> np.ndarray:
    """Bytes so far toward the workers and back from them, on the host ends of the namespaces' links."""
    total = np.zeros(2)
    for ns in NETNS:
        for i, direction in enumerate(('tx_bytes', 'rx_bytes')):
            total[i] += int(pathlib.Path(f'/sys/class/net/{ns}h/statistics/{direction}').read_text())
    return total


def netns_run(args, names: list[str]) -> dict:
    """The same measurement with each worker in its own network namespace: UDP over a bridge, subnet discovery.

    In a process of its own: the middleware takes its discovery range and transports once per
    process. Shared memory crosses network namespaces (one /dev/shm), so UDP only: every byte takes
    the links.
    """
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='SUBNET', FASTDDS_BUILTIN_TRANSPORTS='UDPv4')
    cmd = [sys.executable, __file__, '--netns-part', '--rollouts', str(args.rollouts), '--repeats', str(args.repeats)]
    done = subprocess.run(cmd, env=env, check=True, stdout=subprocess.PIPE, text=True, timeout=900)
    return json.loads(done.stdout.strip().splitlines()[-1])


def netns_part(args, names: list[str]) -> dict:
    """The netns measurement itself (``--netns-part``): links up, two workers, measure, links down."""
    _netns_up()
    workers = []
    try:
        for ns, name in zip(NETNS, names):
            cmd = ['ip', 'netns', 'exec', ns, _exe('wam_sim_bridge', 'rollout_worker'), '--ros-args', '-r']
            workers.append(_start([*cmd, f'__ns:={name}']))
        client = Client()
        try:
            before = _veth_bytes()
            out = measure(
                client,
                [f'{names[0]}/execute_rollouts'],
                [f'{n}/execute_rollouts' for n in names],
                args.rollouts,
                args.repeats,
            )
            out_bytes, back_bytes = (_veth_bytes() - before) / out['rollouts_executed']
            out['wire_bytes_per_rollout'] = {'out': out_bytes, 'back': back_bytes}
            return out
        finally:
            client.close()
    finally:
        for proc in workers:
            _stop(proc)
        _netns_down()


def report(result: dict) -> None:
    k = result['rollouts']
    costs = result['costs']
    print(f'{k} one-second two-arm rollouts per batch')
    print(f'rollout engine alone, in process: {result["engine_rollouts_per_s"]:.1f} rollouts/s')
    print(
        f'per rollout: learner conversions {1e3 * costs["learner_total"]:.2f} ms (serial), worker conversions '
        f'{1e3 * costs["worker_total"]:.2f} ms; serialized {costs["bytes_per_rollout"]["request"]:.0f} B out, '
        f'{costs["bytes_per_rollout"]["answer"]:.0f} B back'
    )
    for label, key, model_key in (
        ('shared memory (one host)', 'shared_memory', 'model_shared_memory'),
        ('network namespaces (UDP over a bridge)', 'network_namespaces', None),
    ):
        if key not in result:
            continue
        r = result[key]
        wire = r.get('wire_bytes_per_rollout')
        wire = f', on the links {wire["out"]:.0f} B out and {wire["back"]:.0f} B back per rollout' if wire else ''
        print(
            f'{label}: 1 worker {r["rollouts_per_s_1"]:.1f} rollouts/s, 2 workers {r["rollouts_per_s_2"]:.1f} '
            f'rollouts/s, ratio {r["ratio"]:.2f} (target >= {TARGET}; of the best walls {r["best_ratio"]:.2f}); '
            f'one-rollout batch '
            f'{1e3 * r["batch_overhead_s"]:.1f} ms{wire}; '
            f'largest difference 1 vs 2 workers {r["max_difference_rad"]:.1e} rad'
        )
        if model_key:
            m = result[model_key]
            print(
                f'  model here: 1 worker {m["1"]["rollouts_per_s"]:.1f}, 2 workers {m["2"]["rollouts_per_s"]:.1f} '
                f'rollouts/s (ratio {m["2"]["speedup"]:.2f})'
            )
    g = result['model_gigabit']
    call = result.get('network_namespaces', result['shared_memory'])['call_cpu_s']
    print(
        f'model, gigabit network (not measured; {result["model_gigabit_bytes_per_rollout"]:.0f} B per rollout, '
        f'{1e3 * call:.2f} ms of the learner per call): '
        + ', '.join(
            f'{n} workers {g[str(n)]["rollouts_per_s"]:.0f} rollouts/s ({g[str(n)]["speedup"]:.2f}x)'
            for n in MODEL_WORKERS
        )
    )
    print(f'load average before {result["load_average_before"]}, after {result["load_average_after"]}')


if __name__ == '__main__':
    sys.exit(main())
