"""The `dmp` node: DMP parameter sets to joint trajectories, demonstrations to parameter sets.

Services (docs/design.md §9.2):
  /dmp/generate_trajectory  wam_learning_msgs/srv/GenerateTrajectory
  /dmp/fit_demonstration    wam_learning_msgs/srv/FitDemonstration

Every request is checked against the max_* parameters before anything is allocated
(wam_dmp_node.ros.bounds); one request is served at a time and a second one meanwhile is
refused as busy at once, so no client waits behind another's long fit.
"""

import sys

import numpy as np
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.node import Node

from wam_cell_description.request_limits import (
    OneAtATime,
    RequestRefused,
    joint_values_within,
    readable_file,
    short_string,
)
from wam_cell_description.ros.node_main import run_node
from wam_cell_description.ros.parameters import RequestLimits, declare
from wam_cell_description.trajectory_validation import time_scale_needed
from wam_dmp_node.core.files.demo_sources import demonstration_from_samples, load_joint_state_demo
from wam_dmp_node.core.learning.demonstration import Demonstration, resample
from wam_dmp_node.core.learning.parameters import config_with_defaults, fit_parameters
from wam_dmp_node.ros.bounds import DMP_LIMITS, check_demonstration, check_names, check_parameters
from wam_dmp_node.ros.conversions import (
    demonstration_from_trajectory,
    parameters_from_msg,
    parameters_to_msg,
    rollout_to_msg,
)
from wam_learning_msgs.srv import FitDemonstration, GenerateTrajectory


class DmpNode(Node):
    """Thin wrapper of core.parameters and core.dmp behind two services."""

    def __init__(self) -> None:
        super().__init__('dmp')
        self.default_dt = declare(
            self,
            'default_dt',
            0.01,
            'resampling period (s) of demonstrations when a request gives dt = 0',
            low=0.001,
            high=1.0,
        )
        self.limits = RequestLimits(self, DMP_LIMITS)
        self.max_abs_position = declare(
            self,
            'max_abs_position',
            100.0,
            "largest |start|, |goal| and generated position (rad) of a joint that is not the arm's "
            '(wam_j1..wam_j7 are held to their joint limits)',
            low=1e-3,
            high=1e6,
        )
        self._serving = OneAtATime('dmp')
        group = ReentrantCallbackGroup()  # a second request is answered (busy) while one is served
        self.create_service(GenerateTrajectory, '~/generate_trajectory', self.generate_trajectory, callback_group=group)
        self.create_service(FitDemonstration, '~/fit_demonstration', self.fit_demonstration, callback_group=group)
        self.get_logger().info('dmp node ready: ~/generate_trajectory, ~/fit_demonstration')

    def generate_trajectory(
        self, request: GenerateTrajectory.Request, response: GenerateTrajectory.Response
    ) -> GenerateTrajectory.Response:
        try:
            with self._serving.claim():
                response.trajectories = self._generate(request.parameters)
        except (ValueError, ArithmeticError, MemoryError) as error:
            return self._refuse(response, str(error) or type(error).__name__)
        except Exception as error:  # noqa: BLE001 - no exception may escape a callback
            return self._refuse(response, f'{type(error).__name__}: {error}', unexpected=True)
        response.success = True
        response.message = f'{len(response.trajectories)} trajectories of {len(response.trajectories[0].points)} points'
        return response

    def _generate(self, sets) -> list:
        if not sets:
            raise RequestRefused('no parameter sets given')
        self.limits.check('max_parameter_sets', len(sets), 'parameter sets')
        total = sum(
            check_parameters(self.limits, self.max_abs_position, msg, f'parameter set {i}')
            for i, msg in enumerate(sets)
        )
        self.limits.check('max_total_steps', total, 'samples of all parameter sets')
        trajectories = []
        for index, msg in enumerate(sets):
            try:
                params = parameters_from_msg(msg)
                rollout = params.integrate()
                arrays = (rollout.positions, rollout.velocities, rollout.accelerations)
                if not all(np.all(np.isfinite(a)) for a in arrays):
                    raise RequestRefused('the trajectory is not finite (weights too large for this duration)')
                reach = float(np.max(np.abs(rollout.positions)))
                if reach > self.max_abs_position:
                    raise RequestRefused(
                        f'the trajectory reaches |position| {reach:.4g} rad, beyond {self.max_abs_position:g} '
                        '(parameter max_abs_position)'
                    )
                trajectories.append(rollout_to_msg(params.joint_names, params.dt, rollout))
            except (ValueError, ArithmeticError) as error:
                raise RequestRefused(f'parameter set {index}: {error}') from None
        return trajectories

    def fit_demonstration(
        self, request: FitDemonstration.Request, response: FitDemonstration.Response
    ) -> FitDemonstration.Response:
        try:
            with self._serving.claim():
                params, rms, scale, demo, config = self._fit(request)
        except (ValueError, OSError, KeyError, ArithmeticError, MemoryError) as error:
            return self._refuse(response, str(error) or type(error).__name__)
        except Exception as error:  # noqa: BLE001 - e.g. a corrupt file the reader did not expect
            return self._refuse(response, f'{type(error).__name__}: {error}', unexpected=True)
        response.success = True
        response.parameters = parameters_to_msg(params)
        response.rms_error = rms
        response.time_scale = scale.factor
        response.message = (
            f'fitted {len(params.joint_names)} joints x {config.num_basis} basis over '
            f'{demo.num_steps} samples; refit RMS {rms:.4g} rad'
        )
        if scale.factor > 1.0:
            response.message += f'; faster than the arm: play {scale.factor:.3f}x slower ({scale.describe()})'
            self.get_logger().info(response.message)
        return response

    def _fit(self, request: FitDemonstration.Request):
        self.limits.check('max_basis', request.num_basis, 'num_basis')
        config = config_with_defaults(
            request.num_basis, request.regularization, request.alpha_z, request.beta_z, request.alpha_x
        )
        dt = request.dt or self.default_dt
        if not 1e-4 <= dt <= 10.0:
            raise RequestRefused(f'dt must be in [0.0001, 10] s, got {dt!r}')
        demo = self._demonstration(request, dt)
        low, high = demo.positions.min(axis=0), demo.positions.max(axis=0)
        for which, values in (('smallest position', low), ('largest position', high)):
            joint_values_within(which, demo.joint_names, values, self.max_abs_position, 'max_abs_position')
        steps = int(round(demo.duration / dt)) + 1
        self.limits.check('max_trajectory_steps', steps, f'demonstration samples at dt {dt:g}')
        if not demo.is_uniform or abs(demo.dt - dt) > 1e-9:
            demo = resample(demo, dt)
        params, rms = fit_parameters(demo, config)
        if not np.isfinite(rms) or not np.all(np.isfinite(params.weights)):
            raise RequestRefused('the fit is not finite (a degenerate demonstration)')
        # A report: demonstrations are time-scaled where they are played (replay, the learner).
        scale = time_scale_needed(demo.t, demo.positions, demo.velocities, joint_names=demo.joint_names)
        return params, rms, scale, demo, config

    def _demonstration(self, request: FitDemonstration.Request, dt: float) -> Demonstration:
        max_chars = self.limits['max_string_length']
        if not request.mcap_file:
            check_demonstration(self.limits, request.demonstration, dt)
            return demonstration_from_trajectory(request.demonstration)
        short_string('mcap_file', request.mcap_file, max_chars, 'max_string_length')
        short_string('topic', request.topic, max_chars, 'max_string_length')
        if not request.topic:
            raise RequestRefused('mcap_file given without a topic')
        path = readable_file(request.mcap_file, self.limits['max_file_bytes'], 'max_file_bytes', 'mcap_file')
        t, positions, velocities, _efforts, names = load_joint_state_demo(path, request.topic)
        self.limits.check('max_demonstration_points', len(t), f'samples on {request.topic}')
        check_names(self.limits, 'recording', names)
        return demonstration_from_samples(t, positions, names, dt, velocities)

    def _refuse(self, response, message: str, unexpected: bool = False):
        # One call site per severity: rclpy refuses a call site whose severity changes between calls.
        if unexpected:
            self.get_logger().error(f'request refused: {message}')
        else:
            self.get_logger().warning(f'request refused: {message}')
        response.success = False
        response.message = message
        return response


def main(args=None) -> int:
    return run_node(DmpNode, args)


if __name__ == '__main__':
    sys.exit(main())
