"""Task registry and rewards (SPEC 8) against hand computations of their equations."""

import numpy as np
import pytest

from wam_dmp_node.core.dmp import Rollouts
from wam_dmp_node.core.kinematics import Cell, forward_kinematics
from wam_dmp_node.core.tasks import TASKS, get_task, load_config


def _rollouts(rng, k, nt, scale=0.3, offset=None):
    base = np.zeros(7) if offset is None else offset
    return Rollouts(base + scale * rng.standard_normal((k, nt, 7)), rng.standard_normal((k, nt, 7)),
                    5.0 * rng.standard_normal((k, nt, 7)))


def _flange(q, arm):
    """Independent FK: translation of the full 4x4 chain, right arm through the cell base (SPEC 3.2)."""
    base = Cell().base(arm)
    out = np.empty(q.shape[:-1] + (3,))
    for idx in np.ndindex(q.shape[:-1]):
        out[idx] = (base @ forward_kinematics(q[idx]))[:3, 3]
    return out


def test_registry_and_errors():
    assert set(TASKS) == {"via_point", "midpoint_via_points", "circle", "symmetric_via_points"}
    with pytest.raises(ValueError, match="known tasks: circle, midpoint_via_points"):
        get_task("juggling")
    with pytest.raises(ValueError, match="no parameter 'nonsense'"):
        get_task("via_point", nonsense=1)
    with pytest.raises(ValueError, match="learners"):
        get_task("midpoint_via_points", learners=["left", "middle"])


def test_yaml_defaults_follow_the_thesis():
    via = get_task("via_point")
    d = via.defaults
    assert (d.rollouts_per_update, d.num_updates, d.sigma0_sq_full, d.sigma0_sq_latent, d.epsilon) == (
        75, 100, 5000.0, 1000.0, 0.5)
    assert (d.num_basis, d.alpha_z, d.beta_z, d.alpha_x) == (10, 12.0, 3.0, 2.5)
    assert via.arms == ("left",) and via.learners == ("left",)
    np.testing.assert_array_equal(via.via_point, [0.4, 0.7, 0.5, 0.45, 0.3, 0.6, 0.55])
    mid = get_task("midpoint_via_points")
    assert mid.defaults.rollouts_per_update == 10 * 7 + 2 and mid.defaults.latent_dims == 4
    assert mid.arms == ("left", "right") and mid.learners == ("left",)
    assert get_task("midpoint_via_points", learners=["right", "left"]).learners == ("left", "right")
    assert get_task("via_point", num_updates=7).defaults.num_updates == 7
    assert "tasks" in load_config()


def test_via_point_reward_is_eq39():
    task = get_task("via_point")
    rng = np.random.default_rng(0)
    roll = _rollouts(rng, 3, 60)
    expected = np.empty(3)
    for k in range(3):
        per_joint = [-abs(roll.positions[k, 49, j] - task.via_point[j])
                     - 0.000015 * sum(roll.accelerations[k, t, j] ** 2 for t in range(60)) for j in range(7)]
        expected[k] = np.mean(per_joint)
    np.testing.assert_allclose(task.reward({"left": roll}), expected, rtol=1e-12)
    demo = task.demonstrations()["left"]
    assert demo.positions.shape == (100, 7)
    np.testing.assert_allclose(demo.positions[[0, -1]], [np.zeros(7), np.ones(7)], atol=1e-12)


def test_midpoint_reward_hand_computed():
    task = get_task("midpoint_via_points")
    rng = np.random.default_rng(1)
    demo = task.demonstrations()
    left = _rollouts(rng, 2, 100, 0.05, demo["left"].positions[50])
    right = _rollouts(rng, 2, 100, 0.05, demo["right"].positions[50])
    expected = []
    for k in range(2):
        errs = [abs(0.5 * (_flange(left.positions[k, t], "left") + _flange(right.positions[k, t], "right"))[a]
                    - task.via_points[i][a]) for i, t in enumerate(task.via_steps) for a in range(3)]
        expected.append(-np.mean(errs))
    np.testing.assert_allclose(task.reward({"left": left, "right": right}), expected, rtol=1e-10)


def test_symmetric_task_targets_and_demo_are_mirrored():
    task = get_task("symmetric_via_points")
    l1 = Cell().l1
    left_t, right_t = task.via_points["left"], task.via_points["right"]
    np.testing.assert_allclose(right_t[:, 0], l1 - left_t[:, 0], atol=1e-12)
    np.testing.assert_allclose(right_t[:, 1:], left_t[:, 1:], atol=1e-12)
    demo = task.demonstrations()
    p_l, p_r = _flange(demo["left"].positions, "left"), _flange(demo["right"].positions, "right")
    np.testing.assert_allclose(p_r[:, 0], l1 - p_l[:, 0], atol=1e-12)
    np.testing.assert_allclose(p_r[:, 1:], p_l[:, 1:], atol=1e-12)
    # The via-points are off the demonstration by centimetres: there is something to learn.
    miss = np.linalg.norm(p_l[task.via_steps] - left_t, axis=1)
    assert np.all(miss > 0.03)


def test_symmetric_reward_hand_computed():
    task = get_task("symmetric_via_points")
    rng = np.random.default_rng(2)
    demo = task.demonstrations()
    trajs = {a: _rollouts(rng, 2, 100, 0.05, demo[a].positions[40]) for a in ("left", "right")}
    expected = []
    for k in range(2):
        err = np.mean([abs(_flange(trajs[a].positions[k, t], a)[x] - task.via_points[a][i][x])
                       for a in ("left", "right") for i, t in enumerate(task.via_steps) for x in range(3)])
        acc = np.mean([np.sum(trajs[a].accelerations[k, :, j] ** 2) for a in ("left", "right") for j in range(7)])
        expected.append(-err - 1.5e-5 * acc)
    np.testing.assert_allclose(task.reward(trajs), expected, rtol=1e-10)


def test_circle_distance_and_reward():
    task = get_task("circle")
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
    demo = task.demonstrations()["left"]
    np.testing.assert_allclose(demo.positions[0], demo.positions[-1], atol=1e-12)
    roll = _rollouts(rng, 2, 100, 0.05, demo.positions[30])
    expected = []
    for k in range(2):
        p = _flange(roll.positions[k], "left")
        dist = sum(task.distance(p[t]) for t in range(99))
        length = sum(np.linalg.norm(p[t + 1] - p[t]) for t in range(99))
        acc = sum(np.sum(roll.accelerations[k, t] ** 2) for t in range(50, 100))
        expected.append(-dist - abs(length - 2 * np.pi * task.radius) - acc / 5e6)
    np.testing.assert_allclose(task.reward({"left": roll}), expected, rtol=1e-10)


def test_bad_trajectories():
    task = get_task("symmetric_via_points")
    rng = np.random.default_rng(4)
    with pytest.raises(ValueError, match="arms"):
        task.reward({"left": _rollouts(rng, 2, 100)})
    with pytest.raises(ValueError, match="beyond the trajectory length"):
        get_task("via_point").reward({"left": _rollouts(rng, 2, 30)})
    # A NaN rollout gets a NaN reward (SPEC 5.3: the policy rejects it), the others are unaffected.
    roll = _rollouts(rng, 3, 100)
    roll.positions[1, 49, 2] = np.nan
    r = get_task("via_point").reward({"left": roll})
    assert np.isnan(r[1]) and np.isfinite(r[[0, 2]]).all()
