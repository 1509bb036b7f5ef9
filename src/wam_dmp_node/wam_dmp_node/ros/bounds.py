"""Request bounds of the dmp node, checked on the messages before anything is converted or allocated.

The work of a request grows with its sizes (docs/design.md §11, "Request bounds"): integrating Nt steps
builds an Nt x Nt impulse response, so Nt is bounded per parameter set and summed over a batch.
"""

from __future__ import annotations

import math

from trajectory_msgs.msg import JointTrajectory

from wam_cell_description.request_limits import RequestRefused, finite, joint_values_within, short_string
from wam_cell_description.ros.conversions import duration_seconds
from wam_cell_description.ros.parameters import RequestLimits
from wam_learning_msgs.msg import DmpParameters

DMP_LIMITS = {
    'max_parameter_sets': (32, 'parameter sets in one generate_trajectory request'),
    'max_joints': (64, 'joints of one parameter set or demonstration'),
    'max_basis': (200, 'basis functions per joint (num_basis)'),
    'max_trajectory_steps': (
        3000,
        'samples of one generated or fitted trajectory (duration / dt); memory and time grow as its square',
    ),
    'max_total_steps': (12000, 'samples of all trajectories of one generate_trajectory request'),
    'max_demonstration_points': (30000, 'points of a demonstration given in a fit request'),
    'max_file_bytes': (32 * 1024 * 1024, 'size of an MCAP file to fit from (bytes)'),
    'max_string_length': (4096, 'characters of a path, topic or joint name'),
}


def steps_of(what: str, duration: float, dt: float) -> int:
    """Nt = duration / dt of a positive, finite duration and dt (refused otherwise)."""
    finite(f'{what} duration and dt', [duration, dt])
    if duration <= 0.0 or dt <= 0.0:
        raise RequestRefused(f'{what}: duration and dt must be positive, got {duration:g} and {dt:g}')
    return int(math.floor(duration / dt)) + 1


def check_names(limits: RequestLimits, what: str, names) -> None:
    """At most max_joints names of at most max_string_length characters."""
    limits.check('max_joints', len(names), f'{what} joints')
    for name in names:
        short_string(f'{what} joint name', name, limits['max_string_length'], 'max_string_length')


def check_parameters(limits: RequestLimits, max_abs_position: float, msg: DmpParameters, what: str) -> int:
    """Sizes and values of one parameter set; its number of steps."""
    names = list(msg.joint_names)
    check_names(limits, what, names)
    limits.check('max_basis', msg.num_basis, f'{what} num_basis')
    d = len(names)
    if msg.latent_dims > d:
        raise RequestRefused(f'{what}: latent_dims {msg.latent_dims} is more than its {d} joints')
    for field, expected in (
        ('weights', d * limits['max_basis']),
        ('coordination_matrix', d * d),
        ('start', d),
        ('goal', d),
        ('start_velocity', d),
    ):
        if len(getattr(msg, field)) > expected:
            raise RequestRefused(f'{what}: {len(getattr(msg, field))} values in {field}, more than {expected}')
    steps = steps_of(what, msg.duration, msg.dt)
    limits.check('max_trajectory_steps', steps, f'{what} steps (duration / dt)')
    if len(msg.start) == d and len(msg.goal) == d:
        joint_values_within(f'{what} start', names, msg.start, max_abs_position, 'max_abs_position')
        joint_values_within(f'{what} goal', names, msg.goal, max_abs_position, 'max_abs_position')
    if len(msg.start_velocity) == d:
        joint_values_within(
            f'{what} start velocity', names, msg.start_velocity, max_abs_position, 'max_abs_position', velocity=True
        )
    return steps


def check_demonstration(limits: RequestLimits, msg: JointTrajectory, dt: float) -> None:
    """Sizes and the resampled length of a demonstration message, before it is converted.

    Its positions are checked once converted, with those of recorded demonstrations.
    """
    limits.check('max_demonstration_points', len(msg.points), 'demonstration points')
    check_names(limits, 'demonstration', list(msg.joint_names))
    if not msg.points:
        return
    span = duration_seconds(msg.points[-1].time_from_start) - duration_seconds(msg.points[0].time_from_start)
    if span > 0.0:
        limits.check('max_trajectory_steps', steps_of('demonstration', span, dt), f'demonstration samples at dt {dt:g}')
