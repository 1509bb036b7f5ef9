"""DMP basis, fitting and batch integration against docs/design.md §4.2–4.4 (thesis 14–16, 29–36)."""

import numpy as np
import pytest

from wam_dmp_node.core.learning.demonstration import Demonstration, min_jerk_demonstration
from wam_dmp_node.core.learning.dmp import (
    DmpConfig,
    basis_matrix,
    fit_dmp,
    regularized_pinv,
    target_forcing,
)


def thesis_demo():
    """Via-point demo: 7 joints, 0 -> 1 rad in 1 s at dt 0.01 (docs/design.md §8)."""
    return min_jerk_demonstration(np.zeros(7), np.ones(7), duration=1.0, dt=0.01)


def loop_reference(y0, yd0, ydd0, goal, forcing, tau, dt, cfg):
    """Plain per-rollout, per-step docs/design.md §4.4 loop, f_{i-1} driving step i."""
    k, nt, d = forcing.shape
    out = np.zeros((3, k, nt, d))
    for r in range(k):
        y, yd = y0.copy(), yd0.copy()
        out[:, r, 0] = y0, yd0, ydd0
        for i in range(1, nt):
            ydd = (cfg.alpha_z * (cfg.beta_z * (goal - y) - tau * yd) + forcing[r, i - 1]) / tau**2
            yd = yd + dt * ydd
            y = y + dt * yd
            out[:, r, i] = y, yd, ydd
    return out


def test_basis_matches_equations_29_33():
    cfg = DmpConfig(num_basis=6, alpha_x=2.5)
    nt, dt, tau = 50, 0.02, 1.0
    H = basis_matrix(nt, dt, tau, cfg)
    assert H.shape == (nt, 6)
    for i in (0, 17, 49):
        x = np.exp(-cfg.alpha_x * i * dt / tau)
        c = [np.exp(-cfg.alpha_x * (j + 1) / 7) for j in range(6)]
        dw = [((c[j + 1] - c[j]) / 0.55) ** 2 for j in range(5)]
        dw.append(dw[-1])
        phi = [np.exp(-((x - c[j]) ** 2) / dw[j]) for j in range(6)]
        np.testing.assert_allclose(H[i], [x * p / sum(phi) for p in phi], rtol=1e-12)
    # Σ_j h_j(x) = x: the forcing term vanishes as the phase decays.
    np.testing.assert_allclose(H.sum(axis=1), np.exp(-cfg.alpha_x * dt * np.arange(nt) / tau), rtol=1e-12)


def test_regularized_pinv_is_tikhonov_and_reduces_to_pinv():
    rng = np.random.default_rng(0)
    H = rng.normal(size=(40, 8))
    np.testing.assert_allclose(regularized_pinv(H, 0.0), np.linalg.pinv(H), atol=1e-12)
    lam = 0.7
    ridge = np.linalg.solve(H.T @ H + lam**2 * np.eye(8), H.T)
    np.testing.assert_allclose(regularized_pinv(H, lam), ridge, atol=1e-12)
    with pytest.raises(ValueError):
        regularized_pinv(H, -1.0)


def test_fit_reproduces_thesis_min_jerk_demo(capsys):
    demo = thesis_demo()
    rms = {}
    for lam in (0.0, 0.1, 1.0):
        model = fit_dmp(demo, DmpConfig(regularization=lam))
        refit = model.integrate(model.theta0).positions[0]
        rms[lam] = float(np.sqrt(np.mean((refit - demo.positions) ** 2)))
        assert model.fit_rms == pytest.approx(rms[lam], rel=1e-12)
    with capsys.disabled():
        print('\nmin-jerk refit position RMS (rad): ' + ', '.join(f'lambda={k}: {v:.4f}' for k, v in rms.items()))
    assert rms[0.1] < 1e-2
    # Regularization trades fit for smaller weights (docs/design.md §4.3).
    assert rms[0.0] < rms[0.1] < rms[1.0]
    model = fit_dmp(demo)
    assert model.theta0.shape == (70,)
    assert model.tau == pytest.approx(1.0) and model.num_steps == 100
    np.testing.assert_allclose(model.goal, np.ones(7))


def test_weight_stacking_is_joint_blocks():
    """θ[j·Nf + i] = w_{i,j} (34–35): perturbing block j moves joint j only."""
    model = fit_dmp(thesis_demo())
    nf = model.config.num_basis
    theta = model.theta0.copy()
    base = model.forcing(theta)[0]
    theta[2 * nf + 4] += 1.0
    delta = model.forcing(theta)[0] - base
    np.testing.assert_allclose(delta[:, 2], model.H[:, 4], atol=1e-12)
    np.testing.assert_allclose(np.delete(delta, 2, axis=1), 0.0, atol=1e-12)


def test_target_forcing_reproduces_transformation_system():
    """f_i = τ²ÿ_i − α_z(β_z(g − y_i) − τẏ_i) inverts (8) sample by sample."""
    demo = thesis_demo()
    cfg = DmpConfig()
    tau = demo.duration
    f = target_forcing(demo, tau, cfg)
    g = demo.positions[-1]
    ydd = (cfg.alpha_z * (cfg.beta_z * (g - demo.positions) - tau * demo.velocities) + f) / tau**2
    np.testing.assert_allclose(ydd, demo.accelerations, atol=1e-10)


@pytest.mark.parametrize('amplitude_scaling', [False, True])
def test_batch_integration_equals_step_loop(amplitude_scaling):
    rng = np.random.default_rng(3)
    demo = min_jerk_demonstration(rng.normal(size=4), rng.normal(size=4) + 2.0, duration=0.8, dt=0.01)
    cfg = DmpConfig(num_basis=7, amplitude_scaling=amplitude_scaling)
    model = fit_dmp(demo, cfg)
    theta = model.theta0 + 50.0 * rng.normal(size=(9, model.num_params))
    forcing = model.forcing(theta)
    ref = loop_reference(
        model.y0, model.start_velocity, model.start_acceleration, model.goal, forcing, model.tau, model.dt, cfg
    )
    for got in (model.integrate(theta), model.integrate_forcing(forcing)):
        for idx, name in enumerate(('positions', 'velocities', 'accelerations')):
            arr = getattr(got, name)
            assert arr.shape == (9, model.num_steps, 4)
            # Absolute 1e-12 (rad, rad/s); accelerations reach ~10² so 1e-12 relative to their peak.
            scale = np.abs(ref[idx]).max() if name == 'accelerations' else 1.0
            np.testing.assert_allclose(arr, ref[idx], rtol=0, atol=1e-12 * scale)


def test_amplitude_scaling_multiplies_forcing_by_g_minus_y0():
    demo = min_jerk_demonstration([0.0, 0.5], [1.0, -1.5])
    plain = fit_dmp(demo, DmpConfig())
    scaled = fit_dmp(demo, DmpConfig(amplitude_scaling=True))
    theta = np.random.default_rng(0).normal(size=plain.num_params)
    np.testing.assert_allclose(scaled.forcing(theta), plain.forcing(theta) * np.array([1.0, -2.0]), atol=1e-12)
    # Same target, same regularized fit up to the per-joint factor: the refits agree closely.
    assert scaled.fit_rms < 1e-2
    with pytest.raises(ValueError, match='g != y0'):
        fit_dmp(min_jerk_demonstration([0.0, 0.5], [1.0, 0.5]), DmpConfig(amplitude_scaling=True))


def test_single_vector_and_bad_shapes():
    model = fit_dmp(thesis_demo())
    single = model.integrate(model.theta0)
    assert single.positions.shape == (1, 100, 7)
    with pytest.raises(ValueError):
        model.integrate(np.zeros(69))
    with pytest.raises(ValueError):
        model.integrate_forcing(np.zeros((2, 99, 7)))
    with pytest.raises(ValueError):
        DmpConfig(num_basis=1)
    with pytest.raises(ValueError):
        DmpConfig(alpha_z=-1.0)


def test_non_uniform_demo_rejected():
    demo = thesis_demo()
    t = demo.t.copy()
    t[10] += 0.003
    bent = Demonstration(t, demo.positions, demo.velocities, demo.accelerations, demo.joint_names)
    with pytest.raises(ValueError, match='resample'):
        fit_dmp(bent)
