"""Bimanual symmetry: varieties, fit (48), choice and the follower map (docs/design.md §7)."""

import numpy as np
import pytest

from wam_cell_description import kinematics as kin
from wam_dmp_node.core.learning import symmetry as sym
from wam_dmp_node.core.plots.symmetry_plot import plot_symmetry

NOISE = 1e-3  # m, per coordinate on both paths


def _unit(v):
    return np.asarray(v, dtype=float) / np.linalg.norm(v)


def _random_path(rng, Nt=100):
    """A smooth, non-planar random hand path in front of the left arm."""
    t = np.linspace(0.0, 1.0, Nt)[:, None]
    centre = rng.uniform(-0.2, 0.2, 3) + [0.3, 0.5, 0.3]
    return centre + sum(
        rng.uniform(-0.15, 0.15, 3) * np.sin(2 * np.pi * k * t + rng.uniform(0, 2 * np.pi)) for k in (1, 2, 3)
    )


def _random_variety(rng, kind):
    if kind == 'plane':
        n = _unit(rng.normal(size=3))
        return sym.Variety('plane', n[None], [rng.uniform(-0.5, 0.5)])
    if kind == 'line':
        u = _unit(rng.normal(size=3))
        A = np.linalg.svd(u[None])[2][1:]  # two unit rows orthogonal to u
        return sym.Variety('line', A, A @ rng.uniform(-0.5, 0.5, 3))
    if kind == 'point':
        return sym.Variety('point', np.eye(3), rng.uniform(-0.5, 0.5, 3))
    return sym.Variety('translation', offset=rng.uniform(-0.6, 0.6, 3))


def _smooth_leader_path(Nt=100):
    t = np.linspace(0.0, 1.0, Nt)[:, None]
    q_mid = np.array([1.0, 0.7, 0.2, 1.6, 0.1, 0.5, 0.0])
    return q_mid + 0.3 * np.sin(np.pi * t) * np.array([0.8, -0.5, 0.6, 0.7, 0.4, 0.6, 0.3])


def test_mirror_is_the_orthogonal_reflection():
    rng = np.random.default_rng(0)
    p = rng.normal(size=(50, 3))
    for kind in ('plane', 'line', 'point'):
        V = _random_variety(rng, kind)
        q = V.mirror(p)
        np.testing.assert_allclose(V.mirror(q), p, atol=1e-12)  # involution
        mid = (p + q) / 2
        np.testing.assert_allclose(mid @ V.A.T, np.broadcast_to(V.b, (50, V.m)), atol=1e-12)  # midpoint on V
        # The displacement is orthogonal to V (lies in the row space of A).
        d = q - p
        np.testing.assert_allclose(d - (d @ V.A.T) @ V.A, 0.0, atol=1e-12)
    T = _random_variety(rng, 'translation')
    np.testing.assert_allclose(T.mirror(p) - p, np.broadcast_to(T.offset, p.shape))
    assert V.mirror(p.reshape(5, 10, 3)).shape == (5, 10, 3)


@pytest.mark.parametrize('kind', ['plane', 'line', 'point', 'translation'])
def test_fit_recovers_the_symmetry_type_from_noisy_paths(kind):
    rng = np.random.default_rng({'plane': 1, 'line': 2, 'point': 3, 'translation': 4}[kind])
    for _ in range(4):
        V = _random_variety(rng, kind)
        p1 = _random_path(rng)
        p2 = V.mirror(p1) + rng.normal(0, NOISE, p1.shape)
        p1 = p1 + rng.normal(0, NOISE, p1.shape)
        fits = sym.fit_all(p1, p2)
        chosen = sym.choose_variety(fits)
        assert chosen is not None and chosen.kind == kind
        # Noise floor: sqrt(3 * 2) * 1 mm ~ 2.45 mm; the other types are far off.
        assert chosen.rms < 3.5e-3
        # The fit is at least as good as the generating variety, and the best of all types.
        assert chosen.rms <= V.residual_rms(p1, p2) + 1e-12
        assert all(f.rms > chosen.rms + 1e-3 for k, f in fits.items() if k != kind)
        assert chosen.rms == pytest.approx(chosen.residual_rms(p1, p2), rel=1e-9)
        if kind == 'plane':
            n, d = chosen.A[0], chosen.b[0]
            n_true, d_true = V.A[0], V.b[0]
            if n @ n_true < 0:
                n, d = -n, -d
            assert np.degrees(np.arccos(min(1.0, n @ n_true))) < 1.0
            assert abs(d - d_true) < 2e-3
        elif kind == 'line':
            u, u_true = np.cross(*chosen.A), np.cross(*V.A)
            assert np.degrees(np.arccos(min(1.0, abs(u @ u_true)))) < 1.0
        elif kind == 'point':
            np.testing.assert_allclose(chosen.b, V.b, atol=2e-3)
        else:
            np.testing.assert_allclose(chosen.offset, V.offset, atol=2e-3)


def test_fit_plane_is_a_local_minimum_of_squared_objective():
    rng = np.random.default_rng(5)
    V = _random_variety(rng, 'plane')
    p1 = _random_path(rng)
    p2 = V.mirror(p1) + rng.normal(0, NOISE, p1.shape)
    fit = sym.fit_variety(p1, p2, 'plane')
    best = fit.residual_rms(p1, p2)
    n, d = fit.A[0], fit.b[0]
    for _ in range(20):
        n_p = _unit(n + rng.normal(0, 1e-3, 3))
        d_p = d + rng.normal(0, 1e-4)
        assert sym.Variety('plane', n_p[None], [d_p]).residual_rms(p1, p2) >= best - 1e-12


def test_no_symmetry_gives_large_residuals_and_none():
    rng = np.random.default_rng(6)
    for _ in range(5):
        p1, p2 = _random_path(rng), _random_path(rng)
        fits = sym.fit_all(p1, p2)
        assert set(fits) == {'plane', 'line', 'point', 'translation'}
        assert all(f.rms > 0.02 for f in fits.values())
        assert sym.choose_variety(fits) is None


def test_choice_prefers_plane_when_a_translation_fits_equally():
    # Both hands drawing the same curve in parallel vertical planes: the
    # translation and the mirror through the middle plane both fit exactly.
    rng = np.random.default_rng(7)
    p1 = _random_path(rng)
    p1[:, 0] = 0.2
    p2 = p1 + [0.585, 0.0, 0.0]
    fits = sym.fit_all(p1, p2)
    assert fits['translation'].rms < 1e-9 and fits['plane'].rms < 1e-9
    chosen = sym.choose_variety(fits)
    assert chosen.kind == 'plane'
    assert chosen.b[0] * np.sign(chosen.A[0, 0]) == pytest.approx(0.4925, abs=1e-9)
    only_translation = {k: fits[k] for k in ('translation', 'point')}
    assert sym.choose_variety(only_translation).kind == 'translation'


def test_joint_mirror_path_gives_the_cell_plane_and_uses_the_joint_map():
    cell = kin.Cell()
    q_left = _smooth_leader_path()
    q_right = kin.mirror_joint_map(q_left)
    p_left = kin.flange_positions(q_left, cell.base('left'))
    p_right = kin.flange_positions(q_right, cell.base('right'))
    chosen = sym.choose_variety(sym.fit_all(p_left, p_right))
    assert chosen.kind == 'plane'
    n, d = chosen.A[0], chosen.b[0]
    assert np.degrees(np.arccos(abs(n[0]))) < 0.01
    assert abs(d * np.sign(n[0]) - 0.4925) < 1e-3
    follower = sym.FollowerMap(chosen, cell, q_right)
    assert follower.uses_joint_map
    rng = np.random.default_rng(8)
    rollouts = q_left + 0.05 * rng.normal(size=(6, 1, 7)) * np.sin(np.linspace(0, np.pi, 100))[:, None]
    q_f, valid = follower.derive(rollouts)
    np.testing.assert_allclose(q_f, kin.mirror_joint_map(rollouts), atol=0)
    np.testing.assert_array_equal(valid, np.all(kin.within_limits(q_f), axis=-1))
    # J1 near 0.3 rad maps to pi - 0.3 = 2.84 rad, beyond the follower's J1 stop.
    bad = rollouts.copy()
    bad[0, :, 0] = 0.3
    _, valid_bad = follower.derive(bad)
    assert not valid_bad[0] and np.array_equal(valid_bad[1:], valid[1:])


def test_plane_off_the_cell_plane_does_not_use_the_joint_map():
    cell = kin.Cell()
    rest = kin.mirror_joint_map(_smooth_leader_path())
    tilted = _unit([np.cos(np.radians(2.0)), np.sin(np.radians(2.0)), 0.0])
    for n, d in (([1.0, 0.0, 0.0], 0.4925 + 2e-3), (tilted, 0.4925 * tilted[0])):
        V = sym.Variety('plane', np.array(n)[None], [d])
        assert not sym.FollowerMap(V, cell, rest).uses_joint_map
    near = sym.Variety('plane', np.array([[-1.0, 0.0, 0.0]]), [-0.4925 - 5e-4])
    assert sym.FollowerMap(near, cell, rest).uses_joint_map


def test_tilted_plane_follower_by_ik_reproduces_the_mirrored_path():
    cell = kin.Cell()
    q_left = _smooth_leader_path()
    n = _unit([1.0, 0.15, -0.2])
    V = sym.Variety('plane', n[None], [n @ [0.4925, 0.5, 0.3]])
    p_left = kin.flange_positions(q_left)
    # The follower's demonstration: IK of the mirrored demo path.
    q_demo, ok, _ = kin.ik_path(V.mirror(p_left), kin.mirror_joint_map(q_left[0]), base=cell.right_base)
    assert ok
    follower = sym.FollowerMap(V, cell, q_demo)
    assert not follower.uses_joint_map
    rng = np.random.default_rng(9)
    rollouts = q_left + 0.05 * rng.normal(size=(5, 1, 7)) * np.sin(np.linspace(0, np.pi, 100))[:, None]
    q_f, valid = follower.derive(rollouts)
    assert q_f.shape == rollouts.shape and np.all(valid)
    err = np.linalg.norm(kin.flange_positions(q_f, cell.right_base) - V.mirror(kin.flange_positions(rollouts)), axis=-1)
    assert err.max() < 1e-3
    assert np.all(kin.within_limits(q_f))
    single_q, single_valid = follower.derive(rollouts[2])
    np.testing.assert_allclose(single_q, q_f[2], atol=1e-9)
    assert single_valid == valid[2]


def test_follower_by_ik_is_invalid_when_the_image_is_unreachable():
    cell = kin.Cell()
    q_left = _smooth_leader_path()
    far = sym.Variety('translation', offset=[3.0, 0.0, 0.0])
    follower = sym.FollowerMap(far, cell, kin.mirror_joint_map(q_left))
    _, valid = follower.derive(q_left[None])
    assert not valid[0]


def test_right_leader_maps_onto_the_left_arm():
    cell = kin.Cell()
    q_left = _smooth_leader_path()
    q_right = kin.mirror_joint_map(q_left)
    V = sym.Variety('plane', np.array([[1.0, 0.0, 0.0]]), [0.4925])
    follower = sym.FollowerMap(V, cell, q_left, leader='right')
    assert follower.uses_joint_map
    np.testing.assert_allclose(follower.derive(q_right[None])[0][0], q_left, atol=1e-12)


def test_plot_symmetry_writes_png(tmp_path):
    rng = np.random.default_rng(10)
    p1 = _random_path(rng, 60)
    for kind in ('plane', 'line', 'point', 'translation'):
        V = _random_variety(rng, kind)
        fit = sym.fit_variety(p1, V.mirror(p1), kind)
        out = tmp_path / f'{kind}.png'
        plot_symmetry(p1, V.mirror(p1), fit, str(out))
        assert out.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    out = tmp_path / 'none.png'
    plot_symmetry(p1, _random_path(rng, 60), None, str(out), title='No symmetry')
    assert out.stat().st_size > 1000


def test_bad_input_raises():
    p = np.zeros((10, 3))
    with pytest.raises(ValueError):
        sym.fit_variety(p, np.zeros((9, 3)), 'plane')
    with pytest.raises(ValueError):
        sym.fit_variety(p, p, 'circle')
    with pytest.raises(ValueError):
        sym.Variety('plane', np.array([[2.0, 0.0, 0.0]]), [0.0])
    with pytest.raises(ValueError):
        sym.FollowerMap(sym.Variety('point', np.eye(3), np.zeros(3)), kin.Cell(), np.zeros((10, 6)))
    with pytest.raises(ValueError):
        sym.choose_variety({})


@pytest.mark.parametrize('kind', ['plane', 'line'])
def test_fit_uses_an_analytic_jacobian_matching_finite_differences(kind, monkeypatch):
    rng = np.random.default_rng(11)
    p1 = _random_path(rng, 40)
    p2 = _random_path(rng, 40)
    calls = []
    real = sym.least_squares

    def checked(fun, x0, jac, **kwargs):
        assert callable(jac)
        for x in (x0, x0 + rng.normal(0, 0.1, x0.shape)):
            eps = 1e-6
            fd = np.stack([(fun(x + eps * e) - fun(x - eps * e)) / (2 * eps) for e in np.eye(x.size)], axis=-1)
            np.testing.assert_allclose(jac(x), fd, atol=1e-7)
        calls.append(x0.size)
        return real(fun, x0, jac=jac, **kwargs)

    monkeypatch.setattr(sym, 'least_squares', checked)
    sym.fit_variety(p1, p2, kind)
    # Minimal parametrizations: unit normal + offset (3), point + unit direction (4).
    assert calls and set(calls) == {3 if kind == 'plane' else 4}
