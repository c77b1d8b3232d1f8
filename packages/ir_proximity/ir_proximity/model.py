"""IR sensor models in the thesis's units (4.3, 4.4): ``voltage(d_mm, alpha_deg, albedo)``.

Two kinds share one interface (:class:`IrModel`):

- :class:`PolynomialIrModel`, the thesis family v = lambda [(C1 . alpha_vec)(C2 . d_vec) + C3 .
  d3_vec] with alpha_vec = [1, alpha, ..., alpha^4], d_vec = [1, d, ..., d^4], d3_vec = [1, d, d^2,
  d^3] (d in mm, alpha in degrees). :func:`thesis_model` is the printed fit (it is negative and
  nearly linear in d: a curve fit of the thesis's Fig 4.8, not a physical law; it is monotonic over
  5-80 mm and 0-33 deg, which is what localization needs). :func:`fit_polynomial_model` fits the
  family to a scan.
- :class:`PhysicalIrModel`, the simulated sensor of :mod:`ir_proximity.sensor_physics` seen in mm
  and deg.

Every model knows its calibrated range (``distance_range_mm``, ``angle_range_deg``) and inverts in
distance (:meth:`IrModel.distance`) with a typed :class:`IrModelRangeError` outside it. The angle
is an unsigned incidence angle: the model is even in alpha.
"""

from __future__ import annotations

import functools
import math
from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

from geograsp_core.errors import GeograspError
from geograsp_core.yaml_model import YamlModel

from .sensor_physics import IrSensorModel, IrSensorParameters

THESIS_C1 = (4.9082, 2.7755e-3, -1.2517e-3, 6.4226e-6, 9.7776e-8)
THESIS_C2 = (-3.4099, 1.8599e-3, -4.5053e-3, 5.1839e-5, -2.22709e-7)
THESIS_C3 = (14.3440, -9.6711e-2, 1.1178e-3, -4.6416e-6)
SCAN_DISTANCES_MM = (5.0, 80.0)  # the thesis's calibration scan (Fig 4.8)
SCAN_ANGLES_DEG = (0.0, 33.0)
TRANSFORMS = ("none", "inverse-sqrt")


class IrModelError(GeograspError):
    """A model cannot be built or evaluated (bad coefficients, file, or arguments)."""


class IrModelRangeError(IrModelError):
    """A voltage, distance or angle outside the range the model was calibrated on."""


class IrModel(ABC):
    """A sensor model v(d, alpha) in V for d in mm, alpha in degrees, over its calibrated range."""

    distance_range_mm: tuple[float, float] = SCAN_DISTANCES_MM
    angle_range_deg: tuple[float, float] = SCAN_ANGLES_DEG
    ambient: float = 0.0  # V read with nothing in front of the sensor
    extrapolation_mm = (
        1.0  # the distance inverse may answer this far beyond the calibrated range, so that
    )
    # a solver finds poses at its very edge (the thesis's own test has d1 = 5 mm)

    @abstractmethod
    def shape(self, d_mm: float, alpha_deg: float) -> float:
        """f(d, alpha): the reflected signal for albedo 1 (V above ``ambient``)."""

    def voltage(self, d_mm: float, alpha_deg: float, albedo: float = 1.0) -> float:
        """Model output (V) for a surface ``d_mm`` away at incidence ``alpha_deg``, albedo lambda.

        V = ambient + lambda f(d, alpha).
        """
        if not (math.isfinite(d_mm) and math.isfinite(alpha_deg) and math.isfinite(albedo)):
            raise IrModelError(
                f"non-finite argument: d = {d_mm} mm, alpha = {alpha_deg} deg, albedo = {albedo}"
            )
        return self.ambient + albedo * self.shape(d_mm, abs(alpha_deg))

    def check_angle(self, alpha_deg: float) -> None:
        lo, hi = self.angle_range_deg
        if not lo - 1e-9 <= abs(alpha_deg) <= hi + 1e-9:
            raise IrModelRangeError(
                f"incidence {alpha_deg:.2f} deg outside the model's range {lo:g}-{hi:g} deg"
            )

    def distance(self, v: float, alpha_deg: float, albedo: float = 1.0) -> float:
        """Return the distance in mm at which the model gives ``v`` at incidence ``alpha_deg``.

        The model is monotonic in d over its range. Raises :class:`IrModelRangeError` when ``v`` is
        outside what the range gives.
        """
        if not math.isfinite(v):
            raise IrModelRangeError(f"voltage {v} is not finite")
        if not albedo > 0:
            raise IrModelError(f"albedo must be positive, got {albedo}")
        self.check_angle(alpha_deg)
        lo, hi = self.distance_range_mm
        lo, hi = max(lo - self.extrapolation_mm, 0.0), hi + self.extrapolation_mm
        g_lo = self.voltage(lo, alpha_deg, albedo) - v
        g_hi = self.voltage(hi, alpha_deg, albedo) - v
        if g_lo == 0.0:
            return lo
        if g_hi == 0.0:
            return hi
        if g_lo * g_hi > 0:
            v_lo, v_hi = sorted((g_lo + v, g_hi + v))
            raise IrModelRangeError(
                f"voltage {v:.4f} V outside the model's {v_lo:.4f}..{v_hi:.4f} V at "
                f"{alpha_deg:.2f} deg over {lo:g}-{hi:g} mm"
            )
        from scipy.optimize import brentq  # here: scipy.optimize is a second of a node's start

        return brentq(lambda d: self.voltage(d, alpha_deg, albedo) - v, lo, hi, xtol=1e-9)

    def check_monotonic_in_distance(self, samples: int = 60) -> None:
        """Raise :class:`IrModelError` unless v is strictly monotonic in d at every angle.

        Every angle of the model's range is checked: the distance inverse rests on it. In alpha
        the thesis fit is not monotonic (it peaks near 1 deg), and need not be.
        """
        d = np.linspace(*self.distance_range_mm, samples)
        for a in np.linspace(*self.angle_range_deg, 12):
            steps = np.diff([self.shape(di, a) for di in d])
            if not (np.all(steps > 0) or np.all(steps < 0)):
                raise IrModelError(
                    f"the model is not strictly monotonic in distance at {a:.1f} deg"
                )


@dataclass(frozen=True, eq=False)
class PolynomialIrModel(IrModel, YamlModel):
    """The thesis family P(d, alpha) = (c1 .

    alpha_vec)(c2 . d_vec) + c3 . d3_vec; d in mm, alpha in degrees.

    ``transform`` says what P models: ``"none"`` the signal itself (the thesis: f = P),
    ``"inverse-sqrt"`` the linearised signal 1/sqrt(v - ambient) (f = 1 / P^2). An inverse-square
    sensor such as the simulated one is nearly linear in d in that variable, so the quartic family
    fits it about 4x better (see :func:`fit_polynomial_model`).
    """

    file_error = IrModelError
    file_kind = "IR model"

    c1: tuple[float, ...]
    c2: tuple[float, ...]
    c3: tuple[float, ...]
    distance_range_mm: tuple[float, float] = SCAN_DISTANCES_MM
    angle_range_deg: tuple[float, float] = SCAN_ANGLES_DEG
    ambient: float = 0.0
    transform: str = "none"

    def __post_init__(self) -> None:
        for name, values, n in (("c1", self.c1, 5), ("c2", self.c2, 5), ("c3", self.c3, 4)):
            if len(values) != n or not all(math.isfinite(float(x)) for x in values):
                raise IrModelError(f"{name} needs {n} finite coefficients, got {values!r}")
        if not (0 <= self.distance_range_mm[0] < self.distance_range_mm[1]):
            raise IrModelError(f"bad distance range {self.distance_range_mm}")
        if not (0 <= self.angle_range_deg[0] < self.angle_range_deg[1] < 90):
            raise IrModelError(f"bad angle range {self.angle_range_deg}")
        if self.transform not in TRANSFORMS:
            raise IrModelError(f"transform must be one of {TRANSFORMS}, got {self.transform!r}")
        if not math.isfinite(self.ambient):
            raise IrModelError(f"ambient must be finite, got {self.ambient}")

    def polynomial(self, d_mm: float, alpha_deg: float) -> float:
        """P(d, alpha) of the family."""
        a, d = alpha_deg, d_mm
        c1, c2, c3 = self.c1, self.c2, self.c3
        pa = c1[0] + a * (c1[1] + a * (c1[2] + a * (c1[3] + a * c1[4])))
        pd = c2[0] + d * (c2[1] + d * (c2[2] + d * (c2[3] + d * c2[4])))
        pd3 = c3[0] + d * (c3[1] + d * (c3[2] + d * c3[3]))
        return pa * pd + pd3

    def shape(self, d_mm: float, alpha_deg: float) -> float:
        P = self.polynomial(d_mm, alpha_deg)
        if self.transform == "none":
            return P
        if P <= 0:
            raise IrModelRangeError(
                f"the linearised model is not positive at {d_mm:.2f} mm, {alpha_deg:.2f} deg"
            )
        return 1.0 / (P * P)

    def to_dict(self) -> dict:
        return {
            "family": "thesis-polynomial",
            "units": {"distance": "mm", "angle": "deg", "voltage": "V"},
            "c1": [float(x) for x in self.c1],
            "c2": [float(x) for x in self.c2],
            "c3": [float(x) for x in self.c3],
            "transform": self.transform,
            "ambient": float(self.ambient),
            "distance_range_mm": list(self.distance_range_mm),
            "angle_range_deg": list(self.angle_range_deg),
        }

    @classmethod
    def from_dict(cls, data, where: str = "IR model") -> "PolynomialIrModel":
        """Return the model of an IR model file's contents; ``where`` names it in errors."""
        if not isinstance(data, dict) or data.get("family") != "thesis-polynomial":
            raise IrModelError(
                f"{where}: not a thesis-polynomial IR model (needs family: thesis-polynomial)"
            )
        try:
            return cls(
                tuple(data["c1"]),
                tuple(data["c2"]),
                tuple(data["c3"]),
                tuple(data.get("distance_range_mm", SCAN_DISTANCES_MM)),
                tuple(data.get("angle_range_deg", SCAN_ANGLES_DEG)),
                float(data.get("ambient", 0.0)),
                str(data.get("transform", "none")),
            )
        except (KeyError, TypeError, ValueError) as exc:
            raise IrModelError(f"{where}: missing or malformed coefficient list: {exc}") from exc


def thesis_model() -> PolynomialIrModel:
    """Return the fit printed in thesis 4.4 (white paper), over the scan's 5-80 mm and 0-33 deg."""
    return PolynomialIrModel(THESIS_C1, THESIS_C2, THESIS_C3)


@dataclass(frozen=True, eq=False)
class PhysicalIrModel(IrModel):
    """The simulated sensor's noise-free output (:class:`IrSensorModel`) in mm and degrees."""

    params: IrSensorParameters = IrSensorParameters()
    distance_range_mm: tuple[float, float] = SCAN_DISTANCES_MM
    angle_range_deg: tuple[float, float] = SCAN_ANGLES_DEG

    @property
    def ambient(self) -> float:  # type: ignore[override]
        return self.params.ambient

    @functools.cached_property
    def _sensor(self) -> IrSensorModel:
        return IrSensorModel(self.params)

    def shape(self, d_mm: float, alpha_deg: float) -> float:
        return self._sensor.ideal_voltage(d_mm * 1e-3, math.radians(alpha_deg), 1.0) - self.ambient

    def voltage(self, d_mm: float, alpha_deg: float, albedo: float = 1.0) -> float:
        # the albedo scales the reflected power before the amplifier saturates
        if not (math.isfinite(d_mm) and math.isfinite(alpha_deg) and math.isfinite(albedo)):
            raise IrModelError(
                f"non-finite argument: d = {d_mm} mm, alpha = {alpha_deg} deg, albedo = {albedo}"
            )
        return self._sensor.ideal_voltage(d_mm * 1e-3, math.radians(abs(alpha_deg)), albedo)


@dataclass(frozen=True)
class PolynomialFit:
    model: PolynomialIrModel
    residual_rms: float  # V
    residual_max: float  # V
    samples: int


def _design(d: np.ndarray, a: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return (
        np.vander(a, 5, increasing=True),
        np.vander(d, 5, increasing=True),
        np.vander(d, 4, increasing=True),
    )


def fit_polynomial_model(
    d_mm, alpha_deg, volts, transform: str = "none", ambient: float = 0.0
) -> PolynomialFit:
    """Least-squares fit of the thesis family to scan data (thesis 4.4, "2D surface fitting").

    The model is bilinear in (c1, c2) plus linear in c3. Only the product of c1 and c2 is
    identifiable, so the gauge c1[0] = 1 is fixed; the remaining 13 coefficients are solved by
    Levenberg-Marquardt (``scipy.optimize.least_squares``) on scaled variables (d / d_max, alpha /
    alpha_max), started from the linear solution with a constant angular factor. With
    ``transform="inverse-sqrt"`` the family is fitted to 1/sqrt(v - ambient) (``ambient``: the
    reading with nothing in front). Residuals are reported in volts.
    """
    from scipy.optimize import least_squares

    d = np.asarray(d_mm, dtype=float).ravel()
    a = np.asarray(alpha_deg, dtype=float).ravel()
    v = np.asarray(volts, dtype=float).ravel()
    if not (len(d) == len(a) == len(v)):
        raise IrModelError(f"scan columns differ in length: {len(d)}, {len(a)}, {len(v)}")
    if len(v) < 14:
        raise IrModelError(f"{len(v)} samples cannot fix the family's 13 free coefficients")
    if not (np.all(np.isfinite(d)) and np.all(np.isfinite(a)) and np.all(np.isfinite(v))):
        raise IrModelError("the scan contains NaN or inf")
    if len(np.unique(d)) < 5 or len(np.unique(a)) < 5:
        raise IrModelError("the scan needs at least 5 distinct distances and 5 distinct angles")
    if transform not in TRANSFORMS:
        raise IrModelError(f"transform must be one of {TRANSFORMS}, got {transform!r}")
    volts_measured = v
    if transform == "inverse-sqrt":
        if np.any(v - ambient <= 0):
            raise IrModelError(
                "inverse-sqrt fit: every reading must be above the ambient level "
                f"{ambient:.4f} V (a reading at or below it carries no distance)"
            )
        v = (v - ambient) ** -0.5
    ds, as_ = float(np.max(np.abs(d))), max(float(np.max(np.abs(a))), 1e-9)
    A = np.vander(a / as_, 5, increasing=True)
    D = np.vander(d / ds, 5, increasing=True)
    D3 = D[:, :4]

    def unpack(x):
        return np.concatenate([[1.0], x[:4]]), x[4:9], x[9:]

    def residual(x):
        c1, c2, c3 = unpack(x)
        return (A @ c1) * (D @ c2) + D3 @ c3 - v

    def jac(x):
        c1, c2, _ = unpack(x)
        return np.hstack([A[:, 1:] * (D @ c2)[:, None], D * (A @ c1)[:, None], D3])

    # start: angular factor 1, then c2, c3 are linear (c2 and c3 overlap in d^0..d^3; lstsq takes
    # the minimum-norm split) -- followed by one linear solve for c1 with that c2
    sol, *_ = np.linalg.lstsq(np.hstack([D, D3]), v, rcond=None)
    x0 = np.concatenate([np.zeros(4), sol[:5], sol[5:]])
    fit = least_squares(
        residual, x0, jac=jac, method="lm", xtol=1e-14, ftol=1e-14, gtol=1e-14, max_nfev=20000
    )
    c1, c2, c3 = unpack(fit.x)
    # unscale: a^i coefficients divide by as_^i, d^j by ds^j
    c1u = c1 / as_ ** np.arange(5)
    c2u = c2 / ds ** np.arange(5)
    c3u = c3 / ds ** np.arange(4)
    model = PolynomialIrModel(
        tuple(float(x) for x in c1u),
        tuple(float(x) for x in c2u),
        tuple(float(x) for x in c3u),
        (float(d.min()), float(d.max())),
        (float(a.min()), float(a.max())),
        ambient if transform != "none" else 0.0,
        transform,
    )
    res = np.array([model.voltage(di, ai) for di, ai in zip(d, a)]) - volts_measured
    return PolynomialFit(
        model, float(np.sqrt(np.mean(res**2))), float(np.max(np.abs(res))), len(v)
    )


def estimate_albedo(volts, d_mm, alpha_deg, model: IrModel) -> tuple[float, float]:
    """Albedo lambda by sensor fusion (thesis Fig 4.5).

    Readings ``volts`` at distances and angles known from global sensing. Least squares of v -
    ambient = lambda f(d, alpha): lambda = sum(v f) / sum(f^2). Returns (lambda, residual RMS in
    V).
    """
    v = np.asarray(volts, dtype=float).ravel() - model.ambient
    f = np.array([model.shape(di, abs(ai)) for di, ai in zip(np.ravel(d_mm), np.ravel(alpha_deg))])
    if len(v) != len(f) or len(v) == 0:
        raise IrModelError("albedo: need as many voltages as known distances, at least one")
    if not (np.all(np.isfinite(v)) and np.all(np.isfinite(f))):
        raise IrModelError("albedo: NaN or inf in the readings or the known poses")
    denom = float(f @ f)
    if denom <= 0:
        raise IrModelError("albedo: the model predicts zero signal at every known pose")
    lam = float(v @ f) / denom
    return lam, float(np.sqrt(np.mean((lam * f - v) ** 2)))


def requirement_mm(d_mm: float) -> float:
    """Localization accuracy the thesis requires (4.1).

    1 mm at 5 mm to 10 mm at 100 mm, linear between.
    """
    return 1.0 + 9.0 * (min(max(d_mm, 5.0), 100.0) - 5.0) / 95.0
