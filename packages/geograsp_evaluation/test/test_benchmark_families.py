"""The benchmark protocols' paths and families, the approach that meets them, user scenarios."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from geograsp_core.arm_model import load_arm_model
from geograsp_core.scenario import parse_scenario
from geograsp_evaluation import benchmark_paths as bp
from geograsp_evaluation.families import BENCHMARK_FAMILIES, sample_trial, trial_seed
from geograsp_evaluation.trial import run_trial

ARM = load_arm_model()
REPO = Path(__file__).resolve().parents[3]


def _motion(mapping: dict):
    scenario = {"grasp_surface": "plane:0,0,1,0.3", "object": {"motion": mapping}}
    return parse_scenario(scenario, Path("path.yaml")).motion


# the last six: walks that meet a corner head-on, where no allowed turn stays inside (they step
# back a line; drawn without stepping back they had no next line)
@pytest.mark.parametrize("seed", [*range(20), 504, 1069, 2622, 3403, 3552, 4997])
def test_a_planar_walk_has_dgbenchs_parameters(seed):
    """A planar walk has DGBench's parameters.

    Pass: from its seed, the same walk every time: 31 lines of 50 mm, 30 direction changes of
    20-130 deg, every point inside +-140 mm of the centre in a horizontal plane; the motion goes
    at the walk's speed (also through its 10 mm corners) and stays inside the square. Also for
    walks that run head-on into a corner of the square.
    """
    centre = (0.55, 0.1, 0.45)
    walk = bp.planar_walk(np.random.default_rng(seed), centre, 0.15)
    assert walk == bp.planar_walk(np.random.default_rng(seed), centre, 0.15)
    points = np.array(walk["points"])
    assert len(points) == bp.WALK_TURNS + 2 and np.all(points[:, 2] == 0.45)
    lines = np.diff(points, axis=0)
    assert np.allclose(np.linalg.norm(lines, axis=1), 0.05)
    cosines = np.sum(lines[1:] * lines[:-1], axis=1) / 0.05**2
    turns = np.degrees(np.arccos(np.clip(cosines, -1, 1)))
    assert np.all((turns >= 20 - 1e-9) & (turns <= 130 + 1e-9))
    assert np.all(np.abs(points[:, :2] - centre[:2]) <= 0.14 + 1e-12)
    motion = _motion(walk)
    for t in np.linspace(0.1, motion.length / 0.15 - 0.1, 200):  # corners cut the lines short
        state = motion.state(t)
        assert np.linalg.norm(state.velocity) == pytest.approx(0.15, rel=1e-6)
        assert np.all(np.abs(state.position[:2] - centre[:2]) <= 0.14 + 1e-9)


@pytest.mark.parametrize("kind", bp.COLUMBIA_KINDS)
def test_a_columbia_path_is_one_metre_of_its_kind(kind):
    """A Columbia path is one metre of its kind.

    Pass: every kind is 1 m long (to 1 %) and begins at its start point; the varying-speed chord
    ends at 0.6 of its speed; the varying-height one stays within 0.01-0.30 m of rise; the
    sinusoid swings 12.5 cm either side of its chord.
    """
    start = (0.55, 0.1, 0.45)
    mapping = bp.columbia_path(kind, np.random.default_rng(3), start, 0.03)
    motion = _motion(mapping)
    assert np.allclose(motion.state(0.0).position, start)
    if kind == "circle":
        assert 2 * math.pi * mapping["radius"] == pytest.approx(1.0)
        return
    assert motion.length == pytest.approx(1.0, rel=0.01)
    end = motion.length / 0.03 * 2  # long past the end (it slows down)
    if kind == "varying-speed":
        assert mapping["end_speed"] == pytest.approx(0.6 * 0.03)
        late = motion.state(motion.start_time + 0.999 * motion.length / (0.8 * 0.03))
        assert np.linalg.norm(late.velocity) < 0.8 * 0.03
    points = np.array(mapping["points"])
    if kind == "varying-height":
        rise = points[:, 2] - start[2]
        assert rise[0] == 0 and np.all((rise >= 0) & (rise <= 0.29 + 1e-12))
    if kind == "sinusoid":
        # its width across its axis: the narrowest over the directions in its plane
        angles = np.linspace(0.0, math.pi, 3601)
        normals = np.column_stack((-np.sin(angles), np.cos(angles)))
        width = min(np.ptp((points[:, :2] - points[0, :2]) @ n) for n in normals)
        assert width == pytest.approx(2 * 0.125, rel=0.01)
    assert np.linalg.norm(motion.state(end).velocity) == 0.0


def test_every_benchmark_family_samples_a_valid_scenario_with_an_approach():
    """Every benchmark family samples a valid scenario with an approach.

    Pass: each family's trial builds (the scenario passes its schema) with the approach that
    brings the grasp plane up to the object, the same for every controller (paired).
    """
    for family in BENCHMARK_FAMILIES:
        seed = trial_seed(0, family, 2)
        spec = sample_trial(family, "geometric-quintic", seed, ARM.home)
        assert spec.scenario == sample_trial(family, "replan-ruckig", seed, ARM.home).scenario
        scenario, _ = spec.build()
        assert scenario.approach is not None and scenario.approach.speed == 0.15


def test_a_walk_is_grasped_by_the_approach_and_waits_forever_without_it():
    """A walk is grasped by the approach and waits forever without it.

    Pass: a DGBench walk at 150 mm/s 0.15 m above the upturned hand never reaches the resting
    grasp plane at the hand (PENDING at home for the whole walk); with the approach (the plane
    brought up at 0.15 m/s) the same walk is grasped: SUCCESS, contact within 5 mm, the hand within
    150 mm/s of the true ball at the fingers' first touch, the ball held at the end. (The task's
    own contact velocity, against the estimate, can be far larger when contact falls on a corner
    of the walk, where the estimate lags: 0.75 m/s in this one.)
    """
    family = "planar-walk-150"
    spec = sample_trial(family, "geometric-quintic", trial_seed(0, family, 1))
    scenario, config = spec.build()
    resting = dict(spec.scenario)
    del resting["approach"]
    waiting = run_trial(parse_scenario(resting, Path("walk.yaml")), spec.seed, config, arm=ARM)
    assert waiting.result == "PENDING" and waiting.states[-1] == "HOME", waiting.failure
    met = run_trial(scenario, spec.seed, config, arm=ARM)
    assert met.result == "SUCCESS", met.failure
    assert met.position_error < 0.005 and met.touch_velocity_error < 0.15
    assert met.extra["held_at_end"]
    # the benchmarks' criterion (the families lift 8 cm and hold 2 s): lifted 7 cm, still held
    assert met.lifted_and_held and met.lift >= 0.07
    assert met.transitions[-1][3].startswith("lifted 80 mm with the object")
    assert waiting.lifted_and_held is False


def _walk_given_up(index: int, task_params=()):
    """Run the 200 mm/s walk of seed ``index``, commands kept: (result, states, HOLD's index)."""
    family = "planar-walk-200"
    spec = sample_trial(family, "geometric-quintic", trial_seed(0, family, index), ARM.home)
    scenario, config = spec.build()
    config = dataclasses.replace(config, task_params=tuple(config.task_params) + task_params)
    result = run_trial(scenario, spec.seed, config, arm=ARM, keep_commands=True)
    states = [to for _, _, to, _ in result.transitions]
    return result, states, states.index("HOLD")


def test_a_walk_that_leaves_the_reach_mid_grasp_is_given_up_and_grasped_on_a_second_try():
    """A walk that leaves the reach mid-grasp is given up and grasped on a second try.

    Pass: a 200 mm/s walk whose turn takes the hand's path out of IK reach before the hand closes
    (the start checks followed the prediction before the turn): the task goes to HOLD, brakes to
    rest within the arm's acceleration limits, goes home (JOINT_TRACKING, HOME) and starts again,
    and this second grasp succeeds and holds the ball lifted. No setpoint leaves the joint limits.
    """
    result, states, held = _walk_given_up(12)
    assert states[held - 1:held + 4] == [
        "DYNAMIC_GRASP", "HOLD", "JOINT_TRACKING", "HOME", "DYNAMIC_GRASP"
    ]  # fmt: skip
    assert "IK failed" in result.transitions[held][3]
    assert "grasp given up before contact" in result.transitions[held][3]
    assert result.result == "SUCCESS" and result.lifted_and_held, result.failure
    assert result.limit_violations == 0 and result.nonfinite_setpoints == 0
    t_hold = result.transitions[held][0]
    t_rest = result.transitions[held + 1][0]
    commands = [
        (step, c) for step, c in result.extra["commands"] if t_hold <= step / 1000 <= t_rest
    ]
    velocities = np.array([c.velocities[: len(ARM.max_velocity)] for _, c in commands])
    accelerations = np.abs(np.diff(velocities, axis=0)) / (4 / 1000)
    # within the limits (half of them in this walk: the setpoint keeps each joint able to stop
    # before its position limit, so the brake is never cut off there)
    assert np.all(accelerations <= ARM.max_acceleration * 1.05)
    assert not np.any(velocities[-1])


def test_fingers_told_to_close_open_again_when_the_walk_leaves_the_reach_before_contact():
    """Fingers told to close open again when the walk leaves the reach before contact.

    Pass: with the hand told to close 40 ms ahead of the contact (``close_lead``), a 200 mm/s walk
    turns out of IK reach after the fingers were told to close, at the surface: the task gives the
    grasp up (HOLD, "the hand opens again"), the joint commands carry the fingers open again from
    that cycle, and the arm comes to rest and goes home to try again (JOINT_TRACKING, HOME). (In
    this walk the fingers had already touched the ball, which its carrier then let go: it drops
    into the open hand, past the surface, and no second approach comes.)
    """
    result, states, held = _walk_given_up(58, (("close_lead", 0.04),))
    given_up = result.transitions[held]
    assert "the hand opens again" in given_up[3]
    assert states[held:held + 3] == ["HOLD", "JOINT_TRACKING", "HOME"], states
    fingers = ARM.hand.finger_targets
    opened = [
        c.positions[len(ARM.joint_names):] for step, c in result.extra["commands"]
        if step / 1000 == pytest.approx(given_up[0])
    ]  # fmt: skip
    assert opened and np.allclose(opened[0], fingers(False))
    assert not np.allclose(fingers(True), fingers(False))


def _columbia_rising(index: int):
    """Run the fast varying-height Columbia path of seed ``index``: its result."""
    family = "columbia-varying-height-3x"
    spec = sample_trial(family, "geometric-quintic", trial_seed(0, family, index), ARM.home)
    scenario, config = spec.build()
    return run_trial(scenario, spec.seed, config, arm=ARM)


def test_a_path_that_rises_away_from_the_surface_is_met_before_it_leaves_the_reach():
    """A path that rises away from the surface is met before it leaves the reach.

    Pass: a fast varying-height path whose ball rises at about 0.11 m/s (the grasp plane rises at
    0.15 m/s) is met within 1.5 s of the start, within 2 mm and 20 mm/s, and lifted and held:
    the surface closes on the receding ball at the approach's speed. (Rising at 0.15 m/s
    regardless, the surface met it 2.7 s after the start, beyond the reach, with the hand
    waiting at the edge 99 mm short of it: a contact that knocked the ball away.)
    """
    result = _columbia_rising(99)
    start = next(t for t in result.transitions if t[2] == "DYNAMIC_GRASP")
    contact = next(t for t in result.transitions if t[1] == "DYNAMIC_GRASP")
    assert contact[2] == "CLOSING_HAND", contact
    assert contact[0] - start[0] < 1.5, contact
    assert result.position_error < 0.002 and result.velocity_error < 0.02
    assert result.result == "SUCCESS" and result.lifted_and_held, result.failure


def _run_away(points):
    """Run a ball that leaves the home pose's neighbourhood along ``points`` at 0.3 m/s."""
    family = "columbia-chord-3x"
    spec = sample_trial(family, "geometric-quintic", trial_seed(0, family, 0), ARM.home)
    _, config = spec.build()
    away = {**spec.scenario, "duration": 4.0}
    motion = {"kind": "waypoints", "points": points, "speed": 0.3, "start_time": 0.3}
    away["object"] = {**away["object"], "motion": {**motion, "corner_radius": 0.02}}
    return run_trial(parse_scenario(away, Path("away.yaml")), spec.seed, config, arm=ARM)


def test_an_object_that_leaves_the_reach_for_good_is_waited_for_and_not_met():
    """An object that leaves the reach for good is waited for, not met.

    Pass: a ball that runs 0.4 m out (x 0.95 m) just after the grasp starts and stays there: the
    surface holds its distance, no contact is declared, and the trial ends PENDING in
    DYNAMIC_GRASP saying that the object is out of the hand's reach.
    """
    result = _run_away([[0.55, 0.10, 0.45], [0.95, 0.10, 0.45]])
    assert [to for _, _, to, _ in result.transitions][-1] == "DYNAMIC_GRASP"
    assert result.result == "PENDING" and math.isnan(result.position_error)
    assert "(the object is out of the hand's reach: the surface holds" in result.failure


def test_a_surface_that_reaches_the_object_beyond_the_reach_is_no_contact():
    """A surface that reaches the object beyond the reach is no contact.

    Pass: a ball that runs 0.4 m out (x 0.95 m, far beyond the reach) at 0.3 m/s just after the
    grasp starts, then comes down: the surface holds its distance while the ball is out of reach,
    the ball comes down onto it, and the task gives the grasp up (HOLD, "mm short of it")
    instead of closing the hand on nothing, brakes, goes home, and the trial ends PENDING with no
    contact reported and no setpoint outside the limits. (Without the check the hand closed
    295 mm short of the ball.)
    """
    result = _run_away([[0.55, 0.10, 0.45], [0.95, 0.10, 0.45], [0.95, 0.10, 0.15]])
    states = [to for _, _, to, _ in result.transitions]
    assert "CLOSING_HAND" not in states, result.transitions
    held = states.index("HOLD")
    assert result.transitions[held][1] == "DYNAMIC_GRASP"
    assert "mm short of it: grasp given up before contact" in result.transitions[held][3]
    assert states[held:held + 3] == ["HOLD", "JOINT_TRACKING", "HOME"]
    assert result.result == "PENDING" and math.isnan(result.position_error)
    assert result.limit_violations == 0 and result.nonfinite_setpoints == 0


def test_evaluate_runs_a_users_scenarios_and_a_folder_of_csvs(tmp_path, capsys):
    """Evaluate runs a user's scenarios and a folder of CSVs.

    Pass: `evaluate --scenarios` with a scenario file runs it as a family named by the file; with
    --template, a folder of two trajectory CSVs gives two families replaying them; a CSV with a bad
    row, a folder of CSVs without --template and a missing path exit 2 naming the file (and the
    row), before any trial, without a traceback.
    """
    from geograsp_bringup.cli import main as geograsp

    out = tmp_path / "out"
    code = geograsp(
        ["evaluate", "--trials", "1", "--controllers", "geometric-quintic", "--no-progress"]
        + ["--scenarios", str(REPO / "config/scenarios/drop.yaml"), "--out", str(out)]
    )
    assert code == 0, capsys.readouterr().err
    assert len(list(out.glob("trials/drop/geometric-quintic/trial-*.json"))) == 1
    csvs = tmp_path / "csvs"
    csvs.mkdir()
    source = (REPO / "config/scenarios/csv/hand_held_approach.csv").read_text()
    for name in ("first", "second"):
        (csvs / f"{name}.csv").write_text(source)
    template = REPO / "config/scenarios/csv_replay.yaml"
    code = geograsp(
        ["evaluate", "--trials", "1", "--controllers", "geometric-quintic", "--no-progress"]
        + ["--scenarios", str(csvs), "--template", str(template), "--out", str(out)]
    )
    assert code == 0, capsys.readouterr().err
    for name in ("first", "second"):
        assert len(list(out.glob(f"trials/{name}/geometric-quintic/trial-*.json"))) == 1
    lines = source.splitlines()
    lines[5] = "0.1,abc,0.2,0.3"
    (csvs / "second.csv").write_text("\n".join(lines) + "\n")
    capsys.readouterr()
    for argv, words in (
        (["--scenarios", str(csvs), "--template", str(template)], ["second.csv", "row"]),
        (["--scenarios", str(csvs)], ["--template"]),
        (["--scenarios", str(tmp_path / "nope.yaml")], ["nope.yaml", "does not exist"]),
    ):
        code = geograsp(["evaluate", "--trials", "1", "--out", str(out), *argv])
        err = capsys.readouterr().err
        assert code == 2 and all(w in err for w in words) and "Traceback" not in err, err
