"""Every executable of docs/design.md §9.2 starts, shows up on the graph under its name, exits 0 on a signal."""

import signal

import pytest
from ros_harness import wait_until

from wam_dmp_node.core.files.mcap_writer import McapRecordingWriter

NODES = [
    ('wam_dmp_node', 'dmp', 'dmp'),
    ('wam_dmp_node', 'learner', 'learner'),
    ('wam_dmp_node', 'recorder', 'recorder'),
    ('wam_dmp_node', 'replay', 'replay'),
    ('wam_sim_bridge', 'sim_bridge', 'sim_bridge'),
    ('wam_sim_bridge', 'virtual_teacher', 'virtual_teacher'),
    ('wam_sim_bridge', 'rollout_worker', 'rollout_worker'),
    ('wam_driver_adapter', 'driver_adapter', 'driver_adapter'),
]


def _node_names(node) -> set:
    return {name for name, _ in node.get_node_names_and_namespaces()}


def _arguments(executable: str, tmp_path) -> tuple:
    """What an executable needs to run at all: replay needs a file (it loops over it here)."""
    if executable != 'replay':
        return ()
    recording = tmp_path / 'one.mcap'
    with McapRecordingWriter(recording) as writer:
        writer.add_topic('/replayed', 'std_msgs/msg/String')
        for i in range(3):
            writer.write_message('/replayed', {'data': f'message {i}'}, log_time_ns=1 + i * 100_000_000)
    return ('-p', f'file:={recording}', '-p', 'loop:=true')


@pytest.mark.parametrize('package,executable,node_name', NODES)
@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM], ids=['SIGINT', 'SIGTERM'])
def test_node_starts_and_exits_cleanly(ros_node, processes, tmp_path, package, executable, node_name, sig):
    proc = processes.start(package, executable, ros_args=_arguments(executable, tmp_path))
    spin = lambda: ros_node.executor_for_test.spin_once(timeout_sec=0.1)  # noqa: E731
    seen = wait_until(lambda: node_name in _node_names(ros_node) or proc.poll() is not None, 30.0, spin)
    assert seen and proc.poll() is None, f'{executable} exited early:\n{processes.log(proc)}'
    assert node_name in _node_names(ros_node)
    code = processes.stop(proc, sig=sig, timeout=10.0)
    assert code == 0, f'{executable} exit code {code} on {sig!r}:\n{processes.log(proc)}'
    # An ordinary shutdown is no fault: nothing at ERROR or FATAL in the log.
    bad = [
        line
        for line in processes.log(proc).splitlines()
        if '[ERROR]' in line or '[FATAL]' in line or 'Traceback' in line
    ]
    assert not bad, f'{executable} logged on {sig!r}:\n' + '\n'.join(bad)


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM], ids=['SIGINT', 'SIGTERM'])
def test_cell_launcher_starts_its_graph_and_exits_cleanly(ros_node, processes, sig):
    proc = processes.start('wam_bringup', 'cell', 'sim', '--only', 'dmp', '--only', 'learner')
    spin = lambda: ros_node.executor_for_test.spin_once(timeout_sec=0.1)  # noqa: E731
    assert wait_until(lambda: {'dmp', 'learner', 'learner_streams'} <= _node_names(ros_node), 30.0, spin), (
        processes.log(proc)
    )
    # The launcher's name remap does not give the learner's streams node the learner's name too.
    names = [name for name, _ in ros_node.get_node_names_and_namespaces()]
    assert names.count('learner') == 1 and names.count('learner_streams') == 1, names
    assert processes.stop(proc, sig=sig, timeout=15.0) == 0, processes.log(proc)
    assert wait_until(lambda: not {'dmp', 'learner'} & _node_names(ros_node), 30.0, spin), (
        f'cell left {sorted({"dmp", "learner"} & _node_names(ros_node))} on the graph 30 s after it exited:\n'
        f'{processes.log(proc)}'
    )


def test_replay_without_a_file_is_refused_with_a_message(processes):
    proc = processes.start('wam_dmp_node', 'replay')
    assert proc.wait(timeout=30) != 0
    assert "'file' is required" in processes.log(proc)
