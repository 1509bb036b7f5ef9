"""The driver adapter's set-point stream and the emulated drivers' streaming mode, against their rules."""

import numpy as np
import pytest

from wam_cell_description.trajectory_validation import ValidTrajectory
from wam_driver_adapter.streaming import SetPointStream, stamp_gap, state_is_fresh
from wam_sim_bridge.core.controller import ArmController

Q0 = np.zeros(7)
Q1 = np.full(7, 0.3)


def _plan(t0: float = 0.0) -> ValidTrajectory:
    times = np.array([t0, t0 + 1.0, t0 + 2.0])
    return ValidTrajectory(times, np.vstack([Q0, 0.5 * (Q0 + Q1), Q1]), None, None)


def test_set_points_interpolate_the_plan_between_its_points():
    stream = SetPointStream(_plan(), Q0, end_hold=0.2)
    assert np.allclose(stream.at(0.0), Q0) and np.allclose(stream.at(-1.0), Q0)
    assert np.allclose(stream.at(0.5), 0.25 * Q1)  # halfway to the middle point
    assert np.allclose(stream.at(1.5), 0.75 * Q1)
    assert np.allclose(stream.at(2.0), Q1) and np.allclose(stream.at(9.0), Q1)


def test_a_plan_starting_later_starts_from_the_measured_pose_and_the_end_is_held():
    measured = np.full(7, -0.01)
    stream = SetPointStream(_plan(t0=0.5), measured, end_hold=0.2)
    assert np.allclose(stream.at(0.0), measured)
    assert np.allclose(stream.at(0.25), 0.5 * measured)  # on the way to the plan's first point
    assert stream.end == 2.5
    assert not stream.finished(2.6) and stream.finished(2.71)


def test_state_freshness():
    assert not state_is_fresh(None, 10.0, 0.5)
    assert state_is_fresh(9.6, 10.0, 0.5) and not state_is_fresh(9.4, 10.0, 0.5)


def test_stamp_gap_between_two_states():
    assert stamp_gap(10.0, 11.5) == 1.5  # the driver silent for 1.5 s of its time, however late it is seen
    assert stamp_gap(10.0, 10.002) == pytest.approx(0.002)
    # The first state, a driver that does not stamp, or one restarted (its time stepped back): no gap.
    assert stamp_gap(0.0, 10.0) == 0.0 and stamp_gap(10.0, 0.0) == 0.0
    assert stamp_gap(10.0, 9.0) == 0.0


def _controller() -> ArmController:
    return ArmController(lambda q: np.zeros(7), Q0)


def test_the_first_streamed_command_only_starts_streaming():
    ctrl = _controller()
    ctrl.stream(Q1, None, timeout_ticks=10, first_executed=False)
    assert not ctrl.move_is_done
    tau = ctrl.torque(Q0, np.zeros(7))
    assert np.allclose(tau, 0.0)  # set-point stays at the held pose
    ctrl.stream(Q1, None, timeout_ticks=10, first_executed=False)
    assert np.all(ctrl.torque(Q0, np.zeros(7)) > 0.0)  # the second one is followed


def test_rate_limits_bound_the_set_point_and_the_timeout_holds_the_measured_pose():
    ctrl = _controller()
    ctrl.stream(Q1, np.full(7, 0.01), timeout_ticks=3, first_executed=True)
    ctrl.torque(Q0, np.zeros(7))
    assert np.allclose(ctrl._stream.set_point, 0.01)  # one tick: at most the rate limit
    for _ in range(3):
        ctrl.torque(Q0, np.zeros(7))
    assert ctrl.mode == ArmController.HOLD and ctrl.move_is_done  # the command timeout: hold where it is
    assert np.allclose(ctrl.torque(Q0, np.zeros(7)), 0.0)
