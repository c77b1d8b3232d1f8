"""After the contact: the hand closing on the object, then the carry.

:class:`HandClosing` is CLOSING_HAND's clock: the hand stays on the object for
``closing_follow_time`` after the contact (unless the fingers caught it, closing at once ahead of
it), so that the fingers close around an object that does not move in the hand (closing at
``finger_closing_speed``, they reach a ball about 20 ms after the close, a 20 mm bar in about 32
ms), and brakes from the first cycle it does not; after ``closing_time`` the carry begins.
:class:`FingerClose` gives the fingers' commanded angle.

:class:`Carry` moves the closed hand to its target (the grasp point lifted ``lift_height``
straight up, or drawn in towards the base where that is out of reach, or home when there is no
lift or no IK solution for it) with the setpoint's
jerk-limited joint-space move, and there gives its verdict: held when the object is within
``success_distance`` of the grasp point.

Pure: no rclpy. ``config`` is the task's :class:`~.grasp_task.TaskConfig`. Units: m, s, rad.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from geograsp_core.arm_model import N_JOINTS, ArmModel
from geograsp_core.kinematics import KinematicsError, ik_nearest

from .body_frame import BodyFrame
from .grasp_start import grasp_point_pose
from .setpoint_shaping import JointSetpoint


@dataclass(frozen=True)
class CarryVerdict:
    """Whether the carried object came along, and the END transition's text."""

    held: bool
    text: str


def home_pose(arm: ArmModel, home: np.ndarray | None) -> np.ndarray:
    """Return the pose (rad) the task waits in and carries home to: ``home``, or the arm's.

    ValueError unless it is N_JOINTS joint angles within the arm's limits.
    """
    pose = arm.home if home is None else np.asarray(home, dtype=float)
    if pose.shape != (N_JOINTS,) or not arm.within_limits(pose, margin=-1e-9):
        raise ValueError(
            f"the home pose {np.degrees(pose).round(1).tolist()} deg is not {N_JOINTS} joint"
            " angles within the arm's limits"
        )
    return pose


# m: how far a lift that has no IK solution straight up is drawn in towards the base, tried in turn
LIFT_DRAW_IN = (0.0, 0.05, 0.1, 0.15, 0.2)
# m: an object that sank less than this in the hand between the contact and the carry is taken as
# not sunk (the estimate's own noise); a 30 mm cube sinks about 44 mm as the fingers close
SINK_THRESHOLD = 0.005


class FingerClose:
    """The fingers' commanded angle (rad, every finger alike): open, or closing from a time.

    A close ramps the angle from open at a finger speed (rad/s; ``math.inf``: at once, to closed,
    the fingers then close at their rated speed) up to the hand's closed angle.
    """

    def __init__(self, close_angle: float, period: float) -> None:
        self.close_angle, self.period = close_angle, period
        self._since: float | None = None  # s: the close, None: open
        self._speed = math.inf

    def close(self, now: float, speed: float) -> None:
        """Start closing at ``now`` (s), at ``speed`` (rad/s); a close under way goes on."""
        if self._since is None:
            self._since, self._speed = now, speed

    def open(self) -> None:
        """Open the fingers at once."""
        self._since = None

    @property
    def closing(self) -> bool:
        """Whether a close has been commanded (and not opened again since)."""
        return self._since is not None

    @property
    def caught(self) -> bool:
        """Whether the fingers close at once (a catch), not along a ramp."""
        return self.closing and self._speed == math.inf

    def command(self, now: float) -> tuple[float, float]:
        """Return the angle (rad) and speed (rad/s) to command for the period from ``now`` (s)."""
        if self._since is None:
            return 0.0, 0.0
        angle = self._speed * (now - self._since + self.period)
        if angle >= self.close_angle:
            return self.close_angle, 0.0
        return angle, self._speed


class HandClosing:
    """The hand's close after one contact: since when, and whether the hand still follows."""

    def __init__(self, config) -> None:
        self.config = config
        self.since = 0.0  # s: the contact
        self.following = False

    def begin(self, now: float, follow: bool) -> None:
        """Start closing at ``now`` (s); ``follow``: the hand first stays on the object."""
        self.since, self.following = now, follow

    def follows(self, now: float) -> bool:
        """Whether the hand should still be on the object at ``now`` (s)."""
        return self.following and now - self.since < self.config.closing_follow_time

    def closed(self, now: float) -> bool:
        """Whether the fingers have had ``closing_time`` to close by ``now`` (s)."""
        return now - self.since >= self.config.closing_time


class Carry:
    """One carry: its target, set at the start, and its verdict (see the module docstring)."""

    def __init__(self, arm: ArmModel, config, home: np.ndarray) -> None:
        self.arm, self.config, self.home = arm, config, home
        self._target: tuple[np.ndarray, str] = (home, "home")  # joints (rad), label
        self._arrived: float | None = None  # s: when the hand reached the target
        self.contact_height: float | None = None  # m, base z: the object's grasp point at contact

    def note_contact(self, object_z: float) -> None:
        """Remember the height (m, base z) of the object's grasp point estimate at the contact."""
        self.contact_height = float(object_z)

    def begin(self, q: np.ndarray, object_z: float | None = None) -> str:
        """Set the target from the hand's commanded joints ``q`` (rad); return its label.

        ``object_z``: the object's grasp point now (estimate, m, base z). A lift rises by as much
        more as the object has sunk in the hand since the contact (:meth:`note_contact`): a small
        body that settled into the hand as the fingers closed is lifted ``lift_height`` above
        where it was met, as the benchmarks judge it.
        """
        sunk = 0.0
        if object_z is not None and self.contact_height is not None:
            sunk = self.contact_height - float(object_z)
            sunk = sunk if sunk >= SINK_THRESHOLD else 0.0
        self._target = self._lifted_pose(q, sunk) or (self.home, "home")
        self._arrived = None
        return self._target[1]

    def _lifted_pose(self, q: np.ndarray, sunk: float = 0.0) -> tuple[np.ndarray, str] | None:
        """Return the joints that lift the grasp point ``lift_height`` + ``sunk`` (m), and a label.

        Straight up, or, where that pose has no IK solution (a grasp at the reach's edge), as
        high and drawn in towards the base's z axis by up to ``LIFT_DRAW_IN`` (m, in steps). None
        without a lift (carry home), or when none of these has a solution (home then).
        """
        lift = self.config.lift_height
        if lift <= 0.0:
            return None
        T = grasp_point_pose(self.arm, q)
        T[2, 3] += lift + sunk
        inward = -T[:2, 3] / max(float(np.linalg.norm(T[:2, 3])), 1e-9)
        for draw_in in LIFT_DRAW_IN:
            pose = T.copy()
            pose[:2, 3] += draw_in * inward
            try:
                lifted = ik_nearest(pose @ np.linalg.inv(self.arm.hand.grasp_point), q, self.arm).q
            except KinematicsError:
                continue
            sunk_note = f" ({(lift + sunk) * 1e3:.0f} mm: it sank in the hand)" if sunk else ""
            return lifted, f"lifted {lift * 1e3:.0f} mm{sunk_note}" + (
                f", drawn in {draw_in * 1e3:.0f} mm" if draw_in else ""
            )
        return None

    def step(
        self, now: float, setpoint: JointSetpoint, body_frame: BodyFrame, estimator
    ) -> CarryVerdict | None:
        """Move ``setpoint`` one cycle towards the target; there, return the verdict (else None).

        The verdict waits, holding at the target, for a sample taken since the hand arrived (at
        most ``lost_timeout``), and judges by where that sample puts the object: a tracker's
        latency and rate (0.14 s and 5 Hz at Columbia's benchmark) would otherwise show the
        object where it was before the carry, and a filter tuned to the object's own slow motion
        lags a carried one or gates its samples out. Without such a sample, the estimate decides.
        """
        target, where = self._target
        if not setpoint.move_towards(target):
            self._arrived = None
            return None
        if self._arrived is None:
            self._arrived = now
        newest = estimator.newest_sample
        fresh = newest is not None and newest[0] >= self._arrived
        if not fresh and now - self._arrived < self.config.lost_timeout:
            return None
        body = body_frame.at(now, estimator)
        point = body.grasp.position
        if fresh:  # the sample's centre, with the body's grasp offset as the estimate turns it
            point = newest[1] + (body.grasp.position - body.centre.position)
        gap = float(np.linalg.norm(point - grasp_point_pose(self.arm, setpoint.q)[:3, 3]))
        held = gap < self.config.success_distance
        return CarryVerdict(
            held,
            f"{where} with the object {gap * 1e3:.1f} mm from the grasp point"
            + ("" if held else ": the object was lost"),
        )
