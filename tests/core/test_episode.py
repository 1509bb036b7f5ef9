"""The learning episode loop (docs/design.md §5–7, 12): behaviour on the thesis tasks, determinism, resume."""

import dataclasses

import numpy as np
import pytest

from wam_dmp_node.core.files.checkpoints import load_checkpoint, save_checkpoint
from wam_dmp_node.core.learning import Episode, EpisodeConfig, KinematicBackend
from wam_dmp_node.core.learning.coordination import project, projection_matrix
from wam_dmp_node.core.learning.demonstration import min_jerk_demonstration
from wam_dmp_node.core.learning.dmp import Rollouts
from wam_dmp_node.core.learning.policy import reps_weights, weighted_gaussian
from wam_dmp_node.core.plots.curves import read_csv, rollouts_to_threshold, threshold, write_csv

SEEDS = range(5)


def _strip(records):
    return [dataclasses.replace(r, elapsed=0.0) for r in records]


def _run(**kwargs):
    episode = Episode(EpisodeConfig(**kwargs))
    episode.run()
    return episode


@pytest.fixture(scope='module')
def via_point_runs():
    """Thesis settings (75 rollouts/update, 100 updates, sigma0^2 = 5000 full / 1000 latent, eps = 0.5)."""
    runs = {'reps': [], 'wmlps': [], 'coord': []}
    for seed in SEEDS:
        runs['reps'].append(_run(task='via_point', algorithm='reps', seed=seed))
        runs['wmlps'].append(_run(task='via_point', algorithm='wmlps', seed=seed))
        runs['coord'].append(
            _run(task='via_point', algorithm='reps', reduction='coordination', latent_dims=2, seed=seed)
        )
    return runs


def test_config_resolution_and_validation():
    cfg = Episode(EpisodeConfig(task='via_point', num_updates=1)).config
    assert (cfg.rollouts_per_update, cfg.epsilon, cfg.sigma0_sq, cfg.num_basis) == (75, 0.5, 5000.0, 10)
    latent = Episode(EpisodeConfig(task='via_point', reduction='coordination', num_updates=1)).config
    assert latent.sigma0_sq == 1000.0 and latent.latent_dims == 2
    assert (latent.sigma_f_sq, latent.sigma_f_decay) == (100.0, 0.9)
    for bad, match in [
        (dict(algorithm='pi2'), 'unknown algorithm'),
        (dict(reduction='pca'), 'unknown reduction'),
        (dict(reduction='coordination', latent_dims=8), 'exceeds the 7 learned joints'),
        (dict(reduction='symmetry'), 'two-arm task'),
        (dict(rollouts_per_update=1), '>= 2'),
        (dict(epsilon=-0.1), 'epsilon'),
        (dict(task='juggling'), 'unknown task'),
    ]:
        with pytest.raises(ValueError, match=match):
            Episode(EpisodeConfig(**{'task': 'via_point', **bad}))
    two = Episode(
        EpisodeConfig(
            task='midpoint_via_points',
            reduction='coordination',
            latent_dims=14,
            task_params={'learners': ['left', 'right']},
            num_updates=1,
        )
    )
    assert two.omega.shape == (14, 14)


def test_reps_beats_wmlps_and_coordination_is_faster(via_point_runs):
    reps = np.array([e.records[-1].mean_reward for e in via_point_runs['reps']])
    wmlps = np.array([e.records[-1].mean_reward for e in via_point_runs['wmlps']])
    demo = via_point_runs['reps'][0].demo_reward
    # REPS improves the demo many-fold; WMLPS with the thesis's exp(R) barely moves (docs/design.md §5.2).
    assert np.all(reps > wmlps + 0.05), (reps, wmlps)
    assert np.all(reps > demo + 0.08)
    # REPS + coordination (r = 2, Sigma_f defaults) reaches plain REPS's final reward in fewer rollouts.
    plain, coord = [], []
    for a, b in zip(via_point_runs['reps'], via_point_runs['coord']):
        target = a.records[-1].mean_reward
        plain.append(rollouts_to_threshold(a.records, target))
        coord.append(rollouts_to_threshold(b.records, target))
    assert np.all(np.isfinite(coord)), coord
    assert np.median(coord) <= 0.6 * np.median(plain), (coord, plain)


def test_deterministic_for_a_seed():
    kw = dict(task='via_point', reduction='coordination', num_updates=8)
    a, b = Episode(EpisodeConfig(seed=3, **kw)), Episode(EpisodeConfig(seed=3, **kw))
    a.run(), b.run()
    assert _strip(a.records) == _strip(b.records)
    np.testing.assert_array_equal(a.policy.mean, b.policy.mean)
    c = Episode(EpisodeConfig(seed=4, **kw))
    c.run()
    assert _strip(c.records) != _strip(a.records)


@pytest.mark.parametrize(
    'reduction,task,params',
    [
        ('coordination', 'via_point', {}),
        ('symmetry', 'symmetric_via_points', {}),
        ('coordination', 'midpoint_via_points', {'learners': ('left', 'right')}),
    ],
)
def test_checkpoint_resume_is_bit_identical(tmp_path, reduction, task, params):
    cfg = EpisodeConfig(
        task=task, reduction=reduction, num_updates=6, rollouts_per_update=20, seed=11, task_params=params
    )
    straight = Episode(cfg)
    straight.run()
    first = Episode(cfg)
    stops = iter([False, False, False, True])
    first.run(should_stop=lambda: next(stops))
    assert len(first.records) == 3
    save_checkpoint(first, tmp_path / 'ck.npz')
    resumed = load_checkpoint(tmp_path / 'ck.npz')
    assert resumed.initial_reward == straight.initial_reward
    seen, calls = [], []
    resumed.run(_Counting(calls), progress=seen.append)
    assert [r.update for r in seen] == [4, 5, 6]
    assert len(calls) == 3  # the batch executed before the stop is in the checkpoint, not executed again
    assert _strip(resumed.records) == _strip(straight.records)
    np.testing.assert_array_equal(resumed.policy.mean, straight.policy.mean)
    np.testing.assert_array_equal(resumed.policy.cov, straight.policy.cov)
    np.testing.assert_array_equal(resumed.omega, straight.omega)
    # The in-memory form as well.
    other = Episode(cfg)
    other.load_state_dict(first.state_dict())
    other.run()
    assert _strip(other.records) == _strip(straight.records)
    with pytest.raises(ValueError, match='different configuration'):
        Episode(dataclasses.replace(cfg, seed=12)).load_state_dict(first.state_dict())


class _Counting(KinematicBackend):
    """The kinematic backend, counting the rollouts of each call."""

    def __init__(self, calls):
        self.calls = calls

    def __call__(self, trajectories):
        self.calls.append(trajectories['left'].positions.shape[0])
        return trajectories


def test_execute_backend_and_passed_demonstrations(tmp_path):
    calls, sent = [], []

    def lagging(trajectories):
        # A backend whose measured joints lag the plan by one step.
        calls.append(trajectories['left'].positions.shape[0])
        r = trajectories['left']
        sent.append(r.positions[-1].copy())
        lag = np.concatenate([r.positions[:, :1], r.positions[:, :-1]], axis=1)
        return {'left': Rollouts(lag, r.velocities, r.accelerations)}

    cfg = EpisodeConfig(task='via_point', num_updates=3, rollouts_per_update=10)
    plain, measured = Episode(cfg), Episode(cfg)
    assert np.isnan(measured.initial_reward)  # measured with the first batch
    plain.run()
    measured.run(lagging)
    assert measured.initial_reward != plain.initial_reward  # the mean goes through the backend too
    # One call per update: the rollouts of the next update ride with the mean of the one just made.
    assert calls == [11, 11, 11, 1]
    np.testing.assert_array_equal(sent[-1], measured.mean_trajectories()['left'].positions[0])
    np.testing.assert_array_equal(measured.mean_measured['left'].positions[0, 1:], sent[-1][:-1])
    assert [r.mean_reward for r in measured.records] != [r.mean_reward for r in plain.records]
    demo = min_jerk_demonstration(np.zeros(7), np.full(7, 0.5))
    own = Episode(cfg, demonstrations={'left': demo})
    np.testing.assert_allclose(own.mean_trajectories()['left'].positions[0, -1], 0.5, atol=0.02)
    assert own.demo_reward != plain.demo_reward
    path = write_csv(measured.records, tmp_path / 'c.csv')
    assert read_csv(path) == measured.records


def test_two_arm_parametrizations():
    both = {'learners': ['left', 'right']}
    none = Episode(EpisodeConfig(task='midpoint_via_points', task_params=both, num_updates=1))
    assert none.policy.dim == 2 * 7 * 10 and none.replayed == ()
    coord = Episode(EpisodeConfig(task='midpoint_via_points', reduction='coordination', task_params=both))
    assert coord.omega.shape == (14, 4) and coord.policy.dim == 40
    thesis = Episode(EpisodeConfig(task='midpoint_via_points', num_updates=1))
    assert thesis.policy.dim == 70 and thesis.replayed == ('right',)
    traj = thesis.mean_trajectories()
    np.testing.assert_array_equal(traj['right'].positions[0], thesis.demonstrations['right'].positions)
    sym = Episode(EpisodeConfig(task='symmetric_via_points', reduction='symmetry'))
    assert sym.follower_map.uses_joint_map and sym.policy.dim == 2 * 10
    traj = sym.mean_trajectories()
    np.testing.assert_allclose(traj['right'].velocities[0, 1:, 0], -traj['left'].velocities[0, 1:, 0], atol=1e-9)


class _RejectEvery3rd:
    """Stands in for FollowerMap: the exact mirror, but rollouts 1, 4, 7, ... declared infeasible."""

    def __init__(self, inner):
        self.inner = inner

    def derive(self, leader_q):
        q, valid = self.inner.derive(leader_q)
        valid = valid.copy()
        valid[1::3] = False
        return q, valid


def test_symmetric_rollouts_whose_follower_fails_are_rejected():
    executed = []

    def record(trajectories):
        executed.append(trajectories['right'].positions.shape[0])
        return trajectories

    ep = Episode(
        EpisodeConfig(task='symmetric_via_points', reduction='symmetry', rollouts_per_update=12, sigma_f_sq=0.0, seed=5)
    )
    ep.follower_map = _RejectEvery3rd(ep.follower_map)
    policy0, omega0 = ep.policy, ep.omega
    clone = np.random.default_rng()
    clone.bit_generator.state = ep.rng.bit_generator.state
    samples = policy0.sample(clone, 12)
    rec = ep.step(record)
    # Invalid rollouts are not executed, get NaN and so weight 0 (docs/design.md §5.3, 7.3):
    # each call holds the 8 valid rollouts of a batch and the mean.
    assert executed == [9, 9] and rec.num_valid == 8
    invalid = np.zeros(12, dtype=bool)
    invalid[1::3] = True
    assert np.isnan(ep.last_rewards[invalid]).all() and np.isfinite(ep.last_rewards[~invalid]).all()
    # The update is REPS on the valid rollouts alone, followed by the Omega projection (46-47).
    w, _ = reps_weights(ep.last_rewards[~invalid], 0.5)
    mean_hat, cov_hat = weighted_gaussian(samples[~invalid], w)
    expected, _ = project(mean_hat, cov_hat, projection_matrix(omega0, ep.omega, 10))
    np.testing.assert_allclose(ep.policy.mean, expected, rtol=1e-9, atol=1e-9)


def test_follower_limit_violations_are_rejected():
    # Exploration this wide drives the mirrored right arm's J1 past its limits in some rollouts.
    ep = Episode(
        EpisodeConfig(task='symmetric_via_points', reduction='symmetry', sigma0_sq=2e5, rollouts_per_update=30, seed=2)
    )
    record = ep.step()
    bad = ~ep.last_valid
    assert 0 < bad.sum() < 30 and record.num_valid == 30 - bad.sum()
    assert np.isnan(ep.last_rewards[bad]).all() and np.isfinite(ep.last_rewards[~bad]).all()


def _rollouts_to_threshold(runs):
    """docs/design.md §12: per seed, threshold from the demo reward and the best mean reward any method reached."""
    out = {m: [] for m in runs}
    for i in range(len(next(iter(runs.values())))):
        demo = runs['none'][i].demo_reward
        best = max(max(r.mean_reward for r in runs[m][i].records) for m in runs)
        thr = threshold(demo, best)
        for m in runs:
            out[m].append(rollouts_to_threshold(runs[m][i].records, thr))
    return out


def test_symmetric_learning_needs_fewer_rollouts():
    runs = {m: [_run(task='symmetric_via_points', reduction=m, seed=s) for s in SEEDS] for m in ('none', 'symmetry')}
    hits = _rollouts_to_threshold(runs)
    budget = runs['none'][0].records[-1].rollouts
    # A method that never gets there is counted at its whole budget: a lower bound on its true count.
    none = np.minimum(hits['none'], budget)
    assert np.median(hits['symmetry']) <= 0.6 * np.median(none), hits


def test_wam_learn_writes_one_curve_per_method(tmp_path, capsys):
    from wam_dmp_node.cli.learn_cli import main

    out = tmp_path / 'learn'
    assert (
        main(
            [
                '--task',
                'via_point',
                '--algorithm',
                'reps',
                '--reduction',
                'none',
                'coordination',
                '--latent-dims',
                '2',
                '--updates',
                '3',
                '--rollouts',
                '10',
                '--seed',
                '1',
                '--out',
                str(out),
            ]
        )
        == 0
    )
    csvs = sorted(p.name for p in out.glob('*.csv'))
    assert csvs == ['via_point_reps_coordination_r2_seed1.csv', 'via_point_reps_seed1.csv']
    assert [r.update for r in read_csv(out / csvs[0])] == [1, 2, 3]
    assert (out / 'via_point_seed1.png').stat().st_size > 10_000
    err = capsys.readouterr().err
    assert '\r' in err and '3/3' in err
    assert main(['--task', 'via_point', '--reduction', 'symmetry', '--out', str(out)]) == 2
    assert 'two-arm task' in capsys.readouterr().err
