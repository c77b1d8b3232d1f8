"""The fingertip IR sensors' sampling without ROS.

Voltages from the true geometry at the sample rate of simulated time, delivered after the modelled
sample age, and the ball localized from the newest of them.

The node (:mod:`ir_proximity.ir_node`) and the in-process trial feed an :class:`IrSampler` the
simulator's exact state at every physics step (:meth:`IrSampler.observe`) and take, at each
lockstep step, what has been delivered (:meth:`IrSampler.release`): the readings, and a
:class:`IrFix` of the ball's centre from the newest reading when the readings determine it.

- Each sensor's axis is cast against the object (its shape from the scenario) to give distance and
  incidence, turned into a voltage by the physical sensor model
  (:mod:`ir_proximity.sensor_physics`) with noise drawn from (seed, "ir_proximity", step).
- Voltages are narrowed to float32 exactly as ``grasp_msgs/IrSample.voltage`` holds them, so the
  localization sees the same numbers in the node and in-process.
- A reading is delivered ``latency`` s after it was taken (the IR sample age).

Units: m, rad, V; times integer ns.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from geograsp_core.arm_model import ArmModel
from geograsp_core.scenario import ObjectSpec
from geograsp_core.sim_clock import NS_PER_S, StepClock, StepNoise
from geograsp_core.transforms import quaternion_to_matrix

from . import ir_kernels
from .hand_localization import BallInHandLocalizer
from .localize import LocalizationError
from .model import IrModel, PhysicalIrModel
from .ray_geometry import MISS, ray_box, ray_cylinder, ray_sphere
from .sensor_physics import IrSensorModel, IrSensorParameters

NOISE_STREAM = "ir_proximity"
HEIGHT_SIGMA = (
    0.01  # m: how far the ball's height along the palm axis may be from the grasp point's
)


@dataclass(frozen=True)
class IrSamplingConfig:
    sample_rate: float = 1000.0  # Hz (thesis 4.1: 1 kHz)
    latency: float = 0.002  # s from a reading to its delivery (the IR sample age)
    noise_sigma: float = IrSensorParameters.noise_sigma  # V
    localize: bool = True  # localize a ball from the newest delivered reading

    def __post_init__(self) -> None:
        if not (math.isfinite(self.latency) and self.latency >= 0.0):
            raise ValueError(f"latency must be a finite time >= 0 s, got {self.latency!r}")


@dataclass(frozen=True)
class IrReading:
    stamp_ns: int
    voltage: np.ndarray  # (n_sensors,) float32, V
    in_range: tuple[bool, ...]
    flange: np.ndarray  # 4x4 pose of DH frame 7 when it was taken (the fix's base frame)


@dataclass(frozen=True)
class IrFix:
    """The ball's centre localized from one reading, in the base frame."""

    stamp_ns: int
    position: np.ndarray  # (3,) m
    covariance: np.ndarray  # (3, 3) m^2 (tight across the palm axis, 1 m along it)


def distance_to_object(
    origin, direction, obj: ObjectSpec, centre, rotation
) -> tuple[float, float]:
    """(distance m, incidence rad) along the sensor ray to the object's surface, or MISS."""
    if obj.shape == "ball":
        return ray_sphere(origin, direction, centre, obj.radius)
    if obj.shape == "box":
        return ray_box(origin, direction, centre, rotation, obj.size)
    if obj.shape == "cylinder":
        return ray_cylinder(origin, direction, centre, rotation, obj.radius, obj.length)
    return MISS


class IrSampler:
    def __init__(
        self,
        arm: ArmModel,
        obj: ObjectSpec,
        clock: StepClock,
        config: IrSamplingConfig,
        seed: int,
        model: IrModel | None = None,
    ) -> None:
        """``model``: the IR model the localization inverts (a calibrated one).

        Default the sensor's own law.
        """
        self.arm, self.obj, self.clock, self.config = arm, obj, clock, config
        self.sensors = arm.hand.ir_sensors
        self.transforms = [s.transform for s in self.sensors]
        self.physics = IrSensorModel(IrSensorParameters(noise_sigma=config.noise_sigma))
        p = self.physics.params
        self._law = np.array(
            [p.gain, p.lens_offset, p.near_field, p.angle_exponent, p.saturation, p.ambient]
        )
        self._limits = np.array([p.electrical_min, p.electrical_max, p.min_range, p.max_range])
        self._sensor_frames = np.ascontiguousarray(np.array(self.transforms, dtype=float))
        self._shape = ir_kernels.SHAPES[obj.shape]
        self._size = np.asarray(obj.size, dtype=float)
        self._identity = np.eye(3)
        self.sample_every = clock.steps_in(1.0 / config.sample_rate, "sample_rate")
        self.noise = StepNoise(seed, NOISE_STREAM)
        self._latency_ns = round(config.latency * NS_PER_S)
        self._pending: deque[tuple] = deque()  # (step, q, position, orientation) to read
        self.localizer = None
        if config.localize and obj.shape == "ball":
            self.localizer = BallInHandLocalizer(
                self.transforms,
                obj.radius,
                model or PhysicalIrModel(self.physics.params),
                noise_sigma=max(config.noise_sigma, 1e-4),
                albedo=obj.albedo,
                start=arm.hand.grasp_point[:3, 3],
            )
        self.fixes = 0
        self._last_centre: np.ndarray | None = None

    def observe(self, step: int, q: np.ndarray, position: np.ndarray, orientation) -> None:
        """Observe the simulator's state at ``step`` (called for every physics step, in order).

        Keeps the state of a step due for a reading; the reading itself is computed when it is
        released (its noise is drawn from the step, so when does not matter).
        """
        if step % self.sample_every:
            return
        self._pending.append((step, q, position, orientation))

    def _read(self, step: int, q, position, orientation) -> IrReading:
        """Return the reading of ``step``: the compiled :func:`~ir_proximity.ir_kernels.readings`.

        Rays, sensor law, and noise drawn from (seed, "ir_proximity", step).
        """
        obj = self.obj
        rotation = self._identity if obj.shape == "ball" else quaternion_to_matrix(*orientation)
        noise = self.noise.at(step).normal(0.0, self.config.noise_sigma, len(self.transforms))
        volts = np.empty(len(self.transforms))
        in_range = np.empty(len(self.transforms), dtype=np.bool_)
        flange = np.empty((4, 4))
        ir_kernels.readings(
            np.asarray(q, dtype=float),
            self.arm.dh_array,
            self._sensor_frames,
            self._shape,
            np.asarray(position, dtype=float),
            rotation,
            self._size,
            obj.radius,
            obj.length,
            obj.albedo,
            self._law,
            self._limits,
            noise,
            volts,
            in_range,
            flange,
        )
        return IrReading(
            self.clock.ns(step), volts.astype(np.float32), tuple(in_range.tolist()), flange
        )

    def release(
        self, now_ns: int, readings: bool = True
    ) -> tuple[list[IrReading], IrFix | None]:
        """Return the readings delivered by ``now_ns`` and the ball localized from the newest.

        The readings come oldest first; the fix is None when there is none, the object is not a
        ball, or the readings do not determine it. ``readings`` False: only the fix is wanted (the
        in-process trial, where nobody publishes the readings): only the newest reading is
        computed, and [] returned.
        """
        due = []
        pending = self._pending
        latency = self._latency_ns
        while pending and self.clock.ns(pending[0][0]) + latency <= now_ns:
            due.append(pending.popleft())
        if readings:
            out = [self._read(*state) for state in due]
            newest = out[-1] if out else None
        else:
            out = []
            newest = self._read(*due[-1]) if due and self.localizer is not None else None
        fix = self.localize(newest) if newest is not None and self.localizer is not None else None
        return out, fix

    def localize(self, reading: IrReading) -> IrFix | None:
        """Return the ball's centre from one reading (base frame), or None.

        The solve starts from the previous fix while fixes follow one another (the ball moves
        little in a few ms), else from the grasp point.
        """
        guess = (
            self._last_centre
            if self._last_centre is not None
            else self.arm.hand.grasp_point[:3, 3]
        )
        try:
            centre, cov = self.localizer.locate(
                [float(v) for v in reading.voltage], guess, height_sigma=HEIGHT_SIGMA
            )
        except LocalizationError:
            self._last_centre = None
            return None
        self._last_centre = centre
        flange = reading.flange
        R = flange[:3, :3]
        self.fixes += 1
        return IrFix(reading.stamp_ns, flange[:3, 3] + R @ centre, R @ cov @ R.T)
