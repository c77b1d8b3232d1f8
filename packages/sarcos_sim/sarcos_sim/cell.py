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

import math
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from geograsp_core import rotations
from geograsp_core.arm_model import N_JOINTS, ArmModel
from geograsp_core.dynamics import gravity_torques
from geograsp_core.gravity_identification import GravityModel
from geograsp_core.object_motion import GRAVITY, Motion
from geograsp_core.quiet_import import import_quietly
from geograsp_core.scenario import ObjectSpec
from geograsp_core.sim_clock import seconds
from geograsp_core.transforms import quaternion_to_matrix

from . import servo_kernels as servo
from .command_guard import JointSetpoint
from .transform_tree import TreeJoint, parse_tree
from .urdf import write_urdf

pybullet = import_quietly("pybullet")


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


@dataclass
class ObjectTruth:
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
        self.finger_force = finger_force
        # simulated time is the step count times the period in whole ns (sim_clock): the same in
        # every process that steps the same cell, never a float sum of periods
        self._dt_ns = round(physics_dt * 1e9)
        self.steps = 0
        self.time = 0.0
        self.client = pybullet.connect(pybullet.DIRECT)
        p = self._p = _Bound(self.client)
        p.setGravity(*GRAVITY)
        p.setTimeStep(physics_dt)
        # deterministicOverlappingPairs: contact pairs in a fixed order, not in the order of their
        # memory addresses (which differ from process to process): the same call sequence gives the
        # same contacts
        p.setPhysicsEngineParameter(numSolverIterations=50, deterministicOverlappingPairs=1)
        self._urdf_dir = tempfile.TemporaryDirectory(prefix="sarcos_urdf_")
        urdf = write_urdf(Path(self._urdf_dir.name) / "sarcos.urdf", arm)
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
        self.tree: list[TreeJoint] = parse_tree(
            self.urdf
        )  # the URDF's joints, parent link -> child link
        for j in range(p.getNumJoints(self.robot)):
            info = p.getJointInfo(self.robot, j)
            self.joint_index[info[1].decode()] = j
            self.link_index[info[12].decode()] = j
        self._link_names, self._link_indices = list(self.link_index), list(
            self.link_index.values()
        )
        self.arm_joints = [self.joint_index[n] for n in arm.joint_names]
        self.finger_joints = [self.joint_index[n] for n in arm.hand.finger_joint_names]
        movable = [
            j
            for j in range(p.getNumJoints(self.robot))
            if p.getJointInfo(self.robot, j)[2] != pybullet.JOINT_FIXED
        ]
        self._n_movable = len(movable)
        self._arm_dof = [movable.index(j) for j in self.arm_joints]
        # the joints' viscous friction (URDF <dynamics damping>), N m s/rad: the servo feeds it
        # forward
        self._joint_damping = np.array([p.getJointInfo(self.robot, j)[6] for j in self.arm_joints])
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
        self.hand_closed = False
        self._finger_targets = arm.hand.finger_targets(False)
        self.payload_mass = 0.0
        self.object = self._create_object(obj)
        self.scripted = True
        self.touch: TouchReport | None = None  # the fingers' first touch of the object
        self._finger_links = [self.link_index[f"finger_{k}"] for k in (1, 2, 3)]
        self._grasp_link = self.link_index["grasp_point"]
        self._last_object_velocity = np.zeros(3)
        self._object_acceleration = np.zeros(3)
        self._applied = np.zeros(N_JOINTS)
        self._truth: ObjectTruth | None = None
        # preallocated per-step buffers (the servo runs at 1 kHz)
        self._q_des, self._qd_des = np.empty(N_JOINTS), np.empty(N_JOINTS)
        self._zeros = np.zeros(N_JOINTS)
        self._full_q, self._full_qd, self._full_qdd = (
            [0.0] * self._n_movable,
            [0.0] * self._n_movable,
            [0.0] * self._n_movable,
        )
        self._full_zeros = [0.0] * self._n_movable
        self._apply_script(0.0)
        self._command_fingers()

    # ------------------------------------------------------------------ world
    def _create_object(self, spec: ObjectSpec) -> int:
        p = self._p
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

    def _apply_script(self, t: float) -> None:
        state = self.motion.state(t)
        pybullet.resetBasePositionAndOrientation(
            self.object, state.position.tolist(), state.quaternion, physicsClientId=self.client
        )
        pybullet.resetBaseVelocity(
            self.object,
            state.velocity.tolist(),
            state.angular_velocity.tolist(),
            physicsClientId=self.client,
        )
        self._truth = None
        self._object_acceleration = state.acceleration
        self._last_object_velocity = state.velocity

    def release_object(self) -> None:
        """End the script: from now on the object moves under physics only."""
        self.scripted = False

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
        """Finger joint position targets (rad), servoed under the force limit ``max_force``.

        N m; None or 0: unchanged. The fingers move at most at the hand's
        ``finger_max_velocity``. The hand counts as closed while any finger is past half its closed
        angle; a closing finger that reaches the object ends its script.
        """
        targets = tuple(float(t) for t in targets)
        if max_force is not None and max_force > 0:
            self.finger_force = max_force
        elif targets == self._finger_targets:
            return
        closed = max(targets) > 0.5 * self.arm.hand.finger_close_angle
        self.hand_closed = closed
        self._finger_targets = targets
        self._command_fingers()

    def _command_fingers(self) -> None:
        # one call per finger: only the single-joint call takes the speed limit (the array call
        # has none, and a finger under its force limit alone closed at 40-65 rad/s and slammed
        # the hand against the object)
        for joint, target in zip(self.finger_joints, self._finger_targets):
            self._p.setJointMotorControl2(
                self.robot,
                joint,
                pybullet.POSITION_CONTROL,
                targetPosition=target,
                force=self.finger_force,
                positionGain=0.3,
                velocityGain=1.0,
                maxVelocity=self.arm.hand.finger_max_velocity,
            )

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
            # (gravity stays the model's above)
            full_q, full_qd, full_qdd = self._full_q, self._full_qd, self._full_qdd
            for k, j in enumerate(self._arm_dof):
                full_q[j], full_qd[j], full_qdd[j] = (
                    float(q[k]),
                    float(qd_des[k]),
                    float(qdd_des[k]),
                )
            dynamic = pybullet.calculateInverseDynamics(
                self.robot, full_q, full_qd, full_qdd, physicsClientId=cid
            )
            rest = pybullet.calculateInverseDynamics(
                self.robot, full_q, self._full_zeros, self._full_zeros, physicsClientId=cid
            )
            dynamic = np.array([dynamic[j] for j in self._arm_dof])
            rest = np.array([rest[j] for j in self._arm_dof])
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
        if self.touch is None and self._finger_touch():
            self.touch = self._touch_report()
            # the carrier (belt, hand, stick) lets go when the fingers take the object
            self.release_object()
        if self.scripted:
            self._apply_script(self.time)
        pybullet.stepSimulation(physicsClientId=cid)
        self._state = None
        self._truth = None
        if not self.scripted:
            v = np.array(pybullet.getBaseVelocity(self.object, physicsClientId=cid)[0])
            self._object_acceleration = (v - self._last_object_velocity) / self.dt
            self._last_object_velocity = v

    def _inverse_dynamics(
        self, q: np.ndarray, qd: np.ndarray | None, qdd: np.ndarray | None
    ) -> np.ndarray:
        """Arm joint torques (N m) of PyBullet's inverse dynamics at (q, qd, qdd); None: zeros.

        Fingers at rest.
        """
        n, dof = self._n_movable, self._arm_dof
        full_q, full_qd, full_qdd = [0.0] * n, [0.0] * n, [0.0] * n
        for k, j in enumerate(dof):
            full_q[j] = float(q[k])
            if qd is not None:
                full_qd[j] = float(qd[k])
            if qdd is not None:
                full_qdd[j] = float(qdd[k])
        tau = self._p.calculateInverseDynamics(self.robot, full_q, full_qd, full_qdd)
        return np.array([tau[j] for j in dof])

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
        return self._inverse_dynamics(q, None, None)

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
        if self._truth is None:
            pos, orn = pybullet.getBasePositionAndOrientation(
                self.object, physicsClientId=self.client
            )
            vel, _ = pybullet.getBaseVelocity(self.object, physicsClientId=self.client)
            self._truth = ObjectTruth(
                np.array(pos),
                np.array(vel),
                self._object_acceleration.copy(),
                np.array(orn),
                self.scripted,
            )
        return self._truth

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

    def _finger_touch(self) -> bool:
        """Return whether a closing finger is within ``TOUCH_DISTANCE`` of the object.

        Checked while the hand is closed. The margin lets a scripted object go before a finger
        presses into it (a script would hold it there for a step and the overlap would kick it).
        """
        if not self.hand_closed:
            return False
        p = self._p
        return any(
            p.getClosestPoints(self.robot, self.object, TOUCH_DISTANCE, f)
            for f in self._finger_links
        )

    def _touch_report(self) -> "TouchReport":
        """Return the mismatch of the hand and the object (truth) as the fingers first touch it.

        The hand's grasp-point frame against the object's grasp point (the centre, or its grasp
        frame's origin) and, with a grasp frame, against its orientation and angular velocity.
        """
        link = self._p.getLinkState(
            self.robot, self._grasp_link, computeLinkVelocity=1, computeForwardKinematics=True
        )
        hand_p, hand_q = np.array(link[4]), link[5]
        hand_v, hand_w = np.array(link[6]), np.array(link[7])
        pos, orn = self._p.getBasePositionAndOrientation(self.object)
        vel, ang = self._p.getBaseVelocity(self.object)
        R = quaternion_to_matrix(*orn)
        G = self.obj_spec.grasp_frame
        r = self.obj_spec.grasp_offset(R)
        point = np.array(pos) + r
        point_v = np.array(vel) + np.cross(ang, r)
        orientation_error = angular_velocity_error = math.nan
        if G is not None:
            hand_R = quaternion_to_matrix(*hand_q)
            frame = rotations.nearest_symmetric(
                R @ G[:3, :3], hand_R, self.obj_spec.grasp_symmetry
            )
            orientation_error = rotations.angle_between(hand_R, frame)
            angular_velocity_error = float(np.linalg.norm(hand_w - np.array(ang)))
        return TouchReport(
            self.time,
            float(np.linalg.norm(hand_p - point)),
            float(np.linalg.norm(hand_v - point_v)),
            orientation_error,
            angular_velocity_error,
        )

    def object_in_hand(self) -> bool:
        """Return True when at least two fingers touch the object."""
        contacts = self._p.getContactPoints(self.robot, self.object)
        fingers = {self.link_index[f"finger_{k}"] for k in (1, 2, 3)}
        return len({c[3] for c in contacts if c[3] in fingers}) >= 2

    def close(self) -> None:
        if self.client is not None and pybullet.isConnected(self.client):
            pybullet.disconnect(self.client)
        self.client = None
        self._urdf_dir.cleanup()


class _Bound:
    """pybullet functions bound to one physics client."""

    def __init__(self, client: int) -> None:
        self._client = client

    def __getattr__(self, name: str):
        function = getattr(pybullet, name)

        def call(*args, **kwargs):
            return function(*args, physicsClientId=self._client, **kwargs)

        return call
