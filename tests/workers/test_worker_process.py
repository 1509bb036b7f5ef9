"""rollout_worker as a process (its name, clean exits, a bad parameter); the learner's worker list (scaling.md §1)."""

import signal

import pytest
from ros_harness import wait_until


def _bad_lines(log: str) -> list[str]:
    return [line for line in log.splitlines() if '[ERROR]' in line or '[FATAL]' in line or 'Traceback' in line]


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM], ids=['SIGINT', 'SIGTERM'])
def test_a_worker_names_itself_and_exits_cleanly(ros_node, processes, sig):
    proc = processes.start('wam_sim_bridge', 'rollout_worker')
    spin = lambda: ros_node.executor_for_test.spin_once(timeout_sec=0.1)  # noqa: E731
    ours = f'_{proc.pid}'  # the default namespace ends with the process id

    def served() -> list[str]:
        return [
            name
            for name, types in ros_node.get_service_names_and_types()
            if 'wam_learning_msgs/srv/ExecuteRollouts' in types and name.endswith(f'{ours}/execute_rollouts')
        ]

    assert wait_until(lambda: served() or proc.poll() is not None, 30.0, spin), processes.log(proc)
    assert proc.poll() is None, processes.log(proc)
    assert served()[0].startswith('/rollout_workers/w_')
    code = processes.stop(proc, sig=sig, timeout=10.0)
    assert code == 0, f'exit code {code} on {sig!r}:\n{processes.log(proc)}'
    assert not _bad_lines(processes.log(proc)), processes.log(proc)


def test_a_bad_parameter_is_refused_at_start(processes):
    proc = processes.start('wam_sim_bridge', 'rollout_worker', ros_args=('-p', 'hold_positions:=[0.1, 0.2]'))
    assert proc.wait(timeout=30.0) == 1
    assert 'hold_positions needs 7 finite values' in processes.log(proc)


def test_the_learner_refuses_a_worker_list_it_cannot_use(processes):
    proc = processes.start('wam_dmp_node', 'learner', ros_args=('-p', "sim_services:=['/w1/execute_rollouts', 'a b']"))
    assert proc.wait(timeout=30.0) == 1
    assert "parameter sim_services: 'a b' is no service name" in processes.log(proc)
