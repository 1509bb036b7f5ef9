"""The `learner` node: learning episodes over the ROS graph (docs/design.md §9.2, 9.3, 11).

Services: ~/start_episode (StartEpisode), ~/cancel_episode (CancelEpisode),
~/get_status (GetEpisodeStatus). Action: ~/learn (LearnEpisode: the same episode, its progress as
feedback, its result as result, cancel to stop it). Topics: ~/progress (EpisodeProgress, every
update), ~/episode_result (EpisodeResult, latched: transient local, depth 1). The service and the
action share one rule: one episode at a time.

An episode runs in its own thread, so the services answer while it learns. The
learning itself is core.episode.Episode; this node adds the backend that executes
rollouts, the episode folder (core.episode_files) and the messages.
"""

from __future__ import annotations

import json
import sys
import threading
import traceback
from functools import partial
from pathlib import Path

from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.action.server import ServerGoalHandle
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.expand_topic_name import expand_topic_name
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.validate_full_topic_name import validate_full_topic_name

from wam_cell_description import driver_interface as driver
from wam_cell_description.collision import DEFAULT_CLEARANCE
from wam_cell_description.kinematics import ARMS, JOINT_NAMES
from wam_cell_description.request_limits import OneAtATime, RequestRefused, in_range, readable_file, short_string
from wam_cell_description.ros.node_main import run_node, streams_node
from wam_cell_description.ros.parameters import RequestLimits, declare, declare_cell, declare_string_list
from wam_cell_description.trajectory_validation import DEFAULT_LIMIT_MARGIN
from wam_dmp_node.core.files.demo_sources import load_demonstrations, time_scaled
from wam_dmp_node.core.files.episode_files import (
    EpisodeFolder,
    checkpoint_path,
    learned_parameters,
    new_episode_id,
    resume,
)
from wam_dmp_node.core.learning.backend import KinematicBackend
from wam_dmp_node.core.learning.episode import Episode
from wam_dmp_node.core.learning.episode_config import EpisodeConfig, UpdateRecord
from wam_dmp_node.core.learning.tasks import get_task
from wam_dmp_node.ros.backends import BackendError, CollisionScreen, RobotBackend, SimBackend
from wam_dmp_node.ros.conversions import episode_progress_msg, episode_result_msg, refused_result_msg
from wam_learning_msgs.action import LearnEpisode
from wam_learning_msgs.msg import EpisodeProgress, EpisodeResult
from wam_learning_msgs.srv import CancelEpisode, GetEpisodeStatus, StartEpisode

BACKENDS = ('kinematic', 'sim', 'robot')
ARM_JOINTS = len(JOINT_NAMES)
SHUTDOWN_WAIT = 10.0  # s for a running episode to stop and write its files when the node shuts down
LEARNER_LIMITS = {
    'max_updates': (1000, 'policy updates of one episode'),
    'max_rollouts_per_update': (1000, 'rollouts of one policy update'),
    'max_episode_rollouts': (100_000, 'rollouts of one episode (updates x rollouts per update)'),
    'max_batch_values': (10_000_000, 'rollouts per update x samples x learned joints (the memory of one batch)'),
    'max_demonstration_steps': (3000, 'samples of a file demonstration at demo_dt'),
    'max_file_bytes': (64 * 1024 * 1024, 'size of a demonstration or checkpoint file (bytes)'),
    'max_string_length': (4096, 'characters of a task, path, episode id or other text field'),
}
MAX_EPSILON = 10.0  # a REPS KL bound beyond this is no trust region at all
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


class _Running:
    """The episode in progress and what its thread needs."""

    def __init__(self, episode_id: str, episode: Episode, folder: EpisodeFolder, backend_name: str) -> None:
        self.episode_id, self.episode, self.folder, self.backend_name = episode_id, episode, folder, backend_name
        self.demo_time_scale = 1.0
        self.cancel = threading.Event()
        self.thread: threading.Thread | None = None
        self.goal_handle: ServerGoalHandle | None = None  # the LearnEpisode goal it serves, if any
        self.result: EpisodeResult | None = None
        self.finished = threading.Event()  # set once the result is published


class LearnerNode(Node):
    """REPS/WMLPS episodes with coordination-matrix and symmetry reduction on a chosen backend."""

    def __init__(self) -> None:
        super().__init__('learner')
        p = partial(declare, self)
        self.output_dir = Path(p('output_dir', 'episodes', 'folder that receives one subfolder per episode'))
        self.sim_service = p('sim_service', '/sim_bridge/execute_rollouts', 'fast rollout service (sim backend)')
        self.sim_services = declare_string_list(
            self,
            'sim_services',
            None,
            'sim backend: the ExecuteRollouts services to split each batch among (empty: sim_service alone)',
        )
        for name in self.sim_services:
            try:  # a name no client can take fails the start, not the first sim episode
                validate_full_topic_name(
                    expand_topic_name(name, self.get_name(), self.get_namespace()), is_service=True
                )
            except (ValueError, TypeError) as error:
                raise ValueError(f'parameter sim_services: {name!r} is no service name ({error})') from None
        self.sim_discovery = bool(
            p('sim_discovery', False, 'sim backend: also use every other ExecuteRollouts server on the graph')
        )
        self.execute_timeout = p(
            'execute_timeout',
            60.0,
            'seconds (plus 10 per simulated second) a rollout worker not yet measured may take for its share',
            low=1.0,
            high=86400.0,
        )
        self.straggler_factor = p(
            'straggler_factor',
            3.0,
            'a measured worker fails when its share takes this many times its expected time (plus the slack)',
            low=1.0,
            high=1000.0,
        )
        self.straggler_slack = p(
            'straggler_slack', 5.0, "seconds added to a measured worker's deadline", low=0.1, high=86400.0
        )
        self.joint_state_topics = dict(
            zip(
                ARMS,
                declare_string_list(
                    self,
                    'joint_state_topics',
                    list(driver.topics(driver.JOINT_STATES).values()),
                    'JointState topic per arm (left, right): robot backend and MCAP demonstrations',
                ),
            )
        )
        self.trajectory_topics = dict(
            zip(
                ARMS,
                declare_string_list(
                    self,
                    'trajectory_topics',
                    list(driver.topics(driver.JOINT_TRAJECTORY).values()),
                    'JointTrajectory command topic per arm (left, right): robot backend',
                ),
            )
        )
        self.joint_move_services = dict(
            zip(
                ARMS,
                declare_string_list(
                    self,
                    'joint_move_services',
                    None,
                    "robot backend: MoveToJoints service per arm (left, right) for the move to each rollout's "
                    "start (the driver adapter's /<arm>/wam/joint_move); empty: a slow trajectory instead",
                ),
            )
        )
        self.start_move_timeout = p(
            'start_move_timeout',
            60.0,
            "robot backend: longest wait (s) for the joint move to a rollout's start",
            low=1.0,
            high=3600.0,
        )
        self.joint_names = {
            arm: declare_string_list(
                self,
                f'joint_names_{arm}',
                list(JOINT_NAMES),
                f"the driver's names of the {arm} arm's joints, in order wam_j1..wam_j7",
            )
            for arm in ARMS
        }
        self.demo_dt = p('demo_dt', 0.01, 'resampling period (s) of file demonstrations', low=0.001, high=1.0)
        self.time_scaling = p(
            'time_scaling',
            True,
            'sim/robot backends: slow a demonstration faster than '
            'the arm down uniformly before the fit (false: refuse it)',
        )
        self.limit_margin = p(
            'limit_margin',
            DEFAULT_LIMIT_MARGIN,
            'time-scaled demonstrations use at most this fraction of the velocity and acceleration limits',
            low=0.01,
            high=1.0,
        )
        self.dry_run = p('dry_run', False, 'robot backend: validate and log each rollout, send nothing')
        self.start_speed_fraction = p(
            'start_speed_fraction',
            0.2,
            'robot backend: speed of the move to the start pose, fraction of limits',
            low=0.01,
            high=1.0,
        )
        self.settle_time = p(
            'settle_time', 0.3, 'robot backend: recording time after a rollout ends (s)', low=0.0, high=60.0
        )
        self.state_timeout = p(
            'state_timeout',
            1.0,
            'robot backend: silence of joint_states (s) that ends the episode as failed',
            low=0.01,
            high=60.0,
        )
        self.start_tolerance = p(
            'start_tolerance',
            0.05,
            'robot backend: max joint offset (rad) of the first point from the measured pose',
            low=0.0,
            high=1.0,
        )
        self.screen = CollisionScreen(
            self,
            declare_cell(self),
            p(
                'collision_clearance',
                DEFAULT_CLEARANCE,
                'sim and robot backends: a rollout bringing two links (or a link and the table) closer (m) '
                'is not executed',
                low=0.0,
                high=0.5,
            ),
        )
        self.limits = RequestLimits(self, LEARNER_LIMITS)
        self._starting = OneAtATime('start_episode')
        self._lock = threading.Lock()
        self._running: _Running | None = None
        self._status: dict[str, EpisodeProgress] = {}
        self._last_id = ''
        self.streams = streams_node(self)  # the robot backend's 500 Hz joint_states
        group = ReentrantCallbackGroup()  # status and cancel answer while a start is being prepared
        self.progress_pub = self.create_publisher(EpisodeProgress, '~/progress', 10)
        self.result_pub = self.create_publisher(EpisodeResult, '~/episode_result', LATCHED)
        self.create_service(StartEpisode, '~/start_episode', self.start_episode, callback_group=group)
        self.create_service(CancelEpisode, '~/cancel_episode', self.cancel_episode, callback_group=group)
        self.create_service(GetEpisodeStatus, '~/get_status', self.get_status, callback_group=group)
        self.learn_action = ActionServer(
            self,
            LearnEpisode,
            '~/learn',
            execute_callback=self.execute_learn_goal,
            goal_callback=lambda goal: GoalResponse.ACCEPT,  # refused ones are aborted with a reason
            cancel_callback=self.cancel_learn_goal,
            callback_group=group,
        )
        self.get_logger().info(f'learner ready; episodes go to {self.output_dir.resolve()}')

    def destroy_node(self) -> None:
        """Cancel a running episode and give it a bounded time to write its files and result."""
        running = self._running
        if running is not None and running.thread is not None:
            running.cancel.set()
            running.thread.join(timeout=SHUTDOWN_WAIT)
        self.learn_action.destroy()
        super().destroy_node()

    # -- services -----------------------------------------------------------

    def start_episode(self, request: StartEpisode.Request, response: StartEpisode.Response):
        try:
            running = self._start(request)
        except RequestRefused as refusal:
            return self._refuse(response, str(refusal))
        response.accepted = True
        response.episode_id = running.episode_id
        response.message = self._started_message(running)
        return response

    def execute_learn_goal(self, goal_handle: ServerGoalHandle) -> LearnEpisode.Result:
        """Run the goal's episode to its end, its progress as feedback; a refused goal is aborted with the reason."""
        try:
            running = self._start(goal_handle.request, goal_handle)
        except RequestRefused as refusal:
            self.get_logger().warning(f'learn goal refused: {refusal}')
            goal_handle.abort()
            return LearnEpisode.Result(result=refused_result_msg(goal_handle.request.task, str(refusal)))
        # Bounded waits so that a node shutting down is not held by a goal.
        while not running.finished.wait(timeout=0.5):
            if not self.context.ok():
                break
        result = running.result or refused_result_msg(goal_handle.request.task, 'the learner shut down')
        try:
            if result.state == EpisodeProgress.STATE_SUCCEEDED:
                goal_handle.succeed()
            elif result.state == EpisodeProgress.STATE_CANCELLED and goal_handle.is_cancel_requested:
                goal_handle.canceled()
            else:
                goal_handle.abort()
        except Exception:  # noqa: BLE001 - the goal's state could not change (shutting down): still return
            self.get_logger().error(traceback.format_exc())
        return LearnEpisode.Result(result=result)

    def cancel_learn_goal(self, goal_handle: ServerGoalHandle) -> CancelResponse:
        """Cancel the episode of a running goal (it stops within one batch); other goals end on their own."""
        running = self._running
        if running is not None and running.goal_handle is goal_handle:
            running.cancel.set()
            self.get_logger().info(f'cancelling {running.episode_id} (its goal asked to)')
        return CancelResponse.ACCEPT

    def _start(self, request, goal_handle: ServerGoalHandle | None = None) -> _Running:
        """Start an episode (StartEpisode request or LearnEpisode goal); RequestRefused says why not."""
        try:
            with self._starting.claim():
                current = self._running
                if current is not None:
                    raise RequestRefused(f'episode {current.episode_id} is running; cancel it or wait for its result')
                running = self._prepare(request)
                running.goal_handle = goal_handle
                with self._lock:
                    self._running = running
                    self._last_id = running.episode_id
                running.thread = threading.Thread(
                    target=self._run, args=(running,), daemon=True, name=f'episode-{running.episode_id}'
                )
                running.thread.start()
        except RequestRefused:
            raise
        except (ValueError, OSError, KeyError, MemoryError) as error:
            raise RequestRefused(str(error) or type(error).__name__) from None
        except Exception as error:  # noqa: BLE001 - no exception may escape a callback
            self.get_logger().error(traceback.format_exc())
            raise RequestRefused(f'{type(error).__name__}: {error}') from None
        self.get_logger().info(f'episode {running.episode_id} started: {self._started_message(running)}')
        return running

    @staticmethod
    def _started_message(running: _Running) -> str:
        config = running.episode.config
        return (
            f'{config.task}: {config.method}, {config.num_updates} updates x '
            f'{config.rollouts_per_update} rollouts, backend {running.backend_name}, '
            f'seed {config.seed}; folder {running.folder.folder}'
        )

    def cancel_episode(self, request: CancelEpisode.Request, response: CancelEpisode.Response):
        running = self._running
        if len(request.episode_id) > self.limits['max_string_length']:
            response.success, response.message = False, 'episode_id too long (parameter max_string_length)'
        elif running is None:
            response.success, response.message = False, 'no episode is running'
        elif request.episode_id and request.episode_id != running.episode_id:
            response.success = False
            response.message = f'episode {request.episode_id} is not running ({running.episode_id} is)'
        else:
            running.cancel.set()
            response.success = True
            response.message = f'cancelling {running.episode_id}; it stops after the current batch'
        return response

    def get_status(self, request: GetEpisodeStatus.Request, response: GetEpisodeStatus.Response):
        episode_id = request.episode_id or self._last_id
        progress = self._status.get(episode_id)
        if len(episode_id) > self.limits['max_string_length']:
            response.found, response.message = False, 'episode_id too long (parameter max_string_length)'
        elif progress is None:
            response.found = False
            response.message = f'no episode {episode_id!r}' if episode_id else 'no episode yet'
        else:
            response.found, response.progress = True, progress
            response.message = progress.message
        return response

    # -- episode set-up and thread ------------------------------------------

    def _prepare(self, request: StartEpisode.Request) -> _Running:
        """Everything that can be checked before the episode starts; ValueError refuses the start."""
        max_chars = self.limits['max_string_length']
        for name in ('task', 'demo_file', 'algorithm', 'reduction', 'backend', 'regime', 'resume_from'):
            short_string(name, getattr(request, name), max_chars, 'max_string_length')
        backend = request.backend or 'kinematic'
        if backend not in BACKENDS:
            raise ValueError(f'unknown backend {backend!r}; choose one of {", ".join(BACKENDS)}')
        demo_time_scale = 1.0
        if request.resume_from:
            episode, folder_path = resume(self._resume_path(request.resume_from))
            self._check_size(episode.config, episode.model.num_steps)
            episode_id = folder_path.name
            saved = json.loads((folder_path / 'config.json').read_text())
            demo_time_scale = float(saved.get('demo_time_scale', 1.0))
            if episode.done:
                raise ValueError(f'episode {episode_id} already finished its {episode.config.num_updates} updates')
        else:
            if not request.task:
                raise ValueError('no task given')
            in_range('epsilon', request.epsilon, 0.0, MAX_EPSILON)
            config = EpisodeConfig(
                task=request.task,
                algorithm=request.algorithm or 'reps',
                reduction=request.reduction or 'none',
                latent_dims=request.latent_dims,
                num_updates=request.num_updates,
                rollouts_per_update=request.rollouts_per_update,
                epsilon=request.epsilon,
                seed=request.seed,
                regime=request.regime or 'thesis',
            )
            task = get_task(config.task)
            resolved = config.resolve(task)
            self._check_size(resolved, None)
            demos = None
            if request.demo_file:
                path = readable_file(request.demo_file, self.limits['max_file_bytes'], 'max_file_bytes', 'demo_file')
                topics = {arm: self.joint_state_topics[arm] for arm in task.arms}
                demos = load_demonstrations(path, topics, self.demo_dt, self.joint_names)
                for arm, demo in demos.items():
                    self.limits.check('max_demonstration_steps', demo.num_steps, f'{arm} demonstration samples')
                if backend != 'kinematic':
                    demos, demo_time_scale = self._within_limits(demos)
            episode = Episode(config, demonstrations=demos)
            self._check_size(episode.config, episode.model.num_steps)
            episode_id = new_episode_id(config.task, config.seed)
            folder_path = self.output_dir / episode_id
        folder = EpisodeFolder(
            folder_path,
            episode,
            {
                'backend': backend,
                'demo_file': request.demo_file,
                'resume_from': request.resume_from,
                'episode_id': episode_id,
                'demo_time_scale': demo_time_scale,
            },
        )
        running = _Running(episode_id, episode, folder, backend)
        running.demo_time_scale = demo_time_scale
        return running

    def _check_size(self, config: EpisodeConfig, num_steps: int | None) -> None:
        """The episode's updates and rollouts, and (once the model is known) the memory of one batch."""
        self.limits.check('max_updates', config.num_updates, 'num_updates')
        self.limits.check('max_rollouts_per_update', config.rollouts_per_update, 'rollouts_per_update')
        self.limits.check(
            'max_episode_rollouts', config.num_updates * config.rollouts_per_update, 'rollouts of the episode'
        )
        if num_steps is not None:
            values = config.rollouts_per_update * num_steps * ARM_JOINTS * len(ARMS)
            self.limits.check('max_batch_values', values, 'values of one batch of rollouts')

    def _resume_path(self, text: str) -> Path:
        """A checkpoint file, or an episode folder (its checkpoint must be a readable file)."""
        path = Path(text).expanduser()
        target = checkpoint_path(path) if path.is_dir() else path
        readable_file(str(target), self.limits['max_file_bytes'], 'max_file_bytes', 'resume_from')
        return path

    def _within_limits(self, demos):
        """A demonstration faster than the arm is slowed down before the fit, or refused (time_scaling false)."""
        scaled, scale = time_scaled(demos, self.demo_dt, self.limit_margin)
        if scale.factor > 1.0:
            if not self.time_scaling:
                raise ValueError(scale.refusal())
            self.get_logger().info(
                f'demonstration time-scaled by {scale.factor:.3f} before the fit: {scale.describe()}'
            )
        return scaled, scale.factor

    def _backend(self, name: str, dt: float, arms):
        if name == 'sim':
            return SimBackend(
                self,
                self.sim_services or [self.sim_service],
                dt,
                self.execute_timeout,
                self.screen,
                self.sim_discovery,
                self.straggler_factor,
                self.straggler_slack,
            )
        if name == 'robot':
            topics = {
                arm: {'joint_states': self.joint_state_topics[arm], 'joint_trajectory': self.trajectory_topics[arm]}
                for arm in arms
            }
            return RobotBackend(
                self,
                self.streams,
                dt,
                topics,
                self.joint_names,
                self.dry_run,
                self.start_speed_fraction,
                self.settle_time,
                self.state_timeout,
                self.start_tolerance,
                self.screen,
                self.joint_move_services,
                self.start_move_timeout,
            )
        return KinematicBackend()

    def _run(self, running: _Running) -> None:
        episode = running.episode
        backend = self._backend(running.backend_name, episode.model.dt, episode.task.arms)
        state, message = EpisodeProgress.STATE_SUCCEEDED, 'finished'
        try:
            self._publish_progress(running, None, EpisodeProgress.STATE_RUNNING, 'started')
            episode.run(
                backend,
                progress=lambda record: self._after_update(running, record),
                should_stop=running.cancel.is_set,
            )
            if running.cancel.is_set() and not episode.done:
                state, message = EpisodeProgress.STATE_CANCELLED, f'cancelled after {len(episode.records)} updates'
        except BackendError as error:
            if running.cancel.is_set() or not self.context.ok():  # cancelled or shut down mid-batch
                state, message = EpisodeProgress.STATE_CANCELLED, f'stopped during a batch ({error}); checkpoint kept'
            else:
                state, message = EpisodeProgress.STATE_FAILED, f'backend failed: {error}; checkpoint kept'
        except Exception as error:  # noqa: BLE001 - an episode must end with a result, whatever broke
            self.get_logger().error(traceback.format_exc())
            state, message = EpisodeProgress.STATE_FAILED, f'{type(error).__name__}: {error}; checkpoint kept'
        finally:
            backend.close()
        executed = None if isinstance(backend, KinematicBackend) else episode.mean_measured
        self._finish(running, state, message, executed)

    def _after_update(self, running: _Running, record: UpdateRecord) -> None:
        running.folder.after_update()
        note = 'eta at its bound' if record.eta_at_bound else ''
        if record.eta_at_bound:
            self.get_logger().warning(
                f'{running.episode_id} update {record.update}: Eta in its boundary ({record.eta:.4g})'
            )
        self._publish_progress(running, record, EpisodeProgress.STATE_RUNNING, note)

    def _finish(self, running: _Running, state: str, message: str, executed) -> None:
        episode = running.episode
        learned = learned_parameters(episode)
        try:
            summary = running.folder.finish(state, message, learned, executed)
        except Exception as error:  # noqa: BLE001 - report what could not be written, still publish
            self.get_logger().error(traceback.format_exc())
            message = f'{message}; writing the episode files failed: {error}'
            summary = {'rollouts_done': episode.records[-1].rollouts if episode.records else 0}
        last = episode.records[-1] if episode.records else None
        result = episode_result_msg(
            episode,
            running.episode_id,
            state,
            message,
            backend=running.backend_name,
            rollouts_done=int(summary['rollouts_done']),
            demo_time_scale=running.demo_time_scale,
            output_dir=str(running.folder.folder.resolve()),
            learned=learned,
        )
        result.stamp = self.get_clock().now().to_msg()
        with self._lock:  # free before announcing: whoever reads the result may start the next episode
            self._running = None
        try:
            self._publish_progress(running, last, state, message)
        except Exception:  # noqa: BLE001 - the result below must still go out
            self.get_logger().error(traceback.format_exc())
        if self.context.ok():
            self.result_pub.publish(result)
        running.result = result
        running.finished.set()
        self.get_logger().info(
            f'episode {running.episode_id} {state}: {message}; '
            f'reward {result.initial_reward:.5g} -> {result.final_reward:.5g}'
        )

    def _publish_progress(self, running: _Running, record: UpdateRecord | None, state: str, message: str) -> None:
        msg = episode_progress_msg(running.episode, running.episode_id, record, state, message)
        msg.stamp = self.get_clock().now().to_msg()
        self._status[running.episode_id] = msg
        if not self.context.ok():  # shutting down: stop after this update, keep the files
            running.cancel.set()
            return
        self.progress_pub.publish(msg)
        if running.goal_handle is not None:
            running.goal_handle.publish_feedback(LearnEpisode.Feedback(progress=msg))

    def _refuse(self, response: StartEpisode.Response, message: str) -> StartEpisode.Response:
        self.get_logger().warning(f'start_episode refused: {message}')
        response.accepted, response.message = False, message
        return response


def main(args=None) -> int:
    return run_node(LearnerNode, args)


if __name__ == '__main__':
    sys.exit(main())
