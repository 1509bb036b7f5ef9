"""A planned trajectory as a WAM driver's stream of joint set-points (docs/design.md §9.4).

The WAM drivers take one joint position set-point per message and hold the measured pose when
set-points stop for their command timeout (0.5 s for Barrett's wam_node, 0.3 s for WAM-ROS2).
The adapter samples the plan at the time of each streaming tick, so a late tick sends where the
arm should be now, not where it should have been; after the last point it keeps sending that
point for ``end_hold`` so the driver's set-point settles on it, then stops, and the driver's own
timeout takes over as a hold.
"""

from __future__ import annotations

import numpy as np

from wam_cell_description.trajectory_validation import ValidTrajectory


class SetPointStream:
    r"""Set-points of one arm's validated trajectory, by time since its start (s).

    .. math:: q_{sp}(t) = q_i + \frac{t - t_i}{t_{i+1} - t_i} (q_{i+1} - q_i), \quad t_i \le t < t_{i+1}

    (piecewise linear between the plan's points, which the cell samples every 10 ms or finer;
    before the first point the measured start, after the last the last point).
    """

    def __init__(self, trajectory: ValidTrajectory, start: np.ndarray, end_hold: float) -> None:
        times, positions = trajectory.times, trajectory.positions
        if times[0] > 0.0:  # the plan starts later: from where the arm is
            times = np.concatenate([[0.0], times])
            positions = np.vstack([np.asarray(start, float)[None, :], positions])
        self.times, self.positions = times, positions
        self.end = float(times[-1])
        self.end_hold = float(end_hold)

    def at(self, t: float) -> np.ndarray:
        """The set-point (7,) at ``t`` seconds since the start."""
        if len(self.times) == 1 or t >= self.end:
            return self.positions[-1].copy()
        if t <= 0.0:
            return self.positions[0].copy()
        i = int(np.searchsorted(self.times, t, side='right')) - 1
        u = (t - self.times[i]) / (self.times[i + 1] - self.times[i])
        return self.positions[i] + u * (self.positions[i + 1] - self.positions[i])

    def finished(self, t: float) -> bool:
        """True once the last point has been sent for ``end_hold``."""
        return t > self.end + self.end_hold


def state_is_fresh(last_state: float | None, now: float, state_timeout: float) -> bool:
    """The driver's joint_states arrived within ``state_timeout`` (seconds of the node's clock).

    On the node's clock, not the machine's: on sim time a simulation that runs slow (a loaded
    machine) is not a silent driver; on a real cell the node's clock is the system's.
    """
    return last_state is not None and now - last_state <= state_timeout


def stamp_gap(previous: float, stamp: float) -> float:
    """Seconds of the driver's own time between two successive states (0 when either is unstamped).

    A relay that runs behind a backlog takes the states after a silence as promptly as those before
    it, so the time of its callbacks cannot show the silence; the driver's stamps still do.
    """
    if previous <= 0.0 or stamp <= 0.0:
        return 0.0
    return max(0.0, stamp - previous)
