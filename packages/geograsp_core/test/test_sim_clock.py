"""The simulator's step clock and its pace against the wall, without ROS."""

from __future__ import annotations

import pytest

from geograsp_core.sim_clock import SimPace, StepClock, StepClockError


def test_the_step_clock_counts_whole_nanoseconds_and_refuses_periods_between_steps():
    """Steps are whole nanoseconds; a rate or a period that falls between steps is refused.

    Pass: 1 kHz gives 1 ms steps, step 250 at 0.25 s; 4 ms is 4 steps and no delay is 0; 3 MHz
    (333.3 ns) and a 2.5 ms period on 1 ms steps raise StepClockError naming what was asked.
    """
    clock = StepClock.from_rate(1000.0)
    assert clock.dt_ns == 1_000_000 and clock.time(250) == 0.25
    assert clock.step_at(4_000_000) == 4 and clock.steps_in(0.004, "period") == 4
    assert clock.delay_steps(0.0, "delay") == 0
    with pytest.raises(StepClockError, match="no whole-nanosecond"):
        StepClock.from_rate(3e6)
    with pytest.raises(StepClockError, match="frame_rate"):
        clock.steps_in(0.0025, "frame_rate")
    with pytest.raises(StepClockError, match="not on a physics step"):
        clock.step_at(1_500_000)


def test_the_pace_measures_the_achieved_factor_over_windows_and_holds_to_its_cap():
    """The achieved real-time factor is measured over windows; a capped run is told to wait.

    Pass: within the first 50 ms window the factor stays 0; after it, 0.1 simulated s in 0.2 wall
    s is 0.5; with a cap of 1, 0.3 simulated s after 0.1 wall s is 0.2 s ahead, and after 0.4 wall
    s not ahead; without a cap never ahead; a restart measures from there.
    """
    pace = SimPace(cap=1.0, wall=10.0)
    assert pace.measure(10.01, 0.05) == 0.0
    assert pace.measure(10.2, 0.1) == pytest.approx(0.5)
    assert pace.ahead(10.1, 0.3) == pytest.approx(0.2)
    assert pace.ahead(10.4, 0.3) == 0.0
    assert SimPace(cap=0.0, wall=10.0).ahead(10.0, 5.0) == 0.0
    pace.restart(20.0, 1.0)
    assert pace.ahead(20.0, 1.5) == pytest.approx(0.5)
