"""A test-side client of the learner node: start, watch progress, latched result."""
import numpy as np
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from ros_harness import wait_answering, wait_until
from wam_learning_msgs.msg import EpisodeProgress, EpisodeResult
from wam_learning_msgs.srv import CancelEpisode, GetEpisodeStatus, StartEpisode

LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


class LearnerClient:
    def __init__(self, node, subscribe_result: bool = True) -> None:
        self.node = node
        self.progress: list = []
        self.results: list = []
        node.create_subscription(EpisodeProgress, '/learner/progress', self.progress.append, 100)
        if subscribe_result:
            self.subscribe_result()
        self.clients = {
            'start': node.create_client(StartEpisode, '/learner/start_episode'),
            'cancel': node.create_client(CancelEpisode, '/learner/cancel_episode'),
            'status': node.create_client(GetEpisodeStatus, '/learner/get_status'),
        }

    def subscribe_result(self) -> None:
        self.node.create_subscription(EpisodeResult, '/learner/episode_result', self.results.append, LATCHED)

    def spin(self) -> None:
        self.node.executor_for_test.spin_once(timeout_sec=0.05)

    def wait_ready(self, timeout: float = 30.0) -> bool:
        """Every service answers this client (ros_harness.wait_answering)."""
        refused = {'start': StartEpisode.Request(), 'cancel': CancelEpisode.Request(episode_id='no such episode'),
                   'status': GetEpisodeStatus.Request(episode_id='no such episode')}
        return all(wait_answering(self.clients[kind], request, timeout, self.spin) for kind, request in refused.items())

    def call(self, kind: str, request, timeout: float = 30.0):
        future = self.clients[kind].call_async(request)
        assert wait_until(future.done, timeout, self.spin), f'{kind} call timed out'
        return future.result()

    def start(self, **fields) -> StartEpisode.Response:
        return self.call('start', StartEpisode.Request(**fields))

    def wait_result(self, episode_id: str, timeout: float, seen: int = 0):
        """The next result of episode_id after the `seen` ones already received (a resumed episode keeps its id)."""
        found = lambda: [r for r in self.results if r.episode_id == episode_id][seen:]  # noqa: E731
        assert wait_until(lambda: bool(found()), timeout, self.spin), f'no result for {episode_id}'
        return found()[0]

    def updates(self, episode_id: str) -> list:
        return [p for p in self.progress if p.episode_id == episode_id and p.update > 0
                and p.state == EpisodeProgress.STATE_RUNNING]


def rewards(progress: list) -> np.ndarray:
    return np.array([p.mean_reward for p in progress])
