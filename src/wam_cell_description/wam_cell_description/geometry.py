"""Reflections through a variety: the mirror of the two-arm cell (docs/design.md §7.1, thesis §5.2)."""

from __future__ import annotations

import numpy as np


def reflect(points: np.ndarray, normals: np.ndarray, offsets: np.ndarray | float) -> np.ndarray:
    r"""Mirror image of points (..., 3) through the variety {p : A p = b}.

    A (m, 3) has orthonormal rows (m = 1 a plane, 2 a line, 3 a point); a plane may be given
    as its unit normal (3,) and offset:

    .. math:: p' = p - 2 A^\top (A p - b)
    """
    points = np.asarray(points, float)
    A = np.atleast_2d(np.asarray(normals, float))
    b = np.atleast_1d(np.asarray(offsets, float))
    return points - 2.0 * (points @ A.T - b) @ A
