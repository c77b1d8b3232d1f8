"""optotrak_bridge node: the simulated OPTOTRAK, sampled on the simulator's steps.

Source ``sim`` (default): reads ``/sim/ground_truth`` (the simulator's exact state at every physics
step, one frame per lockstep barrier) and runs the
:class:`~optotrak_bridge.sampler.OptotrakSampler` on it: markers sampled at ``sample_rate`` of
simulated time, hidden when the arm blocks their line of sight, with noise drawn per (seed, node,
step), delivered ``latency`` s later. For each ground-truth frame it publishes one
``/optotrak/object_pose`` frame (grasp_msgs/ObjectPoseFrame, stamped with the frame's step: its
lockstep answer) holding the samples delivered by then, possibly none, and every
``marker_samples_per_message`` samples an ``/optotrak/markers`` frame (the raw markers). It acts on
each frame once it has it, never on a clock.

Source ``csv`` replays a trajectory file (``t,x,y,z``) through the same marker model without a
simulator, on the wall clock from the node's start (stamps from 0), for replaying recorded motions
by themselves.
"""

from __future__ import annotations

import numpy as np
from geometry_msgs.msg import Point
from grasp_msgs.msg import MarkerSample, ObjectPoseFrame, ObjectPoseSample, OptotrakFrame
from visualization_msgs.msg import MarkerArray

from geograsp_core.arm_model import load_arm_model
from geograsp_core.scenario import load_scenario
from geograsp_core.sim_clock import StepClock, StepClockError
from geograsp_core.trajectory_csv import TrajectoryFileError, read_trajectory_csv
from geograsp_core import kinematics_kernels, rigid_body_kernels
from geograsp_ros import scene, topics
from geograsp_ros.node_runtime import (
    PolledInputs,
    RateLoop,
    TrafficStats,
    end_process,
    load_kernels,
    run_node,
    timed,
)
from geograsp_ros.parameters import ParameterError, ParamSpec, declare_parameters
from geograsp_ros.qos import STREAM, TRACKED_STREAM
from geograsp_ros.sensor_node import SensorNode
from geograsp_ros.stamps import from_ns

from . import tracker_kernels
from .sampler import DeliveredSample, OptotrakSampler, SamplingConfig
from .tracker_model import OptotrakModel, TrackerConfig

MARKER_IDS = ("stick_near", "stick_far")  # the stick's two markers; more are numbered


def marker_ids(stick: int, body: int) -> list[str]:
    """Return the names of the stick's ``stick`` markers and the body's ``body`` markers."""
    names = list(MARKER_IDS) if stick == 2 else [f"stick_{k + 1}" for k in range(stick)]
    return names + [f"body_{k + 1}" for k in range(body)]


CSV_BATCH = 4  # samples per /optotrak/object_pose message of a csv replay

PARAMS = [
    ParamSpec("scenario_file", "", "Scenario YAML (seed, CSV source); required"),
    ParamSpec("source", "sim", "Where object poses come from", choices=("sim", "csv")),
    ParamSpec(
        "csv_file", "", "Trajectory CSV (t,x,y,z) for source=csv, relative to the scenario file"
    ),
    ParamSpec(
        "scene_rate",
        25.0,
        "Rate of /optotrak/scene, the markers seen (simulated time)",
        "Hz",
        0.1,
        1000.0,
    ),
    ParamSpec(
        "sample_rate",
        SamplingConfig.sample_rate,
        "OPTOTRAK sampling rate (simulated time)",
        "Hz",
        1.0,
        5000.0,
    ),
    ParamSpec(
        "marker_samples_per_message",
        10,
        "Samples per /optotrak/markers message (raw data for recording and inspection)",
        "",
        1,
        1000,
    ),
    ParamSpec(
        "latency",
        SamplingConfig.latency,
        "Delay from a sample's measurement to its delivery (simulated time)",
        "s",
        0.0,
        1.0,
    ),
    ParamSpec(
        "latency_jitter",
        SamplingConfig.latency_jitter,
        "Uniform extra delay per sample, 0 to this",
        "s",
        0.0,
        1.0,
    ),
    ParamSpec(
        "noise_sigma", TrackerConfig.noise_sigma, "Marker position noise, per axis", "m", 0.0, 0.05
    ),
    ParamSpec(
        "marker_distances",
        list(TrackerConfig.marker_distances),
        "Marker distances from the ball centre along the stick",
        "m",
        0.01,
        2.0,
    ),
    ParamSpec(
        "receivers",
        [c for r in TrackerConfig.receivers for c in r],
        "Camera-bar receiver positions, x y z per receiver, base frame",
        "m",
        -10.0,
        10.0,
    ),
    ParamSpec("occlusion", True, "Hide markers whose line of sight the arm blocks"),
    ParamSpec(
        "occlusion_rate",
        SamplingConfig.occlusion_rate,
        "Rate of the line-of-sight tests (simulated time); "
        "samples in between reuse the last visibility",
        "Hz",
        1.0,
        5000.0,
    ),
    ParamSpec(
        "dropout_start", 0.0, "Every marker hidden from this simulated time ...", "s", 0.0, 1e6
    ),
    ParamSpec("dropout_duration", 0.0, "... for this long (0: no forced dropout)", "s", 0.0, 1e6),
    ParamSpec("sample_drop_probability", 0.0, "Chance that a whole sample is lost", "", 0.0, 1.0),
    ParamSpec(
        "real_time_factor",
        1.0,
        "Wall pacing of a csv replay (simulated s per wall s)",
        "",
        0.01,
        4.0,
    ),
]


class OptotrakBridgeNode(SensorNode):
    model_phase = "tracker model"

    def __init__(self, **node_kwargs) -> None:
        super().__init__("optotrak_bridge", **node_kwargs)
        # numba loads cached kernels on a first call: now, not at the first lockstep step
        load_kernels(kinematics_kernels, rigid_body_kernels, tracker_kernels)
        self.stats = TrafficStats(self.get_name())
        p = declare_parameters(self, PARAMS)
        if not p["scenario_file"]:
            raise ParameterError("optotrak_bridge: parameter 'scenario_file' is required")
        scenario = load_scenario(p["scenario_file"])
        receivers = p["receivers"]
        if len(receivers) % 3 or not receivers:
            raise ParameterError(
                "receivers: need x y z for each receiver (a multiple of 3 values)"
            )
        self.arm = load_arm_model()
        tracker = TrackerConfig(
            marker_distances=tuple(p["marker_distances"]),
            receivers=tuple(tuple(receivers[i:i + 3]) for i in range(0, len(receivers), 3)),
            noise_sigma=p["noise_sigma"],
            occlusion=p["occlusion"],
            body_markers=scenario.object.markers,
        )
        try:
            self.sampling = SamplingConfig(
                sample_rate=p["sample_rate"],
                latency=p["latency"],
                latency_jitter=p["latency_jitter"],
                occlusion_rate=p["occlusion_rate"],
                dropout_start=p["dropout_start"],
                dropout_duration=p["dropout_duration"],
                sample_drop_probability=p["sample_drop_probability"],
            )
            self.model = OptotrakModel(tracker, self.arm, np.random.default_rng(0))
            self.marker_ids = marker_ids(len(tracker.marker_distances), len(tracker.body_markers))
        except ValueError as exc:
            raise ParameterError(f"optotrak_bridge: {exc}") from exc
        self.sampler: OptotrakSampler | None = (
            None  # made when the simulator's step and seed are known
        )
        self.scenario_seed = scenario.seed
        self.sample_period = 1.0 / p["sample_rate"]
        self.marker_batch = p["marker_samples_per_message"]
        self.marker_pending: list[DeliveredSample] = []
        self.pub_markers = self.create_publisher(OptotrakFrame, topics.OPTOTRAK_MARKERS, STREAM)
        self.pub_pose = self.create_publisher(
            ObjectPoseFrame, topics.OPTOTRAK_POSE, TRACKED_STREAM
        )
        self.pub_scene = self.create_publisher(MarkerArray, topics.OPTOTRAK_SCENE, STREAM)
        self.scene_period_ns = round(1e9 / p["scene_rate"])
        self.inputs = PolledInputs(self, self.stats)
        if p["source"] == "csv":
            try:
                t, pos, _vel, _acc = read_trajectory_csv(
                    (scenario.base_dir / p["csv_file"]).resolve()
                )
            except TrajectoryFileError as exc:
                raise ParameterError(f"optotrak_bridge: csv_file: {exc}") from exc
            self.csv_motion = (t, pos)
            self._csv_step = 0
            self.sampler = self._make_sampler(StepClock.from_rate(p["sample_rate"]), scenario.seed)
            self.loop = RateLoop(
                p["sample_rate"] / CSV_BATCH * p["real_time_factor"],
                self._csv_step_once,
                "optotrak_csv_replay",
            )
        else:
            # samples arrive `latency` (or later, with jitter) after they are taken
            self.loop = self.answer_frames(
                self.pub_pose,
                [self.pub_pose.topic_name, self.pub_markers.topic_name],
                self.sampling.latency,
                "optotrak_sampling",
            )
        self.loop.start()
        self.watch_loop()

    # ------------------------------------------------------------------ simulator source
    def _make_sampler(self, clock: StepClock, seed: int) -> OptotrakSampler:
        try:
            return OptotrakSampler(self.model, clock, self.sampling, seed)
        except StepClockError as exc:
            raise ParameterError(f"optotrak_bridge: {exc}") from exc

    def _sampler_made(self) -> None:
        self.marker_pending = []  # a new simulation: the old batch of markers is not sent

    @timed("publish frames")
    def _publish(self, stamp_ns: int, delivered: list[DeliveredSample]) -> None:
        """Return the pose frame of one barrier, then the markers when a batch is full."""
        poses = ObjectPoseFrame()
        poses.header.stamp = from_ns(stamp_ns)
        poses.header.frame_id = "base"
        poses.sequence = self.stats.published[self.pub_pose.topic_name]
        for d in delivered:
            s = d.sample
            pose = ObjectPoseSample(
                stamp=from_ns(d.stamp_ns), valid=s.valid, visible_markers=int(np.sum(s.visible))
            )
            pose.position.x, pose.position.y, pose.position.z = (float(v) for v in s.centre)
            pose.position_covariance = s.covariance.ravel().tolist()
            o = pose.orientation
            o.x, o.y, o.z, o.w = (float(v) for v in s.orientation)
            pose.orientation_valid = bool(s.orientation_valid)
            pose.pose_covariance = s.pose_covariance.ravel().tolist()
            poses.samples.append(pose)
        self.marker_pending.extend(delivered)
        if len(self.marker_pending) >= self.marker_batch:
            self._publish_markers(self.marker_pending)
            self.marker_pending = []
        self.pub_pose.publish(poses)
        self.stats.published[self.pub_pose.topic_name] += 1
        if delivered and self.scene_due(stamp_ns):
            self._publish_scene(stamp_ns, delivered[-1])

    def _publish_scene(self, stamp_ns: int, newest: DeliveredSample) -> None:
        """/optotrak/scene: the markers of the newest sample that the camera bar saw.

        Noisy, as measured.
        """
        s = newest.sample
        seen = [p for p, v in zip(s.positions, s.visible) if v and np.all(np.isfinite(p))]
        self.pub_scene.publish(
            scene.scene(
                [scene.points("optotrak/markers", 0, "base", stamp_ns, seen, 0.012, scene.MARKERS)]
            )
        )
        self.stats.published[self.pub_scene.topic_name] += 1

    def _publish_markers(self, samples: list[DeliveredSample]) -> None:
        frame = OptotrakFrame()
        frame.header.stamp = from_ns(samples[-1].stamp_ns)
        frame.header.frame_id = "base"
        frame.sequence = self.stats.published[self.pub_markers.topic_name]
        frame.marker_ids = self.marker_ids
        frame.sample_period = self.sample_period
        for d in samples:
            s = d.sample
            frame.samples.append(
                MarkerSample(
                    stamp=from_ns(d.stamp_ns),
                    positions=[
                        Point(x=float(m[0]), y=float(m[1]), z=float(m[2])) for m in s.positions
                    ],
                    visible=[bool(v) for v in s.visible],
                )
            )
        self.pub_markers.publish(frame)
        self.stats.published[self.pub_markers.topic_name] += 1

    # ------------------------------------------------------------------ csv source
    def _csv_step_once(self) -> None:
        """CSV_BATCH samples of the replay per loop period (wall clock).

        The CSV's positions, no arm in the way.
        """
        times, positions = self.csv_motion
        delivered = []
        for _ in range(CSV_BATCH):
            step = self._csv_step
            self._csv_step += 1
            t = step * self.sample_period
            centre = np.array([np.interp(t, times, positions[:, k]) for k in range(3)])
            ns = round(t * 1e9)
            sample = self.model.sample(
                centre, (0.0, 0.0, 0.0, 1.0), None, rng=self.sampler.noise.at(step)
            )
            delivered.append(DeliveredSample(ns, sample))
        self._publish(delivered[-1].stamp_ns, delivered)

    def destroy_node(self) -> None:
        truth = getattr(self, "truth", None)
        if truth is not None:
            self.stats.extra["inputs_rejected"] = dict(truth.validator.rejected)
        super().destroy_node()


def main(args=None) -> int:
    return run_node(OptotrakBridgeNode, args)


if __name__ == "__main__":
    end_process(main())
