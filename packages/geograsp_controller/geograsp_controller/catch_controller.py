"""The role every catch controller plays for the task: :class:`CatchController`.

The geometric controllers (:class:`~geograsp_controller.geometric.GeometricController`, memoryless)
and the replanners (:class:`~geograsp_controller.replanning.Replanner`,
:class:`~geograsp_controller.replanning. RuckigReplanner`, which keep a plan between cycles) all
implement it, so the task drives any of them the same way.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

from .geometric import KinematicState


@runtime_checkable
class CatchController(Protocol):
    """A map from the object's current state to the desired state of the hand's grasp point.

    M, m/s, m/s^2, base frame.
    """

    def initialize(self, obj: KinematicState, robot: KinematicState) -> object:
        """Start a grasp from the object's and the grasp point's states at t0.

        Returns what the controller computed for it (the geometric gains; None for a replanner).
        Raises GeometricControllerError when the start is invalid.
        """

    def desired(self, obj: KinematicState, dt: float) -> KinematicState:
        """Return the desired grasp-point state for the object's state now.

        ``dt`` (s) is the control period (a replanner advances its plan by it; the geometric map
        does not use it).
        """
