"""The grasp under way on its own: its controller, the surface's approach, the cubic fallback."""

from __future__ import annotations

import numpy as np

from geograsp_controller.active_grasp import ActiveGrasp
from geograsp_controller.geometric import GeometricController, KinematicState
from geograsp_controller.grasp_start import StartPlan
from geograsp_core.surfaces import RESTING, PlaneSurface, SurfaceState

SURFACE = PlaneSurface(np.array([0.0, 0.0, 1.0]), 0.5)
OBJECT = KinematicState.of((0.6, 0.0, 0.9), (0.0, 0.0, -1.0))
HAND = KinematicState.of((0.5, 0.1, 0.6))


def _plan(order: str, method: str = "", surface: SurfaceState = RESTING) -> StartPlan:
    controller = GeometricController(SURFACE, order)
    gains = controller.initialize(OBJECT, HAND, surface)
    return StartPlan(f"geometric-{order}", controller, gains, method, surface, "", surface.rate)


def test_a_quintic_falls_back_to_the_cubic_once_and_says_so():
    """The quintic falls back to the cubic once per grasp; a cubic never does.

    Pass: after the switch the controller is a cubic whose gains start from the states given, the
    fallback is recorded with its reason and time, and ``used`` says "-> geometric-cubic"; a second
    switch, or one from a cubic, is refused; a new start clears the flag but keeps the record.
    """
    grasp = ActiveGrasp(SURFACE)
    assert grasp.used() == ""
    grasp.begin(_plan("quintic", "quintic-tangential-cubic"), now=1.0, surface_moves=False)
    assert grasp.used() == "geometric-quintic (tangential cubic)"
    assert grasp.switch_to_cubic(OBJECT, HAND, 1.2, "IK failed")
    assert grasp.controller.order == "cubic" and grasp.gains is not None
    assert grasp.switches == [(1.2, "quintic -> cubic: IK failed")]
    assert grasp.used() == "geometric-quintic (tangential cubic) -> geometric-cubic"
    assert not grasp.switch_to_cubic(OBJECT, HAND, 1.3, "again")
    grasp.begin(_plan("cubic"), now=2.0, surface_moves=False)
    assert not grasp.switch_to_cubic(OBJECT, HAND, 2.1, "a cubic")
    assert grasp.used() == "geometric-cubic" and len(grasp.switches) == 1


def test_the_surface_moves_on_from_its_start_state_only_with_an_approach():
    """With an approach the surface moves on from its state at the start; without, it rests.

    Pass: before a start and without an approach the state is RESTING; with one, 0.5 s after the
    start it is the start state 0.5 s ahead; given up, it rests again.
    """
    grasp = ActiveGrasp(SURFACE)
    assert grasp.surface_state(5.0) is RESTING
    moving = SurfaceState(displacement=0.1, rate=0.2)
    grasp.begin(_plan("cubic", surface=moving), now=1.0, surface_moves=True)
    ahead = grasp.surface_state(1.5)
    assert np.isclose(ahead.displacement, 0.1 + 0.2 * 0.5) and ahead.rate == 0.2
    grasp.stop_approach()
    assert grasp.surface_state(1.5) is RESTING
    grasp.begin(_plan("cubic", surface=moving), now=1.0, surface_moves=False)
    assert grasp.surface_state(1.5) is RESTING
