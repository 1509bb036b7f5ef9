"""The ``rollout_worker`` node: the sim bridge's batch rollouts without a live cell (docs/scaling.md).

Serves ``<namespace>/execute_rollouts`` (wam_learning_msgs/srv/ExecuteRollouts), the same
service, checks and answers as ``/sim_bridge/execute_rollouts`` (rollout_service.py), with no
500 Hz loop and no driver interface. The batch runs in a process of its own with a private
PyBullet world (core.rollouts.RolloutWorker, the design of the bridge's physics process): the
node's executor and heap never share an interpreter with the physics, so a second request is
refused as *busy* at once while a batch runs. An arm a rollout leaves uncommanded holds
``hold_positions``.

Many workers, on this machine or others of the ROS domain, serve one learner, which splits
every batch among them (wam_dmp_node.ros.backends.SimBackend). Each needs its own namespace:
``--ros-args -r __ns:=/name``, or by default one made from the hostname and process id
(core.naming), so replicas of one container never collide.
"""

from __future__ import annotations

import os
import socket
import sys
from functools import partial

import numpy as np
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.node import Node

from wam_cell_description.ros.node_main import run_node
from wam_cell_description.ros.parameters import RequestLimits, declare, declare_cell

from .core.naming import worker_namespace
from .core.rollouts import RolloutEngine, RolloutWorker
from .core.world import ARMS, default_start
from .rollout_service import ROLLOUT_LIMITS, RolloutService


class RolloutWorkerNode(Node):
    """Executes rollout batches in a private physics world; nothing else."""

    def __init__(self, namespace: str = '') -> None:
        super().__init__('rollout_worker', namespace=namespace)
        p = partial(declare, self)
        arm_names = list(p('arms', list(ARMS), 'arms in the cell (left, right or both)'))
        rate = float(p('control_rate', 500.0, 'control rate of the rollouts (Hz)', low=10.0, high=2000.0))
        physics_rate = float(
            p('physics_rate', 1000.0, 'physics step rate (Hz), >= control_rate', low=10.0, high=10000.0)
        )
        cell = declare_cell(self)
        hold = [
            float(x)
            for x in p(
                'hold_positions',
                default_start().tolist(),
                'pose (rad) of an arm a rollout does not command: 7, or 7 per arm',
            )
        ]
        timeout = float(
            p('rollout_timeout', 600.0, 'longest wait for one execute_rollouts batch (s)', low=1.0, high=86400.0)
        )
        niceness = int(p('niceness', 0, 'nice increment of the physics process', low=0, high=19))
        in_process = not bool(
            p('rollout_worker_process', True, 'run batches in a child process (false: in this process)')
        )
        limits = RequestLimits(self, ROLLOUT_LIMITS)
        if physics_rate < rate:
            raise ValueError('need control_rate <= physics_rate')
        if len(hold) == 7:
            hold *= len(arm_names)
        if len(hold) != 7 * len(arm_names) or not np.all(np.isfinite(hold)):
            raise ValueError('hold_positions needs 7 finite values, or 7 per arm')
        substeps = max(1, int(round(physics_rate / rate)))
        world_kwargs = dict(cell=cell, arms=tuple(arm_names), time_step=1.0 / physics_rate, substeps=substeps)
        self._runner = RolloutEngine(**world_kwargs) if in_process else RolloutWorker(niceness, **world_kwargs)
        self._closing = False
        held = {arm: np.asarray(hold[7 * b : 7 * b + 7]) for b, arm in enumerate(arm_names)}
        self._service = RolloutService(
            self,
            'execute_rollouts',
            self._runner,
            limits,
            arm_names,
            substeps / physics_rate,
            timeout,
            lambda: held,
            lambda: self._closing,
            ReentrantCallbackGroup(),
        )
        self.get_logger().info(
            f'rollout worker: {self._service.service.srv_name}, arms {arm_names}, '
            f'{rate:g} Hz control over {physics_rate:g} Hz physics'
        )

    def destroy_node(self) -> None:
        self._closing = True
        self._runner.close()
        super().destroy_node()


def main(args=None) -> int:
    """Run a worker (wam_cell_description.ros.node_main.run_node); a ``__ns`` remapping overrides the default name."""
    namespace = worker_namespace(socket.gethostname(), os.getpid())
    return run_node(lambda: RolloutWorkerNode(namespace), args)


if __name__ == '__main__':
    sys.exit(main())
