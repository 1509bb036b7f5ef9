"""A LearnEpisode action client in a process of its own, as `ros2 action send_goal --feedback` would be.

    learn_action_client.py '<goal as JSON, or a list of goals>' [--cancel-after N] [--cancel-on-stdin]

Prints one JSON line per event: "accepted" (or "rejected"), "feedback" per update, "cancel"
(the cancel response, with the update of the last feedback received), and "result" (the goal's
final status and the EpisodeResult's fields); goals of a list are sent one after the other. Exits 0
once every result is in, 1 on a timeout.
"""

import argparse
import json
import select
import sys
import time

import rclpy
from action_msgs.msg import GoalStatus
from rclpy.action import ActionClient

from wam_learning_msgs.action import LearnEpisode

STATUS = {
    GoalStatus.STATUS_SUCCEEDED: 'succeeded',
    GoalStatus.STATUS_CANCELED: 'canceled',
    GoalStatus.STATUS_ABORTED: 'aborted',
}


def emit(event: str, **fields) -> None:
    print(json.dumps({'event': event, **fields}), flush=True)


def run_goal(node, client: ActionClient, goal: LearnEpisode.Goal, args, deadline: float) -> bool:
    """Send one goal and follow it to its result (True), printing its events; False on a timeout."""
    feedback = []

    def on_feedback(message) -> None:
        progress = message.feedback.progress
        feedback.append(progress.update)
        emit('feedback', update=progress.update, state=progress.state, mean_reward=progress.mean_reward)

    sent = client.send_goal_async(goal, feedback_callback=on_feedback)
    rclpy.spin_until_future_complete(node, sent, timeout_sec=max(0.0, deadline - time.monotonic()))
    handle = sent.result()
    if handle is None or not handle.accepted:
        emit('rejected')
        return False
    emit('accepted')
    result = handle.get_result_async()
    cancelled = False
    while not result.done() and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.05)
        wants_cancel = args.cancel_after and len(feedback) >= args.cancel_after
        if args.cancel_on_stdin and select.select([sys.stdin], [], [], 0)[0]:
            sys.stdin.readline()
            wants_cancel = True
        if wants_cancel and not cancelled:
            cancelled = True
            answer = handle.cancel_goal_async()
            rclpy.spin_until_future_complete(node, answer, timeout_sec=10.0)
            goals = answer.result().goals_canceling if answer.result() else []
            emit('cancel', accepted=len(goals) == 1, last_feedback=feedback[-1] if feedback else 0)
    if not result.done():
        emit('timeout')
        return False
    outcome = result.result()
    r = outcome.result.result
    emit(
        'result',
        status=STATUS.get(outcome.status, str(outcome.status)),
        state=r.state,
        message=r.message,
        task=r.task,
        episode_id=r.episode_id,
        updates_done=r.updates_done,
        rollouts_done=r.rollouts_done,
        mean_rewards=list(r.mean_rewards),
        learned_arms=list(r.learned_arms),
        output_dir=r.output_dir,
    )
    return True


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument('goal')
    parser.add_argument('--cancel-after', type=int, default=0, help='cancel after this many feedback messages')
    parser.add_argument('--cancel-on-stdin', action='store_true', help='cancel when a line arrives on stdin')
    parser.add_argument('--timeout', type=float, default=120.0)
    args = parser.parse_args()
    rclpy.init()
    node = rclpy.create_node('learn_action_client')
    client = ActionClient(node, LearnEpisode, '/learner/learn')
    deadline = time.monotonic() + args.timeout
    try:
        if not client.wait_for_server(timeout_sec=args.timeout):
            emit('no_server')
            return 1
        goals = json.loads(args.goal)
        for goal in goals if isinstance(goals, list) else [goals]:
            if not run_goal(node, client, LearnEpisode.Goal(**goal), args, deadline):
                return 1
        return 0
    finally:
        client.destroy()
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    sys.exit(main())
