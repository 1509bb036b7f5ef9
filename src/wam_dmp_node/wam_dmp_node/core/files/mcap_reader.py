"""Reading recordings (docs/design.md §10.1): messages decoded, summary or not.

The reader falls back to a linear scan when the summary or footer is missing and keeps every
complete chunk, so a file of a killed writer still yields all it holds.
"""

from __future__ import annotations

import os
import struct
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Dict, Iterator, List, Mapping, Optional, Sequence, Tuple

import zstandard
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Channel, Chunk, Message, Schema
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap.writer import MCAP0_MAGIC
from mcap_ros2.decoder import DecoderFactory

from wam_dmp_node.core.files.mcap_qos import parse_qos_profiles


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
        metadata=dict(channel.metadata),
    )


def is_complete(path: Path) -> bool:
    """True when the footer and summary are intact (the indexed path can be used)."""
    try:
        with open(path, 'rb') as f:
            summary = make_reader(f).get_summary()
    except (McapError, struct.error, ValueError, EOFError, OSError):
        return False
    return summary is not None


def is_mcap(path: Path) -> bool:
    """True when the file starts with the MCAP magic."""
    with open(path, 'rb') as f:
        return f.read(len(MCAP0_MAGIC)) == MCAP0_MAGIC


_SCAN_ERRORS = (McapError, struct.error, ValueError, EOFError, IndexError, MemoryError)
# Where chunks are decompressed, a damaged one fails there before its CRC is checked (lz4 raises
# RuntimeError); caught only around decompression, so that a RuntimeError elsewhere is not taken
# for a damaged file.
_CHUNK_ERRORS = (*_SCAN_ERRORS, zstandard.ZstdError, RuntimeError)


@dataclass
class ScannedRecord:
    """One top-level record of a linear scan, or one message of an intact chunk.

    ``end_offset`` is where the record (the chunk, for a chunk's messages) ends in the file.
    """

    end_offset: int
    message: Optional[Message] = None
    channel: Optional[Channel] = None
    schema: Optional[Schema] = None


def scan_records(path: Path) -> Iterator[ScannedRecord]:
    """Linear scan: every message of every intact chunk (and unchunked messages), in file order.

    A truncated tail ends the scan; a chunk whose CRC does not match is skipped. Records that
    are not messages are yielded without one (their end offsets tell how far the file is intact).
    """
    schemas: Dict[int, Schema] = {}
    channels: Dict[int, Channel] = {}

    def messages_of(records, end: int) -> Iterator[ScannedRecord]:
        for record in records:
            if isinstance(record, Schema):
                schemas[record.id] = record
            elif isinstance(record, Channel):
                channels[record.id] = record
            elif isinstance(record, Message):
                channel = channels.get(record.channel_id)
                if channel is not None:
                    yield ScannedRecord(end, record, channel, schemas.get(channel.schema_id))

    with open(path, 'rb') as f:
        stream = StreamReader(f, emit_chunks=True, record_size_limit=1 << 30).records
        while True:
            try:
                record = next(stream)
            except StopIteration:
                return
            except _SCAN_ERRORS:
                return
            end = f.tell()
            if isinstance(record, Chunk):
                try:
                    inner = breakup_chunk(record, validate_crc=True)
                except _CHUNK_ERRORS:
                    continue
                yield from messages_of(inner, end)
            else:
                yield from messages_of([record], end)
            yield ScannedRecord(end)


def _iter_raw(path: Path) -> Iterator[Tuple[Optional[Schema], Channel, Message]]:
    if is_complete(path):
        with open(path, 'rb') as f:
            try:
                for schema, channel, message in make_reader(f).iter_messages(log_time_order=True):
                    yield schema, channel, message
            except _CHUNK_ERRORS as err:
                # A complete file with a damaged chunk: refused, not read with a gap in it.
                raise ValueError(f'{path} is damaged: {type(err).__name__}: {err}') from None
        return
    for record in scan_records(path):
        if record.message is not None:
            yield record.schema, record.channel, record.message


def read_messages(
    path: os.PathLike | str, topics: Optional[Sequence[str]] = None, decode: bool = True
) -> Iterator[RecordedMessage]:
    """Messages of an MCAP file, decoded with mcap_ros2 unless ``decode`` is False.

    Complete files are read through their index in log-time order; a file cut short (no
    footer or summary) is read by a linear scan that recovers every complete chunk (docs/design.md §10).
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
                raise ValueError(
                    f'cannot decode {channel.topic}: encoding '
                    f'{channel.message_encoding!r}, schema '
                    f'{schema.encoding if schema else None!r}'
                )
            decoded = decoder(message.data)
        yield RecordedMessage(
            channel.topic, schema.name if schema else '', message.log_time, message.publish_time, message.data, decoded
        )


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
    if is_complete(path):
        with open(path, 'rb') as f:
            summary = make_reader(f).get_summary()
        assert summary is not None
        info = RecordingInfo(path, True, profile)
        for channel in summary.channels.values():
            info.channels[channel.topic] = _channel_info(channel, summary.schemas.get(channel.schema_id))
        stats = summary.statistics
        if stats is not None:
            for cid, count in stats.channel_message_counts.items():
                info.message_counts[summary.channels[cid].topic] = count
            info.start_time, info.end_time = stats.message_start_time, stats.message_end_time
        return info
    info = RecordingInfo(path, False, profile)
    times = []
    for record in scan_records(path):
        if record.message is None:
            continue
        channel = record.channel
        if channel.topic not in info.channels:
            info.channels[channel.topic] = _channel_info(channel, record.schema)
        info.message_counts[channel.topic] = info.message_counts.get(channel.topic, 0) + 1
        times.append(record.message.log_time)
    if times:
        info.start_time, info.end_time = min(times), max(times)
    return info
