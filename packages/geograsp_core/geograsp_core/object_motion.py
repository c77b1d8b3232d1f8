"""Scripted object motions of the scenarios.

The thesis moved the ball on a stick by hand; thesis 2.6 used a parabola and sinusoids. Each motion
gives position (m), velocity (m/s) and acceleration (m/s^2) in the base frame at time t (s since
the run started), and ``end_time`` after which the script lets go and the object moves under
physics (or stays held by the hand).

The scenario's ``object.motion`` mapping selects one:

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


def _vec3(cfg: dict, key: str, where: str, default=None) -> np.ndarray:
    value = cfg.get(key, default)
    if value is None:
        raise ScenarioError(f"{where}: missing '{key}' (three numbers)")
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ScenarioError(f"{where}: '{key}' must be three numbers, got {value!r}") from exc
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise ScenarioError(f"{where}: '{key}' must be three finite numbers, got {value!r}")
    return arr


def _scalar(cfg: dict, key: str, where: str, default=None, positive: bool = False) -> float:
    value = cfg.get(key, default)
    if value is None:
        raise ScenarioError(f"{where}: missing '{key}'")
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ScenarioError(f"{where}: '{key}' must be a finite number, got {value!r}")
    if positive and value <= 0:
        raise ScenarioError(f"{where}: '{key}' must be positive, got {value}")
    return float(value)


def _turning_from_config(cfg, where: str) -> Turning:
    if not isinstance(cfg, dict):
        raise ScenarioError(f"{where}: must be a mapping")
    duration = math.inf if cfg.get("duration") is None else _scalar(cfg, "duration", where)
    start_time = _scalar(cfg, "start_time", where, 0.0)
    if duration < 0 or start_time < 0:
        raise ScenarioError(f"{where}: 'start_time' and 'duration' must be >= 0")
    return Turning(
        rotations.exp(_vec3(cfg, "rotation", where, [0, 0, 0])),
        _vec3(cfg, "angular_velocity", where),
        start_time,
        duration,
    )


def motion_from_config(cfg: dict, base_dir: Path, where: str = "object.motion") -> Motion:
    """Build the scripted motion of a scenario's ``object.motion``.

    Raises ScenarioError.
    """
    if not isinstance(cfg, dict):
        raise ScenarioError(f"{where}: must be a mapping")
    if cfg.get("turning") is not None:
        if cfg.get("kind") == "csv":
            raise ScenarioError(f"{where}: a csv replay turns by its qx,qy,qz,qw columns")
        turning = _turning_from_config(cfg["turning"], f"{where}.turning")
        plain = {k: v for k, v in cfg.items() if k != "turning"}
        return TurningMotion(motion_from_config(plain, base_dir, where), turning)
    kind = cfg.get("kind")
    end_time = math.inf if cfg.get("end_time") is None else _scalar(cfg, "end_time", where)
    if kind == "parabola":
        return Polynomial2Motion(
            _vec3(cfg, "start", where),
            _vec3(cfg, "velocity", where),
            _vec3(cfg, "acceleration", where, GRAVITY.tolist()),
            end_time,
        )
    if kind == "conveyor":
        return Polynomial2Motion(
            _vec3(cfg, "start", where), _vec3(cfg, "velocity", where), np.zeros(3), end_time
        )
    if kind == "sinusoid":
        return SinusoidMotion(
            _vec3(cfg, "start", where),
            _vec3(cfg, "velocity", where, [0, 0, 0]),
            _vec3(cfg, "amplitude", where),
            _scalar(cfg, "frequency", where, positive=True),
            _scalar(cfg, "phase", where, 0.0),
            end_time,
        )
    if kind == "drop":
        release = _scalar(cfg, "release_time", where, 0.0)
        if release < 0:
            raise ScenarioError(f"{where}: 'release_time' must be >= 0, got {release}")
        return DropMotion(_vec3(cfg, "start", where), release)
    if kind == "handover":
        start_time = _scalar(cfg, "start_time", where, 0.0)
        if start_time < 0:
            raise ScenarioError(f"{where}: 'start_time' must be >= 0, got {start_time}")
        return HandoverMotion(
            _vec3(cfg, "start", where),
            _vec3(cfg, "end", where),
            _scalar(cfg, "duration", where, positive=True),
            start_time,
            _vec3(cfg, "tremor_amplitude", where, [0, 0, 0]),
            _scalar(cfg, "tremor_frequency", where, 10.0, positive=True),
            _vec3(cfg, "tremor_phase", where, [0, 0, 0]),
            end_time,
        )
    if kind == "csv":
        file = cfg.get("file")
        if not isinstance(file, str) or not file:
            raise ScenarioError(
                f"{where}: kind csv needs 'file' (path relative to the scenario file)"
            )
        path = (base_dir / file).resolve()
        try:
            t, p, v, a = read_trajectory_csv(path)
            q = read_trajectory_quaternions(path)
        except TrajectoryFileError as exc:
            raise ScenarioError(f"{where}: {exc}") from exc
        v = finite_difference(t, p) if v is None else v
        a = finite_difference(t, v) if a is None else a
        return TableMotion(t, p, v, a, min(end_time, float(t[-1])), q)
    raise ScenarioError(
        f"{where}: unknown kind {kind!r} (parabola, sinusoid, conveyor, drop, handover, csv)"
    )
