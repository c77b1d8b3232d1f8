"""Shipped scenarios are grasped through the node graph exactly as in process.

A scenario of each kind is grasped through the node graph (run.py, over topics, in lockstep), and
the graph gives exactly the in-process trial of the same scenario and seed: a release under
physics (the drop) and a turning body met in orientation (the box); the default throw's run is
test_runner.py's shared recorded run, held to its trial there. That every
shipped scenario is grasped is the in-process test's
(``packages/geograsp_evaluation/test/test_shipped_scenarios.py``); ``bench/scenarios_graph.py``
runs every one of them through the graph against its trial.
"""

from __future__ import annotations

import json
import math

import pytest

from geograsp_bringup.launch import run_runner
from geograsp_core.arm_model import load_arm_model
from geograsp_core.scenario import load_scenario
from geograsp_evaluation.trial import run_trial

pytestmark = pytest.mark.graph

ARM = load_arm_model()
# one of each kind the graph carries differently: a ball the script lets go (physics from the
# release, IR fixes near contact), a body seen as a rigid pose and met in orientation (the default
# throw: test_runner.py)
THROUGH_THE_GRAPH = ["drop", "box_conveyor"]


@pytest.mark.parametrize("name", THROUGH_THE_GRAPH)
def test_scenario_is_grasped_through_the_graph_as_in_process(tmp_path, name, scenario_dir):
    """Scenario is grasped through the graph as in process.

    Pass: run.py --stop-at-end exits 0 with result SUCCESS, the task went through DYNAMIC_GRASP,
    CLOSING_HAND and CARRY_HOME to END, the contact position error is under 2 cm; and the
    in-process trial of the same scenario and seed has the same transitions at the same simulated
    times, with the same reasons, and contact errors equal to 1e-9, or not measured in both (a
    bounce's acceleration: NaN in the trial, null in the report; lockstep: the graph differs
    from it only in transport). A body that turns (a box, a bar, a bottle) is also met in
    orientation: the simulator's ground truth at the fingers' first touch has the hand within
    5 mm and 3 deg of its grasp frame and 0.1 rad/s of its angular velocity, the task's contact
    report is within 3 deg and 0.1 rad/s and equals the in-process trial's, and the body is held
    at the end.
    """
    path = scenario_dir / f"{name}.yaml"
    report = tmp_path / "r.json"
    result = run_runner(
        [
            "--scenario",
            str(path),
            "--no-record",
            "--quiet",
            "--stop-at-end",
            "--report",
            str(report),
        ],
        timeout=300,
    )
    assert result.returncode == 0, result.output[-2500:]
    data = json.loads(report.read_text())
    assert data["result"] == "SUCCESS" and data["time_mode"] == "lockstep"
    assert data["states"][-4:] == ["DYNAMIC_GRASP", "CLOSING_HAND", "CARRY_HOME", "END"]
    assert data["position_error_m"] < 0.02
    scenario = load_scenario(path)
    trial = run_trial(scenario, seed=scenario.seed, arm=ARM)
    assert [tuple(t) for t in data["transitions"]] == [tuple(t) for t in trial.transitions]
    assert data["position_error_m"] == pytest.approx(trial.position_error, rel=1e-9, abs=1e-9)
    assert data["velocity_error_mps"] == pytest.approx(trial.velocity_error, rel=1e-9, abs=1e-9)
    if math.isnan(trial.acceleration_error):  # a bounce taken as the contact: not measured
        assert data["acceleration_error_mps2"] is None
    else:
        assert data["acceleration_error_mps2"] == pytest.approx(
            trial.acceleration_error, rel=1e-9, abs=1e-9
        )
    touch = data["touch"]
    assert touch is not None and touch["position_error_mm"] < 5.0
    if scenario.object.grasp_frame is not None:
        assert touch["orientation_error_deg"] < 3.0
        assert touch["angular_velocity_error_radps"] < 0.1
        assert data["orientation_error_rad"] < math.radians(3.0)
        assert data["angular_velocity_error_radps"] < 0.1
        assert trial.extra["held_at_end"]
        assert data["orientation_error_rad"] == pytest.approx(
            trial.orientation_error, rel=1e-9, abs=1e-9
        )
        assert data["angular_velocity_error_radps"] == pytest.approx(
            trial.angular_velocity_error, rel=1e-9, abs=1e-9
        )
        assert touch["angular_velocity_error_radps"] == pytest.approx(
            trial.touch_angular_velocity_error, rel=1e-3, abs=1e-4
        )


def test_unreachable_scenario_fails_with_a_reason(tmp_path, scenario_dir):
    """Unreachable scenario fails with a reason.

    Pass: a ball passing 1.5 m away never starts a grasp: run.py exits 1 (finished, no grasp), the
    report says PENDING, and every node exited 0.
    """
    text = (
        (scenario_dir / "parabola.yaml")
        .read_text()
        .replace("start: [0.45, 0.05, 0.75]", "start: [1.95, 0.05, 0.75]")
    )
    far = tmp_path / "far.yaml"
    far.write_text(text)
    report = tmp_path / "r.json"
    result = run_runner(
        [
            "--scenario",
            str(far),
            "--no-record",
            "--quiet",
            "--duration",
            "1.0",
            "--report",
            str(report),
        ],
        timeout=120,
    )
    data = json.loads(report.read_text())
    assert result.returncode == 1, result.output[-2000:]
    assert data["result"] == "PENDING" and all(c == 0 for c in data["exit_codes"].values())
