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
    """Return the rotation vector (rad, angle in [0, pi]) of a rotation matrix.

    Closed form from the trace and the skew part (it runs for every tracker sample); within
    about 8 deg of a half turn, where that is ill-conditioned, scipy's quaternion-based one.
    """
    R = np.asarray(rotation, dtype=float)
    cos_angle = 0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0)
    if cos_angle < -0.99:
        from scipy.spatial.transform import Rotation

        return Rotation.from_matrix(R).as_rotvec()
    w = 0.5 * np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    sin_angle = math.sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2])
    angle = math.atan2(sin_angle, min(cos_angle, 1.0))
    if sin_angle < 1e-12:
        return w  # the identity to second order
    return w * (angle / sin_angle)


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


def nearest_symmetric(frame, target, order: int) -> np.ndarray:
    """Return the frame among ``frame``'s symmetric copies about its z axis nearest ``target``.

    The copies are ``frame`` Rz(2 pi k / order), k = 0..order-1, for a body with ``order``-fold
    symmetry about the frame's z axis; ``order`` 0 means every angle (a body of revolution), where
    the best angle is atan2(M01 - M10, M00 + M11) for M = target^T frame; 1 returns ``frame``.
    "Nearest": the least rotation angle to ``target``.
    """
    frame = np.asarray(frame, dtype=float)
    target = np.asarray(target, dtype=float)
    if order == 1:
        return frame.copy()
    M = target.T @ frame
    if order == 0:
        theta = math.atan2(M[1, 0] - M[0, 1], M[0, 0] + M[1, 1])
        return frame @ _rot_z(-theta)
    if order < 0:
        raise ValueError(f"symmetry order must be >= 0, got {order}")
    copies = [frame @ _rot_z(2.0 * math.pi * k / order) for k in range(order)]
    return min(copies, key=lambda c: angle_between(c, target))


def _rot_z(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
