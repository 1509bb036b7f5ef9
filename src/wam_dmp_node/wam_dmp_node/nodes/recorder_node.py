"""The ``recorder`` node: records the arms' topics to MCAP in rosbag2's layout (docs/design.md §9.2, 10).

Services: ``/recorder/start`` (wam_learning_msgs/StartRecording) and ``/recorder/stop``
(std_srvs/Trigger, whose message names the file and the message count).  Subscriptions are
raw (serialized CDR goes straight to the file) with reliability and durability adapted to the
publishers found in the graph, as rosbag2 does.  With an arm's joint states a recording also
gets ``/robot_description``, ``/tf_static`` and ``/tf`` computed from them (docs/design.md §10.2),
so a viewer shows both arms move.  SIGINT, SIGTERM and ``stop`` finish a complete file; the file
is flushed chunk by chunk so that SIGKILL loses at most the last ``flush_period`` seconds, and a
file left so is made complete when the recorder next starts on its folder (or by ``wam-recover``).
"""

from __future__ import annotations

import importlib
import sys
import threading
import time
from datetime import datetime
from functools import partial
from pathlib import Path
from typing import Any, Callable, Dict, List, Optional, Tuple

from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSDurabilityPolicy, QoSHistoryPolicy, QoSProfile, QoSReliabilityPolicy
from rclpy.task import Future
from std_srvs.srv import Trigger

from wam_cell_description import driver_interface as driver
from wam_cell_description.kinematics import ARMS
from wam_cell_description.request_limits import OneAtATime, new_file, short_string
from wam_cell_description.ros.conversions import TfEncoder, joint_state_sample
from wam_cell_description.ros.node_main import run_node, take_waiting
from wam_cell_description.ros.parameters import RequestLimits, declare, declare_cell, declare_string_list
from wam_dmp_node.core.files.mcap_recovery import abandoned_recordings, recover_recording
from wam_dmp_node.core.files.mcap_types import canonical_type_name
from wam_dmp_node.core.files.mcap_writer import McapRecordingWriter
from wam_dmp_node.core.files.robot_frames import TOPICS as FRAME_TOPICS
from wam_dmp_node.core.files.robot_frames import RobotFrameWriter, joint_state_arms
from wam_learning_msgs.srv import StartRecording

# 100 Hz of /tf per arm at the cell's 500 Hz: smooth in a viewer, and a fifth of the frames' cost on the
# recorder's one thread, which must keep up with 2 x 500 Hz of joint states on a loaded machine.
TF_DECIMATION = 5
DEFAULT_TOPICS = [driver.topic(arm, name) for arm in ARMS for name in (driver.JOINT_STATES, driver.POSE)]


def message_class(type_name: str) -> Any:
    """Python class of a ``pkg/msg/Type`` message (ValueError if it is not installed)."""
    pkg, _, name = canonical_type_name(type_name).split('/')
    try:
        return getattr(importlib.import_module(f'{pkg}.msg'), name)
    except (ImportError, AttributeError):
        raise ValueError(f'message type {type_name} is not installed') from None


def _duration(value: Duration) -> Dict[str, int]:
    ns = int(value.nanoseconds)
    return {'sec': ns // 1_000_000_000, 'nsec': ns % 1_000_000_000}


# Messages one callback takes beyond its own, so a stop request is never starved.
DRAIN_LIMIT = 500


def qos_to_dict(qos: QoSProfile) -> Dict[str, Any]:
    """A publisher's QoS as the mapping that ``offered_qos_profiles`` stores."""
    return {
        'history': qos.history.short_key,
        'depth': int(qos.depth),
        'reliability': qos.reliability.short_key,
        'durability': qos.durability.short_key,
        'deadline': _duration(qos.deadline),
        'lifespan': _duration(qos.lifespan),
        'liveliness': qos.liveliness.short_key,
        'liveliness_lease_duration': _duration(qos.liveliness_lease_duration),
        'avoid_ros_namespace_conventions': bool(qos.avoid_ros_namespace_conventions),
    }


def adapted_qos(publisher_qos: List[QoSProfile], depth: int) -> QoSProfile:
    """Subscription QoS compatible with every publisher (rosbag2's adapt_request_to_offers)."""
    reliable = all(q.reliability == QoSReliabilityPolicy.RELIABLE for q in publisher_qos)
    latched = all(q.durability == QoSDurabilityPolicy.TRANSIENT_LOCAL for q in publisher_qos)
    return QoSProfile(
        history=QoSHistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=QoSReliabilityPolicy.RELIABLE if reliable else QoSReliabilityPolicy.BEST_EFFORT,
        durability=QoSDurabilityPolicy.TRANSIENT_LOCAL if latched else QoSDurabilityPolicy.VOLATILE,
    )


class RecorderNode(Node):
    """Records topics to MCAP on request."""

    def __init__(self) -> None:
        super().__init__('recorder')
        p = partial(declare, self)
        self.output_dir = Path(
            p('output_dir', 'recordings', 'folder of timestamped recordings (StartRecording with empty path)')
        )
        self.default_topics = declare_string_list(
            self, 'topics', DEFAULT_TOPICS, 'topics recorded when a request names none'
        )
        self.type_wait = float(
            p('type_wait_timeout', 5.0, 'seconds to wait for each topic to have a publisher', low=0.0, high=600.0)
        )
        self.queue_depth = int(
            p('queue_depth', 2500, 'subscription history depth (does not affect QoS matching)', low=1, high=100_000)
        )
        self.flush_period = float(
            p('flush_period', 0.5, 'close the chunk and flush the file at least this often (s)', low=0.01, high=1.0)
        )
        self.chunk_size = int(
            p('chunk_size', 1024 * 1024, 'MCAP chunk size soft limit (bytes)', low=1024, high=64 * 1024 * 1024)
        )
        self.compression = str(p('compression', 'zstd', 'chunk compression: none, zstd or lz4'))
        self.report_period = float(
            p(
                'report_period',
                5.0,
                'log the message counts this often while recording (s); 0 = never',
                low=0.0,
                high=3600.0,
            )
        )
        self.limits = RequestLimits(
            self,
            {
                'max_topics': (64, 'topics of one recording'),
                'max_string_length': (4096, 'characters of the path or of a topic name'),
            },
        )
        self.robot_frames = bool(
            p(
                'robot_frames',
                True,
                "with an arm's joint states, also record /robot_description, /tf_static and /tf computed from them",
            )
        )
        self.tf_decimation = int(
            p(
                'tf_decimation',
                TF_DECIMATION,
                'one /tf message per this many joint-state samples of an arm (1: every sample)',
                low=1,
                high=1000,
            )
        )
        self.cell = declare_cell(self)
        recover = bool(
            p(
                'recover_on_start',
                True,
                'at start-up, make complete (in place) the recordings of output_dir that a killed recorder left',
            )
        )
        autostart = bool(p('autostart', False, 'start recording the default topics at start-up'))

        self._writer: Optional[McapRecordingWriter] = None
        self._recording_subscriptions: List[Any] = []
        self._drains: List[Callable[[], None]] = []  # per recording subscription: write what waits on it
        self._recording_timers: List[Any] = []
        self._use_clock = False
        # Reentrant: while a start waits for its topics' publishers (an awaited pause, the one
        # executor thread free), another request is answered: a second start as busy.
        requests = ReentrantCallbackGroup()
        self._starting = OneAtATime('start')
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_service(StartRecording, '~/start', self._on_start, callback_group=requests)
        self.create_service(Trigger, '~/stop', self._on_stop, callback_group=requests)
        if recover:
            # Its own thread: a big file takes seconds, and the services answer meanwhile.
            threading.Thread(target=self._recover_abandoned, name='recover', daemon=True).start()
        if autostart:
            self._one_shot = self.create_timer(0.0, self._autostart)
        self.get_logger().info(f'recorder ready (output_dir {self.output_dir})')

    def _recover_abandoned(self) -> None:
        """Recover the recordings of output_dir cut short (a writer holding its file is left alone)."""
        try:
            for path in abandoned_recordings(self.output_dir):
                try:
                    self.get_logger().info(f'{path} was cut short: {recover_recording(path)}')
                except (ValueError, OSError) as err:
                    self.get_logger().warning(f'{path} was cut short and could not be recovered: {err}')
        except Exception as err:  # noqa: BLE001 -- recovery must not take the recorder down
            self.get_logger().error(f'recovering {self.output_dir} failed: {err!r}')

    # ------------------------------------------------------------------ services
    def _autostart(self) -> None:
        self.destroy_timer(self._one_shot)
        # A task of the executor, not this timer's callback: the wait for publishers outlives the timer.
        self.executor.create_task(self._record_default_topics())

    async def _record_default_topics(self) -> None:
        try:
            with self._starting.claim():
                path = await self.start_recording('', [])
            self.get_logger().info(f'recording to {path}')
        except ValueError as err:
            self.get_logger().error(f'autostart failed: {err}')
        except Exception as err:  # noqa: BLE001 -- no exception may escape a task of the executor
            self.get_logger().error(f'autostart failed: {err!r}')

    async def _on_start(
        self, request: StartRecording.Request, response: StartRecording.Response
    ) -> StartRecording.Response:
        try:
            with self._starting.claim():
                path = await self.start_recording(request.path, list(request.topics))
        except ValueError as err:
            response.success, response.message = False, str(err)
            self.get_logger().warning(f'start refused: {err}')
        except Exception as err:  # noqa: BLE001 -- no exception may escape a callback
            response.success, response.message = False, f'unexpected error: {err!r}'
            self.get_logger().error(response.message)
        else:
            response.success, response.path = True, str(path)
            response.message = f'recording {len(self._recording_subscriptions)} topics to {path}'
        return response

    def _on_stop(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        try:
            response.message = self.stop_recording()
            response.success = True
        except ValueError as err:
            response.success, response.message = False, str(err)
        except Exception as err:  # noqa: BLE001
            response.success, response.message = False, f'unexpected error: {err!r}'
            self.get_logger().error(response.message)
        return response

    # ------------------------------------------------------------------ recording
    def _resolve_path(self, requested: str) -> Path:
        if requested:
            return Path(requested).expanduser()
        stamp = datetime.now().strftime('%Y%m%d_%H%M%S')
        path = self.output_dir / f'demo_{stamp}.mcap'
        index = 1
        while path.exists():
            path = self.output_dir / f'demo_{stamp}_{index}.mcap'
            index += 1
        return path

    async def _pause(self, seconds: float) -> None:
        """Yield the executor for ``seconds`` of steady time (sim time may stand still)."""
        done = Future()
        timer = self.create_timer(seconds, lambda: done.done() or done.set_result(None), clock=self._steady)
        try:
            await done
        finally:
            self.destroy_timer(timer)

    async def _wait_for_types(self, topics: List[str]) -> Dict[str, Tuple[str, list]]:
        """Topic -> (type, publisher infos), waiting up to ``type_wait_timeout`` for all."""
        deadline = time.monotonic() + self.type_wait
        found: Dict[str, Tuple[str, list]] = {}
        while True:
            for topic in topics:
                if topic in found:
                    continue
                infos = self.get_publishers_info_by_topic(topic)
                if infos:
                    types = {i.topic_type for i in infos}
                    if len(types) > 1:
                        raise ValueError(f'{topic} has publishers of several types: {sorted(types)}')
                    found[topic] = (types.pop(), infos)
            missing = [t for t in topics if t not in found]
            if not missing:
                return found
            if time.monotonic() >= deadline:
                raise ValueError(f'no publisher on {", ".join(missing)} after {self.type_wait:g} s')
            await self._pause(0.05)

    async def start_recording(self, requested_path: str, topics: List[str]) -> Path:
        """Open a new file and subscribe; ValueError when the request cannot be served."""
        if self._writer is not None:
            raise ValueError(f'already recording to {self._writer.path}; stop it first')
        max_chars = self.limits['max_string_length']
        short_string('path', requested_path, max_chars, 'max_string_length')
        topics = topics or self.default_topics
        self.limits.check('max_topics', len(topics), 'topics')
        names = []
        for topic in topics:
            short_string('topic name', topic, max_chars, 'max_string_length')
            if not topic.strip():
                raise ValueError('empty topic name in request')
            try:
                resolved = self.resolve_topic_name(topic.strip())
            except Exception as err:  # noqa: BLE001 -- rclpy raises several name errors
                raise ValueError(f'invalid topic name {topic!r}: {err}') from None
            if resolved not in names:
                names.append(resolved)
        path = new_file(str(self._resolve_path(requested_path)))
        found = await self._wait_for_types(names)
        if self._writer is not None:  # nothing else starts meanwhile (busy), but be explicit
            raise ValueError(f'already recording to {self._writer.path}; stop it first')
        classes = {t: message_class(type_name) for t, (type_name, _) in found.items()}

        writer = McapRecordingWriter(
            path, compression=self.compression, chunk_size=self.chunk_size, flush_period=self.flush_period
        )
        subscriptions = []
        try:
            self._use_clock = self.get_clock().ros_time_is_active
            frames = None
            arms = joint_state_arms(names)
            if self.robot_frames and arms and not set(FRAME_TOPICS) & set(names):
                frames = RobotFrameWriter(writer, self.cell, self.tf_decimation, TfEncoder())
                frames.write_static(self._now_ns())
            for topic in names:
                type_name, infos = found[topic]
                type_hash = str(infos[0].topic_type_hash)
                channel = writer.add_topic(
                    topic,
                    type_name,
                    [qos_to_dict(i.qos_profile) for i in infos],
                    type_hash=None if type_hash == 'INVALID' else type_hash,
                )
                qos = adapted_qos([i.qos_profile for i in infos], self.queue_depth)
                tf_of = None
                if frames is not None and topic in arms and type_name == 'sensor_msgs/msg/JointState':
                    tf_of = partial(self._write_tf, frames, arms[topic])
                callback, attach = self._make_callback(writer, channel, tf_of)
                subscriptions.append(self.create_subscription(classes[topic], topic, callback, qos, raw=True))
                attach(subscriptions[-1])
        except Exception:
            for sub in subscriptions:
                self.destroy_subscription(sub)
            self._drains = []
            writer.close()
            raise
        self._writer = writer
        self._recording_subscriptions = subscriptions
        self._recording_timers = [self.create_timer(min(0.25, self.flush_period / 2.0), self._flush)]
        if self.report_period > 0.0:
            self._recording_timers.append(self.create_timer(self.report_period, self._report))
        self.get_logger().info(f'recording {", ".join(names)} to {path}')
        return path

    def _now_ns(self) -> int:
        """The recording's time base now: the node clock with sim time, else the system clock."""
        return self.get_clock().now().nanoseconds if self._use_clock else time.time_ns()

    def _write_tf(self, frames: RobotFrameWriter, arm: str, data: bytes, log_time: int) -> None:
        """The arm's /tf from one serialized joint state, when a sample is due (one with no pose is skipped)."""
        if not frames.due(arm):
            return
        try:
            names, positions, stamp_ns = joint_state_sample(data)
            frames.write_joint_state(arm, names, positions, stamp_ns, log_time)
        except (ValueError, OverflowError, TypeError) as err:  # e.g. a stamp before 1970: no tf of that sample
            self.get_logger().warning(f'{arm} joint state without /tf: {err}', throttle_duration_sec=5.0)

    def _make_callback(
        self, writer: McapRecordingWriter, channel: int, tf_of: Optional[Callable[[bytes, int], None]] = None
    ):
        """The subscription callback of one channel, and the function that gives it its subscription.

        ``tf_of`` (joint-state channels of a recording with robot frames) adds each sample's /tf.

        Each callback also takes every message already waiting on its subscription: one
        executor cycle per message costs far more than the write, and a recorder that falls
        behind on a loaded machine would lose samples to the history depth.
        """
        subscription = []

        def write(data: bytes, info: Dict[str, Any]) -> None:
            # The middleware's reception time is free of executor latency; with sim time the
            # node clock is the time base a replay must follow.
            if self._use_clock:
                log_time = self.get_clock().now().nanoseconds
            else:
                log_time = info.get('received_timestamp') or time.time_ns()
            writer.write(channel, data, log_time, info.get('source_timestamp') or log_time)
            if tf_of is not None:
                tf_of(data, log_time)

        def drain() -> None:
            """Write the messages waiting on the subscription (at most DRAIN_LIMIT)."""
            take_waiting(subscription[0], write, DRAIN_LIMIT)

        def on_message(data: bytes, info: Dict[str, Any]) -> None:
            try:
                write(data, info)
                drain()
            except ValueError:
                pass  # a message racing with stop after the file was closed

        def attach(sub) -> None:
            subscription.append(sub)
            self._drains.append(drain)

        return on_message, attach

    def _flush(self) -> None:
        if self._writer is not None:
            self._writer.flush_if_due()

    def _report(self) -> None:
        if self._writer is not None:
            counts = ', '.join(f'{t} {n}' for t, n in self._writer.topic_counts.items())
            self.get_logger().info(f'{self._writer.path}: {self._writer.message_count} messages ({counts})')

    def stop_recording(self) -> str:
        """Unsubscribe and finish the file; return a message naming it and the count."""
        if self._writer is None:
            raise ValueError('not recording')
        # What arrived before the stop is recorded: the messages still waiting in the queues too.
        for drain in self._drains:
            drain()
        self._drains = []
        for sub in self._recording_subscriptions:
            self.destroy_subscription(sub)
        for timer in self._recording_timers:
            self.destroy_timer(timer)
        self._recording_subscriptions, self._recording_timers = [], []
        writer, self._writer = self._writer, None
        counts = writer.close()
        total = sum(counts.values())
        detail = ', '.join(f'{t} {n}' for t, n in counts.items())
        message = f'wrote {total} messages to {writer.path} ({detail})'
        self.get_logger().info(message)
        return message

    def destroy_node(self) -> None:
        if self._writer is not None:
            try:
                self.stop_recording()
            except Exception as err:  # noqa: BLE001 -- finish the file whatever happens
                self.get_logger().error(f'finishing the recording failed: {err!r}')
                if self._writer is not None:
                    self._writer.close()
        super().destroy_node()


def main(args: Optional[List[str]] = None) -> int:
    # One thread: the raw callbacks only append bytes, and a single thread keeps up best.
    return run_node(RecorderNode, args, make_executor=SingleThreadedExecutor)


if __name__ == '__main__':
    sys.exit(main())
