"""Pictures of a recording (wam-plot) and the viewer layout shipped in docs/ (docs/design.md §10.2, 13)."""

import collections
import json
import pathlib
import re
import subprocess

import numpy as np
from ros_harness import executable
from rosbags.highlevel import AnyReader
from scipy.spatial.transform import Rotation
from sensor_msgs.msg import JointState

from wam_cell_description import kinematics as kin
from wam_cell_description.frames import WORLD_FRAME, joint_transforms
from wam_cell_description.urdf import cell_urdf
from wam_dmp_node.core.files.episode_files import write_motion_mcap
from wam_dmp_node.core.files.robot_frames import ROBOT_DESCRIPTION_TOPIC
from wam_dmp_node.core.learning import Episode, EpisodeConfig
from wam_dmp_node.core.plots.motion_plot import arm_points, load_motion, motion_topics
from wam_dmp_node.nodes.recorder_node import DEFAULT_TOPICS
from wam_learning_msgs.msg import EpisodeProgress

ROOT = pathlib.Path(__file__).resolve().parents[2]
LAYOUT = ROOT / 'docs' / 'foxglove' / 'wam_cell_layout.json'
PNG_MAGIC = b'\x89PNG\r\n\x1a\n'


def panels(node) -> list:
    if isinstance(node, str):
        return [node]
    return panels(node['first']) + panels(node['second'])


def test_the_viewer_layout_shows_what_the_cell_records():
    layout = json.loads(LAYOUT.read_text())
    assert sorted(panels(layout['layout'])) == sorted(layout['configById'])
    three_d = next(c for k, c in layout['configById'].items() if k.startswith('3D!'))
    assert three_d['followTf'] == WORLD_FRAME
    urdf = [layer for layer in three_d['layers'].values() if layer['layerId'] == 'foxglove.Urdf']
    assert [(layer['sourceType'], layer['topic']) for layer in urdf] == [('topic', ROBOT_DESCRIPTION_TOPIC)]
    fields = {topic: JointState for topic in DEFAULT_TOPICS if topic.endswith('joint_states')}
    fields['/learner/progress'] = EpisodeProgress
    plotted = []
    for key, config in layout['configById'].items():
        if not key.startswith('Plot!'):
            continue
        paths = [p['value'] for p in config['paths']] + (
            [config['xAxisPath']['value']] if 'xAxisPath' in config else []
        )
        for path in paths:
            topic, field = re.fullmatch(r'(/[\w/]+)\.(\w+)(?:\[\d\])?', path).groups()
            assert topic in fields, path  # a topic the recorder or the learner publishes
            assert field in fields[topic].get_fields_and_field_types(), path
            plotted.append(topic)
    assert set(plotted) == set(fields)


def learned_motion(tmp_path) -> pathlib.Path:
    episode = Episode(EpisodeConfig(task='symmetric_via_points', num_updates=1, rollouts_per_update=8, seed=2))
    episode.run()
    path = tmp_path / 'learned_motion.mcap'
    write_motion_mcap(path, episode.model.dt, episode.mean_trajectories(), None, episode.task.cell)
    return path, episode


def test_a_learned_motion_is_a_robot_for_an_independent_reader(tmp_path):
    path, episode = learned_motion(tmp_path)
    commanded = episode.mean_trajectories()
    counts = collections.Counter()
    with AnyReader([path]) as bag:
        for connection, _, raw in bag.messages():
            msg = bag.deserialize(raw, connection.msgtype)
            if connection.topic == '/tf':
                arm = msg.transforms[0].child_frame_id.split('_')[0]
                k = counts[arm]
                counts[arm] += 1
                expected = joint_transforms(arm, commanded[arm].positions[0][k])
                rotation = msg.transforms[-1].transform.rotation
                quat = Rotation.from_matrix(expected[-1].matrix[:3, :3]).as_quat()
                assert abs(abs(np.dot(quat, [rotation.x, rotation.y, rotation.z, rotation.w])) - 1.0) < 1e-12
            elif connection.topic == '/robot_description':
                assert msg.data == cell_urdf(episode.task.cell)
    assert dict(counts) == {arm: commanded[arm].positions.shape[1] for arm in kin.ARMS}


def test_wam_plot_draws_both_arms_of_a_learned_motion(tmp_path):
    path, episode = learned_motion(tmp_path)
    assert motion_topics(path) == {arm: f'/learned/{arm}/commanded' for arm in kin.ARMS}
    motion = load_motion(path)
    commanded = episode.mean_trajectories()
    for arm in kin.ARMS:
        q = commanded[arm].positions[0]
        # The pictures' samples are the commanded motion (resampled at 10 ms from its own grid).
        np.testing.assert_allclose(motion[arm].positions[0], q[0], atol=1e-9)
        np.testing.assert_allclose(motion[arm].positions[-1], q[-1], atol=1e-3)
        points = arm_points(motion[arm].positions, episode.task.cell.base(arm))
        np.testing.assert_allclose(
            points[:, -1], kin.flange_positions(motion[arm].positions, episode.task.cell.base(arm)), atol=1e-12
        )
    done = subprocess.run(
        [str(executable('wam_dmp_node', 'wam-plot')), str(path), '--out-dir', str(tmp_path / 'pictures')],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    pictures = [pathlib.Path(line) for line in done.stdout.split()]
    assert [p.name for p in pictures] == ['learned_motion_frames.png', 'learned_motion_joints.png']
    for picture in pictures:
        assert picture.read_bytes()[:8] == PNG_MAGIC and picture.stat().st_size > 10_000


def test_wam_plot_refuses_what_is_not_a_motion(tmp_path):
    text = tmp_path / 'notes.mcap'
    text.write_text('not a recording')
    motion, _ = learned_motion(tmp_path)
    for args in ([str(text)], [str(tmp_path / 'missing.mcap')], [str(motion), '--frames', '0']):
        done = subprocess.run(
            [str(executable('wam_dmp_node', 'wam-plot')), *args], capture_output=True, text=True, timeout=60
        )
        assert done.returncode != 0 and 'wam-plot' in done.stderr, (args, done.stderr)
    assert list(tmp_path.glob('*.png')) == []
