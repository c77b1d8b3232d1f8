"""Monte Carlo harness: families, parallel campaigns (processes, Dask), report, replay, Ctrl-C."""

import json
import signal
import subprocess
import sys
import time

import pytest

from geograsp_core.arm_model import load_arm_model
from geograsp_evaluation.campaign import run_campaign
from geograsp_evaluation.families import FAMILIES, sample_trial, trial_seed
from geograsp_evaluation.report import summarize, wilson_interval, write_report

HOME = load_arm_model().home


def _cli(*args, **kwargs):
    return [sys.executable, "-m", "geograsp_bringup.cli", "evaluate", *args]


def test_every_family_samples_a_valid_deterministic_scenario_shared_by_all_controllers():
    for family in FAMILIES:
        seed = trial_seed(0, family, 3)
        a = sample_trial(family, "geometric-quintic", seed, HOME)
        b = sample_trial(family, "replan-ruckig", seed, HOME)
        assert a.scenario == b.scenario and a.config == b.config  # paired comparison
        assert a.to_dict() == sample_trial(family, "geometric-quintic", seed, HOME).to_dict()
        scenario, config = a.build()
        assert scenario.motion.state(0.5).position.shape == (3,)
        assert len(config.initial_q) == 7
    assert trial_seed(0, "drop", 1) != trial_seed(0, "drop", 2) != trial_seed(1, "drop", 1)
    with pytest.raises(ValueError, match="unknown family"):
        sample_trial("juggling", "geometric-quintic", 1)


def test_wilson_interval_matches_the_textbook_values():
    lo, hi = wilson_interval(0, 10)
    assert lo == pytest.approx(0.0, abs=1e-12) and hi == pytest.approx(0.2775, abs=1e-4)
    lo, hi = wilson_interval(99, 100)
    assert lo == pytest.approx(0.9455, abs=1e-4) and hi == pytest.approx(0.9982, abs=1e-4)


def test_parallel_and_dask_campaigns_give_the_serial_outcomes_and_a_full_report(tmp_path):
    """Parallel and dask campaigns give the serial outcomes and a full report.

    Pass: 2 trials (two families, two controllers) give identical results (all but the timings)
    serially, on 2 local processes and on a local Dask cluster of 2 worker processes; the report
    has summary.json with the documented keys (the fingers' first touch and the trials whose
    measured joint speed exceeded its limit among them), report.md with the first touch beside the
    contact, PNGs, and no safety violation.
    """
    specs = [
        sample_trial(f, c, trial_seed(0, f, 0), HOME)
        for f, c in (("parabola", "geometric-quintic"), ("drop", "geometric-cubic"))
    ]
    key = lambda rec: (rec["spec"]["family"], rec["spec"]["controller"])  # noqa: E731
    serial = sorted(run_campaign(specs, 1, "serial", progress=False).records, key=key)
    processes = sorted(run_campaign(specs, 2, "process", progress=False).records, key=key)
    dask = sorted(run_campaign(specs, 2, "dask", progress=False).records, key=key)
    timing = ("cycle_time_p50", "cycle_time_p99", "wall_time")
    strip = lambda rec: {k: v for k, v in rec["result"].items() if k not in timing}  # noqa: E731
    for a, b, c in zip(serial, processes, dask):
        assert strip(a) == strip(b) == strip(c)
    summary = write_report(tmp_path, serial, {"seed": 0, "jobs": 1, "backend": "serial"})
    entry = summary["geometric-quintic"]["parabola"]
    for k in (
        "trials",
        "successes",
        "success_rate",
        "ci95",
        "position_error_p95_m",
        "velocity_error_median_m_s",
        "cycle_time_p99_s",
        "peak_joint_velocity_ratio_max",
        "peak_torque_ratio_max",
        "joint_speed_excursions",
        "touch_velocity_error_median_m_s",
        "safety_violations",
        "failure_causes",
    ):
        assert k in entry
    for rec in serial:  # measured joint speed above its limit: counted per trial
        e = summary[rec["spec"]["controller"]][rec["spec"]["family"]]
        assert e["joint_speed_excursions"] == int(rec["result"]["peak_joint_velocity_ratio"] > 1)
    assert json.loads((tmp_path / "summary.json").read_text()) == summary
    report = (tmp_path / "report.md").read_text()
    assert "Success rate" in report and "## The fingers' first touch" in report
    assert (tmp_path / "success_rates.png").stat().st_size > 5000
    assert all(e["safety_violations"] == 0 for c in summary.values() for e in c.values())
    assert summarize([]) == {}


def _evaluate_parabola(out, controllers: str, *more: str) -> subprocess.CompletedProcess:
    """Run ``geograsp evaluate`` on one parabola trial per controller into ``out``."""
    return subprocess.run(
        _cli(
            "--trials",
            "1",
            "--families",
            "parabola",
            "--controllers",
            controllers,
            *more,
            "--out",
            str(out),
            "--no-progress",
        ),
        capture_output=True,
        text=True,
        timeout=300,
    )


def test_evaluate_command_writes_trials_that_replay_identically(tmp_path, capsys):
    run = _evaluate_parabola(tmp_path, "geometric-quintic,replan-cv")
    assert run.returncode == 0, run.stderr
    files = sorted(tmp_path.glob("trials/parabola/*/trial-*.json"))
    assert len(files) == 2
    replay = subprocess.run(
        _cli("--replay", str(files[0])), capture_output=True, text=True, timeout=120
    )
    assert replay.returncode == 0, replay.stdout + replay.stderr
    assert "replay identical to the stored result" in replay.stdout
    from geograsp_bringup.cli import main as geograsp

    code = geograsp(
        ["evaluate", "--trials", "1", "--families", "parabola,juggling", "--out", str(tmp_path)]
    )
    err = capsys.readouterr().err
    assert code == 2 and "juggling" in err and "Traceback" not in err


def test_a_task_parameter_reaches_every_trial_is_recorded_and_replays(tmp_path, capsys):
    """A task parameter reaches every trial is recorded and replays.

    Pass: --task-param max_time_to_contact=0.01 (start only 10 ms before contact: never) makes the
    parabola trial time out waiting at HOME; meta.json, the report and the trial file record it,
    and the trial replays identically from its file. An unknown name, a non-numeric value and a
    parameter the controller node lacks (with --through-graph) give exit 2 with the reason, no
    traceback.
    """
    run = _evaluate_parabola(
        tmp_path, "geometric-cubic", "--task-param", "max_time_to_contact=0.01"
    )
    assert run.returncode == 0, run.stderr
    assert json.loads((tmp_path / "meta.json").read_text())["task_params"] == {
        "max_time_to_contact": 0.01
    }
    assert "`max_time_to_contact = 0.01`" in (tmp_path / "report.md").read_text()
    [trial] = tmp_path.glob("trials/parabola/geometric-cubic/trial-*.json")
    record = json.loads(trial.read_text())
    assert record["spec"]["config"]["task_params"] == [["max_time_to_contact", 0.01]]
    assert (
        record["result"]["result"] == "PENDING"
        and "timed out in HOME" in record["result"]["failure"]
    )
    replay = subprocess.run(
        _cli("--replay", str(trial)), capture_output=True, text=True, timeout=120
    )
    assert replay.returncode == 0 and "replay identical" in replay.stdout, (
        replay.stdout + replay.stderr
    )
    from geograsp_bringup.cli import main as geograsp

    for bad, reason in (  # checked before any trial runs: in this process
        (["--task-param", "close_leed=0.03"], "unknown task parameter 'close_leed'"),
        (["--task-param", "close_lead=soon"], "'soon' is not a finite float"),
        (["--task-param", "reacquire_samples=2.5"], "is not a finite int"),
        (
            ["--task-param", "closing_time=0.3", "--through-graph", "1"],
            "closing_time not a parameter of the controller node",
        ),
    ):
        code = geograsp(
            ["evaluate", "--trials", "1", "--families", "parabola", "--out", str(tmp_path), *bad]
        )
        err = capsys.readouterr().err
        assert code == 2 and reason in err and "Traceback" not in err, err


def test_ctrl_c_keeps_the_finished_trials_and_reports_them(tmp_path):
    """Ctrl c keeps the finished trials and reports them.

    Pass: SIGTERM (as Ctrl-C) after the first trial file appears: exit 130, report.md and
    summary.json cover the trials whose files exist, and none is lost.
    """
    proc = subprocess.Popen(
        _cli(
            "--trials",
            "20",
            "--families",
            "drop",
            "--controllers",
            "geometric-cubic",
            "--out",
            str(tmp_path),
            "--no-progress",
            "--jobs",
            "2",
        ),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + 120
    while not list(tmp_path.glob("trials/drop/*/trial-*.json")) and time.monotonic() < deadline:
        time.sleep(0.2)
    proc.send_signal(signal.SIGTERM)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    summary = json.loads((tmp_path / "summary.json").read_text())
    reported = summary["geometric-cubic"]["drop"]["trials"]
    written = len(list(tmp_path.glob("trials/drop/*/trial-*.json")))
    assert 1 <= reported <= written < 20
    assert "interrupted" in out


def test_failure_causes_name_the_state_and_the_reason():
    """Failure causes name the state and the reason.

    Pass: a timed-out trial's cause names the state it waited in and its reason's head (not text
    from inside the reason); an END failure that lost the object and an abort are counted by their
    kind.
    """
    from geograsp_evaluation.report import failure_cause

    jumped = (
        "timed out in TARGET_LOST after 2.20 s (the object jumped away from its tracked motion"
        " (the estimate restarted after 10 outliers in a row))"
    )
    assert (
        failure_cause({"result": "PENDING", "failure": jumped})
        == "timed out in TARGET_LOST (the object jumped away from its tracked motion)"
    )
    refused = (
        "timed out in HOME after 2.20 s (cannot start the grasp: geometric-cubic: its hand path"
        " needs sarcos_joint_2 at 1.69x its speed limit 0.01 s ahead (allowed: 1.00x))"
    )
    assert (
        failure_cause({"result": "PENDING", "failure": refused})
        == "timed out in HOME (cannot start the grasp)"
    )
    assert (
        failure_cause(
            {
                "result": "FAILED",
                "failure": (
                    "END: home with the object 75.9 mm from the grasp point: the object was lost"
                ),
            }
        )
        == "object lost before home"
    )
    assert (
        failure_cause(
            {"result": "FAILED", "failure": "IK_FAILURE: IK failed: no in-limit solution"}
        )
        == "IK_FAILURE"
    )


def test_running_trials_through_the_graph_says_which_one_runs_before_it_runs(
    capsys, monkeypatch
):
    """Running trials through the graph says which one runs before it runs.

    Pass: `_through_graph` (evaluate --through-graph K) prints, on stderr and before the first
    graph run starts, how many trials go through the graph and which trial comes now (family,
    controller, seed); the graph run is given that trial's scenario and seed.
    """
    import geograsp_bringup.launch as launch

    from geograsp_evaluation import cli

    seed = trial_seed(0, "parabola", 1)
    record = {"spec": sample_trial("parabola", "geometric-cubic", seed, HOME).to_dict()}
    seen = {}

    class Reached(Exception):
        pass

    def graph_run(args, timeout=0.0):
        seen["err"] = capsys.readouterr().err
        seen["args"] = args
        raise Reached

    monkeypatch.setattr(launch, "run_runner", graph_run)
    with pytest.raises(Reached):
        cli._through_graph([record], 1)
    assert "running 1 of the trials through the node graph" in seen["err"]
    assert f"through the graph (1 of 1): parabola geometric-cubic seed {seed} ..." in seen["err"]
    assert seen["args"][seen["args"].index("--seed") + 1] == str(seed)
