"""Object localization from two IR sensors a distance d0 apart (thesis 4.5), in mm and degrees.

Geometry (our derivation; the printed equations for the rectangle and the circle are partly
garbled): the two sensors lie on the x axis at x = 0 (sensor 1) and x = d0 (sensor 2), both looking
along +y. A reading v_i gives, through the model, the distance d_i along sensor i's axis once the
incidence angle alpha_i (between the axis and the surface normal at the hit point) is known: d_i =
D(v_i, alpha_i). Each shape adds the equations that tie the angles to the distances:

- **Flat surface**: one plane, alpha_1 = alpha_2 = alpha and tan(alpha) = (d2 - d1) / d0 (signed:
  positive when the surface recedes towards sensor 2). One unknown, alpha: the root of g(alpha) =
  D(v2, alpha) - D(v1, alpha) - d0 tan(alpha).
- **Circle / cylinder** of known radius R, centre (c_x, c_y): a ray at x_i meets it at y_i = c_y -
  sqrt(R^2 - (x_i - c_x)^2), so d_i = c_y - R cos(alpha_i) with sin(alpha_i) = |x_i - c_x| / R. One
  unknown, c_x: the root of g(c_x) = D(v2, alpha_2) - D(v1, alpha_1) - R (cos alpha_1 - cos
  alpha_2); then c_y = d1 + R cos(alpha_1). Both rays must hit within the model's angle range:
  |c_x| <= R sin(alpha_max) and |c_x - d0| <= R sin(alpha_max), so d0 <= 2 R sin(alpha_max).
- **Rectangle** (box): if both rays hit the same face, it is the flat case. If they hit the two
  faces of a corner, the face normals differ by 90 deg, so |alpha_1| + |alpha_2| = 90 deg and one
  incidence is at least 45 deg, beyond every model calibrated on the thesis's 0-33 deg scan; and
  the corner has three unknowns (its x, y and rotation) for two readings.
  :func:`localize_rectangle` therefore solves the same-face case and checks it against the box's
  known face width; a corner raises :class:`LocalizationError` saying so.

Every solver scans its one unknown over the feasible interval for sign changes of g and refines
each with Brent's method: no root raises :class:`NoSolutionError`, more than one
:class:`AmbiguousSolutionError` (with the candidates); voltages the model cannot produce raise
:class:`~ir_proximity.model.IrModelRangeError`.
"""

from __future__ import annotations

import math
from typing import Callable, NamedTuple

import numpy as np

from geograsp_core.errors import GeograspError

from .model import IrModel, IrModelRangeError


class LocalizationError(GeograspError):
    """The readings do not determine the object's pose."""


class NoSolutionError(LocalizationError):
    """No pose of the assumed shape explains both readings."""


class AmbiguousSolutionError(LocalizationError):
    """Several poses explain the readings equally well."""

    def __init__(self, message: str, candidates: list) -> None:
        super().__init__(message)
        self.candidates = candidates


class FlatPose(NamedTuple):
    d1_mm: float
    d2_mm: float
    alpha_deg: float  # signed: tan(alpha) = (d2 - d1) / d0


class CirclePose(NamedTuple):
    d1_mm: float
    d2_mm: float
    alpha1_deg: float  # unsigned incidence at sensor 1
    alpha2_deg: float


def _check_inputs(v1: float, v2: float, d0_mm: float, albedo: float) -> None:
    for name, value in (("v1", v1), ("v2", v2), ("d0_mm", d0_mm), ("albedo", albedo)):
        if not math.isfinite(value):
            raise IrModelRangeError(f"{name} = {value} is not finite")
    if d0_mm <= 0:
        raise LocalizationError(f"sensor separation d0 must be positive, got {d0_mm} mm")
    if albedo <= 0:
        raise LocalizationError(f"albedo must be positive, got {albedo}")


def _roots(g: Callable[[float], float], lo: float, hi: float, steps: int) -> list[float]:
    """Roots of g on [lo, hi] from sign changes on a grid, refined by brentq."""
    from scipy.optimize import brentq  # here: scipy.optimize is a second of every node's start

    xs = np.linspace(lo, hi, steps + 1)
    gs = np.array([g(x) for x in xs])
    roots: list[float] = []
    for i in range(steps):
        a, b = gs[i], gs[i + 1]
        if not (math.isfinite(a) and math.isfinite(b)):
            continue
        if a == 0.0:
            roots.append(float(xs[i]))
        elif a * b < 0:
            roots.append(float(brentq(g, xs[i], xs[i + 1], xtol=1e-10)))
    if math.isfinite(gs[-1]) and gs[-1] == 0.0:
        roots.append(float(xs[-1]))
    merged: list[float] = []
    for r in roots:
        if not merged or abs(r - merged[-1]) > 1e-6 * max(1.0, abs(r)):
            merged.append(r)
    return merged


def _distance_or_nan(model: IrModel, v: float, alpha: float, albedo: float) -> float:
    try:
        return model.distance(v, alpha, albedo)
    except IrModelRangeError:
        return math.nan


def _require_in_range(model: IrModel, v: float, albedo: float, which: str) -> None:
    """Raise for a reading the model cannot produce at any angle of its range."""
    lo, hi = model.angle_range_deg
    if all(math.isnan(_distance_or_nan(model, v, a, albedo)) for a in np.linspace(lo, hi, 12)):
        dlo, dhi = model.distance_range_mm
        raise IrModelRangeError(
            f"{which} = {v:.4f} V is outside what the model gives over {dlo:g}-{dhi:g} mm "
            f"and {lo:g}-{hi:g} deg (albedo {albedo:g})"
        )


def localize_flat(
    v1: float, v2: float, d0_mm: float, model: IrModel, albedo: float = 1.0, steps: int = 264
) -> FlatPose:
    """Distances (mm) along both sensors and the surface angle (deg) of a flat surface."""
    _check_inputs(v1, v2, d0_mm, albedo)
    _require_in_range(model, v1, albedo, "v1")
    _require_in_range(model, v2, albedo, "v2")
    a_max = model.angle_range_deg[1]

    def g(alpha: float) -> float:
        return (
            _distance_or_nan(model, v2, alpha, albedo)
            - _distance_or_nan(model, v1, alpha, albedo)
            - d0_mm * math.tan(math.radians(alpha))
        )

    roots = _roots(g, -a_max, a_max, steps)
    if not roots:
        raise NoSolutionError(
            f"no flat surface within +-{a_max:g} deg explains v1 = {v1:.4f} V and "
            f"v2 = {v2:.4f} V at d0 = {d0_mm:g} mm"
        )
    poses = [
        FlatPose(model.distance(v1, a, albedo), model.distance(v2, a, albedo), a) for a in roots
    ]
    if len(poses) > 1:
        raise AmbiguousSolutionError(
            f"{len(poses)} flat poses explain the readings: "
            + "; ".join(
                f"d1 {p.d1_mm:.2f} mm, d2 {p.d2_mm:.2f} mm, alpha {p.alpha_deg:.2f} deg"
                for p in poses
            ),
            poses,
        )
    return poses[0]


def localize_circle(
    v1: float,
    v2: float,
    d0_mm: float,
    radius_mm: float,
    model: IrModel,
    albedo: float = 1.0,
    steps: int = 400,
) -> CirclePose:
    """Distances and incidence angles at both sensors for a circle of ``radius_mm``.

    Distances in mm, unsigned angles in deg; a cylinder seen across its axis is such a circle. The
    centre is at x = c_x (sensor 1 at 0, sensor
    2 at d0), y = d1 + R cos(alpha_1).
    """
    _check_inputs(v1, v2, d0_mm, albedo)
    if not (math.isfinite(radius_mm) and radius_mm > 0):
        raise LocalizationError(f"radius must be positive and finite, got {radius_mm} mm")
    _require_in_range(model, v1, albedo, "v1")
    _require_in_range(model, v2, albedo, "v2")
    a_max = math.radians(model.angle_range_deg[1])
    reach = radius_mm * math.sin(a_max)
    lo, hi = d0_mm - reach, reach
    if lo > hi:
        raise NoSolutionError(
            f"a circle of radius {radius_mm:g} mm cannot meet both sensors {d0_mm:g} mm apart "
            f"within the model's {math.degrees(a_max):g} deg of incidence "
            f"(needs d0 <= {2 * reach:.2f} mm)"
        )

    def angles(cx: float) -> tuple[float, float]:
        s1 = min(abs(cx) / radius_mm, 1.0)
        s2 = min(abs(cx - d0_mm) / radius_mm, 1.0)
        return math.degrees(math.asin(s1)), math.degrees(math.asin(s2))

    def g(cx: float) -> float:
        a1, a2 = angles(cx)
        return (
            _distance_or_nan(model, v2, a2, albedo)
            - _distance_or_nan(model, v1, a1, albedo)
            - radius_mm * (math.cos(math.radians(a1)) - math.cos(math.radians(a2)))
        )

    roots = _roots(g, lo, hi, steps)
    if not roots:
        raise NoSolutionError(
            f"no circle of radius {radius_mm:g} mm explains v1 = {v1:.4f} V and v2 = {v2:.4f} V "
            f"at d0 = {d0_mm:g} mm"
        )
    poses = []
    for cx in roots:
        a1, a2 = angles(cx)
        poses.append(
            CirclePose(model.distance(v1, a1, albedo), model.distance(v2, a2, albedo), a1, a2)
        )
    if len(poses) > 1:
        raise AmbiguousSolutionError(f"{len(poses)} circle poses explain the readings", poses)
    return poses[0]


def localize_rectangle(
    v1: float, v2: float, d0_mm: float, face_width_mm: float, model: IrModel, albedo: float = 1.0
) -> FlatPose:
    """Return a box face seen by both sensors.

    The module docstring derives why a corner cannot be solved from two readings with a 0-33 deg
    model. Solves the flat case and checks that both hit points fit on a face ``face_width_mm``
    wide: their separation along the face, d0 / cos(alpha), must not exceed it.
    """
    if not (math.isfinite(face_width_mm) and face_width_mm > 0):
        raise LocalizationError(f"face width must be positive and finite, got {face_width_mm} mm")
    try:
        pose = localize_flat(v1, v2, d0_mm, model, albedo)
    except NoSolutionError as exc:
        raise LocalizationError(
            "the readings fit no single face of the box; two sensors on the two faces of a "
            "corner need an incidence of 45 deg or more on one of them, beyond the model's "
            f"range, and leave the corner's pose underdetermined ({exc})"
        ) from exc
    span = d0_mm / math.cos(math.radians(pose.alpha_deg))
    if span > face_width_mm + 1e-9:
        raise LocalizationError(
            f"the flat solution puts the hit points {span:.2f} mm apart on a face only "
            f"{face_width_mm:g} mm wide: the sensors cannot both see one face"
        )
    return pose
