"""Compiled kernels of the rotation filter (numba, cached on disk).

:func:`predict` and :func:`update` are the error-state steps of
:class:`~geograsp_controller.rotation_filter.RotationFilter`: filterpy's KalmanFilter.predict and
update (Joseph form) on the 9-state error (dtheta, domega, dalpha), with the nominal rotation,
angular velocity and acceleration carried alongside. The tracker gives a body's rotation at 1 kHz,
so these run once per sample. Checked against filterpy in the tests. Units: rad, s.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def exp(v, out):
    """Rotation matrix of the rotation vector v (rad) into ``out``, as rotations.exp."""
    angle = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    K = np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])
    KK = K @ K
    if angle < 1e-8:
        a, b = 1.0, 0.5
    else:
        a, b = math.sin(angle) / angle, (1.0 - math.cos(angle)) / (angle * angle)
    for r in range(3):
        for c in range(3):
            out[r, c] = (1.0 if r == c else 0.0) + a * K[r, c] + b * KK[r, c]


@njit(cache=True)
def log(R, out):
    """Rotation vector (rad, angle in [0, pi]) of the rotation matrix R into ``out``.

    As :func:`geograsp_core.rotations.log`: the closed form from the trace and the skew part; near
    a half turn (cos < -0.99), where that is ill-conditioned, through the unit quaternion.
    """
    cos_angle = 0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0)
    if cos_angle < -0.99:
        # Shepperd's quaternion from the largest diagonal term
        trace = R[0, 0] + R[1, 1] + R[2, 2]
        q = np.empty(4)  # x, y, z, w
        if trace > R[0, 0] and trace > R[1, 1] and trace > R[2, 2]:
            s = 2.0 * math.sqrt(1.0 + trace)
            q[3], q[0] = 0.25 * s, (R[2, 1] - R[1, 2]) / s
            q[1], q[2] = (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s
        elif R[0, 0] > R[1, 1] and R[0, 0] > R[2, 2]:
            s = 2.0 * math.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2])
            q[3], q[0] = (R[2, 1] - R[1, 2]) / s, 0.25 * s
            q[1], q[2] = (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s
        elif R[1, 1] > R[2, 2]:
            s = 2.0 * math.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2])
            q[3], q[0] = (R[0, 2] - R[2, 0]) / s, (R[0, 1] + R[1, 0]) / s
            q[1], q[2] = 0.25 * s, (R[1, 2] + R[2, 1]) / s
        else:
            s = 2.0 * math.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1])
            q[3], q[0] = (R[1, 0] - R[0, 1]) / s, (R[0, 2] + R[2, 0]) / s
            q[1], q[2] = (R[1, 2] + R[2, 1]) / s, 0.25 * s
        if q[3] < 0.0:
            q = -q
        norm = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2])
        angle = 2.0 * math.atan2(norm, q[3])
        for k in range(3):
            out[k] = q[k] / norm * angle
        return
    w0, w1, w2 = 0.5 * (R[2, 1] - R[1, 2]), 0.5 * (R[0, 2] - R[2, 0]), 0.5 * (R[1, 0] - R[0, 1])
    sin_angle = math.sqrt(w0 * w0 + w1 * w1 + w2 * w2)
    scale = 1.0
    if sin_angle >= 1e-12:  # else the identity to second order
        scale = math.atan2(sin_angle, min(cos_angle, 1.0)) / sin_angle
    out[0], out[1], out[2] = w0 * scale, w1 * scale, w2 * scale


@njit(cache=True)
def predict(rotation, w, a, P, dt, Q):
    """Carry the nominal state and the error covariance over ``dt`` s (in place).

    Constant angular acceleration: R <- Exp(w dt + a dt^2 / 2) R, w <- w + a dt; P <- F P F^T + Q
    with F's rotation block that step's rotation (a base-frame rotation error is carried by it).
    """
    turn = np.empty(3)
    for k in range(3):
        turn[k] = w[k] * dt + 0.5 * a[k] * dt * dt
    increment = np.empty((3, 3))
    exp(turn, increment)
    F = np.eye(9)
    for r in range(3):
        for c in range(3):
            F[r, c] = increment[r, c]
        F[r, 3 + r] = dt
        F[r, 6 + r] = 0.5 * dt * dt
        F[3 + r, 6 + r] = dt
    P[:, :] = F @ P @ F.T + Q
    rotation[:, :] = increment @ rotation
    for k in range(3):
        w[k] += a[k] * dt


@njit(cache=True)
def update(rotation, w, a, P, Z, R, gate):
    """Take the rotation measurement Z (3, 3) with covariance R (rad^2); returns (accepted, NIS).

    The innovation Log(Z rotation^T), its NIS against S = P_theta + R; above ``gate`` nothing
    changes. Else the Joseph-form update of the error state (H = [I 0 0]), and the error moves
    into the nominal state.
    """
    innovation = np.empty(3)
    log(Z @ rotation.T, innovation)
    S = P[:3, :3] + R
    SI = np.linalg.inv(S)
    nis = innovation @ (SI @ innovation)
    if nis > gate:
        return False, nis
    K = np.ascontiguousarray(P[:, :3]) @ SI  # P H^T S^-1
    delta = K @ innovation
    I_KH = np.eye(9)
    I_KH[:, :3] -= K
    P[:, :] = I_KH @ P @ I_KH.T + K @ R @ K.T
    turn = np.empty((3, 3))
    exp(delta[:3], turn)
    rotation[:, :] = turn @ rotation
    for k in range(3):
        w[k] += delta[3 + k]
        a[k] += delta[6 + k]
    return True, nis


def warm_up() -> None:
    """Compile (or load from the on-disk cache) every kernel of this module."""
    rotation, w, a, P = np.eye(3), np.zeros(3), np.zeros(3), np.eye(9)
    predict(rotation, w, a, P, 1e-3, np.eye(9) * 1e-6)
    update(rotation, w, a, P, np.eye(3), np.eye(3) * 1e-4, 16.0)
    out = np.empty(3)
    log(np.diag(np.array([1.0, -1.0, -1.0])), out)  # a half turn: the quaternion path
