"""Driver-interface messages to arrays and back (docs/design.md §9.1).

Every JointState, JointTrajectory, PoseStamped and Path of the per-arm driver interface is
built or unpacked here; times go through rclpy's Time and Duration.
"""

from __future__ import annotations

import importlib
from typing import Sequence

import numpy as np
from builtin_interfaces.msg import Duration as DurationMsg
from builtin_interfaces.msg import Time as TimeMsg
from geometry_msgs.msg import PoseStamped, TransformStamped
from nav_msgs.msg import Path
from rclpy.duration import Duration
from rclpy.serialization import deserialize_message, serialize_message
from rclpy.time import Time
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from tf2_msgs.msg import TFMessage
from wam_cell_description.frames import JOINT_TRANSLATIONS, ArmFrames


def interface_class(type_name: str) -> type:
    """The Python class of an interface named ``package/msg|srv|action/Name``."""
    package, kind, name = type_name.split('/')
    return getattr(importlib.import_module(f'{package}.{kind}'), name)


def streamed_values(msg) -> tuple[list[float], list[float]]:
    """Set-point and rate limits of a WAM driver's real-time joint position command (either driver's type)."""
    values = msg.joint_states if hasattr(msg, 'joint_states') else msg.joints
    return list(values), list(msg.rate_limits)


def duration_msg(seconds: float) -> DurationMsg:
    """A builtin_interfaces/Duration, rounded to the nanosecond."""
    return Duration(nanoseconds=round(seconds * 1e9)).to_msg()


def duration_seconds(msg: DurationMsg) -> float:
    """Seconds of a builtin_interfaces/Duration."""
    return Duration.from_msg(msg).nanoseconds * 1e-9


def stamp_msg(seconds: float) -> TimeMsg:
    """A builtin_interfaces/Time at seconds (sim or wall time), rounded to the nanosecond."""
    return Time(nanoseconds=round(seconds * 1e9)).to_msg()


def stamp_seconds(msg: TimeMsg) -> float:
    """Seconds of a builtin_interfaces/Time."""
    return Time.from_msg(msg).nanoseconds * 1e-9


def trajectory_msg(
    joint_names: Sequence[str],
    times: Sequence[float],
    positions: np.ndarray,
    velocities: np.ndarray | None = None,
    accelerations: np.ndarray | None = None,
) -> JointTrajectory:
    """(N, d) arrays at times (N,) from the start -> JointTrajectory (zero stamp: start on receipt)."""
    points = []
    for i, t in enumerate(times):
        point = JointTrajectoryPoint(
            positions=np.asarray(positions[i], float).tolist(), time_from_start=duration_msg(float(t))
        )
        if velocities is not None:
            point.velocities = np.asarray(velocities[i], float).tolist()
        if accelerations is not None:
            point.accelerations = np.asarray(accelerations[i], float).tolist()
        points.append(point)
    return JointTrajectory(joint_names=list(joint_names), points=points)


def sampled_trajectory_msg(
    joint_names: Sequence[str],
    dt: float,
    positions: np.ndarray,
    velocities: np.ndarray | None = None,
    accelerations: np.ndarray | None = None,
) -> JointTrajectory:
    """(N, d) arrays sampled every dt -> JointTrajectory with time_from_start = i·dt."""
    return trajectory_msg(joint_names, dt * np.arange(len(positions)), positions, velocities, accelerations)


def trajectory_fields(
    msg: JointTrajectory,
) -> tuple[list[str], list[float], list[list[float]], list[list[float]], list[list[float]]]:
    """(names, times, positions, velocities, accelerations) as plain lists, ragged as sent."""
    points = msg.points
    return (
        list(msg.joint_names),
        [duration_seconds(p.time_from_start) for p in points],
        [list(p.positions) for p in points],
        [list(p.velocities) for p in points],
        [list(p.accelerations) for p in points],
    )


def trajectory_arrays(msg: JointTrajectory) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, np.ndarray | None]:
    """JointTrajectory -> (t, positions, velocities or None, accelerations or None); ValueError if ragged."""
    names, times, *channels = trajectory_fields(msg)
    d = len(names)
    if d == 0:
        raise ValueError('trajectory has no joint names')
    if not times:
        raise ValueError('trajectory has no points')
    arrays = []
    for field, rows in zip(('positions', 'velocities', 'accelerations'), channels):
        lengths = {len(row) for row in rows}
        if lengths == {0} and field != 'positions':
            arrays.append(None)
            continue
        if lengths != {d}:
            raise ValueError(f'every point needs {d} {field}, got lengths {sorted(lengths)}')
        arrays.append(np.array(rows, dtype=float))
    return (np.array(times), *arrays)


def trajectory_duration(msg: JointTrajectory) -> float:
    """time_from_start of the last point (0 for an empty trajectory)."""
    return duration_seconds(msg.points[-1].time_from_start) if msg.points else 0.0


def joint_state_arrays(msg: JointState, joint_names: Sequence[str]) -> tuple[np.ndarray, np.ndarray | None]:
    """Positions and velocities (or None when not sent) of joint_names, in that order.

    ValueError when the message lacks one of the joints or its arrays do not match its names
    (a combined joint_states topic of both arms carries other joints too).
    """
    names = list(msg.name)
    if len(msg.position) != len(names):
        raise ValueError(f'{len(names)} joint names but {len(msg.position)} positions')
    order = [names.index(n) for n in joint_names]
    q = np.asarray(msg.position, dtype=float)[order]
    qd = np.asarray(msg.velocity, dtype=float)[order] if len(msg.velocity) == len(names) else None
    return q, qd


def joint_state_sample(data: bytes) -> tuple[list[str], list[float], int]:
    """(names, positions, header stamp in ns) of a serialized JointState (a raw subscription's bytes)."""
    msg = deserialize_message(data, JointState)
    return list(msg.name), list(msg.position), Time.from_msg(msg.header.stamp).nanoseconds


class TfEncoder:
    """Serialized ``tf2_msgs/TFMessage`` of an arm's joint transforms (docs/design.md §10.2).

    One message per arm is kept and only its stamps and rotations change, so a sample costs a few
    field writes and one serialization.
    """

    def __init__(self) -> None:
        self._messages: dict[str, TFMessage] = {}

    def __call__(self, frames: ArmFrames, stamp_ns: int, quaternions: np.ndarray) -> bytes:
        msg = self._messages.get(frames.arm)
        if msg is None:
            msg = self._messages[frames.arm] = self._template(frames)
        stamp = Time(nanoseconds=int(stamp_ns)).to_msg()
        for transform, (x, y, z, w) in zip(msg.transforms, quaternions.tolist()):
            transform.header.stamp = stamp
            rotation = transform.transform.rotation
            rotation.x, rotation.y, rotation.z, rotation.w = x, y, z, w
        return serialize_message(msg)

    @staticmethod
    def _template(frames: ArmFrames) -> TFMessage:
        msg = TFMessage()
        for parent, child, (x, y, z) in zip(frames.parents, frames.children, JOINT_TRANSLATIONS.tolist()):
            transform = TransformStamped()
            transform.header.frame_id, transform.child_frame_id = parent, child
            translation = transform.transform.translation
            translation.x, translation.y, translation.z = x, y, z
            msg.transforms.append(transform)
        return msg


def renamed_joint_state(msg: JointState, source_names: Sequence[str], names: Sequence[str]) -> JointState:
    """The joints ``source_names`` of a JointState, in that order and renamed ``names`` (stamp and frame kept).

    ValueError when the message lacks one of them or its arrays do not match its names.
    """
    given = list(msg.name)
    if len(msg.position) != len(given):
        raise ValueError(f'{len(given)} joint names but {len(msg.position)} positions')
    order = [given.index(n) for n in source_names]
    out = JointState(header=msg.header, name=list(names))
    out.position = [msg.position[i] for i in order]
    if len(msg.velocity) == len(given):
        out.velocity = [msg.velocity[i] for i in order]
    if len(msg.effort) == len(given):
        out.effort = [msg.effort[i] for i in order]
    return out


def fill_joint_state(
    msg: JointState, stamp: TimeMsg, positions: np.ndarray, velocities: np.ndarray, efforts: np.ndarray
) -> None:
    """Refill a preallocated JointState (the 500 Hz loop reuses one message per arm)."""
    msg.header.stamp = stamp
    msg.position, msg.velocity, msg.effort = positions.tolist(), velocities.tolist(), efforts.tolist()


def fill_pose(msg: PoseStamped, stamp: TimeMsg, position: np.ndarray, quaternion_xyzw: np.ndarray) -> None:
    """Refill a preallocated PoseStamped."""
    msg.header.stamp = stamp
    p, o = msg.pose.position, msg.pose.orientation
    p.x, p.y, p.z = (float(c) for c in position)
    o.x, o.y, o.z, o.w = (float(c) for c in quaternion_xyzw)


def path_msg(times: np.ndarray, points: np.ndarray, frame_id: str) -> Path:
    """A nav_msgs/Path of positions (N, 3) stamped at times (N,) (identity orientations)."""
    msg = Path()
    msg.header.frame_id = frame_id
    if len(times):
        msg.header.stamp = stamp_msg(float(times[0]))
    for t, x in zip(times, points):
        pose = PoseStamped()
        pose.header.frame_id = frame_id
        pose.header.stamp = stamp_msg(float(t))
        pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = (float(c) for c in x)
        pose.pose.orientation.w = 1.0
        msg.poses.append(pose)
    return msg


def path_arrays(msg: Path) -> tuple[np.ndarray, np.ndarray]:
    """Stamps (N,) and positions (N, 3) of a Path."""
    times = np.array([stamp_seconds(p.header.stamp) for p in msg.poses], float)
    points = np.array([[p.pose.position.x, p.pose.position.y, p.pose.position.z] for p in msg.poses], float)
    return times, points.reshape(len(msg.poses), 3)
