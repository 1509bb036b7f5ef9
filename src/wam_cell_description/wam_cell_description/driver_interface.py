"""Names of the per-arm WAM driver interface (docs/design.md §9.1).

Each arm's driver lives in the namespace ``/<arm>/wam``; the sim bridge serves these names and
the learner, recorder, replay and demo use them. Only the names live here: the message
conversions are in :mod:`wam_cell_description.ros.conversions`.
"""

from __future__ import annotations

from .kinematics import ARMS

# Barrett's wam_node names (published / subscribed / served by each arm's driver).
JOINT_STATES = 'joint_states'
POSE = 'pose'
MOVE_IS_DONE = 'move_is_done'
JOINT_TRAJECTORY = 'joint_trajectory'
GO_HOME = 'go_home'
HOLD_JOINT_POS = 'hold_joint_pos'
GRAVITY_COMP = 'gravity_comp'
# The simulated cell's teaching hand (sim bridge only).
TEACHER_PATH = 'teacher_path'
TEACHER_WRENCH = 'teacher_wrench'


def namespace(arm: str) -> str:
    """The driver namespace of an arm, ``/<arm>/wam``."""
    if arm not in ARMS:
        raise ValueError(f'arm must be one of {ARMS}, got {arm!r}')
    return f'/{arm}/wam'


def topic(arm: str, name: str) -> str:
    """The fully qualified name of one of an arm's driver topics or services."""
    return f'{namespace(arm)}/{name}'


def topics(name: str) -> dict[str, str]:
    """That topic for each arm of the cell."""
    return {arm: topic(arm, name) for arm in ARMS}
