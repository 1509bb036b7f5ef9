"""take_waiting: one callback takes the backlog of its subscription, in order, within its limit."""

import pytest
from rclpy.qos import QoSProfile, ReliabilityPolicy
from ros_harness import wait_until
from std_msgs.msg import Int32

from wam_cell_description.ros.node_main import take_waiting

QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)


@pytest.mark.parametrize('with_info', [False, True])
def test_one_callback_takes_the_backlog_in_order(ros_node, with_info):
    seen, callbacks, subscription = [], [], []

    def handle(msg, info=None) -> None:
        assert (info is not None) == with_info
        seen.append(msg.data)

    def callback(msg, info=None) -> None:
        callbacks.append(msg.data)
        handle(msg, info)
        take_waiting(subscription[0], handle, 30)

    # rclpy passes the info to a callback that takes two arguments and no default.
    cb = (lambda msg, info: callback(msg, info)) if with_info else (lambda msg: callback(msg))
    subscription.append(ros_node.create_subscription(Int32, '/take_waiting_test', cb, QOS))
    publisher = ros_node.create_publisher(Int32, '/take_waiting_test', QOS)
    assert wait_until(lambda: publisher.get_subscription_count() > 0, 10.0)
    for i in range(50):
        publisher.publish(Int32(data=i))
    from rclpy.duration import Duration

    assert publisher.wait_for_all_acked(Duration(seconds=10))  # all 50 in the reader's history
    spin = lambda: ros_node.executor_for_test.spin_once(timeout_sec=0.1)  # noqa: E731
    assert wait_until(lambda: len(seen) == 50, 10.0, spin), seen
    assert seen == list(range(50))  # in the order sent, none twice
    # Each callback took at most its limit: 1 + 30, then 1 + 18; not fifty callbacks.
    assert callbacks == [0, 31], callbacks


def test_a_draining_subscription_hands_over_each_message_once(ros_node):
    from rclpy.duration import Duration

    from wam_cell_description.ros.node_main import draining_subscription

    seen = []
    draining_subscription(ros_node, Int32, '/draining_test', lambda msg: seen.append(msg.data), QOS, 30)
    publisher = ros_node.create_publisher(Int32, '/draining_test', QOS)
    assert wait_until(lambda: publisher.get_subscription_count() > 0, 10.0)
    for i in range(50):
        publisher.publish(Int32(data=i))
    assert publisher.wait_for_all_acked(Duration(seconds=10))
    spin = lambda: ros_node.executor_for_test.spin_once(timeout_sec=0.1)  # noqa: E731
    assert wait_until(lambda: len(seen) == 50, 10.0, spin), seen
    assert seen == list(range(50))
