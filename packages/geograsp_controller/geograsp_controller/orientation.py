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
  singularity anywhere, and never more rotation than it starts with.

Angular velocities and accelerations are in the fixed (base) frame; units rad, rad/s, rad/s^2.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from geograsp_core import rotations
from geograsp_core.transforms import matrix_to_rpy, rot_y, rot_z, rpy_to_matrix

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


class RotationVectorMatching:
    """Orientation matching by the rotation vector of the hand relative to the grasp frame.

    ``initialize`` once at t0 with the grasp frame's and the hand's rotations and s0 > 0; then
    ``desired`` gives the hand's orientation state for the grasp frame's state and (s, s', s'').
    """

    def __init__(self) -> None:
        self.kappa: np.ndarray | None = None

    def initialize(self, grasp_rotation0, hand_rotation0, s0: float) -> np.ndarray:
        """Return kappa (3,) = Log(R_b0^T R_r0) / s0^3 (rad / m^3), and keep it."""
        if not s0 > 0:
            raise InvalidInitialState("orientation matching needs s0 > 0")
        relative = np.asarray(grasp_rotation0).T @ np.asarray(hand_rotation0)
        self.kappa = rotations.log(relative) / s0**3
        return self.kappa

    def desired(
        self, grasp: OrientationState, s: float, sd: float, sdd: float
    ) -> OrientationState:
        """Return the hand's orientation state: R_r = R_b Exp(kappa s^3), and its derivatives.

        omega_r = omega_b + R_b J_l(phi) phi' and its derivative, with phi = kappa s^3,
        phi' = 3 kappa s^2 s', phi'' = kappa (6 s s'^2 + 3 s^2 s'').
        """
        if self.kappa is None:
            raise RuntimeError("call initialize() first")
        phi = self.kappa * s**3
        phi_d = 3.0 * self.kappa * s * s * sd
        phi_dd = self.kappa * (6.0 * s * sd * sd + 3.0 * s * s * sdd)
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
            + np.cross(grasp.angular_velocity, relative_rate)
            + Rb @ (J_d @ phi_d + J @ phi_dd),
        )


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
