"""Log lines per key at a bounded rate: a flood of bad requests must not become a flood of log lines.

Every line goes to stderr and to /rosout; at a thousand requests a second that costs a node more
than the requests (docs/design.md §11). Each key (an arm, say) may log a burst of ``burst`` lines,
then ``rate`` lines a second; the next line that is let through says how many were held back.
Where the count matters, the node publishes every event on a topic as well (its rejections).
"""

from __future__ import annotations

import time
from collections.abc import Callable


class RateLimitedLog:
    """A token bucket of log lines per key (``burst`` lines, refilled at ``rate`` lines per second)."""

    def __init__(self, burst: int = 20, rate: float = 5.0, clock: Callable[[], float] = time.monotonic) -> None:
        self.burst, self.rate, self.clock = float(burst), float(rate), clock
        self._buckets: dict[str, tuple[float, float, int]] = {}  # key -> (tokens, at, held back)

    def __call__(self, key: str, text: str) -> str | None:
        """``text`` to log now (with the count held back since the last one), or None while ``key`` is over its rate.

        The caller logs the line itself: rclpy's logger keys its state by the calling line, which must
        keep one severity.
        """
        now = self.clock()
        tokens, at, held = self._buckets.get(key, (self.burst, now, 0))
        tokens = min(self.burst, tokens + (now - at) * self.rate)
        if tokens < 1.0:
            self._buckets[key] = (tokens, now, held + 1)
            return None
        self._buckets[key] = (tokens - 1.0, now, 0)
        return text if held == 0 else f'{text} ({held} more like it not logged)'
