"""The thesis's FullData.txt format and its MCAP conversion (docs/design.md §10)."""

import numpy as np
import pytest

from wam_dmp_node.cli.convert_cli import main as convert_main
from wam_dmp_node.core.files.demo_sources import load_joint_state_demo
from wam_dmp_node.core.files.mcap_reader import read_info
from wam_dmp_node.core.files.mcap_writer import McapRecordingWriter
from wam_dmp_node.core.files.thesis_text import (
    N_COLUMNS,
    WAM_JOINT_NAMES,
    FullData,
    full_data_to_mcap,
    mcap_to_full_data,
    read_full_data,
    write_full_data,
)


def synthetic(n: int = 120, dt: float = 0.0597, seed: int = 3) -> FullData:
    """A smooth two-arm demo whose velocities/accelerations are the true derivatives."""
    rng = np.random.default_rng(seed)
    t = 0.25 + dt * np.arange(n)
    amp, freq, phase = rng.uniform(0.1, 0.5, (3, 2, 7))
    arms = []
    for a in range(2):
        w = 2 * np.pi * freq[a] * 0.3
        q = amp[a] * np.sin(w * t[:, None] + phase[a])
        qd = amp[a] * w * np.cos(w * t[:, None] + phase[a])
        qdd = -amp[a] * w**2 * np.sin(w * t[:, None] + phase[a])
        arms.append((q, qd, qdd))
    (q1, qd1, qdd1), (q2, qd2, qdd2) = arms
    return FullData(t, q1, q2, qd1, qd2, qdd1, qdd2)


def test_columns_follow_the_thesis_script(tmp_path):
    data = synthetic()
    path = tmp_path / 'FullData.txt'
    write_full_data(path, data)
    table = np.loadtxt(path)
    assert table.shape == (data.t.size, N_COLUMNS)
    # Q1 = Qtot(:, [1:8, 16:22, 30:36]), Q2 = Qtot(:, [1, 9:15, 23:29, 37:43]) (1-based).
    q1_cols = np.r_[0:8, 15:22, 29:36]
    q2_cols = np.r_[0, 8:15, 22:29, 36:43]
    assert np.array_equal(table[:, q1_cols], np.column_stack([data.t, data.q1, data.qd1, data.qdd1]))
    assert np.array_equal(table[:, q2_cols], np.column_stack([data.t, data.q2, data.qd2, data.qdd2]))


def test_round_trip_text_mcap_text(tmp_path):
    data = synthetic()
    txt, mcap_path, back = tmp_path / 'FullData.txt', tmp_path / 'demo.mcap', tmp_path / 'b.txt'
    write_full_data(txt, data)
    assert convert_main([str(txt), str(mcap_path)]) == 0
    info = read_info(mcap_path)
    assert info.complete and info.profile == 'ros2'
    assert info.message_counts['/left/wam/joint_states'] == data.t.size
    assert info.channels['/right/wam/joint_states'].type_name == 'sensor_msgs/msg/JointState'
    assert convert_main([str(mcap_path), str(back)]) == 0
    again = read_full_data(back)
    # Times pass through integer nanoseconds, everything else is bit-exact.
    assert np.max(np.abs(again.t - data.t)) < 1e-9
    assert np.array_equal(again.matrix()[:, 1:], data.matrix()[:, 1:])
    # The MCAP is an ordinary demonstration for the DMP node: arm 1 is the left arm.
    t, q, qd, _, names = load_joint_state_demo(mcap_path, '/left/wam/joint_states')
    assert names == [f'wam_j{i}' for i in range(1, 8)]
    assert np.allclose(t, data.t - data.t[0]) and np.array_equal(q, data.q1)
    assert np.array_equal(qd, data.qd1)


def test_missing_accelerations_are_differentiated(tmp_path):
    data = synthetic(n=400, dt=0.005)
    path = tmp_path / 'demo.mcap'
    start = 10**18
    with McapRecordingWriter(path) as writer:
        for arm, (q, qd) in (('left', (data.q1, data.qd1)), ('right', (data.q2, data.qd2))):
            topic = f'/{arm}/wam/joint_states'
            writer.add_topic(topic, 'sensor_msgs/msg/JointState')
            for i, ti in enumerate(data.t):
                ns = start + int(round(ti * 1e9))
                writer.write_message(
                    topic,
                    {
                        'header': {'stamp': {'sec': ns // 10**9, 'nanosec': ns % 10**9}},
                        'name': list(WAM_JOINT_NAMES),
                        'position': q[i].tolist(),
                        'velocity': qd[i].tolist() if arm == 'left' else [],
                    },
                    ns,
                )
    back = mcap_to_full_data(path, start_time_ns=None)
    assert np.allclose(back.t, data.t - data.t[0])
    assert np.array_equal(back.qd1, data.qd1)
    # docs/design.md §4.1: missing derivatives are central differences; interior error is O(dt^2).
    inner = slice(1, -1)
    scale = np.max(np.abs(data.qd2))
    assert np.max(np.abs(back.qd2[inner] - data.qd2[inner])) < 1e-3 * scale
    scale = np.max(np.abs(data.qdd1))
    assert np.max(np.abs(back.qdd1[inner] - data.qdd1[inner])) < 1e-3 * scale


def test_bad_input(tmp_path):
    bad = tmp_path / 'bad.txt'
    bad.write_text('0 1 2 3\n')
    with pytest.raises(ValueError, match='43'):
        read_full_data(bad)
    data = synthetic(n=5)
    table = data.matrix()
    table[2, 0] = table[1, 0]
    with pytest.raises(ValueError, match='increasing'):
        FullData.from_matrix(table)
    table = data.matrix()
    table[1, 5] = np.nan
    with pytest.raises(ValueError, match='NaN'):
        FullData.from_matrix(table)
    out = tmp_path / 'exists.mcap'
    out.write_bytes(b'')
    with pytest.raises(ValueError, match='overwrite'):
        full_data_to_mcap(data, out)
    assert convert_main([str(bad), str(tmp_path / 'x.mcap')]) == 1
