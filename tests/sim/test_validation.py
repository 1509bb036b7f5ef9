"""Trajectory command validation (docs/design.md §11), core function."""

import numpy as np
import pytest

from wam_cell_description import kinematics as kin
from wam_cell_description.trajectory_validation import TrajectoryRejected, validate_trajectory

Q0 = np.array([1.0, 0.6, 0.0, 1.6, 0.0, 0.3, 0.0])
NAMES = list(kin.JOINT_NAMES)


def rejection_reason(*args, **kwargs) -> str:
    """The reason validate_trajectory rejects the command, or "" when it is valid."""
    try:
        validate_trajectory(*args, **kwargs)
    except TrajectoryRejected as exc:
        return str(exc)
    return ''


def _cmd(**over):
    t = [0.0, 0.5, 1.0]
    q = [Q0.tolist(), (Q0 + 0.05).tolist(), (Q0 + 0.1).tolist()]
    fields = dict(
        joint_names=NAMES,
        times=t,
        positions=q,
        velocities=[[], [], []],
        accelerations=[[], [], []],
        measured_positions=Q0,
    )
    fields.update(over)
    return fields


def test_valid_command_is_reordered_to_the_arm_order():
    names = NAMES[::-1]
    q = [list(reversed(p)) for p in _cmd()['positions']]
    traj = validate_trajectory(**_cmd(joint_names=names, positions=q))
    np.testing.assert_allclose(traj.positions[0], Q0)
    assert traj.velocities is None and traj.accelerations is None


@pytest.mark.parametrize(
    'over, words',
    [
        (dict(joint_names=[]), 'joint names empty'),
        (dict(joint_names=NAMES[:6] + ['elbow']), 'unknown joint names'),
        (dict(joint_names=NAMES[:6] + ['wam_j1']), "not the arm's set"),
        (dict(times=[], positions=[]), 'no points'),
        (dict(times=[0.0, 0.5, 0.5]), 'not strictly increasing'),
        (dict(times=[0.0, 0.7, 0.5]), 'not strictly increasing'),
        (dict(positions=[Q0.tolist(), Q0.tolist(), Q0[:6].tolist()]), 'array sizes wrong'),
        (dict(velocities=[[0.0] * 7, [0.0] * 6, [0.0] * 7]), 'array sizes wrong'),
        (dict(positions=[Q0.tolist(), [np.nan] * 7, Q0.tolist()]), 'NaN/inf'),
        (dict(velocities=[[0.0] * 7, [np.inf] + [0.0] * 6, [0.0] * 7]), 'NaN/inf'),
        (
            dict(positions=[Q0.tolist(), Q0.tolist(), (Q0 + [0, 0, 0, 0, 0, 1.4, 0]).tolist()]),
            'outside the joint limits',
        ),
        (dict(velocities=[[0.0] * 7, [0.9] + [0.0] * 6, [0.0] * 7]), 'velocity over the limit'),
        (dict(times=[0.0, 0.01, 1.0]), 'velocity over the limit'),
        (dict(measured_positions=Q0 + [0.2, 0, 0, 0, 0, 0, 0]), 'first point too far'),
    ],
)
def test_each_invalid_command_is_rejected_with_its_reason(over, words):
    with pytest.raises(TrajectoryRejected, match=words):
        validate_trajectory(**_cmd(**over))
    assert words.split()[0] in rejection_reason(**_cmd(**over))


def test_first_point_later_than_zero_bridges_from_the_measured_pose():
    # 0.04 rad away is within tolerance, but not in 0.01 s at 0.75 rad/s.
    q = _cmd()['positions']
    q[0] = (Q0 + [0.04, 0, 0, 0, 0, 0, 0]).tolist()
    assert 'velocity over the limit' in rejection_reason(**_cmd(positions=q, times=[0.01, 0.5, 1.0]))
    assert rejection_reason(**_cmd(positions=q, times=[0.2, 0.5, 1.0])) == ''
