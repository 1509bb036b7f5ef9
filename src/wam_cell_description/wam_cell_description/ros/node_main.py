"""The Jazzy main() idiom shared by every executable of the project, and the streams node beside a node.

rclpy's multi-threaded executor costs milliseconds of CPU per callback: measured here, one core relays
about 200 JointState messages a second through it, against 2000 at 43 % of a core through the
single-threaded executor. A node that both blocks in service callbacks (so needs threads) and handles
500 Hz streams therefore keeps its streams on a :func:`streams_node` of its own, which :func:`run_node`
spins on a single-threaded executor in its own thread (docs/design.md §2.2).
"""

import os
import signal
import sys
import threading
from typing import Callable, Optional

import rclpy
from rclpy.exceptions import InvalidHandle
from rclpy.executors import Executor, ExternalShutdownException, MultiThreadedExecutor, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message
from rclpy.signals import SignalHandlerOptions

from ..request_limits import RequestRefused

STREAMS_SUFFIX = '_streams'


def streams_node(owner: Node) -> Node:
    """A node ``<owner>_streams`` for the owner's high-rate subscriptions and timers, on the owner's clock.

    :func:`run_node` spins it on a single-threaded executor in a thread of its own and destroys it
    after the owner. It shares the owner's ``use_sim_time``; it serves no parameters of its own.
    """
    name = owner.get_name() + STREAMS_SUFFIX
    streams = Node(
        name,
        namespace=owner.get_namespace(),
        context=owner.context,
        # A launcher's name remap (__node:=, as `cell` and launch_ros give) applies to every node of the
        # process; a local one takes precedence, so the two nodes keep two names.
        cli_args=['--ros-args', '-r', f'__node:={name}'],
        parameter_overrides=[Parameter('use_sim_time', value=owner.get_parameter('use_sim_time').value)],
        start_parameter_services=False,
    )
    companions = owner.__dict__.setdefault('streams_nodes', [])
    companions.append(streams)
    if len(companions) == 1 and streams.get_parameter('use_sim_time').value:
        # The owner's sim clock is set from here: on the owner's multi-threaded executor every /clock
        # message (100 Hz) cost a wait set over all of the node's entities, 27 % of a core for the
        # learner at rest, on the interpreter its streams thread needs (docs/design.md §2.2).
        owner._time_source.detach_node()
        streams._time_source.attach_clock(owner.get_clock())
    return streams


def take_waiting(subscription, handle: Callable[..., None], limit: int) -> int:
    """Hand the messages already waiting on ``subscription`` to ``handle`` in order, at most ``limit``.

    ``handle`` gets what the subscription's callback gets: the message and, for a callback that asks
    for it, its info. One executor cycle per message costs a node several times the message's own
    work, so a streams callback that also takes the backlog lets a node that fell behind catch up
    instead of falling further behind. Returns how many it took.
    """
    with_info = subscription._callback_type is subscription.CallbackType.WithMessageInfo
    for count in range(limit):
        try:
            with subscription.handle:
                taken = subscription.handle.take_message(subscription.msg_type, subscription.raw)
        except InvalidHandle:  # destroyed meanwhile by another thread (its owner closed it)
            return count
        if taken is None:
            return count
        handle(*(taken if with_info else taken[:1]))
    return limit


def draining_subscription(
    node: Node, msg_type, topic: str, handle: Callable[..., None], qos, limit: int, *, raw: bool = False
):
    """A subscription whose callback hands each message to ``handle`` and then the backlog (:func:`take_waiting`)."""
    created = []

    def callback(msg) -> None:
        handle(msg)
        take_waiting(created[0], handle, limit)

    created.append(node.create_subscription(msg_type, topic, callback, qos, raw=raw))
    return created[0]


def bounded_subscription(
    node: Node,
    msg_type,
    topic: str,
    callback: Callable[..., None],
    qos,
    limits,
    refuse: Callable[[str], None],
    **kwargs,
):
    """A subscription that converts a message for ``callback`` only if it is within ``max_message_bytes``.

    rclpy turns a message into Python objects before any callback sees it, in time and memory in
    proportion to its size (about 10 MB/s on two slow cores): one huge message would hold the node
    for as long and could exhaust its memory. This subscription takes messages serialized and hands
    ``refuse(reason)`` one over the bound (``limits``, a RequestLimits with MESSAGE_LIMITS) before
    converting anything (docs/design.md §11).
    """
    bound = limits['max_message_bytes']  # read-only: read once, not per message of a 500 Hz stream

    def on_serialized(data: bytes) -> None:
        if len(data) > bound:
            try:
                limits.check('max_message_bytes', len(data), f'a {topic} message (serialized bytes)')
            except RequestRefused as exc:
                refuse(str(exc))
            return
        callback(deserialize_message(data, msg_type))

    return node.create_subscription(msg_type, topic, on_serialized, qos, raw=True, **kwargs)


def _spin_in_thread(executor: Executor, stop: threading.Event) -> threading.Thread:
    """Spin ``executor`` in a daemon thread until ``stop`` is set or the context shuts down."""

    def spin() -> None:
        try:
            while executor.context.ok() and not stop.is_set():
                try:
                    executor.spin_once(timeout_sec=0.1)
                except InvalidHandle:
                    # An entity destroyed by another thread (a backend closing its subscriptions)
                    # while this wait was being built: the next wait is built without it.
                    continue
        except (KeyboardInterrupt, ExternalShutdownException):
            pass
        except Exception:
            if executor.context.ok():
                raise
            # SIGINT shut the context down under the wait: a clean stop.

    thread = threading.Thread(target=spin, name='streams', daemon=True)
    thread.start()
    return thread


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
    The node's :func:`streams_node` companions spin meanwhile, on one single-threaded executor in a
    thread of its own.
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
    # Built here, with the other, so that a SIGINT cannot land in the middle of building it.
    streams_executor = SingleThreadedExecutor()
    streams_thread = None
    stop_streams = threading.Event()
    try:
        node = make_node()
        executor.add_node(node)
        for streams in getattr(node, 'streams_nodes', []):
            streams_executor.add_node(streams)
        if getattr(node, 'streams_nodes', []):
            streams_thread = _spin_in_thread(streams_executor, stop_streams)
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
        stop_streams.set()
        if streams_thread is not None:
            streams_thread.join(2.0)
        streams_executor.shutdown()
        for streams in getattr(node, 'streams_nodes', []):
            streams.destroy_node()
        rclpy.try_shutdown()
    return code
