"""The folder of one learning episode (docs/design.md §9.3 / learner): everything needed to inspect or resume it.

config.json            resolved episode configuration, backend, demo source
checkpoint.npz         state after the last update (mu, Sigma, Omega, RNG state, curve)
progress.csv           one row per update (the learning curve and REPS diagnostics)
learning_curve.png     reward of the mean per update, ±2σ band of the sample rewards
learned_parameters.json  DMP parameters of the learned mean, per learning arm
learned_motion.mcap    the learned motion: commanded, executed for sim/robot backends, and /tf of both arms
result.json            final state, message and figures
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from wam_cell_description import driver_interface as driver
from wam_cell_description.kinematics import JOINT_NAMES, Cell
from wam_dmp_node.core.files.checkpoints import load_checkpoint, save_checkpoint
from wam_dmp_node.core.files.robot_frames import RobotFrameWriter
from wam_dmp_node.core.learning.dmp import Rollouts
from wam_dmp_node.core.learning.episode import Episode
from wam_dmp_node.core.learning.parameters import DmpParameterSet
from wam_dmp_node.core.plots.curves import plot_learning_curves, write_csv

CHECKPOINT = 'checkpoint.npz'


def new_episode_id(task: str, seed: int) -> str:
    """A unique, sortable id that also names the episode's folder."""
    stamp = time.strftime('%Y%m%d-%H%M%S')
    return f'{task}-{stamp}-{time.time_ns() % 1_000_000:06d}-s{seed}'


def checkpoint_path(resume_from: str | Path) -> Path:
    """The checkpoint of an episode folder, or the file itself."""
    path = Path(resume_from)
    if path.is_dir():
        path = path / CHECKPOINT
    if not path.is_file():
        raise ValueError(f'no checkpoint at {path}')
    return path


def resume(resume_from: str | Path) -> tuple[Episode, Path]:
    """The episode of a checkpoint, restored, and its folder."""
    path = checkpoint_path(resume_from)
    try:
        return load_checkpoint(path), path.parent
    except Exception as error:  # noqa: BLE001 - a truncated or foreign file fails in many ways
        raise ValueError(f'cannot read checkpoint {path}: {type(error).__name__}: {error}') from error


class EpisodeFolder:
    """Writes the files of one episode as it runs."""

    def __init__(self, folder: Path, episode: Episode, extra_config: Mapping[str, Any]) -> None:
        self.folder = Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)
        self.episode = episode
        config = {**episode.config.to_dict(), **extra_config}
        (self.folder / 'config.json').write_text(json.dumps(config, indent=2, sort_keys=True))

    def after_update(self) -> None:
        """Checkpoint (if it can resume) and progress after every update: an interrupted episode loses nothing done."""
        if self.episode.resumable:
            save_checkpoint(self.episode, self.folder / CHECKPOINT)
        write_csv(self.episode.records, self.folder / 'progress.csv')

    def finish(
        self, state: str, message: str, learned: Mapping[str, DmpParameterSet], executed: Mapping[str, Rollouts] | None
    ) -> dict[str, Any]:
        episode = self.episode
        if episode.records:
            plot_learning_curves(
                {episode.config.method: episode.records},
                self.folder / 'learning_curve.png',
                title=f'{episode.config.task} ({episode.config.method})',
            )
        (self.folder / 'learned_parameters.json').write_text(
            json.dumps({arm: parameter_dict(p) for arm, p in learned.items()}, indent=2)
        )
        # A resumed episode replaces the motion of its earlier, interrupted run, atomically.
        motion = self.folder / 'learned_motion.mcap'
        partial = motion.with_name(motion.name + '.partial')
        partial.unlink(missing_ok=True)
        write_motion_mcap(partial, episode.model.dt, episode.mean_trajectories(), executed, episode.task.cell)
        partial.replace(motion)
        result = {
            'state': state,
            'message': message,
            'updates_done': len(episode.records),
            'rollouts_done': episode.records[-1].rollouts if episode.records else 0,
            'initial_reward': episode.initial_reward,
            'final_reward': episode.records[-1].mean_reward if episode.records else episode.initial_reward,
            'mean_rewards': [r.mean_reward for r in episode.records],
        }
        (self.folder / 'result.json').write_text(json.dumps(result, indent=2))
        return result


def learned_parameters(episode: Episode) -> dict[str, DmpParameterSet]:
    """DMP parameters of the policy mean, per learning arm (joint-space weights)."""
    model = episode.model
    weights = episode.mean_joint_weights()
    nf = model.config.num_basis
    out = {}
    for i, arm in enumerate(episode.learners):
        cols = slice(i * len(JOINT_NAMES), (i + 1) * len(JOINT_NAMES))
        out[arm] = DmpParameterSet(
            joint_names=tuple(JOINT_NAMES),
            config=model.config,
            weights=weights.reshape(-1, nf)[cols].reshape(-1),
            start=model.y0[cols],
            start_velocity=model.start_velocity[cols],
            goal=model.goal[cols],
            duration=model.tau,
            dt=model.dt,
        )
    return out


def parameter_dict(params: DmpParameterSet) -> dict[str, Any]:
    return {
        'joint_names': list(params.joint_names),
        'num_basis': params.config.num_basis,
        'weights': params.weights.tolist(),
        'start': params.start.tolist(),
        'start_velocity': params.start_velocity.tolist(),
        'goal': params.goal.tolist(),
        'duration': params.duration,
        'dt': params.dt,
        'alpha_z': params.config.alpha_z,
        'beta_z': params.config.beta_z,
        'alpha_x': params.config.alpha_x,
    }


def write_motion_mcap(
    path: Path,
    dt: float,
    commanded: Mapping[str, Rollouts],
    executed: Mapping[str, Rollouts] | None,
    cell: Cell | None = None,
) -> None:
    """Write the learned motion to MCAP.

    Per arm a trajectory command on /<arm>/wam/joint_trajectory (so that playing the file moves
    the arms), JointState samples of what was commanded and executed, and the cell as a robot
    (/robot_description, /tf_static, and /tf of each arm along what it executed, else along
    what was commanded; docs/design.md §10.2).
    """
    from wam_dmp_node.core.files.mcap_writer import McapRecordingWriter

    with McapRecordingWriter(path) as writer:
        frames = RobotFrameWriter(writer, cell)
        frames.write_static(0)
        for arm, rollouts in commanded.items():
            writer.add_topic(driver.topic(arm, driver.JOINT_TRAJECTORY), 'trajectory_msgs/msg/JointTrajectory')
            writer.add_topic(f'/learned/{arm}/commanded', 'sensor_msgs/msg/JointState')
            if executed is not None and arm in executed:
                writer.add_topic(f'/learned/{arm}/executed', 'sensor_msgs/msg/JointState')
        for arm, rollouts in commanded.items():
            q, qd = rollouts.positions[0], rollouts.velocities[0]
            points = [
                {
                    'positions': q[i].tolist(),
                    'velocities': qd[i].tolist(),
                    'accelerations': [],
                    'effort': [],
                    'time_from_start': _duration(i * dt),
                }
                for i in range(q.shape[0])
            ]
            writer.write_message(
                driver.topic(arm, driver.JOINT_TRAJECTORY),
                {
                    'header': {'stamp': {'sec': 0, 'nanosec': 0}, 'frame_id': ''},
                    'joint_names': list(JOINT_NAMES),
                    'points': points,
                },
                log_time_ns=1,
            )
            _write_states(writer, f'/learned/{arm}/commanded', dt, q, qd)
            if executed is not None and arm in executed:
                _write_states(
                    writer, f'/learned/{arm}/executed', dt, executed[arm].positions[0], executed[arm].velocities[0]
                )
            shown = executed[arm].positions[0] if executed is not None and arm in executed else q
            times = np.round(np.arange(shown.shape[0]) * dt * 1e9).astype(np.int64)
            frames.write_motion(arm, shown, times, 1 + times)


def _duration(seconds: float) -> dict[str, int]:
    ns = int(round(seconds * 1e9))
    return {'sec': ns // 1_000_000_000, 'nanosec': ns % 1_000_000_000}


def _write_states(writer, topic: str, dt: float, q: np.ndarray, qd: np.ndarray) -> None:
    for i in range(q.shape[0]):
        t = _duration(i * dt)
        writer.write_message(
            topic,
            {
                'header': {'stamp': t, 'frame_id': ''},
                'name': list(JOINT_NAMES),
                'position': q[i].tolist(),
                'velocity': qd[i].tolist(),
                'effort': [],
            },
            log_time_ns=1 + int(round(i * dt * 1e9)),
        )
