"""Compiled kernels of the per-step kinematics and statics (numba, cached on disk).

The DH forward kinematics of every frame and the static Newton-Euler gravity torques, for the
simulator's servo, the sensor models and the controller. Each mirrors its documented Python
counterpart in :mod:`geograsp_core.kinematics` and :mod:`geograsp_core.dynamics` (tested against
it).

``dh`` is :attr:`~geograsp_core.arm_model.ArmModel.dh_array`: rows d, a, cos(alpha), sin(alpha).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def frames(q, dh, R, o):
    """Rotations and origins of DH frames 0..7 in the base frame for joints q.

    Rotations R (8, 3, 3) and origins o (8, 3) of DH frames 0..7 in the base frame, for joints q
    (7,): A_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i).
    """
    for r in range(3):
        for c in range(3):
            R[0, r, c] = 1.0 if r == c else 0.0
        o[0, r] = 0.0
    for i in range(7):
        ct, st = math.cos(q[i]), math.sin(q[i])
        d, a, ca, sa = dh[0, i], dh[1, i], dh[2, i], dh[3, i]
        a00, a01, a02 = ct, -st * ca, st * sa
        a10, a11, a12 = st, ct * ca, -ct * sa
        a21, a22 = sa, ca
        px, py, pz = a * ct, a * st, d
        for r in range(3):
            r0, r1, r2 = R[i, r, 0], R[i, r, 1], R[i, r, 2]
            R[i + 1, r, 0] = r0 * a00 + r1 * a10
            R[i + 1, r, 1] = r0 * a01 + r1 * a11 + r2 * a21
            R[i + 1, r, 2] = r0 * a02 + r1 * a12 + r2 * a22
            o[i + 1, r] = o[i, r] + r0 * px + r1 * py + r2 * pz


@njit(cache=True)
def gravity_torques(q, dh, mass, first_moment, gravity, out):
    """Joint torques holding q static against gravity (backward Newton-Euler).

    Joint torques out (7,) holding q static against ``gravity`` (3,), for link masses ``mass`` (7,)
    and first moments ``first_moment`` (7, 3) = m_i c_i in DH frame i: the backward Newton-Euler
    recursion.
    """
    R = np.empty((8, 3, 3))
    o = np.empty((8, 3))
    frames(q, dh, R, o)
    gx, gy, gz = gravity[0], gravity[1], gravity[2]
    fx = fy = fz = 0.0
    mx = my = mz = 0.0
    for i in range(7, 0, -1):
        m = mass[i - 1]
        dx, dy, dz = o[i, 0] - o[i - 1, 0], o[i, 1] - o[i - 1, 1], o[i, 2] - o[i - 1, 2]
        mx, my, mz = mx + dy * fz - dz * fy, my + dz * fx - dx * fz, mz + dx * fy - dy * fx
        c0, c1, c2 = first_moment[i - 1, 0], first_moment[i - 1, 1], first_moment[i - 1, 2]
        cx = m * dx + R[i, 0, 0] * c0 + R[i, 0, 1] * c1 + R[i, 0, 2] * c2
        cy = m * dy + R[i, 1, 0] * c0 + R[i, 1, 1] * c1 + R[i, 1, 2] * c2
        cz = m * dz + R[i, 2, 0] * c0 + R[i, 2, 1] * c1 + R[i, 2, 2] * c2
        mx, my, mz = mx - (cy * gz - cz * gy), my - (cz * gx - cx * gz), mz - (cx * gy - cy * gx)
        fx, fy, fz = fx - m * gx, fy - m * gy, fz - m * gz
        out[i - 1] = R[i - 1, 0, 2] * mx + R[i - 1, 1, 2] * my + R[i - 1, 2, 2] * mz


def warm_up() -> None:
    """Compile (or load from the on-disk cache) every kernel of this module."""
    dh = np.zeros((4, 7))
    dh[2] = 1.0
    frames(np.zeros(7), dh, np.empty((8, 3, 3)), np.empty((8, 3)))
    gravity_torques(
        np.zeros(7), dh, np.ones(7), np.zeros((7, 3)), np.array([0.0, 0.0, -9.81]), np.empty(7)
    )
