"""Names of the WAM driver interfaces: the cell's own and three real drivers' (docs/design.md §9.1, docs/drivers.md).

The cell's own (``native``) interface lives in each arm's namespace ``/<arm>/wam``: the sim
bridge serves it, the driver adapter serves it over a real driver, and the learner, recorder,
replay and demo use it. :data:`DRIVERS` describes each real driver as its source names it
(tests/contracts/upstream_interfaces.yaml records where each fact was read). Only names live
here: the message conversions are in :mod:`wam_cell_description.ros.conversions`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping

from .kinematics import ARMS

# The cell's own per-arm names (published / subscribed / served in /<arm>/wam).
JOINT_STATES = 'joint_states'
POSE = 'pose'
MOVE_IS_DONE = 'move_is_done'
JOINT_TRAJECTORY = 'joint_trajectory'
JOINT_MOVE = 'joint_move'
GO_HOME = 'go_home'
HOLD_JOINT_POS = 'hold_joint_pos'
GRAVITY_COMP = 'gravity_comp'
# The simulated cell's teaching hand (sim bridge only, in every driver interface).
TEACHER_PATH = 'teacher_path'
TEACHER_WRENCH = 'teacher_wrench'

NATIVE = 'native'
# Where each arm's driver runs when the cell speaks a real driver's interface: two WAM drivers
# need a namespace (or remaps, for Barrett's absolute names) each (docs/drivers.md).
DEFAULT_DRIVER_NAMESPACES = {'left': '/wam_left', 'right': '/wam_right'}


def namespace(arm: str) -> str:
    """The cell's namespace of an arm, ``/<arm>/wam``."""
    if arm not in ARMS:
        raise ValueError(f'arm must be one of {ARMS}, got {arm!r}')
    return f'/{arm}/wam'


def topic(arm: str, name: str) -> str:
    """The fully qualified name of one of an arm's topics or services in the cell's interface."""
    return f'{namespace(arm)}/{name}'


def topics(name: str) -> dict[str, str]:
    """That topic for each arm of the cell."""
    return {arm: topic(arm, name) for arm in ARMS}


@dataclass(frozen=True)
class DriverSpec:
    """One real driver's interface, as its source names it.

    Names starting with ``/`` are the whole cell's (one of them for both arms); the others are
    under each arm's driver namespace. ``{arm}`` in a name or joint name is the arm.
    """

    name: str
    joint_states: str
    joint_names: str  # a format of {i} (1..7) and {arm}
    command: str  # the streamed set-point topic, or the controller's trajectory topic
    command_type: str
    rate_hz: float
    command_timeout: float | None  # s without a command after which the driver holds; None: no timeout
    first_command_executed: bool  # False: the first streamed command only starts streaming
    uses_rate_limits: bool  # the streamed command's rate_limits bound the set-point's speed
    joint_move_blocks: bool  # the joint-move service answers when the move has ended
    pose: str | None = None
    status: str | None = None  # std_msgs/Bool
    services: Mapping[str, tuple[str, str]] = field(default_factory=dict)  # role -> (name, type)
    controller: str | None = None  # ros2_control: the arm's joint_trajectory_controller
    trajectory_action: tuple[str, str] | None = None  # (name, type): the controller's FollowJointTrajectory

    def resolve(self, arm: str, name: str, namespaces: Mapping[str, str]) -> str:
        """The fully qualified name of one of this driver's names for an arm."""
        name = name.format(arm=arm)
        if name.startswith('/'):
            return name
        prefix = namespaces[arm].strip('/')
        return f'/{prefix}/{name}' if prefix else f'/{name}'

    def arm_joint_names(self, arm: str) -> tuple[str, ...]:
        """The driver's names of an arm's joints, in Barrett order."""
        return tuple(self.joint_names.format(i=i, arm=arm) for i in range(1, 8))


DRIVERS: dict[str, DriverSpec] = {
    # Barrett's ROS 2 wam_node (barrett-ros2-pkg): absolute names, remapped per arm on the robot PC.
    'barrett_wam_node': DriverSpec(
        name='barrett_wam_node',
        joint_states='joint_states',
        joint_names='q{i}',
        pose='wam/ToolPose',
        status='wam/trajectoryStatus',
        command='wam/RTJointPositionCMD',
        command_type='wam_msgs/msg/RTJointPositions',
        rate_hz=500.0,
        command_timeout=0.5,
        first_command_executed=False,
        uses_rate_limits=False,
        joint_move_blocks=True,
        services={
            'joint_move': ('wam/moveToJointPosition', 'wam_msgs/srv/JointMove'),
            'go_home': ('wam/moveHome', 'std_srvs/srv/Trigger'),
            'gravity_comp': ('wam/gravityCompensate', 'std_srvs/srv/SetBool'),
            'hold': ('wam/holdJointPosition', 'std_srvs/srv/SetBool'),
            'idle': ('wam/idle', 'std_srvs/srv/Trigger'),
            'velocity_limit': ('wam/setVelocityLimit', 'wam_msgs/srv/VelocityLimit'),
        },
    ),
    # gaolongsen/WAM-ROS2: relative names under the driver node's namespace.
    'wam_ros2': DriverSpec(
        name='wam_ros2',
        joint_states='wam/joint_states',
        joint_names='wam_j{i}',
        pose='wam/pose',
        status='wam/move_is_done',
        command='wam/jnt_pos_cmd',
        command_type='wam_msgs/msg/RTJointPos',
        rate_hz=500.0,
        command_timeout=0.3,
        first_command_executed=False,
        uses_rate_limits=True,
        joint_move_blocks=False,
        services={
            'joint_move': ('wam/joint_move', 'wam_srvs/srv/JointMove'),
            'go_home': ('wam/go_home', 'std_srvs/srv/Empty'),
            'gravity_comp': ('wam/gravity_comp', 'wam_srvs/srv/GravityComp'),
            'hold': ('wam/hold_joint_pos', 'wam_srvs/srv/Hold'),
        },
    ),
    # atharva620/geodude_ros2: one bimanual ros2_control system, a joint_trajectory_controller per arm.
    'geodude_ros2_control': DriverSpec(
        name='geodude_ros2_control',
        joint_states='/joint_states',
        joint_names='{arm}_j{i}',
        command='/{arm}_arm_position_controller/joint_trajectory',
        command_type='trajectory_msgs/msg/JointTrajectory',
        rate_hz=500.0,
        command_timeout=None,
        first_command_executed=True,
        uses_rate_limits=False,
        joint_move_blocks=False,
        controller='{arm}_arm_position_controller',
        trajectory_action=(
            '/{arm}_arm_position_controller/follow_joint_trajectory',
            'control_msgs/action/FollowJointTrajectory',
        ),
        services={
            'switch_controller': (
                '/controller_manager/switch_controller',
                'controller_manager_msgs/srv/SwitchController',
            ),
            'list_controllers': ('/controller_manager/list_controllers', 'controller_manager_msgs/srv/ListControllers'),
        },
    ),
}
DRIVER_INTERFACES = (NATIVE, *DRIVERS)


def driver_spec(name: str) -> DriverSpec:
    """The spec of a real driver; ValueError naming the choices."""
    if name not in DRIVERS:
        raise ValueError(f'driver_interface must be one of {", ".join(DRIVERS)}, got {name!r}')
    return DRIVERS[name]
