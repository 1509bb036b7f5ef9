"""Recorder and replay benchmark (docs/design.md §12: recorder at 2 x 500 Hz JointState, 0 messages lost).

A publisher process sends both arms' joint_states at 500 Hz on absolute deadlines for
``duration`` seconds while the ``recorder`` node records them; published and recorded counts are
compared and the recorder's CPU use is read from /proc/<pid>/stat.  Then the first seconds of
the left arm's recording are replayed at rate 1.0 by the ``replay`` node and a subscriber
measures the inter-message timing error against the recording (p50/p95).

    python benchmarks/bench_recorder.py [--duration 60]

Writes benchmarks/results/recorder.json.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
INSTALL = ROOT / 'ros_ws' / 'install' / 'wam_dmp_node' / 'lib' / 'wam_dmp_node'
RESULTS = ROOT / 'benchmarks' / 'results' / 'recorder.json'
TOPICS = ['/left/wam/joint_states', '/right/wam/joint_states']
NAMES = [f'wam_j{i}' for i in range(1, 8)]


def publish(duration: float, rate: float, lead: float) -> None:
    """Publisher process: idle ``lead`` s (so the recorder can subscribe), then publish."""
    import rclpy
    from sensor_msgs.msg import JointState

    rclpy.init()
    node = rclpy.create_node('bench_joint_state_publisher')
    pubs = [node.create_publisher(JointState, t, 10) for t in TOPICS]
    time.sleep(lead)
    period, start, k = 1.0 / rate, time.monotonic(), 0
    late = 0
    while k * period < duration:
        delay = start + k * period - time.monotonic()
        if delay > 0:
            time.sleep(delay)
        elif delay < -period:
            late += 1
        stamp = node.get_clock().now().to_msg()
        for a, pub in enumerate(pubs):
            msg = JointState(name=NAMES, position=[k + 0.1 * a] * 7, velocity=[0.0] * 7, effort=[0.0] * 7)
            msg.header.stamp = stamp
            pub.publish(msg)
        k += 1
    elapsed = time.monotonic() - start
    print(json.dumps({'published': {t: k for t in TOPICS}, 'elapsed': elapsed, 'late_ticks': late}), flush=True)
    time.sleep(1.0)  # let the last reliable samples be acknowledged
    node.destroy_node()
    rclpy.try_shutdown()


def cpu_seconds(pid: int) -> float:
    """Utime + stime of a process from /proc/<pid>/stat."""
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def call(node, srv_type, name, request, timeout=20.0):
    import rclpy

    client = node.create_client(srv_type, name)
    if not client.wait_for_service(timeout_sec=timeout):
        raise RuntimeError(f'{name} not available')
    future = client.call_async(request)
    rclpy.spin_until_future_complete(node, future, timeout_sec=timeout)
    if not future.done():
        raise RuntimeError(f'{name} did not answer')
    return future.result()


def replay_timing(recording: Path, work: Path, seconds: float = 10.0) -> dict:
    """Replay the first ``seconds`` of the left arm at rate 1.0; timing error percentiles."""
    import rclpy
    from rclpy.qos import QoSProfile
    from sensor_msgs.msg import JointState

    from wam_dmp_node.core.files.mcap_reader import read_info, read_messages
    from wam_dmp_node.core.files.mcap_writer import McapRecordingWriter

    clip = work / 'clip.mcap'
    channel = read_info(recording).channels[TOPICS[0]]
    with McapRecordingWriter(clip) as writer:
        cid = writer.add_topic(TOPICS[0], channel.type_name, channel.qos_profiles)
        first = None
        for m in read_messages(recording, topics=[TOPICS[0]], decode=False):
            first = m.log_time if first is None else first
            if m.log_time - first > seconds * 1e9:
                break
            writer.write(cid, m.data, m.log_time, m.publish_time)
    log_ns = np.array([m.log_time for m in read_messages(clip, decode=False)], dtype=np.int64)

    node = rclpy.create_node('bench_replay_listener')
    arrivals = []
    node.create_subscription(
        JointState,
        '/bench/joint_states',
        lambda msg, info: arrivals.append(info['received_timestamp']),
        QoSProfile(depth=1000),
    )
    proc = subprocess.Popen(
        [
            str(INSTALL / 'replay'),
            '--ros-args',
            '-p',
            f'file:={clip}',
            '-p',
            'delay:=2.0',
            '-p',
            f"remap:=['{TOPICS[0]}:=/bench/joint_states']",
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    deadline = time.monotonic() + seconds + 30.0
    while proc.poll() is None and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.01)
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=10)
    end = time.monotonic() + 0.5
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.01)
    node.destroy_node()
    got = np.array(arrivals, dtype=np.int64)
    n = min(got.size, log_ns.size)
    err_ms = np.abs(np.diff(got[:n]) - np.diff(log_ns[:n])) * 1e-6
    return {
        'replayed': int(log_ns.size),
        'received': int(got.size),
        'timing_error_p50_ms': float(np.percentile(err_ms, 50)),
        'timing_error_p95_ms': float(np.percentile(err_ms, 95)),
        'timing_error_max_ms': float(err_ms.max()),
    }


def run(duration: float = 60.0, rate: float = 500.0) -> dict:
    """Record two arms' joint_states at ``rate`` for ``duration`` s; return the figures."""
    os.environ.setdefault('ROS_DOMAIN_ID', str(random.randint(101, 160)))
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    import rclpy
    from std_srvs.srv import Trigger

    from wam_dmp_node.core.files.mcap_reader import read_info
    from wam_learning_msgs.srv import StartRecording

    work = Path(tempfile.mkdtemp(prefix='bench_recorder_'))
    path = work / 'bench.mcap'
    lead = 6.0
    publisher = subprocess.Popen(
        [sys.executable, __file__, '--publish', '--duration', str(duration), '--rate', str(rate), '--lead', str(lead)],
        stdout=subprocess.PIPE,
        text=True,
    )
    started = time.monotonic()
    recorder = subprocess.Popen(
        [str(INSTALL / 'recorder'), '--ros-args', '-p', f'output_dir:={work}', '-p', 'report_period:=0.0'],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    rclpy.init()
    node = rclpy.create_node('bench_recorder_client')
    try:
        response = call(node, StartRecording, '/recorder/start', StartRecording.Request(path=str(path), topics=TOPICS))
        if not response.success:
            raise RuntimeError(response.message)
        if time.monotonic() - started > lead:
            raise RuntimeError('recording started after the publisher did; raise lead')
        cpu0, wall0 = cpu_seconds(recorder.pid), time.monotonic()
        out, _ = publisher.communicate(timeout=duration + lead + 60)
        cpu1, wall1 = cpu_seconds(recorder.pid), time.monotonic()
        stop = call(node, Trigger, '/recorder/stop', Trigger.Request())
        published = json.loads(out.strip().splitlines()[-1])
        info = read_info(path)
        recorded = {t: info.message_counts.get(t, 0) for t in TOPICS}
        replay = replay_timing(path, work)
    finally:
        for proc in (publisher, recorder):
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
                try:
                    proc.wait(timeout=10)
                except subprocess.TimeoutExpired:
                    proc.kill()
        node.destroy_node()
        rclpy.try_shutdown()
    lost = {t: published['published'][t] - recorded[t] for t in TOPICS}
    result = {
        'duration_s': duration,
        'rate_hz': rate,
        'publisher_elapsed_s': published['elapsed'],
        'publisher_late_ticks': published['late_ticks'],
        'published': published['published'],
        'recorded': recorded,
        'lost': lost,
        'file_complete': info.complete,
        'file_bytes': path.stat().st_size,
        'recorder_cpu_s': cpu1 - cpu0,
        'recorder_cpu_percent_of_one_core': 100.0 * (cpu1 - cpu0) / (wall1 - wall0),
        'stop_message': stop.message,
        'replay': replay,
    }
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps(result, indent=2) + '\n')
    return result


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--duration', type=float, default=60.0)
    parser.add_argument('--rate', type=float, default=500.0)
    parser.add_argument('--publish', action='store_true', help=argparse.SUPPRESS)
    parser.add_argument('--lead', type=float, default=6.0, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.publish:
        publish(args.duration, args.rate, args.lead)
        return 0
    r = run(args.duration, args.rate)
    print(f'published {r["published"]}  recorded {r["recorded"]}  lost {r["lost"]}')
    print(
        f'recorder CPU {r["recorder_cpu_percent_of_one_core"]:.1f} % of one core '
        f'({r["recorder_cpu_s"]:.2f} s over {r["duration_s"]:g} s), file '
        f'{r["file_bytes"] / 1e6:.1f} MB, complete={r["file_complete"]}'
    )
    rp = r['replay']
    print(
        f'replay rate 1.0: {rp["received"]}/{rp["replayed"]} received, timing error '
        f'p50 {rp["timing_error_p50_ms"]:.3f} ms, p95 {rp["timing_error_p95_ms"]:.3f} ms, '
        f'max {rp["timing_error_max_ms"]:.3f} ms'
    )
    print(f'wrote {RESULTS}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
