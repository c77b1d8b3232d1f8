"""Rotations as rotation vectors: the exponential and logarithm of SO(3) and their Jacobians.

A rotation vector phi (rad) is the axis times the angle; Exp(phi) is its rotation matrix and Log
its inverse, with the angle in [0, pi]. The left Jacobian J_l(phi) maps the rate of phi to the
angular velocity in the fixed frame, d/dt Exp(phi) = [J_l(phi) phi']x Exp(phi); the right one,
J_r(phi) = J_l(-phi), to the angular velocity in the rotated frame. Without ROS.
"""

from __future__ import annotations

import math

import numpy as np


def skew(v) -> np.ndarray:
    """Return [v]x, the matrix of the cross product with the 3-vector ``v``."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def exp(phi) -> np.ndarray:
    """Return the rotation matrix Exp(phi) of rotation vector ``phi`` (rad), by Rodrigues."""
    phi = np.asarray(phi, dtype=float)
    angle = float(np.linalg.norm(phi))
    K = skew(phi)
    if angle < 1e-8:
        return np.eye(3) + K + 0.5 * K @ K
    return np.eye(3) + math.sin(angle) / angle * K + (1.0 - math.cos(angle)) / angle**2 * K @ K


def log(rotation) -> np.ndarray:
    """Return the rotation vector (rad, angle in [0, pi]) of a rotation matrix."""
    from scipy.spatial.transform import Rotation

    return Rotation.from_matrix(np.asarray(rotation, dtype=float)).as_rotvec()


def left_jacobian(phi) -> np.ndarray:
    """Return J_l(phi): the fixed-frame angular velocity is J_l(phi) phi'."""
    phi = np.asarray(phi, dtype=float)
    angle = float(np.linalg.norm(phi))
    K = skew(phi)
    if angle < 1e-6:
        return np.eye(3) + 0.5 * K + K @ K / 6.0
    return (
        np.eye(3)
        + (1.0 - math.cos(angle)) / angle**2 * K
        + (angle - math.sin(angle)) / angle**3 * K @ K
    )


def right_jacobian(phi) -> np.ndarray:
    """Return J_r(phi) = J_l(-phi).

    Exp(phi + dphi) = Exp(phi) Exp(J_r(phi) dphi), to first order.
    """
    return left_jacobian(-np.asarray(phi, dtype=float))


def angle_between(a, b) -> float:
    """Return the angle (rad, in [0, pi]) of the rotation between rotation matrices a and b."""
    return float(np.linalg.norm(log(np.asarray(a).T @ np.asarray(b))))
