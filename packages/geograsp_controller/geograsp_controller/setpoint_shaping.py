"""The joint setpoint the task commands, shaped to the arm's limits.

:class:`JointSetpoint` holds the commanded joints (q, q', q'' in rad, rad/s, rad/s^2) and moves
them the three ways the task asks for:

- :meth:`~JointSetpoint.track`: onto the IK solution of a grasp-point pose, with the path's own
  joint velocity (J^-1 of the target's twist) and its acceleration feed-forward. Within the
  velocity limits, scaled down near a singularity (``singularity_slow_sigma`` to
  ``singularity_stop_sigma``, where it halts), and never as a jump: a solution farther than one
  period at the limits is approached at them, for at most ``max_catch_up`` s. A target beyond the
  arm's reach waits at its edge.
- :meth:`~JointSetpoint.move_towards`: a joint-space move, jerk-limited (Ruckig's online trajectory
  from the setpoint's own q, q', q''), at ``home_speed_fraction`` of the speed limits and
  ``home_acceleration_fraction`` of the acceleration limits; a move that starts from a moving
  setpoint (the carry after a grasp, the way home after a given-up one) first slows within them.
- :meth:`~JointSetpoint.brake`: a stop within the acceleration limits, inside the joint limits.

Pure: no rclpy. ``config`` is the task's :class:`~.grasp_task.TaskConfig` (any object with the
fields of :class:`ShapingConfig`).
"""

from __future__ import annotations

from typing import Protocol

import numpy as np
from ruckig import InputParameter, OutputParameter, Result, Ruckig

from geograsp_core.arm_model import ArmModel
from geograsp_core.kinematics import KinematicsError, ik_nearest, jacobian, joint_rates_along

REACH_EDGE_MARGIN = 0.003  # m: a target beyond the reach waits this far inside it
JOINT_MOVE_JERK_TIME = 0.05  # s: a joint-space move ramps its acceleration to the limit this fast


class ShapingConfig(Protocol):
    velocity_margin: float  # fraction of the joint speed limits used
    acceleration_margin: float  # fraction of the joint acceleration limits used
    max_catch_up: float  # s the setpoint may lag an IK solution beyond one period's reach
    singularity_slow_sigma: float  # below it the speed limits shrink ...
    singularity_stop_sigma: float  # ... to 0 here, where tracking halts
    home_speed_fraction: float  # of the joint speed limits, for joint-space moves
    home_acceleration_fraction: float  # of the joint acceleration limits, for joint-space moves


# a setpoint past this fraction of a joint's usable speed has little left to give: a dropped ball's
# reaches it 36-40 ms before the contact, outrunning the hand, while the families the hand matches
# stay below it
NEAR_SPEED_LIMIT = 0.9


class JointSetpoint:
    """The commanded joints and the ways the task moves them (see the module docstring)."""

    def __init__(self, arm: ArmModel, config: ShapingConfig, period: float) -> None:
        self.arm, self.config = arm, config
        n = len(arm.joint_names)
        self.q: np.ndarray | None = None  # rad; None until the first joint state
        self.qd = np.zeros(n)  # rad/s
        self.qdd = np.zeros(n)  # rad/s^2
        self.dt = period  # s since the previous cycle
        self.jump_time = 0.0  # s the setpoint has been catching up with an IK solution
        self.reason = ""  # why the last track() failed
        self._new_move_generator()

    def _new_move_generator(self) -> None:
        """Make the joint-space moves' trajectory generator (Ruckig's, one per setpoint)."""
        n = len(self.arm.joint_names)
        self._move = Ruckig(n, self.dt)
        self._move_input, self._move_output = InputParameter(n), OutputParameter(n)

    def __getstate__(self) -> dict:
        """Copy or pickle the setpoint without Ruckig's generator (made anew: it keeps no plan)."""
        state = self.__dict__.copy()
        for key in ("_move", "_move_input", "_move_output"):
            state.pop(key)
        return state

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self._new_move_generator()

    def move_towards(self, target: np.ndarray) -> bool:
        """Take one cycle of a jerk-limited joint-space move to rest at ``target`` (rad).

        Ruckig's time-optimal trajectory from the setpoint's q, q', q'' (so a moving setpoint
        slows within the limits before it turns, never as a velocity jump), within
        ``home_speed_fraction`` of the speed limits, ``home_acceleration_fraction`` of the
        acceleration limits and the jerk that reaches that acceleration in
        ``JOINT_MOVE_JERK_TIME``. Returns True once at rest at ``target``. A state Ruckig refuses
        (non-finite) brakes instead.
        """
        target = np.asarray(target, dtype=float)
        if not (np.any(self.qd) or np.any(self.qdd)) and np.array_equal(self.q, target):
            return True  # at rest there: hold
        inp, out = self._move_input, self._move_output
        self._move.delta_time = self.dt  # this cycle's step (longer after late cycles)
        acceleration = self.arm.max_acceleration * self.config.home_acceleration_fraction
        inp.max_velocity = (self.arm.max_velocity * self.config.home_speed_fraction).tolist()
        inp.max_acceleration = acceleration.tolist()
        inp.max_jerk = (acceleration / JOINT_MOVE_JERK_TIME).tolist()
        inp.current_position = self.q.tolist()
        inp.current_velocity = self.qd.tolist()
        inp.current_acceleration = self.qdd.tolist()
        inp.target_position = target.tolist()
        inp.target_velocity = [0.0] * len(target)
        inp.target_acceleration = [0.0] * len(target)
        result = self._move.update(inp, out)
        if result == Result.Finished:
            self.q, self.qd, self.qdd = target.copy(), np.zeros_like(target), np.zeros_like(target)
            return True
        if result != Result.Working:
            self.brake()
            return False
        self.q = np.array(out.new_position)
        self.qd = np.array(out.new_velocity)
        self.qdd = np.array(out.new_acceleration)
        return False

    def near_speed_limit(self) -> bool:
        """Whether the setpoint has little speed left to give.

        It lags its target at the limits, or a joint runs above ``NEAR_SPEED_LIMIT`` of its usable
        speed (``velocity_margin`` of its limit).
        """
        if self.jump_time > 0:
            return True
        usable = self.arm.max_velocity * self.config.velocity_margin
        return bool(np.max(np.abs(self.qd) / usable) > NEAR_SPEED_LIMIT)

    def brake(self) -> None:
        """Take one step of a joint-space stop within the acceleration and joint limits.

        At half the acceleration limit, or faster (up to the limit) where a joint would otherwise
        run into its position limit: it then stops at the limit instead of being cut off there.
        """
        dt = self.dt
        a = self.arm.max_acceleration
        room = np.where(self.qd > 0, self.arm.upper - self.q, self.q - self.arm.lower)
        stop_at_limit = self.qd * self.qd / (2.0 * np.maximum(room, 1e-12))
        deceleration = np.clip(stop_at_limit, 0.5 * a, a)
        dv = np.clip(-self.qd, -deceleration * dt, deceleration * dt)
        qd = self.qd + dv
        q = self.q + 0.5 * (self.qd + qd) * dt
        inside = np.clip(q, self.arm.lower, self.arm.upper)
        self.qd = np.where(inside != q, 0.0, qd)
        self.q = inside
        self.qdd = dv / dt

    def singularity_sigma(self, q: np.ndarray) -> float:
        """Return the smallest singular value of the grasp point's 6x7 Jacobian at q (0: singular).

        The geometric Jacobian, in the base frame.
        """
        J = jacobian(q, self.arm.hand.grasp_point[:3, 3], model=self.arm)
        return float(np.linalg.svd(J, compute_uv=False)[-1])

    def singularity_speed_scale(self, q: np.ndarray) -> float:
        """Return the fraction (0..1) of the joint speed limits allowed at q.

        1 above ``singularity_slow_sigma``, falling linearly to 0 at ``singularity_stop_sigma``.
        """
        c = self.config
        return min(
            1.0,
            max(
                0.0,
                (self.singularity_sigma(q) - c.singularity_stop_sigma)
                / (c.singularity_slow_sigma - c.singularity_stop_sigma),
            ),
        )

    def within_reach(self, T7: np.ndarray) -> tuple[np.ndarray, bool]:
        """Pull a frame-7 target beyond the arm's reach back to the reach; True if pulled.

        Along the shoulder-wrist line, to the reach less ``REACH_EDGE_MARGIN``: the hand waits at
        the edge of the workspace while the desired path is outside it, instead of failing
        (saturation, like the joint-speed limit).
        """
        shoulder = self.arm.shoulder
        offset = T7[:3, 3] - shoulder
        distance = float(np.linalg.norm(offset))
        limit = self.arm.reach - REACH_EDGE_MARGIN
        if distance <= limit:
            return T7, False
        out = T7.copy()
        out[:3, 3] = shoulder + offset * (limit / distance)
        return out, True

    def _speed_limits(self, speed: float, heading: np.ndarray) -> np.ndarray:
        """Return each joint's speed limit (rad/s) this cycle, moving the way ``heading``.

        ``velocity_margin`` of the limits times the singularity's ``speed`` fraction; and a joint
        heading for its position limit no faster than it can stop in the room left after this
        cycle's step: v dt + v^2 / (2 a) <= room, with a 90 % of the acceleration limit (the
        brake's discrete steps), so that a brake from any setpoint stops inside the limits.
        """
        v_limit = self.arm.max_velocity * self.config.velocity_margin * speed
        room = np.where(heading > 0, self.arm.upper - self.q, self.q - self.arm.lower)
        room = np.maximum(room, 0.0)
        a_dt = 0.9 * self.arm.max_acceleration * self.config.acceleration_margin * self.dt
        stoppable = np.sqrt(a_dt * a_dt + 2.0 * a_dt / self.dt * room) - a_dt
        return np.maximum(np.minimum(v_limit, stoppable), 1e-9)

    def _catch_up(self, step: np.ndarray, qd: np.ndarray, v_limit: np.ndarray) -> bool:
        """Approach an IK solution ``step`` (rad) away at the speed limits; False if that lasts.

        Never a jump: one period at ``v_limit`` (rad/s) a cycle, the path's velocity ``qd``
        clipped to it, for at most ``max_catch_up`` s (then ``reason`` names the joint).
        """
        step_limit = v_limit * self.dt
        self.jump_time += self.dt
        j = int(np.argmax(np.abs(step) / step_limit))
        if self.jump_time > self.config.max_catch_up:
            self.reason = (
                f"IK solution stays out of reach: {self.arm.joint_names[j]} is"
                f" {abs(step[j]):.3f} rad away after {self.jump_time * 1e3:.0f} ms at its"
                " velocity limit"
            )
            return False
        self.q = self.q + np.clip(step, -step_limit, step_limit)
        self.qd = np.clip(qd, -v_limit, v_limit)
        self.qdd = np.zeros(len(step))
        return True

    def track(
        self,
        T: np.ndarray,
        velocity: np.ndarray,
        acceleration: np.ndarray,
        angular_velocity: np.ndarray | None = None,
        angular_acceleration: np.ndarray | None = None,
    ) -> bool:
        """Move the setpoint onto the grasp-point pose T (4x4, base frame) and its motion.

        ``velocity`` (m/s) and ``acceleration`` (m/s^2) of the grasp point; with
        ``angular_velocity`` (rad/s) and ``angular_acceleration`` the hand's rotation follows
        them, else only its position's motion is fed forward. False (``reason`` says why) on an
        IK failure, a halt near a singularity, or a solution out of reach for ``max_catch_up``.
        """
        T7 = T @ np.linalg.inv(self.arm.hand.grasp_point)
        T7, saturated = self.within_reach(T7)
        if saturated:  # wait at the edge, still
            velocity, acceleration = np.zeros(3), np.zeros(3)
            angular_velocity = angular_acceleration = None
        try:
            result = ik_nearest(T7, self.q, self.arm, refine_iterations=0)
        except KinematicsError as exc:
            self.reason = f"IK failed: {exc}"
            return False
        n = len(self.q)
        try:
            qd, qdd = joint_rates_along(
                T7,
                velocity,
                acceleration,
                result.psi,
                result.branch,
                model=self.arm,
                angular_velocity=angular_velocity,
                angular_acceleration=(
                    angular_acceleration if angular_velocity is not None else None
                ),
                point=self.arm.hand.grasp_point[:3, 3],
            )
        except KinematicsError:
            # the pose is reachable but the motion through it leaves the workspace within the 2 ms
            # of the differencing: no feed-forward this cycle (the position step limit still
            # applies)
            qd, qdd = np.zeros(n), np.zeros(n)
        speed = self.singularity_speed_scale(result.q)
        if speed <= 0.0:
            self.reason = (
                "halted near a singularity: smallest singular value of J "
                f"{self.singularity_sigma(result.q):.4f} <= {self.config.singularity_stop_sigma}"
            )
            return False
        step = result.q - self.q
        v_limit = self._speed_limits(speed, np.where(qd != 0.0, qd, step))
        scale = float(np.max(np.abs(qd) / v_limit))
        if scale > 1.0:
            qd = qd / scale
        if np.any(np.abs(step) > v_limit * self.dt):
            return self._catch_up(step, qd, v_limit)
        self.jump_time = 0.0
        # The velocity is the path's own (J^-1 of the target velocity), the acceleration
        # feed-forward is clipped to the limits. Holding the velocity's change to the acceleration
        # limit while the position follows the IK solution made the servo's P and D terms fight: on
        # the fast sinusoid joint 4 lagged its setpoint by up to 0.14 rad with the two pointing
        # opposite ways.
        a_max = self.arm.max_acceleration * self.config.acceleration_margin
        self.q, self.qd, self.qdd = result.q, qd, np.clip(qdd, -a_max, a_max)
        return True
