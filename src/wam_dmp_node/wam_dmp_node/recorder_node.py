"""The `recorder` node: records kinesthetic demonstrations to MCAP."""
import sys

from rclpy.node import Node

from wam_dmp_node.node_main import run_node


class RecorderNode(Node):
    """records kinesthetic demonstrations to MCAP."""

    def __init__(self) -> None:
        super().__init__('recorder')
        self.get_logger().info('recorder node started')


def main(args=None) -> int:
    return run_node(RecorderNode, args)


if __name__ == '__main__':
    sys.exit(main())
