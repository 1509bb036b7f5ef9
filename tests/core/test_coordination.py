"""Coordination-matrix reduction (docs/design.md §6, thesis (42)–(47)) with the Σ_f exploration."""

import numpy as np
import pytest
from coordination_reference import latent_forcing, projection_matrix_pinv_form
from scipy.optimize import minimize

from wam_dmp_node.core.learning.coordination import (
    ExplorationSchedule,
    init_coordination,
    latent_weights,
    project,
    projection_matrix,
    reestimate,
)
from wam_dmp_node.core.learning.demonstration import Demonstration, min_jerk_demonstration
from wam_dmp_node.core.learning.dmp import DmpConfig, fit_dmp
from wam_dmp_node.core.learning.policy import reps_weights


def orthonormal(rng, d, r):
    return np.linalg.qr(rng.normal(size=(d, r)))[0]


def span_distance(a, b):
    """Spectral norm of the difference of the orthogonal projectors onto span(a), span(b)."""
    return float(np.linalg.norm(a @ a.T - b @ b.T, 2))


def mixed_demo(mixing):
    """Joints y = mixing @ [s1, s2] of two min-jerk-like shapes: rank-2 target forcing."""
    t = 0.01 * np.arange(100)
    s = t / 0.99
    shapes = [
        (
            10 * s**3 - 15 * s**4 + 6 * s**5,
            (30 * s**2 - 60 * s**3 + 30 * s**4) / 0.99,
            (60 * s - 180 * s**2 + 120 * s**3) / 0.99**2,
        ),
        (np.sin(np.pi * s) ** 2, np.pi * np.sin(2 * np.pi * s) / 0.99, 2 * np.pi**2 * np.cos(2 * np.pi * s) / 0.99**2),
    ]
    y, yd, ydd = (np.column_stack([sh[k] for sh in shapes]) @ mixing.T for k in range(3))
    return Demonstration(t, y, yd, ydd, tuple(f'wam_j{j + 1}' for j in range(mixing.shape[0])))


def gaussian_kl(m0, s0, m1, s1):
    """KL(N(m0, s0) || N(m1, s1))."""
    n = m0.size
    s1_inv = np.linalg.inv(s1)
    diff = m1 - m0
    return 0.5 * (
        np.trace(s1_inv @ s0) + diff @ s1_inv @ diff - n + np.linalg.slogdet(s1)[1] - np.linalg.slogdet(s0)[1]
    )


@pytest.fixture(scope='module')
def model():
    return fit_dmp(min_jerk_demonstration(np.zeros(7), np.ones(7)), DmpConfig())


@pytest.mark.parametrize('r', [1, 3, 7])
def test_cheap_projection_matrix_equals_pinv_form(model, r):
    rng = np.random.default_rng(r)
    old, new = orthonormal(rng, 7, r), orthonormal(rng, 7, r)
    cheap = projection_matrix(old, new, model.config.num_basis)
    full = projection_matrix_pinv_form(model.H, old, new)
    assert cheap.shape == (r * 10, r * 10)
    np.testing.assert_allclose(cheap, full, atol=1e-10)


def test_m_maps_new_latent_weights_to_old_forcing(model):
    """Ω̂(I ⊗ hᵀ)(Mθ) is the least-squares match to Ω(I ⊗ hᵀ)θ — M's defining property."""
    rng = np.random.default_rng(4)
    old = orthonormal(rng, 7, 2)
    new = orthonormal(rng, 7, 2)
    theta = rng.normal(size=20)
    M = projection_matrix(old, new, 10)
    f_new = latent_forcing(model.H, new, theta)[0]
    f_old = latent_forcing(model.H, old, M @ theta)[0]
    # The residual is orthogonal to span(Ω̂) at every time step.
    np.testing.assert_allclose((f_new - f_old) @ old, 0.0, atol=1e-10)


def test_unchanged_omega_leaves_policy_and_mean_forcing_unchanged(model):
    rng = np.random.default_rng(5)
    omega = init_coordination(model.target_forcing, 2)
    M = projection_matrix(omega, omega, 10)
    np.testing.assert_allclose(M, np.eye(20), atol=1e-14)
    mean = latent_weights(model, omega)
    a = rng.normal(size=(20, 20))
    cov = a @ a.T + np.eye(20)
    new_mean, new_cov = project(mean, cov, M)
    np.testing.assert_allclose(new_mean, mean, atol=1e-10)
    np.testing.assert_allclose(new_cov, cov, atol=1e-9)
    np.testing.assert_allclose(
        latent_forcing(model.H, omega, new_mean), latent_forcing(model.H, omega, mean), atol=1e-9
    )


def test_projection_is_kl_optimal_when_omega_changes():
    """(46–47) minimize KL(p̂ ‖ N(Mμ, MΣMᵀ)): moment matching, and a numerical optimum agrees."""
    rng = np.random.default_rng(6)
    nf, r = 3, 2
    old = orthonormal(rng, 5, r)
    new = orthonormal(rng, 5, r)
    M = projection_matrix(old, new, nf)
    assert span_distance(old, new) > 0.1 and abs(np.linalg.det(M)) > 1e-3
    n = r * nf
    mu_hat = rng.normal(size=n)
    a = rng.normal(size=(n, n))
    cov_hat = a @ a.T + 0.5 * np.eye(n)
    mu, cov = project(mu_hat, cov_hat, M)
    np.testing.assert_allclose(M @ mu, mu_hat, atol=1e-10)
    np.testing.assert_allclose(M @ cov @ M.T, cov_hat, atol=1e-9)
    assert gaussian_kl(mu_hat, cov_hat, M @ mu, M @ cov @ M.T) == pytest.approx(0.0, abs=1e-9)

    tril = np.tril_indices(n)

    def kl_of(params):
        m = params[:n]
        low = np.zeros((n, n))
        low[tril] = params[n:]
        s = low @ low.T + 1e-9 * np.eye(n)
        return gaussian_kl(mu_hat, cov_hat, M @ m, M @ s @ M.T)

    start = np.concatenate([np.zeros(n), np.eye(n)[tril]])
    best = minimize(kl_of, start, method='BFGS', options={'gtol': 1e-10, 'maxiter': 5000})
    low = np.zeros((n, n))
    low[tril] = best.x[n:]
    assert best.fun == pytest.approx(0.0, abs=1e-6)
    np.testing.assert_allclose(best.x[:n], mu, atol=1e-3)
    np.testing.assert_allclose(low @ low.T, cov, atol=1e-3 * np.abs(cov).max())
    # Any other Gaussian pushes forward to a worse match.
    for _ in range(5):
        dm = 0.05 * rng.normal(size=n)
        assert gaussian_kl(mu_hat, cov_hat, M @ (mu + dm), M @ cov @ M.T) > 0.0


def test_projection_formula_when_m_is_singular():
    """New Ω with a direction outside span(Ω̂): M⁺ keeps the recoverable part, the mean residual enters Σ."""
    rng = np.random.default_rng(7)
    basis = orthonormal(rng, 5, 3)
    old, new = basis[:, :2], basis[:, [0, 2]]
    M = projection_matrix(old, new, 2)
    mu_hat = rng.normal(size=4)
    a = rng.normal(size=(4, 4))
    cov_hat = a @ a.T + np.eye(4)
    mu, cov = project(mu_hat, cov_hat, M)
    m_pinv = np.linalg.pinv(M)
    resid = M @ mu - mu_hat
    np.testing.assert_allclose(mu, m_pinv @ mu_hat)
    np.testing.assert_allclose(cov, m_pinv @ (cov_hat + np.outer(resid, resid)) @ m_pinv.T, atol=1e-12)
    # The shared direction keeps its latent weights; the new one starts at zero.
    np.testing.assert_allclose(mu[:2], mu_hat[:2], atol=1e-12)
    np.testing.assert_allclose(mu[2:], 0.0, atol=1e-12)


def test_latent_weights_reconstruct_rank_r_forcing():
    mixing = np.random.default_rng(8).normal(size=(7, 2))
    model = fit_dmp(mixed_demo(mixing))
    f_fit = model.forcing(model.theta0)[0]
    assert np.linalg.matrix_rank(model.target_forcing, tol=1e-8 * np.abs(model.target_forcing).max()) == 2
    omega = init_coordination(model.target_forcing, 2)
    np.testing.assert_allclose(omega.T @ omega, np.eye(2), atol=1e-12)
    # Ω spans the mixing directions.
    assert span_distance(omega, np.linalg.qr(mixing)[0]) < 1e-8
    theta = latent_weights(model, omega)
    assert theta.shape == (20,)
    np.testing.assert_allclose(latent_forcing(model.H, omega, theta)[0], f_fit, atol=1e-8 * np.abs(f_fit).max())
    # Fitting the raw target instead gives the plain least-squares fit of Ωᵀf.
    theta_t = latent_weights(model, omega, model.target_forcing)
    z = np.linalg.lstsq(model.H, model.target_forcing @ omega, rcond=None)[0]
    np.testing.assert_allclose(theta_t, z.T.ravel(), atol=1e-9)


def test_latent_forcing_formula(model):
    rng = np.random.default_rng(9)
    omega = orthonormal(rng, 7, 3)
    theta = rng.normal(size=(4, 30))
    xi = rng.normal(size=(4, 70))
    f = latent_forcing(model.H, omega, theta, xi)
    assert f.shape == (4, 100, 7)
    for k in (0, 3):
        for i in (0, 42, 99):
            h = model.H[i][None, :]
            expect = omega @ np.kron(np.eye(3), h) @ theta[k] + np.kron(np.eye(7), h) @ xi[k]
            np.testing.assert_allclose(f[k, i], expect, atol=1e-12)
    np.testing.assert_allclose(f - latent_forcing(model.H, omega, theta), model.forcing(xi), atol=1e-12)


@pytest.mark.parametrize('center', [False, True])
def test_centering_option(center):
    """(44) centred vs the code's uncentred SVD: an offset dominates only when not centred."""
    t = np.linspace(0.0, 1.0, 100)
    offset_dir = np.array([1.0, 1.0, 0.0, 0.0]) / np.sqrt(2)
    wave_dir = np.array([0.0, 0.0, 1.0, -1.0]) / np.sqrt(2)
    wave = np.sin(2 * np.pi * t)
    forcing = 10.0 * np.outer(np.ones_like(t), offset_dir) + np.outer(wave - wave.mean(), wave_dir)
    omega = init_coordination(forcing, 1, center=center)
    expected = wave_dir if center else offset_dir
    assert abs(omega[:, 0] @ expected) == pytest.approx(1.0, abs=1e-9)
    # The same choice drives the re-estimation from weighted rollouts (45).
    batch = np.stack([forcing * s for s in (0.5, 1.0, 2.0)])
    again = reestimate(batch, np.array([0.2, 0.5, 0.3]), 1, center=center)
    assert abs(again[:, 0] @ expected) == pytest.approx(1.0, abs=1e-9)


def test_reestimate_is_weighted_average_svd():
    rng = np.random.default_rng(10)
    forcings = rng.normal(size=(6, 50, 4))
    weights = rng.uniform(size=6)
    weights[2] = 0.0
    forcings[2] = np.nan  # a rejected rollout must not poison F_w
    omega = reestimate(forcings, weights, 2)
    keep = weights > 0
    fw = np.einsum('k,ktd->td', weights[keep], forcings[keep]) / weights[keep].sum()
    u = np.linalg.svd(fw.T)[0][:, :2]
    assert span_distance(omega, u) < 1e-10
    flipped = reestimate(forcings, weights, 2, reference=-omega)
    np.testing.assert_allclose(flipped, -omega, atol=1e-12)


def run_coordination(model, sigma_f_sq, updates=8, r=2, seed=0):
    """Latent REPS-like loop: rollouts through Ω (+ ξ), Ω re-estimated from F_w each update."""
    rng = np.random.default_rng(seed)
    schedule = ExplorationSchedule(sigma_f_sq=sigma_f_sq, decay=0.9)
    omega0 = init_coordination(model.target_forcing, r)
    omega = omega0
    mean = latent_weights(model, omega)
    cov = 1000.0 * np.eye(r * model.config.num_basis)
    target = 0.2 * rng.normal(size=model.num_dofs)
    distances = []
    for u in range(updates):
        theta = rng.multivariate_normal(mean, cov, size=40)
        xi = schedule.sample(rng, u, 40, model.num_params)
        forcing = latent_forcing(model.H, omega, theta, xi)
        pos = model.integrate_forcing(forcing).positions
        rewards = -np.abs(pos[:, 50] - target).mean(axis=1)
        weights, _ = reps_weights(rewards)
        new = reestimate(forcing, weights, r, reference=omega)
        mean_hat = weights @ theta / weights.sum()
        mean, cov = project(mean_hat, cov, projection_matrix(omega, new, model.config.num_basis))
        cov = cov + 1e-6 * np.eye(cov.shape[0])
        omega = new
        distances.append(span_distance(omega, omega0))
    return np.array(distances)


def test_without_sigma_f_span_never_changes():
    mixing = np.random.default_rng(11).normal(size=(7, 2))
    model = fit_dmp(mixed_demo(mixing))
    distances = run_coordination(model, sigma_f_sq=0.0)
    assert np.all(distances < 1e-8)


def test_with_sigma_f_span_changes():
    mixing = np.random.default_rng(11).normal(size=(7, 2))
    model = fit_dmp(mixed_demo(mixing))
    distances = run_coordination(model, sigma_f_sq=100.0)
    assert distances.max() > 1e-3


def test_exploration_schedule():
    schedule = ExplorationSchedule()
    assert schedule.at(0) == pytest.approx(100.0)
    assert schedule.at(3) == pytest.approx(100.0 * 0.9**3)
    xi = schedule.sample(np.random.default_rng(0), 2, 4000, 70)
    assert xi.shape == (4000, 70)
    assert xi.std() == pytest.approx(np.sqrt(81.0), rel=0.02)
    assert np.all(ExplorationSchedule(sigma_f_sq=0.0).sample(np.random.default_rng(0), 0, 3, 5) == 0.0)
    with pytest.raises(ValueError):
        ExplorationSchedule(decay=1.5)
    with pytest.raises(ValueError):
        schedule.at(-1)


def test_bad_inputs():
    with pytest.raises(ValueError):
        init_coordination(np.zeros((10, 3)), 4)
    with pytest.raises(ValueError):
        init_coordination(np.zeros((10, 3)), 0)
    with pytest.raises(ValueError):
        reestimate(np.zeros((2, 10, 3)), np.zeros(2), 1)
    with pytest.raises(ValueError):
        latent_forcing(np.zeros((10, 4)), np.eye(3)[:, :2], np.zeros(7))
