"""The simulated cell: PyBullet (DIRECT) world with the Sarcos arm, the hand and one object.

The arm runs in torque mode: each physics step applies the PD joint servo with gravity compensation
by the static Newton-Euler model (thesis 3.4, ``geograsp_core.dynamics``) and the dynamic
feed-forward M(q) q''_d + C(q, q'_d) q'_d + B q'_d along the setpoint (B: the joints' viscous
friction), clipped to the joint torque limits. The fingers are position-servoed under a force
limit, so a grasp holds only through contacts and friction. The object follows its scripted motion
kinematically until the script ends or, once the hand is closing, a finger comes within
``TOUCH_DISTANCE`` of it (its carrier lets go as the fingers take it; :attr:`SarcosCell.touch`
records the hand against the true object then); from there it is a free rigid body.

Units: SI (m, rad, s, kg, N, N m); positions in the base frame.
"""

from __future__ import annotations

import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from geograsp_core.arm_model import N_JOINTS, ArmModel
from geograsp_core.dynamics import gravity_torques
from geograsp_core.gravity_identification import GravityModel
from geograsp_core.object_motion import GRAVITY, Motion
from geograsp_core.scenario import ObjectSpec
from geograsp_core.sim_clock import seconds
from geograsp_core.transforms import quaternion_to_matrix

from . import servo_kernels as servo
from .cell_arm import ArmInverseDynamics, CellHand
from .cell_object import TOUCH_DISTANCE, CellObject, ObjectTruth, TouchReport, touch_stats
from .command_guard import JointSetpoint
from .pybullet_client import BoundClient, pybullet
from .transform_tree import TreeJoint, parse_tree
from .urdf import write_urdf

__all__ = ["ArmState", "ObjectTruth", "SarcosCell", "ServoGains", "TouchReport", "touch_stats"]


@dataclass
class ServoGains:
    """Per-joint PD gains: kp in N m/rad, kd in N m s/rad."""

    kp: np.ndarray = field(
        default_factory=lambda: np.array([900.0, 900.0, 400.0, 400.0, 120.0, 120.0, 60.0])
    )
    kd: np.ndarray = field(
        default_factory=lambda: np.array([60.0, 60.0, 30.0, 30.0, 6.0, 6.0, 3.0])
    )


@dataclass
class ArmState:
    position: np.ndarray
    velocity: np.ndarray
    effort: np.ndarray
    finger_position: np.ndarray
    finger_velocity: np.ndarray
    finger_effort: np.ndarray


class SarcosCell:
    """One simulated cell.

    Not thread-safe: drive it from one thread.
    """

    def __init__(
        self,
        arm: ArmModel,
        obj: ObjectSpec,
        motion: Motion,
        physics_dt: float = 1e-3,
        gains: ServoGains | None = None,
        initial_q: np.ndarray | None = None,
        finger_force: float = 4.0,
        gravity_model: GravityModel | None = None,
        model_arm: ArmModel | None = None,
    ) -> None:
        """``arm``: the simulated (true) arm.

        ``model_arm``: the controller's model of it, used for the gravity compensation (default:
        the same arm); ``gravity_model``: identified gravity parameters (GRAVITY.yaml,
        :mod:`geograsp_core.gravity_identification`) used instead of ``model_arm``'s.
        """
        self.arm = arm
        self.model_arm = model_arm or arm
        self.gravity_model = gravity_model
        self.dt = physics_dt
        self.gains = gains or ServoGains()
        self.motion = motion
        self.obj_spec = obj
        # simulated time is the step count times the period in whole ns (sim_clock): the same in
        # every process that steps the same cell, never a float sum of periods
        self._dt_ns = round(physics_dt * 1e9)
        self.steps = 0
        self.time = 0.0
        self.client = pybullet.connect(pybullet.DIRECT)
        p = self._p = BoundClient(self.client)
        self._load_robot(arm, physics_dt)
        q0 = arm.home if initial_q is None else np.asarray(initial_q, dtype=float)
        self._state: ArmState | None = None
        for j, value in zip(self.arm_joints, q0):
            p.resetJointState(self.robot, j, float(value))
        # Torque mode: release the default velocity motors of the arm joints.
        p.setJointMotorControlArray(
            self.robot,
            self.arm_joints,
            pybullet.VELOCITY_CONTROL,
            forces=[0.0] * len(self.arm_joints),
        )
        for link in list(self.link_index.values()) + [-1]:
            p.changeDynamics(
                self.robot, link, lateralFriction=1.0, linearDamping=0.0, angularDamping=0.0
            )
        self._estop: list[np.ndarray] | None = None  # [q, qd] of the braking ramp while engaged
        self.setpoint = JointSetpoint(q0.copy(), np.zeros(N_JOINTS), np.zeros(N_JOINTS))
        self._setpoint_time = 0.0
        self.max_hold = 0.02
        self.hand = CellHand(
            p,
            self.robot,
            arm.hand,
            self.finger_joints,
            [self.link_index[f"finger_{k}"] for k in (1, 2, 3)],
            finger_force,
        )
        self.payload_mass = 0.0
        self.obj = CellObject(self.client, obj, motion, physics_dt)
        self.object = self.obj.body
        self.touch: TouchReport | None = None  # the fingers' first touch of the object
        self._grasp_link = self.link_index["grasp_point"]
        self._applied = np.zeros(N_JOINTS)
        # preallocated per-step buffers (the servo runs at 1 kHz)
        self._q_des, self._qd_des = np.empty(N_JOINTS), np.empty(N_JOINTS)
        self._qdd_ff = np.empty(N_JOINTS)  # the acceleration fed forward (servo_kernels)
        self._zeros = np.zeros(N_JOINTS)
        self.obj.apply_script(0.0)
        self.hand.command()

    def _load_robot(self, arm: ArmModel, physics_dt: float) -> None:
        """Set up the world and load the arm's URDF: its joints' and links' indices and damping."""
        p = self._p
        p.setGravity(*GRAVITY)
        p.setTimeStep(physics_dt)
        # deterministicOverlappingPairs: contact pairs in a fixed order, not in the order of their
        # memory addresses (which differ from process to process): the same call sequence gives the
        # same contacts
        p.setPhysicsEngineParameter(numSolverIterations=50, deterministicOverlappingPairs=1)
        # the file lives only while PyBullet reads it: a simulator that is killed leaves nothing
        with tempfile.TemporaryDirectory(prefix="sarcos_urdf_") as folder:
            urdf = write_urdf(Path(folder) / "sarcos.urdf", arm)
            self.robot = p.loadURDF(
                str(urdf),
                useFixedBase=True,
                flags=pybullet.URDF_USE_INERTIA_FROM_FILE
                | pybullet.URDF_USE_SELF_COLLISION_EXCLUDE_PARENT,
            )
            self.urdf = urdf.read_text()  # the description loaded: what /robot_description carries
        self.base_link = p.getBodyInfo(self.robot)[0].decode()
        self.joint_index = {}
        self.link_index = {}
        self.tree: list[TreeJoint] = parse_tree(self.urdf)  # its joints, parent -> child link
        for j in range(p.getNumJoints(self.robot)):
            info = p.getJointInfo(self.robot, j)
            self.joint_index[info[1].decode()] = j
            self.link_index[info[12].decode()] = j
        self._link_names = list(self.link_index)
        self._link_indices = list(self.link_index.values())
        self.arm_joints = [self.joint_index[n] for n in arm.joint_names]
        self.finger_joints = [self.joint_index[n] for n in arm.hand.finger_joint_names]
        movable = [
            j
            for j in range(p.getNumJoints(self.robot))
            if p.getJointInfo(self.robot, j)[2] != pybullet.JOINT_FIXED
        ]
        self.inverse_dynamics = ArmInverseDynamics(
            self.client, self.robot, len(movable), [movable.index(j) for j in self.arm_joints]
        )
        # the joints' viscous friction (URDF <dynamics damping>), N m s/rad: the servo feeds it
        # forward
        self._joint_damping = np.array([p.getJointInfo(self.robot, j)[6] for j in self.arm_joints])

    # ------------------------------------------------------------------ the object
    @property
    def scripted(self) -> bool:
        """Whether the object still follows its script (else it is a free body)."""
        return self.obj.scripted

    def release_object(self) -> None:
        """End the script: from now on the object moves under physics only."""
        self.obj.release()

    # ------------------------------------------------------------------ commands
    def set_setpoint(self, setpoint: JointSetpoint) -> None:
        """Set a new joint setpoint, held forward along its velocity and acceleration.

        New joint setpoint; between commands the servo carries it forward along its velocity and
        acceleration (second-order hold) for at most ``max_hold`` s, so commands may come slower
        than the physics rate. Ignored while the e-stop is engaged.
        """
        if self._estop is not None:
            return
        self.setpoint = setpoint
        self._setpoint_time = self.time

    @property
    def estop_engaged(self) -> bool:
        return self._estop is not None

    def engage_estop(self) -> None:
        """E-stop: brake every joint to rest and hold until :meth:`reset_estop`.

        E-stop: from the current state, brake every joint to rest at half its acceleration limit
        and hold; setpoints are ignored until :meth:`reset_estop`.
        """
        if self._estop is None:
            state = self.arm_state()
            self._estop = [state.position.copy(), state.velocity.copy()]

    def reset_estop(self) -> None:
        """Release the e-stop; the arm holds where it stopped until a new setpoint comes."""
        if self._estop is not None:
            q, _ = self._estop
            self._estop = None
            self.setpoint = JointSetpoint(q.copy(), np.zeros(N_JOINTS), np.zeros(N_JOINTS))
            self._setpoint_time = self.time

    def hold_current(self) -> None:
        """Hold the arm still where it is now (watchdog, e-stop)."""
        state = self.arm_state()
        still = np.zeros(N_JOINTS)
        self.set_setpoint(JointSetpoint(state.position.copy(), still, still.copy()))

    def set_hand(self, closed: bool, max_force: float | None = None) -> None:
        """Open or close the hand (every finger to its open or closed angle)."""
        self.set_fingers(self.arm.hand.finger_targets(closed), max_force)

    def set_fingers(self, targets, max_force: float | None = None) -> None:
        """Finger joint position targets (rad) under the force limit ``max_force`` (N m).

        :meth:`CellHand.set_fingers`; a closing finger that reaches the object ends its script.
        """
        self.hand.set_fingers(targets, max_force)

    @property
    def hand_closed(self) -> bool:
        """Whether the hand is closing: any finger's target past its open angle."""
        return self.hand.closed

    @property
    def finger_force(self) -> float:
        """The fingers' force limit, N m."""
        return self.hand.force

    # ------------------------------------------------------------------ stepping
    def step(self) -> None:
        """Advance one physics step.

        Servo torques (:mod:`sarcos_sim.servo_kernels`), object script, integration.
        """
        cid = self.client
        state = self.arm_state()
        q, qd = state.position, state.velocity
        q_des, qd_des = self._q_des, self._qd_des
        if self._estop is not None:
            q_des[:], qd_des[:], qdd_des = self._estop_profile()
            moving = bool(np.any(qd_des) or np.any(qdd_des))
        else:
            sp = self.setpoint
            qdd_des = sp.acceleration
            moving = servo.hold(
                sp.position,
                sp.velocity,
                qdd_des,
                min(self.time - self._setpoint_time, self.max_hold),
                q_des,
                qd_des,
            )
        gravity = self.gravity_compensation(q)
        dynamic = rest = self._zeros
        if moving:
            # dynamic feed-forward M(q) qdd_des + C(q, qd_des) qd_des from PyBullet's
            # articulated-body model: its inverse dynamics along the setpoint less the same at rest
            # (gravity stays the model's above); no acceleration past a joint's guard speed
            g, limit = self.gains, self.arm.max_velocity
            ff = self._qdd_ff
            servo.feedforward_acceleration(q, qd, q_des, qd_des, qdd_des, g.kp, g.kd, limit, ff)
            dynamic, rest = self.inverse_dynamics.feed_forward(q, qd_des, ff)
        tau = np.empty(N_JOINTS)
        servo.torques(
            q,
            qd,
            q_des,
            qd_des,
            gravity,
            self.gains.kp,
            self.gains.kd,
            dynamic,
            rest,
            self._joint_damping,
            moving,
            self.arm.max_velocity,
            self.arm.max_effort,
            tau,
        )
        self._applied = tau
        pybullet.setJointMotorControlArray(
            self.robot,
            self.arm_joints,
            pybullet.TORQUE_CONTROL,
            forces=tau.tolist(),
            physicsClientId=cid,
        )
        self.steps += 1
        self.time = seconds(self.steps * self._dt_ns)
        if self.scripted and self.time >= self.motion.end_time:
            self.release_object()
        if self.touch is None and self.hand.touching(self.object, TOUCH_DISTANCE):
            self.touch = self._touch_report()
            # the carrier (belt, hand, stick) lets go when the fingers take the object
            self.release_object()
        if self.obj.scripted:
            self.obj.apply_script(self.time)
        pybullet.stepSimulation(physicsClientId=cid)
        self._state = None
        self.obj.stepped()

    def _estop_profile(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Next point of the e-stop braking ramp (half the acceleration limits), then rest."""
        q, qd = self._estop
        a = 0.5 * self.arm.max_acceleration
        dv = np.clip(-qd, -a * self.dt, a * self.dt)
        qd_new = qd + dv
        q_new = np.clip(q + 0.5 * (qd + qd_new) * self.dt, self.arm.lower, self.arm.upper)
        self._estop = [q_new, qd_new]
        return q_new, qd_new, dv / self.dt

    def gravity_compensation(self, q: np.ndarray) -> np.ndarray:
        """Return the servo's gravity torques (N m) at q.

        The model arm's Newton-Euler model, or the identified parameters when a gravity model was
        loaded (plus the held payload, if any).
        """
        if self.gravity_model is None:
            return gravity_torques(q, self.model_arm, payload_mass=self.payload_mass)
        tau = self.gravity_model.torques(q, self.model_arm)
        if self.payload_mass > 0:
            tau = (
                tau
                + gravity_torques(q, self.model_arm, payload_mass=self.payload_mass)
                - gravity_torques(q, self.model_arm)
            )
        return tau

    def static_torques(self, q: np.ndarray) -> np.ndarray:
        """Return the joint torques (N m) that hold the simulated arm static at q.

        PyBullet's inverse dynamics with zero velocity and acceleration, the hand as it is now:
        what a static identification measures.
        """
        return self.inverse_dynamics.torques(q, None, None)

    # ------------------------------------------------------------------ state
    def arm_state(self) -> ArmState:
        """Joint state after the last step (read from PyBullet once per step)."""
        if self._state is not None:
            return self._state
        cid = self.client
        states = pybullet.getJointStates(self.robot, self.arm_joints, physicsClientId=cid)
        fingers = pybullet.getJointStates(self.robot, self.finger_joints, physicsClientId=cid)
        self._state = ArmState(
            np.array([s[0] for s in states]),
            np.array([s[1] for s in states]),
            self._applied,
            np.array([s[0] for s in fingers]),
            np.array([s[1] for s in fingers]),
            np.array([s[3] for s in fingers]),
        )
        return self._state

    def object_truth(self) -> ObjectTruth:
        """Return the object's state after the last step (read from PyBullet once per step)."""
        return self.obj.truth()

    def link_pose(self, link_name: str) -> np.ndarray:
        """4x4 pose of a URDF link frame (single precision in PyBullet: about 1e-7 m)."""
        state = self._p.getLinkState(
            self.robot, self.link_index[link_name], computeForwardKinematics=True
        )
        T = np.eye(4)
        T[:3, :3] = np.array(self._p.getMatrixFromQuaternion(state[5])).reshape(3, 3)
        T[:3, 3] = state[4]
        return T

    def place_joints(self, q, finger_q=None) -> None:
        """Teleport the arm's and the fingers' joints, at rest, without stepping the physics.

        Teleport the arm's joints to ``q`` (7, rad) and the fingers' to ``finger_q`` (3, rad;
        default unchanged), at rest, without stepping the physics: to look at a recorded
        configuration.
        """
        q = np.asarray(q, dtype=float)
        if q.shape != (len(self.arm_joints),) or not np.all(np.isfinite(q)):
            raise ValueError(
                f"place_joints: need {len(self.arm_joints)} finite joint positions, got {q!r}"
            )
        pairs = list(zip(self.arm_joints, q))
        if finger_q is not None:
            finger_q = np.asarray(finger_q, dtype=float)
            if finger_q.shape != (len(self.finger_joints),) or not np.all(np.isfinite(finger_q)):
                raise ValueError(
                    f"place_joints: need {len(self.finger_joints)} finite finger positions"
                )
            pairs += list(zip(self.finger_joints, finger_q))
        for joint, value in pairs:
            self._p.resetJointState(self.robot, joint, float(value), 0.0)
        self._state = None

    def joint_positions(self) -> dict[str, float]:
        """Position (rad) of every moving joint of the arm and the hand, by URDF joint name."""
        s = self.arm_state()
        names = list(self.arm.joint_names) + list(self.arm.hand.finger_joint_names)
        return dict(zip(names, np.concatenate((s.position, s.finger_position)).tolist()))

    def link_frames(self) -> dict[str, np.ndarray]:
        """Return every URDF link's frame (4x4) in the base frame, from PyBullet.

        PyBullet's forward kinematics is single precision (about 1e-7 m); the fixed base link is
        the base frame itself.
        """
        states = self._p.getLinkStates(
            self.robot, self._link_indices, computeForwardKinematics=True
        )
        frames = {self.base_link: np.eye(4)}
        for name, state in zip(self._link_names, states):
            T = np.eye(4)
            T[:3, :3] = np.array(self._p.getMatrixFromQuaternion(state[5])).reshape(3, 3)
            T[:3, 3] = state[4]
            frames[name] = T
        return frames

    def _touch_report(self) -> TouchReport:
        """Return the mismatch of the hand's grasp-point frame and the object (truth) now."""
        link = self._p.getLinkState(
            self.robot, self._grasp_link, computeLinkVelocity=1, computeForwardKinematics=True
        )
        hand_R = quaternion_to_matrix(*link[5])
        return self.obj.touch_report(
            self.time, np.array(link[4]), hand_R, np.array(link[6]), np.array(link[7])
        )

    def object_in_hand(self) -> bool:
        """Return True when at least two fingers touch the object."""
        return self.hand.holds(self.object)

    def close(self) -> None:
        if self.client is not None and pybullet.isConnected(self.client):
            pybullet.disconnect(self.client)
        self.client = None
