"""Validation of joint commands in the simulator, independent of any controller.

Safety in the sim.

A command names the seven arm joints and, optionally, the hand's finger joints. It is rejected
(never applied) when it has NaN/inf values, wrong joint names or count, positions outside the joint
limits, velocities above the velocity limits, or a position farther than ``v_max * dt + tolerance``
from the current state (a jump the arm could not make in one period); finger targets must lie
between open (0) and closed, and a finger's effort (its force limit, N m; 0: the hand's default)
within its rating.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from geograsp_core.arm_model import ArmModel
from geograsp_core.errors import GeograspError


class CommandRejected(GeograspError):
    """A joint command was refused; the message says why."""


@dataclass(frozen=True)
class JointSetpoint:
    """Desired position (rad), velocity (rad/s) and acceleration (rad/s^2) of the 7 arm joints."""

    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray


class CommandGuard:
    def __init__(self, arm: ArmModel, jump_period: float, jump_tolerance: float = 0.02) -> None:
        """Limits on how far one command may move the arm.

        ``jump_period``: s over which a command may move the arm at v_max (e.g. the watchdog
        timeout); ``jump_tolerance``: rad allowed on top of v_max * jump_period (tracking error).
        """
        self.arm = arm
        self.jump_period = jump_period
        self.jump_tolerance = jump_tolerance
        self._index = {name: i for i, name in enumerate(arm.joint_names)}

    @staticmethod
    def check_hand_force(max_force: float, rating: float) -> float | None:
        """Return the grip force of a hand command.

        None for 0 (the hand's default), else ``max_force`` if it is finite and within (0, rating];
        raises CommandRejected otherwise (a motor driven beyond its rating would throw the
        simulated arm off its joints).
        """
        if not math.isfinite(max_force) or max_force < 0.0 or max_force > rating:
            raise CommandRejected(
                f"hand force {max_force} is outside [0, {rating:g}] (0: the default)"
            )
        return max_force or None

    def fingers(
        self, names: list[str], positions, efforts
    ) -> tuple[tuple[float, ...] | None, float | None]:
        """Return the finger targets and force limit of a command.

        The finger targets (rad, the hand's joint order) and force limit (N m, None: the default)
        of a command, or (None, None) when it names no finger joint; raises CommandRejected.
        """
        hand = self.arm.hand
        fingers = [i for i, name in enumerate(names) if name in hand.finger_joint_names]
        if not fingers:
            return None, None
        if len(fingers) != len(hand.finger_joint_names) or len(
            set(names[i] for i in fingers)
        ) != len(fingers):
            raise CommandRejected(
                f"name all the finger joints {list(hand.finger_joint_names)} once, or none"
            )
        if len(positions) != len(names) or len(efforts) not in (0, len(names)):
            raise CommandRejected(
                f"{len(positions)} positions and {len(efforts)} efforts for {len(names)} joints"
            )
        by_name = {names[i]: float(positions[i]) for i in fingers}
        targets = tuple(by_name[n] for n in hand.finger_joint_names)
        if not all(math.isfinite(t) and 0.0 <= t <= hand.finger_close_angle for t in targets):
            raise CommandRejected(
                f"finger targets {targets} are outside [0, {hand.finger_close_angle:g}] rad"
            )
        force = None
        if len(efforts):
            forces = {float(efforts[i]) for i in fingers}
            if len(forces) != 1:
                raise CommandRejected(
                    f"the fingers' efforts differ ({sorted(forces)}): give one force limit"
                )
            force = self.check_hand_force(forces.pop(), hand.finger_effort)
        return targets, force

    def check(
        self, names: list[str], positions, velocities, accelerations, current_q: np.ndarray
    ) -> JointSetpoint:
        """Validate one trajectory point.

        Returns the arm's setpoint in joint order or raises CommandRejected. Finger joints (checked
        by :meth:`fingers`) may follow the arm's; their velocities and accelerations are ignored.
        """
        arm = self.arm
        arm_at = [i for i, name in enumerate(names) if name not in arm.hand.finger_joint_names]
        if len(arm_at) != len(arm.joint_names) or set(names[i] for i in arm_at) != set(
            arm.joint_names
        ):
            raise CommandRejected(
                f"joint names must be exactly {list(arm.joint_names)} (and optionally the "
                f"finger joints), got {list(names)}"
            )
        if len(positions) != len(names):
            raise CommandRejected(f"{len(positions)} positions for {len(names)} joints")
        for label, values in (("velocities", velocities), ("accelerations", accelerations)):
            if len(values) not in (0, len(names)):
                raise CommandRejected(
                    f"{len(values)} {label} for {len(names)} joints (give none or one per joint)"
                )
        n = len(arm.joint_names)
        order = [self._index[names[i]] for i in arm_at]

        def reorder(values) -> np.ndarray:
            out = np.zeros(n)
            if len(values):
                out[order] = np.asarray([values[i] for i in arm_at], dtype=float)
            return out

        q, qd, qdd = reorder(positions), reorder(velocities), reorder(accelerations)
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(qd)) and np.all(np.isfinite(qdd))):
            raise CommandRejected("command contains NaN or inf")
        below, above = q < arm.lower, q > arm.upper
        if np.any(below) or np.any(above):
            j = int(np.argmax(below | above))
            raise CommandRejected(
                f"{arm.joint_names[j]} position {q[j]:.4f} rad is outside "
                f"[{arm.lower[j]:.4f}, {arm.upper[j]:.4f}]"
            )
        fast = np.abs(qd) > arm.max_velocity
        if np.any(fast):
            j = int(np.argmax(fast))
            raise CommandRejected(
                f"{arm.joint_names[j]} velocity {qd[j]:.3f} rad/s exceeds {arm.max_velocity[j]}"
                " rad/s"
            )
        hard = np.abs(qdd) > arm.max_acceleration
        if np.any(hard):
            j = int(np.argmax(hard))
            raise CommandRejected(
                f"{arm.joint_names[j]} acceleration {qdd[j]:.3f} rad/s^2 exceeds "
                f"{arm.max_acceleration[j]} rad/s^2"
            )
        jump = np.abs(q - current_q) - (arm.max_velocity * self.jump_period + self.jump_tolerance)
        if np.any(jump > 0):
            j = int(np.argmax(jump))
            raise CommandRejected(
                f"{arm.joint_names[j]} jumps {abs(q[j] - current_q[j]):.4f} rad from the current"
                f" state (limit {arm.max_velocity[j] * self.jump_period + self.jump_tolerance:.4f}"
                " rad)"
            )
        return JointSetpoint(q, qd, qdd)
