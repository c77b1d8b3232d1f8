"""The sensors over topics.

IR voltage against distance, marker occlusion by the arm, a falling object.

Each test writes a scenario with the ball held still (a drop released late) where the geometry is
known, starts one sensor node and the simulator (in lockstep with it) as processes, and reads their
topics.
"""

from __future__ import annotations

import numpy as np
import pytest
import yaml
from grasp_msgs.msg import IrProximity, ObjectState, OptotrakFrame
from sensor_msgs.msg import JointState

from geograsp_core import kinematics as k
from geograsp_core.arm_model import load_arm_model
from geograsp_ros.qos import STREAM
from geograsp_ros.stamps import to_seconds
from ir_proximity.sensor_physics import IrSensorModel
from optotrak_bridge.tracker_model import TrackerConfig

pytestmark = pytest.mark.graph
ARM = load_arm_model()


def _scenario(tmp_path, centre, release_time=100.0, radius=0.0508) -> str:
    data = {
        "name": "probe",
        "seed": 11,
        "duration": 5.0,
        "grasp_surface": "plane:0,0,1,0.3",
        "object": {
            "shape": "ball",
            "radius": radius,
            "mass": 0.1,
            "albedo": 1.0,
            "motion": {
                "kind": "drop",
                "start": [float(v) for v in centre],
                "release_time": release_time,
            },
        },
    }
    path = tmp_path / "probe.yaml"
    path.write_text(yaml.safe_dump(data))
    return str(path)


@pytest.mark.parametrize("distance", [0.010, 0.030, 0.060])
def test_ir_voltage_follows_the_model_over_topics(tmp_path, probe, graph, distance):
    """Ir voltage follows the model over topics.

    Pass: with the ball held on finger 1's sensor axis at a known distance, the mean of 100
    voltages on /ir/proximity is within 3 noise sigmas of the model's noise-free voltage, and the
    reading is flagged in range.
    """
    mount = k.fk(ARM.home, model=ARM) @ ARM.hand.ir_sensors[0].transform
    centre = mount[:3, 3] + mount[:3, 2] * (distance + 0.0508)
    scenario = _scenario(tmp_path, centre)
    probe.subscribe(IrProximity, "/ir/proximity", STREAM)
    graph.start("ir_proximity", scenario_file=scenario)
    graph.start("sarcos_sim", scenario_file=scenario)
    # 100 samples from 0.2 s on: the arm's servo settles at home in its first ~0.1 s
    # (sub-millimetre, which at 10 mm moves the voltage by more than the test's tolerance). The
    # probe is not in the lockstep, so it may match the IR node's publisher late, however far the
    # simulation is by then: wait for 100 frames of at least one sample each from 0.2 s on,
    # whenever they come (the history holds 200).
    frames = probe.collect(
        "/ir/proximity", 100, timeout=60, where=lambda f: to_seconds(f.header.stamp) >= 0.2
    )
    samples = [s for f in frames for s in f.samples if to_seconds(s.stamp) >= 0.2][:100]
    assert len(samples) == 100
    volts = np.array([s.voltage[0] for s in samples])
    model = IrSensorModel()
    expected = model.ideal_voltage(distance, 0.0, 1.0)
    assert abs(volts.mean() - expected) < 3 * model.params.noise_sigma / np.sqrt(len(volts)) + 2e-3
    assert all(s.in_range[0] for s in samples)


def test_marker_hidden_by_the_arm_is_flagged_over_topics(tmp_path, probe, graph):
    """Marker hidden by the arm is flagged over topics.

    Pass: a ball placed so that its near marker sits just behind the forearm (seen from the camera
    bar) gives /optotrak/markers samples with that marker invisible and NaN (never zero, never
    invented).
    """
    shoulder, elbow, wrist = k.arm_points(ARM.home, model=ARM)
    config = TrackerConfig()
    bar = np.mean(np.array(config.receivers), axis=0)
    mid = 0.5 * (elbow + wrist)
    direction = (mid - bar) / np.linalg.norm(mid - bar)
    marker = mid + 0.08 * direction
    centre = marker - np.array([0.0, 0.0, config.marker_distances[0]])
    scenario = _scenario(
        tmp_path, centre, radius=0.005
    )  # a small ball that cannot push the arm away
    probe.subscribe(OptotrakFrame, "/optotrak/markers", STREAM)
    graph.start("optotrak_bridge", scenario_file=scenario)
    graph.start("sarcos_sim", scenario_file=scenario)
    frames = probe.collect("/optotrak/markers", 8, timeout=60)
    for sample in (s for f in frames for s in f.samples):
        assert not sample.visible[0] and np.isnan(sample.positions[0].x)
        assert (
            np.isnan(sample.positions[1].x) != sample.visible[1]
        )  # the far marker: NaN exactly when hidden


def test_released_object_falls_over_topics(tmp_path, probe, graph):
    """Released object falls over topics.

    Pass: a ball released far from the arm falls: /sim/object_truth reports it unscripted, and once
    it moves at more than 2 m/s its height follows free fall (1.5 m - v^2 / 2g, within 1 cm) with
    an acceleration of -g (within 0.3 m/s^2).
    """
    scenario = _scenario(tmp_path, [0.0, -0.8, 1.5], release_time=0.2)
    probe.subscribe(ObjectState, "/sim/object_truth", STREAM)
    # the probe is not in the lockstep: the simulator starts once the probe is matched (on
    # /joint_states, with the truth subscription of the same node), or a loaded machine lets the
    # fall run past the 2 s the truth topic's history keeps before the probe hears it
    probe.subscribe(JointState, "/joint_states", STREAM)
    graph.start("sarcos_sim", scenario_file=scenario, min_subscribers=1)
    m = probe.collect(
        "/sim/object_truth", 1, timeout=60, where=lambda m: not m.scripted and m.velocity.z < -2.0
    )[0]
    assert m.position.z == pytest.approx(1.5 - m.velocity.z**2 / (2 * 9.81), abs=0.01)
    assert m.acceleration.z == pytest.approx(-9.81, abs=0.3)


def test_bridge_replays_a_csv_trajectory_over_topics(probe, graph):
    """Bridge replays a csv trajectory over topics.

    Pass: with source=csv the bridge publishes poses without any simulator, every valid sample lies
    on the CSV's path (within 2 mm: the tracker's noise), and their stamps advance at the sample
    rate.
    """
    from pathlib import Path

    from grasp_msgs.msg import ObjectPoseFrame

    from geograsp_core.trajectory_csv import read_trajectory_csv

    scenarios = Path(__file__).resolve().parent.parent / "config" / "scenarios"
    scenario = scenarios / "csv_replay.yaml"
    probe.subscribe(ObjectPoseFrame, "/optotrak/object_pose", STREAM)
    graph.start(
        "optotrak_bridge",
        scenario_file=str(scenario),
        source="csv",
        csv_file="csv/hand_held_approach.csv",
    )
    frames = probe.collect("/optotrak/object_pose", 200, timeout=30)
    t, path, _, _ = read_trajectory_csv(scenarios / "csv" / "hand_held_approach.csv")
    dense = np.array(
        [np.interp(np.linspace(t[0], t[-1], 20000), t, path[:, k]) for k in range(3)]
    ).T
    samples = [s for f in frames for s in f.samples if s.valid]
    assert len(samples) >= 300
    for s in samples[::10]:
        p = np.array([s.position.x, s.position.y, s.position.z])
        assert np.min(np.linalg.norm(dense - p, axis=1)) < 2e-3
    stamps = [to_seconds(s.stamp) for s in samples]
    assert np.median(np.diff(stamps)) == pytest.approx(1e-3, rel=0.05)


def test_the_bridge_reports_a_turning_rigid_body_pose_over_topics(tmp_path, probe, graph):
    """The bridge reports a turning rigid body's pose over topics.

    Pass: a box with two markers besides its stick's, turning at 1 rad/s about the vertical on a
    conveyor out of the arm's way, gives /optotrak/object_pose samples with orientation_valid, the
    orientation within 1 deg of its script at the sample's stamp, and a finite 6x6 covariance.
    """
    from grasp_msgs.msg import ObjectPoseFrame

    from geograsp_core.object_motion import motion_from_config
    from geograsp_core.rotations import angle_between
    from geograsp_core.transforms import quaternion_to_matrix

    motion = {
        "kind": "conveyor",
        "start": [0.0, -0.8, 1.3],
        "velocity": [0.05, 0.0, 0.0],
        "turning": {"rotation": [0.3, 0.0, 0.0], "angular_velocity": [0.0, 0.0, 1.0]},
    }
    data = {
        "name": "turning_box",
        "seed": 3,
        "duration": 5.0,
        "grasp_surface": "plane:0,0,1,0.3",
        "object": {
            "shape": "box",
            "size": [0.06, 0.06, 0.12],
            "markers": [[0.04, 0.0, 0.02], [0.0, 0.03, -0.03]],
            "motion": motion,
        },
    }
    path = tmp_path / "box.yaml"
    path.write_text(yaml.safe_dump(data))
    script = motion_from_config(motion, tmp_path)
    probe.subscribe(ObjectPoseFrame, "/optotrak/object_pose", STREAM)
    graph.start("optotrak_bridge", scenario_file=str(path))
    graph.start("sarcos_sim", scenario_file=str(path))
    frames = probe.collect("/optotrak/object_pose", 20, timeout=60)
    samples = [s for f in frames for s in f.samples]
    assert len(samples) >= 20
    for s in samples:
        assert s.valid and s.orientation_valid and s.visible_markers == 4
        o = s.orientation
        seen = quaternion_to_matrix(o.x, o.y, o.z, o.w)
        assert angle_between(seen, script.state(to_seconds(s.stamp)).rotation) < np.radians(1.0)
        assert np.all(np.isfinite(s.pose_covariance))
