"""Garbage sensor data into the controller over topics."""

from __future__ import annotations

import math
import time

import pytest
from grasp_msgs.msg import (
    ControllerDiagnostics,
    LockstepConfig,
    LockstepParticipant,
    ObjectPoseFrame,
    ObjectPoseSample,
)
from rcl_interfaces.msg import Log
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from geograsp_core.arm_model import load_arm_model
from geograsp_core.input_validation import OPTOTRAK_MISSING
from geograsp_ros.qos import LATCHED, ROSOUT, STREAM, TRACKED_STREAM
from geograsp_ros.stamps import to_ns, to_stamp
from geograsp_testing.testing import DeadlineExceeded

pytestmark = pytest.mark.graph
ARM = load_arm_model()


def _joint_state(t: float, names=None, position=None, velocity=None) -> JointState:
    msg = JointState()
    msg.header.stamp = to_stamp(t)
    msg.name = list(names if names is not None else ARM.joint_names)
    msg.position = [float(v) for v in (position if position is not None else ARM.home)]
    msg.velocity = [
        float(v) for v in (velocity if velocity is not None else [0.0] * len(msg.name))
    ]
    return msg


def _pose_frame(stamp: float, xyz) -> ObjectPoseFrame:
    frame = ObjectPoseFrame()
    frame.header.stamp = to_stamp(stamp)
    sample = ObjectPoseSample()
    sample.stamp = to_stamp(stamp)
    sample.position.x, sample.position.y, sample.position.z = (float(v) for v in xyz)
    sample.valid = True
    sample.visible_markers = 2
    sample.position_covariance = [1e-8, 0, 0, 0, 1e-8, 0, 0, 0, 1e-8]
    frame.samples = [sample]
    return frame


def test_garbage_inputs_are_refused_counted_and_never_reach_a_setpoint(
    probe, graph, scenario_file
):
    """Garbage inputs are refused counted and never reach a setpoint.

    Pass: OPTOTRAK samples with the missing-marker value, NaN, inf, stale and future stamps; IR
    fixes with NaN, inf and out-of-range positions; joint states with mismatched lengths, unknown
    names or NaN: /controller/diagnostics counts each kind under its reason, every
    /sarcos/joint_command stays finite, the hand is never told to close (the fingers' targets stay
    open), and the controller exits 0.
    """
    probe.subscribe(ControllerDiagnostics, "/controller/diagnostics", STREAM)
    probe.subscribe(JointTrajectory, "/sarcos/joint_command", STREAM)
    graph.start("geograsp_controller", scenario_file=scenario_file, diagnostics_rate=20.0)
    js = probe.publisher(JointState, "/joint_states", STREAM)
    poses = probe.publisher(ObjectPoseFrame, "/optotrak/object_pose", TRACKED_STREAM)
    ir = probe.publisher(ObjectPoseFrame, "/ir/object_pose", STREAM)
    for topic in ("/joint_states", "/optotrak/object_pose", "/ir/object_pose"):
        probe.wait_for_subscribers(topic, 1, timeout=30)
    t0 = 1000.0
    # the controller's loop is running once it commands: only then does each newest joint state get
    # read
    for k in range(3000):
        js.publish(_joint_state(t0 - 30.0 + 0.01 * k))
        if probe.messages("/sarcos/joint_command"):
            break
        time.sleep(0.01)
    bad_joint_states = [
        _joint_state(0, position=list(ARM.home)[:5]),  # length mismatch
        _joint_state(0, names=["a", "b", "c", "d", "e", "f", "g"]),  # unknown names
        _joint_state(0, position=[math.nan] + list(ARM.home)[1:]),
    ]  # NaN
    for k in range(60):
        t = t0 + 0.01 * k
        js.publish(_joint_state(t))
        time.sleep(0.01)
        if k % 10 == 5:
            bad = bad_joint_states[(k // 10) % 3]
            bad.header.stamp = to_stamp(t)
            js.publish(bad)
            time.sleep(0.03)  # the controller keeps only the newest joint state
        for xyz, stamp in (
            ((OPTOTRAK_MISSING, OPTOTRAK_MISSING, OPTOTRAK_MISSING), t),
            ((math.nan, 0.1, 0.5), t),
            ((math.inf, 0.1, 0.5), t),
            ((0.55, 0.15, 0.9), t - 5.0),
            ((0.55, 0.15, 0.9), t + 5.0),
        ):
            poses.publish(_pose_frame(stamp, xyz))
        for xyz in ((math.nan, 0.1, 0.5), (0.55, math.inf, 0.5), (0.55, 0.15, 50.0)):
            ir.publish(_pose_frame(t, xyz))
    wanted = {
        "pose: missing-marker value",
        "pose: NaN or inf position",
        "pose: stale stamp",
        "pose: stamp in the future",
        "ir pose: NaN or inf position",
        "ir pose: position out of range",
        "joint_state: array lengths do not match the names",
        "joint_state: names do not cover the arm's joints",
        "joint_state: NaN or inf",
    }

    def caught_up(d) -> bool:
        """Every reason counted, and (nearly) every bad sample.

        The controller may trail the publishing.
        """
        counts = dict(zip(d.rejection_reasons, d.rejection_counts))
        return (
            wanted <= set(counts)
            and counts["pose: missing-marker value"] >= 50
            and counts["pose: NaN or inf position"] >= 100
        )

    # the controller cycles (and counts and reports) only as joint states come: keep them coming
    # while it works through the backlog, which on a loaded machine outlasts the publishing
    deadline = time.monotonic() + 60.0
    t = t0 + 0.6
    while not (caught := [d for d in probe.messages("/controller/diagnostics") if caught_up(d)]):
        if time.monotonic() > deadline:
            raise DeadlineExceeded("/controller/diagnostics never counted every refusal in 60 s")
        t += 0.01
        js.publish(_joint_state(t))
        time.sleep(0.01)
    diag = caught[-1]
    counts = dict(zip(diag.rejection_reasons, diag.rejection_counts))
    assert (
        counts["pose: missing-marker value"] <= 60 and counts["pose: NaN or inf position"] <= 120
    )  # one each
    assert diag.inputs_rejected == sum(diag.rejection_counts)
    assert not diag.estimator_valid  # nothing garbage reached the filter
    commands = probe.messages("/sarcos/joint_command")
    assert commands
    for cmd in commands:
        point = cmd.points[0]
        assert all(
            math.isfinite(v)
            for v in list(point.positions) + list(point.velocities) + list(point.accelerations)
        )
    fingers = [
        i for i, name in enumerate(commands[0].joint_names) if name.startswith("finger_joint")
    ]
    assert len(fingers) == 3
    assert all(cmd.points[0].positions[i] == 0.0 for cmd in commands for i in fingers)


STEP_NS = 1_000_000  # 1 kHz physics and control


def _sensor(name: str, output: str) -> LockstepParticipant:
    participant = LockstepParticipant()
    participant.name = name
    participant.outputs = [output]
    return participant


def test_a_simulators_set_up_is_awaited_before_the_first_cycle(probe, graph, scenario_file):
    """A simulator's set-up is awaited before the first cycle.

    Pass: the controller at 1 kHz gets the joint state of step 0 and the sensors' frames of steps
    0 and 1 while a simulator's /sim/lockstep is there but has not said lockstep yet (the order a
    loaded machine delivered them in); it commands nothing and says it waits for the set-up; once
    the set-up arrives it commands step 0, and step 1 when that step's joint state comes, each from
    its own step's frames (a cycle run before the set-up took step 1's frames, and the lockstep
    then waited for them forever, stalling the graph).
    """
    probe.subscribe(JointTrajectory, "/sarcos/joint_command", STREAM)
    probe.subscribe(Log, "/rosout", ROSOUT)
    graph.start("geograsp_controller", scenario_file=scenario_file, control_rate=1000.0)
    js = probe.publisher(JointState, "/joint_states", STREAM)
    poses = probe.publisher(ObjectPoseFrame, "/optotrak/object_pose", TRACKED_STREAM)
    ir = probe.publisher(ObjectPoseFrame, "/ir/object_pose", STREAM)
    lockstep = probe.publisher(LockstepConfig, "/sim/lockstep", LATCHED)
    for topic in ("/joint_states", "/optotrak/object_pose", "/ir/object_pose", "/sim/lockstep"):
        probe.wait_for_subscribers(topic, 1, timeout=30)
    ball = (0.55, 0.15, 1.2)  # far from the grasp surface: the task waits at home
    for step in (0, 1):
        poses.publish(_pose_frame(step * STEP_NS * 1e-9, ball))
        ir.publish(_pose_frame(step * STEP_NS * 1e-9, ball))
    js.publish(_joint_state(0.0))
    probe.collect("/rosout", 1, timeout=60, where=lambda log: "waiting for its set-up" in log.msg)
    assert not probe.messages("/sarcos/joint_command")
    config = LockstepConfig()
    config.header.stamp = to_stamp(0.0)
    config.lockstep = True
    config.step_period_ns = STEP_NS
    config.participants = [
        _sensor("/optotrak_bridge", "/optotrak/object_pose"),
        _sensor("/ir_proximity", "/ir/object_pose"),
    ]
    lockstep.publish(config)
    # as the simulator does, step 1's joint state goes out once step 0 is answered
    first = probe.collect("/sarcos/joint_command", 1, timeout=60)
    js.publish(_joint_state(STEP_NS * 1e-9))
    commands = probe.collect("/sarcos/joint_command", 2, timeout=60)
    assert [to_ns(cmd.header.stamp) for cmd in first + commands[1:2]] == [0, STEP_NS]
