"""Headless trials: the in-process task loop grasps like the node graph, deterministically."""

from pathlib import Path

import numpy as np

from geograsp_core.arm_model import load_arm_model
from geograsp_core.scenario import load_scenario
from geograsp_evaluation.trial import TrialConfig, run_trial

SCENARIOS = Path(__file__).resolve().parents[3] / "config" / "scenarios"
ARM = load_arm_model()


def test_default_scenario_is_grasped_in_process_and_replays_exactly():
    """Default scenario is grasped in process and replays exactly.

    Pass: the parabola is grasped (SUCCESS through DYNAMIC_GRASP, CLOSING_HAND, CARRY_HOME, END)
    with a contact error under 1 cm (estimate and truth), IR fixes fused near contact, no setpoint
    outside the limits, and the same seed gives the same numbers.
    """
    scenario = load_scenario(SCENARIOS / "parabola.yaml")
    first = run_trial(scenario, seed=3, arm=ARM)
    assert first.result == "SUCCESS", first.failure
    assert first.states[-4:] == ["DYNAMIC_GRASP", "CLOSING_HAND", "CARRY_HOME", "END"]
    assert first.position_error < 0.01
    assert first.limit_violations == 0 and first.nonfinite_setpoints == 0
    assert first.ir_fused > 10  # the fingertip IR fixes near contact were fused
    assert first.true_position_error < 0.01  # and the hand met the true ball within 1 cm
    again = run_trial(load_scenario(SCENARIOS / "parabola.yaml"), seed=3, arm=ARM)
    assert again.position_error == first.position_error
    assert again.transitions == first.transitions


def test_a_long_marker_dropout_is_reported_as_target_lost():
    """A long marker dropout is reported as target lost.

    Pass: every marker hidden from 0.6 s (mid-approach; the grasp starts near 0.5 s) to the end:
    the task reports TARGET_LOST and never commands a non-finite setpoint.
    """
    scenario = load_scenario(SCENARIOS / "parabola.yaml")
    result = run_trial(
        scenario, seed=1, config=TrialConfig(dropout=(0.6, 5.0), duration=1.5), arm=ARM
    )
    assert "TARGET_LOST" in result.states
    assert result.nonfinite_setpoints == 0 and result.limit_violations == 0
    assert result.result != "SUCCESS"
    assert np.isfinite(result.cycle_time_p50)
