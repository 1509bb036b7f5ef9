"""Suite-wide setup: DDS isolated per run and per worker, ROS-free imports from src/, shared fixtures."""

import os
import pathlib
import random
import re
import sys

import pytest

# DDS isolation must be in the environment before rclpy (or any child process) starts. The run's
# domain is worker 0's; parallel workers (`make test`: pytest -n; gw1, gw2, ... also for a worker
# restarted after a crash) take the next ones, within the tests' 1-100 (two benchmarks use 101-200).
_run_domain = int(os.environ.setdefault('ROS_DOMAIN_ID', str(random.randint(1, 100))))
_worker = int(re.sub(r'\D', '', os.environ.get('PYTEST_XDIST_WORKER', '')) or 0)
os.environ['ROS_DOMAIN_ID'] = str(_run_domain if _worker == 0 else 1 + (_run_domain - 1 + _worker) % 100)
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('MPLBACKEND', 'Agg')

ROOT = pathlib.Path(__file__).resolve().parents[1]
# The core modules import without ROS: make them importable from a plain checkout too.
for package in ('wam_cell_description', 'wam_dmp_node', 'wam_sim_bridge', 'wam_driver_adapter', 'wam_bringup'):
    source = str(ROOT / 'src' / package)
    if source not in sys.path:
        sys.path.append(source)

import fuzz_report  # noqa: E402
from ros_harness import ProcessGroup, resting_spin  # noqa: E402


def pytest_sessionfinish(session):
    """A parallel worker hands its fuzz tally to the controlling process, which prints it."""
    if hasattr(session.config, 'workeroutput'):
        session.config.workeroutput['fuzz_counts'] = fuzz_report.tally()


@pytest.hookimpl(optionalhook=True)
def pytest_testnodedown(node, error):
    if hasattr(node, 'workeroutput'):
        fuzz_report.merge(node.workeroutput.get('fuzz_counts', {}))
    else:  # the worker died: its tally died with it
        fuzz_report.LOST.append(node.gateway.id)


def pytest_terminal_summary(terminalreporter):
    fuzz_report.write_summary(terminalreporter)


@pytest.fixture
def processes(tmp_path):
    """Start executables as processes; all of them are stopped when the test ends."""
    group = ProcessGroup(tmp_path)
    try:
        yield group
    finally:
        group.stop_all()


@pytest.fixture
def ros_node():
    """An rclpy node in its own context, with an executor for spinning."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    context = rclpy.context.Context()
    rclpy.init(context=context)
    node = rclpy.create_node(f'test_client_{os.getpid()}', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    node.executor_for_test = executor
    try:
        yield node
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=context)


@pytest.fixture
def cell_client(ros_node):
    """make(kinds) -> a CellClient on the test's node (the facade the demo uses)."""
    from wam_bringup.cell_client import SERVICES, CellClient

    # Rested: a test's node often also watches the arms' 500 Hz states (ros_harness.resting_spin).
    spin = resting_spin(ros_node.executor_for_test)
    made = []

    def make(kinds=tuple(SERVICES)):
        made.append(CellClient(ros_node, spin, kinds))
        return made[-1]

    yield make
    for client in made:
        client.close()
