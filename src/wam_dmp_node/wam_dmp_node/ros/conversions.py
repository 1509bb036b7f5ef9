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
from wam_dmp_node.core.learning.episode import Episode
from wam_dmp_node.core.learning.episode_config import UpdateRecord
from wam_dmp_node.core.learning.parameters import DmpParameterSet
from wam_learning_msgs.msg import DmpParameters, EpisodeProgress, EpisodeResult

REFUSED_TASK_CHARS = 256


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


def episode_progress_msg(
    episode: Episode, episode_id: str, record: UpdateRecord | None, state: str, message: str
) -> EpisodeProgress:
    """EpisodeProgress of an update's record, or of the episode before its first update (stamp left to the node)."""
    msg = EpisodeProgress()
    msg.episode_id, msg.state, msg.message = episode_id, state, message
    config = episode.config
    msg.num_updates = config.num_updates
    if record is None:
        msg.mean_reward = float(episode.initial_reward)
        return msg
    msg.update, msg.rollouts_done = record.update, record.rollouts
    msg.mean_reward = float(record.mean_reward)
    msg.sample_reward_mean, msg.sample_reward_std = float(record.sample_mean), float(record.sample_std)
    msg.sample_reward_best = float(record.sample_best)
    msg.rejected_rollouts = config.rollouts_per_update - record.num_valid
    msg.eta, msg.kl, msg.effective_sample_size = float(record.eta), float(record.kl), float(record.ess)
    msg.eta_at_bound, msg.elapsed = bool(record.eta_at_bound), float(record.elapsed)
    return msg


def episode_result_msg(
    episode: Episode,
    episode_id: str,
    state: str,
    message: str,
    *,
    backend: str,
    rollouts_done: int,
    demo_time_scale: float,
    output_dir: str,
    learned: dict[str, DmpParameterSet],
) -> EpisodeResult:
    """EpisodeResult of a finished, cancelled or failed episode (stamp left to the node)."""
    result = EpisodeResult()
    result.episode_id, result.state, result.message = episode_id, state, message
    config = episode.config
    result.task, result.algorithm, result.reduction = config.task, config.algorithm, config.reduction
    result.backend = backend
    result.updates_done = len(episode.records)
    result.rollouts_done = rollouts_done
    result.demo_time_scale = float(demo_time_scale)
    result.initial_reward = float(episode.initial_reward)
    result.final_reward = float(episode.records[-1].mean_reward if episode.records else episode.initial_reward)
    result.mean_rewards = [float(r.mean_reward) for r in episode.records]
    result.output_dir = output_dir
    result.learned_arms = list(learned)
    result.learned = [parameters_to_msg(p) for p in learned.values()]
    return result


def refused_result_msg(task: str, reason: str) -> EpisodeResult:
    """EpisodeResult of a LearnEpisode goal that did not start (state refused, the reason as message)."""
    result = EpisodeResult()
    result.state, result.message = EpisodeProgress.STATE_REFUSED, reason
    result.task = task[:REFUSED_TASK_CHARS]  # a goal's task may be what was refused for its length
    return result
