"""Every shipped scenario is grasped in process (its run through the graph is the same trial)."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from geograsp_core.arm_model import load_arm_model
from geograsp_core.scenario import load_scenario
from geograsp_evaluation.trial import run_trial

SCENARIOS = Path(__file__).resolve().parents[3] / "config" / "scenarios"
ARM = load_arm_model()
GRASPED = [
    "parabola",
    "sinusoid_low",
    "sinusoid_high",
    "hand_held_3d",
    "csv_replay",
    "conveyor",
    "drop",
    "box_conveyor",
    "bar_spinning",
    "bottle_tumbling",
    "planar_walk",
]


@pytest.mark.parametrize("name", GRASPED)
def test_shipped_scenario_is_grasped(name):
    """Shipped scenario is grasped.

    Pass: the trial of the scenario with its own seed ends SUCCESS through DYNAMIC_GRASP,
    CLOSING_HAND and CARRY_HOME to END, with the contact position error under 2 cm and the true
    hand within 5 mm of the object at the fingers' first touch; no setpoint leaves the limits. A
    body that turns (a box, a bar, a bottle) is also met in orientation: at the first touch within
    3 deg of its grasp frame and 0.1 rad/s of its angular velocity, at the task's contact within
    3 deg and 0.1 rad/s, and held at the end. (test/test_scenarios.py runs one of each kind
    through the graph and asserts it is this trial.)
    """
    scenario = load_scenario(SCENARIOS / f"{name}.yaml")
    trial = run_trial(scenario, seed=scenario.seed, arm=ARM)
    assert trial.result == "SUCCESS", trial.failure
    assert trial.states[-4:] == ["DYNAMIC_GRASP", "CLOSING_HAND", "CARRY_HOME", "END"]
    assert trial.position_error < 0.02
    assert trial.limit_violations == 0 and trial.nonfinite_setpoints == 0
    assert trial.touch_position_error < 5e-3
    if scenario.object.grasp_frame is not None:
        assert trial.touch_orientation_error < math.radians(3.0)
        assert trial.touch_angular_velocity_error < 0.1
        assert trial.orientation_error < math.radians(3.0)
        assert trial.angular_velocity_error < 0.1
        assert trial.extra["held_at_end"]
