"""The `dmp` node: DMP weight vectors to joint trajectories and back."""
import sys

from rclpy.node import Node

from wam_dmp_node.node_main import run_node


class DmpNode(Node):
    """DMP weight vectors to joint trajectories and back."""

    def __init__(self) -> None:
        super().__init__('dmp')
        self.get_logger().info('dmp node started')


def main(args=None) -> int:
    return run_node(DmpNode, args)


if __name__ == '__main__':
    sys.exit(main())
