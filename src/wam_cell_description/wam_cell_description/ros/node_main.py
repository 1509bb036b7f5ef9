"""The Jazzy main() idiom shared by every executable of the project."""

import os
import signal
import sys
import threading
from typing import Callable, Optional

import rclpy
from rclpy.executors import Executor, ExternalShutdownException, MultiThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions


def run_node(
    make_node: Callable[[], Node],
    args: Optional[list] = None,
    make_executor: Callable[[], Executor] = lambda: MultiThreadedExecutor(num_threads=4),
    finished: Optional[Callable[[Node], bool]] = None,
) -> int:
    """Init, spin make_node() on make_executor() (multi-threaded by default), shut down cleanly.

    SIGINT goes to rclpy, which shuts the context down; SIGTERM only ends the loop, so
    destroy_node() still has a working context (to stop threads, finish files, publish a
    last message). Both exit 0. finished(node) ends the loop for a node with a job of its
    own; its exit_code attribute, if set, is the exit code. A ValueError while building the
    node (a bad parameter) is printed and exits 1; SIGINT while it is being built exits 0.
    """
    terminate = threading.Event()
    # rclpy's SIGINT handler shuts the context down, then calls the handler it found: this one,
    # so no KeyboardInterrupt lands at a random point (a finalizer, half-built node).
    signal.signal(signal.SIGINT, lambda *_: terminate.set())
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.SIGINT)
    signal.signal(signal.SIGTERM, lambda *_: terminate.set())
    node = None
    code = 0
    executor = make_executor()
    try:
        node = make_node()
        executor.add_node(node)
        while rclpy.ok() and not terminate.is_set() and not (finished is not None and finished(node)):
            executor.spin_once(timeout_sec=0.1)
        code = getattr(node, 'exit_code', None) or 0
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except ValueError as error:
        print(f'{os.path.basename(sys.argv[0])}: {error}', file=sys.stderr)
        code = 1
    except Exception:
        if rclpy.ok():
            raise
        # SIGINT during start-up shut the context down under the node being built: a clean stop.
    finally:
        executor.shutdown()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return code
