"""The role every catch controller plays for the task: :class:`CatchController`.

The geometric controllers (:class:`~geograsp_controller.geometric.GeometricController`, memoryless)
and the replanners (:class:`~geograsp_controller.replanning.Replanner`,
:class:`~geograsp_controller.replanning.RuckigReplanner`, which keep a plan between cycles) all
implement it, so the task drives any of them the same way, a grasp surface it moves included.

:func:`make_controller` is the one registry of them by name (:data:`CONTROLLERS`, the names the
scenario files, ``plan``, ``evaluate`` and the controller node accept): the task and ``plan`` build
their controllers there, so the two drive the same quintic.
"""

from __future__ import annotations

from typing import Callable, Protocol, runtime_checkable

from geograsp_core.scenario_schema import CONTROLLERS
from geograsp_core.surfaces import RESTING, GraspSurface, SurfaceState

from .geometric import GeometricController, GeometricControllerError, KinematicState
from .replanning import Replanner, RuckigReplanner

QUINTIC_MAX_TANGENTIAL_SWING = 0.005  # m: GeometricController max_tangential_swing by default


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


def _quintic(surface: GraspSurface, period: float, swing: float) -> CatchController:
    limit = swing if swing > 0 else None
    return GeometricController(surface, "quintic", max_tangential_swing=limit)


_FACTORIES: dict[str, Callable[[GraspSurface, float, float], CatchController]] = {
    "geometric-quintic": _quintic,
    "geometric-cubic": lambda surface, period, swing: GeometricController(surface, "cubic"),
    "replan-cv": lambda surface, period, swing: Replanner(surface, "cv"),
    "replan-ca": lambda surface, period, swing: Replanner(surface, "ca"),
    "replan-ruckig": lambda surface, period, swing: RuckigReplanner(surface, period),
}
assert tuple(_FACTORIES) == CONTROLLERS, "every named controller has one factory"


def make_controller(
    name: str,
    surface: GraspSurface,
    period: float,
    quintic_max_tangential_swing: float = QUINTIC_MAX_TANGENTIAL_SWING,
) -> CatchController:
    """Return the controller called ``name`` (one of :data:`CONTROLLERS`) for ``surface``.

    ``period`` (s): the control period, which Ruckig's replanner plans in. The quintic takes its
    tangential rows from the cubic when its sideways path strays more than
    ``quintic_max_tangential_swing`` (m) from the cubic's straight path in; 0 keeps the thesis's
    quintic. Raises GeometricControllerError for an unknown name.
    """
    try:
        factory = _FACTORIES[name]
    except KeyError:
        raise GeometricControllerError(
            f"unknown controller {name!r}; choose one of {', '.join(CONTROLLERS)}"
        ) from None
    return factory(surface, period, quintic_max_tangential_swing)
