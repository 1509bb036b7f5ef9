"""Many rollout workers behind one learner over DDS (docs/scaling.md): split, late join, a SIGKILL, same rewards.

One learner (sim backend, discovery on) and three ``rollout_worker`` processes, each in its own
namespace. The same seeded episode runs three times: on one worker; on one worker with a second
joining after the first update; on three workers with one SIGKILLed while it executes a share.
Every run must give the same rewards (to 1e-9), so no rollout was lost, counted twice or run
differently, and the learner's log must show each batch's split and the re-sent share.
"""

import os
import re
import signal

import numpy as np
import pytest
from demo_files import write_slow_demo
from ros_harness import wait_until

NAMES = {'left': [f'wam_j{i}' for i in range(1, 8)]}
TOPICS = {'left': '/left/wam/joint_states'}
EPISODE = dict(task='via_point', backend='sim', num_updates=3, rollouts_per_update=24, seed=11)
BATCH = EPISODE['rollouts_per_update'] + 1  # the learner executes the mean with its samples
# Unbuffered node logs: the test acts on a worker's "executing" line as soon as it is written.
LOG_ENV = {'RCUTILS_LOGGING_BUFFERED_STREAM': '0'}


def _service(name: str) -> str:
    return f'/{name}/execute_rollouts'


@pytest.fixture
def pool(cell_client, processes, tmp_path):
    learner_proc = processes.start(
        'wam_dmp_node',
        'learner',
        ros_args=(
            '-p',
            f'output_dir:={tmp_path / "episodes"}',
            '-p',
            'demo_dt:=0.03',
            '-p',
            f'sim_services:=[{_service("w1")}]',
            '-p',
            'sim_discovery:=true',
            # A worker stopped or killed mid-share is late 1 s plus 1.5 times its expected time after the send.
            '-p',
            'straggler_slack:=1.0',
            '-p',
            'straggler_factor:=1.5',
        ),
        env=LOG_ENV,
    )
    learner = cell_client(('learn', 'status'))
    assert learner.wait_answering(learner.clients, 30.0), processes.log(learner_proc)
    demo = tmp_path / 'demo.mcap'
    write_slow_demo(demo, 'via_point', stretch=4.0, topics=TOPICS, joint_names=NAMES)
    return learner, learner_proc, str(demo)


def _worker(processes, name: str):
    return processes.start('wam_sim_bridge', 'rollout_worker', ros_args=('-r', f'__ns:=/{name}'), env=LOG_ENV)


def _ready(learner, *names: str) -> bool:
    """Every named worker's service is on the learner's graph."""

    def there() -> bool:
        found = {n for n, _ in learner.node.get_service_names_and_types()}
        return all(_service(name) in found for name in names)

    return wait_until(there, 60.0, learner.spin_once)


def _run(learner, processes, learner_proc, demo: str, during=None):
    response = learner.call('learn', demo_file=demo, **EPISODE)
    assert response.accepted, response.message
    if during is not None:
        during(response.episode_id)
    result = learner.wait_result(response.episode_id, 180.0)
    assert result.state == 'succeeded', f'{result.message}\n{processes.log(learner_proc)[-4000:]}'
    return np.asarray(result.mean_rewards), [u.sample_reward_mean for u in learner.updates(response.episode_id)]


def _splits(log: str, episode_start: int) -> list[dict[str, int]]:
    """Each 'sent' line of the learner's log after ``episode_start``: worker -> rollouts."""
    lines = [line for line in log[episode_start:].splitlines() if re.search(r'\]: sent \d+ rollouts: ', line)]
    return [
        {w: int(n) for w, n in re.findall(r'(/\S+/execute_rollouts) (\d+)', line.split(' rollouts: ', 1)[1])}
        for line in lines
    ]


def test_workers_split_join_fail_and_give_the_same_rewards(pool, processes):
    learner, learner_proc, demo = pool
    w1 = _worker(processes, 'w1')
    assert _ready(learner, 'w1'), processes.log(w1)

    # One worker.
    alone, alone_samples = _run(learner, processes, learner_proc, demo)
    # A batch per update (its rollouts and the mean), then the learned mean alone.
    splits = _splits(processes.log(learner_proc), 0)
    assert [sum(s.values()) for s in splits] == [BATCH] * EPISODE['num_updates'] + [1], splits
    assert all(set(split) == {_service('w1')} for split in splits), splits

    # A second worker joins mid-episode: the first is stopped while it executes the second batch, the
    # second starts, and the learner hands it the late share; from the next batch on it has its own.
    mark = len(processes.log(learner_proc))
    executed = processes.log(w1).count('executing ')
    started = {}

    def join(episode_id: str) -> None:
        assert wait_until(lambda: processes.log(w1).count('executing ') >= executed + 2, 60.0, period=0.005)
        os.killpg(w1.pid, signal.SIGSTOP)
        try:
            started['w2'] = _worker(processes, 'w2')
            handed = f'late on {_service("w1")}, also sent'
            assert wait_until(lambda: handed in processes.log(learner_proc)[mark:], 60.0, period=0.05), processes.log(
                learner_proc
            )[mark:][-3000:]
        finally:
            os.killpg(w1.pid, signal.SIGCONT)

    joined, joined_samples = _run(learner, processes, learner_proc, demo, join)
    splits = _splits(processes.log(learner_proc), mark)
    assert [sum(s.values()) for s in splits] == [BATCH] * EPISODE['num_updates'] + [1], splits
    assert splits[0] == {_service('w1'): BATCH}, splits
    assert set(splits[-2]) == {_service('w1'), _service('w2')}, splits

    # Three workers; the second is SIGKILLed while it executes its share of a later batch.
    w3 = _worker(processes, 'w3')
    assert _ready(learner, 'w1', 'w2', 'w3'), processes.log(w3)
    mark = len(processes.log(learner_proc))
    w2 = started['w2']
    batches_before = processes.log(w2).count('executing ')

    def kill(episode_id: str) -> None:
        # Its second batch of this episode: by then the learner has measured its rate.
        executing = lambda: processes.log(w2).count('executing ') >= batches_before + 2  # noqa: E731
        assert wait_until(executing, 60.0, period=0.005), processes.log(w2)
        w2.send_signal(signal.SIGKILL)

    failed_over, failed_samples = _run(learner, processes, learner_proc, demo, kill)
    log = processes.log(learner_proc)[mark:]
    assert f'late on {_service("w2")}, also sent' in log or f'{_service("w2")} failed' in log, log[-4000:]
    assert any(set(s) == {_service(w) for w in ('w1', 'w2', 'w3')} for s in _splits(log, 0)), log[-4000:]

    # The same seed, the same rewards: with 1 worker, 1 then 2, and 3 of which one died.
    for other, samples in ((joined, joined_samples), (failed_over, failed_samples)):
        np.testing.assert_allclose(other, alone, rtol=0.0, atol=1e-9)
        np.testing.assert_allclose(samples, alone_samples, rtol=0.0, atol=1e-9)
    assert w1.poll() is None and w3.poll() is None
