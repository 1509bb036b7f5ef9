"""The two-WAM cell: what the sim bridge, the learner and the driver adapters share.

Modules (docs/design.md §3, §9.1):

- :mod:`~wam_cell_description.kinematics` — DH table, joint/velocity/acceleration limits, HOME,
  link inertias, forward kinematics, Jacobian, IK, the two-arm :class:`Cell` and its mirror map.
- :mod:`~wam_cell_description.trajectory_validation` — the driver's checks of a trajectory
  command and the uniform time scaling of demonstrations.
- :mod:`~wam_cell_description.motion` — the minimum-jerk profile and rest-to-rest moves.
- :mod:`~wam_cell_description.geometry` — reflections through a variety (the cell's mirror).
- :mod:`~wam_cell_description.urdf` — the WAM URDF generated from the DH table and inertias.
- :mod:`~wam_cell_description.driver_interface` — the per-arm driver topic and service names.
- :mod:`~wam_cell_description.ros` — rclpy helpers: the main() idiom, parameters with ranges,
  the driver-message conversions.

Notation (thesis and docs/design.md):

=========  ==========================================================
q          joint positions (rad), Barrett order wam_j1 … wam_j7
q̇, q̈       joint velocities (rad/s), accelerations (rad/s²)
T          4×4 homogeneous transform; a base transform puts an arm in the world
l1, l2, l3 right base origin in the world (= left base) frame (m)
θ          yaw of the right base about the world z axis (rad)
n, d       unit normal and offset of the mirror plane n·p = d
=========  ==========================================================

Everything but :mod:`~wam_cell_description.ros` imports without ROS.
"""

from .kinematics import ARMS, HOME, JOINT_NAMES, Cell, mirror_joint_map

__all__ = ['ARMS', 'HOME', 'JOINT_NAMES', 'Cell', 'mirror_joint_map']
