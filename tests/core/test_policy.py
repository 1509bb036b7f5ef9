"""REPS / WMLPS weights and the weighted Gaussian update (docs/design.md §5, thesis (1)–(6))."""

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from wam_dmp_node.core.learning.policy import (
    GaussianPolicy,
    reps_dual,
    reps_weights,
    weighted_gaussian,
    wmlps_weights,
)


def discrete_kl(weights):
    p = weights / weights.sum()
    p = p[p > 0]
    return float(np.sum(p * np.log(weights.size * p)))


@pytest.mark.parametrize('seed', range(6))
def test_reps_kl_equals_epsilon_when_eta_interior(seed):
    rng = np.random.default_rng(seed)
    rewards = -np.abs(rng.normal(size=75)) * rng.uniform(0.01, 10.0)
    weights, info = reps_weights(rewards, epsilon=0.5)
    assert not info.eta_at_bound and 5e-4 < info.eta < 100.0
    assert discrete_kl(weights) == pytest.approx(0.5, abs=1e-3)
    assert info.kl == pytest.approx(discrete_kl(weights), abs=1e-12)
    p = weights / weights.sum()
    assert info.ess == pytest.approx(1.0 / np.sum(p**2))
    assert weights.max() == pytest.approx(1.0)
    # Weights rank like rewards.
    order = np.argsort(rewards)
    assert np.all(np.diff(weights[order]) >= 0.0)


def test_reps_eta_minimizes_dual_6():
    """η* is the minimizer of g(η) = εη + η log((1/N)Σ exp((R' − max R')/η)) + max R'."""
    rng = np.random.default_rng(11)
    rewards = rng.normal(size=40)
    _, info = reps_weights(rewards, epsilon=0.3)
    rn = (rewards - rewards.min()) / (rewards.max() - rewards.min())

    def g_direct(eta):
        return 0.3 * eta + eta * np.log(np.mean(np.exp((rn - rn.max()) / eta))) + rn.max()

    best = minimize_scalar(g_direct, bounds=(5e-4, 100.0), method='bounded', options={'xatol': 1e-10})
    assert info.eta == pytest.approx(best.x, rel=1e-4)
    g, slope = reps_dual(info.eta, rn, 0.3)
    assert g == pytest.approx(g_direct(info.eta), rel=1e-12)
    assert slope == pytest.approx(0.0, abs=1e-9)
    # The analytic derivative agrees with a central difference.
    h = 1e-6
    fd = (reps_dual(0.2 + h, rn, 0.3)[0] - reps_dual(0.2 - h, rn, 0.3)[0]) / (2 * h)
    assert reps_dual(0.2, rn, 0.3)[1] == pytest.approx(fd, rel=1e-6)


def test_reps_eta_at_bound_is_reported():
    """Two rollouts cannot reach KL = 5 (max log 2): η hits its lower bound."""
    weights, info = reps_weights(np.array([0.0, 1.0]), epsilon=5.0)
    assert info.eta_at_bound and info.eta == pytest.approx(5e-4)
    assert info.kl < 5.0


def test_identical_rewards_give_uniform_weights():
    for w, info in (reps_weights(np.full(10, -0.3)), wmlps_weights(np.full(10, -0.3))):
        np.testing.assert_allclose(w, np.full(10, w[0]))
        assert np.all(np.isfinite(w)) and w[0] > 0
        assert info.kl == pytest.approx(0.0, abs=1e-12) and info.ess == pytest.approx(10.0)


def test_nan_and_inf_rewards_rejected_with_reason():
    rng = np.random.default_rng(5)
    rewards = rng.normal(size=20)
    rewards[[3, 7]] = np.nan
    rewards[11] = -np.inf
    for w, info in (reps_weights(rewards), wmlps_weights(rewards)):
        assert [k for k, _ in info.rejected] == [3, 7, 11]
        assert all('nan' in why or 'inf' in why for _, why in info.rejected)
        assert np.all(w[[3, 7, 11]] == 0.0) and np.all(np.isfinite(w))
        assert info.num_valid == 17
    # The valid rollouts get exactly the weights they would get on their own.
    valid = np.isfinite(rewards)
    alone, _ = reps_weights(rewards[valid])
    np.testing.assert_allclose(reps_weights(rewards)[0][valid], alone)


def test_wmlps_weights_are_exp_beta_r():
    rewards = np.array([-0.5, -0.1, -2.0, -0.1])
    w, info = wmlps_weights(rewards, beta=2.0)
    np.testing.assert_allclose(w, np.exp(2.0 * (rewards + 0.1)))
    assert info.eta == pytest.approx(0.5)


def test_weighted_gaussian_matches_formula():
    rng = np.random.default_rng(7)
    x = rng.normal(size=(30, 4))
    d = rng.uniform(0.0, 1.0, 30)
    mean, cov = weighted_gaussian(x, d)
    mu = (d[:, None] * x).sum(0) / d.sum()
    z = (d.sum() ** 2 - (d**2).sum()) / d.sum()
    sigma = sum(dk * np.outer(xk - mu, xk - mu) for dk, xk in zip(d, x)) / z
    np.testing.assert_allclose(mean, mu, atol=1e-12)
    np.testing.assert_allclose(cov, sigma, atol=1e-12)
    # Uniform weights give the unbiased sample covariance.
    np.testing.assert_allclose(weighted_gaussian(x, np.ones(30))[1], np.cov(x.T), atol=1e-12)


def test_weighted_gaussian_repairs_rank_deficient_covariance():
    x = np.random.default_rng(8).normal(size=(3, 6))  # rank <= 2 covariance in 6-D
    raw = np.linalg.eigvalsh(weighted_gaussian(x, np.ones(3), repair=False)[1])
    _, cov = weighted_gaussian(x, np.ones(3), min_eigenvalue=1e-6)
    vals = np.linalg.eigvalsh(cov)
    # Rebuilding V max(λ, m) Vᵀ and taking its eigenvalues again are each exact only to a few ulps of
    # the largest eigenvalue (the rounding differs between CPUs), so the floor holds to that.
    rounding = 10 * cov.shape[0] * np.finfo(float).eps * vals.max()
    assert raw.min() < 1e-6 - rounding
    assert vals.min() >= 1e-6 - rounding
    np.testing.assert_allclose(vals[-2:], raw[-2:], rtol=0.0, atol=rounding)  # the two it kept
    np.testing.assert_allclose(cov, cov.T)
    np.linalg.cholesky(cov)


def test_update_unchanged_with_fewer_than_two_valid_rollouts():
    rng = np.random.default_rng(9)
    policy = GaussianPolicy.isotropic(np.zeros(3), 2.0)
    samples = policy.sample(rng, 5)
    rewards = np.array([np.nan, np.nan, -1.0, np.nan, np.inf])
    weights, info = reps_weights(rewards)
    assert info.num_valid == 1
    assert policy.update(samples, weights) is policy
    assert policy.update(samples, np.zeros(5)) is policy
    with pytest.raises(ValueError):
        policy.update(samples, -np.ones(5))


def test_sample_statistics():
    rng = np.random.default_rng(10)
    a = rng.normal(size=(3, 3))
    cov = a @ a.T + 0.1 * np.eye(3)
    policy = GaussianPolicy(np.array([1.0, -2.0, 3.0]), cov)
    x = policy.sample(rng, 200_000)
    np.testing.assert_allclose(x.mean(0), policy.mean, atol=0.02)
    np.testing.assert_allclose(np.cov(x.T), cov, atol=0.03 * np.abs(cov).max())
    with pytest.raises(ValueError):
        GaussianPolicy(np.zeros(2), np.array([[1.0, 0.0], [0.0, -1.0]]))


def test_covariance_stays_spd_over_100_reps_updates():
    """REPS on a quadratic reward: 100 successive updates keep Σ SPD and improve the mean."""
    rng = np.random.default_rng(12)
    n = 20
    target = rng.normal(size=n)
    policy = GaussianPolicy.isotropic(np.zeros(n), 1.0)
    start = -np.sum(target**2)
    floor_hit = False
    for _ in range(100):
        x = policy.sample(rng, n + 5)
        rewards = -np.sum((x - target) ** 2, axis=1)
        weights, info = reps_weights(rewards)
        policy = policy.update(x, weights)
        vals = np.linalg.eigvalsh(policy.cov)
        assert vals.min() > 0.0 and np.all(np.isfinite(policy.cov))
        floor_hit |= bool(vals.min() < 1.01e-8)
        np.testing.assert_array_equal(policy.cov, policy.cov.T)
    assert -np.sum((policy.mean - target) ** 2) > 0.5 * start
    # With K = n + 5 rollouts the weighted covariance goes singular; the eigenvalue floor is what keeps it SPD.
    assert floor_hit
