"""MCAP recording in rosbag2's layout (docs/design.md §10), free of rclpy.

Files written here follow what rosbag2's MCAP storage plugin writes (profile ``ros2``, one
``ros2msg`` schema per type named ``pkg/msg/Type``, ``cdr`` channels carrying
``offered_qos_profiles`` and ``topic_type_hash`` metadata, a ``rosbag2`` metadata record and a
Statistics record), with chunk CRCs on and chunks closed at least every ``flush_period`` seconds
so that a writer killed with SIGKILL loses at most the chunk it was building; such a file is made
complete again by :mod:`wam_dmp_node.core.files.mcap_recovery`. A writer holds an exclusive lock on
its file until it closes it.
"""

from __future__ import annotations

import fcntl
import os
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Dict, Mapping, Optional, Sequence, Tuple

import yaml
from mcap.well_known import MessageEncoding, Profile, SchemaEncoding
from mcap.writer import LIBRARY_IDENTIFIER, CompressionType, Writer
from mcap_ros2._dynamic import serialize_dynamic

from wam_dmp_node.core.files.mcap_qos import qos_profiles_yaml
from wam_dmp_node.core.files.mcap_types import (
    ROS_DISTRO,
    canonical_type_name,
    message_definition,
    type_description_hash,
)

ROSBAG2_METADATA_VERSION = 9

DEFAULT_FLUSH_PERIOD = 0.5

DEFAULT_CHUNK_SIZE = 1024 * 1024

_COMPRESSION = {
    'none': CompressionType.NONE,
    '': CompressionType.NONE,
    'zstd': CompressionType.ZSTD,
    'lz4': CompressionType.LZ4,
}


@dataclass
class _Topic:
    channel_id: int
    name: str
    type_name: str
    qos_yaml: str
    type_hash: str
    encoder: Optional[Callable[[Any], bytes]] = None
    definition: str = ''
    count: int = 0


class McapRecordingWriter:
    """Append-only MCAP writer in rosbag2's layout with time-based chunk flushing (docs/design.md §10).

    ``write`` takes already-serialized CDR bytes (what a raw rclpy subscription delivers), so
    recording never deserializes; ``write_message`` CDR-encodes a mapping or object for
    ROS-free producers.  Thread-safe.  Refuses to overwrite an existing file.
    """

    def __init__(
        self,
        path: os.PathLike | str,
        *,
        compression: str = 'zstd',
        chunk_size: int = DEFAULT_CHUNK_SIZE,
        flush_period: float = DEFAULT_FLUSH_PERIOD,
        prefixes: Optional[Sequence[os.PathLike | str]] = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        if compression not in _COMPRESSION:
            raise ValueError(f'compression must be one of none, zstd, lz4, not {compression!r}')
        if not flush_period > 0.0:
            raise ValueError(f'flush_period must be positive, got {flush_period}')
        if chunk_size <= 0:
            raise ValueError(f'chunk_size must be positive, got {chunk_size}')
        self.path = Path(path)
        if self.path.exists():
            raise ValueError(f'{self.path} already exists; refusing to overwrite')
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._file = open(self.path, 'xb')
            # Held until close: recovery (mcap_recovery) leaves a file that a writer holds alone.
            fcntl.flock(self._file, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except FileExistsError:
            raise ValueError(f'{self.path} already exists; refusing to overwrite') from None
        except OSError as err:
            raise ValueError(f'cannot write {self.path}: {err.strerror or err}') from None
        self._compression = compression
        self._prefixes = prefixes
        self._clock = clock
        self._flush_period = float(flush_period)
        self._lock = threading.Lock()
        self._writer = Writer(
            self._file, chunk_size=chunk_size, compression=_COMPRESSION[compression], enable_crcs=True
        )
        self._writer.start(profile=Profile.ROS2, library=f'wam_dmp_node; {LIBRARY_IDENTIFIER}')
        self._schemas: Dict[str, Tuple[int, str]] = {}
        self._topics: Dict[str, _Topic] = {}
        self._by_channel: Dict[int, _Topic] = {}
        self._start_ns: Optional[int] = None
        self._end_ns = 0
        self._closed = False
        # rosbag2 writes its metadata record on open and on close; the first copy tells a
        # reader of a file cut short which metadata version the QoS strings follow.
        self._writer.add_metadata('rosbag2', {'serialized_metadata': self._bag_metadata()})
        self._file.flush()
        self._last_flush = self._clock()

    # -- properties
    @property
    def message_count(self) -> int:
        """Messages written so far."""
        return sum(t.count for t in self._topics.values())

    @property
    def topic_counts(self) -> Dict[str, int]:
        """Messages written so far per topic."""
        return {name: t.count for name, t in self._topics.items()}

    @property
    def closed(self) -> bool:
        return self._closed

    # -- registration
    def add_topic(
        self,
        topic: str,
        type_name: str,
        qos_profiles: Sequence[Mapping[str, Any]] = (),
        definition: Optional[str] = None,
        type_hash: Optional[str] = None,
    ) -> int:
        """Register a topic (schema once per type, one channel per topic); return its channel id.

        ``definition`` defaults to the text built from the installed .msg files and
        ``type_hash`` to the hash in the installed .json description.
        """
        if not topic.startswith('/'):
            raise ValueError(f'topic names must be absolute, got {topic!r}')
        canonical = canonical_type_name(type_name)
        qos_yaml = qos_profiles_yaml(qos_profiles)
        with self._lock:
            self._check_open()
            if topic in self._topics:
                raise ValueError(f'topic {topic} is already registered')
            if canonical not in self._schemas:
                text = definition if definition is not None else message_definition(canonical, self._prefixes)
                schema_id = self._writer.register_schema(canonical, SchemaEncoding.ROS2, text.encode())
                self._schemas[canonical] = (schema_id, text)
            schema_id, text = self._schemas[canonical]
            if type_hash is None:
                type_hash = type_description_hash(canonical, self._prefixes)
            metadata = {'offered_qos_profiles': qos_yaml, 'topic_type_hash': type_hash}
            channel_id = self._writer.register_channel(topic, MessageEncoding.CDR, schema_id, metadata=metadata)
            entry = _Topic(channel_id, topic, canonical, qos_yaml, type_hash, definition=text)
            self._topics[topic] = entry
            self._by_channel[channel_id] = entry
            return channel_id

    def channel_id(self, topic: str) -> int:
        """Channel id of a registered topic."""
        try:
            return self._topics[topic].channel_id
        except KeyError:
            raise ValueError(f'topic {topic} is not registered') from None

    # -- writing
    def write(self, channel_id: int, data: bytes, log_time_ns: int, publish_time_ns: Optional[int] = None) -> None:
        """Append one serialized CDR message; close the chunk if ``flush_period`` has elapsed."""
        with self._lock:
            self._check_open()
            entry = self._by_channel.get(channel_id)
            if entry is None:
                raise ValueError(f'unknown channel id {channel_id}')
            log_time_ns = int(log_time_ns)
            self._writer.add_message(
                channel_id,
                log_time=log_time_ns,
                data=bytes(data),
                publish_time=log_time_ns if publish_time_ns is None else int(publish_time_ns),
            )
            entry.count += 1
            self._start_ns = log_time_ns if self._start_ns is None else min(self._start_ns, log_time_ns)
            self._end_ns = max(self._end_ns, log_time_ns)
            self._flush_locked(force=False)

    def write_message(self, topic: str, message: Any, log_time_ns: int, publish_time_ns: Optional[int] = None) -> None:
        """CDR-encode ``message`` (mapping or object with the type's fields) and append it."""
        entry = self._topics.get(topic)
        if entry is None:
            raise ValueError(f'topic {topic} is not registered')
        if entry.encoder is None:
            encoders = serialize_dynamic(entry.type_name, entry.definition)
            entry.encoder = encoders[entry.type_name]
        self.write(entry.channel_id, entry.encoder(message), log_time_ns, publish_time_ns)

    def flush_if_due(self) -> bool:
        """Close the open chunk and flush the file if ``flush_period`` has elapsed.

        Call it periodically, so that a quiet stream is not held in memory.
        """
        with self._lock:
            if self._closed:
                return False
            return self._flush_locked(force=False)

    def flush(self) -> None:
        """Close the open chunk and flush the file now."""
        with self._lock:
            self._check_open()
            self._flush_locked(force=True)

    def close(self) -> Dict[str, int]:
        """Write summary, statistics and footer; return the per-topic message counts."""
        with self._lock:
            if not self._closed:
                self._closed = True
                try:
                    self._writer.add_metadata('rosbag2', {'serialized_metadata': self._bag_metadata()})
                    self._writer.finish()
                    self._file.flush()
                    os.fsync(self._file.fileno())
                finally:
                    self._file.close()
        return self.topic_counts

    def __enter__(self) -> 'McapRecordingWriter':
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- internals
    def _check_open(self) -> None:
        if self._closed:
            raise ValueError(f'{self.path} is closed')

    def _flush_locked(self, force: bool) -> bool:
        now = self._clock()
        if not force and now - self._last_flush < self._flush_period:
            return False
        self._writer.flush()
        self._last_flush = now
        return True

    def _bag_metadata(self) -> str:
        """YAML of rosbag2's BagMetadata (version 9) for the ``rosbag2`` metadata record."""
        start = self._start_ns or 0
        duration = self._end_ns - start if self._start_ns is not None else 0
        topics = [
            {
                'topic_metadata': {
                    'name': t.name,
                    'type': t.type_name,
                    'serialization_format': 'cdr',
                    'offered_qos_profiles': t.qos_yaml,
                    'type_description_hash': t.type_hash,
                },
                'message_count': t.count,
            }
            for t in self._topics.values()
        ]
        count = sum(t.count for t in self._topics.values())
        meta = {
            'version': ROSBAG2_METADATA_VERSION,
            'storage_identifier': 'mcap',
            'duration': {'nanoseconds': duration},
            'starting_time': {'nanoseconds_since_epoch': start},
            'message_count': count,
            'topics_with_message_count': topics,
            'compression_format': '',
            'compression_mode': '',
            'relative_file_paths': [self.path.name],
            'files': [
                {
                    'path': self.path.name,
                    'starting_time': {'nanoseconds_since_epoch': start},
                    'duration': {'nanoseconds': duration},
                    'message_count': count,
                }
            ],
            'custom_data': {},
            'ros_distro': ROS_DISTRO,
        }
        return yaml.safe_dump(meta, sort_keys=False)
