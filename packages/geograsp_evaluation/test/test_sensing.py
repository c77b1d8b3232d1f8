"""Sensing conditions as an evaluation axis: a tracker's rate and delay, and what goes with it."""

from __future__ import annotations

import dataclasses
import json

import pytest

from geograsp_core.arm_model import load_arm_model
from geograsp_evaluation.families import sample_trial, trial_seed
from geograsp_evaluation.sensing import SENSING, family_label, sensing_condition
from geograsp_evaluation.trial import estimator_config, graph_parameters, run_trial

ARM = load_arm_model()


def _spec(family: str, sensing: str, index: int = 0):
    spec = sample_trial(family, "geometric-quintic", trial_seed(0, family, index), ARM.home)
    return dataclasses.replace(spec, sensing=sensing)


def test_a_condition_sets_the_trials_tracker_estimator_and_timeout_and_the_graph_gets_them():
    """A condition sets the trial's tracker, estimator and timeout, and the graph gets them.

    Pass: the same trial under columbia-5hz samples at 5 Hz with 0.14 s of latency and no jitter,
    its filters' jerk sigmas are 0.05, the task's lost_timeout is 0.6 s and the family's own lift
    stays; the node parameters of its graph run carry each of them (bridge and controller); the
    scenario (path, seed) is the one of the default condition, and only the default is reported
    under the plain family name.
    """
    base, slow = _spec("columbia-chord", "optotrak"), _spec("columbia-chord", "columbia-5hz")
    _, config = slow.build()
    assert slow.scenario == base.scenario and slow.seed == base.seed
    assert (config.sample_rate, config.latency, config.latency_jitter) == (5.0, 0.14, 0.0)
    assert dict(config.estimator_params) == {"jerk_sigma": 0.05, "steady_jerk_sigma": 0.05}
    assert dict(config.task_params) == {"lift_height": 0.08, "lost_timeout": 0.6}
    params = graph_parameters(config)
    assert params["optotrak_bridge"]["sample_rate"] == 5.0
    assert params["optotrak_bridge"]["latency"] == 0.14
    assert params["geograsp_controller"]["jerk_sigma"] == 0.05
    assert params["geograsp_controller"]["lost_timeout"] == 0.6
    assert base.label == "columbia-chord" and slow.label == "columbia-chord@columbia-5hz"
    assert family_label("parabola", "columbia-5hz") == "parabola@columbia-5hz"
    assert json.loads(json.dumps(slow.to_dict()))["sensing"] == "columbia-5hz"


def test_unknown_conditions_and_estimator_settings_are_refused_by_name():
    """Unknown conditions and estimator settings are refused by name.

    Pass: an unknown condition names the known ones; an estimator field that is not a node
    parameter (so a graph could not run it), a value out of its declared range and a non-number
    each raise ValueError naming the field.
    """
    with pytest.raises(ValueError, match="optotrak"):
        sensing_condition("kinect")
    with pytest.raises(ValueError, match="nis_window"):
        estimator_config([("nis_window", 10)])
    with pytest.raises(ValueError, match="jerk_sigma"):
        estimator_config([("jerk_sigma", 0.0)])
    with pytest.raises(ValueError, match="steady_jerk_sigma"):
        estimator_config([("steady_jerk_sigma", "fast")])
    assert estimator_config([("jerk_sigma", 0.05)]).jerk_sigma == 0.05


def test_a_slow_path_seen_at_five_hertz_with_delay_is_grasped_lifted_and_held():
    """A slow path seen at five hertz with delay is grasped, lifted and held.

    Pass: Columbia's chord under columbia-5hz (the pose 0.14 s late, every 0.2 s): the grasp
    succeeds and the object, lifted 8 cm, is still held 2 s later (the peers' criterion). The
    verdict at the lift target waits for a sample taken there: judged on the lagging estimate,
    the same trial ended "the object was lost" with the object held in the hand.
    """
    scenario, config = _spec("columbia-chord", "columbia-5hz").build()
    result = run_trial(scenario, scenario.seed, config, arm=ARM)
    assert result.result == "SUCCESS", result.failure
    assert result.lifted_and_held


def test_every_condition_has_a_description_for_the_report():
    """Every condition has a description for the report.

    Pass: each registered condition has a non-empty description and is found by its name.
    """
    for name, condition in SENSING.items():
        assert condition.description and sensing_condition(name) is condition


def test_evaluate_runs_each_trial_under_each_condition_and_reports_them_apart(tmp_path, capsys):
    """Evaluate runs each trial under each condition and reports them apart.

    Pass: ``--sensing optotrak,columbia-5hz`` runs the same parabola trial under both; its trial
    files, the summary and the report keep them apart (``parabola``, ``parabola@columbia-5hz``),
    the report names the conditions, and meta.json describes them; an unknown condition exits 2
    naming it, without a traceback.
    """
    from geograsp_bringup.cli import main as geograsp

    args = ["evaluate", "--trials", "1", "--families", "parabola", "--no-progress"]
    code = geograsp(
        args + ["--controllers", "geometric-quintic", "--sensing", "optotrak,columbia-5hz",
                "--out", str(tmp_path)]
    )  # fmt: skip
    assert code == 0
    files = sorted(p.relative_to(tmp_path).parts[1] for p in tmp_path.glob("trials/*/*/*.json"))
    assert files == ["parabola", "parabola@columbia-5hz"]
    stored = json.loads(next(tmp_path.glob("trials/parabola@*/*/*.json")).read_text())
    plain = json.loads(next(tmp_path.glob("trials/parabola/*/*.json")).read_text())
    assert stored["spec"]["sensing"] == "columbia-5hz"
    assert stored["spec"]["seed"] == plain["spec"]["seed"]
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert set(summary["geometric-quintic"]) == {"parabola", "parabola@columbia-5hz"}
    assert "`columbia-5hz`: " in (tmp_path / "report.md").read_text()
    assert set(json.loads((tmp_path / "meta.json").read_text())["sensing"]) == {
        "optotrak",
        "columbia-5hz",
    }
    capsys.readouterr()
    code = geograsp(args + ["--sensing", "kinect", "--out", str(tmp_path / "bad")])
    err = capsys.readouterr().err
    assert code == 2 and "kinect" in err and "Traceback" not in err
