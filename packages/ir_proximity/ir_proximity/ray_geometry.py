"""Distance and incidence angle along an IR sensor's axis to the object's surface.

The sensor looks along the unit ray ``direction`` from ``origin`` (base frame, m). Returns the
distance to the first surface hit (m; inf when the ray misses) and the incidence angle between the
ray and the surface normal (rad, 0 = head-on). Shapes: sphere, box (oriented), finite cylinder
(axis = object z).
"""

from __future__ import annotations

import math

import numpy as np

from . import ir_kernels

MISS = (math.inf, math.nan)


def _vec(x) -> np.ndarray:
    return np.asarray(x, dtype=float)


def _hit(result: tuple[float, float]) -> tuple[float, float]:
    return MISS if math.isinf(result[0]) else (float(result[0]), float(result[1]))


def ray_sphere(origin, direction, centre, radius: float) -> tuple[float, float]:
    """Sphere of ``radius`` centred at ``centre``.

    (0, 0) when the sensor is inside the object.
    """
    return _hit(ir_kernels.ray_sphere(_vec(origin), _vec(direction), _vec(centre), float(radius)))


def ray_box(origin, direction, centre, rotation: np.ndarray, size) -> tuple[float, float]:
    """Box with edge lengths ``size``, centred at ``centre``, orientation ``rotation``."""
    return _hit(
        ir_kernels.ray_box(_vec(origin), _vec(direction), _vec(centre), _vec(rotation), _vec(size))
    )


def ray_cylinder(
    origin, direction, centre, rotation: np.ndarray, radius: float, length: float
) -> tuple[float, float]:
    """Finite cylinder (with caps) along the object's z axis."""
    return _hit(
        ir_kernels.ray_cylinder(
            _vec(origin),
            _vec(direction),
            _vec(centre),
            _vec(rotation),
            float(radius),
            float(length),
        )
    )
