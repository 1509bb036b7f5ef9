"""The teaching hand's force clip (wam_sim_bridge.core.teacher.clipped_force)."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from wam_sim_bridge.core.teacher import clipped_force

FINITE = st.floats(allow_nan=False, allow_infinity=False)


@settings(max_examples=500, derandomize=True, database=None)  # CI cannot flake
@given(
    force=st.lists(FINITE, min_size=3, max_size=3).map(np.array),
    max_norm=st.one_of(st.just(0.0), st.floats(1e-3, 2000.0)),
)
def test_a_finite_force_is_clipped_in_its_direction(force, max_norm):
    clipped = clipped_force(force, max_norm)
    assert np.all(np.isfinite(clipped))
    largest = np.max(np.abs(force))
    norm = np.linalg.norm(clipped)
    assert norm <= max_norm * (1 + 1e-12)
    with np.errstate(over='ignore'):  # a norm past the largest float is inf: over any bound
        under = largest > 0 and np.linalg.norm(force / largest) * largest <= max_norm
    if under:
        np.testing.assert_array_equal(clipped, force)  # under the bound: unchanged
    elif largest > 0 and max_norm > 0:
        assert np.isclose(norm, max_norm, rtol=1e-12)  # over it: the bound, in the force's direction
        np.testing.assert_allclose(clipped / norm, force / largest / np.linalg.norm(force / largest), atol=1e-12)


def test_a_force_whose_norm_overflows_is_a_full_push():
    clipped = clipped_force(np.array([1e308, -1e308, 1e308]), 300.0)
    np.testing.assert_allclose(clipped, 300.0 / np.sqrt(3.0) * np.array([1.0, -1.0, 1.0]), rtol=1e-12)
