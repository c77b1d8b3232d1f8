"""Parameters, scenarios, grasp surfaces, message definitions and ROS domain leases."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from geograsp_core.arm_model import ConfigError, load_arm_model, parse_arm_model
from geograsp_core.scenario import ScenarioError, load_scenario
from geograsp_core.surfaces import SurfaceError, parse_surface
from geograsp_recorder.message_definitions import complete_definition, msg_text, repair_definition
from geograsp_ros.parameters import ParamSpec
from geograsp_ros.ros_domain import try_lease

REPO = Path(__file__).resolve().parents[3]


@pytest.mark.parametrize(
    "value, ok",
    [
        (1000.0, True),
        (5000, True),
        (math.nan, False),
        (math.inf, False),
        (-1.0, False),
        (1e9, False),
        ("fast", False),
        (True, False),
    ],
)
def test_parameter_checks(value, ok):
    spec = ParamSpec("rate", 1000.0, "a rate", "Hz", 1.0, 5000.0)
    assert (spec.check(value) is None) == ok


def test_parameter_lists_and_choices():
    assert ParamSpec("kp", [1.0, 2.0], "gains", "", 0.0, 10.0).check([1.0, math.nan]) is not None
    assert ParamSpec("src", "sim", "source", choices=("sim", "csv")).check("usb") is not None


def test_every_shipped_scenario_loads():
    files = sorted((REPO / "config" / "scenarios").glob("*.yaml"))
    assert files
    for f in files:
        s = load_scenario(f)
        state = s.motion.state(0.0)
        assert np.all(np.isfinite(state.position))


@pytest.mark.parametrize(
    "edit, message",
    [
        (lambda t: t.replace("plane:0,0,1,0.30", "cube:1,2,3,4"), "unknown kind"),
        (lambda t: t.replace("kind: parabola", "kind: teleport"), "unknown kind 'teleport'"),
        (
            lambda t: t.replace("controller: geometric-quintic", "controller: magic"),
            "'controller' must be one of",
        ),
        (lambda t: t.replace("start: [0.45, 0.05, 0.75]", "start: [0.45, .nan, 0.75]"), "finite"),
        (lambda t: t + "colour: red\n", "unknown key 'colour'"),
        # a typo at any depth is named with its path and the nearest valid key
        (lambda t: t.replace("end_time: 3.0", "end_tme: 3.0"), "did you mean 'end_time'"),
        (lambda t: t.replace("  albedo: 1.0", "  albedoo: 1.0"), "did you mean 'albedo'"),
        (lambda t: t.replace("duration: 4.0", "duratoin: 4.0"), "did you mean 'duration'"),
        (lambda t: t.replace("mass: 0.1", "mass: heavy"), "'object.mass' must be a number"),
        (lambda t: t.replace("  shape: ball", "  shape: banana"), "shape"),
        (lambda t: "grasp_surface: [", "not valid YAML"),
    ],
)
def test_malformed_scenarios_name_the_problem(tmp_path, edit, message):
    text = (REPO / "config" / "scenarios" / "parabola.yaml").read_text()
    path = tmp_path / "s.yaml"
    path.write_text(edit(text))
    with pytest.raises(ScenarioError, match=message):
        load_scenario(path)


@pytest.mark.parametrize(
    "grasp_frame, message",
    [
        ("{xyz: [0, 0, -0.06], symmetry: 0}", "positive integer"),
        ("{xyz: [0, 0, .nan]}", r"'object.grasp_frame.xyz\[2\]' must be finite"),
        ("{rotation: [0, 0]}", "'object.grasp_frame.rotation' must hold at least 3 items"),
        ("{xyz: [0, 0, 0], handle: 1}", "object.grasp_frame: unknown key 'handle'"),
        ("{xyz: [0, 0, 0], symetry: 3}", "did you mean 'symmetry'"),
        ("{xyz: [0, 0, 0], symmetry: round}", "positive integer"),
    ],
)
def test_a_grasp_frame_is_checked_and_needs_markers(tmp_path, grasp_frame, message):
    """A grasp frame is checked, and needs markers.

    Pass: the shipped bar's grasp frame (60 mm below its centre, a body of revolution) loads as a
    4x4 with symmetry 0; a bad one is refused naming the key, and one without markers is refused
    because the orientation it needs would never be seen.
    """
    bar = load_scenario(REPO / "config" / "scenarios" / "bar_spinning.yaml")
    assert np.allclose(bar.object.grasp_frame[:3, 3], [0.0, 0.0, -0.06])
    assert bar.object.grasp_symmetry == 0
    text = (REPO / "config" / "scenarios" / "bar_spinning.yaml").read_text()
    start = text.index("  grasp_frame:")
    end = text.index("\n", start)
    path = tmp_path / "s.yaml"
    path.write_text(text[:start] + f"  grasp_frame: {grasp_frame}" + text[end:])
    with pytest.raises(ScenarioError, match=message):
        load_scenario(path)
    markers = text.index("  markers:")
    after = text.index("\n", markers) + 1
    path.write_text(text[:markers] + text[after:])
    with pytest.raises(ScenarioError, match="needs object.markers"):
        load_scenario(path)


def test_csv_motion_errors_name_the_row(tmp_path):
    (tmp_path / "traj.csv").write_text("t,x,y,z\n0,0,0,1\n0.1,0,0,0.9\n0.1,0,0,0.8\n")
    text = (REPO / "config" / "scenarios" / "parabola.yaml").read_text()
    motion = "  motion:\n    kind: csv\n    file: traj.csv\n"
    text = text[: text.index("  motion:")] + motion
    (tmp_path / "s.yaml").write_text(text)
    with pytest.raises(ScenarioError, match="row 4"):
        load_scenario(tmp_path / "s.yaml")


def test_surfaces():
    plane = parse_surface("plane:0,0,2,0.6")
    assert np.allclose(plane.normal, [0, 0, 1]) and plane.offset == pytest.approx(0.3)
    assert plane.approach(
        np.array([0, 0, 0.5]), np.array([0, 0, -1.0]), np.zeros(3)
    ) == pytest.approx((0.2, -1, 0))
    sphere = parse_surface("sphere:0,0,0,0.5")
    s, sd, sdd = sphere.approach(np.array([1.0, 0, 0]), np.array([0, 1.0, 0]), np.zeros(3))
    assert (s, sd, sdd) == pytest.approx((0.5, 0.0, 1.0))  # circling: |b| accelerates at v^2/r
    for bad in (
        "plane:0,0,0,1",
        "sphere:0,0,0,-1",
        "plane:1,2",
        "plane:a,b,c,d",
        "torus:1,2,3,4",
        "plane:nan,0,1,0",
    ):
        with pytest.raises(SurfaceError):
            parse_surface(bad)


def test_arm_config_errors():
    import yaml

    data = yaml.safe_load((REPO / "config" / "sarcos_arm.yaml").read_text())
    data["home_deg"][0] = 170.0
    with pytest.raises(ConfigError, match="home_deg"):
        parse_arm_model(data)
    assert load_arm_model().within_limits(load_arm_model().home)
    for speed in (0.0, -1.0, float("inf"), float("nan")):
        data = yaml.safe_load((REPO / "config" / "sarcos_arm.yaml").read_text())
        data["hand"]["finger_max_velocity"] = speed
        with pytest.raises(ConfigError, match="finger_max_velocity"):
            parse_arm_model(data)


def test_complete_definitions_follow_rosbag2():
    """Complete definitions follow rosbag2.

    Pass: the schema text is the type's own .msg file, then each dependency once, depth first in
    sorted order, each after a newline, a line of 80 '=' and 'MSG: ' with the type spelled as the
    fields spell it (rosbag2's LocalMessageDefinitionSource); mcap_ros2 can build a decoder from
    it.
    """
    text = complete_definition("grasp_msgs/msg/OptotrakFrame")
    assert text.startswith("# A frame of OPTOTRAK marker samples")
    headers = [line for line in text.splitlines() if line.startswith("MSG: ")]
    # OptotrakFrame uses grasp_msgs/MarkerSample and std_msgs/Header (sorted); MarkerSample uses
    # builtin_interfaces/Time and geometry_msgs/Point, which come before the Header (depth first);
    # the Header's Time was seen already
    assert headers == [
        "MSG: grasp_msgs/MarkerSample",
        "MSG: builtin_interfaces/Time",
        "MSG: geometry_msgs/Point",
        "MSG: std_msgs/Header",
    ]
    assert text.count("=" * 80) == len(headers)
    own = msg_text("grasp_msgs/msg/OptotrakFrame")
    assert text.startswith(
        own
        + "\n"
        + "=" * 80
        + "\nMSG: grasp_msgs/MarkerSample\n"
        + msg_text("grasp_msgs/MarkerSample")
    )
    from mcap_ros2._dynamic import generate_dynamic

    assert "grasp_msgs/msg/OptotrakFrame" in generate_dynamic("grasp_msgs/msg/OptotrakFrame", text)


def test_domain_leases_are_exclusive():
    first = try_lease(97)
    assert first is not None
    try:
        assert try_lease(97) is None
    finally:
        first.release()
    again = try_lease(97)
    assert again is not None
    again.release()


def test_sequence_gaps_count_drops_late_joins_and_restarts():
    from geograsp_recorder.sequence_gaps import SequenceGaps

    gaps = SequenceGaps()
    for n in (3, 4, 5, 8, 9, 1, 2, 4):  # joined at 3; 6-7 lost; writer restarted at 1; 3 lost
        gaps.see("/a", n)
    gaps.mark_several_writers("/b")
    for n in (1, 1, 2, 2, 5):
        gaps.see("/b", n)
    gaps.see("/c", None)
    for n in (2, 1, 4):  # two writers found only after their numbers interleaved
        gaps.see("/d", n)
    gaps.mark_several_writers("/d")
    report = gaps.report()
    assert report == {
        "dropped": {"/a": 3},
        "sent_before_recording": {"/a": 2},
        "not_checkable": ["/b", "/d"],
    }


def test_an_integer_override_of_a_float_parameter_is_taken_and_a_wrong_type_named():
    """An integer override of a float parameter is taken and a wrong type named.

    Pass: control_rate:=1000 (an integer) for a float parameter declares 1000.0; a string for it
    raises ParameterError naming the parameter (not rclpy's type exception).
    """
    import pytest
    import rclpy
    from rclpy.context import Context
    from rclpy.node import Node
    from rclpy.parameter import Parameter

    from geograsp_ros.parameters import ParameterError, declare_parameters

    spec = ParamSpec("control_rate", 250.0, "Control loop rate", "Hz", 10.0, 2000.0)
    context = Context()
    rclpy.init(context=context, domain_id=99)
    try:
        node = Node(
            "p1",
            context=context,
            parameter_overrides=[Parameter("control_rate", Parameter.Type.INTEGER, 1000)],
        )
        values = declare_parameters(node, [spec])
        assert values["control_rate"] == 1000.0 and isinstance(values["control_rate"], float)
        assert node.get_parameter("control_rate").type_ == Parameter.Type.DOUBLE
        node.destroy_node()
        node = Node(
            "p2",
            context=context,
            parameter_overrides=[Parameter("control_rate", Parameter.Type.STRING, "fast")],
        )
        with pytest.raises(ParameterError, match="control_rate: expected float, got 'fast'"):
            declare_parameters(node, [spec])
        node.destroy_node()
    finally:
        context.try_shutdown()


def test_the_task_and_estimator_parameters_are_declared_once_on_their_config_dataclasses():
    """The task and estimator parameters are declared once on their config dataclasses.

    Pass: every TaskConfig and EstimatorConfig field made with config_fields.parameter is a
    parameter of the controller node with the field's default, unit, range and runtime flag;
    exactly the three task parameters meant to change at runtime are settable.
    """
    from geograsp_controller.controller_node import PARAMS, RUNTIME_TASK_PARAMETERS
    from geograsp_controller.grasp_task import TaskConfig
    from geograsp_controller.object_estimator import EstimatorConfig
    from geograsp_core.config_fields import parameter_fields

    specs = {spec.name: spec for spec in PARAMS}
    for config in (TaskConfig, EstimatorConfig):
        for name, default, info in parameter_fields(config):
            spec = specs[name]
            assert (spec.default, spec.unit, spec.min_value, spec.max_value, spec.read_only) == (
                default,
                info.unit,
                info.min_value,
                info.max_value,
                info.read_only,
            ), name
            assert getattr(config(), name) == default
    assert set(RUNTIME_TASK_PARAMETERS) == {"home_speed_fraction", "lost_timeout", "close_lead"}


def test_old_delimiters_are_repaired_to_the_fields_spelling():
    """Old delimiters are repaired to the fields spelling.

    Pass: 'MSG: pkg/msg/Type' delimiter lines become 'MSG: pkg/Type'; field lines and comments that
    mention pkg/msg/Type are left alone.
    """
    old = (
        "std_msgs/Header header\n# see std_msgs/msg/Header\n"
        + "=" * 80
        + "\nMSG: std_msgs/msg/Header\nbuiltin_interfaces/Time stamp\n"
        + "=" * 80
        + "\nMSG: builtin_interfaces/msg/Time\nint32 sec\n"
    )
    fixed = repair_definition(old)
    assert [line for line in fixed.splitlines() if line.startswith("MSG: ")] == [
        "MSG: std_msgs/Header",
        "MSG: builtin_interfaces/Time",
    ]
    assert "# see std_msgs/msg/Header" in fixed and repair_definition(fixed) == fixed
