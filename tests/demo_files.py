"""Demonstration files for tests: a task's synthetic demonstration, slowed down, as a recorder MCAP."""

from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from wam_dmp_node.core.files.mcap_writer import McapRecordingWriter
from wam_dmp_node.core.learning.tasks import get_task


def write_slow_demo(
    path: Path,
    task: str,
    stretch: float,
    topics: Mapping[str, str],
    joint_names: Mapping[str, Sequence[str]],
    rate: float = 250.0,
) -> dict:
    """Write arm -> JointState samples of the task's demo played `stretch` times slower; returns the demos."""
    demos = get_task(task).demonstrations()
    with McapRecordingWriter(path) as writer:
        for topic in set(topics.values()):
            writer.add_topic(topic, 'sensor_msgs/msg/JointState')
        first = next(iter(demos.values()))
        t_end = first.t[-1] * stretch
        for t in np.arange(0.0, t_end + 1e-9, 1.0 / rate):
            stamp = {'sec': int(t), 'nanosec': int(round((t - int(t)) * 1e9))}
            per_topic: dict = {}
            for arm, demo in demos.items():
                q = np.array([np.interp(t / stretch, demo.t, demo.positions[:, j]) for j in range(7)])
                msg = per_topic.setdefault(
                    topics[arm],
                    {
                        'header': {'stamp': stamp, 'frame_id': ''},
                        'name': [],
                        'position': [],
                        'velocity': [],
                        'effort': [],
                    },
                )
                msg['name'] += list(joint_names[arm])
                msg['position'] += q.tolist()
            for topic, msg in per_topic.items():
                writer.write_message(topic, msg, log_time_ns=1 + int(round(t * 1e9)))
    return demos
