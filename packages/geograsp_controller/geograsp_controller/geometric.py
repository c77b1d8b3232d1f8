"""The spatial geometric controller (thesis 2.5).

A memoryless map from the object's current state to the desired hand state that meets the object on
a grasp surface with matched position, velocity and acceleration (Condition 1) and starts on the
robot's state (Condition 3).

With the approach coordinate s of the object (s > 0 before contact, s = 0 on the grasp surface, see
:mod:`geograsp_core.surfaces`), every coordinate x of the desired hand is

    x_r = x_b + sum_n K_n s^n    (n = 3: the cubic 2.19/2.23; n = 3, 4, 5: the quintic 2.17/2.20)

- **plane surface**: the coordinates are Cartesian; the normal component of x_r - x_b is the
  thesis's vertical controller (kappa_0 = 0, kappa_1 = 1, kappa_2 = 0 already folded in), the
  tangential ones its horizontal controllers synchronised through s (2.20-2.23).
- **sphere surface**: the coordinates are spherical about the sphere's centre, (rho - R, azimuth,
  elevation) (2.24-2.31); the chart is singular on the polar axis (elevation +-90 deg).

A surface the controller moves (:class:`~geograsp_core.surfaces.SurfaceState`: displaced by d
along its normal) enters through s alone, s = s_0(b) - d: the map stays memoryless in the object's
state, with the surface's state as a second input, and at s = 0 position, velocity and
acceleration still match in the base frame (every term of sum_n K_n s^n and of its first two time
derivatives carries a factor s).

The gains are computed once at t0 from the initial object and robot states. With sigma = s / s0 the
quintic's system (2.18) becomes B~ G = [x_r0 - x_b0; x_r0' - x_b0'; x_r0'' - x_b0''] with G_n = K_n
s0^n, B~ = [[1, 1, 1], [3w, 4w, 5w], [6w^2 + 3a, 12w^2 + 4a, 20w^2 + 5a]], w = s0'/s0, a = s0''/s0,
and det B~ = 2 w^3: singular when the object starts with no approach speed (released from rest).
When the dimensionless approach speed w * t_c (t_c: predicted time to contact) is below
``min_approach_speed``, the velocity row is dropped and the minimum-norm solution of the position
and acceleration rows is used (``method = "quintic-least-norm"``; the initial velocity is then
matched only if the object and the robot start with the same velocity, and the residual is
reported).

Tangential swing (an extension, off by default): the quintic's tangential rows match the object's
initial tangential velocity and acceleration, which for an object barely moving along the surface
are mostly estimate noise; with a slow approach (small w) they can swing the hand sideways by more
than its initial offset, into the object's way. With ``max_tangential_swing`` set, a quintic whose
tangential path sum_n G_n^t sigma^n strays more than that (m) from the cubic's straight path in
(x_r0^t - x_b0^t) sigma^3 keeps its normal row and takes the cubic's tangential rows instead (G_3^t
= x_r0^t - x_b0^t): ``method = "quintic-tangential-cubic"``. Both forms meet the object with
matched position, velocity and acceleration at s = 0; the cubic rows do not match the initial
tangential velocity and acceleration.

Condition 2 (no pre-grasp collision) holds when the hand stays on the s < 0 side of the object's
approach coordinate: s_r - s = sum_n k_n s^n < 0 for 0 < s <= s0, with k_n the normal (radial)
gains. The cubic satisfies it iff k_3 < 0; for the quintic it is checked in closed form on (0, s0].
The margin reported is -max over [0, s0] of (k_3 + k_4 s + k_5 s^2) s0^3 (m): for the cubic it is
the initial clearance s0 - s_r0.

Units: m, s, rad; base frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from geograsp_core.errors import GeograspError
from geograsp_core.surfaces import RESTING, GraspSurface, SphereSurface, SurfaceState


class GeometricControllerError(GeograspError):
    """Invalid inputs or initial states.

    Non-finite values, object on or behind the surface, ...
    """


class InvalidInitialState(GeometricControllerError):
    """The initial object or robot state cannot start a grasp (the message says why)."""


@dataclass(frozen=True)
class KinematicState:
    """Position (m), velocity (m/s) and acceleration (m/s^2) of a point, base frame."""

    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray

    @staticmethod
    def of(position, velocity=(0.0, 0.0, 0.0), acceleration=(0.0, 0.0, 0.0)) -> "KinematicState":
        return KinematicState(
            *(np.asarray(v, dtype=float).reshape(3) for v in (position, velocity, acceleration))
        )

    def finite(self) -> bool:
        return bool(
            np.all(np.isfinite(self.position))
            and np.all(np.isfinite(self.velocity))
            and np.all(np.isfinite(self.acceleration))
        )


@dataclass(frozen=True)
class GeometricGains:
    """What :meth:`GeometricController.initialize` computed."""

    order: str  # "cubic" or "quintic"
    method: str  # "cubic", "quintic", "quintic-least-norm" or "quintic-tangential-cubic"
    s0: float  # initial approach coordinate (m)
    gains: np.ndarray  # (n_terms, 3): K_n in the controller's coordinates (rows n = 3, 4, 5)
    condition2_holds: bool
    condition2_margin: float  # m (see module docstring)
    initial_velocity_residual: (
        float  # |unmatched initial velocity| after a least-norm solve (coordinate units/s)
    )
    coordinates: str  # "cartesian" or "spherical"
    tangential_swing: float = 0.0  # m the quintic's tangential path would stray from the cubic's

    def named(self) -> dict[str, float]:
        axes = (
            ("x", "y", "z") if self.coordinates == "cartesian" else ("rho", "azimuth", "elevation")
        )
        return {
            f"kappa_{axis}_{n}": float(self.gains[i, j])
            for i, n in enumerate(range(3, 3 + len(self.gains)))
            for j, axis in enumerate(axes)
        }


# ----------------------------------------------------------------------------------------------
# charts


class _SphericalChart:
    """(rho - R, azimuth, elevation) about a centre, with analytic first and second derivatives."""

    def __init__(self, sphere: SphereSurface) -> None:
        self.c = sphere.centre
        self.R = sphere.radius

    def to_coords(self, p, v, a):
        d = np.asarray(p, dtype=float) - self.c
        dx, dy, dz = d
        vx, vy, vz = v
        ax, ay, az_ = a
        rho = math.sqrt(dx * dx + dy * dy + dz * dz)
        h = math.hypot(dx, dy)
        if rho < 1e-12 or h < 1e-9:
            raise GeometricControllerError(
                "the object is on the spherical chart's polar axis (or at its centre)"
            )
        rho_d = (dx * vx + dy * vy + dz * vz) / rho
        rho_dd = (vx * vx + vy * vy + vz * vz + dx * ax + dy * ay + dz * az_ - rho_d * rho_d) / rho
        azim = math.atan2(dy, dx)
        h_d = (dx * vx + dy * vy) / h
        azim_d = (dx * vy - dy * vx) / (h * h)
        azim_dd = (dx * ay - dy * ax) / (h * h) - 2.0 * azim_d * h_d / h
        h_dd = (vx * vx + vy * vy + dx * ax + dy * ay - h_d * h_d) / h
        elev = math.atan2(dz, h)
        elev_d = (h * vz - dz * h_d) / (rho * rho)
        elev_dd = (h * az_ - dz * h_dd) / (rho * rho) - 2.0 * elev_d * rho_d / rho
        return (
            np.array([rho - self.R, azim, elev]),
            np.array([rho_d, azim_d, elev_d]),
            np.array([rho_dd, azim_dd, elev_dd]),
        )

    def from_coords(self, x, xd, xdd):
        rho, azim, elev = x[0] + self.R, x[1], x[2]
        rd, ad, ed = xd
        rdd, add, edd = xdd
        ca, sa, ce, se = math.cos(azim), math.sin(azim), math.cos(elev), math.sin(elev)
        u = np.array([ce * ca, ce * sa, se])
        u_a = np.array([-ce * sa, ce * ca, 0.0])
        u_e = np.array([-se * ca, -se * sa, ce])
        u_aa = np.array([-ce * ca, -ce * sa, 0.0])
        u_ae = np.array([se * sa, -se * ca, 0.0])
        u_ee = np.array([-ce * ca, -ce * sa, -se])
        u_dot = u_a * ad + u_e * ed
        u_ddot = u_a * add + u_e * edd + u_aa * ad * ad + 2.0 * u_ae * ad * ed + u_ee * ed * ed
        return (self.c + rho * u, rd * u + rho * u_dot, rdd * u + 2.0 * rd * u_dot + rho * u_ddot)

    def wrap(self, delta: np.ndarray) -> np.ndarray:
        """Coordinate differences with the angles wrapped to (-pi, pi]."""
        out = np.array(delta, dtype=float)
        out[1:] = np.arctan2(np.sin(out[1:]), np.cos(out[1:]))
        return out


# ----------------------------------------------------------------------------------------------
# controller


def time_to_contact(s: float, s_dot: float, s_ddot: float) -> float | None:
    """Smallest t > 0 with s + s_dot t + s_ddot t^2 / 2 = 0, or None."""
    if abs(s_ddot) < 1e-12:
        return -s / s_dot if s_dot < 0 else None
    disc = s_dot * s_dot - 2.0 * s_ddot * s
    if disc < 0:
        return None
    root = math.sqrt(disc)
    roots = [t for t in ((-s_dot - root) / s_ddot, (-s_dot + root) / s_ddot) if t > 0]
    return min(roots) if roots else None


class GeometricController:
    """Desired hand state from the object's state.

    Call :meth:`initialize` once at t0, then :meth:`desired`.
    """

    def __init__(
        self,
        surface: GraspSurface,
        order: str = "quintic",
        min_approach_speed: float = 0.2,
        max_tangential_swing: float | None = None,
    ) -> None:
        """``max_tangential_swing`` (m, None: off).

        See "Tangential swing" in the module docstring.
        """
        if order not in ("cubic", "quintic"):
            raise GeometricControllerError(f"order must be 'cubic' or 'quintic', got {order!r}")
        if not (math.isfinite(min_approach_speed) and min_approach_speed >= 0):
            raise GeometricControllerError(
                "min_approach_speed must be a finite non-negative number"
            )
        if max_tangential_swing is not None and not (
            math.isfinite(max_tangential_swing) and max_tangential_swing >= 0
        ):
            raise GeometricControllerError(
                "max_tangential_swing must be None or a finite non-negative number (m)"
            )
        self.surface = surface
        self.order = order
        self.min_approach_speed = min_approach_speed
        self.max_tangential_swing = max_tangential_swing
        self.chart = _SphericalChart(surface) if isinstance(surface, SphereSurface) else None
        self._G: np.ndarray | None = None  # (n_terms, 3) scaled gains G_n = K_n s0^n
        self._s0 = 0.0
        self.gains: GeometricGains | None = None

    # -------------------------------------------------------------- coordinates
    def _coords(self, state: KinematicState):
        if self.chart is None:
            return state.position, state.velocity, state.acceleration
        return self.chart.to_coords(state.position, state.velocity, state.acceleration)

    def _approach(
        self, state: KinematicState, surface: SurfaceState
    ) -> tuple[float, float, float]:
        return self.surface.approach(state.position, state.velocity, state.acceleration, surface)

    # -------------------------------------------------------------- gains
    def initialize(
        self, obj: KinematicState, robot: KinematicState, surface: SurfaceState = RESTING
    ) -> GeometricGains:
        """Compute the gains from the initial object and robot states.

        ``surface``: the grasp surface's own state at t0 (:class:`SurfaceState`; at rest where its
        spec puts it by default). Raises InvalidInitialState.
        """
        for name, st in (("object", obj), ("robot", robot)):
            if not st.finite():
                raise InvalidInitialState(f"the initial {name} state has NaN or inf values")
        s0, sd0, sdd0 = self._approach(obj, surface)
        if not s0 > 1e-9:
            raise InvalidInitialState(
                f"the object starts on or behind the grasp surface {self.surface.spec()} (s0 ="
                f" {s0:.6g} m); it must start on the side the surface normal points to"
            )
        xb, xbd, xbdd = self._coords(obj)
        xr, xrd, xrdd = self._coords(robot)
        delta = xr - xb
        if self.chart is not None:
            delta = self.chart.wrap(delta)
        rhs = np.vstack((delta, xrd - xbd, xrdd - xbdd))  # (3, 3): rows pos/vel/acc, cols coords
        residual = 0.0
        if self.order == "cubic":
            G = rhs[:1].copy()  # K_3 s0^3 = x_r0 - x_b0
            method = "cubic"
        else:
            w, a = sd0 / s0, sdd0 / s0
            B = np.array(
                [
                    [1.0, 1.0, 1.0],
                    [3 * w, 4 * w, 5 * w],
                    [6 * w * w + 3 * a, 12 * w * w + 4 * a, 20 * w * w + 5 * a],
                ]
            )
            t_c = time_to_contact(s0, sd0, sdd0)
            # dimensionless approach speed: 1 for an object coasting onto the surface, 0 when
            # released from rest, negative when it starts moving away (then the quintic's gains
            # blow up)
            speed = -w * t_c if t_c is not None else -w
            if speed >= self.min_approach_speed:
                G = np.linalg.solve(B, rhs)
                method = "quintic"
            else:
                reduced = B[[0, 2]]
                G = np.linalg.pinv(reduced) @ rhs[[0, 2]]
                residual = float(np.linalg.norm(B[1] @ G - rhs[1]))
                method = "quintic-least-norm"
        if not np.all(np.isfinite(G)):
            raise InvalidInitialState("the gains are not finite for these initial states")
        swing = 0.0
        if method == "quintic":
            normal_part, metric = self._tangential_split(xb)
            swing = _tangential_swing(G, normal_part, metric)
            if self.max_tangential_swing is not None and swing > self.max_tangential_swing:
                G = G @ normal_part  # keep the normal row's quintic terms
                G[0] += delta - delta @ normal_part  # the cubic's tangential offset
                method = "quintic-tangential-cubic"
        self._G, self._s0 = G, s0
        normal_gains = G @ self.surface.normal if self.chart is None else G[:, 0]
        holds, margin = _condition2(normal_gains, s0)
        self.gains = GeometricGains(
            self.order,
            method,
            s0,
            G / np.array([s0**n for n in range(3, 3 + len(G))])[:, None],
            holds,
            margin,
            residual,
            "cartesian" if self.chart is None else "spherical",
            swing,
        )
        return self.gains

    def _tangential_split(self, xb: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Return normal projection and metric of the surface coordinates.

        (N, W): N (3x3) projects a row of coordinate offsets onto its normal part (row @ N); W (3,)
        turns tangential coordinate offsets into metres (1 for Cartesian; rho, rho cos(elevation)
        for angles).
        """
        if self.chart is None:
            n = self.surface.normal
            return np.outer(n, n), np.ones(3)
        rho = xb[0] + self.surface.radius
        return np.diag([1.0, 0.0, 0.0]), np.array([0.0, rho * math.cos(xb[2]), rho])

    # -------------------------------------------------------------- evaluation
    def desired(
        self, obj: KinematicState, dt: float | None = None, surface: SurfaceState = RESTING
    ) -> KinematicState:
        """Desired hand state for the object's and the surface's current states (chain rule).

        A memoryless map of the object's state and the grasp surface's (``surface``: where the
        controller has moved it; at rest by default), through s. ``dt`` is accepted for the
        :class:`~geograsp_controller.catch_controller.CatchController` role and not used.
        """
        if self._G is None:
            raise GeometricControllerError("initialize() must be called before desired()")
        if not obj.finite():
            raise GeometricControllerError("the object state has NaN or inf values")
        s, sd, sdd = self._approach(obj, surface)
        x, xd, xdd = self._coords(obj)
        sig, sigd, sigdd = s / self._s0, sd / self._s0, sdd / self._s0
        off = np.zeros(3)
        offd = np.zeros(3)
        offdd = np.zeros(3)
        for i, G in enumerate(self._G):
            n = 3 + i
            p0, p1, p2 = sig**n, n * sig ** (n - 1), n * (n - 1) * sig ** (n - 2)
            off += G * p0
            offd += G * (p1 * sigd)
            offdd += G * (p2 * sigd * sigd + p1 * sigdd)
        if self.chart is None:
            return KinematicState(x + off, xd + offd, xdd + offdd)
        return KinematicState(*self.chart.from_coords(x + off, xd + offd, xdd + offdd))


def _tangential_swing(
    G: np.ndarray, normal_part: np.ndarray, metric: np.ndarray, samples: int = 41
) -> float:
    """How far (m) the tangential offset path strays from the cubic's straight path.

    How far (m) the tangential offset path sum_n G_n^t sigma^n, sigma in [0, 1], strays from the
    cubic's straight path in, D^t sigma^3 (D^t = sum_n G_n^t, the initial tangential offset): the
    largest distance between the two. It also catches an offset that keeps its length but turns
    across the object's line.
    """
    tangential = (G - G @ normal_part) * metric
    sigma = np.linspace(0.0, 1.0, samples)
    powers = sigma[:, None] ** np.arange(3, 3 + len(G))[None, :]  # (samples, n_terms)
    straight = sigma[:, None] ** 3 * tangential.sum(axis=0)[None, :]
    return float(np.max(np.linalg.norm(powers @ tangential - straight, axis=1)))


def _condition2(k_scaled: np.ndarray, s0: float) -> tuple[bool, float]:
    """Condition 2 on sigma in (0, 1] for the normal offset sum_n G_n sigma^n (G_n = k_n s0^n).

    Holds iff q(sigma) = G_3 + G_4 sigma + G_5 sigma^2 < 0 on (0, 1]; margin = -max q on [0, 1]
    (m).
    """
    coeffs = list(k_scaled) + [0.0] * (3 - len(k_scaled))
    g3, g4, g5 = coeffs
    candidates = [0.0, 1.0]
    if abs(g5) > 1e-15:
        vertex = -g4 / (2 * g5)
        if 0.0 < vertex < 1.0:
            candidates.append(vertex)
    worst = max(g3 + g4 * x + g5 * x * x for x in candidates)
    return worst < 0.0, -worst


class PlaneCubicStep:
    """The geometric cubic (2.19, 2.23) on a plane in plain floats: the per-cycle hot path.

    Construct from an initialized cubic :class:`GeometricController`; :meth:`step` takes and
    returns 3-sequences of floats (position, velocity, acceleration).
    """

    __slots__ = ("nx", "ny", "nz", "offset", "kx", "ky", "kz")

    def __init__(self, controller: GeometricController) -> None:
        if controller.order != "cubic" or controller.chart is not None or controller.gains is None:
            raise GeometricControllerError(
                "PlaneCubicStep needs an initialized cubic controller on a plane"
            )
        n = controller.surface.normal
        self.nx, self.ny, self.nz = float(n[0]), float(n[1]), float(n[2])
        self.offset = float(controller.surface.offset)
        self.kx, self.ky, self.kz = (float(v) for v in controller.gains.gains[0])

    def step(self, b, bd, bdd):
        nx, ny, nz = self.nx, self.ny, self.nz
        s = nx * b[0] + ny * b[1] + nz * b[2] - self.offset
        sd = nx * bd[0] + ny * bd[1] + nz * bd[2]
        sdd = nx * bdd[0] + ny * bdd[1] + nz * bdd[2]
        s2 = s * s
        c0, c1, c2 = s2 * s, 3.0 * s2 * sd, 6.0 * s * sd * sd + 3.0 * s2 * sdd
        kx, ky, kz = self.kx, self.ky, self.kz
        return (
            (b[0] + kx * c0, b[1] + ky * c0, b[2] + kz * c0),
            (bd[0] + kx * c1, bd[1] + ky * c1, bd[2] + kz * c1),
            (bdd[0] + kx * c2, bdd[1] + ky * c2, bdd[2] + kz * c2),
        )


def orientation_cubic(angles_b0, angles_r0, s0: float) -> np.ndarray:
    """Gains of the Euler-angle matching (2.32).

    Gains kappa_i,3 = (r_i0 - b_i0) / s0^3 of the Euler-angle matching (2.32), angle differences
    wrapped.
    """
    delta = np.asarray(angles_r0, dtype=float) - np.asarray(angles_b0, dtype=float)
    delta = np.arctan2(np.sin(delta), np.cos(delta))
    if not s0 > 0:
        raise InvalidInitialState("orientation matching needs s0 > 0")
    return delta / s0**3


def orientation_desired(
    kappa: np.ndarray, angles, rates, accelerations, s: float, sd: float, sdd: float
):
    """Euler-angle matching (2.32)-(2.35) and its first and second time derivatives.

    (2.32)-(2.35): r_i = b_i + kappa_i s^3 and its first and second time derivatives (rad, rad/s,
    rad/s^2).
    """
    angles, rates, accelerations = (
        np.asarray(v, dtype=float) for v in (angles, rates, accelerations)
    )
    return (
        angles + kappa * s**3,
        rates + 3.0 * kappa * s * s * sd,
        accelerations + kappa * (6.0 * s * sd * sd + 3.0 * s * s * sdd),
    )
