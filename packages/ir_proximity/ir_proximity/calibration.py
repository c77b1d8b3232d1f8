"""The thesis's IR calibration experiments run on the simulated sensor (4.4-4.6).

- :func:`scan_sensor`: the Fig 4.8 scan, 5-80 mm by 0-33 deg, noisy readings averaged per pose.
- :func:`calibrate_ir`: fits the thesis family to a scan, both on the voltage itself (the thesis)
  and on the linearised voltage 1/sqrt(v - ambient), and keeps the better.
- :func:`albedo_experiment`: Fig 4.5/4.9: lambda of several surfaces from readings at distances
  known from global sensing.
- :func:`localization_experiment`: 4.6 with noise: the flat pose d1 = 5 mm, d2 = 20 mm, alpha = 15
  deg localized many times from noisy readings; errors against the thesis's requirement.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .localize import LocalizationError, localize_flat
from .model import (
    SCAN_ANGLES_DEG,
    SCAN_DISTANCES_MM,
    IrModel,
    IrModelRangeError,
    PolynomialFit,
    estimate_albedo,
    fit_polynomial_model,
    requirement_mm,
)
from .sensor_physics import IrSensorModel


@dataclass(frozen=True)
class Scan:
    d_mm: np.ndarray
    alpha_deg: np.ndarray
    volts: np.ndarray
    ambient: float  # V read with nothing in front


def scan_sensor(
    sensor: IrSensorModel,
    rng: np.random.Generator,
    distances: int = 16,
    angles: int = 12,
    readings_per_pose: int = 20,
    albedo: float = 1.0,
    distance_range_mm=SCAN_DISTANCES_MM,
    angle_range_deg=SCAN_ANGLES_DEG,
) -> Scan:
    """Return readings of ``sensor`` over a grid of distances and angles, plus the ambient level.

    Readings of ``sensor`` over a grid of distances and angles (mean of ``readings_per_pose`` noisy
    readings each, as a logging scan would), plus the ambient level (nothing in front).
    """
    d = np.linspace(*distance_range_mm, distances)
    a = np.linspace(*angle_range_deg, angles)
    D, A = np.meshgrid(d, a, indexing="ij")
    volts = np.array(
        [
            np.mean(
                [
                    sensor.measure(di * 1e-3, math.radians(ai), albedo, rng)[0]
                    for _ in range(readings_per_pose)
                ]
            )
            for di, ai in zip(D.ravel(), A.ravel())
        ]
    )
    ambient = float(
        np.mean([sensor.measure(math.inf, 0.0, albedo, rng)[0] for _ in range(readings_per_pose)])
    )
    return Scan(D.ravel(), A.ravel(), volts, ambient)


@dataclass(frozen=True)
class IrCalibration:
    best: PolynomialFit
    fits: dict[str, PolynomialFit]  # by transform


def calibrate_ir(scan: Scan) -> IrCalibration:
    """Fit the thesis family to ``scan`` on the raw and on the linearised voltage.

    The best (lowest residual RMS in volts) wins.
    """
    fits = {
        "none": fit_polynomial_model(scan.d_mm, scan.alpha_deg, scan.volts),
        "inverse-sqrt": fit_polynomial_model(
            scan.d_mm, scan.alpha_deg, scan.volts, "inverse-sqrt", scan.ambient
        ),
    }
    best = min(fits.values(), key=lambda f: f.residual_rms)
    return IrCalibration(best, fits)


@dataclass(frozen=True)
class AlbedoResult:
    true_albedo: float
    estimated: float
    residual_rms: float  # V
    distances_mm: np.ndarray
    volts: np.ndarray


def albedo_experiment(
    sensor: IrSensorModel,
    model: IrModel,
    albedos,
    rng: np.random.Generator,
    distances_mm=(10.0, 15.0, 20.0, 30.0, 40.0, 60.0),
    alpha_deg: float = 0.0,
    position_sigma_mm: float = 0.2,
) -> list[AlbedoResult]:
    """For each surface albedo.

    Readings at known distances (the global sensor's estimate, with ``position_sigma_mm`` of error)
    and the fused lambda (thesis Fig 4.5, 4.9).
    """
    out = []
    d_true = np.asarray(distances_mm, dtype=float)
    for lam in albedos:
        volts = np.array(
            [sensor.measure(d * 1e-3, math.radians(alpha_deg), lam, rng)[0] for d in d_true]
        )
        d_known = d_true + rng.normal(0.0, position_sigma_mm, size=d_true.shape)
        est, rms = estimate_albedo(volts, d_known, np.full(d_true.shape, alpha_deg), model)
        out.append(AlbedoResult(float(lam), est, rms, d_true, volts))
    return out


@dataclass(frozen=True)
class LocalizationStats:
    trials: int
    failures: int  # readings the solver refused (typed errors)
    d1_error_mm: np.ndarray  # true - estimate, per successful trial
    d2_error_mm: np.ndarray
    alpha_error_deg: np.ndarray
    requirement_d1_mm: float
    requirement_d2_mm: float


def localization_experiment(
    sensor: IrSensorModel,
    model: IrModel,
    rng: np.random.Generator,
    trials: int = 200,
    d1_mm: float = 5.0,
    d2_mm: float = 20.0,
    alpha_deg: float = 15.0,
    albedo: float = 1.0,
) -> LocalizationStats:
    """Thesis 4.6 with noise.

    A flat surface at (d1, d2, alpha) (d0 = (d2 - d1) / tan(alpha)), one noisy reading per sensor
    per trial, localized with ``model``.
    """
    d0 = (d2_mm - d1_mm) / math.tan(math.radians(alpha_deg))
    e1, e2, ea = [], [], []
    failures = 0
    for _ in range(trials):
        v1 = sensor.measure(d1_mm * 1e-3, math.radians(alpha_deg), albedo, rng)[0]
        v2 = sensor.measure(d2_mm * 1e-3, math.radians(alpha_deg), albedo, rng)[0]
        try:
            pose = localize_flat(v1, v2, d0, model, albedo)
        except (LocalizationError, IrModelRangeError):
            failures += 1
            continue
        e1.append(d1_mm - pose.d1_mm)
        e2.append(d2_mm - pose.d2_mm)
        ea.append(alpha_deg - pose.alpha_deg)
    return LocalizationStats(
        trials,
        failures,
        np.array(e1),
        np.array(e2),
        np.array(ea),
        requirement_mm(d1_mm),
        requirement_mm(d2_mm),
    )


class ThesisSensor:
    """The thesis's fitted sensor model plus Gaussian noise, as a sensor.

    Readings of the thesis's fitted model plus Gaussian noise, with :class:`IrSensorModel`'s
    ``measure`` signature (distance in m, angle in rad): the thesis's own sensor as far as the
    printed fit describes it.
    """

    def __init__(self, model: IrModel, noise_sigma: float = 0.002) -> None:
        self.model = model
        self.noise_sigma = noise_sigma

    def measure(self, distance: float, incidence: float, albedo: float, rng: np.random.Generator):
        v = self.model.voltage(distance * 1e3, math.degrees(incidence), albedo) + rng.normal(
            0.0, self.noise_sigma
        )
        return v, True
