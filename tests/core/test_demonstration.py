"""Demonstration matrix and preprocessing (docs/design.md §4.1) on analytic signals."""

import numpy as np
import pytest

from wam_dmp_node.core.learning.demonstration import (
    Demonstration,
    from_positions,
    min_jerk_demonstration,
    resample,
)


def sine_signal(t):
    y = np.column_stack([np.sin(2 * t), 0.5 * np.cos(3 * t)])
    yd = np.column_stack([2 * np.cos(2 * t), -1.5 * np.sin(3 * t)])
    ydd = np.column_stack([-4 * np.sin(2 * t), -4.5 * np.cos(3 * t)])
    return y, yd, ydd


def thesis_min_jerk_step(x, xd, xdd, goal, tau, dt):
    """The thesis's `min_jerk_step`, transcribed."""
    if tau < dt:
        return x, xd, xdd
    dist = goal - x
    a1, a0, v1, v0 = 0.0, xdd * tau**2, 0.0, xd * tau
    c1 = (6.0 * dist + (a1 - a0) / 2.0 - 3.0 * (v0 + v1)) / tau**5
    c2 = (-15.0 * dist + (3.0 * a0 - 2.0 * a1) / 2.0 + 8.0 * v0 + 7.0 * v1) / tau**4
    c3 = (10.0 * dist + (a1 - 3.0 * a0) / 2.0 - 6.0 * v0 - 4.0 * v1) / tau**3
    c4, c5, c6 = xdd / 2.0, xd, x
    t1, t2, t3, t4, t5 = dt, dt**2, dt**3, dt**4, dt**5
    return (
        c1 * t5 + c2 * t4 + c3 * t3 + c4 * t2 + c5 * t1 + c6,
        5 * c1 * t4 + 4 * c2 * t3 + 3 * c3 * t2 + 2 * c4 * t1 + c5,
        20 * c1 * t3 + 12 * c2 * t2 + 6 * c3 * t1 + 2 * c4,
    )


def test_min_jerk_demo_matches_thesis_script():
    """`min_jerk_trajectory`: Nt = τ/dt = 100, T = 0:dt:τ−dt, steps with remaining time τ − i·dt."""
    demo = min_jerk_demonstration(np.zeros(7), np.ones(7), duration=1.0, dt=0.01)
    assert demo.num_steps == 100
    np.testing.assert_allclose(demo.t, 0.01 * np.arange(100), atol=1e-15)
    assert demo.dt == pytest.approx(0.01) and demo.duration == pytest.approx(1.0)
    y = np.zeros((100, 7))
    yd = np.zeros((100, 7))
    ydd = np.zeros((100, 7))
    for i in range(1, 100):  # MATLAB i = 1..tau/dt-1
        y[i], yd[i], ydd[i] = thesis_min_jerk_step(y[i - 1], yd[i - 1], ydd[i - 1], 1.0, 1.0 - i * 0.01, 0.01)
    np.testing.assert_allclose(demo.positions, y, atol=1e-9)
    np.testing.assert_allclose(demo.velocities, yd, atol=1e-7)
    np.testing.assert_allclose(demo.accelerations, ydd, atol=1e-5)
    assert demo.joint_names == tuple(f'wam_j{j}' for j in range(1, 8))


@pytest.mark.parametrize('method, tol_v, tol_a', [('spline', 1e-9, 1e-7), ('central', 2e-4, 1e-3)])
def test_derivatives_of_analytic_signal(method, tol_v, tol_a):
    t = np.linspace(0.0, 2.0, 401)
    y, yd, ydd = sine_signal(t)
    demo = from_positions(t, y, ('a', 'b'), method=method)
    inner = slice(5, -5)  # spline end conditions and one-sided differences
    np.testing.assert_allclose(demo.velocities[inner], yd[inner], atol=tol_v)
    np.testing.assert_allclose(demo.accelerations[inner], ydd[inner], atol=tol_a)
    np.testing.assert_allclose(demo.positions, y)


def test_smoothing_spline_rejects_noise():
    rng = np.random.default_rng(0)
    t = np.linspace(0.0, 2.0, 401)
    y, yd, _ = sine_signal(t)
    noisy = y + 1e-3 * rng.normal(size=y.shape)
    smooth = from_positions(t, noisy, method='spline', smoothing=t.size * 1e-6)
    raw = from_positions(t, noisy, method='central')
    inner = slice(20, -20)
    err_smooth = np.abs(smooth.velocities[inner] - yd[inner]).max()
    err_raw = np.abs(raw.velocities[inner] - yd[inner]).max()
    assert err_smooth < 0.2 * err_raw


def test_resample_to_fixed_dt():
    t = np.sort(np.concatenate([[0.0, 1.0], np.random.default_rng(1).uniform(0.0, 1.0, 300)]))
    y, yd, ydd = sine_signal(t)
    demo = Demonstration(t, y, yd, ydd, ('a', 'b'))
    out = resample(demo, 0.01)
    assert out.is_uniform and out.num_steps == 101
    np.testing.assert_allclose(out.t, 0.01 * np.arange(101), atol=1e-12)
    ry, ryd, rydd = sine_signal(out.t)
    np.testing.assert_allclose(out.positions, ry, atol=1e-6)
    np.testing.assert_allclose(out.velocities, ryd, atol=1e-5)
    np.testing.assert_allclose(out.accelerations, rydd, atol=1e-4)
    with pytest.raises(ValueError):
        resample(demo, 0.0)


@pytest.mark.parametrize('bad', ['non_monotonic', 'nan', 'shape', 'names'])
def test_validation(bad):
    t = 0.01 * np.arange(10)
    y = np.zeros((10, 2))
    kwargs = dict(t=t, positions=y, velocities=y, accelerations=y, joint_names=('a', 'b'))
    if bad == 'non_monotonic':
        kwargs['t'] = t[::-1]
    elif bad == 'nan':
        kwargs['velocities'] = np.full((10, 2), np.nan)
    elif bad == 'shape':
        kwargs['accelerations'] = np.zeros((9, 2))
    else:
        kwargs['joint_names'] = ('a',)
    with pytest.raises(ValueError):
        Demonstration(**kwargs)
    with pytest.raises(ValueError):
        from_positions(t, y, ('a', 'b'), method='magic')
