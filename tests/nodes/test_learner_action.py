"""The learner's LearnEpisode action (/learner/learn), driven by an rclpy ActionClient in a process of its own."""

import json
import pathlib
import sys

import numpy as np
from ros_harness import wait_until

from wam_dmp_node.core.learning import Episode, EpisodeConfig

CLIENT = pathlib.Path(__file__).with_name('learn_action_client.py')
# An episode long enough to be cancelled or overlapped: 500 updates of 200 rollouts.
LONG = dict(task='via_point', num_updates=500, rollouts_per_update=200, seed=5)
SHORT = dict(task='via_point', num_updates=3, rollouts_per_update=20, seed=3)


def send_goal(processes, goal, *args: str, stdin: bool = False):
    return processes.start_command(
        [sys.executable, str(CLIENT), json.dumps(goal), *args], label='learn_action_client', stdin=stdin
    )


def events(processes, proc) -> list:
    return [json.loads(line) for line in processes.log(proc).splitlines() if line.startswith('{')]


def finished(processes, proc, timeout: float) -> list:
    """The client's events once it has exited (bounded wait)."""
    assert wait_until(lambda: proc.poll() is not None, timeout), processes.log(proc)
    assert proc.returncode == 0, processes.log(proc)
    return events(processes, proc)


def result_of(evts: list) -> dict:
    results = [e for e in evts if e['event'] == 'result']
    assert len(results) == 1, evts
    return results[0]


def test_a_goal_runs_the_episode_with_progress_as_feedback(learner, processes):
    proc = send_goal(processes, SHORT)
    evts = finished(processes, proc, 90.0)
    assert evts[0]['event'] == 'accepted'
    feedback = [e['update'] for e in evts if e['event'] == 'feedback']
    assert feedback == [0, 1, 2, 3, 3]  # started, each update, and the final state
    result = result_of(evts)
    assert result['status'] == 'succeeded' and result['state'] == 'succeeded', result
    expected = [r.mean_reward for r in Episode(EpisodeConfig(**SHORT)).run()]
    np.testing.assert_allclose(result['mean_rewards'], expected, rtol=0, atol=1e-9)
    assert result['learned_arms'] == ['left'] and (pathlib.Path(result['output_dir']) / 'learned_motion.mcap').is_file()
    status = learner.call('status', episode_id=result['episode_id'])
    assert status.found and status.progress.state == 'succeeded'


def test_cancel_a_second_goal_and_the_service_share_one_episode_at_a_time(learner, processes):
    long_goal = send_goal(processes, LONG, '--cancel-on-stdin', stdin=True)
    assert wait_until(lambda: sum(e['event'] == 'feedback' for e in events(processes, long_goal)) >= 3, 60.0), (
        processes.log(long_goal)
    )

    # While it runs, a second goal is accepted and aborted with the reason; the service refuses too.
    second = finished(processes, send_goal(processes, SHORT), 60.0)
    refused = result_of(second)
    assert refused['status'] == 'aborted' and refused['state'] == 'refused', refused
    assert 'is running' in refused['message'] and refused['updates_done'] == 0
    response = learner.call('learn', **SHORT)
    assert not response.accepted and 'is running' in response.message

    long_goal.stdin.write(b'cancel\n')
    long_goal.stdin.flush()
    evts = finished(processes, long_goal, 60.0)
    cancel = next(e for e in evts if e['event'] == 'cancel')
    assert cancel['accepted']
    result = result_of(evts)
    assert result['status'] == 'canceled' and result['state'] == 'cancelled', result
    # Stopped within one batch of the cancel (the feedback in flight counted), the partial result kept.
    assert result['updates_done'] <= cancel['last_feedback'] + 2 < LONG['num_updates']
    assert len(result['mean_rewards']) == result['updates_done'] and result['learned_arms'] == ['left']
    assert (pathlib.Path(result['output_dir']) / 'learned_motion.mcap').is_file()

    # The other way round: a goal while a service-started episode runs is refused.
    started = learner.call('learn', **dict(LONG, num_updates=200))
    assert started.accepted, started.message
    during = result_of(finished(processes, send_goal(processes, SHORT), 60.0))
    assert during['state'] == 'refused' and started.episode_id in during['message']
    assert learner.call('cancel', episode_id=started.episode_id).success
    assert learner.wait_result(started.episode_id, 60.0).state == 'cancelled'


REFUSED = [
    (dict(task='no_such_task'), 'no_such_task'),
    (dict(task='via_point', num_updates=2**32 - 1, rollouts_per_update=2**32 - 1), 'max_updates'),
    (dict(task='x' * 100_000), 'max_string_length'),
    (dict(task='via_point', backend='warp'), 'unknown backend'),
    (dict(task='via_point', epsilon=float('nan')), 'epsilon'),
]


def test_goals_the_learner_cannot_run_are_aborted_with_the_reason(learner, processes, tmp_path):
    evts = finished(processes, send_goal(processes, [goal for goal, _ in REFUSED]), 60.0)
    results = [e for e in evts if e['event'] == 'result']
    assert len(results) == len(REFUSED) and not [e for e in evts if e['event'] == 'feedback']
    for result, (goal, reason) in zip(results, REFUSED):
        assert result['status'] == 'aborted' and result['state'] == 'refused', result
        assert reason in result['message'], (goal, result['message'])
        assert len(result['task']) <= 256  # a refused goal's text is not echoed whole
    assert not (tmp_path / 'episodes').exists() or not list((tmp_path / 'episodes').iterdir())
    assert not learner.call('status').found  # nothing was started
