"""A recording as a robot (docs/design.md §10.2): ``/robot_description``, ``/tf_static`` and ``/tf``.

The cell's two-arm URDF (:func:`wam_cell_description.urdf.cell_urdf`) is stored once on
``/robot_description`` and the fixed transforms once on ``/tf_static``, both with the
transient-local QoS their publishers offer (robot_state_publisher, tf2's static broadcaster), so a
player or viewer that joins late still gets them; every joint-state sample of an arm (or every
``decimation``-th) adds one ``/tf`` message with that arm's seven moving transforms, stamped as the
sample.
"""

from __future__ import annotations

from typing import Any, Callable, Dict, Optional, Sequence

import numpy as np
from scipy.spatial.transform import Rotation

from wam_cell_description import driver_interface as driver
from wam_cell_description.frames import JOINT_TRANSLATIONS, ArmFrames, FrameTransform, static_transforms
from wam_cell_description.kinematics import ARMS, JOINT_NAMES, Cell
from wam_cell_description.urdf import cell_urdf

TF_TOPIC = '/tf'
TF_STATIC_TOPIC = '/tf_static'
ROBOT_DESCRIPTION_TOPIC = '/robot_description'
TOPICS = (ROBOT_DESCRIPTION_TOPIC, TF_STATIC_TOPIC, TF_TOPIC)
TF_TYPE = 'tf2_msgs/msg/TFMessage'
STRING_TYPE = 'std_msgs/msg/String'
# What tf2's broadcasters and robot_state_publisher offer.
TF_QOS: Dict[str, Any] = {'depth': 100}
LATCHED_QOS: Dict[str, Any] = {'depth': 1, 'durability': 'transient_local'}


def _stamp(ns: int) -> Dict[str, int]:
    return {'sec': int(ns) // 1_000_000_000, 'nanosec': int(ns) % 1_000_000_000}


def _tf_mapping(
    stamp_ns: int, parents: Sequence[str], children: Sequence[str], translations: np.ndarray, quaternions: np.ndarray
) -> Dict[str, Any]:
    """A ``tf2_msgs/TFMessage`` mapping: one transform per parent, child, translation and rotation (x y z w)."""
    header_stamp = _stamp(stamp_ns)
    return {
        'transforms': [
            {
                'header': {'stamp': header_stamp, 'frame_id': parent},
                'child_frame_id': child,
                'transform': {
                    'translation': dict(zip('xyz', map(float, translation))),
                    'rotation': dict(zip('xyzw', map(float, quat))),
                },
            }
            for parent, child, translation, quat in zip(parents, children, translations, quaternions)
        ]
    }


def tf_message(transforms: Sequence[FrameTransform], stamp_ns: int) -> Dict[str, Any]:
    """A ``tf2_msgs/TFMessage`` mapping of single (4x4) transforms, all stamped ``stamp_ns``."""
    if not transforms:
        return {'transforms': []}
    matrices = np.stack([t.matrix for t in transforms])
    return _tf_mapping(
        stamp_ns,
        [t.parent for t in transforms],
        [t.child for t in transforms],
        matrices[:, :3, 3],
        Rotation.from_matrix(matrices[:, :3, :3]).as_quat(),
    )


def joint_order(names: Sequence[str]) -> np.ndarray | None:
    """Indices putting a joint state's positions in wam_j1..7 order; None if its names are not those."""
    index = {name: i for i, name in enumerate(names)}
    if len(index) != len(names) or set(index) != set(JOINT_NAMES):
        return None
    return np.array([index[name] for name in JOINT_NAMES])


# (arm frames, stamp in ns, rotations (7, 4) x y z w) -> the serialized TFMessage of an arm's joints.
TfEncoder = Callable[[ArmFrames, int, np.ndarray], bytes]


def arm_tf_message(frames: ArmFrames, stamp_ns: int, quaternions: np.ndarray) -> Dict[str, Any]:
    """The ``tf2_msgs/TFMessage`` mapping of an arm's seven joint transforms."""
    return _tf_mapping(stamp_ns, frames.parents, frames.children, JOINT_TRANSLATIONS, quaternions)


class RobotFrameWriter:
    """Adds the cell's description and frames to an open recording (a McapRecordingWriter).

    ``encode_tf`` serializes an arm's /tf message; without it the writer's own CDR encoder
    serializes :func:`arm_tf_message` (a node passes rclpy's, which is several times faster).
    """

    def __init__(
        self, writer: Any, cell: Cell | None = None, decimation: int = 1, encode_tf: Optional[TfEncoder] = None
    ) -> None:
        if int(decimation) < 1:
            raise ValueError(f'the tf decimation must be at least 1, got {decimation}')
        self.cell = Cell() if cell is None else cell
        self.decimation = int(decimation)
        self._writer = writer
        self._samples = dict.fromkeys(ARMS, 0)
        self._arms = {arm: ArmFrames(arm) for arm in ARMS}
        self._encode = encode_tf
        writer.add_topic(ROBOT_DESCRIPTION_TOPIC, STRING_TYPE, [LATCHED_QOS])
        writer.add_topic(TF_STATIC_TOPIC, TF_TYPE, [LATCHED_QOS])
        self._tf_channel = writer.add_topic(TF_TOPIC, TF_TYPE, [TF_QOS])

    def write_static(self, log_time_ns: int) -> None:
        """The URDF and the fixed transforms, once, at the start of the recording."""
        self._writer.write_message(ROBOT_DESCRIPTION_TOPIC, {'data': cell_urdf(self.cell)}, log_time_ns)
        self._writer.write_message(TF_STATIC_TOPIC, tf_message(static_transforms(self.cell), log_time_ns), log_time_ns)

    def due(self, arm: str) -> bool:
        """Count one joint-state sample of ``arm``; True for every ``decimation``-th (the first too)."""
        count = self._samples[arm]
        self._samples[arm] = count + 1
        return count % self.decimation == 0

    def write_joint_state(
        self, arm: str, names: Sequence[str], positions: Sequence[float], stamp_ns: int, log_time_ns: int
    ) -> bool:
        """One arm's /tf from one joint-state sample; False (nothing written) if it has no pose.

        A sample whose names are not the arm's seven joints, or whose positions are not finite,
        is passed over.
        """
        order = joint_order(names)
        if order is None or len(positions) != len(order):
            return False
        q = np.asarray(positions, dtype=float)[order]
        if not np.isfinite(q).all():
            return False
        self._write_tf(arm, ArmFrames.quaternions(q), stamp_ns, log_time_ns)
        return True

    def write_motion(self, arm: str, positions: np.ndarray, stamps_ns: np.ndarray, log_times_ns: np.ndarray) -> None:
        """An arm's /tf along a sampled motion (positions (Nt, 7) in wam_j1..7 order)."""
        quaternions = ArmFrames.quaternions(positions)
        for k in range(0, positions.shape[0], self.decimation):
            self._write_tf(arm, quaternions[k], int(stamps_ns[k]), int(log_times_ns[k]))

    def _write_tf(self, arm: str, quaternions: np.ndarray, stamp_ns: int, log_time_ns: int) -> None:
        frames = self._arms[arm]
        if self._encode is None:
            self._writer.write_message(TF_TOPIC, arm_tf_message(frames, stamp_ns, quaternions), log_time_ns)
        else:
            self._writer.write(self._tf_channel, self._encode(frames, stamp_ns, quaternions), log_time_ns)


def joint_state_arms(topics: Sequence[str]) -> Dict[str, str]:
    """Joint-state topic -> arm, of the recorded topics that are an arm's joint states."""
    by_topic = {driver.topic(arm, driver.JOINT_STATES): arm for arm in ARMS}
    return {topic: by_topic[topic] for topic in topics if topic in by_topic}
