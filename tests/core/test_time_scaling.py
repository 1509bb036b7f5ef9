"""Demonstrations faster than the arm are slowed down by one uniform factor (time_scale_needed, time_scaled)."""

import numpy as np
import pytest

from wam_cell_description import kinematics as kin
from wam_cell_description.trajectory_validation import time_scale_needed
from wam_dmp_node.core.files.demo_sources import time_scaled
from wam_dmp_node.core.learning.demonstration import Demonstration


def _min_jerk(amplitude: np.ndarray, duration: float, dt: float = 0.002):
    t = np.arange(0.0, duration + dt / 2, dt)
    s = t / duration
    q = np.outer(10 * s**3 - 15 * s**4 + 6 * s**5, amplitude)
    qd = np.outer((30 * s**2 - 60 * s**3 + 30 * s**4) / duration, amplitude)
    qdd = np.outer((60 * s - 180 * s**2 + 120 * s**3) / duration**2, amplitude)
    return t, q, qd, qdd


def test_velocity_bound_factor_is_peak_speed_over_the_margin_limit():
    amplitude = np.array([1.0, 0, 0, 0, 0, 0, 0])
    t, q, qd, _ = _min_jerk(amplitude, 1.0)
    scale = time_scale_needed(t, q, qd, margin=0.9)
    # Min-jerk peak speed 1.875 A / T = 1.875 rad/s on J1 (limit 0.75); its peak acceleration
    # 5.77 A / T^2 needs only sqrt(5.77 / 0.9) = 2.53 < 2.78.
    assert scale.kind == 'velocity' and scale.joint == 'wam_j1'
    assert scale.factor == pytest.approx(1.875 / (0.9 * 0.75), rel=1e-4)
    slowed = time_scale_needed(t * scale.factor, q, qd / scale.factor, margin=0.9)
    assert slowed.factor == pytest.approx(1.0) and slowed.peak <= 0.9 * 0.75 * (1 + 1e-6)


def test_acceleration_bound_factor_is_the_square_root():
    # A short, small move: speed within the limits, acceleration not.
    amplitude = np.array([0.0, 0, 0.05, 0, 0, 0, 0])
    t, q, qd, _ = _min_jerk(amplitude, 0.1)
    scale = time_scale_needed(t, q, qd, margin=1.0)
    peak_acceleration = 10 / np.sqrt(3) * 0.05 / 0.1**2
    assert scale.kind == 'acceleration' and scale.joint == 'wam_j3'
    assert scale.peak == pytest.approx(peak_acceleration, rel=1e-2)
    assert scale.factor == pytest.approx(np.sqrt(peak_acceleration / kin.ACCELERATION_LIMITS[2]), rel=1e-2)


def test_motion_within_the_limits_is_left_alone_and_bad_input_is_refused():
    t, q, qd, _ = _min_jerk(np.full(7, 0.1), 5.0)
    assert time_scale_needed(t, q, qd).factor == 1.0
    with pytest.raises(ValueError):
        time_scale_needed(t[::-1], q, qd)
    with pytest.raises(ValueError):
        time_scale_needed(t, q, qd, margin=0.0)


def test_both_arms_slowed_by_the_slowest_factor_and_kept_on_the_grid():
    fast_t, fast_q, fast_qd, fast_qdd = _min_jerk(np.array([1.0, 0, 0, 0, 0, 0, 0]), 1.0, dt=0.01)
    slow_q, slow_qd, slow_qdd = fast_q * 0.1, fast_qd * 0.1, fast_qdd * 0.1
    demos = {
        'left': Demonstration(fast_t, fast_q, fast_qd, fast_qdd, kin.JOINT_NAMES),
        'right': Demonstration(fast_t, slow_q, slow_qd, slow_qdd, kin.JOINT_NAMES),
    }
    scaled, scale = time_scaled(demos, dt=0.01)
    assert scale.factor > 2.0
    for arm, demo in scaled.items():
        assert demo.t[-1] == pytest.approx(scale.factor, abs=0.01)  # the same duration for both arms
        np.testing.assert_allclose(np.diff(demo.t), 0.01, atol=1e-12)
        np.testing.assert_allclose(demo.positions[-1], demos[arm].positions[-1], atol=1e-5)
    assert np.max(np.abs(scaled['left'].velocities[:, 0])) <= 0.9 * 0.75 * 1.01
