r"""Rest-to-rest motion of the arms: the minimum-jerk profile and the moves built on it.

.. math::

    u(s) = 10 s^3 - 15 s^4 + 6 s^5, \qquad s = t / T \in [0, 1]

(Flash and Hogan 1985), zero velocity and acceleration at both ends; its speed
peaks at s = 1/2 at 1.875 times the mean speed (docs/design.md §3.3).
"""

from __future__ import annotations

import numpy as np

from . import kinematics as kin
from .trajectory_validation import ValidTrajectory

PEAK_TO_MEAN_SPEED = 1.875


def min_jerk(s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The profile u(s) and its derivatives du/ds, d²u/ds² at phases s (clipped into [0, 1])."""
    s = np.clip(np.asarray(s, dtype=float), 0.0, 1.0)
    # Expanded polynomials, term by term: the seeded learning figures depend on these bits.
    u = 10 * s**3 - 15 * s**4 + 6 * s**5
    du = 30 * s**2 - 60 * s**3 + 30 * s**4
    ddu = 60 * s - 180 * s**2 + 120 * s**3
    return u, du, ddu


def min_jerk_duration(q_from: np.ndarray, q_to: np.ndarray, speed_fraction: float, min_duration: float = 0.5) -> float:
    """Shortest duration of a min-jerk move whose peak joint speeds stay within speed_fraction of the limits."""
    distance = np.abs(np.asarray(q_to, float) - np.asarray(q_from, float))
    peak = PEAK_TO_MEAN_SPEED * distance / (speed_fraction * kin.VELOCITY_LIMITS)
    return max(float(min_duration), float(np.max(peak)))


def min_jerk_move(
    q_from: np.ndarray, q_to: np.ndarray, speed_fraction: float = 0.5, min_duration: float = 0.5
) -> ValidTrajectory:
    """Two-point rest-to-rest move (the driver interpolates it with a min-jerk profile)."""
    q_from, q_to = np.asarray(q_from, float), np.asarray(q_to, float)
    duration = min_jerk_duration(q_from, q_to, speed_fraction, min_duration)
    zero = np.zeros((2, q_from.size))
    return ValidTrajectory(np.array([0.0, duration]), np.vstack([q_from, q_to]), zero, zero.copy())


def sampled_min_jerk_move(
    q_from: np.ndarray, q_to: np.ndarray, duration: float, dt: float
) -> tuple[np.ndarray, np.ndarray]:
    """The move sampled every dt (or a little less, to land on its end): positions and velocities (N, d)."""
    steps = max(int(np.ceil(duration / dt)), 2)
    u, du, _ = min_jerk(np.linspace(0.0, 1.0, steps + 1))
    delta = np.asarray(q_to, float) - np.asarray(q_from, float)
    return q_from + u[:, None] * delta, du[:, None] * delta / duration
