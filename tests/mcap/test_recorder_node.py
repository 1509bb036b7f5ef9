"""The recorder node as a process, against a real rclpy publisher process (docs/design.md §9.2, 10, 11)."""

import os
import re
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from joint_state_publisher import expected_pose, expected_values
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from ros_harness import ProcessGroup, executable, wait_until
from ros_helpers import call, spin_for, start_publisher
from rosbags.highlevel import AnyReader
from scipy.spatial.transform import Rotation
from std_srvs.srv import Trigger

from wam_cell_description.frames import joint_transforms
from wam_cell_description.kinematics import Cell, link_transforms
from wam_dmp_node.core.files.mcap_qos import DEFAULT_QOS_PROFILE, parse_qos_profiles
from wam_dmp_node.core.files.mcap_reader import read_info, read_messages
from wam_dmp_node.nodes.recorder_node import TF_DECIMATION
from wam_learning_msgs.srv import StartRecording

ARMS = ['left', 'right']
JS = [f'/{a}/wam/joint_states' for a in ARMS]
POSE = [f'/{a}/wam/pose' for a in ARMS]
FRAMES = ['/tf', '/tf_static', '/robot_description']


def check_arm_tf(msg, arm: str, positions) -> None:
    """A recorded /tf of one arm: its joint transforms for ``positions`` (to 1e-9).

    Composed from the arm's base, every link where the forward kinematics puts it (to 1e-6 m).
    """
    q = np.array(positions)
    expected = joint_transforms(arm, q)
    assert [(t.header.frame_id, t.child_frame_id) for t in msg.transforms] == [(e.parent, e.child) for e in expected]
    base = Cell().base(arm)
    dh_origins = np.concatenate([base[None, :3, 3], link_transforms(q, base)[:, :3, 3]])
    pose = base
    for i, (t, e) in enumerate(zip(msg.transforms, expected)):
        r, p = t.transform.rotation, t.transform.translation
        matrix = np.eye(4)
        matrix[:3, :3] = Rotation.from_quat([r.x, r.y, r.z, r.w]).as_matrix()
        matrix[:3, 3] = [p.x, p.y, p.z]
        assert np.abs(matrix - e.matrix).max() < 1e-9
        pose = pose @ matrix
        assert np.abs(pose[:3, 3] - dh_origins[i]).max() < 1e-6  # link i+1 sits at DH frame i


@pytest.fixture(scope='module')
def publisher(tmp_path_factory):
    """Both arms' joint states at 500 Hz (reliable) and poses at 50 Hz (best effort)."""
    group = ProcessGroup(tmp_path_factory.mktemp('publisher'))
    proc = start_publisher(group, '--rate', '500', '--pose-every', '10')
    try:
        yield proc
    finally:
        group.stop_all()


def start_recorder(processes, out_dir: Path, wait: float = 3.0):
    return processes.start(
        'wam_dmp_node', 'recorder', ros_args=('-p', f'output_dir:={out_dir}', '-p', f'type_wait_timeout:={wait}')
    )


def start_request(path: str = '', topics=()) -> StartRecording.Request:
    return StartRecording.Request(path=path, topics=list(topics))


def check_joint_states(messages, topic: str, arm: int) -> list:
    """Every JointState equals what message k was published with; returns the ks in order."""
    ks = []
    for m in messages:
        if m.topic != topic:
            continue
        k = int(m.message.header.frame_id)
        position, velocity, effort = expected_values(k, arm)
        assert list(m.message.position) == position
        assert list(m.message.velocity) == velocity
        assert list(m.message.effort) == effort
        ks.append(k)
    return ks


def test_recording_layout_values_and_readers(publisher, processes, ros_node, tmp_path):
    start_recorder(processes, tmp_path)
    path = tmp_path / 'demo.mcap'
    response = call(ros_node, StartRecording, '/recorder/start', start_request(str(path)))
    assert response.success, response.message
    assert response.path == str(path)
    spin_for(ros_node, 1.5)
    stop = call(ros_node, Trigger, '/recorder/stop', Trigger.Request())
    assert stop.success and str(path) in stop.message
    count = int(re.search(r'wrote (\d+) messages', stop.message).group(1))
    assert count > 1000

    with open(path, 'rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == 'ros2'
        summary = reader.get_summary()
        schemas = {s.name: s for s in summary.schemas.values()}
        assert set(schemas) == {
            'sensor_msgs/msg/JointState',
            'geometry_msgs/msg/PoseStamped',
            'tf2_msgs/msg/TFMessage',
            'std_msgs/msg/String',
        }
        assert all(s.encoding == 'ros2msg' and s.data for s in schemas.values())
        channels = {c.topic: c for c in summary.channels.values()}
        assert set(channels) == set(JS + POSE + FRAMES)
        for topic, channel in channels.items():
            assert channel.message_encoding == 'cdr'
            offered = parse_qos_profiles(channel.metadata['offered_qos_profiles'])
            expected = 'best_effort' if topic in POSE else 'reliable'
            assert [q['reliability'] for q in offered] == [expected]
            durability = 'transient_local' if topic in ('/tf_static', '/robot_description') else 'volatile'
            assert [q['durability'] for q in offered] == [durability]
            assert set(offered[0]) == set(DEFAULT_QOS_PROFILE)  # every field of the profile
            assert channel.metadata['topic_type_hash'].startswith('RIHS01_')
        counts = {summary.channels[cid].topic: n for cid, n in summary.statistics.channel_message_counts.items()}
        # One /tf per joint-state sample of each arm; the description and static frames once.
        # One /tf per TF_DECIMATION joint-state samples of each arm (the first one included).
        assert counts['/tf'] == sum(-(-counts[t] // TF_DECIMATION) for t in JS)
        assert counts['/tf_static'] == counts['/robot_description'] == 1
        check_bag_metadata(reader, counts)
        stats = summary.statistics
        assert stats.message_count == count == sum(stats.channel_message_counts.values())
        assert stats.message_start_time < stats.message_end_time
        decoded = list(reader.iter_decoded_messages())
    assert len(decoded) == count

    messages = list(read_messages(path))
    for a, topic in enumerate(JS):
        ks = check_joint_states(messages, topic, a)
        # 0 messages lost between the first and the last recorded one.
        assert ks == list(range(ks[0], ks[0] + len(ks)))
    for a, topic in enumerate(POSE):
        poses = [m.message for m in messages if m.topic == topic]
        assert poses
        for pose in poses:
            x, y, z = expected_pose(int(pose.header.frame_id), a)
            assert (pose.pose.position.x, pose.pose.position.y, pose.pose.position.z) == (x, y, z)

    with AnyReader([path]) as bag:
        assert {c.topic: c.msgtype for c in bag.connections} == {
            **{t: 'sensor_msgs/msg/JointState' for t in JS},
            **{t: 'geometry_msgs/msg/PoseStamped' for t in POSE},
            '/tf': 'tf2_msgs/msg/TFMessage',
            '/tf_static': 'tf2_msgs/msg/TFMessage',
            '/robot_description': 'std_msgs/msg/String',
        }
        seen, stamps, tfs = 0, {}, []
        for connection, _, raw in bag.messages():
            msg = bag.deserialize(raw, connection.msgtype)
            if connection.topic in JS:
                k = int(msg.header.frame_id)
                arm = JS.index(connection.topic)
                assert list(msg.position) == expected_values(k, arm)[0]
                stamps[(ARMS[arm], msg.header.stamp.sec, msg.header.stamp.nanosec)] = k
            elif connection.topic == '/tf':
                tfs.append(msg)
            seen += 1
    assert seen == count and len(tfs) == counts['/tf']
    for msg in tfs:  # each /tf is that of the joint-state sample with its stamp
        arm = msg.transforms[0].child_frame_id.split('_')[0]
        stamp = msg.transforms[0].header.stamp
        k = stamps[(arm, stamp.sec, stamp.nanosec)]
        check_arm_tf(msg, arm, expected_values(k, ARMS.index(arm))[0])


def test_bad_requests_get_success_false_and_node_keeps_serving(publisher, processes, ros_node, tmp_path):
    # The publisher must be discovered within type_wait for the requests that name it: 3 s is ample
    # on a loaded machine; the unknown topic costs that long once.
    start_recorder(processes, tmp_path, wait=3.0)
    stop = call(ros_node, Trigger, '/recorder/stop', Trigger.Request())
    assert not stop.success and 'not recording' in stop.message

    # While a start waits (up to type_wait) for a publisher, the node answers: a second start as
    # busy, a stop as not recording, both before the first start's answer.
    client = ros_node.create_client(StartRecording, '/recorder/start')
    spin = lambda: ros_node.executor_for_test.spin_once(timeout_sec=0.05)  # noqa: E731
    assert wait_until(client.service_is_ready, 15.0, poll=spin)
    waiting = client.call_async(start_request(str(tmp_path / 'u.mcap'), ['/no/such/topic']))
    assert not wait_until(waiting.done, 0.5, poll=spin)
    busy = call(ros_node, StartRecording, '/recorder/start', start_request(str(tmp_path / 'b.mcap')), timeout=2.0)
    assert not busy.success and busy.message.startswith('busy'), busy.message
    stop = call(ros_node, Trigger, '/recorder/stop', Trigger.Request(), timeout=2.0)
    assert not stop.success and 'not recording' in stop.message
    assert not waiting.done()
    assert wait_until(waiting.done, 10.0, poll=spin), 'the waiting start never answered'
    unknown = waiting.result()
    ros_node.destroy_client(client)
    assert not unknown.success and '/no/such/topic' in unknown.message
    assert not (tmp_path / 'u.mcap').exists() and not (tmp_path / 'b.mcap').exists()

    unwritable = call(ros_node, StartRecording, '/recorder/start', start_request('/proc/recorder_test/x.mcap', JS[:1]))
    assert not unwritable.success and 'cannot write' in unwritable.message

    existing = tmp_path / 'existing.mcap'
    existing.write_bytes(b'precious')
    refused = call(ros_node, StartRecording, '/recorder/start', start_request(str(existing)))
    assert not refused.success and 'overwrite' in refused.message
    assert existing.read_bytes() == b'precious'

    first = call(ros_node, StartRecording, '/recorder/start', start_request())
    assert first.success, first.message
    assert Path(first.path).parent == tmp_path and first.path.endswith('.mcap')
    again = call(ros_node, StartRecording, '/recorder/start', start_request())
    assert not again.success and 'already recording' in again.message
    spin_for(ros_node, 0.5)
    stop = call(ros_node, Trigger, '/recorder/stop', Trigger.Request())
    assert stop.success and first.path in stop.message
    assert read_info(first.path).complete


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM], ids=['SIGINT', 'SIGTERM'])
def test_signal_finishes_a_complete_file(publisher, processes, ros_node, tmp_path, sig):
    proc = start_recorder(processes, tmp_path)
    path = tmp_path / 'sig.mcap'
    response = call(ros_node, StartRecording, '/recorder/start', start_request(str(path), JS))
    assert response.success, response.message
    spin_for(ros_node, 1.0)
    assert processes.stop(proc, sig, timeout=10.0) == 0
    info = read_info(path)
    assert info.complete and info.profile == 'ros2'
    assert all(info.message_counts[t] > 100 for t in JS)
    messages = list(read_messages(path))
    for a, topic in enumerate(JS):
        ks = check_joint_states(messages, topic, a)
        assert ks == list(range(ks[0], ks[0] + len(ks)))


def test_sigkill_loses_at_most_the_last_second_and_the_file_is_recovered(publisher, processes, ros_node, tmp_path):
    proc = start_recorder(processes, tmp_path)
    path = tmp_path / 'killed.mcap'
    response = call(ros_node, StartRecording, '/recorder/start', start_request(str(path), JS))
    assert response.success, response.message
    spin_for(ros_node, 2.5)
    killed_at = time.time()
    os.kill(proc.pid, signal.SIGKILL)
    assert wait_until(lambda: proc.poll() is not None, 5.0)

    info = read_info(path)
    assert not info.complete
    messages = list(read_messages(path))
    kept = {}
    for a, topic in enumerate(JS):
        ks = check_joint_states(messages, topic, a)
        assert ks == list(range(ks[0], ks[0] + len(ks)))
        stamps = [m.message.header.stamp for m in messages if m.topic == topic]
        newest = max(s.sec + s.nanosec * 1e-9 for s in stamps)
        # Contiguous up to a message published within the last second before the kill:
        # every message published from the first recorded one to a second before the kill is here.
        assert newest >= killed_at - 1.0
        kept[topic] = ks
    counts = {topic: sum(1 for m in messages if m.topic == topic) for topic in info.channels}
    # A sample's /tf follows it into the file: the kill may leave the last one of each arm without it.
    due = sum(-(-counts[t] // TF_DECIMATION) for t in JS)
    assert 0 <= due - counts['/tf'] <= len(JS)
    # Neither independent reader opens the file as the kill left it.
    with pytest.raises(Exception):
        with AnyReader([path]) as bag:
            list(bag.messages())

    recovered = tmp_path / 'recovered' / 'killed.mcap'
    recovered.parent.mkdir()
    done = subprocess.run(
        [str(executable('wam_dmp_node', 'wam-recover')), str(path), '--output', str(recovered)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    assert f'recovered {sum(counts.values())} messages' in done.stdout
    check_recovered(recovered, counts, kept)

    # A recorder started on the folder makes the file itself complete.
    start_recorder(processes, tmp_path)
    assert wait_until(lambda: read_info(path).complete, 30.0), 'the recorder did not recover the file'
    check_recovered(path, counts, kept)


def check_bag_metadata(reader, counts: dict) -> None:
    """The last rosbag2 metadata record (written at close) lists every topic with its QoS and count."""
    records = [m for m in reader.iter_metadata() if m.name == 'rosbag2']
    assert len(records) == 2  # at open and at close, as rosbag2 writes them
    meta = yaml.safe_load(records[-1].metadata['serialized_metadata'])
    assert (
        meta['version'] == 9 and meta['storage_identifier'] == 'mcap' and meta['message_count'] == sum(counts.values())
    )
    topics = {t['topic_metadata']['name']: t for t in meta['topics_with_message_count']}
    assert {name: t['message_count'] for name, t in topics.items()} == counts
    for t in topics.values():
        assert t['topic_metadata']['offered_qos_profiles'] and t['topic_metadata']['type_description_hash']


def check_recovered(path: Path, counts: dict, kept: dict) -> None:
    """A complete file with every message of the cut-short one, read by both independent readers."""
    with open(path, 'rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        by_topic = {summary.channels[cid].topic: n for cid, n in summary.statistics.channel_message_counts.items()}
        assert by_topic == counts
        check_bag_metadata(reader, counts)
        assert sum(1 for _ in reader.iter_decoded_messages()) == sum(counts.values())
    with AnyReader([path]) as bag:
        ks = {topic: [] for topic in JS}
        for connection, _, raw in bag.messages():
            if connection.topic in JS:
                ks[connection.topic].append(int(bag.deserialize(raw, connection.msgtype).header.frame_id))
        assert bag.message_count == sum(counts.values())
    assert ks == kept


def test_autostart_records_the_default_topics_until_stopped(processes, ros_node, tmp_path):
    # A publisher of its own: the module's may still hold samples for the recorder SIGKILLed above.
    start_publisher(processes, '--rate', '500', '--pose-every', '10')
    proc = processes.start(
        'wam_dmp_node',
        'recorder',
        ros_args=('-p', f'output_dir:={tmp_path}', '-p', 'type_wait_timeout:=5.0', '-p', 'autostart:=true'),
    )
    spin = lambda: ros_node.executor_for_test.spin_once(timeout_sec=0.05)  # noqa: E731
    assert wait_until(lambda: list(tmp_path.glob('*.mcap')), 15.0, poll=spin), processes.log(proc)
    # While it records, a start is refused (one recording at a time), and stop finishes the file.
    again = call(ros_node, StartRecording, '/recorder/start', start_request(str(tmp_path / 'second.mcap')))
    assert not again.success
    spin_for(ros_node, 1.0)
    stop = call(ros_node, Trigger, '/recorder/stop', Trigger.Request())
    assert stop.success, stop.message
    (path,) = tmp_path.glob('demo_*.mcap')
    info = read_info(path)
    assert info.complete and set(info.channels) == set(JS + POSE + FRAMES), processes.log(proc)
    assert all(info.message_counts[topic] > 0 for topic in JS + POSE), info.message_counts
    assert processes.stop(proc, signal.SIGINT, timeout=10.0) == 0
