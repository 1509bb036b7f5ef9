"""Recordings as a robot (docs/design.md §3.5, 10.2, 10.5): the two-arm URDF, its tf tree, and files cut short."""

import signal
import subprocess
import sys
import textwrap
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore
from scipy.spatial.transform import Rotation

from wam_cell_description import kinematics as kin
from wam_cell_description.frames import WORLD_FRAME, joint_transforms, static_transforms
from wam_cell_description.urdf import cell_urdf
from wam_dmp_node.core.files.mcap_reader import is_complete, read_info, read_messages
from wam_dmp_node.core.files.mcap_recovery import abandoned_recordings, recover_recording
from wam_dmp_node.core.files.mcap_types import message_definition, type_description_hash
from wam_dmp_node.core.files.mcap_writer import McapRecordingWriter
from wam_dmp_node.core.files.robot_frames import TF_TYPE, RobotFrameWriter

CELL = kin.Cell(l1=0.9, l2=0.1, theta=0.2)


def urdf_tree(cell=CELL):
    robot = ET.fromstring(cell_urdf(cell))
    links = {link.get('name') for link in robot.findall('link')}
    joints = {
        (j.find('parent').get('link'), j.find('child').get('link')): j.get('type') for j in robot.findall('joint')
    }
    return robot, links, joints


def link_poses_from_kinematics(q: np.ndarray, base: np.ndarray) -> dict:
    """World pose of each URDF link: wam_link{i} = DH frame i-1 turned by q_i, the flange DH frame 7."""
    frames = np.concatenate([base[None], kin.link_transforms(q, base)])
    poses = {'wam_base': base, 'wam_flange': frames[7]}
    for i in range(1, 8):
        c, s = np.cos(q[i - 1]), np.sin(q[i - 1])
        rz = np.eye(4)
        rz[:2, :2] = [[c, -s], [s, c]]
        poses[f'wam_link{i}'] = frames[i - 1] @ rz
    return poses


def compose(transforms: dict) -> dict:
    """World poses of every frame from parent -> child transforms (child -> (parent, 4x4))."""
    poses = {WORLD_FRAME: np.eye(4)}

    def pose(frame):
        if frame not in poses:
            parent, matrix = transforms[frame]
            poses[frame] = pose(parent) @ matrix
        return poses[frame]

    for child in transforms:
        pose(child)
    return poses


def test_cell_urdf_has_prefixed_frames_and_standard_shapes_only():
    robot, links, joints = urdf_tree()
    expected = {WORLD_FRAME} | {
        f'{arm}_{link}'
        for arm in kin.ARMS
        for link in ('wam_base', 'wam_flange', *(f'wam_link{i}' for i in range(1, 8)))
    }
    assert links == expected
    assert sorted(t for t in joints.values()).count('revolute') == 14
    revolute = {j.get('name') for j in robot.findall('joint') if j.get('type') == 'revolute'}
    assert revolute == {f'{arm}_wam_j{i}' for arm in kin.ARMS for i in range(1, 8)}
    shapes = {g.tag for geometry in robot.iter('geometry') for g in geometry}
    assert shapes <= {'box', 'cylinder', 'sphere', 'mesh'} and 'capsule' not in shapes


def test_tf_tree_is_the_urdf_and_equals_forward_kinematics():
    rng = np.random.default_rng(7)
    _, links, joints = urdf_tree()
    for _ in range(20):
        q = {arm: rng.uniform(kin.JOINT_LOWER, kin.JOINT_UPPER) for arm in kin.ARMS}
        transforms = static_transforms(CELL) + [t for arm in kin.ARMS for t in joint_transforms(arm, q[arm])]
        assert {(t.parent, t.child) for t in transforms} == set(joints)
        poses = compose({t.child: (t.parent, t.matrix) for t in transforms})
        assert set(poses) == links
        for arm in kin.ARMS:
            for link, expected in link_poses_from_kinematics(q[arm], CELL.base(arm)).items():
                np.testing.assert_allclose(poses[f'{arm}_{link}'], expected, atol=1e-12)


def test_workspace_tf2_msgs_matches_the_upstream_type():
    store = get_typestore(Stores.ROS2_JAZZY)
    # The RIHS01 hash covers every field's name and type, nested types included.
    assert type_description_hash(TF_TYPE) == store.hash_rihs01(TF_TYPE)
    assert message_definition(TF_TYPE).startswith('geometry_msgs/TransformStamped[] transforms\n')


def write_recording(path, q_by_arm, period_ns=2_000_000, decimation=1):
    """A recording of joint states with the cell's frames, as the recorder writes them."""
    with McapRecordingWriter(path) as writer:
        frames = RobotFrameWriter(writer, CELL, decimation)
        frames.write_static(0)
        for arm in kin.ARMS:
            writer.add_topic(f'/{arm}/wam/joint_states', 'sensor_msgs/msg/JointState')
        order = [6, 0, 5, 1, 4, 2, 3]  # a driver may name its joints in any order
        for k in range(q_by_arm['left'].shape[0]):
            stamp = {'sec': (k * period_ns) // 10**9, 'nanosec': (k * period_ns) % 10**9}
            for arm, q in q_by_arm.items():
                names = [kin.JOINT_NAMES[i] for i in order]
                positions = [float(q[k, i]) for i in order]
                writer.write_message(
                    f'/{arm}/wam/joint_states',
                    {
                        'header': {'stamp': stamp, 'frame_id': ''},
                        'name': names,
                        'position': positions,
                        'velocity': [],
                        'effort': [],
                    },
                    k * period_ns,
                )
                if frames.due(arm):
                    frames.write_joint_state(arm, names, positions, k * period_ns, k * period_ns)


def test_recorded_tf_read_by_rosbags_equals_forward_kinematics(tmp_path):
    rng = np.random.default_rng(3)
    n = 40
    q = {arm: rng.uniform(kin.JOINT_LOWER, kin.JOINT_UPPER, size=(n, 7)) for arm in kin.ARMS}
    path = tmp_path / 'frames.mcap'
    write_recording(path, q, decimation=3)
    _, links, joints = urdf_tree()
    static, moving, description = {}, {}, []
    with AnyReader([path]) as bag:
        types = {c.topic: c.msgtype for c in bag.connections}
        assert types['/tf'] == types['/tf_static'] == TF_TYPE and types['/robot_description'] == 'std_msgs/msg/String'
        for connection, _, raw in bag.messages():
            msg = bag.deserialize(raw, connection.msgtype)
            if connection.topic == '/robot_description':
                description.append(msg.data)
            elif connection.topic in ('/tf', '/tf_static'):
                for t in msg.transforms:
                    matrix = np.eye(4)
                    r = t.transform.rotation
                    matrix[:3, :3] = Rotation.from_quat([r.x, r.y, r.z, r.w]).as_matrix()
                    p = t.transform.translation
                    matrix[:3, 3] = [p.x, p.y, p.z]
                    stamp = t.header.stamp.sec * 10**9 + t.header.stamp.nanosec
                    target = static if connection.topic == '/tf_static' else moving.setdefault(stamp, {})
                    target[t.child_frame_id] = (t.header.frame_id, matrix)
    assert description == [cell_urdf(CELL)]
    assert sorted(moving) == [k * 2_000_000 for k in range(0, n, 3)]
    for stamp, transforms in moving.items():
        k = stamp // 2_000_000
        tree = {**static, **transforms}
        assert {(parent, child) for child, (parent, _) in tree.items()} == set(joints)
        poses = compose(tree)
        assert set(poses) == links
        for arm in kin.ARMS:
            for link, expected in link_poses_from_kinematics(q[arm][k], CELL.base(arm)).items():
                assert np.abs(poses[f'{arm}_{link}'][:3, 3] - expected[:3, 3]).max() < 1e-6
                assert np.abs(poses[f'{arm}_{link}'][:3, :3] - expected[:3, :3]).max() < 1e-6
    # Both latched topics carry transient-local QoS, as their publishers offer it.
    info = read_info(path)
    for topic in ('/tf_static', '/robot_description'):
        assert [q['durability'] for q in info.channels[topic].qos_profiles] == ['transient_local']


KILLED_WRITER = textwrap.dedent(
    """
    import os, signal, sys, time
    from wam_dmp_node.core.files.mcap_writer import McapRecordingWriter
    writer = McapRecordingWriter(sys.argv[1], flush_period=0.05)
    writer.add_topic('/count', 'std_msgs/msg/String', [{'depth': 10}])
    for k in range(int(sys.argv[2])):
        writer.write_message('/count', {'data': str(k)}, 1_000_000 * (k + 1))
        if k % 50 == 0:
            time.sleep(0.06)  # past the flush period: the next write closes the chunk
    os.kill(os.getpid(), signal.SIGKILL)
    """
)


def killed_recording(path, count=1000):
    done = subprocess.run([sys.executable, '-c', KILLED_WRITER, str(path), str(count)], timeout=60)
    assert done.returncode == -signal.SIGKILL
    assert path.exists() and not is_complete(path)


def test_a_killed_writers_file_is_recovered_for_independent_readers(tmp_path):
    path = tmp_path / 'killed.mcap'
    killed_recording(path)
    kept = [int(m.message.data) for m in read_messages(path)]
    assert kept == list(range(len(kept))) and 900 <= len(kept) < 1000  # the last unfinished chunk is lost
    # Both independent readers refuse the file as it is.
    with pytest.raises(Exception):
        with AnyReader([path]) as bag:
            list(bag.messages())
    assert list(abandoned_recordings(tmp_path)) == [path]

    recovery = recover_recording(path, tmp_path / 'recovered.mcap')
    assert recovery.message_counts == {'/count': len(kept)}
    recovered = tmp_path / 'recovered.mcap'
    assert is_complete(recovered)
    with open(recovered, 'rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        assert reader.get_summary().statistics.message_count == len(kept)
        assert [int(m.data) for _, _, _, m in reader.iter_decoded_messages()] == kept
    with AnyReader([recovered]) as bag:
        assert [int(bag.deserialize(raw, c.msgtype).data) for c, _, raw in bag.messages()] == kept
        assert bag.message_count == len(kept)

    # In place: the file itself becomes complete; a complete file is left alone.
    recover_recording(path)
    assert is_complete(path) and [int(m.message.data) for m in read_messages(path)] == kept
    assert list(abandoned_recordings(tmp_path)) == []
    with pytest.raises(ValueError, match='complete'):
        recover_recording(path)


def test_recovery_refuses_what_it_cannot_recover(tmp_path):
    text = tmp_path / 'notes.mcap'
    text.write_text('not a recording')
    with pytest.raises(ValueError, match='not an MCAP file'):
        recover_recording(text)
    assert text.read_text() == 'not a recording'
    assert list(abandoned_recordings(tmp_path)) == []
    with pytest.raises(ValueError, match='no such MCAP file'):
        recover_recording(tmp_path / 'missing.mcap')
    with pytest.raises(ValueError, match='no such MCAP file'):
        recover_recording(tmp_path)
    live = tmp_path / 'live.mcap'
    writer = McapRecordingWriter(live)
    try:
        writer.add_topic('/count', 'std_msgs/msg/String')
        writer.write_message('/count', {'data': '1'}, 1)
        writer.flush()
        with pytest.raises(ValueError, match='being written'):
            recover_recording(live)
        assert list(abandoned_recordings(tmp_path)) == []
    finally:
        writer.close()
    killed = tmp_path / 'killed.mcap'
    killed_recording(killed, 200)
    (tmp_path / 'taken.mcap').write_text('')
    with pytest.raises(ValueError, match='already exists'):
        recover_recording(killed, tmp_path / 'taken.mcap')
    assert not is_complete(killed)
