"""Physical model of a fingertip IR proximity sensor (thesis 4.1-4.3).

v = v_ambient + v_sat * tanh(lambda * f(d, alpha) / v_sat) + noise, with
f(d, alpha) = k * cos(alpha)^m * n(d) / (d + d0)^2, n(d) = 1 - exp(-(d / d_near)^2).

- 1/(d + d0)^2: the reflected power from a diffuse (Lambertian) surface falls with the square of
  the distance; d0 accounts for the lens position inside the housing.
- cos(alpha)^m: a tilted surface reflects less back along the axis (m = 1 is Lambertian; the narrow
  receiver cone of the thesis's sensor makes it steeper).
- n(d): near-field drop: at very short range the emitter and receiver cones no longer overlap.
- lambda: the surface albedo relative to the white calibration ball (thesis 4.3, v = lambda f(d,
  alpha)).
- tanh: the amplifier saturates at v_sat; v_ambient is the ambient-light offset.
Working range 5-100 mm (thesis 4.1); readings outside it, or saturated, are flagged.
Units: d in m, alpha in rad, v in volts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class IrSensorParameters:
    gain: float = 3.0e-4  # V m^2 (k)
    lens_offset: float = 0.004  # m (d0)
    near_field: float = 0.003  # m (d_near): the output peaks near 3.5 mm, monotonic beyond
    angle_exponent: float = 2.0  # (m)
    saturation: float = 4.8  # V (v_sat)
    ambient: float = 0.05  # V
    noise_sigma: float = 0.002  # V
    min_range: float = 0.005  # m
    max_range: float = 0.100  # m
    electrical_min: float = 0.0  # V
    electrical_max: float = 5.0  # V


class IrSensorModel:
    def __init__(self, params: IrSensorParameters | None = None) -> None:
        self.params = params or IrSensorParameters()

    def ideal_voltage(self, distance: float, incidence: float, albedo: float = 1.0) -> float:
        """Noise-free output (V) for a surface at ``distance`` (m) and ``incidence`` (rad)."""
        p = self.params
        if not math.isfinite(distance) or not math.isfinite(incidence) or incidence >= math.pi / 2:
            return p.ambient
        near = 1.0 - math.exp(-((distance / p.near_field) ** 2))
        signal = (
            albedo
            * p.gain
            * math.cos(incidence) ** p.angle_exponent
            * near
            / (distance + p.lens_offset) ** 2
        )
        return p.ambient + p.saturation * math.tanh(signal / p.saturation)

    def measure(
        self, distance: float, incidence: float, albedo: float, rng: np.random.Generator
    ) -> tuple[float, bool]:
        """(voltage V, in_range) of one reading with noise."""
        p = self.params
        v = self.ideal_voltage(distance, incidence, albedo) + rng.normal(0.0, p.noise_sigma)
        v = min(max(v, p.electrical_min), p.electrical_max)
        in_range = (p.min_range <= distance <= p.max_range) and v < p.ambient + 0.98 * p.saturation
        return v, in_range
