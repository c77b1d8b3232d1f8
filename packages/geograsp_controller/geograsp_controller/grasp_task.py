"""The task state machine of the cell (thesis 3.3) and the per-cycle joint setpoint, without ROS.

States (grasp_msgs/GraspStatus): SENSOR_INIT (no joint state yet) -> JOINT_TRACKING (joint-space
move to home) -> HOME (at home, waiting until the object is tracked and approaching) ->
DYNAMIC_GRASP (the geometric controller, or a replanner, drives the grasp point; IK turns it into
joint setpoints) -> CLOSING_HAND (the hand closes while the arm moves on with the object for
``closing_follow_time``, then brakes to rest within its acceleration limits) -> CARRY_HOME
(joint-space move home with the object) -> END. Hold states: TARGET_LOST (no valid OPTOTRAK sample
for ``lost_timeout``, or the tracker's node known dead: the setpoint decelerates and holds; a
re-approach starts after ``reacquire_samples`` cycles of valid samples, or, lost while waiting at
home, it returns to HOME), IK_FAILURE (no IK solution, or halted near a singularity: the last valid
setpoint is held), HOLD (with an approach the task schedules, the object wandered where the grasp
has no IK solution before contact: the fingers open again if they were closing, the arm brakes to
rest, then JOINT_TRACKING takes it home, where a new grasp starts when one is feasible),
OVERRUN_ABORT (more than ``max_overrun_fraction`` of the cycles in the last ``overrun_window``
overran: sustained slowness stops the task; a stall of a few cycles is counted and logged only).
Near a singularity Cartesian tracking slows before it halts (``singularity_slow_sigma``,
``singularity_stop_sigma``).

The hand is commanded to close ``close_lead`` s before the predicted contact (0 by default: at the
contact, the fingers, ramped to closed at ``finger_closing_speed``, touching a ball about 20 ms
later while the hand moves with it); the contact errors are taken on the first cycle at or past the
grasp surface: object (estimate) against the actual grasp point (forward kinematics of the measured
joints, J(q) q' for its velocity; for the acceleration, the last commanded grasp-point acceleration
before the surface). Units: m, rad, s.

A body that turns (the scenario's ``object.grasp_frame``, seen through its markers) is grasped at
its grasp frame: the task follows that frame's point (the centre estimate plus the rotation
filter's orientation, angular velocity and acceleration) and drives the hand's rotation onto the
frame by the rotation-vector map (:class:`~geograsp_controller.orientation.RotationVectorMatching`,
the same polynomial in s for every controller), with the frame's angular velocity fed forward to
the joints; the start checks follow the predicted rotation too, and the contact report adds the
orientation error and the angular velocity mismatch. Without a grasp frame (a ball) the hand turns
its axis onto the grasp surface's normal.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import IntEnum
from typing import NamedTuple

import numpy as np

from geograsp_core.arm_model import ArmModel
from geograsp_core.config_fields import parameter
from geograsp_core.surfaces import Approach, GraspSurface

from .body_frame import BodyFrame, BodyState
from .carry import Carry, FingerClose, HandClosing, home_pose
from .catch_controller import QUINTIC_MAX_TANGENTIAL_SWING
from .active_grasp import ActiveGrasp
from .geometric import KinematicState, time_to_contact
from .grasp_start import GraspStart, grasp_point_pose, grasp_point_state, grasp_point_twist
from .object_estimator import ObjectEstimator
from .orientation import PROFILES, HandTurn, OrientationState
from .setpoint_shaping import JointSetpoint
from .start_checks import VELOCITY_MARGIN
from .task_accounting import ContactReport, InputHealth, OverrunWindow, contact_report


class TaskState(IntEnum):
    """The task's states; each value is grasp_msgs/GraspStatus's ``STATE_<name>`` constant."""

    SENSOR_INIT = 0
    HOME = 1
    JOINT_TRACKING = 2
    CARTESIAN_TRACKING = 3
    DYNAMIC_GRASP = 4
    CLOSING_HAND = 5
    CARRY_HOME = 6
    END = 7
    HOLD = 8
    TARGET_LOST = 9
    IK_FAILURE = 10
    OVERRUN_ABORT = 11
    ESTOP = 12


class TaskResult(IntEnum):
    """The task's result; each value is grasp_msgs/GraspStatus's ``RESULT_<name>`` constant."""

    PENDING = 0
    SUCCESS = 1
    FAILED = 2
    ABORTED = 3


class Transition(NamedTuple):
    """One state change: simulated time (s) since the task started, the states' names and why."""

    time: float
    from_state: str
    to_state: str
    reason: str


SENSOR_INIT, HOME, JOINT_TRACKING, CARTESIAN_TRACKING, DYNAMIC_GRASP = tuple(TaskState)[:5]
CLOSING_HAND, CARRY_HOME, END, HOLD, TARGET_LOST, IK_FAILURE, OVERRUN_ABORT, ESTOP = tuple(
    TaskState
)[5:]
PENDING, SUCCESS, FAILED, ABORTED = tuple(TaskResult)


@dataclass(frozen=True)
class TaskConfig:
    controller: str = "geometric-quintic"
    home_speed_fraction: float = parameter(
        0.3,
        "Joint speed of home moves, as a fraction of each joint's limit",
        "",
        0.01,
        1.0,
        read_only=False,
    )
    home_acceleration_fraction: float = parameter(
        1.0,
        "Joint acceleration of home moves, as a fraction of each joint's limit (reached in 50 ms)",
        "",
        0.01,
        1.0,
    )
    min_approach_s: float = 0.05  # m: start the grasp only with the object at least this far away
    min_start_speed: float = 0.2  # dimensionless approach speed -s' t_c / s needed to start
    min_approach_speed: float = (
        0.08  # m/s towards the surface needed to start (a held object is still)
    )
    max_time_to_contact: float = 2.0  # s: start only when the contact is predicted sooner
    # the estimator predicts through occlusions shorter than lost_timeout
    lost_timeout: float = parameter(
        0.25, "No valid OPTOTRAK sample this long: TARGET_LOST", "s", 0.005, 10.0, read_only=False
    )
    reacquire_samples: int = 20
    close_lead: float = parameter(
        0.0,
        "Close the hand this long before the predicted contact (0: at the contact; the fingers"
        " reach a ball about 20 ms after the close, sooner ones touch it before the hand has"
        " matched its velocity)",
        "s",
        0.0,
        1.0,
        read_only=False,
    )
    closing_time: float = 0.4  # s from contact to carrying the object home
    catch_close_lead: float = parameter(
        0.04,
        "While the setpoint lags the map at the joints' limits or a joint runs above 90 % of its"
        " usable speed (the hand will not match the object in time), close the hand this long"
        " before the predicted contact: the fingers catch it",
        "s",
        0.0,
        1.0,
    )
    finger_closing_speed: float = parameter(
        10.0,
        "Finger joint speed of a close at the contact (a catch closes at the fingers' rated"
        " speed): slower fingers jolt the hand less as they start",
        "rad/s",
        0.1,
        100.0,
    )
    closing_follow_time: float = parameter(
        0.05,
        "After the contact, the hand moves on with the object this long while the fingers close,"
        " then brakes to rest (0: brakes at the contact)",
        "s",
        0.0,
        1.0,
    )
    # the benchmarks' success (DGBench, Columbia): lifted 7 cm and still held 2 s later
    lift_height: float = parameter(
        0.0,
        "Once the hand has closed, lift the object this far straight up (base z) above where the"
        " hand met it (more, if it sank in the hand), and hold it there instead of carrying it"
        " home (0: home, as the thesis); where the lifted pose has no IK solution it is drawn in"
        " towards the base by up to 0.2 m, and else home",
        "m",
        0.0,
        0.5,
    )
    success_distance: float = (
        0.05  # m: held = object centre within one ball radius of the grasp point
    )
    overrun_window: float = parameter(
        1.0, "Recent cycles over which overruns are counted", "s", 0.01, 60.0
    )
    max_overrun_fraction: float = parameter(
        0.5, "Abort when more than this fraction of the window's cycles overran", "", 0.0, 1.0
    )
    velocity_margin: float = VELOCITY_MARGIN  # fraction of the joint speed limits used
    acceleration_margin: float = 0.98  # fraction of the joint acceleration limits used
    max_catch_up: float = 0.3  # s the setpoint may lag an IK solution beyond one period's reach
    max_acceleration_sigma: float = 0.75  # m/s^2: above this the quintic falls back to the cubic
    quintic_max_tangential_swing: float = parameter(  # GeometricController max_tangential_swing
        QUINTIC_MAX_TANGENTIAL_SWING,
        "A quintic whose sideways hand path strays further from the cubic's straight path in takes"
        " its tangential rows; 0 keeps the thesis quintic",
        "m",
        0.0,
        1.0,
    )
    reach_margin: float = 0.02  # m kept from the arm's full reach
    approach_contact_tolerance: float = parameter(
        0.045,
        "With an approach the task schedules: the surface holds its distance while the hand,"
        " waiting at the edge of its reach, would be farther than this from the object; and a"
        " surface reaching the object with the commanded hand farther than this from it is no"
        " contact: the grasp is given up and tried again from home",
        "m",
        0.001,
        1.0,
    )
    quintic_speed_fraction: float = (
        0.6  # the quintic is chosen only if its predicted path needs at most this
    )
    # fraction of the joint speed limits (it reacts harder to estimate changes than the cubic,
    # which may use all of them)
    cubic_speed_fraction: float = parameter(
        1.5,
        "The cubic starts only if its predicted hand path needs at most this fraction of the joint"
        " speed limits (above 1 the setpoints saturate at the limits and catch up)",
        "",
        0.1,
        3.0,
    )
    # (the cubic, or the controller asked for without a fallback: above 1 the setpoints saturate
    # and catch up, max_catch_up, so that a drop seen a few ms late is still tried)
    start_joint_limit_margin: float = parameter(
        0.0,
        "A start is refused when its predicted hand path takes a joint closer than this to one of"
        " its limits (the live path strays from the predicted one; 0: anywhere within them)",
        "rad",
        0.0,
        0.5,
    )
    # Singularity guard of Cartesian tracking, on sigma = the smallest singular
    # value of the grasp point's 6x7 Jacobian at the next setpoint (m/rad for the linear rows;
    # about 0.13 sin(theta) near a stretched elbow or an aligned shoulder or wrist, 0.04-0.15 on
    # the shipped grasps): below slow_sigma the joint speed limits shrink linearly with it, to zero
    # at stop_sigma, where the task halts (IK_FAILURE: the last valid setpoint is held).
    singularity_slow_sigma: float = parameter(
        0.03,
        "Below this smallest singular value of the grasp point's Jacobian, Cartesian tracking"
        " slows",
        "m/rad",
        0.0,
        1.0,
    )
    singularity_stop_sigma: float = parameter(
        0.01,
        "At this smallest singular value the task halts (IK_FAILURE); must be below the slow one",
        "m/rad",
        0.0,
        1.0,
    )
    orientation_lead: float = parameter(
        0.15,
        "For a ball (no grasp frame): approach distance left when the hand's axis reaches the"
        " surface normal (at most half the start's); 0 ends the turn at contact, as in the thesis",
        "m",
        0.0,
        1.0,
    )
    # m of approach left when the hand's rotation reaches the grasp rotation (at most half the
    # start's), about the hand's length (palm 0.08 + fingers 0.10 m): a hand turning while the
    # object is closer sweeps its fingers through the object's path (a conveyor ball met hand-up).
    # 0: at contact, as in the thesis (2.32)
    frame_orientation_lead: float = parameter(
        0.0,
        "As orientation_lead, for a body with a grasp frame (the rotation-vector map): 0 meets"
        " the frame's rotation and angular velocity at contact, as in the thesis",
        "m",
        0.0,
        1.0,
    )
    # the estimate reaches 0.005-0.01 m/s within 0.1-0.2 s of tracking; a grasp begun earlier,
    # whose surface the approach brings onto an object it barely knows, met a walk at 0.8-1.8 m/s
    approach_velocity_sigma: float = parameter(
        0.015,
        "With a scheduled approach (the surface brought onto the object), no grasp starts before"
        " the estimator knows the object's velocity within this standard deviation",
        "m/s",
        0.0,
        10.0,
    )
    max_angular_velocity_sigma: float = parameter(
        0.1,
        "A body with a grasp frame is not approached until the rotation filter knows its angular"
        " velocity within this standard deviation",
        "rad/s",
        0.0,
        10.0,
    )
    # 0.5: at 2 rad/s^2 a spinning bar's copy was chosen (and its path predicted) with an angular
    # acceleration 1-2 rad/s^2 off, 0.2-0.35 rad of turn over a 0.6 s approach, and the wrist ran
    # into joint 7's limit before the contact
    max_angular_acceleration_sigma: float = parameter(
        0.5,
        "Above this standard deviation of the rotation filter's angular acceleration the task"
        " predicts a body's rotation at a constant angular velocity",
        "rad/s^2",
        0.0,
        100.0,
    )
    orientation_profile: str = parameter(
        "quartic",
        "How the hand's rotation relative to a body's grasp frame falls (rotation-vector map):"
        " cubic (phi = kappa s^3, the thesis's polynomial) or quartic (A u^3 + B u^4: the hand"
        " also starts at its own angular velocity)",
    )

    def __post_init__(self) -> None:
        if self.orientation_profile not in PROFILES:
            raise ValueError(
                f"orientation_profile must be one of {', '.join(PROFILES)},"
                f" got {self.orientation_profile!r}"
            )
        if not 0.0 <= self.singularity_stop_sigma < self.singularity_slow_sigma:
            raise ValueError(
                f"singularity thresholds must satisfy 0 <= stop ({self.singularity_stop_sigma}) "
                f"< slow ({self.singularity_slow_sigma})"
            )
        if not (math.isfinite(self.orientation_lead) and self.orientation_lead >= 0.0):
            raise ValueError(
                f"orientation_lead must be a finite distance >= 0 m, got {self.orientation_lead}"
            )


@dataclass
class TaskOutput:
    q: np.ndarray  # joint setpoint, rad
    qd: np.ndarray  # rad/s
    qdd: np.ndarray  # rad/s^2
    desired_grasp_point: np.ndarray  # 4x4 in the base frame
    close_hand: bool | None  # True: close, False: open, None: no change
    state: int
    reason: str
    finger_angle: float = 0.0  # rad: every finger's commanded angle (0: open)
    finger_speed: float = 0.0  # rad/s of that angle


@dataclass
class GraspTask:
    """The cell's task: the state machine of one grasp and its per-cycle joint setpoint.

    :meth:`step` once per control cycle; see the module docstring for its states.
    """

    arm: ArmModel
    surface: GraspSurface
    config: TaskConfig = field(default_factory=TaskConfig)
    period: float = 0.002
    # object frame -> the hand's grasp-point frame at contact (4x4), or None (a ball)
    grasp_frame: np.ndarray | None = None
    # the body's symmetry about the grasp frame's z (n-fold; 0: any angle; 1: none)
    grasp_symmetry: int = 1
    # how the task moves the grasp surface onto the object once a grasp starts (None: it rests)
    approach: Approach | None = None
    # the pose the task waits in and carries the object home to (rad; None: the arm's home)
    home: np.ndarray | None = None

    def __setattr__(self, name: str, value) -> None:
        """Set an attribute; a new ``config`` (a runtime parameter change) reaches every part."""
        object.__setattr__(self, name, value)
        if name == "config" and "health" in self.__dict__:  # made last in __post_init__
            parts = (self.setpoint, self.body_frame, self.hand_turn, self.starter, self.carry)
            parts += (self.closing,)
            for part in parts + (self.health,):
                part.config = value

    def __post_init__(self) -> None:
        self.state = SENSOR_INIT
        self.reason = "waiting for joint states"
        self.result = PENDING
        self.transitions: list[Transition] = []
        self.setpoint = JointSetpoint(self.arm, self.config, self.period)  # q, q', q'' commanded
        self.contact: ContactReport | None = None
        self.fingers = FingerClose(self.arm.hand.finger_close_angle, self.period)
        self.closing = HandClosing(self.config)  # the fingers' close after the contact
        self._overruns = OverrunWindow(self.config.overrun_window, self.period)
        self._desired = np.eye(4)
        self._last_target: KinematicState | None = None
        self._last_now: float | None = None
        self.hand_turn = HandTurn(self.config)  # how the hand turns during the grasp
        # the grasp under way: its controller, where the approach has moved its surface
        self.grasp = ActiveGrasp(
            self.surface, self.arm, self.hand_turn, self.config.approach_contact_tolerance
        )
        # the grasped body's grasp point and frame from the estimates
        self.body_frame = BodyFrame(
            self.grasp_frame, self.grasp_symmetry, self.surface, self.config
        )
        # when a grasp starts, and with which controller
        self.starter = GraspStart(
            self.arm,
            self.surface,
            self.config,
            self.period,
            self.approach,
            self.body_frame,
            self.hand_turn,
        )
        self.t_start: float | None = None
        self._lost_at_home = False  # TARGET_LOST entered from HOME: healthy inputs return there
        self._home = home_pose(self.arm, self.home)
        self.carry = Carry(self.arm, self.config, self._home)  # where the hand takes the object
        self.health = InputHealth(self.config, self.body_frame)  # fresh estimates, their streak

    # ------------------------------------------------------------------ helpers
    def _go(self, state: int, reason: str, now: float) -> None:
        if state != self.state:
            self.transitions.append(
                Transition(now, TaskState(self.state).name, TaskState(state).name, reason)
            )
            self.state, self.reason = state, reason

    def controller_used(self) -> str:
        """Return what drove the (last) grasp, "" when none started (:meth:`ActiveGrasp.used`)."""
        return self.grasp.used()

    def _track(
        self,
        target: KinematicState,
        s: float | None = None,
        orientation: OrientationState | None = None,
    ) -> bool:
        """Joint setpoint that puts the grasp point on ``target``.

        With ``orientation`` the hand's rotation, angular velocity and acceleration follow it;
        otherwise the hand turns onto the surface normal. False on IK failure.
        """
        self._desired = self.hand_turn.pose(
            target.position, s if s is not None else 0.0, orientation
        )
        turning = orientation is not None
        if self.setpoint.track(
            self._desired,
            target.velocity,
            target.acceleration,
            orientation.angular_velocity if turning else None,
            orientation.angular_acceleration if turning else None,
        ):
            return True
        self.reason = self.setpoint.reason
        return False

    def _report_contact(self, now, q, qd, body: BodyState, acceleration_error: float) -> None:
        """Record the contact report: the hand (measured joints) against the object's estimate."""
        hand = grasp_point_pose(self.arm, q), grasp_point_twist(self.arm, q, qd)
        self.contact = contact_report(now - self.t_start, *hand, body, acceleration_error)
        self.carry.note_contact(body.grasp.position[2])

    def engage_estop(self, now: float) -> None:
        """E-stop: stop the task for good (ESTOP, result ABORTED); the setpoint brakes and holds.

        A reset of the e-stop does not restart it.
        """
        if self.state != ESTOP:
            self._go(ESTOP, "e-stop engaged", now)
            if self.result == PENDING:
                self.result = ABORTED

    # ------------------------------------------------------------------ step
    def step(
        self,
        now: float,
        q: np.ndarray | None,
        qd: np.ndarray | None,
        estimator: ObjectEstimator,
        overrun: bool = False,
        tracker_lost: str | None = None,
        rotation=None,
    ) -> TaskOutput | None:
        """One control cycle at time ``now``.

        Returns None until the first joint state.

        ``tracker_lost``: why the tracker is known to be gone (its node died: the middleware's
        liveliness watchdog), or None. Then no sample counts as fresh: a grasp, or the wait at
        home, goes to TARGET_LOST at once instead of after ``lost_timeout``. ``rotation``: the
        rotation filter (:class:`~geograsp_controller.rotation_filter.RotationFilter`) that
        tracks a body with a grasp frame; without its orientation such a body is not tracked.
        """
        self.body_frame.rotation_source = rotation
        if q is None:
            return None
        self._begin_cycle(now, q, overrun)
        fresh, lost_reason = self.health.check(
            now,
            estimator,
            tracker_lost,
            holding=self.state in (CLOSING_HAND, CARRY_HOME),
            approaching=self.state == DYNAMIC_GRASP and not self.fingers.closing,
        )
        close: bool | None = None
        if self.state in (END, OVERRUN_ABORT, IK_FAILURE, ESTOP):
            self.setpoint.brake()  # from the last valid setpoint, within the acceleration limits
        elif self.state == JOINT_TRACKING:
            if self.setpoint.move_towards(self._home):
                self._go(HOME, "at the home pose: waiting for the object", now)
        elif self.state == HOME:
            self._wait_at_home(now, q, qd, estimator, fresh, tracker_lost)
        elif self.state == TARGET_LOST:
            self._wait_while_lost(now, q, qd, estimator)
        elif self.state == HOLD:
            self.setpoint.brake()
            if not np.any(self.setpoint.qd):
                self._go(JOINT_TRACKING, "at rest after a given-up grasp: moving home", now)
        elif self.state in (DYNAMIC_GRASP, CLOSING_HAND):
            close = self._grasp_cycle(now, q, qd, estimator, fresh, lost_reason)
        elif self.state == CARRY_HOME:
            verdict = self.carry.step(now, self.setpoint, self.body_frame, estimator)
            if verdict is not None:
                self.result = SUCCESS if verdict.held else FAILED
                self._go(END, verdict.text, now)
        if (
            self.state != DYNAMIC_GRASP
        ):  # joint-space motion: the desired grasp point follows the setpoint
            self._desired = grasp_point_pose(self.arm, self.setpoint.q)
        return TaskOutput(
            self.setpoint.q.copy(),
            self.setpoint.qd.copy(),
            self.setpoint.qdd.copy(),
            self._desired.copy(),
            close,
            self.state,
            self.reason,
            *self.fingers.command(now),
        )

    def _begin_cycle(self, now: float, q: np.ndarray, overrun: bool) -> None:
        """Start a cycle: the first setpoint at the measured joints, the cycle's dt, overruns.

        The time since the previous cycle is longer than the period when cycles were late (at
        most 10 periods). Sustained overruns end the task (OVERRUN_ABORT).
        """
        if self.setpoint.q is None:
            self.setpoint.q = q.copy()
            self.t_start = now
            if self.state == SENSOR_INIT:
                self._go(JOINT_TRACKING, "joint states received: moving to the home pose", now)
        self.setpoint.dt = (
            min(max(now - self._last_now, self.period), 10 * self.period)
            if self._last_now is not None
            else self.period
        )
        self._last_now = now
        sustained = self._overruns.count(overrun, self.config.max_overrun_fraction)
        if sustained and self.state not in (END, OVERRUN_ABORT, ESTOP):
            self._go(OVERRUN_ABORT, self._overruns.summary(), now)
            self.result = ABORTED

    def _wait_at_home(self, now, q, qd, estimator, fresh: bool, tracker_lost: str | None) -> None:
        """HOME: hold the home pose until the object approaches, then start the grasp."""
        self.setpoint.move_towards(self._home)
        if tracker_lost is not None:
            self._lost_at_home = True
            self._go(TARGET_LOST, tracker_lost, now)
        elif fresh and estimator.ready() and self.body_frame.rotation_known():
            self._start_if_approaching(now, q, qd, estimator)

    def _wait_while_lost(self, now, q, qd, estimator) -> None:
        """TARGET_LOST: brake and hold; once the tracker is healthy again, start or go home."""
        self.setpoint.brake()  # decelerate within the acceleration limits, then hold
        if not (
            self.health.valid_streak >= self.config.reacquire_samples
            and estimator.ready()
            and self.body_frame.rotation_known()
        ):
            return
        if not self._start_if_approaching(now, q, qd, estimator) and self._lost_at_home:
            self._lost_at_home = False
            self._go(
                HOME,
                f"tracker healthy again ({self.health.valid_streak} cycles of valid samples): "
                "waiting for the object",
                now,
            )

    def _start_if_approaching(self, now, q, qd, estimator: ObjectEstimator) -> bool:
        """Start a grasp if the object approaches (:meth:`.GraspStart.approaching`); True if so."""
        body = self.body_frame.at(now, estimator)
        sigma = estimator.reported_velocity_sigma()
        if not self.starter.approaching(body.grasp, self.setpoint.q, sigma):
            return False
        self._start_grasp(now, q, qd, body, estimator)
        return True

    def _start_grasp(
        self, now, q, qd, body, estimator: ObjectEstimator | None = None
    ) -> None:
        """Start the grasp that :meth:`.GraspStart.plan` accepts, else say why none can."""
        if isinstance(body, KinematicState):
            body = BodyState(body, body)
        plan = self.starter.plan(body, estimator, self.setpoint.q, self.setpoint.qd)
        if isinstance(plan, str):
            self.reason = plan
            return
        self.grasp.begin(plan, now, surface_moves=self.approach is not None)
        self._lost_at_home = False
        self._go(DYNAMIC_GRASP, f"object approaching: {plan.name} started{plan.note}", now)

    def _grasp_cycle(
        self, now, q, qd, estimator: ObjectEstimator, fresh: bool, lost_reason: str
    ) -> bool | None:
        """DYNAMIC_GRASP and CLOSING_HAND: one cycle of the map; True/False: close/open the hand.

        The thesis's loop: the object's state now (the smooth velocity: the one the hand must
        match), its approach coordinate against the surface (moved by the approach), the map's
        desired grasp point (or the object itself at and past the surface), IK onto joint
        setpoints; the hand told to close ``close_lead`` s ahead; contact on the first cycle at or
        past the surface.
        """
        if not fresh:
            self._go(TARGET_LOST, lost_reason, now)
            if self.state == TARGET_LOST and self.fingers.closing:
                self.result = FAILED
            return None
        body = self.body_frame.at(now, estimator, smooth_velocity=True)
        obj, dt = body.grasp, self.setpoint.dt
        surface = self.grasp.surface_state(now)  # where the approach has moved the grasp surface
        s, sd, sdd = self.surface.approach(obj.position, obj.velocity, obj.acceleration, surface)
        if self.state == CLOSING_HAND:
            self._closing(now, body, min(s, 0.0))
            return None
        self.reason = self.grasp.steer_approach(now, body, sd + surface.rate) or self.reason
        if self.fingers.closing and sd > 0 and self.state == DYNAMIC_GRASP:
            self._bounced(now, q, qd, body, s)
            return None
        if s > 0:
            target = self.grasp.controller.desired(obj, dt, surface)
            self._last_target = target
        else:
            target = obj  # at or past the surface: the hand moves with the object
        orientation = self.hand_turn.desired(body.frame, s, sd, sdd)
        tracked = self._track(target, s, orientation)
        if (
            s > 0
            and (not tracked or self.setpoint.jump_time > 2 * dt)
            and self._switch_to_cubic(obj, now)
        ):
            tracked = self._track(self.grasp.controller.desired(obj, dt, surface), s, orientation)
        if not tracked:
            return self._track_failed(now, s)
        short = self.grasp.hand_short_of(obj, self.setpoint.q) if s <= 0 else 0.0
        if short and self.state == DYNAMIC_GRASP:
            why = f"the surface reached the object with the hand {short * 1e3:.0f} mm short of it"
            return self._give_up(now, why)
        close = None
        t_c = time_to_contact(s, sd, sdd) if s > 0 else 0.0
        catch = self.setpoint.near_speed_limit()  # the hand will not match the object in time
        lead = self.config.catch_close_lead if catch else self.config.close_lead
        if not self.fingers.closing and (s <= 0 or (t_c is not None and t_c <= lead)):
            self.fingers.close(now, math.inf if catch else self.config.finger_closing_speed)
            close = True
        if self.state == DYNAMIC_GRASP and s <= 0:
            self._contact(now, q, qd, body, target)
        return close

    def _closing(self, now: float, body: BodyState, s: float) -> None:
        """CLOSING_HAND: the hand on the object, then braking (:class:`HandClosing`); carry."""
        closing, reason = self.closing, self.reason  # a failed follow only brakes: same state
        closing.following = closing.follows(now) and self._track(
            body.grasp, s, self.hand_turn.desired(body.frame, s, 0.0, 0.0)
        )
        self.reason = reason
        if not closing.following:
            self.setpoint.brake()
        if closing.closed(now):
            where = self.carry.begin(self.setpoint.q, body.grasp.position[2])
            self._go(CARRY_HOME, f"hand closed: carrying the object {where}", now)

    def _bounced(self, now, q, qd, body: BodyState, s: float) -> None:
        """Take a bounce as the contact: close the hand and brake (no chase out of the workspace).

        The object touched the hand and bounced before a cycle saw it on the surface.
        """
        self._report_contact(now, q, qd, body, math.nan)
        self._close(now, f"contact (the object bounced {s * 1e3:.0f} mm off the surface)", False)
        self.setpoint.brake()

    def _track_failed(self, now: float, s: float) -> bool | None:
        """Give the grasp up, or fail it, when the setpoint cannot follow the map.

        The map's target had no IK solution, neared a singularity or stayed out of catch-up. With
        an approach the task schedules, the object wandered off the path the start checks
        saw (a walk's turn): the surface is given up before contact (the fingers, if already
        closing, open again: False) and the grasp tried again from home (HOLD). Otherwise
        IK_FAILURE.
        """
        self.reason += f" (object {s * 1e3:.0f} mm from the grasp surface)"
        if self.approach is None:
            self._go(IK_FAILURE, self.reason, now)
            self.result = FAILED
            return None
        return self._give_up(now, self.reason)

    def _give_up(self, now: float, why: str) -> bool | None:
        """Give a scheduled approach's grasp up before contact: HOLD, then home to try again.

        The fingers, if already closing, open again (False: the hand's command).
        """
        reopen = self.fingers.closing
        self.fingers.open()
        self.grasp.stop_approach()
        again = "; the hand opens again" if reopen else ""
        why += f": grasp given up before contact{again}; braking, then home to try again"
        self._go(HOLD, why, now)
        return False if reopen else None

    def _contact(self, now, q, qd, body: BodyState, target: KinematicState) -> None:
        """Report the contact on the first cycle at or past the surface, and close the hand.

        The acceleration error: the last commanded one before the surface against the object's.
        """
        obj = body.grasp
        last = self._last_target or target
        error = float(np.linalg.norm(last.acceleration - obj.acceleration))
        self._report_contact(now, q, qd, body, error)
        self._close(now, self.contact.describe(body.frame is not None))

    def _close(self, now: float, contact: str, follow: bool = True) -> None:
        """Go to CLOSING_HAND at ``now``; ``follow``: unless the fingers caught the object."""
        self.closing.begin(now, follow and not self.fingers.caught)
        self._go(CLOSING_HAND, f"{contact}; closing the hand", now)

    def _switch_to_cubic(self, obj: KinematicState, now: float) -> bool:
        """Restart the approach with the cubic when the quintic's path became infeasible.

        From the current object and commanded hand states, once per grasp
        (:meth:`ActiveGrasp.switch_to_cubic`). True if it switched.
        """
        if not self.grasp.quintic_running:
            return False  # no hand state to compute: only the quintic falls back
        hand = grasp_point_state(self.arm, self.setpoint.q, self.setpoint.qd)
        if not self.grasp.switch_to_cubic(obj, hand, now, self.reason):
            return False
        self.setpoint.jump_time = 0.0
        return True
