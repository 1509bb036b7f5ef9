"""A rollout worker's ExecuteRollouts fuzzed with the sim bridge's strategy (docs/design.md §11, docs/scaling.md).

The same requests as the bridge's execute_rollouts fuzz (test_fuzz_interfaces.rollout_requests),
against a ``rollout_worker`` in a namespace of its own: each is answered within its bound, a refusal
says why, an accepted batch has one finite result per rollout, the worker stays alive, and a valid
request afterwards still executes.
"""

from __future__ import annotations

import time

import numpy as np
import pytest
from fuzz_settings import ANSWER_BOUND, PER_POINT
from hypothesis import given
from ros_harness import ProcessGroup, wait_until
from test_fuzz_interfaces import WORK_BOUND, _arm_command, rollout_requests

from wam_bringup.cell_client import wait_answered
from wam_cell_description.kinematics import ARMS
from wam_learning_msgs.msg import BimanualTrajectory
from wam_learning_msgs.srv import ExecuteRollouts

SERVICE = '/fuzz_worker/execute_rollouts'


class Worker:
    """The running worker, a client of its service and the checks of every example."""

    def __init__(self, node, executor, proc, group: ProcessGroup) -> None:
        self.node, self.executor, self.proc, self.group = node, executor, proc, group
        self.client = node.create_client(ExecuteRollouts, SERVICE)

    def ask(self, request, bound: float):
        """(response, seconds) of a request that must be answered within ``bound``."""
        response, took = self._try(request, bound)
        if response is None:
            pytest.fail(f'{SERVICE}: no answer within {bound:g} s to {str(request)[:600]}')
        return response, took

    def wait_answering(self, timeout: float) -> bool:
        """Whether a refused request (no rollouts) comes back within ``timeout``: readiness is an answer."""
        return wait_answered(self.client, ExecuteRollouts.Request, timeout, self._wait_until)

    def _wait_until(self, predicate, timeout: float) -> bool:
        return wait_until(predicate, timeout, poll=lambda: self.executor.spin_once(timeout_sec=0.02))

    def _try(self, request, bound: float):
        started = time.monotonic()
        future = self.client.call_async(request)
        if not self._wait_until(future.done, bound):
            self.client.remove_pending_request(future)
            return None, bound
        return future.result(), time.monotonic() - started

    def alive(self) -> None:
        assert self.proc.poll() is None, f'the worker died:\n{self.group.log(self.proc)[-3000:]}'


@pytest.fixture(scope='module')
def worker(tmp_path_factory):
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    group = ProcessGroup(tmp_path_factory.mktemp('fuzz_worker_logs'))
    proc = group.start('wam_sim_bridge', 'rollout_worker', ros_args=('-r', '__ns:=/fuzz_worker'))
    context = rclpy.context.Context()
    rclpy.init(context=context)
    node = rclpy.create_node('fuzz_worker_client', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    fuzz = Worker(node, executor, proc, group)
    try:
        assert fuzz.wait_answering(60.0), group.log(proc)
        yield fuzz
        fuzz.alive()
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=context)
        group.stop_all()


def _valid_request() -> ExecuteRollouts.Request:
    return ExecuteRollouts.Request(rollouts=[BimanualTrajectory(left=_arm_command('valid'))], sample_dt=0.0)


@given(request=rollout_requests())
def test_worker_execute_rollouts(worker, fuzz_counts, request):
    response, took = worker.ask(request, WORK_BOUND['rollouts'])
    fuzz_counts('rollout_worker/execute_rollouts', response.success)
    if response.success:
        assert len(response.measured) == len(response.valid) == len(request.rollouts) == len(response.tracking_rms)
        for valid, measured, message in zip(response.valid, response.measured, response.rollout_messages):
            if valid:
                for arm in ARMS:
                    assert np.all(np.isfinite([p.positions for p in getattr(measured, arm).points]))
            else:
                assert message
    else:
        points = sum(len(r.left.points) + len(r.right.points) for r in request.rollouts)
        assert response.message and took <= ANSWER_BOUND + PER_POINT * points, f'{response.message[:200]}: {took:.2f} s'
        assert not response.measured and not response.valid
    worker.alive()
    # Whatever came before, the worker still serves a valid batch.
    after, _ = worker.ask(_valid_request(), WORK_BOUND['rollouts'])
    assert after.success and after.valid == [True], after.message
