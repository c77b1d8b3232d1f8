"""Compiled kernel of the simulated arm's joint servo (numba, cached on disk).

The per-step torque law of :meth:`sarcos_sim.cell.SarcosCell.step`.

The setpoint (q, q', q'') is carried forward over its age along its velocity and acceleration
(second-order hold); the torque is the model's gravity torque plus PD on position and velocity
(as a position loop inside a velocity loop whose reference is held within the joint's speed limit:
the same torque below the limit, and a lag is caught up at most at the limit), plus, while the
setpoint moves, the dynamic feed-forward M(q) q''_d + C(q, q'_d) q'_d (PyBullet's
inverse dynamics along the setpoint less the same at rest) and the joints' viscous friction B q'_d.
Beyond its velocity limit a joint only brakes; every torque is clipped to its limit. Units: rad, s,
N m.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def hold(position, velocity, acceleration, age, q_des, qd_des):
    """Carry the setpoint forward by ``age`` s: q_des, qd_des (7,) in place.

    True if it moves.
    """
    moving = False
    for j in range(7):
        q_des[j] = position[j] + velocity[j] * age + 0.5 * acceleration[j] * age * age
        qd_des[j] = velocity[j] + acceleration[j] * age
        if qd_des[j] != 0.0 or acceleration[j] != 0.0:
            moving = True
    return moving


@njit(cache=True)
def velocity_reference(qd_des, kp, kd, error):
    """Return the velocity loop's reference q'_d + (kp / kd) e of one joint (kd > 0), rad/s."""
    return qd_des + kp / kd * error


@njit(cache=True)
def feedforward_acceleration(q, q_des, qd_des, qdd_des, kp, kd, max_velocity, out):
    """Write the acceleration to feed forward into ``out`` (7,): ``qdd_des`` within the limits.

    A joint whose velocity reference (see :func:`torques`) is past its speed limit, while the
    setpoint accelerates it further that way, gets none: the velocity loop holds it at the limit,
    and M q''_d would push it past (by M q''_d / kd: 0.3 rad/s on the shoulder at 10 rad/s^2).
    """
    for j in range(7):
        a = qdd_des[j]
        if kd[j] > 0.0:
            v_ref = velocity_reference(qd_des[j], kp[j], kd[j], q_des[j] - q[j])
            if (v_ref > max_velocity[j] and a > 0.0) or (v_ref < -max_velocity[j] and a < 0.0):
                a = 0.0
        out[j] = a


@njit(cache=True)
def torques(
    q,
    qd,
    q_des,
    qd_des,
    gravity,
    kp,
    kd,
    dynamic,
    rest,
    damping,
    feedforward,
    max_velocity,
    max_effort,
    out,
):
    """Compute the servo's joint torques into ``out`` (7,): see the module docstring.

    ``dynamic``/``rest``: inverse dynamics along the setpoint and at rest (used when
    ``feedforward``).
    """
    for j in range(7):
        error = q_des[j] - q[j]
        if kd[j] > 0.0:
            # PD as a position loop inside a velocity loop: kp e + kd (qd_des - qd) is
            # kd (v_ref - qd) with v_ref = qd_des + (kp / kd) e, and v_ref is held within the
            # joint's speed limit, so catching up on a lag never asks for more than the limit
            limit = max_velocity[j]
            v_ref = velocity_reference(qd_des[j], kp[j], kd[j], error)
            if v_ref > limit:
                t = gravity[j] + kd[j] * (limit - qd[j])
            elif v_ref < -limit:
                t = gravity[j] + kd[j] * (-limit - qd[j])
            else:
                t = gravity[j] + kp[j] * error + kd[j] * (qd_des[j] - qd[j])
        else:
            t = gravity[j] + kp[j] * error
        if feedforward:
            t = t + dynamic[j] - rest[j] + damping[j] * qd_des[j]
        if abs(qd[j]) > max_velocity[j]:
            t = gravity[j] - 4.0 * kd[j] * qd[j]
        limit = max_effort[j]
        out[j] = min(max(t, -limit), limit)


def warm_up() -> None:
    """Compile (or load from the on-disk cache) every kernel of this module."""
    z = np.zeros(7)
    hold(z, z, z, 0.0, np.empty(7), np.empty(7))
    feedforward_acceleration(z, z, z, z, z, z, np.ones(7), np.empty(7))
    torques(z, z, z, z, z, z, z, z, z, z, True, np.ones(7), np.ones(7), np.empty(7))
