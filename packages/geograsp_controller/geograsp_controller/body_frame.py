"""The body the task grasps: its centre, the point the hand meets, the grasp frame's orientation.

:class:`BodyFrame` turns the estimators' output (the centre's Kalman state, the rotation filter's
R, omega, alpha) into the :class:`BodyState` the grasp tracks: for a body with a grasp frame, the
grasp point r = R p off the centre moves with v + omega x r and a + alpha x r + omega x (omega x
r), and the hand meets the frame R R_grasp R_turn, where R_turn picks the copy of a symmetric
body's frame that the hand reaches with the least wrist travel. A ball (no grasp frame) is met at
its centre. It also predicts a body ahead at constant (linear and angular) acceleration, and says
whether the orientation is known well enough to start a grasp.

Pure: no rclpy. ``config`` is the task's :class:`~.grasp_task.TaskConfig` (any object with
``max_angular_acceleration_sigma``, ``max_angular_velocity_sigma`` and ``lost_timeout``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from geograsp_core import rotations
from geograsp_core.surfaces import RESTING, GraspSurface, SurfaceState
from geograsp_core.transforms import cross3

from .geometric import KinematicState, time_to_contact
from .orientation import OrientationState


def contact_time(s: float, sd: float, sdd: float) -> float | None:
    """Return the time (s) until the approach coordinate s (m) reaches the surface, or None.

    At constant acceleration (s' m/s, s'' m/s^2), or, for an object decelerating short of it (a
    hand slowing as it brings the object in), at its current speed; None when it moves away.
    """
    t_c = time_to_contact(s, sd, sdd)
    if t_c is None and sd < 0:
        t_c = -s / sd
    return t_c


@dataclass(frozen=True)
class BodyState:
    """The object at one instant, as the task tracks it (base frame)."""

    centre: KinematicState
    grasp: KinematicState
    frame: OrientationState | None = None
    rotation: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None  # the body's R, w, alpha


class BodyFrame:
    """The grasped body's grasp point and frame from its estimates (see the module docstring).

    ``grasp_frame``: object frame -> the hand's grasp-point frame at contact (4x4), None for a
    ball; ``symmetry``: the body's n-fold symmetry about that frame's z (0: any angle, 1: none).
    """

    def __init__(
        self, grasp_frame: np.ndarray | None, symmetry: int, surface: GraspSurface, config
    ) -> None:
        self.grasp_frame, self.symmetry = grasp_frame, symmetry
        self.surface, self.config = surface, config
        # the symmetric copy of the grasp frame this grasp aims for: grasp frame @ this, from t0
        self.turn = np.eye(3)
        self.rotation_source = None  # the rotation filter of this cycle (with a grasp frame)

    def at(self, now: float, estimator, smooth_velocity: bool = False) -> BodyState:
        """Return the object at ``now`` (s): its centre, the point to meet, the grasp frame."""
        centre, _ = estimator.state_at(now, smooth_velocity=smooth_velocity)
        source = self.rotation_source
        if self.grasp_frame is None or source is None or not source.initialized:
            return BodyState(centre, centre)
        R, w, a = source.state_at(now)
        if source.angular_acceleration_sigma > self.config.max_angular_acceleration_sigma:
            a = np.zeros(3)  # not known yet: predict at a constant angular velocity
        return self.rigid(centre, (R, w, a))

    def rigid(self, centre: KinematicState, rotation) -> BodyState:
        """Return the grasp frame's point and orientation state of a body (centre, (R, w, a))."""
        R, w, a = rotation
        r = R @ self.grasp_frame[:3, 3]
        wr = cross3(w, r)
        grasp = KinematicState(
            centre.position + r,
            centre.velocity + wr,
            centre.acceleration + cross3(a, r) + cross3(w, wr),
        )
        return BodyState(
            centre,
            grasp,
            OrientationState(R @ self.grasp_frame[:3, :3] @ self.turn, w, a),
            rotation,
        )

    def predicted(self, body: BodyState, tau: float, acceleration: np.ndarray) -> BodyState:
        """Return the body ``tau`` s ahead: constant (linear and angular) acceleration."""
        c = body.centre
        centre = KinematicState(
            c.position + c.velocity * tau + 0.5 * acceleration * tau * tau,
            c.velocity + acceleration * tau,
            acceleration,
        )
        if body.rotation is None:
            return BodyState(centre, centre)
        R, w, a = body.rotation
        turned = rotations.exp(w * tau + 0.5 * a * tau * tau) @ R
        return self.rigid(centre, (turned, w + a * tau, a))

    def approach(
        self, body: BodyState, acceleration_known: bool, surface: SurfaceState = RESTING
    ) -> tuple[np.ndarray, tuple[float, float, float]]:
        """Return the acceleration (m/s^2) that predicts ``body``, and its approach coordinates.

        The centre's acceleration, or none when it is not known well (``acceleration_known``:
        predict at a constant velocity); the grasp point's approach coordinate against the
        surface moving on from ``surface`` (m, m/s, m/s^2).
        """
        obj = body.grasp
        acceleration = body.centre.acceleration if acceleration_known else np.zeros(3)
        return acceleration, self.surface.approach(
            obj.position, obj.velocity, obj.acceleration if acceleration_known else acceleration,
            surface,
        )

    def nearest_copy(
        self,
        body: BodyState,
        hand_rotation: np.ndarray,
        acceleration_known: bool = True,
        surface: SurfaceState = RESTING,
    ) -> BodyState:
        """Aim for the grasp frame's symmetric copy the hand reaches with the least wrist travel.

        Sets the copy for this grasp and returns ``body`` with it. The copy whose rotation at the
        predicted contact (constant angular acceleration, T s ahead) is nearest the hand's rotation
        now (``hand_rotation``) turned by half the body's turn over T (Exp(omega T / 2) R_hand):
        the hand then turns one way, from rest up to the body's rate, over about half the body's
        turn; aiming at its rotation now would make it turn with the body first and back again to
        meet it, twice the travel (a bar spinning at 2 rad/s runs the wrist into its limit). T
        assumes a constant object velocity when the acceleration is not known well
        (``acceleration_known``), and the surface moving on from ``surface``.
        """
        self.turn = np.eye(3)
        if self.symmetry == 1:
            return body
        acceleration, (s, sd, sdd) = self.approach(body, acceleration_known, surface)
        t_c = contact_time(s, sd, sdd) or 0.0
        ahead = self.predicted(body, t_c, acceleration).frame.rotation
        _, w, a = body.rotation
        aim = rotations.exp(0.5 * (w * t_c + 0.5 * a * t_c * t_c)) @ hand_rotation
        nearest = rotations.nearest_symmetric(ahead, aim, self.symmetry)
        self.turn = ahead.T @ nearest
        return self.rigid(body.centre, body.rotation)

    def rotation_known(self) -> bool:
        """Return whether a grasp frame's rotation is known well enough to start (or no frame)."""
        if self.grasp_frame is None:
            return True
        source = self.rotation_source
        return (
            source is not None
            and source.initialized
            and source.angular_velocity_sigma <= self.config.max_angular_velocity_sigma
        )

    def orientation_missing(self, now: float) -> str | None:
        """Return why a grasp frame's orientation is not known at ``now`` (None when it is)."""
        if self.grasp_frame is None:
            return None
        source = self.rotation_source
        if source is None or not source.initialized:
            return "the object's orientation is not seen (its markers do not fix it)"
        age = now - source.time
        if age > self.config.lost_timeout:
            return f"no orientation of the object for {age * 1e3:.0f} ms"
        return None
