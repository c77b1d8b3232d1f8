"""Kalman filter of the object's position, velocity and acceleration from OPTOTRAK samples (filterpy).

Per axis a constant-acceleration model driven by white jerk noise (sigma ``jerk_sigma`` m/s^3): state
[x, vx, ax, y, vy, ay, z, vz, az] in the base frame. Each valid sample (stamped, with its covariance) is
first gated: its innovation's squared Mahalanobis distance must be below ``gate_chi2`` (default the
99.9 % point of chi-square with 3 degrees of freedom), else it is rejected and counted. Between samples
and through marker occlusions the filter predicts ("use the latest data to predict", thesis 3.3), and its
covariance grows; :meth:`state_at` extrapolates without changing the filter.

Acceleration: with sub-millimetre noise at 1 kHz, the filter's acceleration (the second derivative of
the position) is noisy: about 13 m/s^2 (1 sigma) at the default ``jerk_sigma``. A second, smooth filter on
the same accepted samples assumes a nearly constant acceleration (``smooth_jerk_sigma``, 0.1 m/s^3:
about 0.5 m/s^2 sigma). Its hypothesis is checked: the mean normalized innovation squared over the last
``nis_window`` samples must stay below ``max_nis_mean`` (3 expected for 3-dof innovations). While it
holds (a throw, a drop, a slow sweep), the reported acceleration and its sigma are the smooth filter's;
when the object jerks (a fast oscillation, the start of a reach), they are the fast filter's. Position and
velocity always come from the fast filter; between samples and through occlusions they are extrapolated
with the reported acceleration.

Units: m, s. Times are the samples' stamps (simulated or robot clock).
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np
from filterpy.common import Q_discrete_white_noise
from filterpy.kalman import KalmanFilter

from .geometric import KinematicState

CHI2_3DOF_999 = 16.266


class EstimatorError(ValueError):
    """Invalid estimator input (non-finite values, time going backwards beyond tolerance)."""


@dataclass(frozen=True)
class EstimatorConfig:
    jerk_sigma: float = 5.0              # m/s^3, process noise (a ball moved by hand; 0 for ballistic flight)
    initial_velocity_sigma: float = 2.0  # m/s
    initial_acceleration_sigma: float = 10.0  # m/s^2
    gate_chi2: float = CHI2_3DOF_999
    ready_velocity_sigma: float = 0.1    # m/s: the state is usable once the velocity is known this well
    min_measurement_sigma: float = 1e-4  # m: floor on the measurement noise
    smooth_jerk_sigma: float = 0.1       # m/s^3: the smooth (near-constant-acceleration) filter
    nis_window: int = 100                # samples over which the smooth filter's consistency is judged
    max_nis_mean: float = 4.0            # 3 expected; 4 is about 4 standard errors above for 100 samples


def _transition(dt: float) -> np.ndarray:
    block = np.array([[1.0, dt, 0.5 * dt * dt], [0.0, 1.0, dt], [0.0, 0.0, 1.0]])
    return np.kron(np.eye(3), block)


class ObjectEstimator:
    def __init__(self, config: EstimatorConfig | None = None) -> None:
        self.config = config or EstimatorConfig()
        self.kf = KalmanFilter(dim_x=9, dim_z=3)
        self.kf.H = np.zeros((3, 9))
        self.kf.H[0, 0] = self.kf.H[1, 3] = self.kf.H[2, 6] = 1.0
        self.smooth = KalmanFilter(dim_x=9, dim_z=3)
        self.smooth.H = self.kf.H.copy()
        self._nis: deque[float] = deque(maxlen=self.config.nis_window)
        self._nis_sum = 0.0
        self.time: float | None = None
        self.last_measurement_time = -math.inf
        self.accepted = 0
        self.rejected = 0
        self.invalid = 0
        self._models: dict[float, tuple[np.ndarray, np.ndarray]] = {}
        self._state_cache: tuple | None = None

    @property
    def initialized(self) -> bool:
        return self.time is not None

    def reset(self) -> None:
        self.time = None
        self.last_measurement_time = -math.inf
        self._nis.clear()
        self._nis_sum = 0.0

    @property
    def smooth_consistent(self) -> bool:
        """True when the near-constant-acceleration hypothesis fits the last ``nis_window`` samples."""
        return len(self._nis) == self._nis.maxlen and self._nis_sum / len(self._nis) <= self.config.max_nis_mean

    def _model(self, dt: float, smooth: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """F and Q for a step of dt (of the fast or the smooth filter), memoised (the sample period repeats)."""
        key = (round(dt, 9), smooth)
        cached = self._models.get(key)
        if cached is None:
            sigma = self.config.smooth_jerk_sigma if smooth else self.config.jerk_sigma
            cached = (_transition(dt), Q_discrete_white_noise(dim=3, dt=dt, var=sigma ** 2, block_size=3))
            if len(self._models) < 64:
                self._models[key] = cached
        return cached

    def _predict(self, dt: float) -> None:
        if dt <= 0:
            return
        self.kf.F, self.kf.Q = self._model(dt)
        self.kf.predict()
        self.smooth.F, self.smooth.Q = self._model(dt, smooth=True)
        self.smooth.predict()
        self.time += dt

    def predict_to(self, t: float) -> None:
        if self.time is not None and t > self.time:
            self._predict(t - self.time)

    def update(self, t: float, position, covariance=None, max_lag: float = 0.0) -> bool:
        """Fuse one valid sample. Returns False (and counts it) when gated out or invalid. A sample up to
        ``max_lag`` s older than the filter is carried forward to it (for a sensor batched differently)."""
        z = np.asarray(position, dtype=float)
        if z.shape != (3,) or not np.all(np.isfinite(z)) or not math.isfinite(t):
            self.invalid += 1
            return False
        sigma2 = self.config.min_measurement_sigma ** 2
        R = np.eye(3) * sigma2
        if covariance is not None:
            C = np.asarray(covariance, dtype=float).reshape(3, 3)
            if np.all(np.isfinite(C)):
                R = 0.5 * (C + C.T) + np.eye(3) * sigma2
        if self.time is None:
            c = self.config
            self.kf.x = np.zeros((9, 1))
            self.kf.x[[0, 3, 6], 0] = z
            self.kf.P = np.diag([R[0, 0], c.initial_velocity_sigma ** 2, c.initial_acceleration_sigma ** 2,
                                 R[1, 1], c.initial_velocity_sigma ** 2, c.initial_acceleration_sigma ** 2,
                                 R[2, 2], c.initial_velocity_sigma ** 2, c.initial_acceleration_sigma ** 2])
            self.smooth.x = self.kf.x.copy()
            self.smooth.P = self.kf.P.copy()
            self._nis.clear()
            self._nis_sum = 0.0
            self.time = t
            self.last_measurement_time = t
            self.accepted += 1
            return True
        if t < self.time - 1e-9:
            lag = self.time - t
            if lag > max_lag:
                self.invalid += 1      # older than the filter: out of order, not used
                return False
            # a slightly late sample (another sensor's batching): carry it to the filter's time along the
            # estimated motion, its noise grown by the velocity uncertainty over the lag
            x = self.kf.x[:, 0]
            z = z + x[[1, 4, 7]] * lag + 0.5 * x[[2, 5, 8]] * lag * lag
            R = R + self.kf.P[np.ix_([1, 4, 7], [1, 4, 7])] * lag * lag
            t = self.time
        self._predict(t - self.time)
        y = z - (self.kf.H @ self.kf.x)[:, 0]
        S = self.kf.H @ self.kf.P @ self.kf.H.T + R
        d2 = float(y @ np.linalg.solve(S, y))
        if d2 > self.config.gate_chi2:
            self.rejected += 1
            return False
        self.kf.update(z, R=R)
        self.smooth.update(z, R=R)
        y = self.smooth.y[:, 0]              # the smooth filter's innovation and its inverse covariance
        nis = float(y @ self.smooth.SI @ y)
        if len(self._nis) == self._nis.maxlen:
            self._nis_sum -= self._nis[0]
        self._nis.append(nis)
        self._nis_sum += nis
        self.last_measurement_time = t
        self.accepted += 1
        return True

    def state_at(self, t: float) -> tuple[KinematicState, np.ndarray]:
        """Object state extrapolated to t (without changing the filter) and its 3x3 position covariance."""
        if self.time is None:
            raise EstimatorError("the estimator has no measurement yet")
        key = (t, self.time, self.accepted)
        if self._state_cache is not None and self._state_cache[0] == key:
            return self._state_cache[1]
        dt = max(0.0, t - self.time)
        x, P = self.kf.x[:, 0], self.kf.P
        consistent = self.smooth_consistent
        acceleration = (self.smooth.x[:, 0] if consistent else x)[[2, 5, 8]].copy()
        position, velocity = x[[0, 3, 6]].copy(), x[[1, 4, 7]].copy()
        if dt > 0:
            F, Q = self._model(dt)
            P = F @ P @ F.T + Q
            # extrapolate with the smooth filter's acceleration while it is consistent (0.5 m/s^2 sigma); else
            # with the fast filter's own: noisy (13 m/s^2 sigma) but unbiased, which a released or thrown
            # object needs (constant velocity would leave it floating through an occlusion)
            position = position + velocity * dt + 0.5 * acceleration * dt * dt
            velocity = velocity + acceleration * dt
        state = KinematicState(position, velocity, acceleration)
        result = (state, P[np.ix_([0, 3, 6], [0, 3, 6])].copy())
        self._state_cache = (key, result)
        return result

    def velocity_sigma(self) -> float:
        if self.time is None:
            return math.inf
        return float(math.sqrt(max(self.kf.P[1, 1], self.kf.P[4, 4], self.kf.P[7, 7])))

    def acceleration_sigma(self) -> float:
        """Sigma (m/s^2, worst axis) of the reported acceleration: the smooth filter's while consistent."""
        if self.time is None:
            return math.inf
        P = self.smooth.P if self.smooth_consistent else self.kf.P
        return float(math.sqrt(max(P[2, 2], P[5, 5], P[8, 8])))

    def ready(self) -> bool:
        return self.time is not None and self.velocity_sigma() <= self.config.ready_velocity_sigma

    def time_since_measurement(self, t: float) -> float:
        return t - self.last_measurement_time
