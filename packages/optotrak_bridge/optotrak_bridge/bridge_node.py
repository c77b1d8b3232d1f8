"""optotrak_bridge node: the simulated OPTOTRAK, sampled on the simulated clock.

Source ``sim`` (default): reads ``/sim/object_truth`` and ``/joint_states`` (for occlusion by the arm) and
samples the markers every ``1/sample_rate`` s of simulated time. Between truth messages the object state is
carried forward with its velocity and acceleration (exact for the scripted motions at truth rates >= the
sample rate, and to micrometres for the sinusoids at the default 250 Hz truth rate). The sampling clock
is the newest stamp of either input (joint states come at 1 kHz), so samples are made on time even
when the truth arrives less often. Source ``csv`` replays a recorded trajectory file (``t,x,y,z``) through the same marker model.

Publishes ``/optotrak/object_pose`` (grasp_msgs/ObjectPoseFrame, the control path: by default every
sample in its own message) and ``/optotrak/markers`` (grasp_msgs/OptotrakFrame, the raw markers: by
default 10 samples per message), after the configured latency. Stamps are measurement times.
"""
from __future__ import annotations

import math
import time
from collections import deque

import numpy as np
from geometry_msgs.msg import Point
from grasp_msgs.msg import MarkerSample, ObjectPoseFrame, ObjectPoseSample, OptotrakFrame

from geograsp_controller.arm_model import load_arm_model
from geograsp_controller.ground_truth import GroundTruthInputs, SampleClock
from geograsp_controller.node_runtime import LoopNode, PolledInputs, RateLoop, TrafficStats, run_node
from geograsp_controller.parameters import ParameterError, ParamSpec, declare_parameters
from geograsp_controller.stamps import to_stamp
from geograsp_controller.qos import STREAM, TRACKED_STREAM
from geograsp_controller.scenario import load_scenario
from geograsp_controller.trajectory_csv import TrajectoryFileError, read_trajectory_csv

from .tracker_model import OptotrakModel, TrackerConfig

MARKER_IDS = ("stick_near", "stick_far")

PARAMS = [
    ParamSpec("scenario_file", "", "Scenario YAML (seed, real-time factor, CSV source); required"),
    ParamSpec("source", "sim", "Where object poses come from", choices=("sim", "csv")),
    ParamSpec("csv_file", "", "Trajectory CSV (t,x,y,z) for source=csv, relative to the scenario file"),
    ParamSpec("sample_rate", 1000.0, "OPTOTRAK sampling rate (simulated time)", "Hz", 1.0, 5000.0),
    ParamSpec("pose_samples_per_message", 2, "Samples per /optotrak/object_pose message (the control path)", "",
              1, 100),
    ParamSpec("marker_samples_per_message", 10, "Samples per /optotrak/markers message (raw data for recording and "
              "inspection)", "", 1, 1000),
    ParamSpec("latency", 0.0, "Delay from a sample's measurement to its publication (simulated time)", "s", 0.0, 1.0),
    ParamSpec("noise_sigma", 1e-4, "Marker position noise, per axis", "m", 0.0, 0.05),
    ParamSpec("marker_distances", [0.15, 0.25], "Marker distances from the ball centre along the stick", "m",
              0.01, 2.0),
    ParamSpec("receivers", [1.6, -0.45, 1.2, 1.6, 0.0, 1.2, 1.6, 0.45, 1.2],
              "Camera-bar receiver positions, x y z per receiver, base frame", "m", -10.0, 10.0),
    ParamSpec("occlusion", True, "Hide markers whose line of sight the arm blocks"),
    ParamSpec("occlusion_rate", 250.0, "Rate of the line-of-sight tests (simulated time); samples in between reuse "
              "the last visibility", "Hz", 1.0, 5000.0),
    ParamSpec("real_time_factor", 0.0, "Wall pacing of the loop; 0 takes the scenario's value", "", 0.0, 4.0),
]


class OptotrakBridgeNode(LoopNode):
    def __init__(self, **node_kwargs) -> None:
        super().__init__("optotrak_bridge", **node_kwargs)
        self.stats = TrafficStats(self.get_name())
        p = declare_parameters(self, PARAMS)
        if not p["scenario_file"]:
            raise ParameterError("optotrak_bridge: parameter 'scenario_file' is required")
        scenario = load_scenario(p["scenario_file"])
        receivers = p["receivers"]
        if len(receivers) % 3 or not receivers:
            raise ParameterError("receivers: need x y z for each receiver (a multiple of 3 values)")
        self.arm = load_arm_model()
        config = TrackerConfig(marker_distances=tuple(p["marker_distances"]),
                               receivers=tuple(tuple(receivers[i:i + 3]) for i in range(0, len(receivers), 3)),
                               noise_sigma=p["noise_sigma"], occlusion=p["occlusion"])
        try:
            self.model = OptotrakModel(config, self.arm, np.random.default_rng(scenario.seed + 101))
        except ValueError as exc:
            raise ParameterError(f"optotrak_bridge: {exc}") from exc
        self.period = 1.0 / p["sample_rate"]
        self.pose_batch = p["pose_samples_per_message"]
        self.marker_batch = p["marker_samples_per_message"]
        self.marker_pending: list = []
        self.latency = p["latency"]
        self.source = p["source"]
        self.csv_motion = None
        if self.source == "csv":
            try:
                t, pos, _vel, _acc = read_trajectory_csv((scenario.base_dir / p["csv_file"]).resolve())
            except TrajectoryFileError as exc:
                raise ParameterError(f"optotrak_bridge: csv_file: {exc}") from exc
            self.csv_motion = (t, pos)
        self.pub_markers = self.create_publisher(OptotrakFrame, "/optotrak/markers", STREAM)
        self.pub_pose = self.create_publisher(ObjectPoseFrame, "/optotrak/object_pose", TRACKED_STREAM)
        self.inputs = PolledInputs(self, self.stats)
        self.truth = GroundTruthInputs(self.inputs, self.arm)
        self.clock = SampleClock(self.period)
        self.occlusion_period = 1.0 / p["occlusion_rate"]
        self.visible: np.ndarray | None = None
        self.visible_time = -math.inf
        self.pending: deque = deque()
        self.t_start_wall = time.time()
        rtf = p["real_time_factor"] or scenario.real_time_factor
        self.loop = RateLoop(min(p["sample_rate"], 1000.0) * rtf, self._step, "optotrak_sampling")
        self.loop.start()
        self.watch_loop()

    def _object_state_at(self, t: float):
        if self.csv_motion is not None:
            times, positions = self.csv_motion
            rel = t - self.t_start_wall
            return np.array([np.interp(rel, times, positions[:, k]) for k in range(3)]), (0.0, 0.0, 0.0, 1.0)
        return self.truth.object_at(t)

    def _step(self) -> None:
        self.truth.update()
        if self.csv_motion is not None:
            now = time.time()
        elif not self.truth.ready:
            return
        else:
            now = self.truth.sim_time
        for t in self.clock.due(now):
            centre, orientation = self._object_state_at(t)
            if self.visible is None or t - self.visible_time >= self.occlusion_period - 1e-9:
                self.visible = self.model.visibility(centre, orientation, self.truth.q)
                self.visible_time = t
            self.pending.append((t, self.model.sample(centre, orientation, self.truth.q, self.visible)))
        while len(self.pending) >= self.pose_batch and self.pending[self.pose_batch - 1][0] + self.latency <= now + 1e-9:
            released = [self.pending.popleft() for _ in range(self.pose_batch)]
            self._publish_poses(released)
            self.marker_pending.extend(released)
            if len(self.marker_pending) >= self.marker_batch:
                self._publish_markers(self.marker_pending)
                self.marker_pending = []

    def _publish_poses(self, samples) -> None:
        poses = ObjectPoseFrame()
        poses.header.stamp = to_stamp(samples[-1][0])
        poses.header.frame_id = "base"
        poses.sequence = self.stats.published["/optotrak/object_pose"]
        for t, s in samples:
            pose = ObjectPoseSample(stamp=to_stamp(t), valid=s.valid, visible_markers=int(np.sum(s.visible)))
            pose.position.x, pose.position.y, pose.position.z = (float(v) for v in s.centre)
            pose.position_covariance = s.covariance.ravel().tolist()
            poses.samples.append(pose)
        self.pub_pose.publish(poses)
        self.stats.published["/optotrak/object_pose"] += 1

    def _publish_markers(self, samples) -> None:
        frame = OptotrakFrame()
        frame.header.stamp = to_stamp(samples[-1][0])
        frame.header.frame_id = "base"
        frame.sequence = self.stats.published["/optotrak/markers"]
        frame.marker_ids = list(MARKER_IDS)
        frame.sample_period = self.period
        for t, s in samples:
            frame.samples.append(MarkerSample(
                stamp=to_stamp(t), positions=[Point(x=float(m[0]), y=float(m[1]), z=float(m[2])) for m in s.positions],
                visible=[bool(v) for v in s.visible]))
        self.pub_markers.publish(frame)
        self.stats.published["/optotrak/markers"] += 1

    def destroy_node(self) -> None:
        self.stats.extra["inputs_rejected"] = dict(self.truth.validator.rejected)
        super().destroy_node()


def main(args=None) -> int:
    return run_node(OptotrakBridgeNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
