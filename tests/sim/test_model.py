"""URDF model vs DH kinematics, and the tracking controller (docs/design.md §3.1, 9.1)."""

import numpy as np
import pytest

from wam_cell_description import kinematics as kin
from wam_cell_description.motion import min_jerk_move
from wam_cell_description.trajectory_validation import ValidTrajectory
from wam_cell_description.urdf import physical_inertia, wam_urdf
from wam_sim_bridge.core.controller import ArmController, interpolate
from wam_sim_bridge.core.rollouts import ArmCommand, RolloutEngine
from wam_sim_bridge.core.world import CellWorld


@pytest.fixture(scope='module')
def world():
    w = CellWorld()
    yield w
    w.close()


def test_urdf_flange_matches_dh_fk(world):
    rng = np.random.default_rng(1)
    q = rng.uniform(kin.JOINT_LOWER, kin.JOINT_UPPER, size=(1000, 2, 7))
    err = 0.0
    for sample in q:
        world.reset(sample)
        for b, arm in enumerate(world.arms):
            pos, quat = world.flange_pose(b)
            err = max(err, float(np.abs(pos - kin.flange_positions(sample[b], world.cell.base(arm))).max()))
    assert err < 1e-6


def test_urdf_limits_and_inertia():
    text = wam_urdf()
    for lo, hi, v in zip(kin.JOINT_LOWER, kin.JOINT_UPPER, kin.VELOCITY_LIMITS):
        assert f'lower="{lo:.12g}" upper="{hi:.12g}"' in text and f'velocity="{v:.12g}"' in text
    for inertia in kin.LINK_INERTIAS:
        full = physical_inertia(inertia)
        eig = np.linalg.eigvalsh(full)
        assert eig.min() > 0 and 2 * eig.max() <= eig.sum() + 1e-15


def test_quintic_interpolation_meets_knots():
    rng = np.random.default_rng(2)
    t = np.array([0.0, 0.4, 1.1, 1.5])
    p, v, a = rng.normal(size=(4, 7)), rng.normal(size=(4, 7)), rng.normal(size=(4, 7))
    q, qd, qdd = interpolate(ValidTrajectory(t, p, v, a), t)
    np.testing.assert_allclose(q, p, atol=1e-12)
    np.testing.assert_allclose(qd, v, atol=1e-10)
    np.testing.assert_allclose(qdd, a, atol=1e-8)
    # Past the end: hold the last point at rest.
    q_after, qd_after, _ = interpolate(ValidTrajectory(t, p, v, a), np.array([2.0]))
    np.testing.assert_allclose(q_after[0], p[-1])
    assert not qd_after.any()


def _smooth(q0, amp, duration=2.0, n=201):
    t = np.linspace(0.0, duration, n)
    s = t / duration
    return t, q0 + np.outer(s**3 * (10 - 15 * s + 6 * s**2), amp)


def test_smooth_trajectory_tracked_below_10_mrad():
    engine = RolloutEngine()
    try:
        q_left = np.array([1.2, 0.5, 0.2, 1.5, 0.1, 0.2, 0.1])
        amp = np.array([0.4, 0.4, 0.8, 0.8, 1.0, 1.0, 1.0])  # peak 1.875 * amp / 2 s, within limits
        t, q = _smooth(q_left, amp)
        t, qr = _smooth(kin.mirror_joint_map(q_left), -amp)
        cmd = {'left': ArmCommand(kin.JOINT_NAMES, t, q), 'right': ArmCommand(kin.JOINT_NAMES, t, qr)}
        (res,) = engine.run([cmd], 0.01)
        assert res.valid, res.message
        rms = np.sqrt(np.mean((res.positions['left'] - _smooth(q_left, amp, n=len(res.times))[1]) ** 2))
        print(f'tracking RMS {res.tracking_rms:.3g} rad (left vs command at samples {rms:.3g})')
        assert res.tracking_rms < 0.01 and rms < 0.01
    finally:
        engine.close()


def _controller(world, b, q0):
    return ArmController(lambda q: world.gravity(b, q), q0)


def _run(world, ctrls, steps, force=None):
    for _ in range(steps):
        q, qd = world.states()
        world.apply_torques(np.array([c.torque(q[b], qd[b]) for b, c in enumerate(ctrls)]))
        if force is not None:
            world.apply_flange_force(0, force)
        world.step()
    return world.states()


def test_hold_free_drive_and_external_force(world):
    q0 = np.array([1.0, 0.6, 0.0, 1.6, 0.0, 0.3, 0.0])
    world.reset(np.stack([q0, kin.mirror_joint_map(q0)]))
    ctrls = [_controller(world, b, world.states()[0][b]) for b in range(2)]
    q, _ = _run(world, ctrls, 500)
    assert np.abs(q[0] - q0).max() < 1e-3  # hold
    for c in ctrls:
        c.free()
    q, _ = _run(world, ctrls, 500)
    assert np.abs(q[0] - q0).max() < 1e-3  # gravity-compensated: stays without a push
    x0 = kin.flange_positions(q[0])
    push = np.array([0.0, 0.0, 10.0])
    q, _ = _run(world, ctrls, 250, force=push)
    assert kin.flange_positions(q[0])[2] - x0[2] > 0.02  # moves the way it is pushed


def test_go_home_move_is_velocity_limited():
    move = min_jerk_move(np.zeros(7), kin.HOME_IN_LIMITS, 0.5)
    t = np.linspace(0, move.times[-1], 2001)
    _, qd, _ = interpolate(move, t)
    assert np.all(np.abs(qd).max(axis=0) <= 0.5 * kin.VELOCITY_LIMITS + 1e-9)
