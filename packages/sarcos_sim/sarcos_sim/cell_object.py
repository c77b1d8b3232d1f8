"""The cell's object in PyBullet: its body, its scripted motion, and its true state.

The object follows its script kinematically (its pose and velocity set at every step) until
:meth:`CellObject.release` (the script ended, or the fingers took it); from there it is a free
rigid body, whose acceleration is the finite difference of its velocity over a step.

Units: SI; positions in the base frame; quaternions x, y, z, w.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from geograsp_core import rotations
from geograsp_core.object_motion import Motion
from geograsp_core.scenario import ObjectSpec
from geograsp_core.transforms import quaternion_to_matrix

from .pybullet_client import BoundClient, pybullet


@dataclass
class ObjectTruth:
    """The object's true state after a step (base frame)."""

    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    orientation: np.ndarray  # quaternion x, y, z, w
    scripted: bool


TOUCH_DISTANCE = 0.002  # m: a closing finger this near the object touches it


@dataclass(frozen=True)
class TouchReport:
    """The hand against the true object as a finger first touches it (ground truth).

    ``time`` s; ``position_error`` m and ``velocity_error`` m/s between the hand's grasp point and
    the object's (its centre, or its grasp frame's origin); with a grasp frame,
    ``orientation_error`` (rad) and ``angular_velocity_error`` (rad/s) against that frame, else
    NaN.
    """

    time: float
    position_error: float
    velocity_error: float
    orientation_error: float
    angular_velocity_error: float


def touch_stats(touch: TouchReport | None) -> dict | None:
    """Return the touch report as plain numbers (mm, mm/s, deg, rad/s; None where undefined)."""
    if touch is None:
        return None

    def number(value: float, scale: float, digits: int) -> float | None:
        return round(value * scale, digits) if math.isfinite(value) else None

    return {
        "time_s": round(touch.time, 6),
        "position_error_mm": number(touch.position_error, 1e3, 3),
        "velocity_error_mmps": number(touch.velocity_error, 1e3, 2),
        "orientation_error_deg": number(touch.orientation_error, 180.0 / math.pi, 3),
        "angular_velocity_error_radps": number(touch.angular_velocity_error, 1.0, 4),
    }


class CellObject:
    """One object of shape ``spec`` moved by ``motion`` in the PyBullet world ``client``."""

    def __init__(self, client: int, spec: ObjectSpec, motion: Motion, dt: float) -> None:
        self.client, self.spec, self.motion, self.dt = client, spec, motion, dt
        self.body = self._create(spec)
        self.scripted = True
        self._last_velocity = np.zeros(3)
        self._script_velocity, self._script_angular_velocity = np.zeros(3), np.zeros(3)
        self._acceleration = np.zeros(3)
        self._truth: ObjectTruth | None = None

    def _create(self, spec: ObjectSpec) -> int:
        """Create the body (ball, box or cylinder along its z axis), out of the way below."""
        p = BoundClient(self.client)
        if spec.shape == "ball":
            collision = p.createCollisionShape(pybullet.GEOM_SPHERE, radius=spec.radius)
            visual = p.createVisualShape(pybullet.GEOM_SPHERE, radius=spec.radius)
        elif spec.shape == "box":
            half = [s / 2 for s in spec.size]
            collision = p.createCollisionShape(pybullet.GEOM_BOX, halfExtents=half)
            visual = p.createVisualShape(pybullet.GEOM_BOX, halfExtents=half)
        else:
            collision = p.createCollisionShape(
                pybullet.GEOM_CYLINDER, radius=spec.radius, height=spec.length
            )
            visual = p.createVisualShape(
                pybullet.GEOM_CYLINDER, radius=spec.radius, length=spec.length
            )
        body = p.createMultiBody(
            baseMass=spec.mass,
            baseCollisionShapeIndex=collision,
            baseVisualShapeIndex=visual,
            basePosition=[0, 0, -10],
        )
        p.changeDynamics(
            body, -1, lateralFriction=1.0, rollingFriction=0.001, spinningFriction=0.001
        )
        return body

    def apply_script(self, t: float) -> None:
        """Put the object where its script has it at ``t`` (s), with the script's velocity."""
        state = self.motion.state(t)
        pybullet.resetBasePositionAndOrientation(
            self.body, state.position.tolist(), state.quaternion, physicsClientId=self.client
        )
        pybullet.resetBaseVelocity(
            self.body,
            state.velocity.tolist(),
            state.angular_velocity.tolist(),
            physicsClientId=self.client,
        )
        self._truth = None
        self._acceleration = state.acceleration
        self._last_velocity = state.velocity
        # the carrier's motion, which the step's integrator does not report: it adds gravity's
        # g dt (9.8 mm/s) to the velocity that it set, and the next step resets the pose anyway.
        # The step carries the object to the script's pose a step on, so its velocity is too.
        self._script_velocity = state.velocity + state.acceleration * self.dt
        omega, alpha = state.angular_velocity, state.angular_acceleration
        self._script_angular_velocity = omega + alpha * self.dt

    def release(self) -> None:
        """End the script: from now on the object moves under physics only."""
        self.scripted = False

    def stepped(self) -> None:
        """Note a physics step: the truth is read anew, and a free body's acceleration."""
        self._truth = None
        if not self.scripted:
            v = np.array(pybullet.getBaseVelocity(self.body, physicsClientId=self.client)[0])
            self._acceleration = (v - self._last_velocity) / self.dt
            self._last_velocity = v

    def _velocity(self) -> tuple[np.ndarray, np.ndarray]:
        """Return the object's velocity and angular velocity after the last step (base frame).

        While scripted, its carrier's (the script's); free, PyBullet's.
        """
        if self.scripted:
            return self._script_velocity, self._script_angular_velocity
        vel, ang = pybullet.getBaseVelocity(self.body, physicsClientId=self.client)
        return np.array(vel), np.array(ang)

    def truth(self) -> ObjectTruth:
        """Return the object's state after the last step (read from PyBullet once per step).

        A scripted object's velocity is its script's (see :meth:`_velocity`).
        """
        if self._truth is None:
            pos, orn = pybullet.getBasePositionAndOrientation(
                self.body, physicsClientId=self.client
            )
            vel, _ = self._velocity()
            self._truth = ObjectTruth(
                np.array(pos),
                np.array(vel),
                self._acceleration.copy(),
                np.array(orn),
                self.scripted,
            )
        return self._truth

    def touch_report(
        self,
        time: float,
        hand_position: np.ndarray,
        hand_R: np.ndarray,
        hand_velocity: np.ndarray,
        hand_angular_velocity: np.ndarray,
    ) -> TouchReport:
        """Return the mismatch of the hand's grasp-point frame and the object (truth) at ``time``.

        Against the object's grasp point (the centre, or its grasp frame's origin) and, with a
        grasp frame, against its orientation and angular velocity. The hand's frame: its origin
        (m), rotation matrix, velocity (m/s) and angular velocity (rad/s), base frame.
        """
        cid = self.client
        pos, orn = pybullet.getBasePositionAndOrientation(self.body, physicsClientId=cid)
        vel, ang = self._velocity()
        R = quaternion_to_matrix(*orn)
        G = self.spec.grasp_frame
        r = self.spec.grasp_offset(R)
        point = np.array(pos) + r
        point_v = vel + np.cross(ang, r)
        orientation_error = angular_velocity_error = math.nan
        if G is not None:
            frame = rotations.nearest_symmetric(R @ G[:3, :3], hand_R, self.spec.grasp_symmetry)
            orientation_error = rotations.angle_between(hand_R, frame)
            angular_velocity_error = float(np.linalg.norm(hand_angular_velocity - ang))
        return TouchReport(
            time,
            float(np.linalg.norm(hand_position - point)),
            float(np.linalg.norm(hand_velocity - point_v)),
            orientation_error,
            angular_velocity_error,
        )
