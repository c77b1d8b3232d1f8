"""Replanning baselines, the plan runner and the `geograsp plan` command."""

from __future__ import annotations

import numpy as np
import pytest

from geograsp_bringup.cli import main as geograsp
from geograsp_controller.catch_controller import CONTROLLERS
from geograsp_controller.geometric import KinematicState
from geograsp_controller.replanning import (
    Replanner,
    RuckigReplanner,
    evaluate_quintic,
    predict_intercept,
    quintic_coefficients,
)
from geograsp_controller.trajectory_planning import plan
from geograsp_core.surfaces import parse_surface

G = np.array([0.0, 0.0, -9.81])
SURFACE = parse_surface("plane:0,0,1,0.3")


def _parabola(duration=0.5, dt=0.002):
    t = np.arange(0, duration, dt)
    p0, v0 = np.array([0.5, 0.1, 0.8]), np.array([0.2, 0.0, 0.5])
    p = p0 + np.outer(t, v0) + 0.5 * np.outer(t * t, G)
    v = v0 + np.outer(t, G)
    a = np.tile(G, (len(t), 1))
    return t, p, v, a


def test_intercept_prediction_on_plane_and_sphere():
    obj = KinematicState.of([0, 0, 1.0], [0, 0, 0], G)
    ca = predict_intercept(SURFACE, obj, "ca")
    assert ca.time == pytest.approx(np.sqrt(2 * 0.7 / 9.81)) and ca.state.position[
        2
    ] == pytest.approx(0.3)
    assert predict_intercept(SURFACE, obj, "cv") is None  # at rest: no constant-velocity intercept
    sphere = parse_surface("sphere:0,0,0,0.5")
    hit = predict_intercept(sphere, KinematicState.of([2.0, 0, 0], [-1.0, 0, 0]), "cv")
    assert hit.time == pytest.approx(1.5)


def test_quintic_in_time_joins_the_states():
    c = quintic_coefficients(
        [0, 0, 0], [1, 0, 0], [0, 2, 0], [1, 1, 1], [0, 0, -1], [0, 0, 3], 0.7
    )
    end = evaluate_quintic(c, 0.7)
    assert np.allclose(end.position, [1, 1, 1]) and np.allclose(end.velocity, [0, 0, -1])
    assert np.allclose(end.acceleration, [0, 0, 3])


@pytest.mark.parametrize("name", CONTROLLERS)
def test_every_controller_meets_a_parabola(name):
    """Every controller meets a parabola.

    Pass: on a thrown ball every controller ends within 1 mm and 2 cm/s of the object at contact
    (Ruckig: 25 mm and 0.5 m/s, its limits make it late), starting from the robot's position.
    """
    t, p, v, a = _parabola()
    start = KinematicState.of([0.45, 0.15, 0.1])
    r = plan(name, SURFACE, t, p, v, a, start)
    assert r.contact_time == pytest.approx(
        float(np.sqrt(0.25 + 2 * 9.81 * 0.5) + 0.5) / 9.81, abs=0.003
    )
    assert np.allclose(r.position[0], start.position)
    pos_tol, vel_tol = (0.025, 0.5) if name == "replan-ruckig" else (1e-3, 0.02)
    assert r.position_error < pos_tol and r.velocity_error < vel_tol
    assert r.step_us.size == len(t) - 1 and np.all(r.step_us > 0)


def test_ca_replanning_is_exact_on_a_parabola_and_cv_is_not():
    """Pass: the CA-predicted intercept does not move while the ball flies; the CV one does."""
    t, p, v, a = _parabola()
    ca, cv = Replanner(SURFACE, "ca"), Replanner(SURFACE, "cv")
    start = KinematicState.of([0.45, 0.15, 0.1])
    for r in (ca, cv):
        r.initialize(KinematicState(p[0], v[0], a[0]), start)
    ca_hits, cv_hits = [], []
    for i in range(1, 100):
        obj = KinematicState(p[i], v[i], a[i])
        ca.desired(obj, 0.002)
        cv.desired(obj, 0.002)
        ca_hits.append(ca.last_intercept.state.position.copy())
        if cv.last_intercept is not None:  # rising at first: no constant-velocity intercept yet
            cv_hits.append(cv.last_intercept.state.position.copy())
    assert len(cv_hits) > 50
    assert np.ptp(np.array(ca_hits), axis=0).max() < 1e-9
    assert np.ptp(np.array(cv_hits), axis=0).max() > 0.01
    assert RuckigReplanner(SURFACE, 0.002).name == "replan-ruckig"


def _write(path, rows, header="t,x,y,z"):
    path.write_text(header + "\n" + "\n".join(",".join(str(x) for x in r) for r in rows) + "\n")


def _plan(obj, out, start="0,0,0", controller="geometric-cubic", *more: str) -> int:
    """Run ``geograsp plan`` onto the plane z = 0.3 m (by default the cubic from the origin)."""
    return geograsp(
        [
            "plan",
            "--object",
            str(obj),
            "--surface",
            "plane:0,0,1,0.3",
            "--start",
            start,
            "--controller",
            controller,
            "--out",
            str(out),
            *more,
        ]
    )


def test_plan_command_writes_one_row_per_input_and_a_summary(tmp_path, capsys):
    t, p, _, _ = _parabola(0.45, 0.005)
    obj = tmp_path / "obj.csv"
    _write(obj, [[ti, *pi, "ignored"] for ti, pi in zip(t, p)], "t,x,y,z,comment")
    out, png = tmp_path / "desired.csv", tmp_path / "plan.png"
    code = _plan(obj, out, "0.45,0.15,0.1", "geometric-quintic", "--plot", str(png))
    assert code == 0
    lines = out.read_text().splitlines()
    assert lines[0] == "t,x,y,z,vx,vy,vz,ax,ay,az" and len(lines) == len(t) + 1
    text = capsys.readouterr().out
    for word in (
        "estimated",
        "contact time",
        "mismatch at contact",
        "condition 2",
        "compute per step",
    ):
        assert word in text
    assert png.stat().st_size > 1000


@pytest.mark.parametrize(
    "content, message",
    [
        ("t,x,y\n0,1,2\n", "missing columns"),
        ("t,x,y,z\n0,0,0,1\n0,0,0,1\n", "row 3"),
        ("t,x,y,z\n0,0,0,1\n0.1,0,nan,1\n", "row 3"),
        ("t,x,y,z\n", "at least two"),
        ("t,x,y,z\n0,0,0,1\n0.1,0,zero,1\n", "row 3"),
    ],
)
def test_plan_rejects_bad_csv_naming_the_row(tmp_path, capsys, content, message):
    """Pass: exit 2, the message names the problem (and the row), and no output file is written."""
    obj = tmp_path / "bad.csv"
    obj.write_text(content)
    out = tmp_path / "desired.csv"
    code = _plan(obj, out)
    assert code == 2 and not out.exists()
    assert message in capsys.readouterr().err


def test_plan_rejects_a_start_behind_the_surface(tmp_path, capsys):
    obj = tmp_path / "o.csv"
    _write(obj, [[0, 0, 0, 0.1], [0.1, 0, 0, 0.05]])
    code = _plan(obj, tmp_path / "d.csv")
    assert code == 2 and "on or behind" in capsys.readouterr().err


def test_one_registry_builds_every_named_controller_for_the_task_and_plan():
    """One registry builds every named controller, for the task and ``plan`` alike.

    Pass: each of the scenario schema's controller names gives a CatchController; an unknown name
    is refused with the names listed; the quintic carries the task's default tangential-swing
    limit, and 0 gives back the thesis's quintic.
    """
    from geograsp_controller.catch_controller import (
        QUINTIC_MAX_TANGENTIAL_SWING,
        CatchController,
        make_controller,
    )
    from geograsp_controller.geometric import GeometricControllerError
    from geograsp_controller.grasp_task import TaskConfig
    from geograsp_core.scenario_schema import ScenarioModel

    surface = SURFACE
    assert ScenarioModel.model_fields["controller"].annotation.__args__ == CONTROLLERS
    for name in CONTROLLERS:
        assert isinstance(make_controller(name, surface, 0.002), CatchController)
    with pytest.raises(GeometricControllerError, match="replan-ruckig"):
        make_controller("geometric-septic", surface, 0.002)
    assert TaskConfig().quintic_max_tangential_swing == QUINTIC_MAX_TANGENTIAL_SWING
    quintic = make_controller("geometric-quintic", surface, 0.002)
    assert quintic.max_tangential_swing == QUINTIC_MAX_TANGENTIAL_SWING
    thesis = make_controller("geometric-quintic", surface, 0.002, quintic_max_tangential_swing=0)
    assert thesis.max_tangential_swing is None
