"""When a grasp starts, and with which controller: the start gate and the start checks.

The task waits (HOME, TARGET_LOST) until :meth:`GraspStart.approaching` says the object heads for
the grasp surface soon enough (thesis 3.3's "object approaching"), then asks
:meth:`GraspStart.plan` for a start. A plan tries, for each state the surface could start in
(an approach's speeds, fastest first; or the resting surface), the configured controller (the
quintic, else the cubic when the object's acceleration is not known well), and accepts the first
whose hand path along the object's predicted motion stays within reach, IK and joint speeds
(:func:`~geograsp_controller.start_checks.predicted_path_problem`). It sets up the hand's turn
(:class:`~geograsp_controller.orientation.HandTurn`) and a body's nearest symmetric copy
(:class:`~geograsp_controller.body_frame.BodyFrame`) on the way. The result is a
:class:`StartPlan`, or the reasons why nothing could start.

Pure: no rclpy. ``config`` is the task's :class:`~.grasp_task.TaskConfig`. Units: m, s, rad.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from geograsp_core.arm_model import ArmModel
from geograsp_core.kinematics import jacobian, tool_pose
from geograsp_core.surfaces import RESTING, Approach, GraspSurface, SurfaceState

from .body_frame import BodyFrame, BodyState, contact_time
from .catch_controller import make_controller
from .geometric import (
    GeometricController,
    GeometricControllerError,
    KinematicState,
    time_to_contact,
)
from .orientation import HandTurn
from .start_checks import PathLimits, PoseAhead, predicted_path_problem


def grasp_point_pose(arm: ArmModel, q: np.ndarray) -> np.ndarray:
    """Return the hand's grasp-point frame (4x4, base frame) at joints q (rad)."""
    return tool_pose(q, arm.hand.grasp_point, arm)


def grasp_point_twist(arm: ArmModel, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
    """Return the grasp point's twist (v m/s, w rad/s; base frame) at (q, qd): J(q) q'."""
    return jacobian(q, arm.hand.grasp_point[:3, 3], model=arm) @ qd


def grasp_point_state(arm: ArmModel, q: np.ndarray, qd: np.ndarray) -> KinematicState:
    """Return the hand's grasp point at joints q (rad) and rates qd (rad/s), base frame.

    Position (m) and velocity (m/s, J(q) q'); the acceleration is not known from them (0).
    """
    return KinematicState(
        grasp_point_pose(arm, q)[:3, 3], grasp_point_twist(arm, q, qd)[:3], np.zeros(3)
    )


@dataclass(frozen=True)
class StartPlan:
    """A grasp that can start now: what :meth:`GraspStart.plan` accepted."""

    name: str  # the controller's registry name
    controller: object  # the catch controller, initialized
    gains: object  # its initialize() result
    method: str  # the gains' method (e.g. quintic-tangential-cubic), "" for replanners
    surface: SurfaceState  # the surface's state the grasp starts with
    note: str  # what the start's transition says after "<name> started"
    closing_speed: float = 0.0  # m/s the approach closes on the object at; 0: no approach


class GraspStart:
    """The start gate and the start checks of one task (see the module docstring).

    ``body_frame`` and ``hand_turn`` are the task's own: a plan sets up the hand's turn and the
    body's copy for the grasp it starts.
    """

    def __init__(
        self,
        arm: ArmModel,
        surface: GraspSurface,
        config,
        period: float,
        approach: Approach | None,
        body_frame: BodyFrame,
        hand_turn: HandTurn,
    ) -> None:
        self.arm, self.surface, self.config, self.period = arm, surface, config, period
        self.approach, self.body_frame, self.hand_turn = approach, body_frame, hand_turn

    def planned_surfaces(
        self, q: np.ndarray, obj: KinematicState
    ) -> list[tuple[float, SurfaceState]]:
        """Return (closing speed m/s, state) the surface could start a grasp with, fastest first.

        The approach at each of its speeds, from where it starts (through the hand's grasp point
        at joints ``q``, or where the specification puts the surface), closing on ``obj`` at
        that speed (faster by the object's own rate away from the surface); without an
        approach, the resting surface alone (closing speed 0).
        """
        if self.approach is None:
            return [(0.0, RESTING)]
        hand = grasp_point_pose(self.arm, q)[:3, 3]
        object_rate = self.surface.approach(obj.position, obj.velocity, obj.acceleration)[1]
        return [
            (
                self.approach.speed * fraction,
                self.approach.start_state(self.surface, hand, fraction, object_rate),
            )
            for fraction in self.approach.slowdowns
        ]

    def approaching(self, obj: KinematicState, q: np.ndarray, velocity_sigma: float = 0.0) -> bool:
        """Return whether the object is far enough, heading for the surface, and soon there.

        -s' t_c / s >= min_start_speed (1 for an object coasting onto the surface; small near the
        apex of a throw, where the quintic's gains would be large). The approach speed must also
        exceed three times the reported velocity's sigma (m/s): a still object whose velocity is
        not yet known well (a filter just started, or fed in bursts after a stall) is not coming.
        With an approach, against the surface as a grasp starting now (the hand at ``q``) would
        move it (its fastest speed): it heads for the object, which need not move at all, once
        the reported velocity's sigma is at most ``approach_velocity_sigma``.
        """
        if self.approach is not None and velocity_sigma > self.config.approach_velocity_sigma:
            return False  # the surface would come anyway: wait until the object's motion is known
        surface = self.planned_surfaces(q, obj)[0][1]
        s, sd, sdd = self.surface.approach(obj.position, obj.velocity, obj.acceleration, surface)
        needed = max(self.config.min_approach_speed, 3.0 * velocity_sigma)
        if s <= self.config.min_approach_s or -sd < needed:
            return False  # too close, moving away, or still (estimate noise is not an approach)
        t_c = contact_time(s, sd, sdd)
        return (
            t_c is not None
            and t_c <= self.config.max_time_to_contact
            and -sd * t_c / s >= self.config.min_start_speed
        )

    def plan(
        self, body: BodyState, estimator, q: np.ndarray, qd: np.ndarray
    ) -> StartPlan | str:
        """Return the grasp that can start with the hand commanded at (q, qd), or why none can.

        With an approach, at the fastest of its speeds that works (:meth:`planned_surfaces`);
        ``estimator`` (None: the acceleration counts as known) says whether the object's
        acceleration is known well enough for the quintic.
        """
        known = (
            estimator is None
            or estimator.acceleration_known(self.config.max_acceleration_sigma)
        )
        problems: list[str] = []
        for closing, surface in self.planned_surfaces(q, body.grasp):
            before = len(problems)
            plan = self._plan_with(body, estimator, known, surface, problems, q, qd)
            if plan is not None:
                return replace(plan, closing_speed=closing)
            if self.approach is not None:  # which speed each refusal was at
                speed = f"at {surface.rate:.2f} m/s: "
                problems[before:] = [speed + problem for problem in problems[before:]]
        return "cannot start the grasp: " + "; ".join(problems)

    def _plan_with(
        self,
        body: BodyState,
        estimator,
        known: bool,
        surface: SurfaceState,
        problems: list[str],
        q: np.ndarray,
        qd: np.ndarray,
    ) -> StartPlan | None:
        """Return the grasp that starts with the surface in state ``surface``, or None.

        Appends why each controller it tried could not start to ``problems``.
        """
        obj = body.grasp
        body = self._aim_hand(body, known, surface, q, qd)
        hand = grasp_point_state(self.arm, q, qd)
        names = [self.config.controller]
        if self.config.controller == "geometric-quintic":
            names = ["geometric-quintic", "geometric-cubic"] if known else ["geometric-cubic"]
        tried = len(problems)
        for name in names:
            controller = make_controller(
                name, self.surface, self.period, self.config.quintic_max_tangential_swing
            )
            try:
                result = controller.initialize(obj, hand, surface)
            except GeometricControllerError as exc:
                problems.append(f"{name}: {exc}")
                continue
            if getattr(result, "method", "") == "quintic-least-norm" and len(names) > 1:
                # the object barely approaches yet (just released, or turning): the least-norm
                # quintic cannot match the start and swings wide; the cubic starts cleanly
                problems.append(
                    f"{name}: the approach is too slow for the quintic (least-norm gains)"
                )
                continue
            fallback_exists = name == "geometric-quintic" and len(names) > 1
            fraction = (
                self.config.quintic_speed_fraction
                if fallback_exists
                else self.config.cubic_speed_fraction
            )
            reach = self.predicted_reach_problem(
                controller,
                body,
                q,
                speed_fraction=fraction,
                surface=surface,
                acceleration_known=known or self.approach is None,
            )
            if reach:
                problems.append(f"{name}: {reach}")
                continue
            method = getattr(result, "method", "")
            note = self._note(name, result, method, problems[tried:], estimator, surface)
            return StartPlan(name, controller, result, method, surface, note)
        return None

    def _aim_hand(
        self, body: BodyState, known: bool, surface: SurfaceState, q: np.ndarray, qd: np.ndarray
    ) -> BodyState:
        """Set up how the hand turns during the grasp about to start; return the body to meet.

        A body with a grasp frame: its symmetric copy nearest the hand, and the rotation-vector
        map from the hand's rotation onto it. A ball: the least rotation that turns the hand's
        axis onto the surface normal. Also keeps the start's approach coordinate s0.
        """
        obj = body.grasp
        hand = grasp_point_pose(self.arm, q)[:3, :3].copy()
        s0, sd0, _ = self.surface.approach(obj.position, obj.velocity, obj.acceleration, surface)
        hand_rate = None
        if body.frame is not None:
            body = self.body_frame.nearest_copy(body, hand, known, surface)
            hand_rate = grasp_point_twist(self.arm, q, qd)[3:]
        self.hand_turn.start(
            hand, s0, sd0, self.surface.gradient(obj.position), body.frame, hand_rate
        )
        return body

    def _note(
        self, name: str, result, method: str, mine: list[str], estimator, surface: SurfaceState
    ) -> str:
        """Return what the start's transition says after "``name`` started".

        Why not the configured controller (``mine``: its refusals), the quintic's ``method``,
        the approach speed and distance, the surface's speed and the hand's turn.
        """
        s0, sd0 = self.hand_turn.s0, self.hand_turn.sd0
        note = (
            ""
            if name == self.config.controller
            else (
                f" (instead of {self.config.controller}: "
                + (
                    "; ".join(mine)
                    if mine
                    else "the object's acceleration is not known well enough"
                )
                + ")"
            )
        )
        if method == "quintic-tangential-cubic":
            note += (
                " (tangential rows cubic: the quintic's would swing"
                f" {1000 * result.tangential_swing:.0f} mm off the straight path in)"
            )
        sigma = (
            f", velocity sigma {estimator.reported_velocity_sigma():.3f}" if estimator else ""
        )
        note += f" (approach {-sd0:.2f} m/s{sigma}, {1000 * s0:.0f} mm from the surface"
        if self.approach is not None:
            note += f"; the surface moves at {surface.rate:.2f} m/s"
        turn = self.hand_turn.frame_turn_degrees()
        if turn is not None:
            note += f"; the hand turns {turn:.0f} deg onto the grasp frame"
        note += ")"
        return note

    def predicted_reach_problem(
        self,
        controller,
        body: BodyState,
        q: np.ndarray,
        samples: int = 20,
        speed_fraction: float = 1.0,
        coarse_samples: int = 5,
        surface: SurfaceState = RESTING,
        acceleration_known: bool = True,
    ) -> str | None:
        """Check the hand path along the object's predicted motion before committing.

        Follow the constant-acceleration prediction of the object (constant velocity when its
        acceleration is not known well: ``acceleration_known``) to the surface (moving on from
        ``surface``), and check the controller's hand path there from the joints ``q`` with
        :func:`~.start_checks.predicted_path_problem` (reach, IK, joint speeds within
        ``speed_fraction`` of the limits; ``samples`` points, a ``coarse_samples`` pass first).
        """
        if not isinstance(controller, GeometricController):
            return None
        acceleration, (s, sd, sdd) = self.body_frame.approach(body, acceleration_known, surface)
        t_c = time_to_contact(s, sd, sdd)
        if t_c is None:  # decelerating short of the surface: assume it keeps its speed
            t_c, acceleration = contact_time(s, sd, sdd), np.zeros(3)
        if t_c is None:
            return "no contact predicted"
        limits = PathLimits(
            self.config.reach_margin,
            self.config.velocity_margin,
            speed_fraction,
            self.config.start_joint_limit_margin,
        )
        return predicted_path_problem(
            self._pose_ahead(controller, body, acceleration, surface),
            t_c,
            q,
            self.arm,
            limits,
            samples,
            coarse_samples,
        )

    def _pose_ahead(
        self, controller, body: BodyState, acceleration: np.ndarray, surface: SurfaceState
    ) -> PoseAhead:
        """Return tau -> the grasp-point pose the controller commands tau s ahead (4x4, base).

        The object predicted at a constant ``acceleration``, the surface moving on from
        ``surface``; the hand's rotation as the grasp would turn it there.
        """

        def pose(tau: float) -> np.ndarray:
            ahead = self.body_frame.predicted(body, tau, acceleration)
            future = ahead.grasp
            surface_ahead = surface.ahead(tau)
            s_future, sd_future, sdd_future = self.surface.approach(
                future.position, future.velocity, future.acceleration, surface_ahead
            )
            T = np.eye(4)
            turn = self.hand_turn.desired(ahead.frame, max(s_future, 0.0), sd_future, sdd_future)
            T[:3, :3] = (
                turn.rotation if turn is not None else self.hand_turn.rotation(max(s_future, 0.0))
            )
            T[:3, 3] = controller.desired(future, None, surface_ahead).position
            return T

        return pose
