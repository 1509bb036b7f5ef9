"""Shared pieces of the recorder/replay integration tests."""

import pathlib
import sys

from ros_harness import wait_until

PUBLISHER = pathlib.Path(__file__).with_name('joint_state_publisher.py')


def spin_for(node, seconds: float) -> None:
    """Spin the test node for a while (lets discovery and callbacks run)."""
    wait_until(lambda: False, seconds, poll=lambda: node.executor_for_test.spin_once(timeout_sec=0.02))


def call(node, srv_type, name: str, request, timeout: float = 20.0):
    """Call a service with bounded waits; fails the test instead of hanging."""
    client = node.create_client(srv_type, name)
    try:
        spin = lambda: node.executor_for_test.spin_once(timeout_sec=0.05)  # noqa: E731
        assert wait_until(client.service_is_ready, 15.0, poll=spin), f'{name} not available'
        future = client.call_async(request)
        assert wait_until(future.done, timeout, poll=spin), f'{name} did not answer'
        return future.result()
    finally:
        node.destroy_client(client)


def start_publisher(group, *args: str):
    """The test JointState/PoseStamped publisher as a process of ``group``."""
    return group.start_command([sys.executable, str(PUBLISHER), *args], label='publisher')
