"""WAM 7-DOF URDF generated from the DH table and inertial parameters (docs/design.md §3.1).

URDF link ``wam_link{i}`` is the DH frame i-1 rotated by q_i about its z axis,
so joint i+1 sits at the fixed part Tz(d_i) Tx(a_i) Rx(alpha_i) of the DH
transform A_i, and the ``wam_flange`` link (fixed joint) is exactly DH frame 7.
The base link is DH frame 0 (the shoulder, where the J1/J2 axes meet); the
mounting housing reaches 0.346 m below it as in the public WAM models
(docs/design.md §3.3).
"""

from __future__ import annotations

import numpy as np

from . import kinematics as kin
from .frames import WORLD_FRAME

# Continuous joint torque (Nm) = motor continuous torque x transmission ratio,
# docs/design.md §3.3 (J2/J3 and J5/J6 share differentials; each is given its own bound).
EFFORT_LIMITS = np.array([62.6, 84.0, 50.0, 26.8, 6.9, 6.9, 1.36])
# libbarrett wam7w.conf joint_position_control.control_signal_limit (Nm): the
# saturation of the feedback part of the controller.
FEEDBACK_LIMITS = np.array([25.0, 20.0, 15.0, 15.0, 5.0, 5.0, 5.0])
BASE_HEIGHT = kin.BASE_HEIGHT

# Collision radii (m) of each link's capsule from its joint to the next joint.
LINK_RADII = (0.11, 0.09, 0.065, 0.06, 0.05, 0.045, 0.04)
BASE_RADIUS = 0.1  # the mounting housing, a cylinder from the table to 0.12 m below the shoulder
_FLANGE_MASS = 1e-3  # keeps the flange a proper dynamic link without changing the dynamics


def _fmt(v: np.ndarray | list[float] | tuple[float, ...]) -> str:
    return ' '.join(f'{float(x):.12g}' for x in v)


def _fixed_part(i: int) -> np.ndarray:
    """Tz(d_i) Tx(a_i) Rx(alpha_i): DH transform A_i without its joint rotation."""
    return kin.DH_FIXED_PARTS[i]


def physical_inertia(inertia: np.ndarray) -> np.ndarray:
    """3x3 tensor from [Ixx Iyy Izz Ixy Iyz Ixz]; its diagonal when not physical.

    A tensor that is not positive definite or breaks the triangle inequality
    (the thesis's link 7, see kinematics.LINK_INERTIAS) would make the physics
    engine diverge, so only its principal moments are kept.
    """
    ixx, iyy, izz, ixy, iyz, ixz = np.asarray(inertia, dtype=float)
    full = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    eig = np.linalg.eigvalsh(full)
    if eig.min() > 0 and 2 * eig.max() <= eig.sum():
        return full
    return np.diag([ixx, iyy, izz])


def _inertial_xml(i: int) -> str:
    """Link i's inertial block in URDF link frame L_i = F_i expressed through the fixed part."""
    T = _fixed_part(i)
    com = T[:3, :3] @ kin.LINK_COMS[i] + T[:3, 3]
    inertia = physical_inertia(kin.LINK_INERTIAS[i])
    return (
        '    <inertial>\n'
        f'      <origin xyz="{_fmt(com)}" rpy="{kin.DH_ALPHA[i]:.12g} 0 0"/>\n'
        f'      <mass value="{kin.LINK_MASSES[i]:.12g}"/>\n'
        f'      <inertia ixx="{inertia[0, 0]:.12g}" ixy="{inertia[0, 1]:.12g}" ixz="{inertia[0, 2]:.12g}" '
        f'iyy="{inertia[1, 1]:.12g}" iyz="{inertia[1, 2]:.12g}" izz="{inertia[2, 2]:.12g}"/>\n'
        '    </inertial>\n'
    )


def _segment_shapes(start: np.ndarray, end: np.ndarray, radius: float, capsule: bool) -> list[tuple[str, str]]:
    """(origin, geometry) XML of the rounded segment from start to end.

    One ``<capsule>`` (the physics engine's extension of URDF) or, in standard URDF shapes, the
    same solid as a cylinder with a sphere at each end; a sphere when start and end coincide.
    """
    axis = end - start
    length = float(np.linalg.norm(axis))
    if length < 1e-6:
        return [(f'<origin xyz="{_fmt(start)}"/>', f'<sphere radius="{radius:.6g}"/>')]
    u = axis / length
    # Rotate the segment's z axis onto u: pitch about y then yaw about z.
    pitch = float(np.arccos(np.clip(u[2], -1.0, 1.0)))
    yaw = float(np.arctan2(u[1], u[0]))
    along = f'<origin xyz="{_fmt((start + end) / 2)}" rpy="0 {pitch:.12g} {yaw:.12g}"/>'
    if capsule:
        return [(along, f'<capsule radius="{radius:.6g}" length="{length:.6g}"/>')]
    return [
        (along, f'<cylinder radius="{radius:.6g}" length="{length:.6g}"/>'),
        (f'<origin xyz="{_fmt(start)}"/>', f'<sphere radius="{radius:.6g}"/>'),
        (f'<origin xyz="{_fmt(end)}"/>', f'<sphere radius="{radius:.6g}"/>'),
    ]


def _shapes_xml(shapes: list[tuple[str, str]], material: str, rgba: str) -> str:
    return ''.join(
        f'    <visual>{origin}<geometry>{geometry}</geometry>'
        f'<material name="{material}"><color rgba="{rgba}"/></material></visual>\n'
        f'    <collision>{origin}<geometry>{geometry}</geometry></collision>\n'
        for origin, geometry in shapes
    )


def _arm_xml(prefix: str, capsules: bool) -> str:
    """Links ``{prefix}wam_base``, ``{prefix}wam_link1..7``, ``{prefix}wam_flange`` and their joints."""
    base_shape = [
        (
            f'<origin xyz="0 0 {-BASE_HEIGHT / 2 - 0.06:.6g}"/>',
            f'<cylinder radius="{BASE_RADIUS:g}" length="{BASE_HEIGHT - 0.12:.6g}"/>',
        )
    ]
    parts = [
        f'  <link name="{prefix}wam_base">\n'
        '    <inertial><origin xyz="0 0 -0.2"/><mass value="9.97"/>'
        '<inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.05"/></inertial>\n'
        + _shapes_xml(base_shape, 'base_grey', '0.3 0.3 0.3 1')
        + '  </link>\n'
    ]
    parent = f'{prefix}wam_base'
    parent_T = np.eye(4)
    for i in range(7):
        link = f'{prefix}wam_link{i + 1}'
        T = _fixed_part(i)
        parts.append(
            f'  <link name="{link}">\n'
            + _inertial_xml(i)
            + _shapes_xml(
                _segment_shapes(np.zeros(3), T[:3, 3], LINK_RADII[i], capsules), 'link_silver', '0.75 0.75 0.78 1'
            )
            + '  </link>\n'
        )
        parts.append(
            f'  <joint name="{prefix}{kin.JOINT_NAMES[i]}" type="revolute">\n'
            f'    <parent link="{parent}"/><child link="{link}"/>\n'
            f'    <origin xyz="{_fmt(parent_T[:3, 3])}" rpy="{_fmt(_rpy(parent_T[:3, :3]))}"/>\n'
            '    <axis xyz="0 0 1"/>\n'
            f'    <limit lower="{kin.JOINT_LOWER[i]:.12g}" upper="{kin.JOINT_UPPER[i]:.12g}" '
            f'effort="{EFFORT_LIMITS[i]:.12g}" velocity="{kin.VELOCITY_LIMITS[i]:.12g}"/>\n'
            '    <dynamics damping="0" friction="0"/>\n'
            '  </joint>\n'
        )
        parent, parent_T = link, T
    parts.append(
        f'  <link name="{prefix}wam_flange">\n'
        f'    <inertial><mass value="{_FLANGE_MASS}"/>'
        '<inertia ixx="1e-7" ixy="0" ixz="0" iyy="1e-7" iyz="0" izz="1e-7"/></inertial>\n'
        '  </link>\n'
        f'  <joint name="{prefix}wam_flange_joint" type="fixed">\n'
        f'    <parent link="{prefix}wam_link7"/><child link="{prefix}wam_flange"/>\n'
        f'    <origin xyz="{_fmt(parent_T[:3, 3])}" rpy="{_fmt(_rpy(parent_T[:3, :3]))}"/>\n'
        '  </joint>\n'
    )
    return ''.join(parts)


def wam_urdf(name: str = 'wam') -> str:
    """URDF text of one WAM for the physics: links ``wam_base``, ``wam_link1..7``, ``wam_flange``; joints ``wam_j1..7``.

    Joint limits are the WAM manual's (docs/design.md §3.1), velocity limits the
    practical ones, effort limits EFFORT_LIMITS. Joint damping and friction
    are zero so the model matches its own inverse dynamics. Links are capsules.
    """
    return f'<?xml version="1.0"?>\n<robot name="{name}">\n' + _arm_xml('', capsules=True) + '</robot>\n'


def cell_urdf(cell: kin.Cell | None = None, name: str = 'wam_cell') -> str:
    """URDF text of the two-arm cell (docs/design.md §3.5), in standard URDF shapes only.

    The root link ``world`` is the left base frame; each arm's links and joints are those of
    :func:`wam_urdf` with the prefix ``left_`` or ``right_`` (``left_wam_link3``,
    ``right_wam_j1``), and the fixed joint ``<arm>_wam_base_joint`` places its base where the
    cell does.
    """
    cell = kin.Cell() if cell is None else cell
    parts = [f'<?xml version="1.0"?>\n<robot name="{name}">\n  <link name="{WORLD_FRAME}"/>\n']
    for arm in kin.ARMS:
        base = cell.base(arm)
        parts.append(
            f'  <joint name="{arm}_wam_base_joint" type="fixed">\n'
            f'    <parent link="{WORLD_FRAME}"/><child link="{arm}_wam_base"/>\n'
            f'    <origin xyz="{_fmt(base[:3, 3])}" rpy="{_fmt(_rpy(base[:3, :3]))}"/>\n'
            '  </joint>\n'
        )
        parts.append(_arm_xml(f'{arm}_', capsules=False))
    parts.append('</robot>\n')
    return ''.join(parts)


def _rpy(R: np.ndarray) -> np.ndarray:
    """URDF roll-pitch-yaw (R = Rz(yaw) Ry(pitch) Rx(roll)) of a rotation matrix."""
    pitch = np.arcsin(-np.clip(R[2, 0], -1.0, 1.0))
    roll = np.arctan2(R[2, 1], R[2, 2])
    yaw = np.arctan2(R[1, 0], R[0, 0])
    return np.array([roll, pitch, yaw])


def write_wam_urdf(path: str, name: str = 'wam') -> str:
    """Write :func:`wam_urdf` to ``path`` and return the path."""
    with open(path, 'w', encoding='utf-8') as f:
        f.write(wam_urdf(name))
    return path
