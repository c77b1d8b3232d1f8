"""URDF of the Sarcos Dextrous Arm and its hand, from ``config/sarcos_arm.yaml``.

Structure (the DH transform A_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i) split at the joint):

- ``base_link`` = DH frame 0.
- revolute ``sarcos_joint_i`` about z of its parent, at the parent frame's origin; child ``link_i``
  is DH frame i-1 rotated by theta_i. Link i carries the mass of DH link i.
- fixed ``dh_frame_i`` = ``link_i`` * Tz(d_i) Tx(a_i) Rx(alpha_i): exactly DH frame i, where the
  next joint hangs. The fixed frames carry a negligible mass (1e-4 kg) so every link has an
  inertia.
- on ``dh_frame_7``: ``palm`` (collision disc), ``grasp_point``, ``<sensor>_ir`` per fingertip
  sensor, and ``finger_k`` (k = 1, 2, 3) on revolute ``finger_joint_k`` at the palm rim, curling
  towards the palm axis (0 = open, positive closes).

Collision shapes are capsules along each link (a cylinder and two spheres: URDF readers know no
capsule), so the OPTOTRAK's ray tests and the grasp contacts see the arm's real extent. Visuals
repeat the collision shapes, with colours, so that a URDF viewer (Foxglove's 3D panel) shows the
arm as simulated.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from geograsp_core.arm_model import N_JOINTS, ArmModel
from geograsp_core.transforms import matrix_to_rpy

FRAME_MASS = 1e-4
FRAME_INERTIA = 1e-8
FINGER_SIZE = (0.018, 0.024)  # thickness (radial), width (tangential), m
LINK_RADIUS = (0.06, 0.055, 0.05, 0.045, 0.04, 0.035, 0.03)
ARM_MATERIAL = '<material name="arm"><color rgba="0.72 0.74 0.78 1"/></material>'
HAND_MATERIAL = '<material name="hand"><color rgba="0.25 0.27 0.30 1"/></material>'


def _origin(xyz, rpy) -> str:
    return (
        f'<origin xyz="{xyz[0]:.12g} {xyz[1]:.12g} {xyz[2]:.12g}" '
        f'rpy="{rpy[0]:.12g} {rpy[1]:.12g} {rpy[2]:.12g}"/>'
    )


def _transform_origin(T: np.ndarray) -> str:
    return _origin(T[:3, 3], matrix_to_rpy(T[:3, :3]))


def _inertial(mass: float, com, inertia) -> str:
    return (
        f'<inertial>{_origin(com, (0, 0, 0))}<mass value="{mass:.12g}"/><inertia'
        f' ixx="{inertia[0]:.12g}" ixy="0" ixz="0" iyy="{inertia[1]:.12g}" iyz="0"'
        f' izz="{inertia[2]:.12g}"/></inertial>'
    )


def _frame_link(name: str) -> str:
    return f'<link name="{name}">{_inertial(FRAME_MASS, (0, 0, 0), (FRAME_INERTIA,) * 3)}</link>'


def _fixed(name: str, parent: str, child: str, origin: str) -> str:
    return (
        f'<joint name="{name}" type="fixed"><parent link="{parent}"/><child'
        f' link="{child}"/>{origin}</joint>'
    )


def dh_offset(arm: ArmModel, i: int) -> np.ndarray:
    """Tz(d_i) Tx(a_i) Rx(alpha_i) for joint index i (0-based).

    link_{i+1} frame -> DH frame i+1.
    """
    ca, sa = math.cos(arm.alpha[i]), math.sin(arm.alpha[i])
    T = np.eye(4)
    T[:3, :3] = [[1, 0, 0], [0, ca, -sa], [0, sa, ca]]
    T[:3, 3] = [arm.a[i], 0.0, arm.d[i]]
    return T


def _capsule_between(p0: np.ndarray, p1: np.ndarray, radius: float) -> str:
    """Return a capsule from p0 to p1 (in the link frame), as collision and visual elements.

    A cylinder and a sphere at each end (URDF has no capsule; every URDF reader renders these).
    """
    axis = p1 - p0
    length = float(np.linalg.norm(axis))
    spheres = [p0] if length < 1e-6 else [p0, p1]
    shapes = [(_origin(p, (0, 0, 0)), f'<sphere radius="{radius:.6g}"/>') for p in spheres]
    if length >= 1e-6:
        z = axis / length
        pitch = math.acos(max(-1.0, min(1.0, z[2])))
        yaw = math.atan2(z[1], z[0])
        shapes.insert(
            0,
            (
                _origin((p0 + p1) / 2, (0.0, pitch, yaw)),
                f'<cylinder radius="{radius:.6g}" length="{length:.6g}"/>',
            ),
        )
    return "".join(
        f"<collision>{origin}<geometry>{geometry}</geometry></collision>"
        f"<visual>{origin}<geometry>{geometry}</geometry>{ARM_MATERIAL}</visual>"
        for origin, geometry in shapes
    )


def build_urdf(model: ArmModel) -> str:
    """Return the URDF document (string): the base, the arm's links and joints, the hand."""
    parts = [
        '<?xml version="1.0"?>',
        '<robot name="sarcos_dextrous_arm">',
        '<link name="base_link">'
        + _inertial(20.0, (0, 0, 0.05), (0.3, 0.3, 0.3))
        + _capsule_between(np.zeros(3), np.array([0.0, 0.0, 0.10]), 0.08)
        + "</link>",
    ]
    parts += _arm_parts(model)
    parts += _hand_parts(model.hand)
    parts += _finger_parts(model.hand)
    parts.append("</robot>")
    return "\n".join(parts) + "\n"


def _arm_parts(arm: ArmModel) -> list[str]:
    """Return the arm's links and revolute joints, each followed by its DH frame (fixed)."""
    parts = []
    parent = "base_link"
    for i in range(N_JOINTS):
        name = arm.joint_names[i]
        link = f"link_{i + 1}"
        offset = dh_offset(arm, i)
        inertia = arm.links[i]
        com_in_link = (offset @ np.append(inertia.com, 1.0))[:3]
        # The segment that this link carries: from its origin to the next joint's origin.
        collision = (
            _capsule_between(np.zeros(3), offset[:3, 3], LINK_RADIUS[i]) if arm.d[i] > 0 else ""
        )
        inertial = _inertial(inertia.mass, com_in_link, inertia.inertia)
        parts.append(f'<link name="{link}">{inertial}{collision}</link>')
        parts.append(
            f'<joint name="{name}" type="revolute"><parent link="{parent}"/><child'
            f' link="{link}"/>{_origin((0, 0, 0), (0, 0, 0))}<axis xyz="0 0 1"/><limit'
            f' lower="{arm.lower[i]:.12g}" upper="{arm.upper[i]:.12g}"'
            f' effort="{arm.max_effort[i]:.12g}" velocity="{arm.max_velocity[i]:.12g}"/><dynamics'
            ' damping="0.5" friction="0.0"/></joint>'
        )
        parts.append(_frame_link(f"dh_frame_{i + 1}"))
        parts.append(
            _fixed(f"dh_frame_{i + 1}_joint", link, f"dh_frame_{i + 1}", _transform_origin(offset))
        )
        parent = f"dh_frame_{i + 1}"
    return parts


def _hand_parts(hand) -> list[str]:
    """Return the palm, the grasp-point frame and the IR sensors' frames, fixed to DH frame 7."""
    parts = []
    palm_radius = hand.finger_radius + 0.01
    palm_inertial = _inertial(hand.palm_mass, (0, 0, 0), (0.002, 0.002, 0.003))
    palm_origin = _origin((0, 0, 0), (0, 0, 0))
    palm_geometry = f'<geometry><cylinder radius="{palm_radius:.6g}" length="0.02"/></geometry>'
    parts.append(
        f'<link name="palm">{palm_inertial}'
        f"<collision>{palm_origin}{palm_geometry}</collision>"
        f"<visual>{palm_origin}{palm_geometry}{HAND_MATERIAL}</visual></link>"
    )
    parts.append(_fixed("palm_joint", "dh_frame_7", "palm", _transform_origin(hand.palm)))
    parts.append(_frame_link("grasp_point"))
    parts.append(
        _fixed(
            "grasp_point_joint", "dh_frame_7", "grasp_point", _transform_origin(hand.grasp_point)
        )
    )
    for sensor in hand.ir_sensors:
        parts.append(_frame_link(f"{sensor.sensor_id}_ir"))
        parts.append(
            _fixed(
                f"{sensor.sensor_id}_ir_joint",
                "dh_frame_7",
                f"{sensor.sensor_id}_ir",
                _transform_origin(sensor.transform),
            )
        )
    return parts


def _finger_parts(hand) -> list[str]:
    """Return the three fingers: box links on revolute joints about their tangents."""
    parts = []
    thickness, width = FINGER_SIZE
    for k in range(3):
        angle = 2.0 * math.pi * k / 3.0
        base = hand.finger_base(k)
        # finger frame: z along the finger, x radial outward; the joint axis is the tangent (-y) so
        # a positive angle tips the finger towards the palm axis.
        finger_length = hand.finger_span
        box = (
            f'{_origin((0, 0, finger_length / 2), (0, 0, 0))}<geometry><box size="{thickness}'
            f' {width} {finger_length:.6g}"/></geometry>'
        )
        parts.append(
            f'<link name="finger_{k + 1}">'
            f"{_inertial(hand.finger_mass, (0, 0, finger_length / 2), (2e-4, 2e-4, 1e-5))}"
            f"<collision>{box}</collision><visual>{box}{HAND_MATERIAL}</visual></link>"
        )
        parts.append(
            f'<joint name="{hand.finger_joint_names[k]}" type="revolute"><parent'
            ' link="dh_frame_7"/><child'
            f' link="finger_{k + 1}"/>{_origin(base, (0, 0, angle))}<axis xyz="0 -1 0"/><limit'
            f' lower="-0.2" upper="{hand.finger_close_angle:.12g}"'
            f' effort="{hand.finger_effort:.12g}"'
            f' velocity="{hand.finger_max_velocity:.12g}"/><dynamics damping="0.05"/></joint>'
        )
    return parts


def write_urdf(path: Path | str, model: ArmModel) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(build_urdf(model))
    return path
