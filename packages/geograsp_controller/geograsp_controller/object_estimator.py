"""Kalman filter of the object's position, velocity and acceleration from OPTOTRAK samples.

The filters are filterpy's equations (its white-noise process model, :mod:`.process_noise`, and
its predict/update), batched
for the three filters below in :class:`PositionKalmanBank` and compiled (:mod:`.kalman_kernels`),
the same numbers to 1e-10 (tested against filterpy).

Per axis a constant-acceleration model driven by white jerk noise (sigma ``jerk_sigma`` m/s^3):
state [x, vx, ax, y, vy, ay, z, vz, az] in the base frame. Each valid sample (stamped, with its
covariance) is first gated: its innovation's squared Mahalanobis distance must be below
``gate_chi2`` (default the 99.9 % point of chi-square with 3 degrees of freedom), else it is
rejected and counted; after ``reinit_after_rejections`` rejections in a row, the last more than
``reinit_distance`` off, the object has really moved (knocked, stopped by the hand) and the filter
restarts from the newest sample (counted in ``reinitialized``). Between samples and through marker
occlusions the filter predicts ("use the latest data to predict", thesis 3.3), and its covariance
grows; :meth:`state_at` extrapolates without changing the filter.

Three filters see the same accepted samples; they differ in their white jerk only, and each one's
model is checked by the mean normalized innovation squared (NIS, 3 expected for 3-dof innovations)
over a long and a short window of samples (:class:`ConsistencyMonitor`):

- FAST (``jerk_sigma``, 5 m/s^3) follows any motion; it gates the samples, decides restarts and
  readiness, and is reported when the others do not fit.
- STEADY (``steady_jerk_sigma``, 2 m/s^3) is reported (position, velocity, acceleration) while it
  fits the last ``steady_nis_window`` and ``nis_short_window`` samples: on a fast weave (3-5 Hz) or
  a hand-held approach its acceleration is about half as noisy as the fast filter's (rms 4 against
  7 m/s^2 in the Monte Carlo families), which the geometric map and the servo's acceleration
  feed-forward both carry to the hand. A knock (0.6 m/s in one step) breaks its model within 10
  samples, and FAST is reported again; a drop's release does not (the steady filter follows it: its
  NIS stays near 3).
- SMOOTH (``smooth_jerk_sigma``, 0.1 m/s^3: about 0.5 m/s^2 sigma) assumes a nearly constant
  acceleration. While it fits the last ``nis_window`` samples (a throw, a drop, a slow sweep), the
  reported acceleration and its sigma are its own. Its velocity is reported too when asked for
  (``state_at(t, smooth_velocity=True)``: at contact the geometric map hands the object's velocity
  to the grasp point, and a few cm/s of velocity noise became the contact velocity error), while it
  also fits the last ``nis_short_window`` samples (which notices a release or a catch within ~10
  samples) and agrees within ``smooth_velocity_agreement`` sigmas with the reported filter's.

WEAVE (:mod:`.weave_fit`, over the last ``weave_window`` s of OPTOTRAK samples): a least-squares
fit to a constant acceleration plus one sinusoid. While its residuals fit the samples' covariances,
over the whole window and over its newest 20 samples, its acceleration is reported in place of the
filters' (the constant-acceleration filters cannot follow a 3-5 Hz weave's acceleration: 4 m/s^2
rms against the fit's 0.3 in the Monte Carlo families; the same fit is exact on a throw). A release
breaks its fit within about 20 ms (it is refitted every 8 ms), a restart of the filters clears it,
and the filters' acceleration is reported again. IR fixes (``weave_max_sigma``) stay out of it.
A sinusoid too weak to tell from constant acceleration (its amplitude A omega^2 at most
``weave_min_acceleration_sigmas`` of the smooth filter's acceleration sigma, while that filter
fits) does not count: a walk's corner fits as a sinusoid of a few mm at about 3 Hz whose
acceleration at the window's end is further off than the smooth filter's (1.9 against 1.2 m/s^2
rms on 150 mm/s walks).

Between samples and through occlusions the state is extrapolated with the reported acceleration.

Units: m, s. Times are the samples' stamps (simulated or robot clock).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from geograsp_core.config_fields import parameter
from geograsp_core.errors import GeograspError

from . import kalman_kernels as kernels
from .process_noise import white_jerk
from .geometric import KinematicState
from .rotation_filter import ROTATION_JERK_SIGMA
from .weave_fit import WeaveFit, WeaveFitConfig

CHI2_3DOF_999 = 16.266
CHI2_9DOF_95 = 16.919  # three samples' 3-dof innovations


class EstimatorError(GeograspError):
    """Invalid estimator input (non-finite values, time going backwards beyond tolerance)."""


@dataclass(frozen=True)
class EstimatorConfig:
    jerk_sigma: float = parameter(
        5.0, "Kalman filter process noise (white jerk), fast filter", "m/s^3", 0.01, 1000.0
    )  # a ball moved by hand; 0 would be ballistic flight
    initial_velocity_sigma: float = 2.0  # m/s
    initial_acceleration_sigma: float = 10.0  # m/s^2
    gate_chi2: float = CHI2_3DOF_999
    ready_velocity_sigma: float = (
        0.1  # m/s: the state is usable once the velocity is known this well
    )
    min_measurement_sigma: float = 1e-4  # m: floor on the measurement noise
    smooth_jerk_sigma: float = 0.1  # m/s^3: the smooth (near-constant-acceleration) filter
    steady_jerk_sigma: float = parameter(
        2.0,
        "White jerk of the steady filter, reported while its model fits",
        "m/s^3",
        0.01,
        1000.0,
    )
    rotation_jerk_sigma: float = parameter(
        ROTATION_JERK_SIGMA,
        "White angular jerk of the rotation filter (a body's orientation, angular velocity and "
        "acceleration)",
        "rad/s^3",
        0.001,
        100.0,
    )
    steady_nis_window: int = 50  # samples over which the steady filter's consistency is judged
    max_steady_nis_mean: float = 4.5  # about 4 standard errors above the expected 3 for 50 samples
    nis_window: int = 100  # samples over which the smooth filter's consistency is judged
    max_nis_mean: float = 4.0  # 3 expected; 4 is about 4 standard errors above for 100 samples
    nis_short_window: int = 10  # ... and over the last few, to notice a change within ~10 ms
    max_nis_short_mean: float = (
        6.0  # about the 99.9 % point of the mean of 10 chi-square(3) samples
    )
    change_samples: int = 3  # the newest samples in which a change of acceleration is looked for
    max_change_nis_sum: float = (
        CHI2_9DOF_95  # ... by the smooth filter's NIS summed over them (95 % point)
    )
    smooth_velocity_agreement: float = (
        3.0  # the smooth velocity is reported only within this many fast-filter
    )
    #                                          sigmas of the fast one (per axis)
    reinit_after_rejections: int = (
        10  # this many gated-out samples in a row, the last one farther than
    )
    reinit_distance: float = 0.01  # m from the prediction: the object really moved (knocked, or
    # stopped by the hand); restart the filter there. A motion the model only fits loosely (a fast
    # oscillation) misses the gate by millimetres and keeps the filter
    weave_window: float = parameter(
        0.3,
        "Span of the weave fit (constant acceleration plus one sinusoid), whose "
        "acceleration is reported while it fits; 0 turns it off",
        "s",
        0.0,
        2.0,
    )
    # s of samples the weave fit (constant acceleration plus one sinusoid, weave_fit.py) spans; its
    # acceleration is reported while it fits them. 0: off
    weave_min_acceleration_sigmas: float = parameter(
        4.0,
        "A weave fit's sinusoid counts only when its acceleration amplitude (A omega^2) exceeds "
        "this many sigmas of the smooth filter's acceleration while that filter fits "
        "(0: every one)",
        "sigmas",
        0.0,
        100.0,
    )
    # a walk's corner fits as a sinusoid of 2-3 mm at about 3 Hz (1 m/s^2 amplitude) whose
    # acceleration at the window's end is 1.9 m/s^2 rms off, where the smooth filter's is 1.2;
    # a 3-5 Hz weave of 1-2 cm (about 9 m/s^2) and a hand's tremor (about 4) stay far above
    weave_max_age: float = (
        0.02  # s: the fit's acceleration is used up to this long after its newest sample
    )
    weave_max_sigma: float = (
        0.005  # m: samples less certain than this on some axis stay out of the fit
    )
    # (the IR fixes, blind along the palm axis; the fit is unweighted)

    def __post_init__(self) -> None:
        for name in (
            "jerk_sigma",
            "smooth_jerk_sigma",
            "steady_jerk_sigma",
            "rotation_jerk_sigma",
            "initial_velocity_sigma",
            "initial_acceleration_sigma",
            "gate_chi2",
            "min_measurement_sigma",
        ):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise EstimatorError(f"{name} must be a positive finite number, got {value!r}")
        if not (math.isfinite(self.weave_window) and self.weave_window >= 0.0):
            raise EstimatorError(
                f"weave_window must be a finite number of seconds >= 0, got {self.weave_window!r}"
            )
        if self.weave_window > 0.0:
            try:
                WeaveFitConfig(window=self.weave_window)
            except ValueError as exc:
                raise EstimatorError(f"weave_window {self.weave_window} s: {exc}") from None
        for name in (
            "nis_window",
            "nis_short_window",
            "steady_nis_window",
            "reinit_after_rejections",
            "change_samples",
        ):
            if int(getattr(self, name)) < 1:
                raise EstimatorError(
                    f"{name} must be at least 1 sample, got {getattr(self, name)!r}"
                )
        if self.change_samples > self.nis_short_window:
            raise EstimatorError(
                f"change_samples ({self.change_samples}) must be at most nis_short_window "
                f"({self.nis_short_window}): the newest samples are looked for in the short window"
            )


def _transition(dt: float) -> np.ndarray:
    block = np.array([[1.0, dt, 0.5 * dt * dt], [0.0, 1.0, dt], [0.0, 0.0, 1.0]])
    return np.kron(np.eye(3), block)


POSITION = slice(0, 9, 3)  # x, y, z in the state [x, vx, ax, y, vy, ay, z, vz, az]


class PositionKalmanBank:
    """A bank of linear Kalman filters of the constant-acceleration model.

    ``n`` linear Kalman filters of the 9-state constant-acceleration model, measured in position
    only (H selects x, y, z), that see the same measurements: they differ in their process noise.
    The equations of filterpy's KalmanFilter.predict/update (Joseph-form covariance update),
    evaluated for all filters in one compiled call (:mod:`.kalman_kernels`); checked against
    filterpy to 1e-10 in the tests. ``x`` (n, 9), ``P`` (n, 9, 9); Q (n, 9, 9).
    """

    def __init__(self, n: int) -> None:
        self.x = np.zeros((n, 9))
        self.P = np.tile(np.eye(9), (n, 1, 1))
        self.nis = np.zeros(n)

    def predict(self, F: np.ndarray, Q: np.ndarray) -> None:
        kernels.predict(self.x, self.P, F, Q)

    def innovation(self, z: np.ndarray, R: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Innovations y = z - H x (n, 3) and the inverses of their covariances S = H P H' + R.

        N, 3, 3.
        """
        return z - self.x[:, POSITION], np.linalg.inv(self.P[:, POSITION, POSITION] + R)

    def gate_and_update(
        self, z: np.ndarray, R: np.ndarray, gate_filter: int, gate: float
    ) -> tuple[bool, float, float]:
        """Gate the measurement and, if it passes, update every filter.

        Gate the measurement on filter ``gate_filter`` (squared Mahalanobis distance of its
        innovation against ``gate``) and, if it passes, update every filter; each filter's NIS is
        then in :attr:`nis`. Returns (accepted, the distance, the norm of the gating filter's
        innovation, m).
        """
        return kernels.gate_and_update(self.x, self.P, z, R, gate_filter, gate, self.nis)


FAST, SMOOTH, STEADY = 0, 1, 2  # the estimator's filters in its bank


class ConsistencyMonitor:
    """Running means of one filter's normalized innovation squared (NIS).

    Over a long and a short window of samples: the filter's model fits while both stay at or below
    their limits (3 expected for 3-dof innovations).
    """

    def __init__(
        self, window: int, max_mean: float, short_window: int, max_short_mean: float
    ) -> None:
        self._long: deque[float] = deque(maxlen=window)
        self._short: deque[float] = deque(maxlen=short_window)
        self._long_sum = 0.0
        self.max_mean, self.max_short_mean = max_mean, max_short_mean

    def add(self, nis: float) -> None:
        if len(self._long) == self._long.maxlen:
            self._long_sum -= self._long[0]
        self._long.append(nis)
        self._long_sum += nis
        self._short.append(nis)

    def clear(self) -> None:
        self._long.clear()
        self._short.clear()
        self._long_sum = 0.0

    @property
    def consistent(self) -> bool:
        """The long window is full and its mean within the limit."""
        return (
            len(self._long) == self._long.maxlen
            and self._long_sum / len(self._long) <= self.max_mean
        )

    def newest_sum(self, n: int) -> float:
        """Sum of the newest ``n`` NIS (fewer if fewer were added)."""
        return float(sum(list(self._short)[-n:]))

    @property
    def current(self) -> bool:
        """Consistent, and the short window's mean within its limit too.

        A change shows there first.
        """
        return self.consistent and sum(self._short) / len(self._short) <= self.max_short_mean


class ObjectEstimator:
    def __init__(self, config: EstimatorConfig | None = None) -> None:
        self.config = c = config or EstimatorConfig()
        self.filters = PositionKalmanBank(3)  # FAST, SMOOTH and STEADY (their jerk sigmas)
        self._smooth = ConsistencyMonitor(
            c.nis_window, c.max_nis_mean, c.nis_short_window, c.max_nis_short_mean
        )
        self._steady = ConsistencyMonitor(
            c.steady_nis_window, c.max_steady_nis_mean, c.nis_short_window, c.max_nis_short_mean
        )
        self.time: float | None = None
        self.last_measurement_time = -math.inf
        # the newest finite sample, fused or gated out: (time s, position m); what a verdict on
        # where the object is can use when the model no longer describes it (a carried object)
        self.newest_sample: tuple[float, np.ndarray] | None = None
        self.accepted = 0
        self.rejected = 0
        self.reinitialized = 0  # restarts after reinit_after_rejections outliers in a row
        self._rejected_streak = 0
        self.invalid = 0
        self._models: dict[float, tuple[np.ndarray, np.ndarray]] = {}
        self._state_cache: tuple | None = None
        self.weave = (
            WeaveFit(WeaveFitConfig(window=c.weave_window)) if c.weave_window > 0 else None
        )

    @property
    def initialized(self) -> bool:
        return self.time is not None

    def reset(self) -> None:
        self.time = None
        self.last_measurement_time = -math.inf
        self.newest_sample = None
        self._smooth.clear()
        self._steady.clear()
        if self.weave is not None:
            self.weave.clear()

    @property
    def smooth_consistent(self) -> bool:
        """True when the constant-acceleration hypothesis fits the last ``nis_window`` samples."""
        return self._smooth.consistent

    @property
    def smooth_current(self) -> bool:
        """True when the smooth filter is consistent and fits the short window.

        The short window is the last ``nis_short_window`` samples: a release or a catch breaks it
        within a few samples, where the long window notices only later.
        """
        return self._smooth.current

    @property
    def reporting_filter(self) -> int:
        """Index in :attr:`filters` of the filter whose position and velocity are reported.

        STEADY while it fits the last ``steady_nis_window`` and ``nis_short_window`` samples, else
        FAST.
        """
        return STEADY if self._steady.current else FAST

    def _model(self, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """F and the stacked Q of the bank's filters for a step of dt, memoised.

        The sample period repeats.
        """
        key = round(dt, 9)
        cached = self._models.get(key)
        if cached is None:
            c = self.config
            cached = (
                _transition(dt),
                np.stack(
                    [
                        white_jerk(dt, sigma**2, axes=3)
                        for sigma in (c.jerk_sigma, c.smooth_jerk_sigma, c.steady_jerk_sigma)
                    ]
                ),
            )
            if len(self._models) < 64:
                self._models[key] = cached
        return cached

    def _predict(self, dt: float) -> None:
        if dt <= 0:
            return
        self.filters.predict(*self._model(dt))
        self.time += dt

    def predict_to(self, t: float) -> None:
        if self.time is not None and t > self.time:
            self._predict(t - self.time)

    def update(self, t: float, position, covariance=None, max_lag: float = 0.0) -> bool:
        """Fuse one valid sample.

        Returns False (and counts it) when gated out or invalid. A sample up to ``max_lag`` s older
        than the filter is carried forward to it (for a sensor batched differently).
        """
        try:
            px, py, pz = (float(v) for v in position)
        except (TypeError, ValueError):
            px = math.nan
        if not (
            math.isfinite(px) and math.isfinite(py) and math.isfinite(pz) and math.isfinite(t)
        ):
            self.invalid += 1
            return False
        z = np.array((px, py, pz))
        if self.newest_sample is None or t >= self.newest_sample[0]:
            self.newest_sample = (t, z.copy())
        sigma2 = self.config.min_measurement_sigma**2
        R, W = np.empty((3, 3)), np.empty((3, 3))
        C = (
            np.full(9, math.nan)
            if covariance is None
            else np.asarray(covariance, dtype=float).reshape(9)
        )
        if self.time is None or t < self.time - 1e-9:
            return self._update_late(t, z, C, sigma2, R, W, max_lag)
        # the usual sample: covariance, prediction and update in one compiled call
        bank = self.filters
        dt = t - self.time
        F, Q = self._model(dt) if dt > 0 else (None, None)
        status, _d2, innovation_norm = kernels.fuse(
            bank.x, bank.P, F, Q, C, sigma2, z, FAST, self.config.gate_chi2, bank.nis, R, W
        )
        if status < 0:
            self.invalid += 1
            return False
        if dt > 0:
            self.time += dt
        return self._settle(status == 1, t, z, R, W, innovation_norm)

    def _update_late(self, t, z, C, sigma2: float, R, W, max_lag: float) -> bool:
        """Fuse a sample older than the filter (or the first): carried forward, or refused.

        Up to ``max_lag`` s late, carried to the filter's time along the estimated motion.
        """
        variance = kernels.measurement_covariance(C, sigma2, R, W)
        if variance < 0:
            self.invalid += 1
            return False
        if self.time is None:
            self._start(t, z, R)
            return True
        lag = self.time - t
        if lag > max_lag:
            self.invalid += 1  # older than the filter: out of order, not used
            return False
        # a slightly late sample (another sensor's batching): carry it to the filter's time
        # along the estimated motion, its noise grown by the velocity uncertainty over the lag
        bank = self.filters
        x = bank.x[FAST]
        z = z + x[1::3] * lag + 0.5 * x[2::3] * lag * lag
        R = R + bank.P[FAST, 1::3, 1::3] * lag * lag
        W = np.linalg.inv(R)
        accepted, _d2, innovation_norm = bank.gate_and_update(z, R, FAST, self.config.gate_chi2)
        return self._settle(accepted, self.time, z, R, W, innovation_norm)

    def _settle(self, accepted: bool, t: float, z, R, W, innovation_norm: float) -> bool:
        """Count a fused sample (z at t, covariance R, its inverse W); return whether it is used.

        A gated-out sample is counted; a run of them far from the estimate restarts the filters
        there (the object is elsewhere than the model allows).
        """
        if not accepted:
            self.rejected += 1
            self._rejected_streak += 1
            if (
                self._rejected_streak < self.config.reinit_after_rejections
                or innovation_norm <= self.config.reinit_distance
            ):
                return False
            # not an outlier: the object is elsewhere than the model allows. Restart from this
            # sample (the velocity and acceleration unknown again: ready() is False until they
            # converge)
            self.reinitialized += 1
            self._start(t, z, R)
            return True
        self._rejected_streak = 0
        nis = self.filters.nis  # each filter's consistency
        self._smooth.add(float(nis[SMOOTH]))
        self._steady.add(float(nis[STEADY]))
        if (
            self.weave is not None
            and max(R[0, 0], R[1, 1], R[2, 2]) <= self.config.weave_max_sigma**2
        ):
            self.weave.add(t, z, R, W)
        self.last_measurement_time = t
        self.accepted += 1
        return True

    def _start(self, t: float, z: np.ndarray, R: np.ndarray) -> None:
        """(Re)start the filters at the sample z (covariance R) taken at t."""
        c = self.config
        x = np.zeros(9)
        x[POSITION] = z
        self.filters.x[:] = x
        self.filters.P[:] = np.diag(
            [
                R[0, 0],
                c.initial_velocity_sigma**2,
                c.initial_acceleration_sigma**2,
                R[1, 1],
                c.initial_velocity_sigma**2,
                c.initial_acceleration_sigma**2,
                R[2, 2],
                c.initial_velocity_sigma**2,
                c.initial_acceleration_sigma**2,
            ]
        )
        self._smooth.clear()
        self._steady.clear()
        if self.weave is not None:
            self.weave.clear()
            self.weave.add(t, z, R)
        self._rejected_streak = 0
        self.time = t
        self.last_measurement_time = t
        self.accepted += 1

    def state_at(
        self, t: float, smooth_velocity: bool = False
    ) -> tuple[KinematicState, np.ndarray]:
        """Object state extrapolated to t and its 3x3 position covariance.

        ``smooth_velocity``: report the smooth filter's velocity when it is current and agrees with
        the reported filter's (for matching the object's velocity at contact); else the reported
        filter's: STEADY's while its model fits, else FAST's.
        """
        if self.time is None:
            raise EstimatorError("the estimator has no measurement yet")
        key = (t, self.time, self.accepted, smooth_velocity)
        if self._state_cache is not None and self._state_cache[0] == key:
            return self._state_cache[1]
        dt = max(0.0, t - self.time)
        primary = self.reporting_filter
        x, P = self.filters.x[primary], self.filters.P[primary]
        consistent = self.smooth_consistent
        acceleration = self.filters.x[SMOOTH if consistent else primary, 2::3].copy()
        position, velocity = x[POSITION].copy(), x[1::3].copy()
        if smooth_velocity and self.smooth_current:
            # the smooth filter's velocity (a few mm/s of noise against the fast filter's cm/s),
            # which the geometric map hands to the grasp point at contact, if it agrees with the
            # reported one
            smooth = self.filters.x[SMOOTH, 1::3]
            agreement = self.config.smooth_velocity_agreement * np.sqrt(P[1::3, 1::3].diagonal())
            if np.all(np.abs(smooth - velocity) <= agreement):
                velocity = smooth.copy()
        weave = self.weave_estimate(t)
        if weave is not None:
            # the weave fit's acceleration: 0.3 against 4 m/s^2 rms on a 4 Hz weave (its velocity
            # and position are not used: on a released ball they lag the filters')
            acceleration = weave.at(t)[2]
        if dt > 0:
            F, Q = self._model(dt)
            P = F @ P @ F.T + Q[primary]
            # extrapolate with the smooth filter's acceleration while it is consistent (0.5 m/s^2
            # sigma); else with the reported filter's own: noisier but unbiased, which a released
            # or thrown object needs (constant velocity would leave it floating through an
            # occlusion)
            position = position + velocity * dt + 0.5 * acceleration * dt * dt
            velocity = velocity + acceleration * dt
        state = KinematicState(position, velocity, acceleration)
        result = (state, P[POSITION, POSITION].copy())
        self._state_cache = (key, result)
        return result

    def weave_estimate(self, t: float):
        """Return the weave fit when it fits its window and is recent; else None.

        The weave fit (:class:`~.weave_fit.WeaveEstimate`) when it fits its window and its newest
        fitted sample is at most ``weave_max_age`` s before t; else None.
        """
        if self.weave is None or self.time is None:
            return None
        estimate = self.weave.estimate()
        if (
            estimate is None
            or not estimate.consistent
            or t - estimate.time > self.config.weave_max_age
            or self._weave_below_smooth(estimate)
        ):
            return None
        return estimate

    def _weave_below_smooth(self, estimate) -> bool:
        """Whether the fit's sinusoid is too weak to tell from the smooth filter's acceleration.

        True when the smooth filter fits and the sinusoid's acceleration amplitude (m/s^2, worst
        axis) is at most ``weave_min_acceleration_sigmas`` of that filter's acceleration sigma:
        then the simpler model, constant acceleration, describes the samples as well, and its
        acceleration is reported. A fit without a sinusoid (a throw, a drop) always counts.
        """
        if estimate.frequency <= 0.0 or not self.smooth_consistent:
            return False
        omega = 2.0 * math.pi * estimate.frequency
        amplitude = float(np.sqrt((estimate.sinusoid**2).sum(axis=0)).max()) * omega * omega
        # the smooth filter's sigma: acceleration_sigma() reads it while that filter fits
        return amplitude <= self.config.weave_min_acceleration_sigmas * self.acceleration_sigma()

    def velocity_sigma(self) -> float:
        if self.time is None:
            return math.inf
        return float(math.sqrt(self.filters.P[FAST, 1::3, 1::3].diagonal().max()))

    def reported_velocity_sigma(self) -> float:
        """Sigma (m/s, worst axis) of the reported velocity.

        The smooth filter's while consistent (what ``state_at`` reports), else the reporting
        filter's; :meth:`velocity_sigma` is the fast filter's, which gates and decides readiness.
        """
        if self.time is None:
            return math.inf
        P = self.filters.P[SMOOTH if self.smooth_consistent else self.reporting_filter]
        return float(math.sqrt(P[1::3, 1::3].diagonal().max()))

    def acceleration_sigma(self) -> float:
        """Sigma (m/s^2, worst axis) of the reported acceleration.

        The smooth filter's while consistent.
        """
        if self.time is None:
            return math.inf
        P = self.filters.P[SMOOTH if self.smooth_consistent else self.reporting_filter]
        return float(math.sqrt(P[2::3, 2::3].diagonal().max()))

    def acceleration_known(self, max_sigma: float) -> bool:
        """Return whether the reported acceleration is known and describes the newest samples.

        Known: its sigma within ``max_sigma`` (m/s^2, worst axis). An object whose acceleration
        has just changed (released, caught, knocked) fits the smooth filter's long window for a
        while after the change, with its small sigma, but its newest ``change_samples``
        innovations no longer fit (their NIS summed above ``max_change_nis_sum``): 3-4 samples
        after a drop's release, where the smooth filter's short window notices it a few samples
        later. A grasp whose start needs the acceleration (the quintic) then takes the cubic.
        """
        if self.time is None:
            return False
        if self.smooth_consistent and (
            not self.smooth_current
            or self._smooth.newest_sum(self.config.change_samples) > self.config.max_change_nis_sum
        ):
            return False
        return self.acceleration_sigma() <= max_sigma

    def ready(self) -> bool:
        return self.time is not None and self.velocity_sigma() <= self.config.ready_velocity_sigma

    def time_since_measurement(self, t: float) -> float:
        return t - self.last_measurement_time
