"""The role every catch controller plays for the task: :class:`CatchController`.

The geometric controllers (:class:`~geograsp_controller.geometric.GeometricController`, memoryless)
and the replanners (:class:`~geograsp_controller.replanning.Replanner`,
:class:`~geograsp_controller.replanning.RuckigReplanner`, which keep a plan between cycles) all
implement it, so the task drives any of them the same way, a grasp surface it moves included.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

from geograsp_core.surfaces import RESTING, SurfaceState

from .geometric import KinematicState


@runtime_checkable
class CatchController(Protocol):
    """A map from the object's current state to the desired state of the hand's grasp point.

    Positions in m, velocities in m/s, accelerations in m/s^2, the base frame. ``surface`` is the
    grasp surface's own state (:class:`~geograsp_core.surfaces.SurfaceState`: where the task has
    moved it; at rest by default).
    """

    def initialize(
        self, obj: KinematicState, robot: KinematicState, surface: SurfaceState = RESTING
    ) -> object:
        """Start a grasp from the object's and the grasp point's states at t0.

        Returns what the controller computed for it (the geometric gains; None for a replanner).
        Raises GeometricControllerError when the start is invalid.
        """

    def desired(
        self, obj: KinematicState, dt: float, surface: SurfaceState = RESTING
    ) -> KinematicState:
        """Return the desired grasp-point state for the object's state now.

        ``dt`` (s) is the control period (a replanner advances its plan by it; the geometric map
        does not use it).
        """
