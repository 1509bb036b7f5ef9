"""ROS-free tests of the MCAP writer/reader in rosbag2's layout (docs/design.md §10)."""

import zlib
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.records import Chunk
from mcap.stream_reader import StreamReader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader

from wam_dmp_node.core.files import mcap_qos
from wam_dmp_node.core.files.demo_sources import load_joint_state_demo, load_mcap_demonstrations
from wam_dmp_node.core.files.mcap_qos import parse_qos_profiles, qos_profiles_yaml
from wam_dmp_node.core.files.mcap_reader import read_info, read_messages
from wam_dmp_node.core.files.mcap_types import DELIMITER, message_definition
from wam_dmp_node.core.files.mcap_writer import McapRecordingWriter

NAMES = [f'wam_j{i}' for i in range(1, 8)]


class FakeClock:
    """Monotonic clock the test advances by hand."""

    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


def joint_state(k: int, stamp_ns: int) -> dict:
    return {
        'header': {'stamp': {'sec': stamp_ns // 10**9, 'nanosec': stamp_ns % 10**9}, 'frame_id': str(k)},
        'name': NAMES,
        'position': [k + 0.1 * j for j in range(7)],
        'velocity': [-k - 0.1 * j for j in range(7)],
        'effort': [],
    }


def write_demo(path: Path, n: int, dt_ns: int = 2_000_000, flush_every: int = 0, compression: str = 'zstd') -> list:
    """N JointStates on /left/wam/joint_states; with flush_every, a chunk per that many."""
    clock = FakeClock()
    t0 = 1_700_000_000_000_000_000
    stamps = []
    with McapRecordingWriter(path, clock=clock, flush_period=0.5, compression=compression) as writer:
        writer.add_topic(
            '/left/wam/joint_states', 'sensor_msgs/msg/JointState', [{'reliability': 'reliable', 'depth': 10}]
        )
        for k in range(n):
            stamp = t0 + k * dt_ns
            if flush_every and k % flush_every == 0 and k:
                clock.now += 1.0
            writer.write_message('/left/wam/joint_states', joint_state(k, stamp), stamp)
            stamps.append(stamp)
    return stamps


def test_definition_text_follows_rosbag2_layout():
    text = message_definition('sensor_msgs/JointState')
    blocks = text.split(f'\n{DELIMITER}\n')
    assert blocks[0].rstrip().endswith('float64[] effort')
    headers = [b.splitlines()[0] for b in blocks[1:]]
    assert headers == ['MSG: std_msgs/Header', 'MSG: builtin_interfaces/Time']
    pose = message_definition('geometry_msgs/msg/PoseStamped')
    pose_headers = [b.splitlines()[0] for b in pose.split(f'\n{DELIMITER}\n')[1:]]
    # Each dependency once, depth first in sorted order, like rosbag2.
    assert pose_headers == [
        'MSG: geometry_msgs/Pose',
        'MSG: geometry_msgs/Point',
        'MSG: geometry_msgs/Quaternion',
        'MSG: std_msgs/Header',
        'MSG: builtin_interfaces/Time',
    ]
    with pytest.raises(ValueError):
        message_definition('no_such_pkg/msg/Nothing')
    with pytest.raises(ValueError):
        message_definition('not a type')


def test_qos_yaml_round_trip():
    profiles = [{'reliability': 'best_effort', 'durability': 'transient_local', 'depth': 5}]
    text = qos_profiles_yaml(profiles)
    assert 'reliability: best_effort' in text and 'history: keep_last' in text
    back = parse_qos_profiles(text)
    assert back[0]['reliability'] == 'best_effort' and back[0]['depth'] == 5
    assert back[0]['deadline'] == mcap_qos.INFINITE_DURATION
    with pytest.raises(ValueError):
        qos_profiles_yaml([{'reliabilty': 'reliable'}])


def test_file_layout_and_values(tmp_path):
    path = tmp_path / 'demo.mcap'
    stamps = write_demo(path, 50)
    with open(path, 'rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == 'ros2'
        summary = reader.get_summary()
        schema = next(iter(summary.schemas.values()))
        channel = next(iter(summary.channels.values()))
        assert (schema.name, schema.encoding) == ('sensor_msgs/msg/JointState', 'ros2msg')
        assert channel.message_encoding == 'cdr'
        assert parse_qos_profiles(channel.metadata['offered_qos_profiles'])[0]['depth'] == 10
        assert channel.metadata['topic_type_hash'].startswith('RIHS01_')
        assert summary.statistics.message_count == 50
        assert summary.statistics.message_start_time == stamps[0]
        assert summary.statistics.message_end_time == stamps[-1]
        assert all(ci.compression == 'zstd' for ci in summary.chunk_indexes)
        for k, (_, _, message, decoded) in enumerate(reader.iter_decoded_messages()):
            assert message.log_time == stamps[k]
            assert list(decoded.position) == [k + 0.1 * j for j in range(7)]
    with AnyReader([path]) as reader:
        decoded = [reader.deserialize(raw, con.msgtype) for con, _, raw in reader.messages()]
    assert [int(m.header.frame_id) for m in decoded] == list(range(50))
    assert np.allclose(decoded[7].velocity, [-7 - 0.1 * j for j in range(7)])


def test_chunk_crcs_are_written(tmp_path):
    path = tmp_path / 'crc.mcap'
    write_demo(path, 40, flush_every=10, compression='none')
    chunks = [r for r in StreamReader(open(path, 'rb'), emit_chunks=True).records if isinstance(r, Chunk)]
    assert len(chunks) == 4
    assert all(c.uncompressed_crc == zlib.crc32(c.data) != 0 for c in chunks)


@pytest.mark.parametrize('compression', ['zstd', 'lz4'])
def test_a_complete_file_with_a_damaged_chunk_is_refused_not_read_with_a_gap(tmp_path, compression):
    path = tmp_path / 'damaged.mcap'
    write_demo(path, 400, flush_every=100, compression=compression)
    chunks = [r for r in StreamReader(open(path, 'rb'), emit_chunks=True).records if isinstance(r, Chunk)]
    data = bytearray(path.read_bytes())
    start = data.find(bytes(chunks[1].data[:32]))  # inside the second chunk's compressed records
    data[start + 8 : start + 40] = bytes(32)
    path.write_bytes(bytes(data))
    assert read_info(path).complete  # the summary is intact
    with pytest.raises(ValueError, match='damaged'):
        list(read_messages(path))
    with pytest.raises(ValueError, match='damaged'):
        load_joint_state_demo(path, '/left/wam/joint_states')


def test_refuses_to_overwrite(tmp_path):
    path = tmp_path / 'x.mcap'
    path.write_bytes(b'keep')
    with pytest.raises(ValueError, match='refusing to overwrite'):
        McapRecordingWriter(path)
    assert path.read_bytes() == b'keep'


def test_time_based_flush_closes_chunks(tmp_path):
    clock = FakeClock()
    path = tmp_path / 'f.mcap'
    writer = McapRecordingWriter(path, clock=clock, flush_period=0.5)
    writer.add_topic('/left/wam/joint_states', 'sensor_msgs/msg/JointState')
    writer.write_message('/left/wam/joint_states', joint_state(0, 1), 1)
    size_before = path.stat().st_size
    assert not writer.flush_if_due()
    clock.now = 0.6
    assert writer.flush_if_due()
    # The chunk reached the file without any further message (a quiet stream is not held).
    assert path.stat().st_size > size_before
    assert [m.message.header.frame_id for m in read_messages(path)] == ['0']
    writer.close()


@pytest.mark.parametrize('compression', ['zstd', 'none'])
def test_truncated_file_recovers_every_complete_chunk(tmp_path, compression):
    path = tmp_path / 'full.mcap'
    stamps = write_demo(path, 100, flush_every=10, compression=compression)
    data = path.read_bytes()
    chunks = _chunks(path)
    assert len(chunks) == 10
    cut_path = tmp_path / 'cut.mcap'
    # Cut every 97 bytes: exactly the messages of the chunks complete before the cut remain.
    for cut in range(200, len(data), 97):
        cut_path.write_bytes(data[:cut])
        got = [int(m.message.header.frame_id) for m in read_messages(cut_path)]
        last = max((end_time for end, end_time in chunks if end <= cut), default=-1)
        assert got == [k for k, s in enumerate(stamps) if s <= last], cut
        info = read_info(cut_path)
        assert not info.complete
        assert info.message_count == len(got)


def _chunks(path: Path) -> list:
    """(byte offset just past the chunk record, last log time) of each chunk, in file order."""
    with open(path, 'rb') as f:
        summary = make_reader(f).get_summary()
    return sorted((ci.chunk_start_offset + ci.chunk_length, ci.message_end_time) for ci in summary.chunk_indexes)


def test_corrupted_chunk_is_skipped(tmp_path):
    path = tmp_path / 'c.mcap'
    write_demo(path, 30, flush_every=10, compression='none')
    with open(path, 'rb') as f:
        summary = make_reader(f).get_summary()
    second = sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset)[1]
    data = bytearray(path.read_bytes())
    # Flip a byte inside the second chunk's payload, then drop the footer to force a scan.
    data[second.chunk_start_offset + second.chunk_length - 20] ^= 0xFF
    cut = tmp_path / 'c_cut.mcap'
    cut.write_bytes(bytes(data[:-30]))
    got = [int(m.message.header.frame_id) for m in read_messages(cut)]
    # Chunks hold messages 0-10, 11-20, 21-29 (a chunk closes after the message that is due).
    assert got == list(range(11)) + list(range(21, 30))


def test_load_joint_state_demo(tmp_path):
    path = tmp_path / 'demo.mcap'
    write_demo(path, 20, dt_ns=10_000_000)
    t, q, qd, effort, names = load_joint_state_demo(path, '/left/wam/joint_states')
    assert names == NAMES
    assert np.allclose(t, 0.01 * np.arange(20))
    assert np.allclose(q[:, 3], np.arange(20) + 0.3)
    assert np.allclose(qd[:, 0], -np.arange(20))
    assert effort is None
    with pytest.raises(ValueError, match='no messages'):
        load_joint_state_demo(path, '/right/wam/joint_states')
    with pytest.raises(ValueError):
        load_joint_state_demo(tmp_path / 'missing.mcap', '/left/wam/joint_states')


def test_arms_recorded_from_different_moments_share_one_time_origin(tmp_path):
    """The right arm's subscription matched 88 ms after the left's: the loaded arms still agree in time."""
    t0, tick = 1_797_000_000 * 10**9, 2_000_000

    def position(k: int) -> list:
        return [np.sin(0.004 * k + j) for j in range(7)]

    path = tmp_path / 'two_arms.mcap'
    with McapRecordingWriter(path) as writer:
        for arm in ('left', 'right'):
            writer.add_topic(f'/{arm}/wam/joint_states', 'sensor_msgs/msg/JointState', [{'reliability': 'reliable'}])
        for k in range(1500):
            stamp = t0 + k * tick
            for arm, first in (('left', 0), ('right', 44)):
                if k >= first:
                    msg = {**joint_state(k, stamp), 'position': position(k), 'velocity': []}
                    writer.write_message(f'/{arm}/wam/joint_states', msg, stamp)
    demos = load_mcap_demonstrations(path, {a: f'/{a}/wam/joint_states' for a in ('left', 'right')}, dt=0.01)
    np.testing.assert_array_equal(demos['left'].t, demos['right'].t)
    np.testing.assert_allclose(demos['left'].positions, demos['right'].positions, atol=1e-12)
    # The grid starts where both arms have begun: tick 44.
    np.testing.assert_allclose(demos['left'].positions[0], position(44), atol=1e-12)
