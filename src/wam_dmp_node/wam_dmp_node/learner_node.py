"""The `learner` node: learning episodes (REPS, coordination matrix, symmetry) started by a service call."""
import sys

from rclpy.node import Node

from wam_dmp_node.node_main import run_node


class LearnerNode(Node):
    """learning episodes (REPS, coordination matrix, symmetry) started by a service call."""

    def __init__(self) -> None:
        super().__init__('learner')
        self.get_logger().info('learner node started')


def main(args=None) -> int:
    return run_node(LearnerNode, args)


if __name__ == '__main__':
    sys.exit(main())
