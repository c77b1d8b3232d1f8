"""The ball's centre in the hand from the three fingertip IR readings.

The thesis's future work: local sensing near contact, fused with the global OPTOTRAK estimate.

Each finger-pad sensor looks along its axis; for a ball of known radius at centre c (frame 7, m),
the model predicts sensor i's voltage from the distance and incidence of its ray to the sphere
(:func:`ir_proximity.ray_geometry.ray_sphere`) through an IR model (:mod:`ir_proximity.model`: the
calibrated one, or the simulated sensor's law).

What three finger-pad sensors can see: they lie in one plane across the palm axis (z of frame 7)
and look inward, so they measure the ball's offset across the axis (x, y) well, but its height
along the axis only through the chord, as |z - z_sensors| (no sign, and no sensitivity at all when
the ball is level with them, as it is at the grasp point). The localizer therefore solves for (x,
y) with z taken from the caller (the global estimate): damped Gauss-Newton on V(x, y) = v (three
readings, two unknowns), with a forward-difference Jacobian; the covariance is sigma_v^2 (J^T J)^-1
across the axis and ``axis_sigma`` along it (the reading says nothing there). A ray that misses, a
reading the model cannot produce, or a solve that does not converge raises
:class:`~ir_proximity.localize.LocalizationError` (never a silent guess). Units: m and V here; the
model works in mm and degrees.
"""

from __future__ import annotations

import math

import numpy as np

from .localize import LocalizationError
from . import ir_kernels
from .model import IrModel, IrModelError, PhysicalIrModel
from .ray_geometry import ray_sphere


class BallInHandLocalizer:
    def __init__(
        self,
        sensor_transforms,
        radius: float,
        model: IrModel,
        noise_sigma: float = 0.002,
        albedo: float = 1.0,
        start=(0.0, 0.0, 0.16),
    ) -> None:
        if not (math.isfinite(radius) and radius > 0):
            raise LocalizationError(f"ball radius must be positive, got {radius}")
        self.origins = [np.asarray(T, dtype=float)[:3, 3] for T in sensor_transforms]
        self.axes = [np.asarray(T, dtype=float)[:3, 2] for T in sensor_transforms]
        if len(self.origins) < 3:
            raise LocalizationError(
                "three sensors are needed to locate a ball in three dimensions"
            )
        self.radius = radius
        self._origins = np.ascontiguousarray(self.origins)
        self._axes = np.ascontiguousarray(self.axes)
        self.model = model
        self.noise_sigma = noise_sigma
        self.albedo = albedo
        self.start = np.asarray(start, dtype=float)

    def predict(self, centre: np.ndarray) -> np.ndarray:
        """Model voltages (V) of every sensor for a ball centred at ``centre`` (frame 7, m).

        For the physical model, the compiled :func:`~ir_proximity.ir_kernels.ball_voltages`.
        """
        if isinstance(self.model, PhysicalIrModel):
            return self._predict_physical(centre)
        out = np.empty(len(self.origins))
        for k, (o, u) in enumerate(zip(self.origins, self.axes)):
            distance, incidence = ray_sphere(o, u, centre, self.radius)
            if not math.isfinite(distance):
                raise LocalizationError(f"sensor {k + 1}'s ray misses the ball")
            alpha = math.degrees(incidence)
            lo, hi = self.model.angle_range_deg
            try:
                out[k] = self.model.voltage(distance * 1e3, min(max(alpha, lo), hi), self.albedo)
            except IrModelError as exc:
                raise LocalizationError(f"sensor {k + 1}: {exc}") from exc
        return out

    def _predict_physical(self, centre: np.ndarray) -> np.ndarray:
        law = self._law
        if law is None:
            p = self.model.params
            law = self._law = np.array(
                [p.gain, p.lens_offset, p.near_field, p.angle_exponent, p.saturation, p.ambient]
            )
        lo, hi = self.model.angle_range_deg
        out = np.empty(len(self.origins))
        missed = ir_kernels.ball_voltages(
            self._origins,
            self._axes,
            np.asarray(centre, dtype=float),
            self.radius,
            self.albedo,
            law,
            math.radians(lo),
            math.radians(hi),
            out,
        )
        if missed >= 0:
            raise LocalizationError(f"sensor {missed + 1}'s ray misses the ball")
        return out

    _law: np.ndarray | None = None
    _range: tuple[float, float] | None = None

    def _voltage_range(self) -> tuple[float, float]:
        """(far, near) voltages the model gives over its distance range."""
        if self._range is None:
            lo_d, hi_d = self.model.distance_range_mm
            v_far, v_near = sorted(
                (
                    self.model.voltage(hi_d, 0.0, self.albedo),
                    self.model.voltage(lo_d, 0.0, self.albedo),
                )
            )
            self._range = (
                min(v_far, self.model.voltage(hi_d, self.model.angle_range_deg[1], self.albedo)),
                v_near,
            )
        return self._range

    def locate(
        self,
        voltages,
        guess,
        iterations: int = 15,
        tol: float = 1e-7,
        axis_sigma: float = 1.0,
        height_sigma: float = 0.005,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Return the ball's centre and covariance in frame 7 that explain ``voltages``.

        (centre (3,) m in frame 7, covariance (3, 3) m^2) explaining ``voltages``; ``guess`` (frame
        7) gives the start and the height along the palm axis, which the readings do not determine.
        ``height_sigma`` (m): how far that height may be off; its effect on (x, y) through the
        chord is added to their covariance, so a ball away from the sensors' plane is trusted less.
        """
        v = np.asarray(voltages, dtype=float)
        if v.shape != (len(self.origins),) or not np.all(np.isfinite(v)):
            raise LocalizationError(f"need {len(self.origins)} finite voltages, got {voltages!r}")
        lo_d, hi_d = self.model.distance_range_mm
        v_far, v_near = self._voltage_range()
        outside = [k + 1 for k, x in enumerate(v) if not v_far <= x <= v_near]
        if outside:
            raise LocalizationError(
                f"sensor(s) {outside}: reading outside the model's {lo_d:g}-{hi_d:g} mm range"
            )
        c = np.asarray(guess, dtype=float).copy()
        if c.shape != (3,) or not np.all(np.isfinite(c)):
            raise LocalizationError(f"the guess must be a finite 3-vector, got {guess!r}")
        if isinstance(self.model, PhysicalIrModel):
            return self._locate_physical(v, c, iterations, tol, axis_sigma, height_sigma)
        h = 1e-5
        for _ in range(iterations):
            r = self.predict(c) - v
            J = np.empty((len(v), 2))
            for j in range(2):
                e = np.zeros(3)
                e[j] = h
                J[:, j] = (self.predict(c + e) - v - r) / h
            A = J.T @ J
            step = -np.linalg.solve(A + 1e-9 * np.eye(2) * max(1.0, float(np.trace(A))), J.T @ r)
            norm = float(np.linalg.norm(step))
            if norm > 0.01:  # at most 1 cm per iteration: stay on the ball
                step *= 0.01 / norm
            c[:2] += step
            if norm < tol:
                break
        else:
            raise LocalizationError("the ball's position did not converge from the IR readings")
        # what a height error of height_sigma does to the readings (a finite step: at the sensors'
        # plane the first derivative is zero and the effect is of second order)
        dz = self.predict(c + np.array([0.0, 0.0, height_sigma])) - self.predict(c)
        try:
            G = np.linalg.inv(J.T @ J) @ J.T
        except np.linalg.LinAlgError as exc:
            raise LocalizationError(
                "the IR readings do not determine the ball's position"
            ) from exc
        noise = self.noise_sigma**2 * np.eye(len(v)) + np.outer(dz, dz)
        cov2 = G @ noise @ G.T
        if not np.all(np.isfinite(cov2)) or np.any(np.diag(cov2) <= 0):
            raise LocalizationError("the IR readings do not determine the ball's position")
        cov = np.zeros((3, 3))
        cov[:2, :2] = cov2
        cov[2, 2] = axis_sigma**2
        return c, cov

    def _locate_physical(self, v, guess, iterations, tol, axis_sigma, height_sigma):
        """:meth:`locate` for the physical model: the compiled :func:`ir_kernels.locate_ball`."""
        self._predict_physical(guess)  # sets the law's array, and a ray that misses raises
        lo, hi = self.model.angle_range_deg
        centre, cov = np.empty(3), np.empty((3, 3))
        status, sensor = ir_kernels.locate_ball(
            self._origins,
            self._axes,
            v,
            guess,
            self.radius,
            self.albedo,
            self._law,
            math.radians(lo),
            math.radians(hi),
            iterations,
            tol,
            self.noise_sigma,
            height_sigma,
            axis_sigma,
            centre,
            cov,
        )
        if status == ir_kernels.RAY_MISSED:
            raise LocalizationError(f"sensor {sensor + 1}'s ray misses the ball")
        if status == ir_kernels.NOT_CONVERGED:
            raise LocalizationError("the ball's position did not converge from the IR readings")
        if status == ir_kernels.NOT_DETERMINED:
            raise LocalizationError("the IR readings do not determine the ball's position")
        return centre, cov
