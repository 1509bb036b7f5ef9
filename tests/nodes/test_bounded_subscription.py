"""bounded_subscription: a message over max_message_bytes is refused before rclpy converts it."""

from rclpy.duration import Duration
from rclpy.qos import QoSProfile, ReliabilityPolicy
from ros_harness import wait_until
from std_msgs.msg import String

from wam_cell_description.ros.node_main import bounded_subscription
from wam_cell_description.ros.parameters import MESSAGE_LIMITS, RequestLimits

QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)


def test_a_message_over_the_bound_is_refused_unread_and_the_next_one_served(ros_node):
    limit = MESSAGE_LIMITS['max_message_bytes'][0]
    limits = RequestLimits(ros_node, MESSAGE_LIMITS)
    served, refused = [], []
    bounded_subscription(
        ros_node, String, '/bounded_test', lambda msg: served.append(msg.data), QOS, limits, refused.append
    )
    publisher = ros_node.create_publisher(String, '/bounded_test', QOS)
    assert wait_until(lambda: publisher.get_subscription_count() > 0, 10.0)
    # A String of n characters is 4 (encapsulation) + 4 (length) + n + 1 (its NUL) serialized bytes.
    at_limit, over = 'a' * (limit - 9), 'b' * (limit - 8)
    for data in ('small', over, at_limit, 'after'):
        publisher.publish(String(data=data))
    assert publisher.wait_for_all_acked(Duration(seconds=30))
    spin = lambda: ros_node.executor_for_test.spin_once(timeout_sec=0.1)  # noqa: E731
    assert wait_until(lambda: len(served) + len(refused) == 4, 30.0, spin), (len(served), refused)
    assert [len(s) for s in served] == [5, limit - 9, 5] and served[-1] == 'after'
    assert len(refused) == 1
    assert f'is over the limit of {limit}' in refused[0], refused[0]
    assert 'parameter max_message_bytes' in refused[0], refused[0]
