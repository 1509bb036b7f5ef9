"""The learner on the sim backend and on the robot backend against the sim bridge.

Batches through the sim bridge, and the robot backend on its live arms; a dead bridge fails the
episode with its checkpoint, which resumes.
"""

import json
import signal
import time
from pathlib import Path

import numpy as np
import pytest
from demo_files import write_slow_demo
from ros_harness import wait_until

NAMES = {arm: [f'wam_j{i}' for i in range(1, 8)] for arm in ('left', 'right')}
TOPICS = {arm: f'/{arm}/wam/joint_states' for arm in ('left', 'right')}


@pytest.fixture
def cell(cell_client, processes, tmp_path):
    bridge = processes.start('wam_sim_bridge', 'sim_bridge')
    # File demonstrations are played three times slower than the tasks' 1 s synthetic ones (which exceed the
    # WAM velocity limits the bridge enforces) and resampled at 0.03 s: the same 100 samples per motion.
    learner_proc = processes.start(
        'wam_dmp_node',
        'learner',
        ros_args=(
            '-p',
            f'output_dir:={tmp_path / "episodes"}',
            '-p',
            'execute_timeout:=20.0',
            '-p',
            'demo_dt:=0.03',
            # Three busy processes on two cores: allow the bridge's joint_states a longer pause than a real driver.
            '-p',
            'state_timeout:=5.0',
            '-p',
            'use_sim_time:=true',
        ),
    )
    learner = cell_client(('learn', 'cancel', 'status'))
    assert learner.wait_answering(learner.clients, 30.0), processes.log(learner_proc)
    return learner, bridge, learner_proc


def test_sim_backend_episode(cell, processes, tmp_path):
    learner, bridge, learner_proc = cell
    demo = tmp_path / 'demo.mcap'
    write_slow_demo(demo, 'symmetric_via_points', stretch=3.0, topics=TOPICS, joint_names=NAMES)
    response = learner.call(
        'learn',
        task='symmetric_via_points',
        demo_file=str(demo),
        reduction='symmetry',
        backend='sim',
        regime='robot',  # 12 rollouts per update, the update before's re-used, adaptive coordination
        num_updates=3,
        seed=3,
    )
    assert response.accepted, response.message
    result = learner.wait_result(response.episode_id, 240.0)
    assert result.state == 'succeeded', f'{result.message}\n{processes.log(learner_proc)}\n{processes.log(bridge)}'
    assert [p.update for p in learner.updates(response.episode_id)] == [1, 2, 3]
    assert np.all(np.isfinite(result.mean_rewards))
    folder = Path(result.output_dir)
    config = json.loads((folder / 'config.json').read_text())
    assert (config['regime'], config['rollouts_per_update'], config['reuse']) == ('robot', 12, True)
    assert config['explained_variance'] > 0.0
    for name in (
        'config.json',
        'checkpoint.npz',
        'progress.csv',
        'learning_curve.png',
        'learned_parameters.json',
        'learned_motion.mcap',
        'result.json',
    ):
        assert (folder / name).is_file(), name


def test_robot_backend_against_the_sim_bridge(cell, processes, tmp_path):
    learner, bridge, learner_proc = cell
    demo = tmp_path / 'demo.mcap'
    write_slow_demo(demo, 'via_point', stretch=4.0, topics={'left': TOPICS['left']}, joint_names=NAMES)
    response = learner.call(
        'learn', task='via_point', demo_file=str(demo), backend='robot', num_updates=1, rollouts_per_update=2, seed=4
    )
    assert response.accepted, response.message
    result = learner.wait_result(response.episode_id, 180.0)
    assert result.state == 'succeeded', f'{result.message}\n{processes.log(learner_proc)}\n{processes.log(bridge)}'
    assert np.isfinite(result.final_reward)


def test_dead_bridge_fails_the_episode_and_resume_finishes_it(cell, cell_client, processes, tmp_path):
    learner, bridge, learner_proc = cell
    demo = tmp_path / 'demo.mcap'
    write_slow_demo(demo, 'via_point', stretch=4.0, topics={'left': TOPICS['left']}, joint_names=NAMES)
    response = learner.call(
        'learn', task='via_point', demo_file=str(demo), backend='sim', num_updates=6, rollouts_per_update=4, seed=5
    )
    assert response.accepted, response.message
    assert wait_until(lambda: len(learner.updates(response.episode_id)) >= 2, 120.0, learner.spin_once)
    bridge.send_signal(signal.SIGKILL)
    killed = time.monotonic()
    result = learner.wait_result(response.episode_id, 60.0)
    bound = time.monotonic() - killed
    assert result.state == 'failed' and 'checkpoint kept' in result.message
    assert bound < 30.0, f'the failure took {bound:.1f} s (execute_timeout 20 s)'
    done = result.updates_done
    assert 2 <= done < 6
    folder = Path(result.output_dir)
    assert (folder / 'checkpoint.npz').is_file()
    # A killed process leaves no goodbye: wait until discovery has dropped it before its successor starts.
    gone = lambda: 'sim_bridge' not in {n for n, _ in learner.node.get_node_names_and_namespaces()}  # noqa: E731
    assert wait_until(gone, 60.0, learner.spin_once), 'the killed bridge never left the graph'
    bridge = processes.start('wam_sim_bridge', 'sim_bridge')
    back = cell_client(('rollouts',))
    assert back.wait_answering(back.clients, 60.0), processes.log(bridge)
    resumed = learner.call('learn', resume_from=str(folder), backend='sim')
    assert resumed.accepted, resumed.message
    assert resumed.episode_id == response.episode_id
    final = learner.wait_result(resumed.episode_id, 400.0, seen=1)
    assert final.state == 'succeeded' and final.message == 'finished', (
        f'{final.message}\n{processes.log(learner_proc)}\n{processes.log(bridge)}'
    )
    assert final.updates_done == 6, (final.message, [(r.state, r.updates_done) for r in learner.results])
    np.testing.assert_allclose(final.mean_rewards[:done], result.mean_rewards, atol=1e-12)
    assert json.loads((folder / 'result.json').read_text())['updates_done'] == 6
