"""An error-state Kalman filter of an object's rotation, angular velocity and acceleration.

The nominal state is the rotation R (object frame in the base frame), the angular velocity omega
and the angular acceleration alpha (rad/s, rad/s^2, base frame); the filter's state is the error
delta = (dtheta, domega, dalpha), R = Exp(dtheta) R_nominal, so that the rotation is never a set
of angles and the filter has no singularity. The model is constant angular acceleration driven by
white angular jerk (sigma ``jerk_sigma``), per axis filterpy's white-noise model as the
position filters use it; a measurement is a rotation (from the markers' pose fit) with
its 3x3 covariance (rad^2, base-frame small angles), and its innovation is Log(Z R^T).

The error state's linear algebra is filterpy's KalmanFilter's (predict; update with the
Joseph-form covariance), compiled (:mod:`~geograsp_controller.rotation_kernels`, checked against
filterpy in the tests); after each update the error is moved into the nominal state and reset to
zero. A
measurement whose normalized innovation squared (NIS) exceeds ``gate`` is refused and counted; the
running mean of the accepted NIS (3 for a consistent filter, 3-dof innovations) tells whether the
model fits. Units: rad, s. Without ROS.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np
from geograsp_core import rotations

from . import rotation_kernels as kernels
from .process_noise import white_jerk


ROTATION_JERK_SIGMA = 0.05  # rad/s^3: default white angular jerk
# 0.2 let each 4 ms control cycle see the estimate jump 0.9 mrad and 0.03 rad/s (markers 20-50 mm
# apart, 0.1 mm noise); the joint setpoints jumped 1-3 mrad with it and the wrist's servo answered
# each jump with 0.05-0.1 rad/s. 0.05 halves the angular velocity mismatch at the first touch and
# still follows the shipped turns (the 90 deg box turn, the tumbling bottle's precession).


@dataclass(frozen=True)
class RotationFilterConfig:
    """The rotation filter's model and gate."""

    jerk_sigma: float = ROTATION_JERK_SIGMA  # rad/s^3: white angular jerk (filterpy's Q)
    initial_rate_sigma: float = 10.0  # rad/s: angular velocity unknown at the first sample
    initial_acceleration_sigma: float = 50.0  # rad/s^2
    gate: float = 16.27  # NIS above this (chi-square, 3 dof, 0.999) refuses the measurement
    nis_window: int = 50  # accepted samples in the running mean of the NIS
    restart_after_rejections: int = 25  # refused in a row: the motion changed (caught, dropped)


class RotationFilter:
    """Track an object's rotation from rotation measurements (see the module docstring)."""

    def __init__(self, config: RotationFilterConfig = RotationFilterConfig()) -> None:
        self.config = config
        self.rotation: np.ndarray | None = None
        self.angular_velocity = np.zeros(3)
        self.angular_acceleration = np.zeros(3)
        self.time: float | None = None
        self.rejected = 0
        self.restarts = 0  # times the filter restarted after restart_after_rejections refusals
        self._rejected_in_a_row = 0
        self._nis: deque[float] = deque(maxlen=config.nis_window)
        self._noise_cache: dict[float, np.ndarray] = {}
        self._P = np.eye(9)  # the error state's covariance
        self._sigmas: dict[int, float] = {}  # largest sigma per block, until the next change

    @property
    def covariance(self) -> np.ndarray:
        """Return the error state's 9x9 covariance: dtheta, domega, dalpha."""
        return self._P.copy()

    @property
    def angular_velocity_sigma(self) -> float:
        """Return the largest standard deviation of the angular velocity (rad/s, inf at first)."""
        return self._largest_sigma(3)

    @property
    def angular_acceleration_sigma(self) -> float:
        """Return the largest standard deviation of the angular acceleration (rad/s^2)."""
        return self._largest_sigma(6)

    def _largest_sigma(self, first: int) -> float:
        """Return the largest standard deviation of the 3x3 covariance block from ``first``."""
        if self.rotation is None:
            return math.inf
        sigma = self._sigmas.get(first)
        if sigma is None:
            end = first + 3
            block = self._P[first:end, first:end]
            sigma = self._sigmas[first] = math.sqrt(max(np.linalg.eigvalsh(block)[-1], 0.0))
        return sigma

    @property
    def mean_nis(self) -> float:
        """Return the running mean of the accepted NIS (NaN before the first update)."""
        return float(np.mean(self._nis)) if self._nis else float("nan")

    @property
    def initialized(self) -> bool:
        return self.rotation is not None

    def state_at(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return the (rotation, angular velocity, angular acceleration) predicted at ``t`` (s).

        Constant angular acceleration from the last update; the filter is not changed. Raises
        RuntimeError before the first measurement.
        """
        if self.rotation is None:
            raise RuntimeError("the rotation filter has no measurement yet")
        dt = max(t - self.time, 0.0)
        w, a = self.angular_velocity, self.angular_acceleration
        rotation = rotations.exp(w * dt + 0.5 * a * dt * dt) @ self.rotation
        return rotation, w + a * dt, a.copy()

    def _start(self, t: float, Z: np.ndarray, R: np.ndarray) -> None:
        c = self.config
        self.rotation = Z.copy()
        self.angular_velocity = np.zeros(3)
        self.angular_acceleration = np.zeros(3)
        self.time = t
        P = np.zeros((9, 9))
        P[:3, :3] = R
        P[3:6, 3:6] = np.eye(3) * c.initial_rate_sigma**2
        P[6:, 6:] = np.eye(3) * c.initial_acceleration_sigma**2
        self._P = P
        self._sigmas.clear()

    def _noise(self, dt: float) -> np.ndarray:
        """Return the 9x9 process noise of a step of ``dt`` s (kept for the last few steps)."""
        Q = self._noise_cache.get(dt)
        if Q is None:
            per_axis = white_jerk(dt, self.config.jerk_sigma**2)
            Q = np.zeros((9, 9))
            for i in range(3):  # filterpy's (angle, rate, acceleration) block, per axis
                idx = [i, 3 + i, 6 + i]
                Q[np.ix_(idx, idx)] = per_axis
            if len(self._noise_cache) >= 8:
                self._noise_cache.clear()
            self._noise_cache[dt] = Q
        return Q

    def predict(self, t: float) -> None:
        """Propagate the nominal state and the error covariance to time ``t`` (s)."""
        if self.time is None or t <= self.time:
            return
        dt = t - self.time
        self._own_state()
        kernels.predict(
            self.rotation,
            self.angular_velocity,
            self.angular_acceleration,
            self._P,
            dt,
            self._noise(dt),
        )
        self._sigmas.clear()
        self.time = t

    def _own_state(self) -> None:
        """Give the nominal state new arrays.

        The kernels change them in place, and a caller may hold the previous ones.
        """
        self.rotation = self.rotation.copy()
        self.angular_velocity = self.angular_velocity.copy()
        self.angular_acceleration = self.angular_acceleration.copy()

    def update(self, t: float, Z, R) -> bool:
        """Take the rotation measurement ``Z`` (3, 3) with covariance ``R`` (3, 3) at ``t``.

        Returns False, and counts it in :attr:`rejected`, when its NIS is above the gate.
        """
        Z = np.ascontiguousarray(Z, dtype=float)
        R = np.ascontiguousarray(R, dtype=float)
        if self.rotation is None:
            self._start(t, Z, R)
            return True
        self.predict(t)
        self._own_state()
        accepted, nis = kernels.update(
            self.rotation,
            self.angular_velocity,
            self.angular_acceleration,
            self._P,
            Z,
            R,
            self.config.gate,
        )
        if not accepted:
            self.rejected += 1
            self._rejected_in_a_row += 1
            if self._rejected_in_a_row >= self.config.restart_after_rejections:
                self._start(t, Z, R)  # the model no longer fits (caught, dropped): start again
                self.restarts += 1
                self._rejected_in_a_row = 0
                self._nis.clear()
            return False
        self._rejected_in_a_row = 0
        self._sigmas.clear()
        self._nis.append(nis)
        return True
