"""The Jazzy main() idiom shared by every executable of the project."""
from typing import Callable, Optional

import rclpy
from rclpy.executors import Executor, ExternalShutdownException, MultiThreadedExecutor
from rclpy.node import Node


def run_node(make_node: Callable[[], Node], args: Optional[list] = None,
             make_executor: Callable[[], Executor] = lambda: MultiThreadedExecutor(num_threads=4)) -> int:
    """Init, spin make_node() on make_executor() (multi-threaded by default), shut down cleanly.

    rclpy's default signal handlers turn SIGINT and SIGTERM into a context
    shutdown, which ends spin() with ExternalShutdownException: both exit 0.
    """
    rclpy.init(args=args)
    node = None
    executor = make_executor()
    try:
        node = make_node()
        executor.add_node(node)
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        executor.shutdown()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0
