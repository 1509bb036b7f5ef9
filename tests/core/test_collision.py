"""The cell's collision model (docs/design.md §3.4): capsule distances and the first contact of a trajectory."""

import numpy as np
import pytest

from wam_cell_description import collision
from wam_cell_description.kinematics import HOME, Cell, link_transforms, mirror_joint_map
from wam_cell_description.motion import sampled_min_jerk_move


def brute_force(p1, q1, p2, q2, n=401):
    u = np.linspace(0.0, 1.0, n)
    a = p1 + u[:, None] * (q1 - p1)
    b = p2 + u[:, None] * (q2 - p2)
    return np.min(np.linalg.norm(a[:, None] - b[None], axis=-1))


def test_segment_distances_match_dense_sampling_including_points_and_parallels():
    rng = np.random.default_rng(3)
    p1, q1, p2, q2 = (rng.normal(size=(150, 3)) for _ in range(4))
    q1[:40] = p1[:40]  # points against segments
    q2[20:60] = p2[20:60]  # and segments against points, and points against points
    q2[100:140] = p2[100:140] + (q1[100:140] - p1[100:140]) * 0.7  # parallel segments
    got = collision.segment_distances(p1, q1, p2, q2)
    want = np.array([brute_force(*(v[i] for v in (p1, q1, p2, q2))) for i in range(150)])
    assert np.all(got <= want + 1e-12)  # exact minimum, never above a sampled one
    np.testing.assert_allclose(got, want, atol=5e-3)


def test_capsules_follow_the_joint_origins():
    q = np.array([0.3, -1.0, 0.2, 1.5, 0.1, 0.4, -0.2])
    base = Cell().base('right')
    starts, ends = collision.capsule_axes(q, base)
    origins = link_transforms(q, base)[:, :3, 3]
    np.testing.assert_allclose(ends[1:], origins)
    np.testing.assert_allclose(starts[2:], origins[:-1])
    np.testing.assert_allclose(starts[1], base[:3, 3])
    assert starts.shape == ends.shape == (8, 3) and collision.RADII.shape == (8,)


def _toward(q_from, q_to, seconds=2.0, dt=0.01):
    return sampled_min_jerk_move(q_from, q_to, seconds, dt)[0]


def test_flanges_driven_together_are_caught_naming_links_time_and_distance():
    cell, dt = Cell(), 0.01
    # Left arm reaching straight toward the right base, the right arm mirroring it: the hands meet.
    reach = np.array([0.0, 1.4, 0.0, 0.2, 0.0, 0.0, 0.0])
    left = _toward(HOME, reach)
    right = mirror_joint_map(left, cell)
    contacts = collision.first_contact({'left': left[None], 'right': right[None]}, cell, dt)
    contact = contacts[0]
    assert contact is not None
    assert contact.first.startswith('left wam_link') and contact.second.startswith('right wam_link')
    assert contact.distance < collision.DEFAULT_CLEARANCE and 0.0 < contact.time < 2.0
    assert 'close at t =' in contact.describe() and contact.first in contact.describe()
    # Before the reported sample, every pair kept the clearance.
    earlier = collision.first_contact(
        {'left': left[None, : contact.sample], 'right': right[None, : contact.sample]}, cell, dt
    )
    assert earlier == [None]


def test_home_poses_and_a_demonstration_far_apart_are_clear_and_the_table_is_checked():
    cell, dt = Cell(), 0.01
    still = np.broadcast_to(HOME, (3, 50, 7))
    assert collision.first_contact({'left': still, 'right': mirror_joint_map(still, cell)}, cell, dt) == [None] * 3
    down = _toward(HOME, np.array([0.0, 1.9, 0.0, 0.0, 0.0, 0.0, 0.0]))  # the arm swung down past the table
    (contact,) = collision.first_contact({'left': down[None]}, cell, dt)
    assert contact is not None and contact.second == 'the table'


@pytest.mark.parametrize('clearance', [0.0, 0.05, 0.2])
def test_a_larger_clearance_flags_no_later(clearance):
    cell, dt = Cell(), 0.01
    left = _toward(HOME, np.array([0.0, 1.4, 0.0, 0.2, 0.0, 0.0, 0.0]))
    right = mirror_joint_map(left, cell)
    (tight,) = collision.first_contact({'left': left[None], 'right': right[None]}, cell, dt, clearance)
    (loose,) = collision.first_contact({'left': left[None], 'right': right[None]}, cell, dt, clearance + 0.1)
    assert loose is not None and (tight is None or loose.sample <= tight.sample)
