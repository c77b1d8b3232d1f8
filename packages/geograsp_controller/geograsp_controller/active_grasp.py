"""The grasp under way: the controller that drives it and where the approach has moved the surface.

A grasp starts from a :class:`~geograsp_controller.grasp_start.StartPlan` (its controller,
initialized, and the grasp surface's state at the start). While it runs, the surface moves on from
that state (:meth:`ActiveGrasp.surface_state`, with an approach the task schedules), and a quintic
whose path became infeasible falls back to the cubic once per grasp
(:meth:`ActiveGrasp.switch_to_cubic`: the controllers are memoryless, so a new one starts cleanly
from the current object and hand states). No ROS; units m, s.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from geograsp_core.surfaces import RESTING, GraspSurface, SurfaceState

from .geometric import GeometricController, GeometricControllerError, KinematicState
from .grasp_start import StartPlan


@dataclass
class ActiveGrasp:
    """The controller of the (last) grasp on ``surface``, its gains, and its fallbacks."""

    surface: GraspSurface
    controller: object | None = None  # the catch controller, initialized; None before a start
    gains: object | None = None  # its initialize() result
    started_with: str | None = None  # the controller the grasp started with
    started_method: str = ""  # its gains' method (quintic-tangential-cubic, ...); "" replanners
    switched: bool = False  # it fell back to the cubic since the start
    switches: list[tuple[float, str]] = field(default_factory=list)  # (time s, why), every grasp
    # the grasp surface's state when the grasp started, and that time (s); None: it rests
    _surface_start: tuple[float, SurfaceState] | None = None

    def begin(self, plan: StartPlan, now: float, surface_moves: bool) -> None:
        """Start the grasp ``plan`` at ``now`` (``surface_moves``: an approach moves it)."""
        self.controller, self.gains = plan.controller, plan.gains
        self.started_with, self.started_method = plan.name, plan.method
        self.switched = False
        self._surface_start = (now, plan.surface) if surface_moves else None

    def stop_approach(self) -> None:
        """Give the surface's approach up: it rests again until the next start."""
        self._surface_start = None

    def surface_state(self, now: float) -> SurfaceState:
        """Return the grasp surface's state at ``now``: where the approach has moved it.

        At rest where its specification puts it without an approach, or before a grasp starts.
        """
        if self._surface_start is None:
            return RESTING
        t0, state = self._surface_start
        return state.ahead(now - t0)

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
