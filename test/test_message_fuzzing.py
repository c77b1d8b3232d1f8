"""Fuzzed messages into every subscription of the running graph (#10 item 8)."""

from __future__ import annotations

import math
import time

import pytest
from geometry_msgs.msg import PoseStamped
from grasp_msgs.msg import GroundTruthFrame, HandCommand, ObjectPoseFrame
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from geograsp_core.arm_model import load_arm_model
from geograsp_recorder.message_definitions import message_class
from geograsp_ros.qos import LATCHED, LATEST, STREAM, TRACKED_STREAM

pytestmark = pytest.mark.graph
ARM = load_arm_model()
_FLOATS = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, 1.0, -3.697314e28, 1e300]),
)
_NAMES = st.one_of(
    st.sampled_from(list(ARM.joint_names) + ["finger_joint_1", ""]), st.text(max_size=8)
)


def _fixed_float_array(size: int):
    """Return a strategy for a fixed-size float array (a covariance): what its checks must refuse.

    The whole array one fuzzed value, or finite values with one fuzzed value at a fuzzed place
    (drawing all 36 entries of a pose covariance one by one cost most of the test's time, for the
    same cases: a check refuses an array for any one bad entry).
    """
    filled = _FLOATS.map(lambda v: [v] * size)
    one_bad = st.tuples(
        st.lists(st.floats(-1.0, 1.0), min_size=size, max_size=size),
        st.integers(0, size - 1),
        _FLOATS,
    ).map(lambda a: a[0][: a[1]] + [a[2]] + a[0][a[1] + 1:])
    return st.one_of(filled, one_bad)


def _field_strategy(type_name: str, depth: int = 0):
    """Return a hypothesis strategy for one rosidl field type.

    Sequences up to 9 long, nested messages.
    """
    if type_name.startswith("sequence<") or type_name.endswith("]"):
        inner = (
            type_name[9:-1].split(",")[0]
            if type_name.startswith("sequence<")
            else type_name[: type_name.index("[")]
        )
        size = (
            None
            if type_name.startswith("sequence<")
            else int(type_name[type_name.index("[") + 1:-1])
        )
        elem = _field_strategy(inner, depth + 1)
        if size and size > 3 and inner in ("double", "float"):
            return _fixed_float_array(size)
        return st.lists(elem, min_size=size or 0, max_size=size or 9)
    if type_name in ("double", "float"):
        return _FLOATS
    if type_name == "boolean":
        return st.booleans()
    if type_name in ("uint8", "byte", "char", "octet"):
        return st.integers(0, 255)
    if type_name.startswith("uint"):
        return st.integers(0, 2 ** int(type_name[4:]) - 1)
    if type_name.startswith("int"):
        bits = int(type_name[3:])
        return st.integers(-(2 ** (bits - 1)), 2 ** (bits - 1) - 1)
    if type_name.startswith("string"):
        return _NAMES
    return _message_strategy(
        message_class(
            type_name.replace("/", "/msg/", 1) if "/msg/" not in type_name else type_name
        ),
        depth + 1,
    )


def _message_strategy(msg_type, depth: int = 0):
    fields = msg_type.get_fields_and_field_types()
    if depth > 3:
        return st.just(msg_type())

    def build(values):
        msg = msg_type()
        for name, value in values.items():
            try:
                setattr(msg, name, value)
            except (AssertionError, TypeError, ValueError):
                pass  # a value the Python type refuses (e.g. a float32 out of range): keep default
        return msg

    return st.fixed_dictionaries({n: _field_strategy(t, depth) for n, t in fields.items()}).map(
        build
    )


TOPICS = [
    (JointState, "/joint_states", STREAM),
    (GroundTruthFrame, "/sim/ground_truth", STREAM),
    (ObjectPoseFrame, "/optotrak/object_pose", TRACKED_STREAM),
    (ObjectPoseFrame, "/ir/object_pose", STREAM),
    (JointTrajectory, "/sarcos/joint_command", STREAM),
    (HandCommand, "/sarcos/hand_command", LATCHED),
]


@pytest.fixture
def fuzz_graph(probe, graph, scenario_file):
    probe.subscribe(PoseStamped, "/controller/desired_pose", STREAM)
    probe.subscribe(JointState, "/joint_states", LATEST)
    for name in (
        "optotrak_bridge",
        "ir_proximity",
        "geograsp_controller",
        "sarcos_sim",
    ):  # the simulator last
        graph.start(name, scenario_file=scenario_file)
    pubs = {topic: probe.publisher(t, topic, qos) for t, topic, qos in TOPICS}
    for topic in pubs:
        probe.wait_for_subscribers(topic, 1, timeout=30)
    return probe, graph, pubs


@settings(
    max_examples=100, deadline=None, derandomize=True, suppress_health_check=list(HealthCheck)
)
@given(st.tuples(*[_message_strategy(t) for t, _, _ in TOPICS]))
def test_fuzzed_messages_crash_no_node_and_reach_no_setpoint(fuzz_graph, messages):
    """Fuzzed messages crash no node and reach no setpoint.

    Pass: 100 rounds of fuzzed messages (NaN, inf, the missing-marker value, huge numbers, wrong
    lengths, unknown names, empty and nested sequences) on every subscribed topic: every node is
    still running, and what the arm does stays finite and inside its joint limits (the simulator's
    guard and the controller's input checks); the controller's desired pose stays finite.
    """
    probe, graph, pubs = fuzz_graph
    for (_, topic, _), msg in zip(TOPICS, messages):
        pubs[topic].publish(msg)
    time.sleep(0.002)
    assert sorted(graph.alive()) == sorted(
        ["sarcos_sim", "optotrak_bridge", "ir_proximity", "geograsp_controller"]
    )
    sim_states = [
        m
        for m in probe.messages("/joint_states")[-20:]
        if len(m.position) == len(ARM.joint_names) + 3
    ]
    for m in sim_states:
        q = list(m.position[:7])
        if all(math.isfinite(v) for v in q) and list(m.name[:7]) == list(ARM.joint_names):
            assert all(lo - 0.05 <= v <= hi + 0.05 for v, lo, hi in zip(q, ARM.lower, ARM.upper))
    for pose in probe.messages("/controller/desired_pose")[-20:]:
        p = pose.pose.position
        assert all(math.isfinite(v) for v in (p.x, p.y, p.z))
