"""Recordings cut short made whole again (docs/design.md §10.5).

A recorder killed with SIGKILL leaves a file with no summary and no footer: readers that need
them refuse it. :func:`recover_recording` rewrites it into a complete file (summary, statistics,
rosbag2 metadata, footer) holding every message of its intact chunks, which the writer closes at
least every ``flush_period`` (0.5 s by default): every message older than that survives.
"""

from __future__ import annotations

import fcntl
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, Iterator

from wam_dmp_node.core.files.mcap_qos import parse_qos_profiles
from wam_dmp_node.core.files.mcap_reader import is_complete, is_mcap, scan_records
from wam_dmp_node.core.files.mcap_writer import McapRecordingWriter

RECOVERING_SUFFIX = '.recovering'
# Files a recorder looks at in its folder when it starts (the newest first).
MAX_FILES_CHECKED = 1000


@dataclass
class Recovery:
    """What a recovery wrote."""

    source: Path
    output: Path
    message_counts: Dict[str, int] = field(default_factory=dict)
    dropped_bytes: int = 0

    @property
    def message_count(self) -> int:
        return sum(self.message_counts.values())

    def __str__(self) -> str:
        detail = ', '.join(f'{topic} {count}' for topic, count in self.message_counts.items())
        return (
            f'recovered {self.message_count} messages into {self.output} ({detail or "no topics"}); '
            f'{self.dropped_bytes} bytes of an unfinished chunk dropped'
        )


def in_use(path: Path) -> bool:
    """True while a writer holds the file (McapRecordingWriter locks the files it writes)."""
    with open(path, 'rb') as f:
        try:
            fcntl.flock(f, fcntl.LOCK_SH | fcntl.LOCK_NB)
        except BlockingIOError:
            return True
        fcntl.flock(f, fcntl.LOCK_UN)
    return False


def recover_recording(source: os.PathLike | str, output: os.PathLike | str | None = None) -> Recovery:
    """Rewrite a recording cut short into a complete one; in place when ``output`` is None.

    ValueError (and nothing written) when the file is complete, is still being written, is not
    an MCAP file of ROS 2 messages, or ``output`` exists. In place, the complete file replaces
    the source atomically once it is written.
    """
    source = Path(source)
    if not source.is_file():
        raise ValueError(f'no such MCAP file: {source}')
    if not is_mcap(source):
        raise ValueError(f'{source} is not an MCAP file (no MCAP magic at its start): not recovered')
    if is_complete(source):
        raise ValueError(f'{source} is complete: nothing to recover')
    if in_use(source):
        raise ValueError(f'{source} is being written (a recorder holds it): not recovered')
    target = source if output is None else Path(output)
    if output is not None and target.exists():
        raise ValueError(f'{target} already exists; refusing to overwrite')
    temporary = target.with_name(target.name + RECOVERING_SUFFIX)
    temporary.unlink(missing_ok=True)
    recovery = Recovery(source, target)
    writer = McapRecordingWriter(temporary)
    try:
        recovery.dropped_bytes = _copy(source, writer)
        recovery.message_counts = writer.close()
        os.replace(temporary, target)
    except BaseException:
        writer.close()
        temporary.unlink(missing_ok=True)
        raise
    return recovery


def _copy(source: Path, writer: McapRecordingWriter) -> int:
    """Every message of the intact chunks into ``writer``; returns the bytes past the last one."""
    channels: Dict[int, int] = {}
    end = 0
    for record in scan_records(source):
        end = record.end_offset
        if record.message is None:
            continue
        channel = record.channel
        if channel.id not in channels:
            schema = record.schema
            if schema is None or schema.encoding != 'ros2msg' or channel.message_encoding != 'cdr':
                raise ValueError(f'{source}: {channel.topic} is not a ROS 2 CDR channel; not recovered')
            channels[channel.id] = writer.add_topic(
                channel.topic,
                schema.name,
                parse_qos_profiles(channel.metadata.get('offered_qos_profiles', '')),
                definition=schema.data.decode(),
                type_hash=channel.metadata.get('topic_type_hash', ''),
            )
        message = record.message
        writer.write(channels[channel.id], message.data, message.log_time, message.publish_time)
    return max(0, source.stat().st_size - end)


def abandoned_recordings(folder: os.PathLike | str) -> Iterator[Path]:
    """The MCAP files of ``folder`` (newest first, at most MAX_FILES_CHECKED) cut short and not in use."""
    folder = Path(folder)
    if not folder.is_dir():
        return
    files = sorted(folder.glob('*.mcap'), key=lambda p: p.stat().st_mtime, reverse=True)
    for path in files[:MAX_FILES_CHECKED]:
        if path.is_file() and not path.is_symlink() and is_mcap(path) and not is_complete(path) and not in_use(path):
            yield path
