"""What executes the learner's rollouts (docs/design.md §9.3): planned trajectories in, measured ones out.

A backend is called with arm -> Rollouts of shape (K, Nt, 7) and returns the
trajectories the arms actually followed, in the same order; `close()` frees
what it holds. The kinematic backend is the plan itself; the sim and robot
backends (the learner node's) execute on the sim bridge or the arms.
"""

from __future__ import annotations

from typing import Mapping, Protocol

from wam_dmp_node.core.learning.dmp import Rollouts

Trajectories = dict[str, Rollouts]


class Backend(Protocol):
    """Executes a batch of rollouts and returns what was measured."""

    def __call__(self, trajectories: Mapping[str, Rollouts]) -> Mapping[str, Rollouts]: ...

    def close(self) -> None: ...


class KinematicBackend:
    """The plan is the motion: rewards are computed on the integrated DMP trajectories."""

    def __call__(self, trajectories: Mapping[str, Rollouts]) -> Mapping[str, Rollouts]:
        return trajectories

    def close(self) -> None:
        """Nothing to free."""


KINEMATIC = KinematicBackend()
