"""The `dmp` node: DMP parameter sets to joint trajectories, demonstrations to parameter sets.

Services (docs/design.md §9.2):
  /dmp/generate_trajectory  wam_learning_msgs/srv/GenerateTrajectory
  /dmp/fit_demonstration    wam_learning_msgs/srv/FitDemonstration
"""

import sys

from rclpy.node import Node

from wam_cell_description.ros.node_main import run_node
from wam_cell_description.ros.parameters import declare
from wam_cell_description.trajectory_validation import time_scale_needed
from wam_dmp_node.core.files.demo_sources import demonstration_from_samples, load_joint_state_demo
from wam_dmp_node.core.learning.demonstration import Demonstration, resample
from wam_dmp_node.core.learning.parameters import config_with_defaults, fit_parameters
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
        self.create_service(GenerateTrajectory, '~/generate_trajectory', self.generate_trajectory)
        self.create_service(FitDemonstration, '~/fit_demonstration', self.fit_demonstration)
        self.get_logger().info('dmp node ready: ~/generate_trajectory, ~/fit_demonstration')

    def generate_trajectory(
        self, request: GenerateTrajectory.Request, response: GenerateTrajectory.Response
    ) -> GenerateTrajectory.Response:
        if not request.parameters:
            return self._refuse(response, 'no parameter sets given')
        trajectories = []
        for index, msg in enumerate(request.parameters):
            try:
                params = parameters_from_msg(msg)
                trajectories.append(rollout_to_msg(params.joint_names, params.dt, params.integrate()))
            except (ValueError, ArithmeticError) as error:
                return self._refuse(response, f'parameter set {index}: {error}')
        response.success = True
        response.trajectories = trajectories
        response.message = f'{len(trajectories)} trajectories of {len(trajectories[0].points)} points'
        return response

    def fit_demonstration(
        self, request: FitDemonstration.Request, response: FitDemonstration.Response
    ) -> FitDemonstration.Response:
        try:
            config = config_with_defaults(
                request.num_basis, request.regularization, request.alpha_z, request.beta_z, request.alpha_x
            )
            dt = request.dt or self.default_dt
            if dt <= 0.0:
                raise ValueError(f'dt must be positive, got {dt}')
            demo = self._demonstration(request, dt)
            if not demo.is_uniform or abs(demo.dt - dt) > 1e-9:
                demo = resample(demo, dt)
            params, rms = fit_parameters(demo, config)
            # A report: demonstrations are time-scaled where they are played (replay, the learner).
            scale = time_scale_needed(demo.t, demo.positions, demo.velocities, joint_names=demo.joint_names)
        except (ValueError, OSError, KeyError, ArithmeticError) as error:
            return self._refuse(response, str(error))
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

    def _demonstration(self, request: FitDemonstration.Request, dt: float) -> Demonstration:
        if not request.mcap_file:
            return demonstration_from_trajectory(request.demonstration)
        if not request.topic:
            raise ValueError('mcap_file given without a topic')
        t, positions, velocities, _efforts, names = load_joint_state_demo(request.mcap_file, request.topic)
        return demonstration_from_samples(t, positions, names, dt, velocities)

    def _refuse(self, response, message: str):
        self.get_logger().warning(f'request refused: {message}')
        response.success = False
        response.message = message
        return response


def main(args=None) -> int:
    return run_node(DmpNode, args)


if __name__ == '__main__':
    sys.exit(main())
