"""Checks of every sensor input the controller reads, without ROS: a bad value is rejected with a reason
and counted, never passed on, so no estimator state or setpoint can become non-finite.

- OPTOTRAK pose samples: NaN, inf, the OPTOTRAK's own missing-marker value (-3.697314e28, or any coordinate
  beyond ``max_coordinate``), a covariance that is not finite, symmetric and positive semi-definite, a
  stamp older than ``max_age`` or newer than ``max_future`` relative to the robot clock.
- Orientations (marker frames): quaternions whose norm is not 1 within ``quaternion_tolerance``.
- IR samples: voltages NaN, inf or outside the electrical range; a sample with any bad voltage is dropped
  whole (a bad IR reading never reaches the hand logic).
- Joint states: names that do not cover the arm's joints, position or velocity arrays whose lengths do
  not match the names, NaN or inf.

Units: m, s, V, rad.
"""
from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field

import numpy as np

OPTOTRAK_MISSING = -3.697314e28     # what the OPTOTRAK reports for a marker it cannot see


@dataclass(frozen=True)
class ValidationLimits:
    max_coordinate: float = 10.0         # m: beyond this a coordinate is the missing-marker value or garbage
    max_age: float = 0.5                 # s: older samples are stale
    max_future: float = 0.05             # s: samples stamped further ahead of the robot clock are refused
    quaternion_tolerance: float = 1e-3
    voltage_min: float = 0.0             # V, the IR amplifier's electrical range
    voltage_max: float = 5.0
    max_speed: float = 100.0             # m/s: an object state beyond this is garbage
    max_acceleration: float = 1000.0     # m/s^2
    max_clock_jump: float = 1.0          # s: a stamp this far from the stream's clock is refused


@dataclass
class InputValidator:
    """Counts rejections by reason (``rejected``) and answers each check with None (accepted) or the reason."""

    limits: ValidationLimits = field(default_factory=ValidationLimits)
    rejected: Counter = field(default_factory=Counter)

    def _reject(self, reason: str) -> str:
        self.rejected[reason] += 1
        return reason

    @property
    def total_rejected(self) -> int:
        return sum(self.rejected.values())

    def pose_sample(self, stamp: float, position, covariance, now: float | None) -> str | None:
        """Reason to refuse an OPTOTRAK centre sample at ``stamp`` (s) given the robot clock ``now``."""
        lim = self.limits
        if not math.isfinite(stamp):
            return self._reject("pose: stamp not finite")
        p = np.asarray(position, dtype=float)
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            return self._reject("pose: NaN or inf position")
        if np.any(np.abs(p) > lim.max_coordinate):
            missing = np.any(np.isclose(p, OPTOTRAK_MISSING, rtol=1e-6))
            return self._reject("pose: missing-marker value" if missing else "pose: position out of range")
        if covariance is not None:
            C = np.asarray(covariance, dtype=float)
            if C.size != 9 or not np.all(np.isfinite(C)):
                return self._reject("pose: covariance not finite")
            C = C.reshape(3, 3)
            if not np.allclose(C, C.T, atol=1e-12) or np.min(np.linalg.eigvalsh(0.5 * (C + C.T))) < -1e-12:
                return self._reject("pose: covariance not symmetric positive semi-definite")
        if now is not None and math.isfinite(now):
            if stamp < now - lim.max_age:
                return self._reject("pose: stale stamp")
            if stamp > now + lim.max_future:
                return self._reject("pose: stamp in the future")
        return None

    def clock_stamp(self, stamp: float, clock: float, what: str) -> str | None:
        """Reason to refuse a stamp of a stream whose clock is at ``clock`` (-inf before the first message):
        not finite, or more than ``max_clock_jump`` away from it."""
        if not math.isfinite(stamp):
            return self._reject(f"{what}: stamp not finite")
        if math.isfinite(clock) and abs(stamp - clock) > self.limits.max_clock_jump:
            return self._reject(f"{what}: stamp jumps {stamp - clock:+.3g} s")
        return None

    def object_state(self, position, velocity, acceleration, orientation_xyzw) -> str | None:
        """Reason to refuse a ground-truth object state (m, m/s, m/s^2, unit quaternion)."""
        lim = self.limits
        values = np.array([*position, *velocity, *acceleration], dtype=float)
        if values.shape != (9,) or not np.all(np.isfinite(values)):
            return self._reject("object_truth: NaN or inf")
        if (np.any(np.abs(values[:3]) > lim.max_coordinate) or np.any(np.abs(values[3:6]) > lim.max_speed)
                or np.any(np.abs(values[6:]) > lim.max_acceleration)):
            return self._reject("object_truth: out of range")
        reason = self.quaternion(orientation_xyzw)
        return None if reason is None else reason

    def quaternion(self, xyzw) -> str | None:
        q = np.asarray(xyzw, dtype=float)
        if q.shape != (4,) or not np.all(np.isfinite(q)):
            return self._reject("orientation: NaN or inf")
        if abs(float(np.linalg.norm(q)) - 1.0) > self.limits.quaternion_tolerance:
            return self._reject("orientation: quaternion not unit")
        return None

    def ir_sample(self, voltages) -> str | None:
        v = np.asarray(voltages, dtype=float)
        if v.size == 0:
            return self._reject("ir: no voltages")
        if not np.all(np.isfinite(v)):
            return self._reject("ir: NaN or inf voltage")
        if np.any(v < self.limits.voltage_min) or np.any(v > self.limits.voltage_max):
            return self._reject("ir: voltage outside the electrical range")
        return None

    def joint_state(self, names, position, velocity, joint_names) -> tuple[np.ndarray, np.ndarray] | str:
        """(q, qd) in ``joint_names`` order, or the reason the message is refused. An empty velocity array
        means zero velocities (allowed by sensor_msgs/JointState)."""
        names = list(names)
        if len(position) != len(names) or (len(velocity) not in (0, len(names))):
            return self._reject("joint_state: array lengths do not match the names")
        try:
            idx = [names.index(n) for n in joint_names]
        except ValueError:
            return self._reject("joint_state: names do not cover the arm's joints")
        q = np.array([position[i] for i in idx], dtype=float)
        qd = np.array([velocity[i] for i in idx], dtype=float) if len(velocity) else np.zeros(len(idx))
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(qd))):
            return self._reject("joint_state: NaN or inf")
        return q, qd
