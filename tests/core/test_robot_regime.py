"""The robot regime (docs/design.md §5.4–5.6, 6.2, 12.2): re-use, PI^BB, CMA-ES, adaptive coordination, families."""

import numpy as np
import pytest
from scipy.special import rel_entr
from scipy.stats import multivariate_normal

from wam_dmp_node.core.files.checkpoints import load_checkpoint, save_checkpoint
from wam_dmp_node.core.learning import Episode, EpisodeConfig
from wam_dmp_node.core.learning.coordination import deviation_directions
from wam_dmp_node.core.learning.families import FAMILIES, JOINT_REACH, REPORT_SEEDS, TUNING_SEEDS, variant
from wam_dmp_node.core.learning.policy import importance_weights, pibb_weights, reps_weights
from wam_dmp_node.core.learning.tasks import get_task


def test_reps_with_uniform_base_weights_is_plain_reps():
    rewards = np.random.default_rng(0).normal(size=20)
    plain, info = reps_weights(rewards, 0.5)
    based, info_b = reps_weights(rewards, 0.5, base=np.ones(20))
    np.testing.assert_allclose(plain / plain.sum(), based / based.sum(), rtol=1e-10)
    assert info.eta == pytest.approx(info_b.eta)


def test_reps_keeps_its_kl_bound_against_the_importance_weights():
    rng = np.random.default_rng(1)
    rewards, q = rng.normal(size=24), rng.uniform(0.05, 1.0, 24)
    weights, info = reps_weights(rewards, 0.5, base=q)
    assert not info.eta_at_bound
    p, q = weights / weights.sum(), q / q.sum()
    assert np.sum(rel_entr(p, q)) == pytest.approx(0.5, abs=1e-6)


def test_pibb_weights_are_the_eliteness_exponential_of_the_rescaled_rewards():
    rewards = np.array([1.0, 3.0, 2.0, np.nan])
    weights, info = pibb_weights(rewards, eliteness=10.0)
    expected = np.exp(10.0 * (np.array([0.0, 1.0, 0.5]) - 1.0))
    np.testing.assert_allclose(weights[:3], expected)
    assert weights[3] == 0.0 and info.num_valid == 3


def test_importance_weights_are_truncated_and_refused_below_the_ess_floor():
    q = importance_weights(np.array([0.0, -1.0, 2.0]), np.zeros(3), min_ess=0.25)
    np.testing.assert_allclose(q, [1.0, np.exp(-1.0), 1.0])
    # one old rollout carrying all the weight: ESS 1 of 4
    assert importance_weights(np.array([0.0, -50.0, -50.0, -50.0]), np.zeros(4), min_ess=0.5) is None
    assert importance_weights(np.array([np.nan]), np.zeros(1), 0.25) is None


def test_deviation_directions_find_the_rewarded_joint_direction_and_its_rank():
    rng = np.random.default_rng(2)
    direction = np.array([1.0, -2.0, 0.5, 0.0, 0.0, 1.0, 0.0])
    direction /= np.linalg.norm(direction)
    profile = np.sin(np.linspace(0, np.pi, 50))
    k = 30
    deviations = rng.normal(0, 0.05, (k, 50, 7)) + rng.normal(0, 1.0, k)[:, None, None] * np.outer(profile, direction)
    omega = deviation_directions(deviations, np.ones(k), explained_variance=0.8)
    assert omega.shape == (7, 1)
    assert abs(float(omega[:, 0] @ direction)) > 0.99
    assert deviation_directions(deviations, np.ones(k), 0.999).shape[1] > 1
    assert deviation_directions(deviations, np.ones(k), 0.999, max_dims=2).shape[1] == 2
    with pytest.raises(ValueError):
        deviation_directions(deviations, np.zeros(k), 0.9)


@pytest.mark.parametrize('algorithm, reduction', [('pi-bb', 'none'), ('reps', 'coordination')])
def test_the_proposal_density_is_the_sampling_distribution(algorithm, reduction):
    v = variant('via_point', 3)
    fields = dict(regime='robot', algorithm=algorithm, reduction=reduction, sigma0_sq=300.0)
    config = EpisodeConfig(**v.config_fields(), **fields)
    episode = Episode(config)
    episode.run()
    full = episode._sample(len(episode.records))[1]
    mean = episode.mean_joint_weights()
    if reduction == 'none':
        cov = episode.policy.cov
    else:
        lift = episode._lift()
        cov = lift @ episode.policy.cov @ lift.T + episode.schedule.at(len(episode.records)) * np.eye(mean.size)
    exact = multivariate_normal(mean, cov).logpdf(full)
    ours = episode._log_proposal(len(episode.records), full)
    np.testing.assert_allclose(ours - ours[0], exact - exact[0], rtol=1e-7, atol=1e-7)


def test_the_adaptive_coordination_keeps_the_mean_when_omega_changes():
    v = variant('midpoint_via_points', 4)
    episode = Episode(EpisodeConfig(**v.config_fields(), regime='robot', reduction='coordination', sigma0_sq=300.0))
    episode.step()
    assert episode.anchor is not None and np.allclose(episode.policy.mean, 0.0)
    omega_shapes = set()
    for _ in range(5):
        batch = episode._batch
        theta, full, rewards, base = episode._update_data(batch, len(episode.records))
        weights, _ = reps_weights(rewards, episode.config.epsilon, base=base)
        expected = episode._full_weights(episode.policy.update(theta, weights).mean[None], None)[0]
        episode.step()
        omega_shapes.add(episode.omega.shape)
        np.testing.assert_allclose(episode.mean_joint_weights(), expected, rtol=1e-9, atol=1e-9)
        assert np.allclose(episode.omega.T @ episode.omega, np.eye(episode.omega.shape[1]))
    assert all(1 <= r <= 14 for _, r in omega_shapes)


@pytest.mark.parametrize(
    'fields',
    [
        dict(algorithm='reps'),
        dict(algorithm='wmlps'),
        dict(algorithm='pi-bb'),
        dict(algorithm='pi-bb', reduction='coordination'),
        dict(algorithm='reps', reduction='coordination', explained_variance=0.0),
        dict(algorithm='cma-es'),
    ],
)
def test_every_algorithm_learns_a_variant_in_the_robot_budget(fields):
    v = variant('via_point', 5)
    episode = Episode(EpisodeConfig(**v.config_fields(), regime='robot', sigma0_sq=300.0, **fields))
    records = episode.run()
    cfg = episode.config
    assert (cfg.rollouts_per_update, cfg.num_updates) == (12, 20)
    assert cfg.reuse == (cfg.algorithm != 'cma-es')
    assert records[-1].rollouts == 240
    if cfg.algorithm != 'wmlps':  # exp(R) of rewards ~0.1 apart weighs rollouts almost alike (design §5.2)
        assert max(r.mean_reward for r in records) > episode.demo_reward


def test_cma_es_searches_full_weights_and_is_not_checkpointed(tmp_path):
    with pytest.raises(ValueError, match='cma-es'):
        EpisodeConfig(task='via_point', algorithm='cma-es', reduction='coordination').resolve(get_task('via_point'))
    episode = Episode(EpisodeConfig(task='via_point', regime='robot', algorithm='cma-es', num_updates=2))
    episode.run()
    with pytest.raises(ValueError, match='cannot be checkpointed'):
        save_checkpoint(episode, tmp_path / 'c.npz')


@pytest.mark.parametrize(
    'fields', [dict(reduction='coordination'), dict(algorithm='pi-bb'), dict(reduction='symmetry')]
)
def test_a_robot_regime_checkpoint_resumes_bit_identically(tmp_path, fields):
    v = variant('symmetric_via_points', 6) if fields.get('reduction') == 'symmetry' else variant('via_point', 6)
    config = EpisodeConfig(**v.config_fields(), regime='robot', num_updates=6, sigma0_sq=300.0, **fields)
    whole = Episode(config)
    whole.run()
    first = Episode(config)
    for _ in range(3):
        first.step()
    resumed = load_checkpoint(save_checkpoint(first, tmp_path / 'c.npz'))
    resumed.run()
    assert [r.mean_reward for r in resumed.records] == [r.mean_reward for r in whole.records]


@pytest.mark.parametrize('family', sorted(FAMILIES))
def test_variants_are_deterministic_distinct_and_within_reach(family):
    assert not set(TUNING_SEEDS) & set(REPORT_SEEDS)
    a, b = variant(family, 7), variant(family, 7)
    assert a == b
    assert variant(family, 8).task_params != a.task_params
    episode = Episode(EpisodeConfig(**a.config_fields(), regime='robot', num_updates=1))
    assert episode.config.num_basis == a.num_basis
    if family == 'via_point':
        demo = episode.demonstrations['left'].positions[a.task_params['via_step']]
        assert np.max(np.abs(np.asarray(a.task_params['via_point']) - demo)) <= JOINT_REACH + 1e-9
    with pytest.raises(ValueError):
        variant('nope', 0)


# Orderings the robot-regime benchmark measures (docs/design.md §12.2), asserted with a margin on
# report variants 0-2 at the tuned sigma0^2 of benchmarks/results/families_tuning.json. A single
# episode's final reward follows the rounding of the CPU and BLAS it runs on (§5: deterministic for a
# seed on one machine): on one CPU, one seed's symmetric gain ranged over 1.6-19 % of the
# demonstration's reward between seeds and variants, so the orderings are asserted on the mean over
# variants 0-2 x seeds 0-3 (its figures below: at one BLAS thread, and the range over three BLAS kernels
# and two thread counts).

ORDERING_RUNS = [(variant_seed, seed) for variant_seed in range(3) for seed in range(4)]


def _gains(family: str, better: dict, baseline: dict) -> list[float]:
    """Per run of ORDERING_RUNS: (final reward with `better` - with `baseline`) / |demonstration's reward|."""
    gains = []
    for variant_seed, seed in ORDERING_RUNS:
        fields = dict(variant(family, variant_seed).config_fields(), regime='robot', seed=seed)
        ours, theirs = (Episode(EpisodeConfig(**fields, **extra)) for extra in (better, baseline))
        ours.run()
        theirs.run()
        gains.append((ours.records[-1].mean_reward - theirs.records[-1].mean_reward) / abs(ours.demo_reward))
    return gains


def test_covariance_shrinkage_keeps_reps_learning_on_few_rollouts():
    gains = _gains('via_point', dict(sigma0_sq=300.0), dict(sigma0_sq=300.0, covariance_shrinkage=0.0))
    # on average at least a quarter of the demonstration's reward better (measured: 0.401; 0.400-0.413)
    assert np.mean(gains) > 0.25, np.round(gains, 3)


def test_symmetric_learning_beats_no_reduction_on_few_rollouts():
    gains = _gains('symmetric_via_points', dict(reduction='symmetry', sigma0_sq=30.0), dict(sigma0_sq=30.0))
    # on average by at least 5 % of the demonstration's reward (measured: 10.7 %; 10.7-12.4 %)
    assert np.mean(gains) > 0.05, np.round(gains, 3)


def test_records_count_each_updates_own_rollouts_when_the_previous_are_reused():
    fields = dict(**variant('via_point', 4).config_fields(), regime='robot', sigma0_sq=300.0)
    records = Episode(EpisodeConfig(**fields)).run()
    assert all(r.num_valid == 12 for r in records)
    alone = Episode(EpisodeConfig(**fields, reuse=False)).run()
    assert records[1].mean_reward != alone[1].mean_reward  # the second update did weigh the first's rollouts in
