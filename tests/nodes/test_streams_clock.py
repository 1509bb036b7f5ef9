"""streams_node: on sim time, the owner's clock is set by the streams node's /clock subscription alone."""

from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from ros_harness import wait_until
from rosgraph_msgs.msg import Clock

from wam_cell_description.ros.node_main import streams_node


def test_the_owner_clock_follows_the_streams_node_clock(ros_node):
    owner = Node(
        'streams_clock_owner',
        context=ros_node.context,
        parameter_overrides=[Parameter('use_sim_time', value=True)],
        start_parameter_services=False,
    )
    streams = streams_node(owner)
    executor = SingleThreadedExecutor(context=ros_node.context)
    executor.add_node(streams)  # the owner is not spun at all
    try:
        # No /clock on the owner's (multi-threaded) executor: one subscription, on the streams node.
        assert '/clock' not in [s.topic_name for s in owner.subscriptions]
        assert [s.topic_name for s in streams.subscriptions] == ['/clock']
        clock = ros_node.create_publisher(
            Clock, '/clock', QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)
        )
        assert wait_until(lambda: clock.get_subscription_count() > 0, 10.0)
        message = Clock()
        message.clock.sec, message.clock.nanosec = 12, 500_000_000

        def published_and_spun() -> None:
            clock.publish(message)
            executor.spin_once(timeout_sec=0.05)

        assert wait_until(lambda: owner.get_clock().now().nanoseconds == 12_500_000_000, 10.0, published_and_spun)
        assert streams.get_clock().now().nanoseconds == 12_500_000_000
    finally:
        executor.shutdown()
        streams.destroy_node()
        owner.destroy_node()
