"""The controller driven by a lab's own tracker: the object's pose as geometry_msgs/PoseStamped."""

from __future__ import annotations

import math

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped
from grasp_msgs.msg import ControllerDiagnostics, GraspStatus, ObjectState

from geograsp_ros.qos import LATCHED, STREAM
from geograsp_ros.stamps import to_ns
from geograsp_testing.testing import LockstepProbe

pytestmark = pytest.mark.graph
MOCAP_PERIOD = 0.004  # s: a 250 Hz motion-capture system
MOCAP_SIGMA = 2e-4  # m per axis, the controller's default pose_position_sigma
WRONG_FRAME_EVERY = 50  # steps: one pose in another frame, which the controller must refuse


def test_a_pose_stamped_tracker_drives_a_grasp_of_a_turning_body(probe, graph, scenario):
    """A PoseStamped tracker drives a grasp of a turning body.

    Pass (lockstep): the simulator and the controller with ``object_pose_input: pose_stamped``,
    no OPTOTRAK bridge and no IR node. The test is the lab's tracker: at 250 Hz it publishes the
    box's true pose (from /sim/object_truth, 0.2 mm of noise per axis) as a PoseStamped in the
    base frame on /object/pose, and every 50th step one in frame "world". The box on its conveyor
    is grasped (END, SUCCESS) within 1 cm and 3 deg of its grasp frame at contact, and the
    controller's diagnostics count the poses in the wrong frame as refused under a reason that
    names the frame.
    """
    box = scenario("box_conveyor")
    rng = np.random.default_rng(7)
    truths: list[ObjectState] = []
    probe.node.create_subscription(ObjectState, "/sim/object_truth", truths.append, STREAM)
    probe.subscribe(GraspStatus, "/grasp/status", LATCHED)
    probe.subscribe(ControllerDiagnostics, "/controller/diagnostics", STREAM)
    sent = {"base": 0, "world": 0}

    def tracker(step):
        seen = [t for t in list(truths) if to_ns(t.header.stamp) <= step.stamp_ns]
        if not seen:
            return []
        truth = seen[-1]
        msg = PoseStamped()
        msg.header.stamp = truth.header.stamp
        wrong = len(stepper.steps) % WRONG_FRAME_EVERY == WRONG_FRAME_EVERY - 1
        msg.header.frame_id = "world" if wrong else "base"
        noise = rng.normal(0.0, MOCAP_SIGMA, 3)
        msg.pose.position.x = truth.position.x + noise[0]
        msg.pose.position.y = truth.position.y + noise[1]
        msg.pose.position.z = truth.position.z + noise[2]
        msg.pose.orientation = truth.orientation
        sent[msg.header.frame_id] += 1
        return [(poses, msg)]

    stepper = LockstepProbe(
        probe, graph, MOCAP_PERIOD, tracker, name="lab_tracker", commands=False
    )
    poses = stepper.publisher(PoseStamped, "/object/pose")
    graph.start(
        "geograsp_controller",
        scenario_file=box,
        object_pose_input="pose_stamped",
        fuse_ir=False,
        diagnostics_rate=20.0,
    )
    graph.start("sarcos_sim", scenario_file=box, truth_rate=1000.0)
    done = probe.collect(
        "/grasp/status", 1, timeout=180, where=lambda m: m.state_name == "END"
    )[-1]
    stepper.check()
    states = [m.state_name for m in probe.messages("/grasp/status")]
    assert done.result == GraspStatus.RESULT_SUCCESS, (done.reason, states)
    assert "DYNAMIC_GRASP" in states and "CLOSING_HAND" in states
    assert done.position_error < 0.01
    assert done.orientation_error < math.radians(3.0)
    reason = "pose: frame_id 'world' is not 'base'"
    diagnostics = probe.collect(
        "/controller/diagnostics",
        1,
        timeout=30,
        where=lambda d: reason in d.rejection_reasons,
    )[-1]
    refused = diagnostics.rejection_counts[list(diagnostics.rejection_reasons).index(reason)]
    assert 0 < refused <= sent["world"]
    assert sent["base"] > 20 * sent["world"]
