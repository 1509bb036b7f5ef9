"""Every executable of SPEC 9.2 starts, shows up on the ROS graph under its node name, and exits 0 on a signal."""
import signal

import pytest

from ros_harness import wait_until

NODES = [
    ('wam_dmp_node', 'dmp', 'dmp'),
    ('wam_dmp_node', 'learner', 'learner'),
    ('wam_dmp_node', 'recorder', 'recorder'),
    ('wam_dmp_node', 'replay', 'replay'),
    ('wam_sim_bridge', 'sim_bridge', 'sim_bridge'),
    ('wam_sim_bridge', 'virtual_teacher', 'virtual_teacher'),
]


def _node_names(node) -> set:
    return {name for name, _ in node.get_node_names_and_namespaces()}


@pytest.mark.parametrize('package,executable,node_name', NODES)
@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM], ids=['SIGINT', 'SIGTERM'])
def test_node_starts_and_exits_cleanly(ros_node, processes, package, executable, node_name, sig):
    proc = processes.start(package, executable)
    spin = lambda: ros_node.executor_for_test.spin_once(timeout_sec=0.1)  # noqa: E731
    seen = wait_until(lambda: node_name in _node_names(ros_node) or proc.poll() is not None, 30.0, spin)
    assert seen and proc.poll() is None, f'{executable} exited early:\n{processes.log(proc)}'
    assert node_name in _node_names(ros_node)
    code = processes.stop(proc, sig=sig, timeout=10.0)
    assert code == 0, f'{executable} exit code {code} on {sig!r}:\n{processes.log(proc)}'


def test_cell_launcher_starts_and_exits_cleanly(processes):
    proc = processes.start('wam_bringup', 'cell', '--help')
    assert proc.wait(timeout=30) == 0, processes.log(proc)
