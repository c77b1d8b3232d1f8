"""Headless trials: the in-process task loop grasps like the node graph, deterministically."""

from pathlib import Path

import numpy as np
import pytest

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


def test_the_trial_the_nodes_and_config_yaml_give_every_parameter_one_default():
    """The trial, the nodes and config/*.yaml give every parameter one default.

    Pass: every value in config/<node>.yaml is the default its node declares, and every node
    parameter a default TrialConfig sets (graph_parameters) is that node's declared default too,
    but the controller, which the node takes from the scenario unless told (the trial's is the
    task's default).
    """
    import importlib

    import yaml

    from geograsp_controller.grasp_task import TaskConfig
    from geograsp_evaluation.trial import graph_parameters

    modules = {
        "sarcos_sim": "sarcos_sim.sim_node",
        "optotrak_bridge": "optotrak_bridge.bridge_node",
        "ir_proximity": "ir_proximity.ir_node",
        "geograsp_controller": "geograsp_controller.controller_node",
        "recorder": "geograsp_recorder.recorder_node",
    }
    declared = {
        node: {spec.name: spec.default for spec in importlib.import_module(module).PARAMS}
        for node, module in modules.items()
    }
    checked = 0
    for path in sorted((SCENARIOS.parent).glob("*.yaml")):
        for node, body in yaml.safe_load(path.read_text()).items():
            if not (isinstance(body, dict) and "ros__parameters" in body):
                continue
            for name, value in body["ros__parameters"].items():
                assert name in declared[node], f"{path.name}: {node} declares no {name}"
                assert value == declared[node][name], f"{path.name}: {node}.{name}"
                checked += 1
    assert checked >= 20  # the five node files were read
    for node, values in graph_parameters(TrialConfig()).items():
        for name, value in values.items():
            if (node, name) == ("geograsp_controller", "controller"):
                assert value == TaskConfig.controller and declared[node][name] == ""
                continue
            assert value == declared[node][name], f"TrialConfig: {node}.{name}"


def test_the_fingers_close_on_a_ball_that_the_hand_moves_with():
    """The fingers close on a ball that the hand moves with.

    Pass: on the default parabola (a ball arriving at about 0.9 m/s) the hand closes at the
    contact and moves on with the ball while the fingers close: the joint commands take the
    fingers from open to closed at ``finger_closing_speed`` (10 rad/s: 0.04 rad per 4 ms cycle),
    and at the fingers' first touch the hand is within 25 mm/s of the true ball, and within 2x the
    task's contact mismatch (+ 5 mm/s). A hand braking at the contact instead
    (``closing_follow_time`` 0) meets it at over 100 mm/s.
    """
    scenario = load_scenario(SCENARIOS / "parabola.yaml")
    moving = run_trial(scenario, seed=3, arm=ARM, keep_commands=True)
    assert moving.result == "SUCCESS", moving.failure
    angles = np.array([c.positions[len(ARM.joint_names)] for _, c in moving.extra["commands"]])
    closing = angles[np.argmax(angles > 0.0):]
    assert closing[0] == pytest.approx(0.04) and closing[-1] == ARM.hand.finger_close_angle
    assert np.all(np.diff(closing) >= 0.0) and np.all(np.diff(closing) <= 0.04 + 1e-9)
    assert moving.touch_velocity_error < 0.025
    assert moving.touch_velocity_error < 2.0 * moving.velocity_error + 0.005
    braking = run_trial(
        scenario, seed=3, arm=ARM, config=TrialConfig(task_params=(("closing_follow_time", 0.0),))
    )
    assert braking.touch_velocity_error > 0.1
