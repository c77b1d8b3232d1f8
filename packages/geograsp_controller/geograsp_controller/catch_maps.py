"""One-degree-of-freedom catch maps r_d = f(b) of thesis 2.3-2.4.

The atan controller (2.5, 2.6) and the alternatives (2.7)-(2.16), each with its printed gain
constraint and analytic first and second derivatives.

The object's height above the grasp point is b (m, b > 0 before contact, b = 0 at contact); the
desired robot height is r_d = f(b), and by the chain rule r_d' = f'(b) b', r_d'' = f''(b) b'^2 +
f'(b) b''. A map gives a smooth catch at b = 0 when f(0) = 0, f'(0) = 1 and f''(0) = 0 (Condition
1); it avoids a pre-grasp collision (Condition 2) when f(b) < b for 0 < b <= b_0; it can start on
the robot's state (Condition 3) only if its free gains can match r_0, r_0' and r_0'' at b_0 - every
map below has one free gain at most, so it matches the initial position at best, which is the
thesis's point ("many of them have the same shortcomings as the basic atan function").
:func:`property_table` evaluates all of it.

Maps are written with the free gain ``k`` (kappa_2 or kappa_1 as the constraint leaves it); the
other gain follows from the printed constraint.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

from scipy.optimize import brentq

from geograsp_core.errors import GeograspError


class CatchMapError(GeograspError):
    """Invalid gain or argument outside a map's domain."""


@dataclass(frozen=True)
class CatchMap:
    equation: str  # thesis equation number
    formula: str  # as printed
    constraint: str  # printed gain constraint
    f: Callable[[float, float], float]
    df: Callable[[float, float], float]
    ddf: Callable[[float, float], float]
    domain: Callable[[float, float], bool] = lambda b, k: True

    def evaluate(
        self, b: float, b_dot: float, b_ddot: float, k: float
    ) -> tuple[float, float, float]:
        """(r_d, r_d', r_d'') for object state (b, b', b'') and free gain k (chain rule)."""
        if not all(math.isfinite(v) for v in (b, b_dot, b_ddot, k)):
            raise CatchMapError("catch map inputs must be finite")
        if not self.domain(b, k):
            raise CatchMapError(
                f"b = {b} is outside the domain of map ({self.equation}) for gain {k}"
            )
        d1 = self.df(b, k)
        return self.f(b, k), d1 * b_dot, self.ddf(b, k) * b_dot * b_dot + d1 * b_ddot


def _positive(k: float) -> None:
    if not (math.isfinite(k) and k > 0):
        raise CatchMapError(f"gain must be positive and finite, got {k}")


def _atan(b, k):
    _positive(k)
    return k * math.atan(b / k)


# r = (e^(k b) - 1) / k with its first and second derivatives in b: (2.8) and (2.13) alike
_EXP_MINUS_ONE = (
    lambda b, k: (math.exp(k * b) - 1.0) / k,
    lambda b, k: math.exp(k * b),
    lambda b, k: k * math.exp(k * b),
)
MAPS: dict[str, CatchMap] = {
    # (2.5) r = k atan(b / k), k > 0
    "atan": CatchMap(
        "2.5",
        "kappa atan(b/kappa)",
        "kappa > 0",
        _atan,
        lambda b, k: 1.0 / (1.0 + (b / k) ** 2),
        lambda b, k: -2.0 * b / (k * k) / (1.0 + (b / k) ** 2) ** 2,
    ),
    # (2.7) r = k1 (e^{k2 b} - e^{-k2 b}), k1 k2 = 1  ->  2 k1 sinh(k2 b)
    "exp-difference": CatchMap(
        "2.7",
        "kappa1 (e^(kappa2 b) - e^(-kappa2 b))",
        "kappa1 kappa2 = 1",
        lambda b, k: 2.0 / k * math.sinh(k * b),
        lambda b, k: 2.0 * math.cosh(k * b),
        lambda b, k: 2.0 * k * math.sinh(k * b),
    ),
    # (2.8) r = k1 (e^{k2 b} - 1), k1 k2 = 1
    "exp-minus-one": CatchMap(
        "2.8", "kappa1 (e^(kappa2 b) - 1)", "kappa1 kappa2 = 1", *_EXP_MINUS_ONE
    ),
    # (2.9) r = k1 tanh(k2 b), k1 k2 = 2
    "tanh": CatchMap(
        "2.9",
        "kappa1 (e^(kappa2 b) - e^(-kappa2 b)) / (e^(kappa2 b) + e^(-kappa2 b))",
        "kappa1 kappa2 = 2",
        lambda b, k: 2.0 / k * math.tanh(k * b),
        lambda b, k: 2.0 / math.cosh(k * b) ** 2,
        lambda b, k: -4.0 * k * math.tanh(k * b) / math.cosh(k * b) ** 2,
    ),
    # (2.10) r = k1 ln(k2 b + 1), k1 k2 = 1
    "log": CatchMap(
        "2.10",
        "kappa1 ln(kappa2 b + 1)",
        "kappa1 kappa2 = 1",
        lambda b, k: math.log(k * b + 1.0) / k,
        lambda b, k: 1.0 / (k * b + 1.0),
        lambda b, k: -k / (k * b + 1.0) ** 2,
        domain=lambda b, k: k * b > -1.0,
    ),
    # (2.11) r = k1 ln((1 - k2 b) / (1 + k2 b)), k1 k2 = 1  ->  -2 k1 artanh(k2 b)
    "log-ratio": CatchMap(
        "2.11",
        "kappa1 ln((1 - kappa2 b) / (1 + kappa2 b))",
        "kappa1 kappa2 = 1",
        lambda b, k: -2.0 / k * math.atanh(k * b),
        lambda b, k: -2.0 / (1.0 - (k * b) ** 2),
        lambda b, k: -4.0 * k * k * b / (1.0 - (k * b) ** 2) ** 2,
        domain=lambda b, k: abs(k * b) < 1.0,
    ),
    # (2.12) r = k1 ln(sqrt(1 + (k2 b)^2) + k2 b) = k1 asinh(k2 b), k1 k2 = 1
    "asinh": CatchMap(
        "2.12",
        "kappa1 ln(sqrt(1 + (kappa2 b)^2) + kappa2 b)",
        "kappa1 kappa2 = 1",
        lambda b, k: math.asinh(k * b) / k,
        lambda b, k: 1.0 / math.sqrt(1.0 + (k * b) ** 2),
        lambda b, k: -k * k * b / (1.0 + (k * b) ** 2) ** 1.5,
    ),
    # (2.13) r = k1 (k2^b - 1), k1 ln k2 = 1 (free gain: ln k2 = k)
    # the same map as (2.8), with kappa2 = e^k
    "power": CatchMap("2.13", "kappa1 (kappa2^b - 1)", "kappa1 ln(kappa2) = 1", *_EXP_MINUS_ONE),
    # (2.14) r = k1 sin(k2 b), k1 k2 = 1
    "sine": CatchMap(
        "2.14",
        "kappa1 sin(kappa2 b)",
        "kappa1 kappa2 = 1",
        lambda b, k: math.sin(k * b) / k,
        lambda b, k: math.cos(k * b),
        lambda b, k: -k * math.sin(k * b),
    ),
    # (2.15) r = (k1 b^2 + k2 b) / (b + k3), k2 / k3 = 1 (free gains k1 = k, k2 = k3 = 1 m here)
    "rational": CatchMap(
        "2.15",
        "(kappa1 b^2 + kappa2 b) / (b + kappa3)",
        "kappa2 / kappa3 = 1 (kappa2 = kappa3 = 1 m)",
        lambda b, k: (k * b * b + b) / (b + 1.0),
        lambda b, k: (k * b * b + 2.0 * k * b + 1.0) / (b + 1.0) ** 2,
        lambda b, k: 2.0 * (k - 1.0) / (b + 1.0) ** 3,
        domain=lambda b, k: b > -1.0,
    ),
    # (2.16) r = b / (k1 b^2 + 1), k1 selectable
    "lorentzian": CatchMap(
        "2.16",
        "b / (kappa1 b^2 + 1)",
        "kappa1 selectable (> 0)",
        lambda b, k: b / (k * b * b + 1.0),
        lambda b, k: (1.0 - k * b * b) / (k * b * b + 1.0) ** 2,
        lambda b, k: 2.0 * k * b * (k * b * b - 3.0) / (k * b * b + 1.0) ** 3,
    ),
}


@dataclass(frozen=True)
class MapProperties:
    name: str
    equation: str
    position_match: bool  # f(0) = 0
    velocity_match: bool  # f'(0) = 1
    acceleration_match: bool  # f''(0) = 0
    condition2: bool  # f(b) < b on (0, b0]
    condition3_position: bool  # some gain puts f(b0) = r0
    condition3_full: bool  # gains match r0, r0', r0'' (never: at most one free gain)
    slope_at_contact: float
    curvature_at_contact: float


def fit_gain(
    name: str, b0: float, r0: float, bracket: tuple[float, float] = (1e-3, 1e3)
) -> float | None:
    """Return the free gain that makes f(b0) = r0 (Condition 3), or None if none in ``bracket``."""
    cmap = MAPS[name]

    def residual(k: float) -> float:
        return cmap.f(b0, k) - r0

    lo, hi = bracket
    try:
        a, b = residual(lo), residual(hi)
    except (ValueError, OverflowError, CatchMapError):
        return None
    if a * b > 0:
        return None
    return brentq(residual, lo, hi, xtol=1e-14)


def properties(
    name: str, b0: float = 0.3, r0: float = 0.1, gain: float = 1.0, samples: int = 400
) -> MapProperties:
    """Evaluate a map's matching at contact, Condition 2 over (0, b0] and Condition 3 at.

    B0, r0.
    """
    cmap = MAPS[name]
    tol = 1e-9
    slope, curvature = cmap.df(0.0, gain), cmap.ddf(0.0, gain)
    cond2 = True
    for i in range(1, samples + 1):
        b = b0 * i / samples
        if not cmap.domain(b, gain) or not cmap.f(b, gain) < b:
            cond2 = False
            break
    return MapProperties(
        name=name,
        equation=cmap.equation,
        position_match=abs(cmap.f(0.0, gain)) < tol,
        velocity_match=abs(slope - 1.0) < tol,
        acceleration_match=abs(curvature) < tol,
        condition2=cond2,
        condition3_position=fit_gain(name, b0, r0) is not None,
        condition3_full=False,
        slope_at_contact=slope,
        curvature_at_contact=curvature,
    )


def property_table(b0: float = 0.3, r0: float = 0.1, gain: float = 1.0) -> list[MapProperties]:
    return [properties(name, b0, r0, gain) for name in MAPS]
