"""Scripted object motions of the scenarios.

The thesis moved the ball on a stick by hand; thesis 2.6 used a parabola and sinusoids. Each motion
gives position (m), velocity (m/s) and acceleration (m/s^2) in the base frame at time t (s since
the run started), and ``end_time`` after which the script lets go and the object moves under
physics (or stays held by the hand).

The scenario's ``object.motion`` mapping selects one (its keys are checked by the scenario
schema, :mod:`geograsp_core.scenario_schema`):

- ``parabola``: ``start``, ``velocity``, ``acceleration`` (default [0, 0, -9.81]), ``end_time``.
- ``sinusoid``: ``start``, ``velocity`` (drift), ``amplitude`` (3-vector), ``frequency`` (Hz),
  ``phase`` (rad, default 0), ``end_time``. p = start + velocity t + amplitude sin(2 pi f t +
  phase).
- ``conveyor``: ``start``, ``velocity`` (constant), ``end_time``.
- ``drop``: ``start``, ``release_time`` (s): held still, then released to fall under gravity.
- ``handover``: ``start``, ``end``, ``duration`` (s), ``start_time`` (s, default 0),
  ``tremor_amplitude`` (3-vector, m, default 0), ``tremor_frequency`` (Hz, default 10),
  ``tremor_phase`` (3-vector, rad): a human hand bringing the object from start to end along a
  minimum-jerk profile (Flash and Hogan 1985: p = start + (end - start)(10 u^3 - 15 u^4 + 6 u^5), u
  = (t - start_time) / duration), holding at the ends, plus a sinusoidal physiological tremor (8-12
  Hz, about a millimetre).
- ``waypoints``: ``points`` (a list of positions), ``speed`` (m/s), ``end_speed`` (m/s, default
  ``speed``: the speed changes linearly with the distance travelled), ``corner_radius`` (m:
  each corner an arc tangent to both lines, a sharper or shorter one the largest that fits),
  ``start_time`` (s waiting at the first point), ``end_time``: along the path, then still at its
  last point (a walk on a table, a conveyor's chord).
- ``circle``: ``centre``, ``radius``, ``speed`` (m/s, the sign the way round), ``normal`` (default
  vertical), ``start_angle`` (rad), ``start_time``, ``end_time``.
- ``csv``: ``file`` (relative to the scenario file), columns ``t,x,y,z`` and optionally
  ``vx,vy,vz,ax,ay,az``; missing derivatives are estimated by central differences. Times outside
  the file clamp to its first/last row; ``end_time`` defaults to the last row's time. Columns
  ``qx,qy,qz,qw`` (a unit quaternion per row, the object frame in the base frame) make the replay
  turn: rotations are interpolated by slerp, the angular velocity is each interval's.

Every motion also gives the object's rotation (3x3, object frame in the base frame), angular
velocity (rad/s) and angular acceleration (rad/s^2, base frame): the identity and zeros unless the
motion turns. ``turning`` (a mapping, with any kind but ``csv``) adds a rotation at a constant
rate: ``rotation`` (rotation vector at t = 0, rad, default 0), ``angular_velocity`` (rad/s, base
frame), ``start_time`` (s, default 0) and ``duration`` (s, default forever): R(t) = Exp(omega u)
R0, with u the time spent turning, clamped to [0, duration].
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import rotations
from .errors import ScenarioError
from .scenario_schema import validate_motion
from .transforms import matrix_to_quaternion, quaternion_to_matrix
from .trajectory_csv import (
    TrajectoryFileError,
    finite_difference,
    read_trajectory_csv,
    read_trajectory_quaternions,
)

GRAVITY = np.array([0.0, 0.0, -9.81])


@dataclass(frozen=True)
class MotionState:
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    rotation: np.ndarray = field(default_factory=lambda: np.eye(3))
    angular_velocity: np.ndarray = field(default_factory=lambda: np.zeros(3))
    angular_acceleration: np.ndarray = field(default_factory=lambda: np.zeros(3))

    @property
    def quaternion(self) -> tuple[float, float, float, float]:
        """Return the rotation as a unit quaternion: x, y, z, w."""
        return matrix_to_quaternion(self.rotation)


class Motion(ABC):
    """A scripted trajectory; the script ends (the stick lets go) at ``end_time``."""

    end_time: float = math.inf

    @abstractmethod
    def state(self, t: float) -> MotionState:
        """Position, velocity and acceleration at t (s)."""


@dataclass(frozen=True)
class Polynomial2Motion(Motion):
    """p = start + velocity t + acceleration t^2 / 2.

    Parabola, conveyor with zero acceleration.
    """

    start: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    end_time: float = math.inf

    def state(self, t: float) -> MotionState:
        return MotionState(
            self.start + self.velocity * t + 0.5 * self.acceleration * t * t,
            self.velocity + self.acceleration * t,
            self.acceleration.copy(),
        )


@dataclass(frozen=True)
class SinusoidMotion(Motion):
    start: np.ndarray
    velocity: np.ndarray
    amplitude: np.ndarray
    frequency: float
    phase: float = 0.0
    end_time: float = math.inf

    def state(self, t: float) -> MotionState:
        w = 2.0 * math.pi * self.frequency
        arg = w * t + self.phase
        return MotionState(
            self.start + self.velocity * t + self.amplitude * math.sin(arg),
            self.velocity + self.amplitude * w * math.cos(arg),
            -self.amplitude * w * w * math.sin(arg),
        )


@dataclass(frozen=True)
class DropMotion(Motion):
    """Held at ``start`` until ``release_time``; the script ends there and physics takes over."""

    start: np.ndarray
    release_time: float

    @property
    def end_time(self) -> float:  # type: ignore[override]
        return self.release_time

    def state(self, t: float) -> MotionState:
        if t <= self.release_time:
            return MotionState(self.start.copy(), np.zeros(3), np.zeros(3))
        dt = t - self.release_time
        return MotionState(self.start + 0.5 * GRAVITY * dt * dt, GRAVITY * dt, GRAVITY.copy())


@dataclass(frozen=True)
class HandoverMotion(Motion):
    """Minimum-jerk reach from ``start`` to ``end`` plus tremor (see the module docstring)."""

    start: np.ndarray
    end: np.ndarray
    duration: float
    start_time: float = 0.0
    tremor_amplitude: np.ndarray = field(default_factory=lambda: np.zeros(3))
    tremor_frequency: float = 10.0
    tremor_phase: np.ndarray = field(default_factory=lambda: np.zeros(3))
    end_time: float = math.inf

    def state(self, t: float) -> MotionState:
        u = min(max((t - self.start_time) / self.duration, 0.0), 1.0)
        moving = 0.0 < (t - self.start_time) < self.duration
        delta = self.end - self.start
        shape = u**3 * (10.0 - 15.0 * u + 6.0 * u * u)
        dshape = 30.0 * u * u * (1.0 - u) ** 2 / self.duration if moving else 0.0
        ddshape = 60.0 * u * (1.0 - u) * (1.0 - 2.0 * u) / self.duration**2 if moving else 0.0
        w = 2.0 * math.pi * self.tremor_frequency
        arg = w * t + self.tremor_phase
        return MotionState(
            self.start + delta * shape + self.tremor_amplitude * np.sin(arg),
            delta * dshape + self.tremor_amplitude * w * np.cos(arg),
            delta * ddshape - self.tremor_amplitude * w * w * np.sin(arg),
        )


@dataclass(frozen=True)
class TableMotion(Motion):
    """Linear interpolation of a recorded trajectory (CSV replay), slerp of its rotations."""

    t: np.ndarray
    p: np.ndarray
    v: np.ndarray
    a: np.ndarray
    end_time: float = math.inf
    q: np.ndarray | None = None  # (n, 4) unit quaternions x, y, z, w, or None: no rotation

    def __post_init__(self) -> None:
        if self.q is None:
            return
        # each row's rotation and each interval's rotation vector (base frame), once
        R = np.array([quaternion_to_matrix(*q) for q in self.q])
        steps = np.array([rotations.log(b @ a.T) for a, b in zip(R, R[1:])])
        object.__setattr__(self, "_rotations", R)
        object.__setattr__(self, "_steps", steps)

    def state(self, t: float) -> MotionState:
        def interp(values: np.ndarray) -> np.ndarray:
            return np.array([np.interp(t, self.t, values[:, k]) for k in range(3)])

        state = MotionState(interp(self.p), interp(self.v), interp(self.a))
        if self.q is None:
            return state
        k = int(np.clip(np.searchsorted(self.t, t, side="right") - 1, 0, len(self.t) - 2))
        step = self._steps[k]
        span = self.t[k + 1] - self.t[k]
        u = min(max((t - self.t[k]) / span, 0.0), 1.0)
        inside = self.t[0] <= t <= self.t[-1]
        return MotionState(
            state.position,
            state.velocity,
            state.acceleration,
            rotations.exp(step * u) @ self._rotations[k],
            step / span if inside else np.zeros(3),
            np.zeros(3),
        )


@dataclass(frozen=True)
class Turning:
    """A rotation at a constant rate: R(t) = Exp(omega u) R0, u in [0, duration] spent turning."""

    rotation0: np.ndarray  # (3, 3)
    angular_velocity: np.ndarray  # (3,) rad/s, base frame
    start_time: float = 0.0
    duration: float = math.inf

    def at(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Return (rotation, angular velocity) at t (s)."""
        u = min(max(t - self.start_time, 0.0), self.duration)
        turning = self.start_time < t < self.start_time + self.duration
        return (
            rotations.exp(self.angular_velocity * u) @ self.rotation0,
            self.angular_velocity.copy() if turning else np.zeros(3),
        )


@dataclass(frozen=True)
class TurningMotion(Motion):
    """A motion whose object also turns (:class:`Turning`)."""

    translation: Motion
    turning: Turning

    @property
    def end_time(self) -> float:  # type: ignore[override]
        return self.translation.end_time

    def state(self, t: float) -> MotionState:
        s = self.translation.state(t)
        rotation, angular_velocity = self.turning.at(t)
        return MotionState(
            s.position, s.velocity, s.acceleration, rotation, angular_velocity, np.zeros(3)
        )


@dataclass(frozen=True)
class _Piece:
    """One piece of a path: a straight line (``radius`` 0) or a circular arc.

    It runs from arc length ``start`` (m) on, ``length`` long. A line runs from ``origin`` along
    the unit ``direction``; an arc about ``origin`` (its centre) of ``radius``, from the unit
    vector ``direction`` (centre to its first point) turning towards the unit ``towards`` (the
    direction of motion there).
    """

    start: float
    length: float
    origin: np.ndarray
    direction: np.ndarray
    towards: np.ndarray
    radius: float = 0.0

    def at(self, s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return the point, unit tangent and curvature vector (1/m) at arc length s into it."""
        if self.radius == 0.0:
            return self.origin + s * self.direction, self.direction, np.zeros(3)
        phi = s / self.radius
        c, sn = math.cos(phi), math.sin(phi)
        radial = c * self.direction + sn * self.towards
        tangent = -sn * self.direction + c * self.towards
        return self.origin + self.radius * radial, tangent, -radial / self.radius


def _path_pieces(points: np.ndarray, corner_radius: float, where: str) -> list[_Piece]:
    """Return the lines and corner arcs of the polyline ``points`` with corners rounded.

    Each corner is an arc of ``corner_radius`` tangent to both of its lines (a sharper corner, or
    one whose lines are too short for it, takes the largest radius that fits).
    """
    pieces: list[_Piece] = []
    segments = np.diff(points, axis=0)
    lengths = np.linalg.norm(segments, axis=1)
    if np.any(lengths < 1e-9):
        raise ScenarioError(f"{where}: two consecutive points are the same")
    units = segments / lengths[:, None]
    cut = np.zeros(len(points))  # how far before and after each corner its arc takes the lines
    arcs = {}
    for k in range(1, len(points) - 1):
        u1, u2 = units[k - 1], units[k]
        turn = math.acos(max(-1.0, min(1.0, float(u1 @ u2))))
        if turn < 1e-9:
            continue
        if turn > math.pi - 1e-6:
            raise ScenarioError(f"{where}: the path turns back on itself at point {k}")
        fit = 0.5 * min(lengths[k - 1], lengths[k])
        tangent = min(corner_radius * math.tan(0.5 * turn), fit)
        radius = tangent / math.tan(0.5 * turn)
        cut[k] = tangent
        arcs[k] = (u1, u2, turn, radius)
    s = 0.0
    for k in range(len(points) - 1):
        begin = points[k] + units[k] * cut[k]
        length = lengths[k] - cut[k] - cut[k + 1]
        if length > 1e-12:
            pieces.append(_Piece(s, length, begin, units[k], units[k]))
            s += length
        if k + 1 in arcs:
            u1, u2, turn, radius = arcs[k + 1]
            first = points[k + 1] - u1 * cut[k + 1]
            inward = u2 - u1 * float(u1 @ u2)
            inward = inward / np.linalg.norm(inward)  # from the first point towards the centre
            centre = first + radius * inward
            pieces.append(_Piece(s, radius * turn, centre, -inward, u1, radius))
            s += radius * turn
    return pieces


@dataclass(frozen=True)
class PathMotion(Motion):
    """Along a path of lines and rounded corners (``waypoints``), at a speed that may change.

    The object waits at the first point until ``start_time``, then moves along the path at
    ``speed`` m/s, changing linearly with the distance travelled to ``end_speed`` at the end (a
    conveyor slowing down), and waits at the last point. Velocity is continuous (rounded corners);
    the acceleration is the corners' centripetal v^2 / r plus the speed's change.
    """

    pieces: tuple[_Piece, ...]
    speed: float
    end_speed: float
    start_time: float = 0.0
    end_time: float = math.inf

    @property
    def length(self) -> float:
        last = self.pieces[-1]
        return last.start + last.length

    def _travelled(self, t: float) -> tuple[float, float, float]:
        """Return (arc length m, speed m/s, its rate m/s^2) at time t."""
        u = max(t - self.start_time, 0.0)
        a, length = self.speed, self.length
        b = (self.end_speed - self.speed) / length  # dv/ds
        if abs(b) < 1e-12:
            s = a * u
        else:
            s = a / b * math.expm1(b * u)  # ds/dt = a + b s
        if u <= 0.0 or s >= length:
            return min(s, length), 0.0, 0.0
        v = a + b * s
        return s, v, b * v

    def duration(self) -> float:
        """Return the time (s) from the start to the path's end."""
        a, b = self.speed, (self.end_speed - self.speed) / self.length
        if abs(b) < 1e-12:
            return self.length / a
        return math.log1p(b * self.length / a) / b

    def state(self, t: float) -> MotionState:
        s, v, vd = self._travelled(t)
        index = max(k for k, piece in enumerate(self.pieces) if piece.start <= s or k == 0)
        piece = self.pieces[index]
        point, tangent, curvature = piece.at(min(s - piece.start, piece.length))
        return MotionState(point, v * tangent, vd * tangent + v * v * curvature)


@dataclass(frozen=True)
class CircleMotion(Motion):
    """Round a circle at a constant speed.

    ``centre``, ``radius``, ``speed`` (m/s; its sign is the way round the unit ``normal``), from
    ``start_angle`` (rad, from the circle's x axis: the base x projected onto its plane, or y if
    the normal is along x), after waiting at the start until ``start_time``.
    """

    centre: np.ndarray
    radius: float
    speed: float
    normal: np.ndarray
    start_angle: float = 0.0
    start_time: float = 0.0
    end_time: float = math.inf

    def _axes(self) -> tuple[np.ndarray, np.ndarray]:
        n = self.normal
        x = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        x = x - (x @ n) * n
        x = x / np.linalg.norm(x)
        return x, np.cross(n, x)

    def state(self, t: float) -> MotionState:
        x, y = self._axes()
        moving = t > self.start_time
        w = self.speed / self.radius
        phi = self.start_angle + w * max(t - self.start_time, 0.0)
        radial = math.cos(phi) * x + math.sin(phi) * y
        tangent = -math.sin(phi) * x + math.cos(phi) * y
        if not moving:
            return MotionState(self.centre + self.radius * radial, np.zeros(3), np.zeros(3))
        return MotionState(
            self.centre + self.radius * radial,
            self.speed * tangent,
            -self.speed * w * radial,
        )


def motion_from_config(cfg: dict, base_dir: Path, where: str = "object.motion") -> Motion:
    """Build the scripted motion of a scenario's ``object.motion`` mapping.

    Checked against the scenario schema (:func:`~geograsp_core.scenario_schema.validate_motion`).
    Raises ScenarioError.
    """
    return motion_of(validate_motion(cfg, where), base_dir, where)


def motion_of(model, base_dir: Path, where: str = "object.motion") -> Motion:
    """Build the scripted motion of a validated ``object.motion`` (a schema model).

    Raises ScenarioError for what the schema cannot see: a CSV file that is missing or malformed
    (naming its row), a path with a repeated point or a reversal, a circle's zero normal.
    """
    motion = _plain_motion(model, base_dir, where)
    turning = getattr(model, "turning", None)
    if turning is None:
        return motion
    return TurningMotion(
        motion,
        Turning(
            rotations.exp(np.array(turning.rotation)),
            np.array(turning.angular_velocity),
            turning.start_time,
            math.inf if turning.duration is None else turning.duration,
        ),
    )


def _plain_motion(m, base_dir: Path, where: str) -> Motion:
    """Return the translation (and a CSV's rotations) of a validated motion model."""

    def vec(values) -> np.ndarray:
        return np.array(values, dtype=float)

    end_time = math.inf if getattr(m, "end_time", None) is None else m.end_time
    if m.kind == "parabola":
        return Polynomial2Motion(vec(m.start), vec(m.velocity), vec(m.acceleration), end_time)
    if m.kind == "conveyor":
        return Polynomial2Motion(vec(m.start), vec(m.velocity), np.zeros(3), end_time)
    if m.kind == "sinusoid":
        return SinusoidMotion(
            vec(m.start), vec(m.velocity), vec(m.amplitude), m.frequency, m.phase, end_time
        )
    if m.kind == "drop":
        return DropMotion(vec(m.start), m.release_time)
    if m.kind == "handover":
        return HandoverMotion(
            vec(m.start),
            vec(m.end),
            m.duration,
            m.start_time,
            vec(m.tremor_amplitude),
            m.tremor_frequency,
            vec(m.tremor_phase),
            end_time,
        )
    if m.kind == "waypoints":
        pieces = tuple(_path_pieces(vec(m.points), m.corner_radius, where))
        return PathMotion(
            pieces,
            m.speed,
            m.speed if m.end_speed is None else m.end_speed,
            m.start_time,
            end_time,
        )
    if m.kind == "circle":
        normal = vec(m.normal)
        norm = float(np.linalg.norm(normal))
        if norm < 1e-12:
            raise ScenarioError(f"{where}: the circle's normal is zero")
        return CircleMotion(
            vec(m.centre), m.radius, m.speed, normal / norm, m.start_angle, m.start_time, end_time
        )
    path = (base_dir / m.file).resolve()  # csv
    try:
        t, p, v, a = read_trajectory_csv(path)
        q = read_trajectory_quaternions(path)
    except TrajectoryFileError as exc:
        raise ScenarioError(f"{where}: {exc}") from exc
    v = finite_difference(t, p) if v is None else v
    a = finite_difference(t, v) if a is None else a
    return TableMotion(t, p, v, a, min(end_time, float(t[-1])), q)
