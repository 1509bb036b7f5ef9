"""An action client whose answers cannot overtake their requests (docs/design.md §9.4).

rclpy's ``ActionClient`` (Jazzy) sends a goal, cancel or result request and only then records the
request's sequence number. An executor thread that takes the answer in between finds no such
request, logs "Ignoring unexpected goal response" and drops it: the request's future never
completes, and a caller waiting on it waits forever. That window is a few microseconds on an idle
machine and much longer on a loaded one. Here one lock covers each send with its registration, and
an answer is looked up only once no send holds the lock.
"""

from __future__ import annotations

import threading

from rclpy.action import ActionClient


class OrderedActionClient(ActionClient):
    """``rclpy.action.ActionClient`` with each request registered before its answer is handled."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self._sending = threading.RLock()

    def send_goal_async(self, goal, feedback_callback=None, goal_uuid=None):
        with self._sending:
            return super().send_goal_async(goal, feedback_callback, goal_uuid)

    def _cancel_goal_async(self, goal_handle):
        with self._sending:
            return super()._cancel_goal_async(goal_handle)

    def _get_result_async(self, goal_handle):
        with self._sending:
            return super()._get_result_async(goal_handle)

    async def execute(self, taken_data):
        # Not held while the answers are handled: a feedback or done callback may send again.
        with self._sending:
            pass
        await super().execute(taken_data)
