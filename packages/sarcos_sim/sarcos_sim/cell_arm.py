"""The arm's hand and inverse dynamics in the cell's PyBullet world.

:class:`CellHand`: the three fingers, position-servoed under a force limit and at most at the
hand's finger speed, so that a grasp holds only through contacts and friction.
:class:`ArmInverseDynamics`: PyBullet's articulated-body inverse dynamics of the arm's joints, for
the servo's dynamic feed-forward and for static identification.

Units: SI (m, rad, s, N m).
"""

from __future__ import annotations

import numpy as np

from geograsp_core.arm_model import HandModel

from .pybullet_client import BoundClient, pybullet

# the fingers' position servo (PyBullet's POSITION_CONTROL gains)
FINGER_POSITION_GAIN = 0.3
FINGER_VELOCITY_GAIN = 1.0


class CellHand:
    """The fingers of ``robot``: targets, force limit, and what they touch.

    ``finger_joints`` and ``finger_links``: the PyBullet indices of the finger joints and of the
    fingertip links; ``force``: the fingers' force limit, N m.
    """

    def __init__(
        self,
        p: BoundClient,
        robot: int,
        hand: HandModel,
        finger_joints: list[int],
        finger_links: list[int],
        force: float,
    ) -> None:
        self._p, self.robot, self.model = p, robot, hand
        self.finger_joints, self.finger_links = finger_joints, finger_links
        self.force = force
        self.closed = False
        self.targets = hand.finger_targets(False)

    def set_fingers(self, targets, max_force: float | None = None) -> None:
        """Finger joint position targets (rad), servoed under the force limit ``max_force``.

        N m; None or 0: unchanged. The fingers move at most at the hand's
        ``finger_max_velocity``. The hand counts as closed (closing) while any finger's target is
        past its open angle: a close ramped by its targets touches, and takes, the object as one
        commanded at once does.
        """
        targets = tuple(float(t) for t in targets)
        if max_force is not None and max_force > 0:
            self.force = max_force
        elif targets == self.targets:
            return
        self.closed = max(targets) > 0.0
        self.targets = targets
        self.command()

    def command(self) -> None:
        """Send the targets and the force limit to the fingers' servos."""
        # one call per finger: only the single-joint call takes the speed limit (the array call
        # has none, and a finger under its force limit alone closed at 40-65 rad/s and slammed
        # the hand against the object)
        for joint, target in zip(self.finger_joints, self.targets):
            self._p.setJointMotorControl2(
                self.robot,
                joint,
                pybullet.POSITION_CONTROL,
                targetPosition=target,
                force=self.force,
                positionGain=FINGER_POSITION_GAIN,
                velocityGain=FINGER_VELOCITY_GAIN,
                maxVelocity=self.model.finger_max_velocity,
            )

    def touching(self, body: int, distance: float) -> bool:
        """Return whether the hand is closed with a finger within ``distance`` (m) of ``body``."""
        if not self.closed:
            return False
        p = self._p
        return any(p.getClosestPoints(self.robot, body, distance, f) for f in self.finger_links)

    def holds(self, body: int) -> bool:
        """Return True when at least two fingers touch ``body``."""
        contacts = self._p.getContactPoints(self.robot, body)
        fingers = set(self.finger_links)
        return len({c[3] for c in contacts if c[3] in fingers}) >= 2


class ArmInverseDynamics:
    """PyBullet's inverse dynamics of the arm's joints of ``robot``, the fingers at rest.

    ``n_movable``: the robot's movable joints (PyBullet's inverse dynamics takes them all);
    ``arm_dof``: the arm joints' places among them.
    """

    def __init__(self, client: int, robot: int, n_movable: int, arm_dof: list[int]) -> None:
        self.client, self.robot, self.n_movable, self.arm_dof = client, robot, n_movable, arm_dof
        # preallocated per-step buffers (the servo runs at 1 kHz)
        self._q, self._qd, self._qdd = [0.0] * n_movable, [0.0] * n_movable, [0.0] * n_movable
        self._zeros = [0.0] * n_movable

    def feed_forward(
        self, q: np.ndarray, qd_des: np.ndarray, qdd_des: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Return the inverse dynamics at (q, qd_des, qdd_des) and at rest at q, N m.

        Their difference is the dynamic feed-forward M(q) qdd_des + C(q, qd_des) qd_des (gravity
        cancels).
        """
        full_q, full_qd, full_qdd = self._q, self._qd, self._qdd
        for k, j in enumerate(self.arm_dof):
            full_q[j], full_qd[j], full_qdd[j] = float(q[k]), float(qd_des[k]), float(qdd_des[k])
        cid = self.client
        dynamic = pybullet.calculateInverseDynamics(
            self.robot, full_q, full_qd, full_qdd, physicsClientId=cid
        )
        rest = pybullet.calculateInverseDynamics(
            self.robot, full_q, self._zeros, self._zeros, physicsClientId=cid
        )
        return (
            np.array([dynamic[j] for j in self.arm_dof]),
            np.array([rest[j] for j in self.arm_dof]),
        )

    def torques(self, q: np.ndarray, qd: np.ndarray | None, qdd: np.ndarray | None) -> np.ndarray:
        """Return the arm's joint torques in N m at (q, qd, qdd); None: zeros."""
        n, dof = self.n_movable, self.arm_dof
        full_q, full_qd, full_qdd = [0.0] * n, [0.0] * n, [0.0] * n
        for k, j in enumerate(dof):
            full_q[j] = float(q[k])
            if qd is not None:
                full_qd[j] = float(qd[k])
            if qdd is not None:
                full_qdd[j] = float(qdd[k])
        tau = pybullet.calculateInverseDynamics(
            self.robot, full_q, full_qd, full_qdd, physicsClientId=self.client
        )
        return np.array([tau[j] for j in dof])
