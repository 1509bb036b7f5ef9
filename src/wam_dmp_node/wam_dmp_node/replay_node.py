"""The `replay` node: republishes an MCAP demonstration on its topics."""
import sys

from rclpy.node import Node

from wam_dmp_node.node_main import run_node


class ReplayNode(Node):
    """republishes an MCAP demonstration on its topics."""

    def __init__(self) -> None:
        super().__init__('replay')
        self.get_logger().info('replay node started')


def main(args=None) -> int:
    return run_node(ReplayNode, args)


if __name__ == '__main__':
    sys.exit(main())
