"""Gravity compensation of the Sarcos arm by the static recursive Newton-Euler formulation.

Thesis 3.4.

With zero joint velocities and accelerations, the wrench that link i's joint must supply is the sum
of the gravity wrenches of links i..7 (and the payload), carried down the chain (3.67-3.70). The
torque of joint i is that wrench's moment about joint i's axis z_{i-1}. The model is linear in the
mass parameters phi_i = [m_i, m_i c_i] (3.72), which :func:`gravity_regressor` exposes for
identification.

Units: kg, m, N m; gravity in the base frame (default [0, 0, -9.81] m/s^2).
"""

from __future__ import annotations

import functools

import numpy as np

from . import kinematics_kernels as kk
from .arm_model import N_JOINTS, ArmModel
from .kinematics import frame_axes, frames
from .transforms import cross3

GRAVITY = np.array([0.0, 0.0, -9.81])
MASS_PARAMETERS = 4 * N_JOINTS  # Phi: each link's mass and first moment (3)


@functools.lru_cache(maxsize=16)
def _mass_parameters_cached(
    arm: ArmModel, include_hand: bool
) -> tuple[tuple[float, tuple[float, float, float]], ...]:
    return tuple(
        (float(m), tuple(float(v) for v in mc)) for m, mc in _mass_parameters(arm, include_hand)
    )


def _mass_parameters(arm: ArmModel, include_hand: bool) -> list[tuple[float, np.ndarray]]:
    """Mass and first moment of each link; the hand joins link 7.

    (m_i, m_i c_i) per link, c_i in DH frame i; the hand (palm and open fingers) joins link 7.
    """
    params = [(link.mass, link.mass * link.com) for link in arm.links]
    if include_hand:
        m7, mc7 = params[6]
        for mass, point in arm.hand.mass_points():
            m7, mc7 = m7 + mass, mc7 + mass * point
        params[6] = (m7, mc7)
    return params


@functools.lru_cache(maxsize=16)
def _mass_arrays(arm: ArmModel, include_hand: bool) -> tuple[np.ndarray, np.ndarray]:
    """(masses (7,), first moments (7, 3)) for the compiled kernel."""
    params = _mass_parameters(arm, include_hand)
    return np.array([m for m, _ in params], dtype=float), np.array(
        [mc for _, mc in params], dtype=float
    )


def gravity_torques(
    q,
    model: ArmModel,
    gravity=GRAVITY,
    payload_mass: float = 0.0,
    payload_point=None,
    include_hand: bool = True,
) -> np.ndarray:
    """Joint torques (7,) that hold configuration q static against gravity.

    A compiled backward Newton-Euler recursion,
    :func:`~geograsp_core.kinematics_kernels.gravity_torques`.

    ``payload_point``: payload centre of mass in frame 7 (default: the hand's grasp point).
    """
    arm = model
    masses, moments = _mass_arrays(arm, include_hand)
    if payload_mass > 0.0:
        point = (
            arm.hand.grasp_point[:3, 3]
            if payload_point is None
            else np.asarray(payload_point, dtype=float)
        )
        masses, moments = masses.copy(), moments.copy()
        masses[6] += payload_mass
        moments[6] += payload_mass * point
    out = np.empty(N_JOINTS)
    kk.gravity_torques(
        np.asarray(q, dtype=float),
        arm.dh_array,
        masses,
        moments,
        np.asarray(gravity, dtype=float),
        out,
    )
    return out


def gravity_torques_reference(
    q,
    model: ArmModel,
    gravity=GRAVITY,
    payload_mass: float = 0.0,
    payload_point=None,
    include_hand: bool = True,
) -> np.ndarray:
    """:func:`gravity_torques` in plain Python floats.

    The reference the kernel is tested against.
    """
    arm = model
    f = frame_axes(q, arm)
    gx, gy, gz = (float(v) for v in gravity)
    params = list(_mass_parameters_cached(arm, include_hand))
    if payload_mass > 0.0:
        point = (
            arm.hand.grasp_point[:3, 3]
            if payload_point is None
            else np.asarray(payload_point, dtype=float)
        )
        m7, mc7 = params[6]
        params[6] = (
            m7 + payload_mass,
            tuple(float(v) for v in np.asarray(mc7) + payload_mass * point),
        )
    # Backward recursion (plain floats): force and moment about o_{i-1} exerted on link i by link
    # i-1.
    fx = fy = fz = 0.0
    mx = my = mz = 0.0
    torques = np.zeros(N_JOINTS)
    for i in range(N_JOINTS, 0, -1):
        R, o = f[i]
        o_prev = f[i - 1][1]
        m, mc = params[i - 1]
        dx, dy, dz = o[0] - o_prev[0], o[1] - o_prev[1], o[2] - o_prev[2]
        # shift the carried wrench from o_i to o_{i-1}
        mx, my, mz = mx + dy * fz - dz * fy, my + dz * fx - dx * fz, mz + dx * fy - dy * fx
        # link i's weight: moment arm m (c_i - o_{i-1}) = m d + R (m c_i)
        cx = m * dx + R[0][0] * mc[0] + R[0][1] * mc[1] + R[0][2] * mc[2]
        cy = m * dy + R[1][0] * mc[0] + R[1][1] * mc[1] + R[1][2] * mc[2]
        cz = m * dz + R[2][0] * mc[0] + R[2][1] * mc[1] + R[2][2] * mc[2]
        mx, my, mz = mx - (cy * gz - cz * gy), my - (cz * gx - cx * gz), mz - (cx * gy - cy * gx)
        fx, fy, fz = fx - m * gx, fy - m * gy, fz - m * gz
        Rp = f[i - 1][0]
        torques[i - 1] = Rp[0][2] * mx + Rp[1][2] * my + Rp[2][2] * mz
    return torques


def gravity_regressor(q, model: ArmModel, gravity=GRAVITY) -> np.ndarray:
    """K(q) (7 x 28) with tau = K(q) Phi, Phi = [m_1, m_1 c_1 (3), ..., m_7, m_7 c_7 (3)] (3.72).

    c_i in DH frame i; the hand is not separated from link 7 here (identification lumps them).
    """
    arm = model
    f = frames(q, arm)
    g = np.asarray(gravity, dtype=float)
    K = np.zeros((N_JOINTS, MASS_PARAMETERS))
    for j in range(1, 8):  # joint j, axis z_{j-1} through o_{j-1}
        z, o_axis = f[j - 1][:3, 2], f[j - 1][:3, 3]
        for i in range(j, 8):  # links at or beyond joint j
            R, o = f[i][:3, :3], f[i][:3, 3]
            col = 4 * (i - 1)
            # -z . ((o_i - o_axis) m + R mc) x g
            K[j - 1, col] = -z @ cross3(o - o_axis, g)
            # -z . (R mc) x g = -(R^T (g x z)) . mc
            K[j - 1, col + 1:col + 4] = -(R.T @ cross3(g, z))
    return K


def mass_parameter_vector(model: ArmModel, include_hand: bool = True) -> np.ndarray:
    """Phi (28,) of the configured model, for :func:`gravity_regressor`."""
    arm = model
    return np.concatenate(
        [np.concatenate(([m], mc)) for m, mc in _mass_parameters(arm, include_hand)]
    )
