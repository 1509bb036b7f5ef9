"""One client of the running cell.

The services of the recorder, the dmp node, the learner and the sim bridge behind plain methods,
with the learner's progress and results collected.

Used by ``make demo`` and the tests (as a robot-learning script would use it)::

    client = CellClient()                       # its own node and executor
    client.wait_answering(['record', 'stop', 'fit', 'learn'], timeout=60.0)
    client.call('record', path='demo.mcap')
    ...
    result = client.wait_result(client.call('learn', task='via_point').episode_id, timeout=600.0)
    client.close()

Readiness is an answer, not a discovered server: ``service_is_ready()`` sees the server's request
reader, but its reply writer can match this client later and a reply sent before that is lost. So
:func:`wait_answered` (and :meth:`CellClient.wait_answering`, for the cell's services) sends a
request the server refuses (changing nothing) until one comes back.
"""

from __future__ import annotations

import time
from typing import Any, Callable, Iterable

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_srvs.srv import Trigger

from wam_learning_msgs.msg import EpisodeProgress, EpisodeResult
from wam_learning_msgs.srv import (
    CancelEpisode,
    ExecuteRollouts,
    FitDemonstration,
    GenerateTrajectory,
    GetEpisodeStatus,
    StartEpisode,
    StartRecording,
)

LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
NO_EPISODE = 'no such episode'

# kind -> (type, service name, a request the server refuses without changing anything).
SERVICES: dict[str, tuple[type, str, Callable[[], Any]]] = {
    'record': (StartRecording, '/recorder/start', lambda: StartRecording.Request(path='/')),
    'stop': (Trigger, '/recorder/stop', Trigger.Request),  # refused while not recording
    'generate': (GenerateTrajectory, '/dmp/generate_trajectory', GenerateTrajectory.Request),
    'fit': (FitDemonstration, '/dmp/fit_demonstration', FitDemonstration.Request),
    'learn': (StartEpisode, '/learner/start_episode', StartEpisode.Request),
    'cancel': (CancelEpisode, '/learner/cancel_episode', lambda: CancelEpisode.Request(episode_id=NO_EPISODE)),
    'status': (GetEpisodeStatus, '/learner/get_status', lambda: GetEpisodeStatus.Request(episode_id=NO_EPISODE)),
    'rollouts': (ExecuteRollouts, '/sim_bridge/execute_rollouts', ExecuteRollouts.Request),
}


def wait_answered(
    client: Any,
    refused_request: Callable[[], Any],
    timeout: float,
    wait_until: Callable[[Callable[[], bool], float], bool],
) -> bool:
    """True once ``client``'s server has answered a ``refused_request()`` within timeout (s).

    ``wait_until(predicate, seconds)`` spins the client's node; a request unanswered for 2 s is
    withdrawn and sent again (its reply may have gone to a writer not yet matched).
    """
    deadline = time.monotonic() + timeout
    if not wait_until(client.service_is_ready, timeout):
        return False
    while (remaining := deadline - time.monotonic()) > 0.0:
        future = client.call_async(refused_request())
        if wait_until(future.done, min(2.0, remaining)):
            return True
        client.remove_pending_request(future)
    return False


class CellClient:
    """Calls the cell's services and follows the learner; every wait is bounded."""

    def __init__(
        self, node: Node | None = None, spin: Callable[[], None] | None = None, kinds: Iterable[str] = tuple(SERVICES)
    ) -> None:
        """Use ``node`` (spun by ``spin()``), or a node and executor of its own when none is given."""
        self._owns_node = node is None
        if node is None:
            import rclpy
            from rclpy.executors import SingleThreadedExecutor

            if not rclpy.ok():
                rclpy.init()
            node = rclpy.create_node('cell_client')
            self._executor = SingleThreadedExecutor()
            self._executor.add_node(node)
            spin = lambda: self._executor.spin_once(timeout_sec=0.05)  # noqa: E731
        if spin is None:
            raise ValueError('a node given without a spin function')
        self.node, self._spin = node, spin
        self.progress: list[EpisodeProgress] = []
        self.results: list[EpisodeResult] = []
        node.create_subscription(EpisodeProgress, '/learner/progress', self.progress.append, 100)
        node.create_subscription(EpisodeResult, '/learner/episode_result', self.results.append, LATCHED)
        self.clients = {kind: node.create_client(SERVICES[kind][0], SERVICES[kind][1]) for kind in kinds}

    def spin_once(self) -> None:
        """Process pending callbacks (replies, progress, results) for up to 50 ms."""
        self._spin()

    def wait_until(
        self, predicate: Callable[[], bool], timeout: float, what: str = '', alive: Callable[[], bool] = lambda: True
    ) -> bool:
        """Spin until predicate() holds; False after timeout (s) or as soon as alive() is false."""
        deadline = time.monotonic() + timeout
        while not predicate():
            if time.monotonic() > deadline or not alive():
                return False
            self._spin()
        return True

    def wait_answering(self, kinds: Iterable[str], timeout: float) -> bool:
        """True once each named service has answered one refused request, all within timeout (s)."""
        deadline = time.monotonic() + timeout
        return all(
            wait_answered(self.clients[kind], SERVICES[kind][2], deadline - time.monotonic(), self.wait_until)
            for kind in kinds
        )

    def call(self, kind: str, timeout: float = 60.0, alive: Callable[[], bool] = lambda: True, **fields) -> Any:
        """Send a request built from fields and return the response; TimeoutError when none comes."""
        client = self.clients[kind]
        future = client.call_async(SERVICES[kind][0].Request(**fields))
        if not self.wait_until(future.done, timeout, alive=alive):
            client.remove_pending_request(future)
            raise TimeoutError(f'{client.srv_name}: no answer within {timeout:.0f} s')
        return future.result()

    def results_of(self, episode_id: str) -> list[EpisodeResult]:
        """The results received for an episode (a resumed episode keeps its id)."""
        return [r for r in self.results if r.episode_id == episode_id]

    def wait_result(
        self, episode_id: str, timeout: float, seen: int = 0, alive: Callable[[], bool] = lambda: True
    ) -> EpisodeResult:
        """The next result of episode_id after the ``seen`` ones already received."""
        if not self.wait_until(lambda: len(self.results_of(episode_id)) > seen, timeout, alive=alive):
            raise TimeoutError(f'no result for episode {episode_id} within {timeout:.0f} s')
        return self.results_of(episode_id)[seen]

    def updates(self, episode_id: str) -> list[EpisodeProgress]:
        """The episode's progress messages of completed updates, in order."""
        return [
            p
            for p in self.progress
            if p.episode_id == episode_id and p.update > 0 and p.state == EpisodeProgress.STATE_RUNNING
        ]

    def close(self) -> None:
        """Destroy the clients; with a node of its own, the node and executor too."""
        for client in self.clients.values():
            self.node.destroy_client(client)
        if self._owns_node:
            import rclpy

            self._executor.shutdown()
            self.node.destroy_node()
            rclpy.try_shutdown()
