"""A node that commands one arm of the cell once and then stays alive until killed (tests of the adapter's watchdog).

    trajectory_commander.py <arm> <joint> <offset rad> <duration s>

It waits for the arm's joint_states, the adapter's subscription and a line on stdin, publishes a min-jerk move of
one joint from the measured pose with the cell's command QoS (its liveliness lease) until the adapter
reports the arm moving (move_is_done false), prints "sent" and spins until it is stopped.
"""

import sys
import time

import numpy as np
import rclpy
from rclpy.executors import ExternalShutdownException
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool
from trajectory_msgs.msg import JointTrajectory

from wam_cell_description.driver_interface import JOINT_STATES, JOINT_TRAJECTORY, MOVE_IS_DONE, topic
from wam_cell_description.kinematics import JOINT_NAMES
from wam_cell_description.motion import sampled_min_jerk_move
from wam_cell_description.ros.conversions import sampled_trajectory_msg
from wam_cell_description.ros.qos import command_qos


def main() -> int:
    arm, joint, offset, duration = sys.argv[1], int(sys.argv[2]), float(sys.argv[3]), float(sys.argv[4])
    rclpy.init()
    node = rclpy.create_node('trajectory_commander')
    latest = []
    node.create_subscription(JointState, topic(arm, JOINT_STATES), lambda m: latest.append(np.array(m.position)), 10)
    moving = []
    node.create_subscription(Bool, topic(arm, MOVE_IS_DONE), lambda m: moving.append(not m.data), 10)
    publisher = node.create_publisher(JointTrajectory, topic(arm, JOINT_TRAJECTORY), command_qos())
    try:
        deadline = time.monotonic() + 30.0
        while (not latest or publisher.get_subscription_count() == 0) and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.05)
        if not latest:
            print('no joint_states', flush=True)
            return 1
        print('ready', flush=True)
        sys.stdin.readline()  # started ahead of time; commands when told
        for _ in range(5):  # the latest pose
            rclpy.spin_once(node, timeout_sec=0.01)
        start = latest[-1]
        goal = start.copy()
        goal[joint] += offset
        q, qd = sampled_min_jerk_move(start, goal, duration, 0.01)
        # The adapter may match this writer a moment after this writer has matched it: a command sent
        # in between is lost, so send again (the arm has not moved: still a valid start) until it moves.
        # (A slow move barely moves the arm in its first second: the adapter's status tells it took it.)
        for _ in range(10):
            moving.clear()
            publisher.publish(sampled_trajectory_msg(JOINT_NAMES, duration / (len(q) - 1), q, qd))
            deadline = time.monotonic() + 1.0
            while not any(moving) and time.monotonic() < deadline:
                rclpy.spin_once(node, timeout_sec=0.05)
            if any(moving):
                break
        print('sent', flush=True)
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
