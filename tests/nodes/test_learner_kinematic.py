"""The learner node on the kinematic backend: service-started episodes equal the core loop."""

import json
import pathlib

import numpy as np
import pytest
from ros_harness import wait_until

from wam_dmp_node.core.learning import Episode, EpisodeConfig

EPISODE_FILES = (
    'config.json',
    'checkpoint.npz',
    'progress.csv',
    'learning_curve.png',
    'learned_parameters.json',
    'learned_motion.mcap',
    'result.json',
)


def test_graph_episode_equals_core_loop(learner):
    fields = dict(
        task='via_point',
        algorithm='reps',
        reduction='coordination',
        latent_dims=2,
        num_updates=6,
        rollouts_per_update=20,
        seed=7,
    )
    response = learner.call('learn', **fields)
    assert response.accepted, response.message
    result = learner.wait_result(response.episode_id, 60.0)
    assert result.state == 'succeeded', result.message
    core = Episode(
        EpisodeConfig(
            task='via_point',
            algorithm='reps',
            reduction='coordination',
            latent_dims=2,
            num_updates=6,
            rollouts_per_update=20,
            seed=7,
        )
    )
    records = core.run()
    expected = np.array([r.mean_reward for r in records])
    np.testing.assert_allclose(result.mean_rewards, expected, rtol=0, atol=1e-9)
    updates = learner.updates(response.episode_id)
    assert [p.update for p in updates] == list(range(1, 7)), 'progress must arrive every update'
    np.testing.assert_allclose([p.mean_reward for p in updates], expected, rtol=0, atol=1e-9)
    assert all(p.num_updates == 6 and p.kl > 0 for p in updates)
    folder = pathlib.Path(result.output_dir)
    for name in EPISODE_FILES:
        assert (folder / name).is_file(), name
    assert json.loads((folder / 'result.json').read_text())['state'] == 'succeeded'
    assert result.learned_arms == ['left'] and len(result.learned[0].weights) == 70


def test_bad_requests_are_refused_and_the_node_keeps_serving(learner, tmp_path):
    bad = {
        'unknown task': dict(task='juggling'),
        'unknown algorithm': dict(task='via_point', algorithm='gradient'),
        'unknown reduction': dict(task='via_point', reduction='pca'),
        'unknown backend': dict(task='via_point', backend='hardware'),
        'latent_dims above the joint count': dict(task='via_point', reduction='coordination', latent_dims=8),
        'missing demo file': dict(task='via_point', demo_file=str(tmp_path / 'missing.mcap')),
        'missing checkpoint': dict(resume_from=str(tmp_path / 'nowhere')),
        'no task': dict(),
    }
    for label, fields in bad.items():
        response = learner.call('learn', **fields)
        assert not response.accepted, label
        assert response.message, label
    started = learner.call('learn', task='via_point', num_updates=200, rollouts_per_update=500, seed=1)
    assert started.accepted, started.message
    again = learner.call('learn', task='via_point', num_updates=2)
    assert not again.accepted and 'running' in again.message
    status = learner.call('status')
    assert status.found and status.progress.episode_id == started.episode_id
    assert wait_until(lambda: len(learner.updates(started.episode_id)) >= 2, 30.0, learner.spin_once)
    cancel = learner.call('cancel')
    assert cancel.success
    seen_at_cancel = len(learner.updates(started.episode_id))
    result = learner.wait_result(started.episode_id, 30.0)
    # It stops within one batch: the update running when the cancel arrived (plus one in flight).
    assert result.state == 'cancelled' and result.updates_done <= seen_at_cancel + 2, (
        result.updates_done,
        seen_at_cancel,
    )
    assert not learner.call('cancel').success
    after = learner.call('learn', task='via_point', num_updates=2, rollouts_per_update=10)
    assert after.accepted, after.message
    assert learner.wait_result(after.episode_id, 30.0).state == 'succeeded'


def test_result_is_latched_for_a_late_subscriber(cell_client, learner):
    response = learner.call('learn', task='via_point', num_updates=2, rollouts_per_update=10)
    assert response.accepted
    assert wait_until(
        lambda: any(p.state == 'succeeded' for p in learner.progress if p.episode_id == response.episode_id),
        30.0,
        learner.spin_once,
    )
    late = cell_client(())
    assert late.wait_result(response.episode_id, 10.0).state == 'succeeded'


def test_shutdown_during_an_episode_keeps_its_files(cell_client, processes, tmp_path):
    proc = processes.start('wam_dmp_node', 'learner', ros_args=('-p', f'output_dir:={tmp_path}'))
    client = cell_client(('learn', 'cancel', 'status'))
    assert client.wait_answering(client.clients, 30.0), processes.log(proc)
    response = client.call('learn', task='via_point', num_updates=1000, rollouts_per_update=30)
    assert response.accepted, response.message
    assert wait_until(lambda: len(client.updates(response.episode_id)) >= 3, 30.0, client.spin_once)
    assert processes.stop(proc) == 0, processes.log(proc)
    folder = tmp_path / response.episode_id
    result = json.loads((folder / 'result.json').read_text())
    assert result['state'] == 'cancelled' and result['updates_done'] >= 3
    assert (folder / 'checkpoint.npz').is_file()


@pytest.mark.parametrize('algorithm', ['pi-bb', 'cma-es'])
def test_robot_regime_peers_through_the_graph_equal_the_core_loop(learner, algorithm):
    fields = dict(task='via_point', algorithm=algorithm, regime='robot', num_updates=4, seed=5)
    response = learner.call('learn', **fields)
    assert response.accepted, response.message
    result = learner.wait_result(response.episode_id, 60.0)
    assert result.state == 'succeeded', result.message
    core = Episode(EpisodeConfig(**fields))
    expected = np.array([r.mean_reward for r in core.run()])
    np.testing.assert_allclose(result.mean_rewards, expected, rtol=0, atol=1e-9)
    folder = pathlib.Path(result.output_dir)
    config = json.loads((folder / 'config.json').read_text())
    assert (config['algorithm'], config['rollouts_per_update'], config['reuse']) == (
        algorithm,
        12,
        algorithm != 'cma-es',
    )
    # cma-es keeps its optimizer's state: no checkpoint, and nothing to resume from
    assert (folder / 'checkpoint.npz').is_file() == (algorithm != 'cma-es')
    if algorithm == 'cma-es':
        refused = learner.call('learn', resume_from=str(folder))
        assert not refused.accepted and refused.message
