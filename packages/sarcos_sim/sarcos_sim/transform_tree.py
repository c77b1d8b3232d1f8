"""The arm's transform tree as ``/tf`` carries it.

One transform per URDF joint, parent link to child link.

:func:`parse_tree` reads the joints of a URDF (origin, axis, type); :func:`joint_transform` gives a
joint's transform at its position, origin * Rot(axis, q) for a revolute joint, in double precision,
as robot_state_publisher computes it. A reader that composes the transforms down from ``base_link``
(:func:`compose`, Foxglove's 3D panel, tf2) finds every link where the simulator has it. Fixed
joints give constant transforms (``/tf_static``); the others move with the joints (``/tf``).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np

from geograsp_core.transforms import make_transform, rpy_to_matrix


class UrdfTreeError(ValueError):
    """The URDF's joints do not form a tree this module can follow (says which joint and why)."""


@dataclass(frozen=True)
class TreeJoint:
    """One joint of the URDF tree.

    ``child`` hangs from ``parent`` at ``origin`` (4x4, in the parent's frame); a revolute or
    continuous joint turns about ``axis`` (unit, in the joint frame) by its position, a prismatic
    one slides along it; ``fixed`` joints never move.
    """

    name: str
    parent: str
    child: str
    kind: str  # URDF joint type: fixed, revolute, continuous, prismatic
    origin: np.ndarray
    axis: np.ndarray

    @property
    def fixed(self) -> bool:
        return self.kind == "fixed"


def _floats(text: str | None, default: tuple[float, float, float], what: str) -> np.ndarray:
    values = np.array([float(v) for v in (text.split() if text else default)])
    if values.shape != (3,) or not np.all(np.isfinite(values)):
        raise UrdfTreeError(f"{what}: need 3 finite numbers, got {text!r}")
    return values


def parse_tree(urdf: str) -> list[TreeJoint]:
    """Return the joints of URDF document ``urdf``, in document order.

    Raises :class:`UrdfTreeError`.
    """
    try:
        root = ET.fromstring(urdf)
    except ET.ParseError as exc:
        raise UrdfTreeError(f"not an XML document: {exc}") from exc
    joints = []
    for element in root.iter("joint"):
        name = element.get("name", "?")
        kind = element.get("type", "")
        if kind not in ("fixed", "revolute", "continuous", "prismatic"):
            raise UrdfTreeError(
                f"joint {name}: type {kind!r} is not followed (fixed, revolute, continuous, "
                "prismatic)"
            )
        parent, child, origin = (
            element.find("parent"),
            element.find("child"),
            element.find("origin"),
        )
        if parent is None or child is None:
            raise UrdfTreeError(f"joint {name}: needs a parent and a child link")
        xyz = _floats(
            origin.get("xyz") if origin is not None else None, (0.0, 0.0, 0.0), f"joint {name} xyz"
        )
        rpy = _floats(
            origin.get("rpy") if origin is not None else None, (0.0, 0.0, 0.0), f"joint {name} rpy"
        )
        axis_element = element.find("axis")
        axis = _floats(
            axis_element.get("xyz") if axis_element is not None else None,
            (1.0, 0.0, 0.0),
            f"joint {name} axis",
        )
        norm = float(np.linalg.norm(axis))
        if not kind == "fixed" and norm < 1e-12:
            raise UrdfTreeError(f"joint {name}: zero axis")
        joints.append(
            TreeJoint(
                name,
                parent.get("link"),
                child.get("link"),
                kind,
                make_transform(rpy_to_matrix(*rpy), xyz),
                axis / (norm or 1.0),
            )
        )
    return joints


def _axis_rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rodrigues: the rotation by ``angle`` rad about unit ``axis``."""
    x, y, z = axis
    c, s = math.cos(angle), math.sin(angle)
    C = 1.0 - c
    return np.array(
        [
            [c + x * x * C, x * y * C - z * s, x * z * C + y * s],
            [y * x * C + z * s, c + y * y * C, y * z * C - x * s],
            [z * x * C - y * s, z * y * C + x * s, c + z * z * C],
        ]
    )


def joint_transform(joint: TreeJoint, position: float = 0.0) -> np.ndarray:
    """Parent link -> child link (4x4) of ``joint`` at ``position``.

    Rad, or m for a prismatic joint.
    """
    if joint.fixed:
        return joint.origin
    motion = np.eye(4)
    if joint.kind == "prismatic":
        motion[:3, 3] = joint.axis * position
    else:
        motion[:3, :3] = _axis_rotation(joint.axis, position)
    return joint.origin @ motion


def compose(
    joints: list[tuple[str, str]], transforms: dict[str, np.ndarray], root: str
) -> dict[str, np.ndarray]:
    """Every frame's pose in ``root``'s frame, composing the transforms down the tree.

    ``transforms`` maps a child's name to its parent -> child transform; ``joints`` are the
    (parent, child) pairs of the tree. What a tf reader computes. Frames the tree does not reach
    from ``root`` are absent.
    """
    children: dict[str, list[str]] = {}
    for parent, child in joints:
        children.setdefault(parent, []).append(child)
    poses = {root: np.eye(4)}
    stack = [root]
    while stack:
        parent = stack.pop()
        for child in children.get(parent, []):
            if child in transforms and child not in poses:
                poses[child] = poses[parent] @ transforms[child]
                stack.append(child)
    return poses
