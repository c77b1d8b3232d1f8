"""Scripted motions that turn, and CSV replays that carry a rotation per row."""

import math

import numpy as np
import pytest

from geograsp_core.errors import ScenarioError
from geograsp_core.object_motion import TurningMotion, motion_from_config
from geograsp_core.rotations import angle_between, exp
from geograsp_core.transforms import rot_z


def test_a_turning_motion_turns_at_its_rate_for_its_duration():
    """A turning motion turns at its rate for its duration.

    Pass: a conveyor with ``turning`` (start rotation 30 deg about x, 1.5 rad/s about z from
    t = 0.2 s for 1 s) has the start rotation and no angular velocity before 0.2 s, Exp(omega u) R0
    with omega while turning, and holds Exp(omega 1 s) R0 with none after; its position is the
    conveyor's.
    """
    cfg = {
        "kind": "conveyor",
        "start": [0.5, 0.0, 0.6],
        "velocity": [0.0, 0.2, 0.0],
        "turning": {
            "rotation": [math.radians(30), 0, 0],
            "angular_velocity": [0, 0, 1.5],
            "start_time": 0.2,
            "duration": 1.0,
        },
    }
    motion = motion_from_config(cfg, None)
    assert isinstance(motion, TurningMotion)
    R0 = exp([math.radians(30), 0, 0])
    early, mid, late = motion.state(0.1), motion.state(0.7), motion.state(2.0)
    assert angle_between(early.rotation, R0) < 1e-12 and not early.angular_velocity.any()
    assert angle_between(mid.rotation, rot_z(0.75) @ R0) < 1e-12
    assert np.allclose(mid.angular_velocity, [0, 0, 1.5])
    assert angle_between(late.rotation, rot_z(1.5) @ R0) < 1e-12
    assert not late.angular_velocity.any()
    assert np.allclose(mid.position, [0.5, 0.14, 0.6])


@pytest.mark.parametrize(
    "turning, message",
    [
        ({"angular_velocity": [0, 0, 1], "duration": -1}, "must be >= 0"),
        ({"rotation": [0, 0, 1]}, "angular_velocity"),
        ("spin", "must be a mapping"),
    ],
)
def test_a_bad_turning_is_refused_naming_it(turning, message):
    """A bad turning is refused naming it.

    Pass: a negative duration, a missing angular velocity or a turning that is not a mapping raise
    ScenarioError naming object.motion.turning and the fault.
    """
    cfg = {"kind": "conveyor", "start": [0, 0, 1], "velocity": [0, 0, 0], "turning": turning}
    with pytest.raises(ScenarioError, match=message) as info:
        motion_from_config(cfg, None)
    assert "object.motion.turning" in str(info.value)


def test_a_csv_replay_turns_by_its_quaternions(tmp_path):
    """A CSV replay turns by its quaternions.

    Pass: rows of a rotation at 1 rad/s about z, every other quaternion's sign flipped (q and -q
    are one rotation), replay to Rz(t) between the rows (slerp) with angular velocity (0, 0, 1);
    a zero quaternion is refused naming its row, and so is a file with only some of qx,qy,qz,qw;
    ``turning`` on a csv replay is refused.
    """
    rows = ["t,x,y,z,qx,qy,qz,qw"]
    for k in range(6):
        t = 0.1 * k
        sign = -1 if k % 2 else 1
        rows.append(f"{t},0,0,{1 - t},0,0,{sign * math.sin(t / 2)},{sign * math.cos(t / 2)}")
    path = tmp_path / "turn.csv"
    path.write_text("\n".join(rows) + "\n")
    motion = motion_from_config({"kind": "csv", "file": "turn.csv"}, tmp_path)
    for t in (0.05, 0.23, 0.41):
        state = motion.state(t)
        assert angle_between(state.rotation, rot_z(t)) < 1e-9, t
        assert np.allclose(state.angular_velocity, [0, 0, 1.0], atol=1e-9)
    rows[3] = "0.2,0,0,0.8,0,0,0,0"
    path.write_text("\n".join(rows) + "\n")
    with pytest.raises(ScenarioError, match="row 4"):
        motion_from_config({"kind": "csv", "file": "turn.csv"}, tmp_path)
    path.write_text("t,x,y,z,qx,qw\n0,0,0,1,0,1\n0.1,0,0,1,0,1\n")
    with pytest.raises(ScenarioError, match="qy"):
        motion_from_config({"kind": "csv", "file": "turn.csv"}, tmp_path)
    with pytest.raises(ScenarioError, match="it turns by its qx,qy,qz,qw columns"):
        motion_from_config(
            {"kind": "csv", "file": "turn.csv", "turning": {"angular_velocity": [0, 0, 1]}},
            tmp_path,
        )


def test_a_scenario_objects_markers_are_read_and_bad_ones_refused(tmp_path):
    """A scenario object's markers are read, and bad ones refused.

    Pass: ``object.markers`` [[0.04, 0, 0.02], [0, 0.03, -0.03]] is read as two (x, y, z) tuples;
    a marker with two coordinates, or one that is not a number, is a ScenarioError naming
    'markers'.
    """
    import yaml

    from geograsp_core.scenario import load_scenario

    base = {
        "grasp_surface": "plane:0,0,1,0.3",
        "object": {
            "shape": "box",
            "markers": [[0.04, 0, 0.02], [0, 0.03, -0.03]],
            "motion": {"kind": "conveyor", "start": [0.5, 0.3, 0.5], "velocity": [0, -0.1, 0]},
        },
    }
    path = tmp_path / "box.yaml"
    path.write_text(yaml.safe_dump(base))
    assert load_scenario(path).object.markers == ((0.04, 0.0, 0.02), (0.0, 0.03, -0.03))
    for bad in ([[0.04, 0.0]], [[0.0, "x", 0.0]], "none"):
        base["object"]["markers"] = bad
        path.write_text(yaml.safe_dump(base))
        with pytest.raises(ScenarioError, match="markers"):
            load_scenario(path)
