"""The learner's backends execute only rollouts that keep the collision clearance (docs/design.md §3.4, 9.3)."""

import numpy as np

from wam_cell_description import collision
from wam_cell_description.kinematics import HOME, Cell, mirror_joint_map
from wam_cell_description.motion import sampled_min_jerk_move
from wam_dmp_node.core.learning.dmp import Rollouts
from wam_dmp_node.ros.backends import CollisionScreen, _executed_where_clear


class _Logger:
    def __init__(self):
        self.warnings = []

    def warning(self, text):
        self.warnings.append(text)


class _Node:
    def __init__(self):
        self.logger = _Logger()

    def get_logger(self):
        return self.logger


def test_the_learners_backends_execute_only_the_rollouts_that_keep_the_clearance():
    cell, dt = Cell(), 0.01
    left = sampled_min_jerk_move(HOME, np.array([0.0, 1.4, 0.0, 0.2, 0.0, 0.0, 0.0]), 2.0, dt)[0]
    still = np.broadcast_to(HOME, left.shape)
    batch = {  # rollout 1 brings the hands together, rollouts 0 and 2 keep the arms at home
        'left': np.stack([still, left, still]),
        'right': mirror_joint_map(np.stack([still, left, still]), cell),
    }
    trajectories = {a: Rollouts(q, np.zeros_like(q), np.zeros_like(q)) for a, q in batch.items()}
    node = _Node()
    clear = CollisionScreen(node, cell, collision.DEFAULT_CLEARANCE).clear(trajectories, dt)
    assert clear.tolist() == [True, False, True]
    assert len(node.logger.warnings) == 1 and 'rollout 2/3 not executed' in node.logger.warnings[0]
    sent = []

    def execute(subset):
        sent.append(subset['left'].positions.shape[0])
        return subset

    out = _executed_where_clear(trajectories, clear, execute)
    assert sent == [2]
    assert np.isnan(out['left'].positions[1]).all() and np.isnan(out['right'].velocities[1]).all()
    np.testing.assert_array_equal(out['left'].positions[[0, 2]], batch['left'][[0, 2]])
