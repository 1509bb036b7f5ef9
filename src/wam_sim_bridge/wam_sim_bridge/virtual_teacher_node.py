"""The `virtual_teacher` node: guides the sim arms in free drive along a scripted path."""
import sys

from rclpy.node import Node

from wam_dmp_node.node_main import run_node


class VirtualTeacherNode(Node):
    """guides the sim arms in free drive along a scripted path."""

    def __init__(self) -> None:
        super().__init__('virtual_teacher')
        self.get_logger().info('virtual_teacher node started')


def main(args=None) -> int:
    return run_node(VirtualTeacherNode, args)


if __name__ == '__main__':
    sys.exit(main())
