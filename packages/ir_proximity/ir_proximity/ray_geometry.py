"""Distance and incidence angle along an IR sensor's axis to the object's surface.

The sensor looks along the unit ray ``direction`` from ``origin`` (base frame, m). Returns the distance
to the first surface hit (m; inf when the ray misses) and the incidence angle between the ray and the
surface normal (rad, 0 = head-on). Shapes: sphere, box (oriented), finite cylinder (axis = object z).
"""
from __future__ import annotations

import math

import numpy as np

MISS = (math.inf, math.nan)


def _incidence(direction: np.ndarray, normal: np.ndarray) -> float:
    c = -float(direction @ normal) / float(np.linalg.norm(normal))
    return math.acos(max(-1.0, min(1.0, c)))


def ray_sphere(origin, direction, centre, radius: float) -> tuple[float, float]:
    oc = origin - centre
    b = float(oc @ direction)
    c = float(oc @ oc) - radius * radius
    disc = b * b - c
    if disc < 0.0:
        return MISS
    root = math.sqrt(disc)
    t = -b - root
    if t < 0.0:
        if -b + root < 0.0:
            return MISS                                  # the sphere is behind the sensor
        return 0.0, 0.0                                  # the sensor is inside the object
    hit = origin + t * direction
    return t, _incidence(direction, hit - centre)


def ray_box(origin, direction, centre, rotation: np.ndarray, size) -> tuple[float, float]:
    """Box with edge lengths ``size`` (object frame), centred at ``centre``, orientation ``rotation``."""
    o = rotation.T @ (origin - centre)
    d = rotation.T @ direction
    half = np.asarray(size, dtype=float) / 2
    t_near, t_far, axis_near = -math.inf, math.inf, -1
    for k in range(3):
        if abs(d[k]) < 1e-15:
            if abs(o[k]) > half[k]:
                return MISS
            continue
        t1, t2 = (-half[k] - o[k]) / d[k], (half[k] - o[k]) / d[k]
        if t1 > t2:
            t1, t2 = t2, t1
        if t1 > t_near:
            t_near, axis_near = t1, k
        t_far = min(t_far, t2)
        if t_near > t_far:
            return MISS
    if t_far < 0.0:
        return MISS
    if t_near < 0.0:
        return 0.0, 0.0
    normal = np.zeros(3)
    normal[axis_near] = -math.copysign(1.0, d[axis_near])
    return t_near, _incidence(d, normal)


def ray_cylinder(origin, direction, centre, rotation: np.ndarray, radius: float, length: float) -> tuple[float, float]:
    """Finite cylinder (with caps) along the object's z axis."""
    o = rotation.T @ (origin - centre)
    d = rotation.T @ direction
    best = MISS
    a = d[0] ** 2 + d[1] ** 2
    if a > 1e-15:
        b = o[0] * d[0] + o[1] * d[1]
        c = o[0] ** 2 + o[1] ** 2 - radius * radius
        disc = b * b - a * c
        if disc >= 0.0:
            t = (-b - math.sqrt(disc)) / a
            if t >= 0.0 and abs(o[2] + t * d[2]) <= length / 2:
                hit = o + t * d
                best = (t, _incidence(d, np.array([hit[0], hit[1], 0.0])))
    if abs(d[2]) > 1e-15:
        for cap in (-length / 2, length / 2):
            t = (cap - o[2]) / d[2]
            if t >= 0.0 and t < best[0]:
                hit = o + t * d
                if hit[0] ** 2 + hit[1] ** 2 <= radius * radius:
                    best = (t, _incidence(d, np.array([0.0, 0.0, math.copysign(1.0, cap)])))
    return best
