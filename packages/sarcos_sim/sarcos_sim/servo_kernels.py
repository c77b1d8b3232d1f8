"""Compiled kernel of the simulated arm's joint servo (numba, cached on disk).

The per-step torque law of :meth:`sarcos_sim.cell.SarcosCell.step`.

The setpoint (q, q', q'') is carried forward over its age along its velocity and acceleration
(second-order hold); the torque is the model's gravity torque plus PD on position and velocity
(as a position loop inside a velocity loop whose reference is held within a guard band below the
joint's speed limit, ``SPEED_GUARD``: the same torque below it, and a lag is caught up at most at
the guard speed), plus, while the
setpoint moves, the dynamic feed-forward M(q) q''_d + C(q, q'_d) q'_d (PyBullet's
inverse dynamics along the setpoint less the same at rest) and the joints' viscous friction B q'_d.
A joint that the other joints' motion carries past the guard speed is braked in proportion, and
beyond its speed limit it only brakes; every torque is clipped to its limit. Units: rad, s, N m.
"""

from __future__ import annotations

import numpy as np
from numba import njit

# the servo holds each joint below its speed limit with a guard band: the velocity loop's
# reference stays within SPEED_GUARD of the limit, no acceleration is fed forward past it, and a
# joint that the others' motion carries past it is braked in proportion (SPEED_GUARD_GAIN kd per
# rad/s beyond it: as stiff as the 1 ms servo stays stable on the elbow). The controller's
# setpoints run at most at 94 % of the limit (its velocity_margin), below the guard.
SPEED_GUARD = 0.95  # fraction of a joint's speed limit
SPEED_GUARD_GAIN = 4.0  # in units of the joint's kd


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
def feedforward_acceleration(q, qd, q_des, qd_des, qdd_des, kp, kd, max_velocity, out):
    """Write the acceleration to feed forward into ``out`` (7,): ``qdd_des`` within the limits.

    A joint whose velocity reference (see :func:`torques`) or measured speed is past the guard
    speed, while the setpoint accelerates it further that way, gets none: the velocity loop holds
    it at the guard, and M q''_d would push it past (by M q''_d / kd: 0.3 rad/s on the shoulder at
    10 rad/s^2).
    """
    for j in range(7):
        a = qdd_des[j]
        if kd[j] > 0.0:
            v_ref = velocity_reference(qd_des[j], kp[j], kd[j], q_des[j] - q[j])
        else:
            v_ref = qd[j]
        guard = SPEED_GUARD * max_velocity[j]
        # the reference or the joint itself past the guard: no acceleration further out
        if (max(v_ref, qd[j]) > guard and a > 0.0) or (min(v_ref, qd[j]) < -guard and a < 0.0):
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
        guard = SPEED_GUARD * max_velocity[j]
        if kd[j] > 0.0:
            # PD as a position loop inside a velocity loop: kp e + kd (qd_des - qd) is
            # kd (v_ref - qd) with v_ref = qd_des + (kp / kd) e, and v_ref is held within the
            # guard speed, so catching up on a lag never asks for more than the guard
            v_ref = velocity_reference(qd_des[j], kp[j], kd[j], error)
            if v_ref > guard:
                t = gravity[j] + kd[j] * (guard - qd[j])
            elif v_ref < -guard:
                t = gravity[j] + kd[j] * (-guard - qd[j])
            else:
                t = gravity[j] + kp[j] * error + kd[j] * (qd_des[j] - qd[j])
        else:
            t = gravity[j] + kp[j] * error
        if feedforward:
            t = t + dynamic[j] - rest[j] + damping[j] * qd_des[j]
        excess = abs(qd[j]) - guard
        if excess > 0.0:
            brake = SPEED_GUARD_GAIN * kd[j] * excess * (1.0 if qd[j] > 0.0 else -1.0)
            # past the guard the joint is braked; past its limit it only brakes
            t = gravity[j] - brake if abs(qd[j]) > max_velocity[j] else t - brake
        limit = max_effort[j]
        out[j] = min(max(t, -limit), limit)


def warm_up() -> None:
    """Compile (or load from the on-disk cache) every kernel of this module."""
    z = np.zeros(7)
    hold(z, z, z, 0.0, np.empty(7), np.empty(7))
    feedforward_acceleration(z, z, z, z, z, z, z, np.ones(7), np.empty(7))
    torques(z, z, z, z, z, z, z, z, z, z, True, np.ones(7), np.ones(7), np.empty(7))
