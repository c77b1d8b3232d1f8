"""The approach the task schedules, on its own: the surface's rate steered cycle by cycle."""

from __future__ import annotations

import numpy as np
import pytest

from geograsp_controller.approach_schedule import SURFACE_RAMP, ApproachSchedule
from geograsp_core.surfaces import RECEDING_DEADBAND, SurfaceState

START = SurfaceState(displacement=0.02, rate=0.15)


def _run(schedule: ApproachSchedule, steers, t_end: float, dt: float = 0.004):
    """Steer every ``dt`` s with ``steers(t) -> (object_rate, within_reach)``; the states seen."""
    states = []
    for t in np.arange(schedule.start_time, t_end, dt):
        states.append((t, schedule.state(t)))
        schedule.steer(t, *steers(t))
    return states


def test_unsteered_the_surface_moves_on_at_its_start_rate():
    """Unsteered, the surface moves on at its start rate.

    Pass: 0.5 s after the start the state is the start state 0.5 s ahead (constant rate, no
    acceleration); asking twice for one instant gives the same state.
    """
    schedule = ApproachSchedule(0.15, 1.0, START)
    assert schedule.state(1.5) == START.ahead(0.5) == schedule.state(1.5)


def test_the_surface_closes_on_a_receding_object_at_the_closing_speed():
    """The surface closes on a receding object at the closing speed (less the deadband).

    Pass: an object leaving the surface at 0.11 m/s along its normal (a Columbia path rising
    at 3x speed): once the rate has ramped (at SURFACE_RAMP), the surface moves at 0.15 m/s plus
    the object's rate less RECEDING_DEADBAND, so the object's approach coordinate falls at the
    closing speed less the deadband; an object within the deadband (0.02 m/s, an estimate's
    noise) or arriving (-0.3 m/s) leaves the surface at its closing speed.
    """
    schedule = ApproachSchedule(0.15, 0.0, START)
    states = _run(schedule, lambda t: (0.11, True), 0.5)
    ramp_time = (0.11 - RECEDING_DEADBAND) / SURFACE_RAMP
    late = [state for t, state in states if t > ramp_time + 0.01]
    expected = 0.15 + 0.11 - RECEDING_DEADBAND
    assert all(state.rate == pytest.approx(expected) and state.acceleration == 0.0
               for state in late)  # fmt: skip
    assert 0.11 - late[-1].rate == pytest.approx(-(0.15 - RECEDING_DEADBAND))
    for rate in (0.02, -0.3):
        other = ApproachSchedule(0.15, 0.0, START)
        assert _run(other, lambda t: (rate, True), 0.5)[-1][1].rate == pytest.approx(0.15)


def test_the_surface_holds_its_distance_while_the_object_is_beyond_reach_and_resumes():
    """The surface holds its distance while the object is beyond reach, and resumes after.

    Pass: with the object beyond the hand's reach from 0.2 to 0.6 s, the rate falls to 0 (an
    object moving in the surface's plane) and the displacement stops growing; after, the rate
    comes back to the closing speed. Throughout, the rate changes by at most SURFACE_RAMP * dt a
    cycle and the displacement by the rate's integral: delta and delta' continuous, delta''
    bounded by the ramp.
    """
    dt = 0.004
    schedule = ApproachSchedule(0.15, 0.0, START)
    states = _run(schedule, lambda t: (0.0, not 0.2 <= t < 0.6), 1.0, dt)
    rate = {round(t, 3): state.rate for t, state in states}
    assert rate[0.1] == pytest.approx(0.15) and rate[0.552] == 0.0 and rate[0.9] == 0.15
    held = [state.displacement for t, state in states if 0.4 <= t < 0.6]
    assert max(held) - min(held) < 1e-12
    rates = np.array([state.rate for _, state in states])
    displacement = np.array([state.displacement for _, state in states])
    accelerations = np.array([state.acceleration for _, state in states])
    assert np.all(np.abs(np.diff(rates)) <= SURFACE_RAMP * dt + 1e-12)
    assert np.all(np.abs(accelerations) <= SURFACE_RAMP)
    midpoint = 0.5 * (rates[1:] + rates[:-1]) * dt  # the rate integrated (kinks within a cycle)
    assert np.allclose(np.diff(displacement), midpoint, atol=SURFACE_RAMP * dt * dt)
    assert schedule.target_rate == 0.15 and not schedule.held


@pytest.mark.parametrize("closing, ramp", [(0.0, 1.0), (-0.1, 1.0), (float("nan"), 1.0),
                                           (0.15, 0.0)])  # fmt: skip
def test_a_schedule_without_a_positive_closing_speed_or_ramp_is_refused(closing, ramp):
    """A schedule without a positive closing speed or ramp is refused.

    Pass: ValueError naming the value.
    """
    with pytest.raises(ValueError, match="must be positive"):
        ApproachSchedule(closing, 0.0, START, ramp)
