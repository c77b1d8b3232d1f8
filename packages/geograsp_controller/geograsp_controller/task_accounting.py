"""What the grasp task counts: the contact report, the overrun window, the inputs' health.

Pure: no rclpy. Units: m, s, rad.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from geograsp_core import rotations

from .body_frame import BodyFrame, BodyState


@dataclass
class ContactReport:
    """The hand against the object at contact (thesis 3.3's contact errors)."""

    time: float  # s since the task's first cycle
    position_error: float  # m
    velocity_error: float  # m/s
    acceleration_error: float  # m/s^2
    orientation_error: float = math.nan  # rad between the hand and the grasp frame
    angular_velocity_error: float = math.nan  # rad/s, |omega_hand - omega_grasp frame|

    def describe(self, turning: bool) -> str:
        """Return the transition's "contact: ... mismatch" text (``turning``: a grasp frame)."""
        text = f"contact: {self.position_error * 1e3:.1f} mm, {self.velocity_error * 1e3:.0f} mm/s"
        if turning:
            text += (
                f", {math.degrees(self.orientation_error):.1f} deg,"
                f" {self.angular_velocity_error:.3f} rad/s"
            )
        return text + " mismatch"


def contact_report(
    elapsed: float,
    hand_pose: np.ndarray,
    hand_twist: np.ndarray,
    body: BodyState,
    acceleration_error: float,
) -> ContactReport:
    """Return the contact report of the hand against the object's estimate ``body``.

    ``hand_pose``: the grasp-point frame (4x4, base) and ``hand_twist`` its (v, w) from the
    measured joints; ``elapsed`` (s since the task started) and ``acceleration_error`` (m/s^2,
    the last commanded grasp-point acceleration against the object's) as measured by the task.
    The orientation and angular velocity errors only for a body with a grasp frame.
    """
    obj = body.grasp
    report = ContactReport(
        elapsed,
        float(np.linalg.norm(hand_pose[:3, 3] - obj.position)),
        float(np.linalg.norm(hand_twist[:3] - obj.velocity)),
        acceleration_error,
    )
    if body.frame is not None:
        report.orientation_error = rotations.angle_between(hand_pose[:3, :3], body.frame.rotation)
        report.angular_velocity_error = float(
            np.linalg.norm(hand_twist[3:] - body.frame.angular_velocity)
        )
    return report


class OverrunWindow:
    """The last ``window`` s of control cycles (at ``period`` s), and how many overran."""

    def __init__(self, window: float, period: float) -> None:
        self._history: deque[bool] = deque(maxlen=max(1, round(window / period)))
        self.overruns = 0  # cycles in the window that overran

    @property
    def cycles(self) -> int:
        """Return how many cycles the window holds (at most its length)."""
        return len(self._history)

    def count(self, overrun: bool, max_fraction: float) -> bool:
        """Record one cycle; True when the window is full and more than ``max_fraction`` overran.

        Sustained slowness; a short stall of the machine, a few cycles, is only counted.
        """
        history = self._history
        if len(history) == history.maxlen:
            self.overruns -= history[0]
        history.append(overrun)
        self.overruns += overrun
        return len(history) == history.maxlen and self.overruns > max_fraction * len(history)

    def summary(self) -> str:
        """Say how many of the window's cycles overran."""
        return f"{self.overruns} of the last {self.cycles} control cycles overran their period"


class InputHealth:
    """Whether the object's estimate is fresh each cycle, and the streak of fresh cycles.

    ``config``: the task's (``lost_timeout``); ``body_frame``: the task's, which says whether a
    body's orientation is missing.
    """

    def __init__(self, config, body_frame: BodyFrame) -> None:
        self.config, self.body_frame = config, body_frame
        self.valid_streak = 0  # fresh cycles in a row (``reacquire_samples`` ends TARGET_LOST)
        self._restarts_seen = 0  # estimator restarts seen (and recovered from)

    def check(
        self, now: float, estimator, tracker_lost: str | None, holding: bool, approaching: bool
    ) -> tuple[bool, str]:
        """Return whether the object's estimate is fresh at ``now`` (s), and why not when not.

        Not fresh: the tracker is known gone (``tracker_lost``, its reason), no valid sample for
        ``lost_timeout``, a body's orientation missing (unless the hand is ``holding`` it), or the
        estimate restarted (the object jumped) while ``approaching`` and not yet converged again.
        Counts the streak of fresh cycles.
        """
        fresh = (
            tracker_lost is None
            and estimator.initialized
            and estimator.time_since_measurement(now) <= self.config.lost_timeout
        )
        lost_reason = (
            tracker_lost or f"no valid OPTOTRAK sample for {self.config.lost_timeout * 1e3:.0f} ms"
        )
        if fresh and not holding:
            missing = self.body_frame.orientation_missing(now)
            if missing:
                fresh, lost_reason = False, missing
        restarts = getattr(estimator, "reinitialized", 0)
        if restarts != self._restarts_seen:
            if estimator.ready() or not approaching:
                # converged again, or not approaching: after the close command the hand stopping
                # the object is the expected jump
                self._restarts_seen = restarts
            else:  # the filter restarted (the object jumped): not tracked yet
                fresh = False
                lost_reason = (
                    "the object jumped away from its tracked motion (the estimate restarted after "
                    f"{estimator.config.reinit_after_rejections} outliers in a row)"
                )
        self.valid_streak = self.valid_streak + 1 if fresh else 0
        return fresh, lost_reason
