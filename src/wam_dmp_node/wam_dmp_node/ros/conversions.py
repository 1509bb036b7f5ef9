"""Learning messages to core types and back: the only place where both worlds meet.

The driver-interface messages (JointState, JointTrajectory, Path) convert in
wam_cell_description.ros.conversions.
"""

from __future__ import annotations

import numpy as np
from trajectory_msgs.msg import JointTrajectory

from wam_cell_description.ros.conversions import sampled_trajectory_msg, trajectory_arrays
from wam_dmp_node.core.learning.demonstration import Demonstration, from_positions
from wam_dmp_node.core.learning.dmp import DmpConfig, Rollouts
from wam_dmp_node.core.learning.parameters import DmpParameterSet
from wam_learning_msgs.msg import DmpParameters


def parameters_from_msg(msg: DmpParameters) -> DmpParameterSet:
    """DmpParameters -> DmpParameterSet; ValueError names what is wrong."""
    config = DmpConfig(
        num_basis=int(msg.num_basis),
        alpha_z=float(msg.alpha_z),
        beta_z=float(msg.beta_z),
        alpha_x=float(msg.alpha_x),
        amplitude_scaling=bool(msg.amplitude_scaling),
    )
    d = len(msg.joint_names)
    coordination = None
    if msg.latent_dims:
        values = np.asarray(msg.coordination_matrix, dtype=float)
        if values.size != d * msg.latent_dims:
            raise ValueError(
                f'coordination_matrix has {values.size} values, expected {d} joints x {msg.latent_dims} latent dims'
            )
        coordination = values.reshape(d, msg.latent_dims)
    elif len(msg.coordination_matrix):
        raise ValueError('coordination_matrix given but latent_dims is 0')
    return DmpParameterSet(
        joint_names=tuple(msg.joint_names),
        config=config,
        weights=msg.weights,
        start=msg.start,
        start_velocity=msg.start_velocity,
        goal=msg.goal,
        duration=msg.duration,
        dt=msg.dt,
        coordination=coordination,
    )


def parameters_to_msg(params: DmpParameterSet) -> DmpParameters:
    """DmpParameterSet -> DmpParameters."""
    msg = DmpParameters()
    msg.joint_names = list(params.joint_names)
    msg.num_basis = params.config.num_basis
    msg.weights = params.weights.tolist()
    if params.coordination is not None:
        msg.latent_dims = params.coordination.shape[1]
        msg.coordination_matrix = params.coordination.reshape(-1).tolist()
    msg.start = params.start.tolist()
    msg.start_velocity = params.start_velocity.tolist()
    msg.goal = params.goal.tolist()
    msg.duration = float(params.duration)
    msg.dt = float(params.dt)
    msg.alpha_z = params.config.alpha_z
    msg.beta_z = params.config.beta_z
    msg.alpha_x = params.config.alpha_x
    msg.amplitude_scaling = params.config.amplitude_scaling
    return msg


def rollout_to_msg(joint_names, dt: float, rollouts: Rollouts, index: int = 0) -> JointTrajectory:
    """One rollout of a batch as a JointTrajectory sampled every dt."""
    return sampled_trajectory_msg(
        joint_names, dt, rollouts.positions[index], rollouts.velocities[index], rollouts.accelerations[index]
    )


def demonstration_from_trajectory(msg: JointTrajectory) -> Demonstration:
    """A demonstration from a JointTrajectory; missing derivatives by spline (docs/design.md §4.1)."""
    t, positions, velocities, accelerations = trajectory_arrays(msg)
    if velocities is None or accelerations is None:
        return from_positions(t, positions, msg.joint_names)
    return Demonstration(t, positions, velocities, accelerations, tuple(msg.joint_names))
