"""The geometric controller's orientation matching: Euler angles, or a rotation vector.

Both drive the hand's orientation by the polynomial that drives its position, in the approach
coordinate s (s0 at t0, 0 on the grasp surface), so that at contact the hand's orientation, angular
velocity and angular acceleration are the object's grasp frame's:

- **Euler angles** (thesis 2.32-2.35, :func:`~geograsp_controller.geometric.orientation_cubic`):
  each angle r_i = b_i + kappa_i s^3. Near the Euler set's singularity (gimbal lock) a small
  rotation between hand and object can need large angle differences, and the hand swings through
  them.
- **Rotation vector** (:class:`RotationVectorMatching`): the hand's rotation relative to the
  object's grasp frame, R_b^T R_r = Exp(phi), with phi = kappa s^3 and kappa = Log(R_b0^T R_r0) /
  s0^3. The hand turns about one axis of the grasp frame by an angle that falls as s^3: no
  singularity anywhere, and never more rotation than it starts with. ``profile="quartic"`` drives
  the same rotation vector by phi = A u^3 + B u^4, u = s / s0: the same contact conditions (no
  u^0..u^2 terms), and also the hand's own angular velocity at t0, as the quintic matches its
  velocity; the cubic instead jumps the hand to the frame's rate plus 3 |phi0| |s'| / s0 at t0 (a
  hand at rest, to meet a bar spinning at 2 rad/s: 2 rad/s at once).

A ball has no frame to meet: :class:`HandTurn` turns the hand's axis onto the surface normal on
the way in, and holds a body's :class:`RotationVectorMatching` for one grasp.

Angular velocities and accelerations are in the fixed (base) frame; units rad, rad/s, rad/s^2.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from geograsp_core import rotations
from geograsp_core.transforms import cross3, matrix_to_rpy, rot_y, rot_z, rpy_to_matrix

from .geometric import InvalidInitialState, orientation_cubic, orientation_desired


@dataclass(frozen=True)
class OrientationState:
    """A frame's rotation (3, 3), angular velocity and angular acceleration (3,), fixed frame."""

    rotation: np.ndarray
    angular_velocity: np.ndarray
    angular_acceleration: np.ndarray

    @staticmethod
    def of(rotation, angular_velocity=(0.0, 0.0, 0.0), angular_acceleration=(0.0, 0.0, 0.0)):
        return OrientationState(
            np.asarray(rotation, dtype=float).reshape(3, 3),
            np.asarray(angular_velocity, dtype=float).reshape(3),
            np.asarray(angular_acceleration, dtype=float).reshape(3),
        )


PROFILES = ("cubic", "quartic")


class RotationVectorMatching:
    """Orientation matching by the rotation vector of the hand relative to the grasp frame.

    ``initialize`` once at t0 with the grasp frame's and the hand's rotations and s0 > 0; then
    ``desired`` gives the hand's orientation state for the grasp frame's state and (s, s', s'').
    ``profile``: "cubic" (phi = kappa s^3, thesis 2.32's polynomial) or "quartic" (phi = A u^3 +
    B u^4, u = s / s0: the hand also starts at its own angular velocity, ``start_rates``).
    """

    def __init__(self, profile: str = "cubic") -> None:
        if profile not in PROFILES:
            raise ValueError(f"unknown orientation profile {profile!r}; choose from {PROFILES}")
        self.profile = profile
        self.kappa: np.ndarray | None = None
        self.phi0: np.ndarray | None = None
        self.s0: float | None = None
        self.lead = 0.0

    def initialize(
        self,
        grasp_rotation0,
        hand_rotation0,
        s0: float,
        lead: float = 0.0,
        start_rates: tuple | None = None,
    ) -> np.ndarray:
        """Return kappa (3,) = Log(R_b0^T R_r0) / (s0 - lead)^3 (rad / m^3), and keep it.

        ``lead`` (m, 0 <= lead < s0): the approach left when the hand reaches the grasp frame (it
        then turns with the frame to contact); 0 as in the thesis, where kappa = phi0 / s0^3.
        ``start_rates`` (quartic only): (omega_b0, omega_r0, s'0), the grasp frame's and the
        hand's angular velocities (rad/s, fixed frame) and the approach rate (m/s) at t0, so that
        the hand starts at its own angular velocity; None: at the frame's.
        """
        if not s0 > 0:
            raise InvalidInitialState("orientation matching needs s0 > 0")
        if not 0.0 <= lead < s0:
            raise InvalidInitialState(f"orientation lead {lead} m must be in [0, s0 = {s0} m)")
        Rb0 = np.asarray(grasp_rotation0, dtype=float)
        relative = Rb0.T @ np.asarray(hand_rotation0)
        self.phi0 = rotations.log(relative)
        self.s0, self.lead = float(s0), float(lead)
        self.kappa = self.phi0 / (s0 - lead) ** 3
        slope = np.zeros(3)  # d phi / d u at u = 1 (the start)
        if start_rates is not None:
            omega_b0, omega_r0, sd0 = start_rates
            ud0 = float(sd0) / (s0 - lead)
            if abs(ud0) > 1e-9:
                rate = np.linalg.solve(
                    rotations.left_jacobian(self.phi0),
                    Rb0.T @ (np.asarray(omega_r0, float) - np.asarray(omega_b0, float)),
                )
                slope = rate / ud0
        # phi(u) = A u^3 + B u^4: phi(1) = phi0, phi'(1) = slope, phi = phi' = phi'' = 0 at u = 0
        self._quartic = (4.0 * self.phi0 - slope, slope - 3.0 * self.phi0)
        return self.kappa

    def _relative(self, s: float, sd: float, sdd: float):
        """Return phi, phi' and phi'' (rad, rad/s, rad/s^2) at (s, s', s'').

        u = (s - lead) / (s0 - lead), 0 below the lead; the quartic holds u = 1 beyond s0.
        """
        span = self.s0 - self.lead
        u = max(s - self.lead, 0.0) / span
        ud, udd = (sd / span, sdd / span) if u > 0.0 else (0.0, 0.0)
        if self.profile == "cubic":
            p = self.phi0
            return p * u**3, p * (3.0 * u * u * ud), p * (6.0 * u * ud * ud + 3.0 * u * u * udd)
        if u > 1.0:  # receding past the start: hold the start's relative rotation
            return self.phi0.copy(), np.zeros(3), np.zeros(3)
        A, B = self._quartic
        d1 = 3.0 * A * u * u + 4.0 * B * u**3  # d phi / d u
        d2 = 6.0 * A * u + 12.0 * B * u * u
        return A * u**3 + B * u**4, d1 * ud, d2 * ud * ud + d1 * udd

    def desired(
        self, grasp: OrientationState, s: float, sd: float, sdd: float
    ) -> OrientationState:
        """Return the hand's orientation state: R_r = R_b Exp(phi(s)), and its derivatives.

        omega_r = omega_b + R_b J_l(phi) phi' and its derivative; for the cubic phi = kappa s^3,
        phi' = 3 kappa s^2 s', phi'' = kappa (6 s s'^2 + 3 s^2 s'').
        """
        if self.kappa is None:
            raise RuntimeError("call initialize() first")
        phi, phi_d, phi_dd = self._relative(s, sd, sdd)
        Rb = grasp.rotation
        J = rotations.left_jacobian(phi)
        h = 1e-6
        J_d = (rotations.left_jacobian(phi + h * phi_d) - rotations.left_jacobian(phi - h * phi_d))
        J_d /= 2.0 * h
        relative_rate = Rb @ (J @ phi_d)
        return OrientationState(
            Rb @ rotations.exp(phi),
            grasp.angular_velocity + relative_rate,
            grasp.angular_acceleration
            + cross3(grasp.angular_velocity, relative_rate)
            + Rb @ (J_d @ phi_d + J @ phi_dd),
        )


def axis_angle(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rotation matrix of ``angle`` (rad) about the unit ``axis`` (Rodrigues)."""
    x, y, z = axis
    K = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    return np.eye(3) + math.sin(angle) * K + (1.0 - math.cos(angle)) * (K @ K)


class HandTurn:
    """How the hand turns during one grasp, set up at its start (t0).

    A body with a grasp frame: the rotation-vector map (:class:`RotationVectorMatching`, the
    ``orientation_profile``) from the hand's rotation at t0 onto the frame, which it meets at
    ``frame_orientation_lead`` before contact. A ball: the least rotation that turns the hand's
    axis (its z) onto the surface normal, reached at ``orientation_lead`` (:meth:`rotation`).
    ``config``: the task's :class:`~.grasp_task.TaskConfig`.
    """

    def __init__(self, config) -> None:
        self.config = config
        self.hand_rotation: np.ndarray | None = None  # the hand's rotation at t0 (base frame)
        self.s0: float | None = None  # m: the approach coordinate s at t0
        self.sd0: float | None = None  # m/s: ... and its rate s'
        self.matching: RotationVectorMatching | None = None  # with a grasp frame
        self._axis = np.array([0.0, 0.0, 1.0])  # the ball's turn: axis in the hand frame ...
        self._angle = 0.0  # ... and angle (rad)
        self._grasp_rotation: np.ndarray | None = None  # the hand's rotation once turned

    def start(
        self,
        hand_rotation: np.ndarray,
        s0: float,
        sd0: float,
        normal: np.ndarray,
        frame: OrientationState | None = None,
        hand_rate: np.ndarray | None = None,
    ) -> None:
        """Set up the turn of a grasp starting with the hand at ``hand_rotation``.

        ``s0``, ``sd0``: the approach coordinate and rate at t0 (m, m/s); ``normal``: the surface's
        unit normal at the object; ``frame``: the grasp frame to meet (None: a ball) and
        ``hand_rate``: the hand's angular velocity at t0 (rad/s).
        """
        self.hand_rotation, self.s0, self.sd0 = hand_rotation, s0, sd0
        self.matching = None
        if frame is not None:
            self.matching = RotationVectorMatching(self.config.orientation_profile)
            self.matching.initialize(
                frame.rotation,
                hand_rotation,
                s0,
                min(self.config.frame_orientation_lead, 0.5 * s0),
                start_rates=(frame.angular_velocity, hand_rate, sd0),
            )
        axis = np.cross(hand_rotation[:, 2], normal)
        sin_a, cos_a = float(np.linalg.norm(axis)), float(hand_rotation[:, 2] @ normal)
        if sin_a > 1e-9:
            # rotation (in the hand frame) that turns the hand axis onto the surface normal, least
            # rotation
            self._axis = hand_rotation.T @ (axis / sin_a)
            self._angle = math.atan2(sin_a, cos_a)
            self._grasp_rotation = hand_rotation @ axis_angle(self._axis, self._angle)
        else:
            self._grasp_rotation = None

    def desired(
        self, frame: OrientationState | None, s: float, sd: float, sdd: float
    ) -> OrientationState | None:
        """Return the hand's orientation state along the map at s, or None without a frame.

        At or past the surface (s <= 0) the hand turns with the grasp ``frame``.
        """
        if frame is None or self.matching is None:
            return None
        if s <= 0:
            return frame
        return self.matching.desired(frame, s, sd, sdd)

    def rotation(self, s: float) -> np.ndarray | None:
        """Return the hand's rotation on the way in (a ball's turn), None before a start.

        From its rotation at t0 to the grasp rotation (hand axis along the surface normal), blended
        with weight 1 - u^3 about one fixed axis, u = (s - lead) / (s0 - lead) clipped to [0, 1]:
        like the Euler-angle cubic (2.32), it reaches the grasp rotation with zero angular velocity
        and acceleration, at s = lead (``orientation_lead``, at most s0 / 2) instead of s = 0, and
        holds it for the last part of the approach.
        """
        if self._grasp_rotation is None or self.s0 is None:
            return self.hand_rotation
        lead = min(self.config.orientation_lead, 0.5 * self.s0)
        u = min(max((s - lead) / (self.s0 - lead), 0.0), 1.0)
        return self.hand_rotation @ axis_angle(self._axis, self._angle * (1.0 - u**3))

    def pose(self, position, s: float, orientation: OrientationState | None) -> np.ndarray:
        """Return the hand's desired grasp-point frame (4x4, base frame) at ``position`` (m).

        Turned as ``orientation`` says (a body's frame), or else onto the surface normal by the
        ball's turn at approach coordinate ``s`` (m, :meth:`rotation`).
        """
        T = np.eye(4)
        T[:3, :3] = orientation.rotation if orientation is not None else self.rotation(s)
        T[:3, 3] = position
        return T

    def frame_turn_degrees(self) -> float | None:
        """Return how far (deg) the hand turns onto the grasp frame, None for a ball."""
        if self.matching is None:
            return None
        return math.degrees(float(np.linalg.norm(self.matching.phi0)))


def gimbal_lock_paths(dt: float = 1e-3) -> dict:
    """Return the hand's angular speed (rad/s) along a grasp of an object tumbling through 90 deg.

    The object turns at 180 deg/s about its pitch axis from 45 to 135 deg (through the
    roll-pitch-yaw singularity at 90 deg) while it approaches at 0.6 m/s from s0 = 0.3 m; the hand
    starts 20 deg from it. Keys: "t" (s), "object", "euler" (the thesis's map on roll, pitch,
    yaw), "rotation vector" (rad/s, the desired hand's angular speed by differences), "contact
    error" (rad, per map).
    """
    t = np.arange(0.0, 0.5 + dt / 2, dt)
    s0, speed, rate = 0.3, 0.6, np.pi
    grasp = [rot_z(0.4) @ rot_y(np.pi / 4 + rate * k) for k in t]
    hand0 = grasp[0] @ rotations.exp(np.radians([12.0, -10.0, 12.0]))
    b0 = np.array(matrix_to_rpy(grasp[0]))
    kappa = orientation_cubic(b0, np.array(matrix_to_rpy(hand0)), s0)
    vector = RotationVectorMatching()
    vector.initialize(grasp[0], hand0, s0)
    euler_path, vector_path = [], []
    for tk, R in zip(t, grasp):
        s = s0 - speed * tk
        b = np.array(matrix_to_rpy(R))
        angles = orientation_desired(kappa, b, np.zeros(3), np.zeros(3), s, -speed, 0.0)[0]
        euler_path.append(rpy_to_matrix(*angles))
        vector_path.append(vector.desired(OrientationState.of(R), s, -speed, 0.0).rotation)

    def angular_speed(path):
        return np.array([rotations.angle_between(a, b) / dt for a, b in zip(path, path[1:])])

    return {
        "t": t[1:],
        "object": angular_speed(grasp),
        "euler": angular_speed(euler_path),
        "rotation vector": angular_speed(vector_path),
        "contact error": {
            "euler": rotations.angle_between(euler_path[-1], grasp[-1]),
            "rotation vector": rotations.angle_between(vector_path[-1], grasp[-1]),
        },
    }


def gimbal_lock_figure(path) -> None:
    """Write the figure of :func:`gimbal_lock_paths`: the desired hand's angular speed."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paths = gimbal_lock_paths()
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(paths["t"], paths["object"], "k--", label="object (grasp frame)")
    ax.plot(paths["t"], paths["euler"], "C3", label="hand: Euler angles (thesis 2.32)")
    ax.plot(paths["t"], paths["rotation vector"], "C0", label="hand: rotation vector")
    ax.set_yscale("log")
    ax.set(
        xlabel="t (s): the object pitches 45 -> 135 deg, through 90 deg at t = 0.25 s",
        ylabel="angular speed (rad/s)",
        title="orientation matching through gimbal lock (contact at t = 0.5 s)",
    )
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
