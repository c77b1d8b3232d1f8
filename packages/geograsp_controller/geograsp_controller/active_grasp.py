"""The grasp under way: the controller that drives it and where the approach has moved the surface.

A grasp starts from a :class:`~geograsp_controller.grasp_start.StartPlan` (its controller,
initialized, and the grasp surface's state at the start). While it runs, the surface moves on from
that state (:meth:`ActiveGrasp.surface_state`, with an approach the task schedules and steers each
cycle: :class:`~geograsp_controller.approach_schedule.ApproachSchedule`), and a quintic
whose path became infeasible falls back to the cubic once per grasp
(:meth:`ActiveGrasp.switch_to_cubic`: the controllers are memoryless, so a new one starts cleanly
from the current object and hand states). No ROS; units m, s.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from geograsp_core.arm_model import ArmModel
from geograsp_core.surfaces import RESTING, GraspSurface, SurfaceState

from .approach_schedule import ApproachSchedule
from .body_frame import BodyState
from .geometric import GeometricController, GeometricControllerError, KinematicState
from .grasp_start import StartPlan, grasp_point_pose
from .orientation import HandTurn
from .setpoint_shaping import REACH_EDGE_MARGIN
from .start_checks import beyond_reach


@dataclass
class ActiveGrasp:
    """The controller of the (last) grasp on ``surface``, its gains, and its fallbacks.

    With an approach, also where it has moved the surface and whether the hand can meet the
    object: ``arm`` and ``hand_turn`` (the task's) place the hand as it would meet the object,
    ``contact_tolerance`` (m, the task's ``approach_contact_tolerance``) is how far from the
    object the hand may meet it.
    """

    surface: GraspSurface
    arm: ArmModel | None = None
    hand_turn: HandTurn | None = None
    contact_tolerance: float = 0.045
    controller: object | None = None  # the catch controller, initialized; None before a start
    gains: object | None = None  # its initialize() result
    started_with: str | None = None  # the controller the grasp started with
    started_method: str = ""  # its gains' method (quintic-tangential-cubic, ...); "" replanners
    switched: bool = False  # it fell back to the cubic since the start
    switches: list[tuple[float, str]] = field(default_factory=list)  # (time s, why), every grasp
    # the approach moving the grasp surface since the grasp started; None: the surface rests
    schedule: ApproachSchedule | None = None

    def begin(self, plan: StartPlan, now: float, surface_moves: bool) -> None:
        """Start the grasp ``plan`` at ``now`` (``surface_moves``: an approach moves it)."""
        self.controller, self.gains = plan.controller, plan.gains
        self.started_with, self.started_method = plan.name, plan.method
        self.switched = False
        self.schedule = (
            ApproachSchedule(plan.closing_speed, now, plan.surface) if surface_moves else None
        )

    def stop_approach(self) -> None:
        """Give the surface's approach up: it rests again until the next start."""
        self.schedule = None

    def steer_approach(self, now: float, body: BodyState, object_rate: float) -> str | None:
        """Steer the approach from ``now`` on: close on the object while the hand can reach it.

        ``object_rate``: the object's rate along the surface normal (m/s). Within reach: the
        hand, waiting at the edge of its reach if it must, would be within
        ``contact_tolerance`` of ``body``'s grasp pose as it would meet it (the hand captures an
        object a little beyond the edge). :meth:`.ApproachSchedule.steer`; no-op without an
        approach. Returns what the task's reason becomes when the surface starts or stops
        holding its distance, else None.
        """
        schedule = self.schedule
        if schedule is None:
            return None
        turn = self.hand_turn
        at_contact = turn.pose(body.grasp.position, 0.0, turn.desired(body.frame, 0.0, 0.0, 0.0))
        margin = REACH_EDGE_MARGIN - self.contact_tolerance
        was_held = schedule.held
        schedule.steer(now, object_rate, not beyond_reach(at_contact, self.arm, margin))
        if schedule.held == was_held:
            return None
        if schedule.held:
            return "the object is out of the hand's reach: the surface holds its distance"
        return "the object is back within the hand's reach: the surface closes on it again"

    def hand_short_of(self, obj: KinematicState, q: np.ndarray) -> float:
        """Return how far (m) the hand commanded at joints ``q`` is from ``obj``, if too far.

        0 within ``contact_tolerance``, or without an approach (the thesis's surface is met
        where the hand is).
        """
        if self.schedule is None:
            return 0.0
        short = float(np.linalg.norm(grasp_point_pose(self.arm, q)[:3, 3] - obj.position))
        return short if short > self.contact_tolerance else 0.0

    def surface_state(self, now: float) -> SurfaceState:
        """Return the grasp surface's state at ``now``: where the approach has moved it.

        At rest where its specification puts it without an approach, or before a grasp starts.
        """
        if self.schedule is None:
            return RESTING
        return self.schedule.state(now)

    def used(self) -> str:
        """Return what drove the (last) grasp, "" when none started.

        Its controller, "(tangential cubic)" when the quintic took the cubic's tangential rows, "->
        geometric-cubic" when it fell back mid-grasp.
        """
        used = self.started_with or ""
        if self.started_method == "quintic-tangential-cubic":
            used += " (tangential cubic)"
        return used + (" -> geometric-cubic" if self.switched else "")

    @property
    def quintic_running(self) -> bool:
        """Whether the geometric quintic drives the grasp (so it may still fall back)."""
        controller = self.controller
        return isinstance(controller, GeometricController) and controller.order == "quintic"

    def switch_to_cubic(
        self, obj: KinematicState, hand: KinematicState, now: float, why: str
    ) -> bool:
        """Restart the approach with the cubic when the quintic's path became infeasible.

        ``obj``: the object's grasp point now; ``hand``: the commanded grasp point; ``why``: what
        made the path infeasible (IK failed, or the joints lag the solution at their speed
        limits). Once per grasp, and only from the quintic; True if it switched.
        """
        if not self.quintic_running:
            return False
        cubic = GeometricController(self.surface, "cubic")
        try:
            gains = cubic.initialize(obj, hand, self.surface_state(now))
        except GeometricControllerError:
            return False
        self.controller, self.gains = cubic, gains
        self.switches.append((now, f"quintic -> cubic: {why}"))
        self.switched = True
        return True
