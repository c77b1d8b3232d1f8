"""ir_proximity node: fingertip IR voltages from the ground truth and the sensor model.

Reads ``/sim/ground_truth`` (the simulator's exact state at every physics step, one frame per
lockstep barrier) and runs the :class:`~ir_proximity.sampler.IrSampler` on it: every
``1/sample_rate`` s of simulated time each sensor's axis is cast against the object (shape from the
scenario), and distance and incidence become a voltage with noise drawn per (seed, node, step). For
each ground-truth frame it publishes, stamped with the frame's step, ``/ir/proximity``
(grasp_msgs/IrProximity: the readings delivered by then, ``latency`` s after they were taken; its
lockstep answer) and ``/ir/object_pose`` (grasp_msgs/ObjectPoseFrame: for a ball, its centre
localized from the newest delivered reading alone, :mod:`ir_proximity.hand_localization`, in the
base frame with its covariance; no sample when the readings do not determine it). The controller
fuses the latter with the OPTOTRAK samples. It acts on each frame once it has it, never on a clock.
"""

from __future__ import annotations

from pathlib import Path

from grasp_msgs.msg import IrProximity, IrSample, ObjectPoseFrame, ObjectPoseSample
from visualization_msgs.msg import MarkerArray

from geograsp_core.arm_model import load_arm_model
from geograsp_core.scenario import load_scenario
from geograsp_core.sim_clock import StepClock, StepClockError
from geograsp_core import kinematics_kernels
from geograsp_ros import scene, topics
from geograsp_ros.node_runtime import (
    PolledInputs,
    TrafficStats,
    end_process,
    load_kernels,
    run_node,
    timed,
)
from geograsp_ros.parameters import ParameterError, ParamSpec, declare_parameters
from geograsp_ros.qos import STREAM
from geograsp_ros.sensor_node import SensorNode
from geograsp_ros.stamps import from_ns

from . import ir_kernels
from .localize import LocalizationError
from .model import IrModelError, PolynomialIrModel
from .sampler import IrFix, IrReading, IrSampler, IrSamplingConfig


PARAMS = [
    ParamSpec("scenario_file", "", "Scenario YAML (object shape, albedo); required"),
    ParamSpec(
        "scene_rate",
        25.0,
        "Rate of /ir/scene, the rays coloured by voltage (simulated time)",
        "Hz",
        0.1,
        1000.0,
    ),
    ParamSpec(
        "sample_rate",
        IrSamplingConfig.sample_rate,
        "Sensor sampling rate (simulated time)",
        "Hz",
        1.0,
        5000.0,
    ),
    ParamSpec(
        "latency",
        IrSamplingConfig.latency,
        "Delay from a reading to its delivery (the IR sample age)",
        "s",
        0.0,
        1.0,
    ),
    ParamSpec("noise_sigma", IrSamplingConfig.noise_sigma, "Voltage noise", "V", 0.0, 1.0),
    ParamSpec(
        "model_file",
        "",
        "IR model for localization (geograsp calibrate ir); empty: the sensor's own law",
    ),
    ParamSpec(
        "localize",
        IrSamplingConfig.localize,
        "Publish /ir/object_pose for a ball localized from the readings",
    ),
]


class IrProximityNode(SensorNode):
    model_phase = "sensor model and localization"

    def __init__(self, **node_kwargs) -> None:
        super().__init__("ir_proximity", **node_kwargs)
        # numba loads cached kernels on a first call: now, not at the first lockstep step
        load_kernels(kinematics_kernels, ir_kernels)
        self.stats = TrafficStats(self.get_name())
        p = declare_parameters(self, PARAMS)
        if not p["scenario_file"]:
            raise ParameterError("ir_proximity: parameter 'scenario_file' is required")
        scenario = load_scenario(p["scenario_file"])
        self.obj = scenario.object
        self.arm = load_arm_model()
        self.sensors = self.arm.hand.ir_sensors
        try:
            self.config = IrSamplingConfig(
                sample_rate=p["sample_rate"],
                latency=p["latency"],
                noise_sigma=p["noise_sigma"],
                localize=p["localize"],
            )
            self.model = PolynomialIrModel.load(Path(p["model_file"])) if p["model_file"] else None
        except (ValueError, IrModelError) as exc:
            raise ParameterError(f"ir_proximity: {exc}") from exc
        self.sampler: IrSampler | None = None  # made when the simulator's step and seed are known
        self.pub = self.create_publisher(IrProximity, topics.IR_PROXIMITY, STREAM)
        self.pub_pose = self.create_publisher(ObjectPoseFrame, topics.IR_POSE, STREAM)
        self.pub_scene = self.create_publisher(MarkerArray, topics.IR_SCENE, STREAM)
        self.scene_period_ns = round(1e9 / p["scene_rate"])
        self.inputs = PolledInputs(self, self.stats)
        # it answers each frame with its fix (possibly empty), which the controller waits for; its
        # readings go out with it
        self.loop = self.answer_frames(
            self.pub_pose,
            [self.pub.topic_name, self.pub_pose.topic_name],
            self.config.latency,
            "ir_sampling",
        )
        self.loop.start()
        self.watch_loop()

    def _make_sampler(self, clock: StepClock, seed: int) -> IrSampler:
        try:
            return IrSampler(self.arm, self.obj, clock, self.config, seed, model=self.model)
        except (StepClockError, LocalizationError) as exc:
            raise ParameterError(f"ir_proximity: {exc}") from exc

    @timed("publish frames")
    def _publish(
        self, stamp_ns: int, released: tuple[list[IrReading], IrFix | None]
    ) -> None:
        """Publish the frame's fix (an empty frame without one) and the readings it released."""
        readings, fix = released
        stamp = from_ns(stamp_ns)
        frame = ObjectPoseFrame()  # every frame, empty without a fix: the controller waits for it
        frame.header.stamp = stamp
        frame.header.frame_id = "base"
        frame.sequence = self.stats.published[self.pub_pose.topic_name]
        if fix is not None:
            out = ObjectPoseSample(stamp=from_ns(fix.stamp_ns), valid=True, visible_markers=0)
            out.position.x, out.position.y, out.position.z = (float(v) for v in fix.position)
            out.position_covariance = [float(v) for v in fix.covariance.ravel()]
            frame.samples = [out]
        self.pub_pose.publish(frame)
        self.stats.published[self.pub_pose.topic_name] += 1
        msg = IrProximity()
        msg.header.stamp = stamp
        msg.header.frame_id = "dh_frame_7"
        msg.sequence = self.stats.published[self.pub.topic_name]
        msg.sensor_ids = [s.sensor_id for s in self.sensors]
        msg.min_range = self.sampler.physics.params.min_range
        msg.max_range = self.sampler.physics.params.max_range
        msg.sample_period = self.sampler.clock.time(self.sampler.sample_every)
        msg.samples = [
            IrSample(
                stamp=from_ns(r.stamp_ns), voltage=r.voltage.tolist(), in_range=list(r.in_range)
            )
            for r in readings
        ]
        self.pub.publish(msg)
        self.stats.published[self.pub.topic_name] += 1
        if readings and self.scene_due(stamp_ns):
            self._publish_scene(stamp_ns, readings[-1])

    def _publish_scene(self, stamp_ns: int, reading: IrReading) -> None:
        """Publish /ir/scene: each sensor's ray, coloured by its newest voltage.

        /ir/scene: each sensor's ray along its axis (+z of its ``<id>_ir`` frame) to the end of its
        range, coloured by its newest voltage (blue: nothing near, red: close).
        """
        params = self.sampler.physics.params
        rays = [
            scene.segments(
                f"ir/{s.sensor_id}",
                0,
                f"{s.sensor_id}_ir",
                stamp_ns,
                [((0.0, 0.0, 0.0), (0.0, 0.0, params.max_range))],
                [scene.voltage_colour(float(v), params.electrical_min, params.electrical_max)],
            )
            for s, v in zip(self.sensors, reading.voltage)
        ]
        self.pub_scene.publish(scene.scene(rays))
        self.stats.published[self.pub_scene.topic_name] += 1

    def destroy_node(self) -> None:
        self.stats.extra["inputs_rejected"] = dict(self.truth.validator.rejected)
        if self.sampler is not None:
            self.stats.extra["ir_fixes"] = self.sampler.fixes
        super().destroy_node()


def main(args=None) -> int:
    return run_node(IrProximityNode, args)


if __name__ == "__main__":
    end_process(main())
