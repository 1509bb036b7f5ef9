"""QoS of the cell's command topics (docs/design.md §9.4) and of its 500 Hz state topics."""

from __future__ import annotations

from rclpy.duration import Duration
from rclpy.qos import HistoryPolicy, LivelinessPolicy, QoSProfile, ReliabilityPolicy

# The lease every publisher of the cell's joint_trajectory commands offers: the driver adapter
# requests at most its command_lease (8 s by default) and stops a motion whose commanding node
# has not asserted its liveliness for that long (a crash, SIGKILL, a hang). The middleware asserts
# an automatic liveliness every 2/3 of the lease (rmw_fastrtps), so a live node has a third of it to
# spare: with 0.5 s and with 2 s, a live learner under two CPU hogs missed it and its rollouts were
# stopped mid-motion. A dead commander's motion stops within 6 s.
COMMAND_LEASE = 6.0

# Seconds of history a reliable writer and reader of a 500 Hz state topic keep: a reader held up
# that long catches up without a gap. With 2 s, fresh-clone runs on two cores lost 0.45 s and 1.2 s
# of a recorded demonstration (docs/design.md §9.5). (4 s was tried once before, when the driver
# adapter judged silence on the steady clock and took the delays of that run for a silent driver.)
STATE_HISTORY = 4.0


def state_qos(rate_hz: float) -> QoSProfile:
    """Reliable, keep-last STATE_HISTORY seconds of a topic published at ``rate_hz``."""
    return QoSProfile(
        depth=int(round(STATE_HISTORY * rate_hz)),
        reliability=ReliabilityPolicy.RELIABLE,
        history=HistoryPolicy.KEEP_LAST,
    )


def command_qos(lease: float = COMMAND_LEASE) -> QoSProfile:
    """Reliable, depth 10, automatic liveliness with ``lease`` seconds."""
    return QoSProfile(
        depth=10,
        reliability=ReliabilityPolicy.RELIABLE,
        history=HistoryPolicy.KEEP_LAST,
        liveliness=LivelinessPolicy.AUTOMATIC,
        liveliness_lease_duration=Duration(seconds=lease),
    )
