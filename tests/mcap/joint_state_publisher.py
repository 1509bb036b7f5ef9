"""Test publisher: JointState (reliable) and PoseStamped (best effort) per arm at a fixed rate.

Message k of a topic carries values that are a known function of k (``expected_values``), so a
reader can check every recorded message against what was published.  Publishing runs on its
own thread against absolute deadlines.  On exit (SIGINT/SIGTERM or --duration elapsed) it
prints one JSON line with the per-topic published counts.

    python joint_state_publisher.py --rate 500 --duration 5 --arms left right
"""

import argparse
import json
import sys
import threading
import time

import rclpy
from geometry_msgs.msg import PoseStamped
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import JointState

NAMES = [f'wam_j{i}' for i in range(1, 8)]


def expected_values(k: int, arm_index: int):
    """(position, velocity, effort) lists of message k of arm arm_index."""
    base = float(k) + 0.125 * arm_index
    return (
        [base + 0.001 * j for j in range(7)],
        [-base - 0.01 * j for j in range(7)],
        [0.5 * base + j for j in range(7)],
    )


def expected_pose(k: int, arm_index: int):
    """(x, y, z) of pose message k."""
    return (float(k), 0.25 * arm_index, -float(k))


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument('--rate', type=float, default=500.0)
    parser.add_argument('--duration', type=float, default=0.0, help='0 = until signalled')
    parser.add_argument('--arms', nargs='+', default=['left', 'right'])
    parser.add_argument('--pose-every', type=int, default=10, help='publish a pose every N joint states (0 = no pose)')
    args = parser.parse_args()

    rclpy.init()
    node = rclpy.create_node('test_joint_state_publisher')
    js_pubs = [node.create_publisher(JointState, f'/{arm}/wam/joint_states', 10) for arm in args.arms]
    pose_pubs = (
        [node.create_publisher(PoseStamped, f'/{arm}/wam/pose', qos_profile_sensor_data) for arm in args.arms]
        if args.pose_every
        else []
    )
    counts = {p.topic_name: 0 for p in js_pubs + pose_pubs}
    stop = threading.Event()

    def loop() -> None:
        try:
            publish_all()
        except Exception:  # noqa: BLE001 -- a publish racing with shutdown
            if rclpy.ok():
                raise
        finally:
            stop.set()

    def publish_all() -> None:
        period = 1.0 / args.rate
        start = time.monotonic()
        k = 0
        while not stop.is_set() and rclpy.ok():
            if args.duration and k * period >= args.duration:
                break
            delay = start + k * period - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            stamp = node.get_clock().now().to_msg()
            for a, pub in enumerate(js_pubs):
                msg = JointState()
                msg.header.stamp = stamp
                msg.header.frame_id = str(k)
                msg.name = NAMES
                msg.position, msg.velocity, msg.effort = expected_values(k, a)
                pub.publish(msg)
                counts[pub.topic_name] += 1
            if pose_pubs and k % args.pose_every == 0:
                for a, pub in enumerate(pose_pubs):
                    msg = PoseStamped()
                    msg.header.stamp = stamp
                    msg.header.frame_id = str(k // args.pose_every)
                    x, y, z = expected_pose(k // args.pose_every, a)
                    msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = x, y, z
                    msg.pose.orientation.w = 1.0
                    pub.publish(msg)
                    counts[pub.topic_name] += 1
            k += 1

    thread = threading.Thread(target=loop, daemon=True)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    thread.start()
    try:
        while not stop.is_set():
            executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        stop.set()
        thread.join(timeout=2.0)
        print(json.dumps(counts), flush=True)
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
