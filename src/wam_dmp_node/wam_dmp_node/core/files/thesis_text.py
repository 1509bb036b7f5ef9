"""The thesis's demonstration text format (``FullData.txt``) and its conversion to MCAP (docs/design.md §10).

``FullData.txt`` is a whitespace-separated numeric table read by the thesis's ``load`` call,
one row per sample with 43 columns: time, q1(7), q2(7), qd1(7), qd2(7), qdd1(7), qdd2(7), where
1 and 2 are the two arms (the thesis scripts take ``Q1 = Qtot(:, [1:8, 16:22, 30:36])`` and
``Q2 = Qtot(:, [1, 9:15, 23:29, 37:43])``).  Arm 1 is the left arm (the world frame's arm,
docs/design.md §3.2) and arm 2 the right one.

In MCAP each arm becomes sensor_msgs/JointState on ``/<arm>/wam/joint_states`` (positions and
velocities, stamped with the sample time) plus trajectory_msgs/JointTrajectoryPoint on
``/<arm>/wam/joint_accelerations`` carrying the accelerations, which JointState has no field for.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Dict, Optional, Sequence, Tuple

import numpy as np

from wam_cell_description import driver_interface as driver
from wam_cell_description.kinematics import ARMS, JOINT_NAMES
from wam_dmp_node.core.files.mcap_reader import read_messages
from wam_dmp_node.core.files.mcap_types import JOINT_STATE_TYPE
from wam_dmp_node.core.files.mcap_writer import McapRecordingWriter

DOF = 7
N_COLUMNS = 1 + 6 * DOF
WAM_JOINT_NAMES = JOINT_NAMES
ACCELERATION_TYPE = 'trajectory_msgs/msg/JointTrajectoryPoint'


@dataclass
class FullData:
    """Both arms' demonstration: ``t`` (N,), the rest (N, 7); arm 1 = left, arm 2 = right."""

    t: np.ndarray
    q1: np.ndarray
    q2: np.ndarray
    qd1: np.ndarray
    qd2: np.ndarray
    qdd1: np.ndarray
    qdd2: np.ndarray

    def __post_init__(self) -> None:
        self.t = np.asarray(self.t, dtype=float).reshape(-1)
        n = self.t.size
        if n < 2:
            raise ValueError(f'a demonstration needs at least 2 samples, got {n}')
        if not np.all(np.diff(self.t) > 0):
            raise ValueError('sample times must be strictly increasing')
        for name in ('q1', 'q2', 'qd1', 'qd2', 'qdd1', 'qdd2'):
            value = np.asarray(getattr(self, name), dtype=float)
            if value.shape != (n, DOF):
                raise ValueError(f'{name} must have shape ({n}, {DOF}), got {value.shape}')
            setattr(self, name, value)
        if not np.all(np.isfinite(self.matrix())):
            raise ValueError('demonstration contains NaN or infinite values')

    def matrix(self) -> np.ndarray:
        """The (N, 43) table in the file's column order."""
        return np.column_stack([self.t, self.q1, self.q2, self.qd1, self.qd2, self.qdd1, self.qdd2])

    @classmethod
    def from_matrix(cls, table: np.ndarray) -> 'FullData':
        """Split an (N, 43) table into its columns."""
        table = np.atleast_2d(np.asarray(table, dtype=float))
        if table.shape[1] != N_COLUMNS:
            raise ValueError(
                f'FullData rows need {N_COLUMNS} columns (time, q1, q2, qd1, qd2, '
                f'qdd1, qdd2 of 7 joints), got {table.shape[1]}'
            )
        blocks = [table[:, 1 + k * DOF : 1 + (k + 1) * DOF] for k in range(6)]
        return cls(table[:, 0], *blocks)

    def arm(self, index: int) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(positions, velocities, accelerations) of arm 0 (q1) or arm 1 (q2)."""
        if index == 0:
            return self.q1, self.qd1, self.qdd1
        if index == 1:
            return self.q2, self.qd2, self.qdd2
        raise ValueError(f'arm index must be 0 or 1, got {index}')


def read_full_data(path: os.PathLike | str) -> FullData:
    """Read a ``FullData.txt`` table (whitespace, comma or semicolon separated)."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f'no such file: {path}')
    text = path.read_text().replace(',', ' ').replace(';', ' ')
    rows = [line.split() for line in text.splitlines() if line.strip() and not line.lstrip().startswith(('%', '#'))]
    if not rows:
        raise ValueError(f'{path} holds no samples')
    widths = {len(r) for r in rows}
    if widths != {N_COLUMNS}:
        raise ValueError(f'{path}: every row needs {N_COLUMNS} numbers, found row widths {sorted(widths)}')
    try:
        table = np.array(rows, dtype=float)
    except ValueError as err:
        raise ValueError(f'{path}: non-numeric entry ({err})') from None
    return FullData.from_matrix(table)


def write_full_data(path: os.PathLike | str, data: FullData) -> None:
    """Write ``data`` as ``FullData.txt`` (17 significant digits, so reading back is exact)."""
    path = Path(path)
    if path.exists():
        raise ValueError(f'{path} already exists; refusing to overwrite')
    np.savetxt(path, data.matrix(), fmt='%.17g', delimiter=' ')


def _time_fields(t_ns: int) -> Dict[str, int]:
    return {'sec': t_ns // 1_000_000_000, 'nanosec': t_ns % 1_000_000_000}


def full_data_to_mcap(
    data: FullData,
    out_path: os.PathLike | str,
    *,
    arms: Sequence[str] = ARMS,
    start_time_ns: int = 0,
    joint_names: Sequence[str] = WAM_JOINT_NAMES,
    compression: str = 'zstd',
) -> Dict[str, int]:
    """Write both arms of ``data`` to MCAP; sample time t is stamped ``start_time_ns + t``.

    Returns the per-topic message counts.
    """
    if len(arms) != 2 or len(set(arms)) != 2:
        raise ValueError(f'need two distinct arm names, got {list(arms)}')
    if len(joint_names) != DOF:
        raise ValueError(f'need {DOF} joint names, got {len(joint_names)}')
    if start_time_ns < 0 or start_time_ns + data.t[0] * 1e9 < 0:
        raise ValueError('sample times must not fall before the epoch')
    stamps = start_time_ns + np.round(data.t * 1e9).astype(np.int64)
    names = list(joint_names)
    with McapRecordingWriter(out_path, compression=compression) as writer:
        topics = []
        for arm in arms:
            js, acc = driver.topic(arm, driver.JOINT_STATES), driver.topic(arm, 'joint_accelerations')
            writer.add_topic(js, JOINT_STATE_TYPE)
            writer.add_topic(acc, ACCELERATION_TYPE)
            topics.append((js, acc))
        for i, stamp in enumerate(stamps.tolist()):
            rel = stamp - start_time_ns
            for k, (js, acc) in enumerate(topics):
                q, qd, qdd = data.arm(k)
                writer.write_message(
                    js,
                    {
                        'header': {'stamp': _time_fields(stamp), 'frame_id': ''},
                        'name': names,
                        'position': q[i].tolist(),
                        'velocity': qd[i].tolist(),
                        'effort': [],
                    },
                    stamp,
                )
                writer.write_message(
                    acc,
                    {
                        'positions': [],
                        'velocities': [],
                        'accelerations': qdd[i].tolist(),
                        'effort': [],
                        'time_from_start': _time_fields(rel),
                    },
                    stamp,
                )
        return writer.topic_counts


def _arm_series(
    path: Path, arm: str, joint_names: Sequence[str]
) -> Tuple[np.ndarray, np.ndarray, Optional[np.ndarray], Optional[np.ndarray]]:
    """(stamps ns, q, qd or None, qdd or None) of one arm, columns in ``joint_names`` order."""
    js, acc = driver.topic(arm, driver.JOINT_STATES), driver.topic(arm, 'joint_accelerations')
    stamps, q, qd, acc_by_log, logs = [], [], [], {}, []
    for rec in read_messages(path, topics=[js, acc]):
        msg = rec.message
        if rec.topic == acc:
            acc_by_log[rec.log_time] = np.asarray(msg.accelerations, dtype=float)
            continue
        names = list(msg.name)
        if sorted(names) != sorted(joint_names):
            raise ValueError(f'{js}: joints {names} are not {list(joint_names)}')
        order = [names.index(n) for n in joint_names]
        stamps.append(int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec))
        logs.append(rec.log_time)
        q.append(np.asarray(msg.position, dtype=float)[order])
        v = np.asarray(msg.velocity, dtype=float)
        qd.append(v[order] if v.size == len(order) else None)
    if len(q) < 2:
        raise ValueError(f'{path}: fewer than 2 messages on {js}')
    vel = None if any(v is None for v in qd) else np.vstack(qd)
    accs = [acc_by_log.get(t) for t in logs]
    qdd = None
    if all(a is not None and a.size == DOF for a in accs):
        qdd = np.vstack(accs)
    return np.asarray(stamps, dtype=np.int64), np.vstack(q), vel, qdd


def mcap_to_full_data(
    path: os.PathLike | str,
    *,
    arms: Sequence[str] = ARMS,
    start_time_ns: Optional[int] = 0,
    joint_names: Sequence[str] = WAM_JOINT_NAMES,
) -> FullData:
    """Rebuild the ``FullData`` table from an MCAP demonstration.

    The time column is the first arm's stamps minus ``start_time_ns`` (None: minus the first
    stamp).  The second arm is linearly interpolated onto the first arm's times when they
    differ.  Missing velocities or accelerations are central differences (docs/design.md §4.1).
    """
    path = Path(path)
    series = [_arm_series(path, arm, joint_names) for arm in arms]
    base = series[0][0]
    origin = int(base[0]) if start_time_ns is None else int(start_time_ns)
    t = (base - origin).astype(float) * 1e-9
    out = []
    for stamps, q, qd, qdd in series:
        ts = (stamps - origin).astype(float) * 1e-9
        if qd is None:
            qd = np.gradient(q, ts, axis=0)
        if qdd is None:
            qdd = np.gradient(qd, ts, axis=0)
        if not np.array_equal(stamps, base):
            q, qd, qdd = (np.column_stack([np.interp(t, ts, a[:, j]) for j in range(DOF)]) for a in (q, qd, qdd))
        out.append((q, qd, qdd))
    (q1, qd1, qdd1), (q2, qd2, qdd2) = out
    return FullData(t, q1, q2, qd1, qd2, qdd1, qdd2)


def convert_text_to_mcap(txt_path: os.PathLike | str, mcap_path: os.PathLike | str, **kwargs) -> Dict[str, int]:
    """``FullData.txt`` -> MCAP (keyword arguments as ``full_data_to_mcap``)."""
    return full_data_to_mcap(read_full_data(txt_path), mcap_path, **kwargs)


def convert_mcap_to_text(mcap_path: os.PathLike | str, txt_path: os.PathLike | str, **kwargs) -> FullData:
    """MCAP -> ``FullData.txt`` (keyword arguments as ``mcap_to_full_data``)."""
    data = mcap_to_full_data(mcap_path, **kwargs)
    write_full_data(txt_path, data)
    return data
