"""Demonstrations from files (docs/design.md §9.3 point 3): recorder MCAP or the thesis's FullData text.

Both become one Demonstration per arm on a common uniform grid, positions in
Barrett joint order; missing derivatives come from splines (docs/design.md §4.1).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, List, Mapping, Optional, Sequence, Tuple

import numpy as np

from wam_cell_description.kinematics import JOINT_NAMES
from wam_cell_description.trajectory_validation import DEFAULT_LIMIT_MARGIN, TimeScale, slowest, time_scale_needed
from wam_dmp_node.core.files.mcap_reader import read_messages
from wam_dmp_node.core.files.mcap_types import JOINT_STATE_TYPE, canonical_type_name
from wam_dmp_node.core.learning.demonstration import Demonstration, resample

DEFAULT_DT = 0.01


def _on_grid(demos: dict[str, Demonstration], dt: float) -> dict[str, Demonstration]:
    """Resample every arm to dt over the time span all arms share."""
    start = max(d.t[0] for d in demos.values())
    end = min(d.t[-1] for d in demos.values())
    if end - start < 2 * dt:
        raise ValueError(f"the arms' recordings overlap for only {max(end - start, 0.0):.3f} s")
    out = {}
    for arm, demo in demos.items():
        keep = (demo.t >= start - 1e-12) & (demo.t <= end + 1e-12)
        trimmed = Demonstration(
            demo.t[keep] - start,
            demo.positions[keep],
            demo.velocities[keep],
            demo.accelerations[keep],
            demo.joint_names,
        )
        out[arm] = resample(trimmed, dt)
    return out


def demonstration_from_samples(
    t: np.ndarray,
    positions: np.ndarray,
    joint_names: Sequence[str],
    dt: float = DEFAULT_DT,
    velocities: np.ndarray | None = None,
    start: float | None = None,
) -> Demonstration:
    """Recorded joint states (stamps with jitter, repeats) -> a Demonstration on a uniform dt grid.

    Positions, and the recorded velocities when the driver sends them, are interpolated onto the
    grid; what is missing comes from central differences there (docs/design.md §4.1). An interpolating
    spline through every raw sample would turn timestamp jitter into huge derivatives. The grid
    starts at ``start`` (default: the first sample), so several arms share one time origin.
    """
    t = np.asarray(t, dtype=float)
    keep = np.concatenate(([True], np.diff(t) > 0))
    origin = t[keep][0] if start is None else float(start)
    t, positions = t[keep] - origin, np.asarray(positions, dtype=float)[keep]
    if not np.isfinite(dt) or dt <= 0.0:
        raise ValueError(f'dt must be positive, got {dt}')
    steps = int(np.floor(t[-1] / dt + 1e-9)) + 1
    if steps < 3:
        raise ValueError(f'the recording spans {t[-1]:.3f} s: fewer than 3 samples at dt = {dt}')
    grid = dt * np.arange(steps)

    def on_grid(values: np.ndarray) -> np.ndarray:
        return np.column_stack([np.interp(grid, t, values[:, j]) for j in range(values.shape[1])])

    q = on_grid(positions)
    qd = (
        np.gradient(q, dt, axis=0, edge_order=2)
        if velocities is None
        else on_grid(np.asarray(velocities, dtype=float)[keep])
    )
    return Demonstration(grid, q, qd, np.gradient(qd, dt, axis=0, edge_order=2), tuple(joint_names))


def time_scaled(
    demos: Mapping[str, Demonstration], dt: float = DEFAULT_DT, margin: float = DEFAULT_LIMIT_MARGIN
) -> tuple[dict[str, Demonstration], TimeScale]:
    """The demonstrations slowed down by one uniform factor to stay within the arm's limits, on the dt grid.

    Demonstrations are time-scaled, rollouts are not: t' = s t, velocities / s, accelerations / s^2
    (s from :func:`time_scale_needed`, the largest over the arms so they stay in step).
    """
    scale = slowest([time_scale_needed(d.t, d.positions, d.velocities, margin, d.joint_names) for d in demos.values()])
    if scale.factor <= 1.0:
        return dict(demos), scale
    s = scale.factor
    slowed = {
        arm: resample(Demonstration(d.t * s, d.positions, d.velocities / s, d.accelerations / s**2, d.joint_names), dt)
        for arm, d in demos.items()
    }
    return slowed, scale


def _reorder(names: Sequence[str], positions: np.ndarray, expected: Sequence[str]) -> np.ndarray:
    missing = [n for n in expected if n not in names]
    if missing:
        raise ValueError(f'recording lacks joints {missing} (has {list(names)})')
    return positions[:, [list(names).index(n) for n in expected]]


def load_mcap_demonstrations(
    path: str | Path,
    topics: Mapping[str, str],
    dt: float = DEFAULT_DT,
    joint_names: Mapping[str, Sequence[str]] | None = None,
) -> dict[str, Demonstration]:
    """Arm -> Demonstration from the JointState topics of a recording (arm -> topic).

    joint_names: arm -> the driver's names of its joints in Barrett order (default
    wam_j1..wam_j7); the demonstrations carry Barrett names.
    """
    raw = common_origin({arm: joint_state_samples(path, topic) for arm, topic in topics.items()})
    demos = {}
    for arm, (t, positions, velocities, _eff, names) in raw.items():
        driver_names = JOINT_NAMES if joint_names is None else joint_names[arm]
        demos[arm] = demonstration_from_samples(
            t,
            _reorder(names, positions, driver_names),
            JOINT_NAMES,
            dt,
            None if velocities is None else _reorder(names, velocities, driver_names),
            start=0.0,
        )
    return _on_grid(demos, dt)


def load_text_demonstrations(
    path: str | Path, dt: float = DEFAULT_DT, arms: Sequence[str] = ('left', 'right')
) -> dict[str, Demonstration]:
    """Arm -> Demonstration from a FullData.txt (arm 1 = left, arm 2 = right)."""
    from wam_dmp_node.core.files.thesis_text import read_full_data

    data = read_full_data(path)
    t = data.t - data.t[0]
    demos = {arm: Demonstration(t, *data.arm(i), tuple(JOINT_NAMES)) for i, arm in enumerate(arms)}
    return _on_grid(demos, dt)


def load_demonstrations(
    path: str | Path,
    topics: Mapping[str, str],
    dt: float = DEFAULT_DT,
    joint_names: Mapping[str, Sequence[str]] | None = None,
) -> dict[str, Demonstration]:
    """By extension: .mcap (recorder) or .txt (thesis text)."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f'demonstration file {path} does not exist')
    if path.suffix == '.mcap':
        return load_mcap_demonstrations(path, topics, dt, joint_names)
    if path.suffix == '.txt':
        return load_text_demonstrations(path, dt, tuple(topics))
    raise ValueError(f'unknown demonstration format {path.suffix!r}: use .mcap or .txt')


def _stamp_ns(stamp: Any) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def joint_state_samples(
    path: os.PathLike | str, topic: str
) -> Tuple[np.ndarray, np.ndarray, Optional[np.ndarray], Optional[np.ndarray], List[str]]:
    """A JointState topic of an MCAP file as arrays: ``(t_ns, positions, velocities, efforts, names)``.

    ``t_ns`` (N,) int64: the header stamps when they are all set and non-decreasing, otherwise the
    log times; ``positions`` (N, n); ``velocities`` and ``efforts`` (N, n) or None when the
    messages carry none; columns ordered as ``names`` of the first message.
    """
    stamps, logs, pos, vel, eff = [], [], [], [], []
    names: List[str] = []
    for rec in read_messages(path, topics=[topic]):
        if canonical_type_name(rec.type_name) != JOINT_STATE_TYPE:
            raise ValueError(f'{topic} in {path} is {rec.type_name}, not {JOINT_STATE_TYPE}')
        msg = rec.message
        msg_names = list(msg.name)
        if not names:
            if not msg_names or len(set(msg_names)) != len(msg_names):
                raise ValueError(f'{topic}: joint names empty or repeated: {msg_names}')
            names = msg_names
        if sorted(msg_names) != sorted(names):
            raise ValueError(f'{topic}: joint names changed from {names} to {msg_names}')
        order = [msg_names.index(n) for n in names]
        p = np.asarray(msg.position, dtype=float)
        if p.shape != (len(names),):
            raise ValueError(f'{topic}: {len(p)} positions for {len(names)} joints')
        pos.append(p[order])
        v = np.asarray(msg.velocity, dtype=float)
        e = np.asarray(msg.effort, dtype=float)
        vel.append(v[order] if v.shape == (len(names),) else None)
        eff.append(e[order] if e.shape == (len(names),) else None)
        stamps.append(_stamp_ns(msg.header.stamp))
        logs.append(rec.log_time)
    if not pos:
        raise ValueError(f'no messages on {topic} in {path}')
    stamps_a = np.asarray(stamps, dtype=np.int64)
    logs_a = np.asarray(logs, dtype=np.int64)
    use_stamps = bool(np.all(stamps_a > 0) and np.all(np.diff(stamps_a) >= 0))
    t_ns = stamps_a if use_stamps else logs_a
    velocities = None if any(v is None for v in vel) else np.vstack(vel)
    efforts = None if any(e is None for e in eff) else np.vstack(eff)
    return t_ns, np.vstack(pos), velocities, efforts, names


def load_joint_state_demo(
    path: os.PathLike | str, topic: str
) -> Tuple[np.ndarray, np.ndarray, Optional[np.ndarray], Optional[np.ndarray], List[str]]:
    """Read a JointState demonstration from an MCAP file (docs/design.md §4.1 demonstration matrix).

    :func:`joint_state_samples` with ``t`` in seconds from the first sample.
    """
    t_ns, positions, velocities, efforts, names = joint_state_samples(path, topic)
    return (t_ns - t_ns[0]).astype(float) * 1e-9, positions, velocities, efforts, names


def common_origin(samples: Mapping[str, Tuple]) -> dict[str, Tuple]:
    """Several topics' :func:`joint_state_samples` with ``t`` in seconds from one origin.

    The origin is the latest first sample, where every topic has begun: each topic's recording
    starts when its subscription matched, and those moments differ (by tens of ms on a busy
    machine), so aligning each to its own first sample would shift the arms against each other.
    """
    origin = max(int(s[0][0]) for s in samples.values())
    return {key: ((s[0] - origin).astype(float) * 1e-9, *s[1:]) for key, s in samples.items()}
