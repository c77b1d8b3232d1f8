"""Checks of every sensor input the controller reads, without ROS.

A bad value is rejected with a reason and counted, never passed on, so no estimator state or
setpoint can become non-finite.

- OPTOTRAK pose samples: NaN, inf, the OPTOTRAK's own missing-marker value (-3.697314e28, or any
  coordinate beyond ``max_coordinate``), a covariance that is not finite, symmetric and positive
  semi-definite, a stamp older than ``max_age`` or newer than ``max_future`` relative to the robot
  clock.
- Orientations (marker frames): quaternions whose norm is not 1 within ``quaternion_tolerance``.
- IR samples: voltages NaN, inf or outside the electrical range; a sample with any bad voltage is
  dropped whole (a bad IR reading never reaches the hand logic).
- Joint states: names that do not cover the arm's joints, position or velocity arrays whose lengths
  do not match the names, NaN or inf.

Units: m, s, V, rad.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field

import numpy as np

OPTOTRAK_MISSING = -3.697314e28  # what the OPTOTRAK reports for a marker it cannot see


@dataclass(frozen=True)
class ValidationLimits:
    max_coordinate: float = (
        10.0  # m: beyond this a coordinate is the missing-marker value or garbage
    )
    max_age: float = 0.5  # s: older samples are stale
    max_future: float = 0.05  # s: samples stamped further ahead of the robot clock are refused
    quaternion_tolerance: float = 1e-3
    voltage_min: float = 0.0  # V, the IR amplifier's electrical range
    voltage_max: float = 5.0
    max_speed: float = 100.0  # m/s: an object state beyond this is garbage
    max_acceleration: float = 1000.0  # m/s^2
    max_clock_jump: float = 1.0  # s: a stamp this far from the stream's clock is refused


@dataclass(frozen=True)
class JointStateCheck:
    """The outcome of checking a joint state.

    Its positions and velocities in the arm's joint order (rad, rad/s) when accepted, else
    ``reason``.
    """

    position: np.ndarray | None
    velocity: np.ndarray | None
    reason: str | None = None

    @classmethod
    def refused(cls, reason: str) -> "JointStateCheck":
        return cls(None, None, reason)

    @property
    def accepted(self) -> bool:
        return self.reason is None


@dataclass
class InputValidator:
    """Counts rejections by reason and answers each check with None or the reason."""

    limits: ValidationLimits = field(default_factory=ValidationLimits)
    rejected: Counter = field(default_factory=Counter)

    def _reject(self, reason: str) -> str:
        self.rejected[reason] += 1
        return reason

    def count(self, reason: str) -> str:
        """Count a refusal decided by the caller (e.g. a sample out of order)."""
        return self._reject(reason)

    @property
    def total_rejected(self) -> int:
        return sum(self.rejected.values())

    def pose_sample(
        self, stamp: float, position, covariance, now: float | None, source: str = "pose"
    ) -> str | None:
        """Reason to refuse an object-centre sample at ``stamp`` (s) given the robot clock ``now``.

        An OPTOTRAK sample, or with ``source`` "ir pose" an IR fix (the reasons start with
        ``source``). (Plain floats: this runs for every sample, a thousand times a second.)
        """
        lim = self.limits
        if not math.isfinite(stamp):
            return self._reject(f"{source}: stamp not finite")
        try:
            x, y, z = (float(c) for c in position)
        except (TypeError, ValueError):
            return self._reject(f"{source}: NaN or inf position")
        if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(z)):
            return self._reject(f"{source}: NaN or inf position")
        m = lim.max_coordinate
        if abs(x) > m or abs(y) > m or abs(z) > m:
            missing = any(
                abs(c - OPTOTRAK_MISSING) <= 1e-6 * abs(OPTOTRAK_MISSING) for c in (x, y, z)
            )
            return self._reject(
                f"{source}: missing-marker value"
                if missing
                else f"{source}: position out of range"
            )
        if covariance is not None:
            c = [float(v) for v in covariance]
            if len(c) != 9 or not all(math.isfinite(v) for v in c):
                return self._reject(f"{source}: covariance not finite")
            if not _symmetric_psd3(c, 1e-12):
                return self._reject(f"{source}: covariance not symmetric positive semi-definite")
        if now is not None and math.isfinite(now):
            if stamp < now - lim.max_age:
                return self._reject(f"{source}: stale stamp")
            if stamp > now + lim.max_future:
                return self._reject(f"{source}: stamp in the future")
        return None

    def clock_stamp(self, stamp: float, clock: float, what: str) -> str | None:
        """Reason to refuse a stamp of a stream whose clock is at ``clock``.

        ``clock`` is -inf before the first message. Refused: a stamp not finite, or more than
        ``max_clock_jump`` away from the clock.
        """
        if not math.isfinite(stamp):
            return self._reject(f"{what}: stamp not finite")
        if math.isfinite(clock) and abs(stamp - clock) > self.limits.max_clock_jump:
            return self._reject(f"{what}: stamp jumps {stamp - clock:+.3g} s")
        return None

    def object_state(self, position, velocity, acceleration, orientation_xyzw) -> str | None:
        """Reason to refuse a ground-truth object state (m, m/s, m/s^2, unit quaternion)."""
        lim = self.limits
        values = (*position, *velocity, *acceleration)
        if len(values) != 9 or not all(math.isfinite(v) for v in values):
            return self._reject("object_truth: NaN or inf")
        if (
            max(abs(v) for v in values[:3]) > lim.max_coordinate
            or max(abs(v) for v in values[3:6]) > lim.max_speed
            or max(abs(v) for v in values[6:]) > lim.max_acceleration
        ):
            return self._reject("object_truth: out of range")
        return self.quaternion(orientation_xyzw)

    def ground_truth(
        self, step, joint_position, position, orientation_xyzw, n_joints: int
    ) -> str | None:
        """Reason to refuse one sample of the simulator's ground truth.

        A negative step, joint positions that are not ``n_joints`` finite values (rad), a position
        that is not finite or out of range (m), a quaternion that is not unit.
        """
        if step < 0:
            return self._reject("ground_truth: negative step")
        if len(joint_position) != n_joints or not all(math.isfinite(v) for v in joint_position):
            return self._reject("ground_truth: joint positions not finite or of the wrong length")
        if len(position) != 3 or not all(math.isfinite(v) for v in position):
            return self._reject("ground_truth: NaN or inf position")
        if max(abs(v) for v in position) > self.limits.max_coordinate:
            return self._reject("ground_truth: position out of range")
        return self.quaternion(orientation_xyzw)

    def quaternion(self, xyzw) -> str | None:
        if len(xyzw) != 4 or not all(math.isfinite(v) for v in xyzw):
            return self._reject("orientation: NaN or inf")
        if abs(math.sqrt(sum(v * v for v in xyzw)) - 1.0) > self.limits.quaternion_tolerance:
            return self._reject("orientation: quaternion not unit")
        return None

    def pose_orientation(self, xyzw, pose_covariance) -> str | None:
        """Reason to refuse a sample's orientation: unit quaternion (x, y, z, w), 6x6 covariance.

        The covariance is 36 row-major values over (x, y, z, rx, ry, rz); its rotation block must
        be finite, symmetric and positive semi-definite (rad^2).
        """
        reason = self.quaternion(xyzw)
        if reason:
            return reason
        try:
            c = np.asarray(pose_covariance, dtype=float).ravel().tolist()
        except (TypeError, ValueError):
            c = []
        if len(c) != 36 or not math.isfinite(sum(c)):
            return self._reject("orientation: covariance not finite")
        block = [c[21], c[22], c[23], c[27], c[28], c[29], c[33], c[34], c[35]]
        if not _symmetric_psd3(block, 1e-15):
            return self._reject("orientation: covariance not symmetric positive semi-definite")
        return None

    def ir_sample(self, voltages) -> str | None:
        if len(voltages) == 0:
            return self._reject("ir: no voltages")
        lo, hi = self.limits.voltage_min, self.limits.voltage_max
        for v in voltages:
            if not lo <= v <= hi:  # NaN fails every comparison
                return self._reject(
                    "ir: NaN or inf voltage"
                    if not math.isfinite(v)
                    else "ir: voltage outside the electrical range"
                )
        return None

    def joint_state(self, names, position, velocity, joint_names) -> JointStateCheck:
        """Return the message's (q, qd) in ``joint_names`` order, or the reason it is refused.

        An empty velocity array means zero velocities (allowed by sensor_msgs/JointState).
        """
        names = list(names)
        if len(position) != len(names) or (len(velocity) not in (0, len(names))):
            return JointStateCheck.refused(
                self._reject("joint_state: array lengths do not match the names")
            )
        try:
            idx = [names.index(n) for n in joint_names]
        except ValueError:
            return JointStateCheck.refused(
                self._reject("joint_state: names do not cover the arm's joints")
            )
        q = [position[i] for i in idx]
        qd = [velocity[i] for i in idx] if len(velocity) else [0.0] * len(idx)
        if not all(math.isfinite(v) for v in q) or not all(math.isfinite(v) for v in qd):
            return JointStateCheck.refused(self._reject("joint_state: NaN or inf"))
        return JointStateCheck(np.array(q, dtype=float), np.array(qd, dtype=float))


def _symmetric_psd3(c: list[float], tolerance: float) -> bool:
    """Return whether the 3x3 matrix of the 9 row-major values ``c`` is symmetric PSD.

    Symmetric within ``tolerance``; positive semi-definite: every principal minor >= 0 (a small
    negative rounding allowed). Plain floats: this runs for every sample.
    """
    a, b, d, e, f, i = c[0], c[1], c[2], c[4], c[5], c[8]
    if abs(b - c[3]) > tolerance or abs(d - c[6]) > tolerance or abs(f - c[7]) > tolerance:
        return False
    tol = -1e-18
    return (
        min(
            a,
            e,
            i,
            a * e - b * b,
            a * i - d * d,
            e * i - f * f,
            a * (e * i - f * f) - b * (b * i - f * d) + d * (b * f - e * d),
        )
        >= tol
    )
