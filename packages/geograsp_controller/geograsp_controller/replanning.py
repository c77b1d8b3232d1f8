"""Replanning baselines (thesis 2.2) and a modern one (Ruckig).

Every cycle the object's latest state is extrapolated with a constant-velocity (CV) or
constant-acceleration (CA) model to its intercept with the grasp surface, and a trajectory is
planned from the current desired hand state to the predicted intercept state (matched position,
velocity and acceleration) arriving at the predicted time:

- ``replan-cv`` / ``replan-ca``: a quintic polynomial in time (the thesis's "traditional"
  approach);
- ``replan-ruckig``: Ruckig's jerk-limited trajectory (velocity, acceleration and jerk limits) with
  the predicted time to contact as its minimum duration, replanned every cycle from its own last
  state (CA prediction).

Only the first ``dt`` of each plan is used. When no intercept is predicted (the object moves away),
the desired hand keeps its position and comes to rest. A grasp surface the controller moves
(:class:`~geograsp_core.surfaces.SurfaceState`) is extrapolated at constant acceleration beside the
object, so the intercept is where the two meet. Units: m, s; base frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from geograsp_core.surfaces import RESTING, GraspSurface, PlaneSurface, SurfaceState

from .geometric import GeometricControllerError, InvalidInitialState, KinematicState


@dataclass(frozen=True)
class Intercept:
    time: float  # s from now
    state: KinematicState  # predicted object state at the intercept


def predict_intercept(
    surface: GraspSurface,
    obj: KinematicState,
    model: str,
    horizon: float = 10.0,
    state: SurfaceState = RESTING,
) -> Intercept | None:
    """Earliest t in (0, horizon] at which the extrapolated object reaches the surface, or None.

    The surface in ``state`` moves on at constant acceleration (its displacement d + d' t + d''
    t^2 / 2 along its normal: a plane's offset, a sphere's radius).
    """
    p, v = obj.position, obj.velocity
    a = obj.acceleration if model == "ca" else np.zeros(3)
    d, dd, ddd = state.displacement, state.rate, state.acceleration
    if isinstance(surface, PlaneSurface):
        n = surface.normal
        coeffs = [  # in t^2, t, 1
            0.5 * (float(n @ a) - ddd),
            float(n @ v) - dd,
            float(n @ p) - surface.offset - d,
        ]
    else:
        r = p - surface.centre
        R = surface.radius + d
        # |r + v t + a t^2 / 2|^2 - (R + d' t + d'' t^2 / 2)^2 = 0 (a quartic)
        coeffs = [
            0.25 * float(a @ a) - 0.25 * ddd * ddd,
            float(v @ a) - dd * ddd,
            float(v @ v + r @ a) - (dd * dd + R * ddd),
            2.0 * float(r @ v) - 2.0 * R * dd,
            float(r @ r) - R * R,
        ]
    while coeffs and abs(coeffs[0]) < 1e-15:
        coeffs = coeffs[1:]
    if len(coeffs) < 2:
        return None
    roots = np.roots(coeffs)
    times = sorted(float(r.real) for r in roots if abs(r.imag) < 1e-9 and 1e-9 < r.real <= horizon)
    if not times:
        return None
    t = times[0]
    return Intercept(t, KinematicState(p + v * t + 0.5 * a * t * t, v + a * t, a.copy()))


def quintic_coefficients(p0, v0, a0, p1, v1, a1, T: float) -> np.ndarray:
    """(6, 3) coefficients c_k of p(t) = sum c_k t^k joining two states over T."""
    p0, v0, a0, p1, v1, a1 = (np.asarray(x, dtype=float) for x in (p0, v0, a0, p1, v1, a1))
    T2, T3, T4, T5 = T * T, T**3, T**4, T**5
    c3 = (20 * (p1 - p0) - (8 * v1 + 12 * v0) * T - (3 * a0 - a1) * T2) / (2 * T3)
    c4 = (30 * (p0 - p1) + (14 * v1 + 16 * v0) * T + (3 * a0 - 2 * a1) * T2) / (2 * T4)
    c5 = (12 * (p1 - p0) - (6 * v1 + 6 * v0) * T - (a0 - a1) * T2) / (2 * T5)
    return np.array([p0, v0, a0 / 2, c3, c4, c5])


def evaluate_quintic(c: np.ndarray, t: float) -> KinematicState:
    powers = np.array([t**k for k in range(6)])
    d1 = np.array([0.0] + [k * t ** (k - 1) for k in range(1, 6)])
    d2 = np.array([0.0, 0.0] + [k * (k - 1) * t ** (k - 2) for k in range(2, 6)])
    return KinematicState(powers @ c, d1 @ c, d2 @ c)


class _ReplannerBase:
    """What both replanners share: start from the robot's state.

    At or past the surface, move with the object.
    """

    surface: GraspSurface
    current: KinematicState | None
    last_intercept: Intercept | None

    def initialize(
        self, obj: KinematicState, robot: KinematicState, surface: SurfaceState = RESTING
    ) -> None:
        if not (obj.finite() and robot.finite()):
            raise InvalidInitialState("initial states must be finite")
        s0 = self.surface.approach(obj.position, obj.velocity, obj.acceleration, surface)[0]
        if not s0 > 1e-9:
            raise InvalidInitialState(
                f"the object starts on or behind the grasp surface (s0 = {s0:.6g} m)"
            )
        self.current = robot

    def _in_contact(self, obj: KinematicState, surface: SurfaceState) -> bool:
        if self.surface.approach(obj.position, obj.velocity, obj.acceleration, surface)[0] > 0.0:
            return False
        self.last_intercept = None
        self.current = obj  # contact: the hand moves with the object
        return True


class Replanner(_ReplannerBase):
    """Replanning with a quintic in time to the CV- or CA-predicted intercept."""

    def __init__(self, surface: GraspSurface, model: str = "ca", horizon: float = 10.0) -> None:
        if model not in ("cv", "ca"):
            raise GeometricControllerError(f"prediction model must be 'cv' or 'ca', got {model!r}")
        self.surface = surface
        self.model = model
        self.horizon = horizon
        self.current: KinematicState | None = None
        self.last_intercept: Intercept | None = None

    @property
    def name(self) -> str:
        return f"replan-{self.model}"

    def desired(
        self, obj: KinematicState, dt: float, surface: SurfaceState = RESTING
    ) -> KinematicState:
        """Replan from the current desired state and advance it by dt (s).

        ``surface``: the grasp surface's state now (where the controller has moved it).
        """
        if self.current is None:
            raise GeometricControllerError("initialize() must be called before desired()")
        if not obj.finite() or not (math.isfinite(dt) and dt > 0):
            raise GeometricControllerError("object state must be finite and dt positive")
        cur = self.current
        if self._in_contact(obj, surface):
            return obj
        intercept = predict_intercept(self.surface, obj, self.model, self.horizon, surface)
        self.last_intercept = intercept
        if intercept is None:
            nxt = KinematicState(cur.position.copy(), np.zeros(3), np.zeros(3))
        else:
            # the plan starts at the previous desired state, dt before the object's sample
            c = quintic_coefficients(
                cur.position,
                cur.velocity,
                cur.acceleration,
                intercept.state.position,
                intercept.state.velocity,
                intercept.state.acceleration,
                intercept.time + dt,
            )
            nxt = evaluate_quintic(c, dt)
        self.current = nxt
        return nxt


class RuckigReplanner(_ReplannerBase):
    """Ruckig (jerk-limited) replanning to the CA-predicted intercept every cycle."""

    name = "replan-ruckig"

    def __init__(
        self,
        surface: GraspSurface,
        dt: float,
        max_velocity: float = 3.0,
        max_acceleration: float = 30.0,
        max_jerk: float = 1000.0,
        horizon: float = 10.0,
    ) -> None:
        from ruckig import InputParameter, OutputParameter, Ruckig

        if not (math.isfinite(dt) and dt > 0):
            raise GeometricControllerError("dt must be positive")
        self.surface = surface
        self.horizon = horizon
        self.dt = dt
        self._otg = Ruckig(3, dt)
        self._inp = InputParameter(3)
        self._out = OutputParameter(3)
        self._inp.max_velocity = [max_velocity] * 3
        self._inp.max_acceleration = [max_acceleration] * 3
        self._inp.max_jerk = [max_jerk] * 3
        self.current: KinematicState | None = None
        self.last_intercept: Intercept | None = None
        self.last_result = None

    def desired(
        self, obj: KinematicState, dt: float | None = None, surface: SurfaceState = RESTING
    ) -> KinematicState:
        from ruckig import Result

        if self.current is None:
            raise GeometricControllerError("initialize() must be called before desired()")
        cur = self.current
        if self._in_contact(obj, surface):
            return obj
        intercept = predict_intercept(self.surface, obj, "ca", self.horizon, surface)
        self.last_intercept = intercept
        inp = self._inp
        inp.current_position = cur.position.tolist()
        inp.current_velocity = cur.velocity.tolist()
        inp.current_acceleration = cur.acceleration.tolist()
        if intercept is None:
            target = KinematicState(cur.position, np.zeros(3), np.zeros(3))
            inp.minimum_duration = None
        else:
            target = intercept.state
            inp.minimum_duration = (
                intercept.time + self.dt
            )  # from the previous state, one cycle earlier
        inp.target_position = target.position.tolist()
        inp.target_velocity = np.clip(
            target.velocity, -0.999 * inp.max_velocity[0], 0.999 * inp.max_velocity[0]
        ).tolist()
        inp.target_acceleration = np.clip(
            target.acceleration, -0.999 * inp.max_acceleration[0], 0.999 * inp.max_acceleration[0]
        ).tolist()
        self.last_result = self._otg.update(inp, self._out)
        if self.last_result not in (Result.Working, Result.Finished):
            nxt = KinematicState(cur.position.copy(), np.zeros(3), np.zeros(3))
        else:
            out = self._out
            nxt = KinematicState(
                np.array(out.new_position),
                np.array(out.new_velocity),
                np.array(out.new_acceleration),
            )
        self.current = nxt
        return nxt
