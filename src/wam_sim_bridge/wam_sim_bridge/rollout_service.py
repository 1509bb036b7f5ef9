"""The ExecuteRollouts service over a rollout engine, shared by the sim bridge and the rollout worker.

docs/design.md §9.3 ("sim" backend) and §11: every request is bounded before anything is converted
(``ROLLOUT_LIMITS``), one batch is served at a time (a second is refused as *busy* at once), a
refused or failed batch answers ``success`` false with the reason, and no exception escapes the
callback. The batch runs in a child process (``RolloutWorker``) or, without one, in this process.
"""

from __future__ import annotations

import math
import time
from typing import Callable, Mapping

import numpy as np
from rclpy.node import Node

from wam_cell_description import kinematics as kin
from wam_cell_description.request_limits import OneAtATime, RequestRefused
from wam_cell_description.ros.conversions import trajectory_fields, trajectory_msg
from wam_cell_description.ros.parameters import COMMAND_LIMITS, RequestLimits, checked_command
from wam_cell_description.trajectory_validation import TrajectoryRejected
from wam_learning_msgs.msg import BimanualTrajectory
from wam_learning_msgs.srv import ExecuteRollouts

from .core.rollouts import ArmCommand, RolloutEngine, RolloutWorker

ROLLOUT_LIMITS = {
    'max_rollouts_per_batch': (256, 'rollouts in one execute_rollouts request'),
    **COMMAND_LIMITS,
    'max_batch_seconds': (1800, 'simulated seconds of one execute_rollouts batch (sum over its rollouts)'),
}


class RolloutService:
    """``execute_rollouts`` of one node: checks, conversion, the batch in ``runner``, the answer."""

    def __init__(
        self,
        node: Node,
        name: str,
        runner: RolloutWorker | RolloutEngine,
        limits: RequestLimits,
        arm_names: list[str],
        dt: float,
        timeout: float,
        hold: Callable[[], Mapping[str, np.ndarray]],
        closing: Callable[[], bool],
        callback_group=None,
    ) -> None:
        """``hold()`` gives the pose of each arm a rollout leaves uncommanded; ``closing()`` is true at shutdown."""
        self.node, self.runner, self.limits, self.arm_names = node, runner, limits, list(arm_names)
        self.dt, self.timeout, self.hold, self.closing = dt, timeout, hold, closing
        self._slot = OneAtATime('execute_rollouts')
        self.service = node.create_service(ExecuteRollouts, name, self._execute, callback_group=callback_group)

    def _execute(self, request, response):
        try:
            with self._slot.claim():
                self._fill(request, response)
        except Exception as exc:
            response.success = False
            response.message = str(exc) if isinstance(exc, RequestRefused) else f'{type(exc).__name__}: {exc}'
            response.measured, response.tracking_rms, response.valid, response.rollout_messages = [], [], [], []
            logger = self.node.get_logger()
            if isinstance(exc, (RequestRefused, TrajectoryRejected)):
                logger.warning(f'execute_rollouts refused: {response.message}')
            elif self.node.context.ok() and not self.closing():
                logger.error(f'execute_rollouts failed: {response.message}')
            else:  # shutting down: the batch was cut short on purpose
                logger.info(f'execute_rollouts stopped by shutdown: {response.message}')
        return response

    def _checked_batch(self, request) -> tuple[list[dict], float]:
        """The request's rollouts as engine commands and its sample_dt; RequestRefused before any conversion."""
        if len(request.rollouts) == 0:
            raise RequestRefused('no rollouts in the request')
        self.limits.check('max_rollouts_per_batch', len(request.rollouts), 'rollouts')
        sample_dt = float(request.sample_dt)
        if not math.isfinite(sample_dt) or sample_dt < 0:
            raise RequestRefused(f'sample_dt must be finite and >= 0, got {sample_dt}')
        if 0 < sample_dt < self.dt:
            raise RequestRefused(f'sample_dt {sample_dt:g} is shorter than the control period {self.dt:g} s')
        simulated = 0.0
        for index, r in enumerate(request.rollouts):
            arms = [arm for arm in ('left', 'right') if len(getattr(r, arm).points) > 0]
            if not arms:
                raise RequestRefused(f'rollout {index} has no points for either arm')
            missing = [arm for arm in arms if arm not in self.arm_names]
            if missing:
                raise RequestRefused(f'rollout {index} commands {missing[0]}, an arm this cell lacks')
            longest = max(checked_command(getattr(r, arm), self.limits, f'rollout {index} {arm}') for arm in arms)
            if sample_dt > longest > 0.0:
                raise RequestRefused(f'sample_dt {sample_dt:g} s is longer than rollout {index} ({longest:g} s)')
            simulated += longest
        self.limits.check('max_batch_seconds', simulated, 'simulated seconds of the batch')
        batch = []
        for r in request.rollouts:
            rollout = {}
            for arm in ('left', 'right'):
                traj = getattr(r, arm)
                if len(traj.points) > 0:
                    rollout[arm] = ArmCommand(*trajectory_fields(traj))
            batch.append(rollout)
        return batch, sample_dt

    def _fill(self, request, response) -> None:
        batch, sample_dt = self._checked_batch(request)
        hold = dict(self.hold())
        # Said before the batch runs, so a watcher (a test, an operator) knows a batch is under way.
        self.node.get_logger().info(f'executing {len(batch)} rollouts')
        t0 = time.monotonic()
        if isinstance(self.runner, RolloutWorker):
            results = self.runner.run(batch, sample_dt, hold, timeout=self.timeout)
        else:
            results = self.runner.run(batch, sample_dt, hold)
        for res in results:
            out = BimanualTrajectory()
            if res.valid:
                for arm in self.arm_names:
                    setattr(
                        out, arm, trajectory_msg(kin.JOINT_NAMES, res.times, res.positions[arm], res.velocities[arm])
                    )
            response.measured.append(out)
            response.tracking_rms.append(float(res.tracking_rms) if res.valid else float('nan'))
            response.valid.append(bool(res.valid))
            response.rollout_messages.append(res.message)
        n_ok = sum(r.valid for r in results)
        response.success = True
        response.message = f'{n_ok}/{len(results)} rollouts executed in {time.monotonic() - t0:.2f} s'
