"""Grasp surfaces (thesis 2.1), fixed or moved towards the object by the controller.

The geometric controller's approach coordinate s(b) and its derivatives.

A surface is the zero set of s. The object starts where s > 0 and the grasp happens when s = 0.
- plane ``plane:NX,NY,NZ,OFFSET``: points p with n.p = OFFSET (n normalised); s = n.b - OFFSET, the
  object starts on the side n points to. The thesis's horizontal surface b_z = 0.2 m with the
  object coming down onto it is ``plane:0,0,1,0.2``; the hand stays on the s < 0 side before
  contact.
- sphere ``sphere:CX,CY,CZ,R``: s = |b - c| - R, the object starts outside.

A surface may move (:class:`SurfaceState`): displaced by d along its normal, towards the object's
side (a plane's offset, a sphere's radius, grown by d), s = s_0(b) - d, s' = s_0' - d',
s'' = s_0'' - d''. The geometric map takes that state as an input beside the object's, so an object
that never crosses a fixed surface (a walk on a table) is met by a surface the controller brings to
it (:class:`Approach`, a scenario's ``approach``). All lengths in metres, in the base frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import GeograspError


class SurfaceError(GeograspError):
    """A grasp-surface specification is malformed or degenerate."""


@dataclass(frozen=True)
class SurfaceState:
    """A grasp surface's own state: where it is, relative to where its specification puts it.

    ``displacement`` (m) along its normal, towards the object's side (a plane's offset, a
    sphere's radius, grown by it), its ``rate`` (m/s) and ``acceleration`` (m/s^2). All zero
    (:data:`RESTING`) is the thesis's fixed surface.
    """

    displacement: float = 0.0
    rate: float = 0.0
    acceleration: float = 0.0

    def ahead(self, tau: float) -> "SurfaceState":
        """Return the state ``tau`` s later, at constant acceleration."""
        return SurfaceState(
            self.displacement + self.rate * tau + 0.5 * self.acceleration * tau * tau,
            self.rate + self.acceleration * tau,
            self.acceleration,
        )


RESTING = SurfaceState()


@dataclass(frozen=True)
class PlaneSurface:
    normal: np.ndarray  # unit normal (points to the object's starting side)
    offset: float  # m

    def spec(self) -> str:
        n = self.normal
        return f"plane:{n[0]:g},{n[1]:g},{n[2]:g},{self.offset:g}"

    def approach(self, b, bd, bdd, surface: SurfaceState = RESTING) -> tuple[float, float, float]:
        """Return s, ds/dt, d2s/dt2 of object position b, velocity bd, acceleration bdd.

        Against the surface in state ``surface`` (default: where its spec puts it, at rest).
        """
        n = self.normal
        return (
            float(n @ b) - self.offset - surface.displacement,
            float(n @ bd) - surface.rate,
            float(n @ bdd) - surface.acceleration,
        )

    def gradient(self, b) -> np.ndarray:
        return self.normal

    def displacement_through(self, point) -> float:
        """Return the displacement that puts the surface through ``point`` (m)."""
        return float(self.normal @ np.asarray(point, dtype=float)) - self.offset

    def closest_point(self, b, surface: SurfaceState = RESTING) -> np.ndarray:
        b = np.asarray(b, dtype=float)
        return b - (self.normal @ b - self.offset - surface.displacement) * self.normal


@dataclass(frozen=True)
class SphereSurface:
    centre: np.ndarray
    radius: float

    def spec(self) -> str:
        c = self.centre
        return f"sphere:{c[0]:g},{c[1]:g},{c[2]:g},{self.radius:g}"

    def approach(self, b, bd, bdd, surface: SurfaceState = RESTING) -> tuple[float, float, float]:
        """Return s, ds/dt, d2s/dt2 of object position b, velocity bd, acceleration bdd.

        Against the sphere in state ``surface`` (its radius grown by the displacement).
        """
        r = np.asarray(b, dtype=float) - self.centre
        dist = math.sqrt(r @ r)
        if dist < 1e-12:
            raise SurfaceError(
                "the object is at the sphere's centre: the approach direction is undefined"
            )
        u = r / dist
        sd = float(u @ bd)
        # d/dt (u . bd) = (|bd|^2 - (u . bd)^2) / |r| + u . bdd
        sdd = float((bd @ bd - sd * sd) / dist + u @ bdd)
        return (
            dist - self.radius - surface.displacement,
            sd - surface.rate,
            sdd - surface.acceleration,
        )

    def gradient(self, b) -> np.ndarray:
        r = np.asarray(b, dtype=float) - self.centre
        return r / np.linalg.norm(r)

    def displacement_through(self, point) -> float:
        """Return the displacement (radius growth, m) that puts the sphere through ``point``."""
        return float(np.linalg.norm(np.asarray(point, dtype=float) - self.centre)) - self.radius

    def closest_point(self, b, surface: SurfaceState = RESTING) -> np.ndarray:
        return self.centre + (self.radius + surface.displacement) * self.gradient(b)


GraspSurface = PlaneSurface | SphereSurface

APPROACH_STARTS = ("hand", "surface")


# m/s of an object's rate away from the surface an approach does not follow: twice the largest
# velocity sigma a scheduled approach starts with (the task's approach_velocity_sigma, 0.015), so
# that an object moving in the surface's plane is not chased through its estimate's noise
RECEDING_DEADBAND = 0.03


def receding_rate(object_rate: float) -> float:
    """Return the part of an object's rate along the surface normal (m/s) an approach follows.

    Its rate away from the surface beyond ``RECEDING_DEADBAND``, else 0: the surface closes on a
    receding object at about the approach's own speed, and on an arriving one at least that
    fast.
    """
    return max(0.0, float(object_rate) - RECEDING_DEADBAND)


@dataclass(frozen=True)
class Approach:
    """How the controller moves the grasp surface onto the object (a scenario's ``approach``).

    Once a grasp starts, the surface closes on the object along its normal at ``speed`` (m/s,
    the base frame; relative to the object when it recedes: the task steers the rate each cycle,
    :mod:`geograsp_controller.approach_schedule`), from where ``start`` says: through the hand's
    grasp point ("hand"), or where the surface's specification puts it ("surface"). The start
    checks take the fastest of ``speed`` times each of ``slowdowns`` whose hand path is
    feasible.
    """

    speed: float
    start: str = "hand"
    slowdowns: tuple[float, ...] = (1.0, 0.7, 0.5)

    def __post_init__(self) -> None:
        if not (math.isfinite(self.speed) and 0.0 < self.speed <= 5.0):
            raise SurfaceError(f"approach speed must be within (0, 5] m/s, got {self.speed!r}")
        if self.start not in APPROACH_STARTS:
            raise SurfaceError(
                f"approach start must be one of {', '.join(APPROACH_STARTS)}, got {self.start!r}"
            )
        if not self.slowdowns or not all(0.0 < f <= 1.0 for f in self.slowdowns):
            raise SurfaceError(f"approach slowdowns must be within (0, 1], got {self.slowdowns}")

    def start_state(
        self, surface: GraspSurface, hand_point, fraction: float = 1.0, object_rate: float = 0.0
    ) -> SurfaceState:
        """Return the surface's state when a grasp starts with the hand's grasp point there.

        Its rate: ``speed * fraction`` plus the object's rate away from the surface
        (``object_rate``, m/s along the normal) when it recedes, so that the surface closes on
        the object at ``speed * fraction`` either way.
        """
        start = surface.displacement_through(hand_point) if self.start == "hand" else 0.0
        return SurfaceState(start, self.speed * fraction + receding_rate(object_rate), 0.0)


def parse_surface(spec: str) -> GraspSurface:
    """Parse ``plane:NX,NY,NZ,OFFSET`` or ``sphere:CX,CY,CZ,R``.

    Raises :class:`SurfaceError`.
    """
    if not isinstance(spec, str) or ":" not in spec:
        raise SurfaceError(
            f"grasp surface {spec!r}: expected 'plane:NX,NY,NZ,OFFSET' or 'sphere:CX,CY,CZ,R'"
        )
    kind, _, rest = spec.partition(":")
    try:
        values = [float(v) for v in rest.split(",")]
    except ValueError as exc:
        raise SurfaceError(f"grasp surface {spec!r}: the parameters must be numbers") from exc
    if len(values) != 4:
        raise SurfaceError(f"grasp surface {spec!r}: expected 4 numbers, got {len(values)}")
    if not all(math.isfinite(v) for v in values):
        raise SurfaceError(f"grasp surface {spec!r}: the parameters must be finite")
    kind = kind.strip().lower()
    if kind == "plane":
        normal = np.array(values[:3])
        norm = np.linalg.norm(normal)
        if norm < 1e-12:
            raise SurfaceError(f"grasp surface {spec!r}: the plane normal is zero")
        return PlaneSurface(normal / norm, values[3] / norm)
    if kind == "sphere":
        if values[3] <= 0:
            raise SurfaceError(f"grasp surface {spec!r}: the sphere radius must be positive")
        return SphereSurface(np.array(values[:3]), values[3])
    raise SurfaceError(f"grasp surface {spec!r}: unknown kind {kind!r} (plane or sphere)")
