"""Declaring a node's parameters: one call, with its description, its range and read-only flag.

rclpy enforces the range when the parameter is declared (a YAML or command-line override out of
range fails the node's start with a message naming it) and when it is set later. Parameters read
once at start-up are read-only, so ``ros2 param set`` cannot pretend to change them.
"""

from __future__ import annotations

import math
from functools import partial
from typing import Any

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.exceptions import InvalidParameterValueException, ParameterException
from rclpy.node import Node
from rclpy.parameter import Parameter
from trajectory_msgs.msg import JointTrajectory

from ..kinematics import Cell
from ..request_limits import at_most
from .conversions import trajectory_duration


def declare(
    node: Node,
    name: str,
    default: Any,
    description: str,
    *,
    low: float | int | None = None,
    high: float | int | None = None,
    read_only: bool = True,
) -> Any:
    """Declare ``name`` and return its value.

    ``low``/``high`` give an inclusive range: an integer range for an int default, a
    floating-point range otherwise (either bound alone leaves the other open). A value out of range
    raises ValueError naming the parameter, the value and the range.
    """
    descriptor = ParameterDescriptor(description=description, read_only=read_only)
    if low is not None or high is not None:
        if isinstance(default, bool) or not isinstance(default, (int, float)):
            raise TypeError(f'parameter {name}: a range needs a numeric default, got {default!r}')
        if isinstance(default, int):
            descriptor.integer_range = [
                IntegerRange(
                    from_value=int(-(2**63) if low is None else low),
                    to_value=int(2**63 - 1 if high is None else high),
                    step=0,
                )
            ]
        else:
            descriptor.floating_point_range = [
                FloatingPointRange(
                    from_value=float('-inf') if low is None else float(low),
                    to_value=float('inf') if high is None else float(high),
                    step=0.0,
                )
            ]
    try:
        value = node.declare_parameter(name, default, descriptor).value
    except InvalidParameterValueException as error:
        raise ValueError(f'parameter {name}: {error}') from None
    except ParameterException as error:
        raise ValueError(f'parameter {name}: {error}') from None
    if (low is not None or high is not None) and isinstance(value, (int, float)):
        # rclpy skips the range check of a value given as the other numeric type (an int for a
        # double parameter); check here so every path through declare() is bounded.
        lo = float('-inf') if low is None else low
        hi = float('inf') if high is None else high
        if not lo <= value <= hi:
            raise ValueError(f'parameter {name} = {value} is outside [{lo}, {hi}]')
    return value


def declare_string_list(
    node: Node, name: str, default: list[str] | None, description: str, *, read_only: bool = True
) -> list[str]:
    """Declare a string-array parameter (an empty default still types it as a string array)."""
    descriptor = ParameterDescriptor(description=description, read_only=read_only)
    initial = Parameter.Type.STRING_ARRAY if not default else list(default)
    value = node.declare_parameter(name, initial, descriptor).value
    return list(value or [])


def declare_cell(node: Node) -> Cell:
    """The two-arm cell's geometry from the parameters cell_l1, cell_l2, cell_l3, cell_theta, cell_table_height."""
    p = partial(declare, node)
    return Cell(
        l1=float(p('cell_l1', Cell.l1, 'right base x in the left base frame (m)', low=-5.0, high=5.0)),
        l2=float(p('cell_l2', Cell.l2, 'right base y in the left base frame (m)', low=-5.0, high=5.0)),
        l3=float(p('cell_l3', Cell.l3, 'right base z in the left base frame (m)', low=-5.0, high=5.0)),
        theta=float(p('cell_theta', Cell.theta, 'right base rotation about z (rad)', low=-math.pi, high=math.pi)),
        table_height=float(
            p(
                'cell_table_height',
                Cell.table_height,
                'z of the table top in the left base frame (m)',
                low=-3.0,
                high=0.0,
            )
        ),
    )


class RequestLimits:
    """A node's request limits, each a read-only integer parameter ``max_*`` (docs/design.md §11, "Request bounds").

    ``specs`` maps a parameter name to (default, description); ``check(name, value, what)``
    refuses a request whose ``what`` is over the limit, naming the parameter.
    """

    def __init__(self, node: Node, specs: dict[str, tuple[int, str]]) -> None:
        self._values = {
            name: int(declare(node, name, default, description, low=1, high=2**62))
            for name, (default, description) in specs.items()
        }

    def __getitem__(self, name: str) -> int:
        return self._values[name]

    def check(self, name: str, value: int | float, what: str) -> None:
        """Raise RequestRefused if ``value`` is over the limit ``name``."""
        at_most(what, value, self._values[name], name)


# The bound of every message on a command or teaching-hand topic (sim bridge, driver adapter), checked on
# its serialized size before rclpy converts it (ros.node_main.bounded_subscription). 16 MiB holds the
# largest legal command (30 000 points of 7 joints, about 7.4 MB) and path (100 000 poses, about 8 MB).
MESSAGE_LIMITS = {
    'max_message_bytes': (16 * 2**20, 'serialized bytes of one command or teaching-hand message'),
}

# The limits of a joint trajectory command, for every node that takes one (sim bridge, driver adapter).
COMMAND_LIMITS = {
    'max_trajectory_points': (30_000, 'points of one arm trajectory (joint_trajectory or a rollout)'),
    'max_rollout_seconds': (120, 'duration of one rollout or joint_trajectory command (s)'),
    'max_joint_names': (64, 'joint names of one trajectory'),
}


def checked_command(msg: JointTrajectory, limits: RequestLimits, what: str) -> float:
    """Sizes and duration of a trajectory message (COMMAND_LIMITS), before any conversion; its duration (s)."""
    limits.check('max_trajectory_points', len(msg.points), f'{what} points')
    limits.check('max_joint_names', len(msg.joint_names), f'{what} joint names')
    duration = trajectory_duration(msg)
    if not math.isfinite(duration) or duration < 0.0:
        raise ValueError(f'{what}: the last time_from_start is {duration}')
    limits.check('max_rollout_seconds', duration, f'{what} duration (s)')
    return duration
