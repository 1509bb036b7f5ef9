"""The `sim_bridge` node: two WAMs in PyBullet behind the WAM driver interface."""
import sys

from rclpy.node import Node

from wam_dmp_node.node_main import run_node


class SimBridgeNode(Node):
    """two WAMs in PyBullet behind the WAM driver interface."""

    def __init__(self) -> None:
        super().__init__('sim_bridge')
        self.get_logger().info('sim_bridge node started')


def main(args=None) -> int:
    return run_node(SimBridgeNode, args)


if __name__ == '__main__':
    sys.exit(main())
