"""WAM DH kinematics, IK and the two-arm cell (docs/design.md §3)."""

import numpy as np
import pytest

from wam_cell_description import kinematics as kin


def _random_q(rng, n):
    return rng.uniform(kin.JOINT_LOWER, kin.JOINT_UPPER, size=(n, 7))


def test_zero_pose_flange_height():
    np.testing.assert_allclose(kin.flange_positions(np.zeros(7)), [0.0, 0.0, 0.91], atol=1e-12)


def test_dh_chain_matches_explicit_product():
    rng = np.random.default_rng(3)
    q = _random_q(rng, 1)[0]

    def rz(t):
        c, s = np.cos(t), np.sin(t)
        return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])

    def rx(t):
        c, s = np.cos(t), np.sin(t)
        return np.array([[1.0, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1]])

    def tr(x, z):
        T = np.eye(4)
        T[0, 3], T[2, 3] = x, z
        return T

    T = np.eye(4)
    for i in range(7):
        T = T @ rz(q[i]) @ tr(0.0, kin.DH_D[i]) @ tr(kin.DH_A[i], 0.0) @ rx(kin.DH_ALPHA[i])
    np.testing.assert_allclose(kin.forward_kinematics(q), T, atol=1e-12)


def test_mirror_joint_map_identity_on_random_configurations():
    rng = np.random.default_rng(0)
    cell = kin.Cell()
    q_left = _random_q(rng, 1000)
    q_right = kin.mirror_joint_map(q_left)
    T_left = kin.forward_kinematics(q_left, cell.base('left'))
    T_right = kin.forward_kinematics(q_right, cell.base('right'))
    n, offset = cell.symmetry_plane
    np.testing.assert_allclose(n, [1.0, 0.0, 0.0])
    assert offset == pytest.approx(0.985 / 2)
    reflect = np.eye(3) - 2.0 * np.outer(n, n)
    p_left = T_left[:, :3, 3]
    p_mirror = p_left @ reflect.T + 2.0 * offset * n
    assert np.abs(T_right[:, :3, 3] - p_mirror).max() < 1e-12
    # Orientation: the reflected left frame with its y axis negated (a proper rotation again).
    R_expected = reflect @ T_left[:, :3, :3] @ np.diag([1.0, -1.0, 1.0])
    np.testing.assert_allclose(T_right[:, :3, :3], R_expected, atol=1e-12)


def test_mirror_joint_map_is_involution_and_wraps_q1():
    rng = np.random.default_rng(1)
    q = _random_q(rng, 200)
    q_r = kin.mirror_joint_map(q)
    assert np.all((q_r[:, 0] > -np.pi) & (q_r[:, 0] <= np.pi))
    np.testing.assert_allclose(kin.mirror_joint_map(q_r), q, atol=1e-12)
    np.testing.assert_allclose(q_r[:, 1:], q[:, 1:] * [1, -1, 1, -1, 1, -1], atol=0)


def test_mirror_joint_map_for_yawed_offset_cell():
    rng = np.random.default_rng(2)
    cell = kin.Cell(l1=0.8, l2=0.4, l3=0.0, theta=0.3)
    q = _random_q(rng, 300)
    n, offset = cell.symmetry_plane
    p_left = kin.flange_positions(q)
    p_mirror = p_left - 2.0 * np.outer(p_left @ n - offset, n)
    p_right = kin.flange_positions(kin.mirror_joint_map(q, cell), cell.right_base)
    assert np.abs(p_right - p_mirror).max() < 1e-12
    with pytest.raises(ValueError):
        kin.mirror_joint_map(q, kin.Cell(l3=0.1))


def test_jacobian_matches_finite_differences():
    rng = np.random.default_rng(4)
    cell = kin.Cell(theta=0.4, l2=0.2)
    q = _random_q(rng, 20)
    base = cell.right_base
    J = kin.jacobian(q, base)
    eps = 1e-6
    for i in range(7):
        dq = np.zeros(7)
        dq[i] = eps
        Tp, Tm = kin.forward_kinematics(q + dq, base), kin.forward_kinematics(q - dq, base)
        dp = (Tp[:, :3, 3] - Tm[:, :3, 3]) / (2 * eps)
        np.testing.assert_allclose(J[:, :3, i], dp, atol=1e-8)
        # Angular velocity from the skew part of dR R^T.
        R = kin.forward_kinematics(q, base)[:, :3, :3]
        W = ((Tp[:, :3, :3] - Tm[:, :3, :3]) / (2 * eps)) @ np.swapaxes(R, 1, 2)
        w = np.stack([W[:, 2, 1], W[:, 0, 2], W[:, 1, 0]], axis=-1)
        np.testing.assert_allclose(J[:, 3:, i], w, atol=1e-8)


def test_batching_equals_loop():
    rng = np.random.default_rng(5)
    q = _random_q(rng, 12).reshape(3, 4, 7)
    T, J = kin.forward_kinematics(q), kin.jacobian(q)
    L = kin.link_transforms(q)
    assert T.shape == (3, 4, 4, 4) and J.shape == (3, 4, 6, 7) and L.shape == (3, 4, 7, 4, 4)
    for a in range(3):
        for b in range(4):
            np.testing.assert_allclose(T[a, b], kin.forward_kinematics(q[a, b]), atol=1e-14)
            np.testing.assert_allclose(J[a, b], kin.jacobian(q[a, b]), atol=1e-14)
    targets = kin.flange_positions(_random_q(rng, 6))
    batch = kin.inverse_kinematics(targets, kin.HOME)
    for i in range(6):
        single = kin.inverse_kinematics(targets[i], kin.HOME)
        np.testing.assert_allclose(batch.q[i], single.q, atol=1e-9)
        assert bool(batch.success[i]) == single.success


def test_ik_reaches_random_reachable_targets_or_reports_failure():
    rng = np.random.default_rng(6)
    cell = kin.Cell()
    base = cell.right_base
    targets = kin.flange_positions(_random_q(rng, 200), base)
    q_init = np.where(np.arange(200)[:, None] % 2 == 0, kin.HOME, np.zeros(7))
    res = kin.inverse_kinematics(targets, q_init, q_rest=kin.HOME, base=base)
    reached = np.linalg.norm(kin.flange_positions(res.q, base) - targets, axis=-1)
    np.testing.assert_allclose(res.error, reached, atol=1e-12)
    assert np.all(kin.within_limits(res.q))
    # Success is never claimed when the target is missed, and is claimed whenever it is reached.
    assert np.array_equal(res.success, reached < 1e-5)
    assert np.all(reached[res.success] < 1e-4)
    assert res.success.mean() > 0.95


def test_ik_reports_failure_for_unreachable_target():
    res = kin.inverse_kinematics(np.array([2.0, 0.0, 0.5]), kin.HOME)
    assert not res.success
    assert res.error > 0.5
    assert kin.within_limits(res.q)


def test_ik_null_space_pulls_toward_rest_posture():
    rng = np.random.default_rng(7)
    q_goal = np.array([0.8, 0.7, 0.3, 1.6, 0.2, 0.4, 0.1])
    target = kin.flange_positions(q_goal)
    rest = q_goal + rng.uniform(-0.3, 0.3, 7)
    free = kin.inverse_kinematics(target, q_goal + 0.3)
    pulled = kin.inverse_kinematics(target, q_goal + 0.3, q_rest=rest, settings=kin.IkSettings(max_iters=400))
    assert free.success and pulled.success
    path_q, ok, _ = kin.ik_path(np.repeat(target[None], 60, axis=0), pulled.q, q_rest=rest)
    assert ok
    # Repeated null-space steps at a fixed target move the posture toward q_rest.
    assert np.linalg.norm(path_q[-1] - rest) < np.linalg.norm(free.q - rest)
    assert np.linalg.norm(path_q[-1] - rest) < np.linalg.norm(path_q[0] - rest)


def test_ik_path_tracks_a_smooth_path_and_batches():
    rng = np.random.default_rng(8)
    t = np.linspace(0.0, 1.0, 50)[:, None]
    q_mid = np.array([1.2, 0.6, 0.2, 1.5, 0.1, 0.5, 0.0])
    q_demo = q_mid + 0.4 * np.sin(2 * np.pi * t) * rng.uniform(-1, 1, (3, 1, 7))
    targets = kin.flange_positions(q_demo)
    q, ok, max_err = kin.ik_path(targets, q_demo[:, 0], q_rest=q_demo)
    assert q.shape == (3, 50, 7) and ok.shape == (3,)
    assert np.all(ok) and np.all(max_err < 1e-5)
    err = np.linalg.norm(kin.flange_positions(q) - targets, axis=-1)
    assert err.max() < 1e-5
    # Warm starting keeps the joint path continuous (no branch jumps).
    assert np.abs(np.diff(q, axis=1)).max() < 0.3
    q1, ok1, me1 = kin.ik_path(targets[1], q_demo[1, 0], q_rest=q_demo[1])
    np.testing.assert_allclose(q1, q[1], atol=1e-9)
    assert ok1 == bool(ok[1]) and isinstance(me1, float)


def test_within_limits_and_bad_input():
    q_ok = np.array([0.5, 0.3, -0.2, 1.0, 0.1, -0.3, 0.2])
    assert kin.within_limits(q_ok)
    q = np.tile(q_ok, (3, 1))
    q[1, 3] = 3.2
    np.testing.assert_array_equal(kin.within_limits(q), [True, False, True])
    with pytest.raises(ValueError):
        kin.forward_kinematics(np.zeros(6))
    with pytest.raises(ValueError):
        kin.inverse_kinematics(np.array([np.nan, 0, 0]), kin.HOME)
    with pytest.raises(ValueError):
        kin.Cell().base('middle')


def test_constants_shapes_and_cell_bases():
    assert kin.JOINT_NAMES == tuple(f'wam_j{i}' for i in range(1, 8))
    for arr in (kin.DH_ALPHA, kin.DH_A, kin.DH_D, kin.JOINT_LOWER, kin.JOINT_UPPER, kin.VELOCITY_LIMITS, kin.HOME):
        assert arr.shape == (7,)
    assert kin.LINK_COMS.shape == (7, 3) and kin.LINK_INERTIAS.shape == (7, 6)
    assert np.all(kin.JOINT_LOWER < kin.JOINT_UPPER)
    cell = kin.Cell(l1=1.0, l2=0.2, l3=0.1, theta=np.pi / 2)
    T = cell.base('right')
    np.testing.assert_allclose(T[:3, 3], [1.0, 0.2, 0.1])
    np.testing.assert_allclose(T[:3, :3] @ [1.0, 0, 0], [0, 1.0, 0], atol=1e-15)
    np.testing.assert_allclose(cell.base('left'), np.eye(4))
    # The symmetry plane bisects the two base origins.
    n, offset = cell.symmetry_plane
    assert n @ T[:3, 3] - offset == pytest.approx(offset)


def test_ik_path_reports_an_unreachable_sample_and_can_stop_there():
    q_demo = np.array([1.0, 0.7, 0.2, 1.6, 0.1, 0.5, 0.0]) + np.linspace(0, 0.3, 20)[:, None]
    targets = kin.flange_positions(q_demo)
    targets[10] = [2.0, 0.0, 0.5]  # beyond the ~1 m reach
    q_full, ok_full, err_full = kin.ik_path(targets, q_demo[0], q_rest=q_demo)
    q_stop, ok_stop, err_stop = kin.ik_path(targets, q_demo[0], q_rest=q_demo, stop_on_failure=True)
    assert not ok_full and not ok_stop
    assert err_full > 0.5 and err_stop == pytest.approx(err_full)
    np.testing.assert_allclose(q_stop[:11], q_full[:11], atol=1e-12)
    np.testing.assert_array_equal(q_stop[11:], np.broadcast_to(q_stop[10], (9, 7)))
    assert np.all(kin.within_limits(q_full))
