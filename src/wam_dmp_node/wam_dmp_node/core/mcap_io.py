"""MCAP recording and reading in rosbag2's layout (SPEC 10), free of rclpy.

Files written here follow what rosbag2's MCAP storage plugin writes (profile ``ros2``, one
``ros2msg`` schema per type named ``pkg/msg/Type``, ``cdr`` channels carrying
``offered_qos_profiles`` and ``topic_type_hash`` metadata, a ``rosbag2`` metadata record and a
Statistics record), with chunk CRCs on and chunks closed at least every ``flush_period`` seconds
so that a writer killed with SIGKILL loses at most the chunk it was building.  The reader falls
back to a linear scan when the summary or footer is missing and keeps every complete chunk.
"""

from __future__ import annotations

import json
import os
import re
import struct
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Dict, Iterator, List, Mapping, Optional, Sequence, Tuple

import numpy as np
import yaml
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Channel, Chunk, Message, Schema
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap.well_known import MessageEncoding, Profile, SchemaEncoding
from mcap.writer import LIBRARY_IDENTIFIER, CompressionType, Writer
from mcap_ros2._dynamic import serialize_dynamic
from mcap_ros2.decoder import DecoderFactory

DELIMITER = '=' * 80
ROS_DISTRO = 'jazzy'
ROSBAG2_METADATA_VERSION = 9
DEFAULT_FLUSH_PERIOD = 0.5
DEFAULT_CHUNK_SIZE = 1024 * 1024
JOINT_STATE_TYPE = 'sensor_msgs/msg/JointState'

PRIMITIVE_TYPES = frozenset({
    'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16',
    'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring',
})

# rmw's "infinite" duration as the middleware reports it (RMW_DURATION_INFINITE).
INFINITE_DURATION = {'sec': 9223372036, 'nsec': 854775807}

DEFAULT_QOS_PROFILE: Dict[str, Any] = {
    'history': 'keep_last',
    'depth': 10,
    'reliability': 'reliable',
    'durability': 'volatile',
    'deadline': dict(INFINITE_DURATION),
    'lifespan': dict(INFINITE_DURATION),
    'liveliness': 'automatic',
    'liveliness_lease_duration': dict(INFINITE_DURATION),
    'avoid_ros_namespace_conventions': False,
}

_COMPRESSION = {
    'none': CompressionType.NONE,
    '': CompressionType.NONE,
    'zstd': CompressionType.ZSTD,
    'lz4': CompressionType.LZ4,
}

_TYPE_RE = re.compile(r'^([A-Za-z][A-Za-z0-9_]*)/(?:(msg)/)?([A-Za-z][A-Za-z0-9_]*)$')


# --------------------------------------------------------------------------- types and texts

def canonical_type_name(type_name: str) -> str:
    """Return ``pkg/msg/Type`` for ``pkg/Type`` or ``pkg/msg/Type`` (rosbag2's schema name)."""
    match = _TYPE_RE.match(type_name.strip())
    if not match:
        raise ValueError(f'not a ROS 2 message type name: {type_name!r} '
                         "(expected 'pkg/msg/Type')")
    return f'{match.group(1)}/msg/{match.group(3)}'


def ament_prefixes(prefixes: Optional[Sequence[os.PathLike | str]] = None) -> List[Path]:
    """Install prefixes searched for ``share/<pkg>/msg``: AMENT_PREFIX_PATH, then sys.prefix.

    The PyPI ROS wheels install into the virtual environment, which is itself an ament prefix
    (SPEC 2.1), so sys.prefix is searched last.
    """
    if prefixes is not None:
        return [Path(p) for p in prefixes]
    found = [Path(p) for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    found.append(Path(sys.prefix))
    return found


def find_interface_file(type_name: str, suffix: str = '.msg',
                        prefixes: Optional[Sequence[os.PathLike | str]] = None) -> Path:
    """Locate ``share/<pkg>/msg/<Type><suffix>`` for a message type on the install prefixes."""
    pkg, _, name = canonical_type_name(type_name).split('/')
    searched = ament_prefixes(prefixes)
    for prefix in searched:
        candidate = prefix / 'share' / pkg / 'msg' / f'{name}{suffix}'
        if candidate.is_file():
            return candidate
    raise ValueError(f'no definition file for {type_name} ({name}{suffix}) under share/{pkg}/msg '
                     f'of {", ".join(str(p) for p in searched)}')


def _dependencies(package: str, text: str) -> List[str]:
    """Non-primitive field types of a .msg text as ``pkg/Type``, sorted (rosbag2's std::set)."""
    deps = set()
    for raw_line in text.splitlines():
        line = raw_line.split('#', 1)[0].strip()
        if not line:
            continue
        field_type = line.split()[0]
        base = re.split(r'[\[<]', field_type, maxsplit=1)[0]
        if base in PRIMITIVE_TYPES:
            continue
        if '/' in base:
            parts = base.split('/')
            deps.add(f'{parts[0]}/{parts[-1]}')
        else:
            deps.add(f'{package}/{base}')
    return sorted(deps)


def message_definition(type_name: str,
                       prefixes: Optional[Sequence[os.PathLike | str]] = None) -> str:
    """Full ``ros2msg`` definition text as rosbag2 builds it (SPEC 10).

    The type's .msg text comes first; every dependency follows once, depth first in sorted
    order, after a newline, a line of 80 ``=`` and a ``MSG: pkg/Type`` line.
    """
    seen = set()

    def expand(name: str) -> str:
        pkg = name.split('/')[0]
        text = find_interface_file(name, '.msg', prefixes).read_text()
        out = text
        for dep in _dependencies(pkg, text):
            if dep not in seen:
                seen.add(dep)
                out += f'\n{DELIMITER}\nMSG: {dep}\n' + expand(dep)
        return out

    return expand(canonical_type_name(type_name))


def type_description_hash(type_name: str,
                          prefixes: Optional[Sequence[os.PathLike | str]] = None) -> str:
    """RIHS01 type hash of a message type from its installed ``.json`` description, or ''."""
    canonical = canonical_type_name(type_name)
    try:
        path = find_interface_file(canonical, '.json', prefixes)
    except ValueError:
        return ''
    for entry in json.loads(path.read_text()).get('type_hashes', []):
        if entry.get('type_name') == canonical:
            return str(entry.get('hash_string', ''))
    return ''


# --------------------------------------------------------------------------- QoS metadata

def qos_profiles_yaml(profiles: Sequence[Mapping[str, Any]]) -> str:
    """Serialize QoS profiles as rosbag2 (metadata version 9) writes ``offered_qos_profiles``.

    Each profile is a mapping with the keys of ``DEFAULT_QOS_PROFILE``; missing keys take the
    default, durations are ``{'sec', 'nsec'}`` mappings.
    """
    out = []
    for profile in profiles:
        unknown = set(profile) - set(DEFAULT_QOS_PROFILE)
        if unknown:
            raise ValueError(f'unknown QoS policy keys: {sorted(unknown)}')
        merged = {**DEFAULT_QOS_PROFILE, **profile}
        for key in ('deadline', 'lifespan', 'liveliness_lease_duration'):
            merged[key] = {'sec': int(merged[key]['sec']), 'nsec': int(merged[key]['nsec'])}
        merged['depth'] = int(merged['depth'])
        merged['avoid_ros_namespace_conventions'] = bool(
            merged['avoid_ros_namespace_conventions'])
        out.append(merged)
    return yaml.safe_dump(out, sort_keys=False, default_flow_style=False) if out else ''


def parse_qos_profiles(text: str) -> List[Dict[str, Any]]:
    """Inverse of ``qos_profiles_yaml``; an empty string gives no profiles."""
    if not text.strip():
        return []
    data = yaml.safe_load(text)
    if not isinstance(data, list):
        raise ValueError('offered_qos_profiles is not a YAML sequence')
    return [{**DEFAULT_QOS_PROFILE, **entry} for entry in data]


# --------------------------------------------------------------------------- writer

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
    """Append-only MCAP writer in rosbag2's layout with time-based chunk flushing (SPEC 10).

    ``write`` takes already-serialized CDR bytes (what a raw rclpy subscription delivers), so
    recording never deserializes; ``write_message`` CDR-encodes a mapping or object for
    ROS-free producers.  Thread-safe.  Refuses to overwrite an existing file.
    """

    def __init__(self, path: os.PathLike | str, *, compression: str = 'zstd',
                 chunk_size: int = DEFAULT_CHUNK_SIZE,
                 flush_period: float = DEFAULT_FLUSH_PERIOD,
                 prefixes: Optional[Sequence[os.PathLike | str]] = None,
                 clock: Callable[[], float] = time.monotonic) -> None:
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
        except FileExistsError:
            raise ValueError(f'{self.path} already exists; refusing to overwrite') from None
        except OSError as err:
            raise ValueError(f'cannot write {self.path}: {err.strerror or err}') from None
        self._compression = compression
        self._prefixes = prefixes
        self._clock = clock
        self._flush_period = float(flush_period)
        self._lock = threading.Lock()
        self._writer = Writer(self._file, chunk_size=chunk_size,
                              compression=_COMPRESSION[compression], enable_crcs=True)
        self._writer.start(profile=Profile.ROS2,
                           library=f'wam_dmp_node.mcap_io; {LIBRARY_IDENTIFIER}')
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
    def add_topic(self, topic: str, type_name: str,
                  qos_profiles: Sequence[Mapping[str, Any]] = (),
                  definition: Optional[str] = None, type_hash: Optional[str] = None) -> int:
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
                text = definition if definition is not None else message_definition(
                    canonical, self._prefixes)
                schema_id = self._writer.register_schema(
                    canonical, SchemaEncoding.ROS2, text.encode())
                self._schemas[canonical] = (schema_id, text)
            schema_id, text = self._schemas[canonical]
            if type_hash is None:
                type_hash = type_description_hash(canonical, self._prefixes)
            metadata = {'offered_qos_profiles': qos_yaml, 'topic_type_hash': type_hash}
            channel_id = self._writer.register_channel(
                topic, MessageEncoding.CDR, schema_id, metadata=metadata)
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
    def write(self, channel_id: int, data: bytes, log_time_ns: int,
              publish_time_ns: Optional[int] = None) -> None:
        """Append one serialized CDR message; close the chunk if ``flush_period`` has elapsed."""
        with self._lock:
            self._check_open()
            entry = self._by_channel.get(channel_id)
            if entry is None:
                raise ValueError(f'unknown channel id {channel_id}')
            log_time_ns = int(log_time_ns)
            self._writer.add_message(
                channel_id, log_time=log_time_ns, data=bytes(data),
                publish_time=log_time_ns if publish_time_ns is None else int(publish_time_ns))
            entry.count += 1
            self._start_ns = log_time_ns if self._start_ns is None else min(
                self._start_ns, log_time_ns)
            self._end_ns = max(self._end_ns, log_time_ns)
            self._flush_locked(force=False)

    def write_message(self, topic: str, message: Any, log_time_ns: int,
                      publish_time_ns: Optional[int] = None) -> None:
        """CDR-encode ``message`` (mapping or object with the type's fields) and append it."""
        entry = self._topics.get(topic)
        if entry is None:
            raise ValueError(f'topic {topic} is not registered')
        if entry.encoder is None:
            encoders = serialize_dynamic(entry.type_name, entry.definition)
            entry.encoder = encoders[entry.type_name]
        self.write(entry.channel_id, entry.encoder(message), log_time_ns, publish_time_ns)

    def flush_if_due(self) -> bool:
        """Close the open chunk and flush the file if ``flush_period`` has elapsed (call
        periodically so a quiet stream is not held in memory)."""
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
                    self._writer.add_metadata(
                        'rosbag2', {'serialized_metadata': self._bag_metadata()})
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
        topics = [{
            'topic_metadata': {
                'name': t.name, 'type': t.type_name, 'serialization_format': 'cdr',
                'offered_qos_profiles': t.qos_yaml, 'type_description_hash': t.type_hash},
            'message_count': t.count} for t in self._topics.values()]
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
            'files': [{'path': self.path.name,
                       'starting_time': {'nanoseconds_since_epoch': start},
                       'duration': {'nanoseconds': duration},
                       'message_count': count}],
            'custom_data': {},
            'ros_distro': ROS_DISTRO,
        }
        return yaml.safe_dump(meta, sort_keys=False)


# --------------------------------------------------------------------------- reader

@dataclass(frozen=True)
class ChannelInfo:
    """One recorded topic."""

    topic: str
    type_name: str
    message_encoding: str
    schema_encoding: str
    definition: str
    metadata: Mapping[str, str]

    @property
    def qos_profiles(self) -> List[Dict[str, Any]]:
        """The publishers' QoS profiles recorded in ``offered_qos_profiles``."""
        return parse_qos_profiles(self.metadata.get('offered_qos_profiles', ''))


@dataclass
class RecordedMessage:
    """A message with its timing; ``message`` is the decoded object when decoding was asked."""

    topic: str
    type_name: str
    log_time: int
    publish_time: int
    data: bytes
    message: Any = None


@dataclass
class RecordingInfo:
    """What a file holds; ``complete`` is False when it was read by recovery (no summary)."""

    path: Path
    complete: bool
    profile: str
    channels: Dict[str, ChannelInfo] = field(default_factory=dict)
    message_counts: Dict[str, int] = field(default_factory=dict)
    start_time: int = 0
    end_time: int = 0

    @property
    def message_count(self) -> int:
        return sum(self.message_counts.values())


def _channel_info(channel: Channel, schema: Optional[Schema]) -> ChannelInfo:
    return ChannelInfo(
        topic=channel.topic,
        type_name=schema.name if schema else '',
        message_encoding=channel.message_encoding,
        schema_encoding=schema.encoding if schema else '',
        definition=schema.data.decode() if schema else '',
        metadata=dict(channel.metadata))


def _has_summary(path: Path) -> bool:
    """True when the footer and summary are intact (the indexed path can be used)."""
    try:
        with open(path, 'rb') as f:
            summary = make_reader(f).get_summary()
    except (McapError, struct.error, ValueError, EOFError, OSError):
        return False
    return summary is not None


_SCAN_ERRORS = (McapError, struct.error, ValueError, EOFError, IndexError, MemoryError)


def _scan(path: Path) -> Iterator[Tuple[Dict[int, Schema], Dict[int, Channel], Message]]:
    """Linear scan yielding every message of every intact chunk (and unchunked messages).

    A truncated tail ends the scan; a chunk whose CRC does not match is skipped.
    """
    schemas: Dict[int, Schema] = {}
    channels: Dict[int, Channel] = {}

    def records_of(records):
        for record in records:
            if isinstance(record, Schema):
                schemas[record.id] = record
            elif isinstance(record, Channel):
                channels[record.id] = record
            elif isinstance(record, Message):
                yield record

    with open(path, 'rb') as f:
        stream = StreamReader(f, emit_chunks=True, record_size_limit=1 << 30).records
        while True:
            try:
                record = next(stream)
            except StopIteration:
                return
            except _SCAN_ERRORS:
                return
            if isinstance(record, Chunk):
                try:
                    inner = breakup_chunk(record, validate_crc=True)
                except _SCAN_ERRORS:
                    continue
                for message in records_of(inner):
                    yield schemas, channels, message
            else:
                for message in records_of([record]):
                    yield schemas, channels, message


def _iter_raw(path: Path) -> Iterator[Tuple[Optional[Schema], Channel, Message]]:
    if _has_summary(path):
        with open(path, 'rb') as f:
            for schema, channel, message in make_reader(f).iter_messages(log_time_order=True):
                yield schema, channel, message
        return
    for schemas, channels, message in _scan(path):
        channel = channels.get(message.channel_id)
        if channel is None:
            continue
        yield schemas.get(channel.schema_id), channel, message


def read_messages(path: os.PathLike | str, topics: Optional[Sequence[str]] = None,
                  decode: bool = True) -> Iterator[RecordedMessage]:
    """Messages of an MCAP file, decoded with mcap_ros2 unless ``decode`` is False.

    Complete files are read through their index in log-time order; a file cut short (no
    footer or summary) is read by a linear scan that recovers every complete chunk (SPEC 10).
    """
    path = Path(path)
    if not path.is_file():
        raise ValueError(f'no such MCAP file: {path}')
    wanted = set(topics) if topics is not None else None
    factory = DecoderFactory()
    decoders: Dict[int, Optional[Callable[[bytes], Any]]] = {}
    for schema, channel, message in _iter_raw(path):
        if wanted is not None and channel.topic not in wanted:
            continue
        decoded = None
        if decode:
            key = schema.id if schema else 0
            if key not in decoders:
                decoders[key] = factory.decoder_for(channel.message_encoding, schema)
            decoder = decoders[key]
            if decoder is None:
                raise ValueError(f'cannot decode {channel.topic}: encoding '
                                 f'{channel.message_encoding!r}, schema '
                                 f'{schema.encoding if schema else None!r}')
            decoded = decoder(message.data)
        yield RecordedMessage(channel.topic, schema.name if schema else '', message.log_time,
                              message.publish_time, message.data, decoded)


def read_info(path: os.PathLike | str) -> RecordingInfo:
    """Channels, per-topic counts and time range; from the summary or, if cut short, a scan."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f'no such MCAP file: {path}')
    with open(path, 'rb') as f:
        try:
            profile = make_reader(f).get_header().profile
        except _SCAN_ERRORS as err:
            raise ValueError(f'{path} is not an MCAP file: {err}') from None
    if _has_summary(path):
        with open(path, 'rb') as f:
            summary = make_reader(f).get_summary()
        assert summary is not None
        info = RecordingInfo(path, True, profile)
        for channel in summary.channels.values():
            info.channels[channel.topic] = _channel_info(
                channel, summary.schemas.get(channel.schema_id))
        stats = summary.statistics
        if stats is not None:
            for cid, count in stats.channel_message_counts.items():
                info.message_counts[summary.channels[cid].topic] = count
            info.start_time, info.end_time = stats.message_start_time, stats.message_end_time
        return info
    info = RecordingInfo(path, False, profile)
    times = []
    for schemas, channels, message in _scan(path):
        channel = channels.get(message.channel_id)
        if channel is None:
            continue
        if channel.topic not in info.channels:
            info.channels[channel.topic] = _channel_info(channel, schemas.get(channel.schema_id))
        info.message_counts[channel.topic] = info.message_counts.get(channel.topic, 0) + 1
        times.append(message.log_time)
    if times:
        info.start_time, info.end_time = min(times), max(times)
    return info


# --------------------------------------------------------------------------- demonstrations

def _stamp_ns(stamp: Any) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def load_joint_state_demo(path: os.PathLike | str, topic: str) -> Tuple[
        np.ndarray, np.ndarray, Optional[np.ndarray], Optional[np.ndarray], List[str]]:
    """Read a JointState demonstration from an MCAP file (SPEC 4.1 demonstration matrix).

    Returns ``(t, positions, velocities, efforts, names)``: ``t`` (N,) seconds from the first
    sample, taken from the header stamps when they are all set and non-decreasing, otherwise
    from the log times; ``positions`` (N, n); ``velocities`` and ``efforts`` (N, n) or None
    when the messages carry none; columns ordered as ``names`` of the first message.
    """
    stamps, logs, pos, vel, eff = [], [], [], [], []
    names: List[str] = []
    for rec in read_messages(path, topics=[topic]):
        if canonical_type_name(rec.type_name) != JOINT_STATE_TYPE:
            raise ValueError(f'{topic} in {path} is {rec.type_name}, not {JOINT_STATE_TYPE}')
        msg = rec.message
        msg_names = list(msg.name)
        if not names:
            if not msg_names or len(set(msg_names)) != len(msg_names):
                raise ValueError(f'{topic}: joint names empty or repeated: {msg_names}')
            names = msg_names
        if sorted(msg_names) != sorted(names):
            raise ValueError(f'{topic}: joint names changed from {names} to {msg_names}')
        order = [msg_names.index(n) for n in names]
        p = np.asarray(msg.position, dtype=float)
        if p.shape != (len(names),):
            raise ValueError(f'{topic}: {len(p)} positions for {len(names)} joints')
        pos.append(p[order])
        v = np.asarray(msg.velocity, dtype=float)
        e = np.asarray(msg.effort, dtype=float)
        vel.append(v[order] if v.shape == (len(names),) else None)
        eff.append(e[order] if e.shape == (len(names),) else None)
        stamps.append(_stamp_ns(msg.header.stamp))
        logs.append(rec.log_time)
    if not pos:
        raise ValueError(f'no messages on {topic} in {path}')
    stamps_a = np.asarray(stamps, dtype=np.int64)
    logs_a = np.asarray(logs, dtype=np.int64)
    use_stamps = bool(np.all(stamps_a > 0) and np.all(np.diff(stamps_a) >= 0))
    t_ns = stamps_a if use_stamps else logs_a
    t = (t_ns - t_ns[0]).astype(float) * 1e-9
    velocities = None if any(v is None for v in vel) else np.vstack(vel)
    efforts = None if any(e is None for e in eff) else np.vstack(eff)
    return t, np.vstack(pos), velocities, efforts, names
