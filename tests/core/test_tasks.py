"""Task registry and rewards (docs/design.md §8) against hand computations of their equations."""

import numpy as np
import pytest

from wam_cell_description.kinematics import Cell, forward_kinematics
from wam_dmp_node.core.learning.dmp import Rollouts
from wam_dmp_node.core.learning.task_config import load_config
from wam_dmp_node.core.learning.tasks import TASKS, get_task


def _rollouts(rng, k, nt, scale=0.3, offset=None):
    base = np.zeros(7) if offset is None else offset
    return Rollouts(
        base + scale * rng.standard_normal((k, nt, 7)),
        rng.standard_normal((k, nt, 7)),
        5.0 * rng.standard_normal((k, nt, 7)),
    )


def _flange(q, arm):
    """Independent FK: translation of the full 4x4 chain, right arm through the cell base (docs/design.md §3.2)."""
    base = Cell().base(arm)
    out = np.empty(q.shape[:-1] + (3,))
    for idx in np.ndindex(q.shape[:-1]):
        out[idx] = (base @ forward_kinematics(q[idx]))[:3, 3]
    return out


def test_registry_and_errors():
    assert set(TASKS) == {'via_point', 'midpoint_via_points', 'circle', 'symmetric_via_points'}
    with pytest.raises(ValueError, match='known tasks: circle, midpoint_via_points'):
        get_task('juggling')
    with pytest.raises(ValueError, match="no parameter 'nonsense'"):
        get_task('via_point', nonsense=1)
    with pytest.raises(ValueError, match='learners'):
        get_task('midpoint_via_points', learners=['left', 'middle'])


def test_yaml_defaults_follow_the_thesis():
    via = get_task('via_point')
    d = via.defaults
    assert (d.rollouts_per_update, d.num_updates, d.sigma0_sq_full, d.sigma0_sq_latent, d.epsilon) == (
        75,
        100,
        5000.0,
        1000.0,
        0.5,
    )
    assert (d.num_basis, d.alpha_z, d.beta_z, d.alpha_x) == (10, 12.0, 3.0, 2.5)
    assert via.arms == ('left',) and via.learners == ('left',)
    np.testing.assert_array_equal(via.via_point, [0.4, 0.7, 0.5, 0.45, 0.3, 0.6, 0.55])
    mid = get_task('midpoint_via_points')
    assert mid.defaults.rollouts_per_update == 10 * 7 + 2 and mid.defaults.latent_dims == 4
    assert mid.arms == ('left', 'right') and mid.learners == ('left',)
    assert get_task('midpoint_via_points', learners=['right', 'left']).learners == ('left', 'right')
    assert get_task('via_point', num_updates=7).defaults.num_updates == 7
    assert 'tasks' in load_config()


def test_via_point_reward_is_eq39():
    task = get_task('via_point')
    rng = np.random.default_rng(0)
    roll = _rollouts(rng, 3, 60)
    expected = np.empty(3)
    for k in range(3):
        per_joint = [
            -abs(roll.positions[k, 49, j] - task.via_point[j])
            - 0.000015 * sum(roll.accelerations[k, t, j] ** 2 for t in range(60))
            for j in range(7)
        ]
        expected[k] = np.mean(per_joint)
    np.testing.assert_allclose(task.reward({'left': roll}), expected, rtol=1e-12)
    demo = task.demonstrations()['left']
    assert demo.positions.shape == (100, 7)
    np.testing.assert_allclose(demo.positions[[0, -1]], [np.zeros(7), np.ones(7)], atol=1e-12)


def test_multi_profile_demo():
    """Per-joint windows and excursions (demonstration.staggered_min_jerk): C2 profiles with the stated shape."""
    base = get_task('midpoint_via_points')
    spec = dict(base.params['demo'])
    plain = base.demonstrations()['left']
    same = get_task('midpoint_via_points', demo={**spec, 'windows': [[0.0, 1.0]] * 7}).demonstrations()['left']
    for f in ('positions', 'velocities', 'accelerations'):
        np.testing.assert_allclose(getattr(same, f), getattr(plain, f), atol=1e-12)
    windows = np.array([[0.2, 0.9], [0.0, 0.7], [0.3, 1.0], [0.05, 0.8], [0.4, 1.0], [0.25, 0.85], [0.5, 1.0]])
    bumps = np.array([0.0, -0.1, 0.1, 0.15, 0.0, -0.1, 0.0])
    dt = 0.0005
    demo = get_task(
        'midpoint_via_points', demo={**spec, 'windows': windows.tolist(), 'bumps': bumps.tolist(), 'dt': dt}
    ).demonstrations()
    q, qd, qdd = demo['left'].positions, demo['left'].velocities, demo['left'].accelerations
    start, goal = np.array(spec['start']), np.array(spec['goal'])
    np.testing.assert_allclose(q[[0, -1]], [start, goal], atol=1e-12)
    np.testing.assert_allclose(qd[[0, -1]], 0.0, atol=1e-12)
    np.testing.assert_allclose(qdd[[0, -1]], 0.0, atol=1e-12)
    # velocities and accelerations are the derivatives of the positions (central differences, O(dt) at
    # the window ends where the jerk jumps)
    np.testing.assert_allclose(np.gradient(q, dt, axis=0)[1:-1], qd[1:-1], atol=1e-4)
    np.testing.assert_allclose(np.gradient(qd, dt, axis=0)[1:-1], qdd[1:-1], atol=0.05)
    s = np.arange(q.shape[0]) / (q.shape[0] - 1)
    for j in range(7):
        a, b = windows[j]
        np.testing.assert_allclose(q[s <= a, j], start[j], atol=1e-12)  # still before its window
        np.testing.assert_allclose(q[s >= b, j], goal[j], atol=1e-12)  # arrived after it
        mid = np.argmin(np.abs(s - 0.5 * (a + b)))  # u = 1/2: half the ramp plus the full excursion
        u = (s[mid] - a) / (b - a)
        ramp = 10 * u**3 - 15 * u**4 + 6 * u**5
        expected = start[j] + (goal[j] - start[j]) * ramp + bumps[j] * 64 * (u * (1 - u)) ** 3
        np.testing.assert_allclose(q[mid, j], expected, atol=1e-12)
        assert abs(64 * (u * (1 - u)) ** 3 - 1.0) < 1e-4
    # the joints no longer move alike: the demo's forcing has more than one direction
    assert np.linalg.matrix_rank(qdd, tol=1e-6 * np.abs(qdd).max()) == 7
    with pytest.raises(ValueError, match='windows'):
        get_task('midpoint_via_points', demo={**spec, 'windows': [[0.5, 0.4]] * 7}).demonstrations()


def test_midpoint_reward_hand_computed():
    task = get_task('midpoint_via_points')
    rng = np.random.default_rng(1)
    demo = task.demonstrations()
    left = _rollouts(rng, 2, 100, 0.05, demo['left'].positions[50])
    right = _rollouts(rng, 2, 100, 0.05, demo['right'].positions[50])
    expected = []
    for k in range(2):
        errs = [
            abs(
                0.5 * (_flange(left.positions[k, t], 'left') + _flange(right.positions[k, t], 'right'))[a]
                - task.via_points[i][a]
            )
            for i, t in enumerate(task.via_steps)
            for a in range(3)
        ]
        expected.append(-np.mean(errs))
    np.testing.assert_allclose(task.reward({'left': left, 'right': right}), expected, rtol=1e-10)


def test_symmetric_task_targets_and_demo_are_mirrored():
    task = get_task('symmetric_via_points')
    l1 = Cell().l1
    left_t, right_t = task.via_points['left'], task.via_points['right']
    np.testing.assert_allclose(right_t[:, 0], l1 - left_t[:, 0], atol=1e-12)
    np.testing.assert_allclose(right_t[:, 1:], left_t[:, 1:], atol=1e-12)
    demo = task.demonstrations()
    p_l, p_r = _flange(demo['left'].positions, 'left'), _flange(demo['right'].positions, 'right')
    np.testing.assert_allclose(p_r[:, 0], l1 - p_l[:, 0], atol=1e-12)
    np.testing.assert_allclose(p_r[:, 1:], p_l[:, 1:], atol=1e-12)
    # The via-points are off the demonstration by centimetres: there is something to learn.
    miss = np.linalg.norm(p_l[task.via_steps] - left_t, axis=1)
    assert np.all(miss > 0.03)


def test_symmetric_reward_hand_computed():
    task = get_task('symmetric_via_points')
    rng = np.random.default_rng(2)
    demo = task.demonstrations()
    trajs = {a: _rollouts(rng, 2, 100, 0.05, demo[a].positions[40]) for a in ('left', 'right')}
    expected = []
    for k in range(2):
        err = np.mean(
            [
                abs(_flange(trajs[a].positions[k, t], a)[x] - task.via_points[a][i][x])
                for a in ('left', 'right')
                for i, t in enumerate(task.via_steps)
                for x in range(3)
            ]
        )
        acc = np.mean([np.sum(trajs[a].accelerations[k, :, j] ** 2) for a in ('left', 'right') for j in range(7)])
        expected.append(-err - 1.5e-5 * acc)
    np.testing.assert_allclose(task.reward(trajs), expected, rtol=1e-10)


def test_circle_distance_and_reward():
    task = get_task('circle')
    # Distance to the circle against a dense parametric sampling of it.
    n = task.normal
    u = np.cross(n, [1.0, 0.0, 0.0])
    u /= np.linalg.norm(u)
    v = np.cross(n, u)
    phi = np.linspace(0, 2 * np.pi, 200001)
    circle = task.center + task.radius * (np.cos(phi)[:, None] * u + np.sin(phi)[:, None] * v)
    rng = np.random.default_rng(3)
    points = task.center + 0.2 * rng.standard_normal((5, 3))
    brute = [np.linalg.norm(circle - p, axis=1).min() for p in points]
    np.testing.assert_allclose(task.distance(points), brute, atol=1e-6)
    demo = task.demonstrations()['left']
    np.testing.assert_allclose(demo.positions[0], demo.positions[-1], atol=1e-12)
    roll = _rollouts(rng, 2, 100, 0.05, demo.positions[30])
    expected = []
    for k in range(2):
        p = _flange(roll.positions[k], 'left')
        dist = sum(task.distance(p[t]) for t in range(99))
        length = sum(np.linalg.norm(p[t + 1] - p[t]) for t in range(99))
        acc = sum(np.sum(roll.accelerations[k, t] ** 2) for t in range(50, 100))
        expected.append(-dist - abs(length - 2 * np.pi * task.radius) - acc / 5e6)
    np.testing.assert_allclose(task.reward({'left': roll}), expected, rtol=1e-10)


def test_bad_trajectories():
    task = get_task('symmetric_via_points')
    rng = np.random.default_rng(4)
    with pytest.raises(ValueError, match='arms'):
        task.reward({'left': _rollouts(rng, 2, 100)})
    with pytest.raises(ValueError, match='beyond the trajectory length'):
        get_task('via_point').reward({'left': _rollouts(rng, 2, 30)})
    # A NaN rollout gets a NaN reward (docs/design.md §5.3: the policy rejects it), the others are unaffected.
    roll = _rollouts(rng, 3, 100)
    roll.positions[1, 49, 2] = np.nan
    r = get_task('via_point').reward({'left': roll})
    assert np.isnan(r[1]) and np.isfinite(r[[0, 2]]).all()
