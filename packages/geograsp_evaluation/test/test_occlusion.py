"""Marker occlusion during the approach, on the in-process task with the nodes' code."""

from pathlib import Path

import numpy as np

from geograsp_core.arm_model import load_arm_model
from geograsp_core.scenario import load_scenario
from geograsp_evaluation.trial import TrialConfig, run_trial

SCENARIO = Path(__file__).resolve().parents[3] / "config" / "scenarios" / "parabola.yaml"
ARM = load_arm_model()


def test_a_200_ms_occlusion_mid_approach_is_predicted_through_and_the_grasp_succeeds():
    """A 200 ms occlusion mid approach is predicted through and the grasp succeeds.

    Pass: every marker hidden for 200 ms starting 0.2 s into the approach (the grasp starts near
    0.45 s): no TARGET_LOST (the filter predicts), every setpoint finite and in limits, the desired
    grasp point never moves more than 2 cm between two 4 ms cycles (measured: 14 mm, the drift of
    the prediction, taken in once) (no jump when the samples return: innovation gating and a filter
    that kept predicting), and the grasp succeeds within 1 cm.
    """
    result = run_trial(
        load_scenario(SCENARIO), seed=4, config=TrialConfig(dropout=(0.65, 0.2)), arm=ARM
    )
    assert result.result == "SUCCESS", result.failure
    assert "TARGET_LOST" not in result.states
    assert result.nonfinite_setpoints == 0 and result.limit_violations == 0
    assert result.max_desired_step < 0.02
    assert result.position_error < 0.01


def test_an_occlusion_beyond_the_limit_holds_and_reacquires_only_after_valid_samples():
    """Pass: hidden for 0.6 s (limit 0.25 s).

    TARGET_LOST within 0.25 s plus one period of the last sample; the arm decelerates and holds (no
    setpoint outside the limits); a new approach starts only after the samples return (at least 20
    valid samples later).
    """
    start, length = 0.65, 0.6
    result = run_trial(
        load_scenario(SCENARIO), seed=4, config=TrialConfig(dropout=(start, length)), arm=ARM
    )
    lost = [t for t, _, to, _ in result.transitions if to == "TARGET_LOST"]
    assert lost and start + 0.25 - 0.005 <= lost[0] <= start + 0.25 + 0.01
    assert result.nonfinite_setpoints == 0 and result.limit_violations == 0
    after = [t for t, frm, to, _ in result.transitions if frm == "TARGET_LOST"]
    assert all(t >= start + length + 20e-3 for t in after)
    assert np.isfinite(result.max_desired_step)
