"""Grasp surfaces (thesis 2.1).

The geometric controller's approach coordinate s(b) and its derivatives.

A surface is the zero set of s. The object starts where s > 0 and the grasp happens when s = 0.
- plane ``plane:NX,NY,NZ,OFFSET``: points p with n.p = OFFSET (n normalised); s = n.b - OFFSET, the
  object starts on the side n points to. The thesis's horizontal surface b_z = 0.2 m with the
  object coming down onto it is ``plane:0,0,1,0.2``; the hand stays on the s < 0 side before
  contact.
- sphere ``sphere:CX,CY,CZ,R``: s = |b - c| - R, the object starts outside.
All lengths in metres, in the base frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import GeograspError


class SurfaceError(GeograspError):
    """A grasp-surface specification is malformed or degenerate."""


@dataclass(frozen=True)
class PlaneSurface:
    normal: np.ndarray  # unit normal (points to the object's starting side)
    offset: float  # m

    def spec(self) -> str:
        n = self.normal
        return f"plane:{n[0]:g},{n[1]:g},{n[2]:g},{self.offset:g}"

    def approach(self, b, bd, bdd) -> tuple[float, float, float]:
        """s, ds/dt, d2s/dt2 for object position b, velocity bd, acceleration bdd."""
        n = self.normal
        return (float(n @ b) - self.offset, float(n @ bd), float(n @ bdd))

    def gradient(self, b) -> np.ndarray:
        return self.normal

    def closest_point(self, b) -> np.ndarray:
        b = np.asarray(b, dtype=float)
        return b - (self.normal @ b - self.offset) * self.normal


@dataclass(frozen=True)
class SphereSurface:
    centre: np.ndarray
    radius: float

    def spec(self) -> str:
        c = self.centre
        return f"sphere:{c[0]:g},{c[1]:g},{c[2]:g},{self.radius:g}"

    def approach(self, b, bd, bdd) -> tuple[float, float, float]:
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
        return dist - self.radius, sd, sdd

    def gradient(self, b) -> np.ndarray:
        r = np.asarray(b, dtype=float) - self.centre
        return r / np.linalg.norm(r)

    def closest_point(self, b) -> np.ndarray:
        return self.centre + self.radius * self.gradient(b)


GraspSurface = PlaneSurface | SphereSurface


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
