"""OrderedActionClient: an answer taken while its request is still being registered is not lost.

The race is forced, not hoped for: the client handle's send hands the answer to another thread, which
handles it (the executor's part) before the send returns, as a loaded machine's executor thread can.
"""

import asyncio
import threading

import pytest
from rclpy.action import ActionClient

from control_msgs.action import FollowJointTrajectory
from wam_cell_description.ros.actions import OrderedActionClient


class _AnsweringHandle:
    """The C client handle, whose goal, cancel and result requests are answered at once on another thread."""

    def __init__(self, client, handle) -> None:
        self.client, self.handle, self.sequence = client, handle, 0

    def __getattr__(self, name):
        return getattr(self.handle, name)

    def _answer(self, key: str, answer) -> int:
        self.sequence += 1
        handler = threading.Thread(target=asyncio.run, args=(self.client.execute({key: (self.sequence, answer)}),))
        handler.start()
        handler.join(0.3)  # as long as the plain client needs to drop the answer; the ordered one waits for it
        return self.sequence

    def send_goal_request(self, request) -> int:
        return self._answer('goal', FollowJointTrajectory.Impl.SendGoalService.Response(accepted=True))

    def send_result_request(self, request) -> int:
        return self._answer('result', FollowJointTrajectory.Impl.GetResultService.Response(status=4))


@pytest.mark.parametrize('client_class', [OrderedActionClient, ActionClient])
def test_an_answer_taken_during_its_send_completes_the_request(ros_node, client_class):
    client = client_class(ros_node, FollowJointTrajectory, '/ordered_test/follow_joint_trajectory')
    client._client_handle = _AnsweringHandle(client, client._client_handle)
    try:
        goal = client.send_goal_async(FollowJointTrajectory.Goal())
        ros_node.executor_for_test.spin_until_future_complete(
            goal, timeout_sec=1.0 if client_class is ActionClient else 5.0
        )
        if client_class is ActionClient:
            # rclpy's own client drops the answer: the request never completes (why the cell has its own).
            assert not goal.done()
            return
        assert goal.done() and goal.result().accepted
        result = goal.result().get_result_async()
        ros_node.executor_for_test.spin_until_future_complete(result, timeout_sec=5.0)
        assert result.done() and result.result().status == 4
    finally:
        client._client_handle = client._client_handle.handle
        client.destroy()
