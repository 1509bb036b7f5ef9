"""PyBullet world of the two-arm cell (docs/design.md §3.2): both WAMs on their bases and a floor.

Each world owns its own ``BulletClient`` so several coexist in one process
(the live cell and the rollout engine). One ``step()`` is one control period
of ``substeps`` physics steps of ``time_step`` each, with the torques held
(the 500 Hz libbarrett control loop over a 1 kHz physics rate by default).
"""

from __future__ import annotations

import os
import tempfile
from typing import Sequence

import numpy as np
import pybullet
from pybullet_utils.bullet_client import BulletClient

from wam_cell_description import kinematics as kin
from wam_cell_description.kinematics import ARMS
from wam_cell_description.urdf import write_wam_urdf

FLANGE_LINK = 7  # PyBullet link index of wam_flange (links 0..6 are wam_link1..7)

_URDF_PATH: str | None = None


def wam_urdf_path() -> str:
    """Path of the generated WAM URDF (written once per process to a temporary folder)."""
    global _URDF_PATH
    if _URDF_PATH is None or not os.path.exists(_URDF_PATH):
        folder = tempfile.mkdtemp(prefix='wam_urdf_')
        _URDF_PATH = write_wam_urdf(os.path.join(folder, 'wam.urdf'))
    return _URDF_PATH


def default_start() -> np.ndarray:
    """Start-up pose: libbarrett's home clipped into the manual's joint limits (J4 3.13 -> 3.1)."""
    return kin.HOME_IN_LIMITS.copy()


class CellWorld:
    """Two (or any listed) WAMs of the cell in one physics world, torque-controlled."""

    def __init__(
        self,
        cell: kin.Cell | None = None,
        arms: Sequence[str] = ARMS,
        time_step: float = 1e-3,
        substeps: int = 2,
        gui: bool = False,
        floor: bool = True,
        floor_z: float | None = None,
        initial_positions: np.ndarray | None = None,
        solver_iterations: int = 50,
    ) -> None:
        if not (time_step > 0 and np.isfinite(time_step)) or int(substeps) < 1:
            raise ValueError('time_step must be positive and substeps >= 1')
        if not arms or any(a not in ARMS for a in arms) or len(set(arms)) != len(arms):
            raise ValueError(f'arms must be distinct names out of {ARMS}, got {list(arms)}')
        self.cell = cell or kin.Cell()
        self.arms = tuple(arms)
        self.time_step = float(time_step)
        self.substeps = int(substeps)
        self.control_period = self.time_step * self.substeps
        self.client = BulletClient(connection_mode=pybullet.GUI if gui else pybullet.DIRECT)
        p = self.client
        p.setGravity(0.0, 0.0, -9.81)
        p.setPhysicsEngineParameter(
            fixedTimeStep=self.control_period,
            numSubSteps=self.substeps,
            numSolverIterations=int(solver_iterations),
            deterministicOverlappingPairs=1,
        )
        self.floor_id = None
        table_z = self.cell.table_height if floor_z is None else float(floor_z)
        if floor:
            half = [3.0, 3.0, 0.05]
            shape = p.createCollisionShape(pybullet.GEOM_BOX, halfExtents=half)
            visual = p.createVisualShape(pybullet.GEOM_BOX, halfExtents=half, rgbaColor=[0.55, 0.6, 0.55, 1])
            self.floor_id = p.createMultiBody(0, shape, visual, basePosition=[0, 0, table_z - half[2]])
        self.bodies: list[int] = []
        for arm in self.arms:
            T = self.cell.base(arm)
            quat = _quat_from_matrix(T[:3, :3])
            body = p.loadURDF(
                wam_urdf_path(), T[:3, 3].tolist(), quat, useFixedBase=True, flags=pybullet.URDF_USE_INERTIA_FROM_FILE
            )
            for j in range(-1, FLANGE_LINK + 1):
                p.changeDynamics(body, j, linearDamping=0.0, angularDamping=0.0, jointDamping=0.0)
            # Release PyBullet's default velocity motors so the joints are purely torque-driven.
            p.setJointMotorControlArray(body, range(7), pybullet.VELOCITY_CONTROL, forces=[0.0] * 7)
            self.bodies.append(body)
        start = default_start() if initial_positions is None else np.asarray(initial_positions, dtype=float)
        self.reset(np.broadcast_to(start, (len(self.arms), 7)))
        self.time = 0.0

    def index(self, arm: str) -> int:
        """Position of ``arm`` in the world's arm order."""
        try:
            return self.arms.index(arm)
        except ValueError:
            raise ValueError(f'unknown arm {arm!r}; this world has {list(self.arms)}') from None

    def reset(self, q: np.ndarray, qd: np.ndarray | None = None) -> None:
        """Set every arm's joint state, shape (n_arms, 7), without simulating."""
        q = np.asarray(q, dtype=float)
        qd = np.zeros_like(q) if qd is None else np.asarray(qd, dtype=float)
        if q.shape != (len(self.arms), 7) or qd.shape != q.shape:
            raise ValueError(f'reset needs ({len(self.arms)}, 7) arrays, got {q.shape} and {qd.shape}')
        for b, body in enumerate(self.bodies):
            for j in range(7):
                self.client.resetJointState(body, j, q[b, j], qd[b, j])

    def snapshot(self) -> int:
        """Save the whole physics state (joint states, contact points and their warm-start impulses) in memory."""
        return self.client.saveState()

    def restore(self, snapshot: int) -> None:
        """Return to a :meth:`snapshot`: nothing a step left behind (contacts, solver caches) survives it."""
        self.client.restoreState(snapshot)

    def states(self) -> tuple[np.ndarray, np.ndarray]:
        """Joint positions and velocities, each (n_arms, 7)."""
        q = np.empty((len(self.bodies), 7))
        qd = np.empty_like(q)
        for b, body in enumerate(self.bodies):
            js = self.client.getJointStates(body, range(7))
            q[b] = [s[0] for s in js]
            qd[b] = [s[1] for s in js]
        return q, qd

    def inverse_dynamics(self, b: int, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
        """Joint torques of arm b for (q, qd, qdd) from the engine's own model (M qdd + C qd + g)."""
        return np.asarray(
            self.client.calculateInverseDynamics(self.bodies[b], list(q), list(qd), list(qdd)), dtype=float
        )

    def gravity(self, b: int, q: np.ndarray) -> np.ndarray:
        """Gravity torques g(q) of arm b."""
        zero = [0.0] * 7
        return np.asarray(self.client.calculateInverseDynamics(self.bodies[b], list(q), zero, zero), dtype=float)

    def apply_torques(self, tau: np.ndarray) -> None:
        """Joint torques (n_arms, 7), held over the next ``step()``."""
        for b, body in enumerate(self.bodies):
            self.client.setJointMotorControlArray(body, range(7), pybullet.TORQUE_CONTROL, forces=tau[b].tolist())

    def apply_flange_force(self, b: int, force: np.ndarray) -> None:
        """World-frame force (N) at arm b's flange origin over the next ``step()``."""
        pos = self.client.getLinkState(self.bodies[b], FLANGE_LINK, computeForwardKinematics=True)[4]
        self.client.applyExternalForce(self.bodies[b], FLANGE_LINK, list(force), pos, pybullet.WORLD_FRAME)

    def step(self) -> None:
        """Advance one control period."""
        self.client.stepSimulation()
        self.time += self.control_period

    def flange_motion(self, b: int) -> tuple[np.ndarray, np.ndarray]:
        """Arm b's flange position (3,) and linear velocity (3,) in the world frame."""
        s = self.client.getLinkState(self.bodies[b], FLANGE_LINK, computeLinkVelocity=1, computeForwardKinematics=True)
        return np.asarray(s[4]), np.asarray(s[6])

    def flange_pose(self, b: int) -> tuple[np.ndarray, np.ndarray]:
        """Arm b's flange position (3,) and quaternion (x, y, z, w) in the world frame."""
        s = self.client.getLinkState(self.bodies[b], FLANGE_LINK, computeForwardKinematics=True)
        return np.asarray(s[4]), np.asarray(s[5])

    def close(self) -> None:
        """Disconnect the physics client."""
        try:
            self.client.disconnect()
        except pybullet.error:
            pass


def _quat_from_matrix(R: np.ndarray) -> list[float]:
    """Quaternion (x, y, z, w) of a rotation matrix."""
    from scipy.spatial.transform import Rotation

    return Rotation.from_matrix(R).as_quat().tolist()
