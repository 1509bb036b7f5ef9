"""QoS of the cell's command topics (docs/design.md §9.4)."""

from __future__ import annotations

from rclpy.duration import Duration
from rclpy.qos import HistoryPolicy, LivelinessPolicy, QoSProfile, ReliabilityPolicy

# The lease every publisher of the cell's joint_trajectory commands offers: the driver adapter
# requests at most its command_lease (3 s by default) and stops a motion whose commanding node
# has not asserted its liveliness for that long (a crash, SIGKILL, a hang). 0.5 s was too short:
# under two CPU hogs a live learner missed it and its rollouts were stopped mid-motion.
COMMAND_LEASE = 2.0


def command_qos(lease: float = COMMAND_LEASE) -> QoSProfile:
    """Reliable, depth 10, automatic liveliness with ``lease`` seconds."""
    return QoSProfile(
        depth=10,
        reliability=ReliabilityPolicy.RELIABLE,
        history=HistoryPolicy.KEEP_LAST,
        liveliness=LivelinessPolicy.AUTOMATIC,
        liveliness_lease_duration=Duration(seconds=lease),
    )
