"""ir_proximity node: fingertip IR voltages from the ground-truth geometry and the physical sensor model.

Reads ``/joint_states`` (hand pose by forward kinematics) and ``/sim/object_truth``; every
``1/sample_rate`` s of simulated time it casts each sensor's axis against the object (shape from the
scenario), computes distance and incidence angle, and turns them into a voltage
(:mod:`ir_proximity.sensor_physics`). Publishes ``/ir/proximity`` (grasp_msgs/IrProximity) with
``samples_per_message`` samples of all sensors per message.

Local sensing for the controller: for a ball, the newest sample of each message is also localized from
its voltages alone (:mod:`ir_proximity.hand_localization`, with the IR model of ``model_file`` or the
sensor's own law) and, when that succeeds, published as ``/ir/object_pose`` (grasp_msgs/ObjectPoseFrame,
base frame through the measured joint state, with its covariance: tight across the palm axis, 1 m along
it), which the controller fuses with the OPTOTRAK samples.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from grasp_msgs.msg import IrProximity, IrSample, ObjectPoseFrame, ObjectPoseSample

from geograsp_controller.arm_model import load_arm_model
from geograsp_controller.ground_truth import GroundTruthInputs, SampleClock
from geograsp_controller.kinematics import fk
from geograsp_controller.node_runtime import LoopNode, PolledInputs, RateLoop, TrafficStats, run_node
from geograsp_controller.parameters import ParameterError, ParamSpec, declare_parameters
from geograsp_controller.stamps import to_stamp
from geograsp_controller.qos import STREAM
from geograsp_controller.scenario import ObjectSpec, load_scenario
from geograsp_controller.transforms import quaternion_to_matrix

from .hand_localization import BallInHandLocalizer
from .localize import LocalizationError
from .model import IrModelError, PhysicalIrModel, PolynomialIrModel
from .ray_geometry import MISS, ray_box, ray_cylinder, ray_sphere
from .sensor_physics import IrSensorModel, IrSensorParameters

PARAMS = [
    ParamSpec("scenario_file", "", "Scenario YAML (object shape, albedo, seed); required"),
    ParamSpec("sample_rate", 1000.0, "Sensor sampling rate (simulated time)", "Hz", 1.0, 5000.0),
    ParamSpec("samples_per_message", 5, "Samples batched into one /ir/proximity message", "", 1, 100),
    ParamSpec("noise_sigma", IrSensorParameters.noise_sigma, "Voltage noise", "V", 0.0, 1.0),
    ParamSpec("real_time_factor", 0.0, "Wall pacing of the loop; 0 takes the scenario's value", "", 0.0, 4.0),
    ParamSpec("model_file", "", "IR model for localization (geograsp calibrate ir); empty: the sensor's own law"),
    ParamSpec("localize", True, "Publish /ir/object_pose for a ball localized from the readings"),
]


def distance_to_object(origin, direction, obj: ObjectSpec, centre, rotation) -> tuple[float, float]:
    """(distance m, incidence rad) along the sensor ray to the object's surface."""
    if obj.shape == "ball":
        return ray_sphere(origin, direction, centre, obj.radius)
    if obj.shape == "box":
        return ray_box(origin, direction, centre, rotation, obj.size)
    if obj.shape == "cylinder":
        return ray_cylinder(origin, direction, centre, rotation, obj.radius, obj.length)
    return MISS


class IrProximityNode(LoopNode):
    def __init__(self, **node_kwargs) -> None:
        super().__init__("ir_proximity", **node_kwargs)
        self.stats = TrafficStats(self.get_name())
        p = declare_parameters(self, PARAMS)
        if not p["scenario_file"]:
            raise ParameterError("ir_proximity: parameter 'scenario_file' is required")
        scenario = load_scenario(p["scenario_file"])
        self.obj = scenario.object
        self.arm = load_arm_model()
        self.sensors = self.arm.hand.ir_sensors
        self.model = IrSensorModel(IrSensorParameters(noise_sigma=p["noise_sigma"]))
        self.rng = np.random.default_rng(scenario.seed + 202)
        self.period = 1.0 / p["sample_rate"]
        self.batch = p["samples_per_message"]
        self.pub = self.create_publisher(IrProximity, "/ir/proximity", STREAM)
        self.localizer = None
        if p["localize"] and self.obj.shape == "ball":
            try:
                model = PolynomialIrModel.load(Path(p["model_file"])) if p["model_file"] else \
                    PhysicalIrModel(self.model.params)
                self.localizer = BallInHandLocalizer([s.transform for s in self.sensors], self.obj.radius, model,
                                                     noise_sigma=max(p["noise_sigma"], 1e-4), albedo=self.obj.albedo,
                                                     start=self.arm.hand.grasp_point[:3, 3])
            except (IrModelError, LocalizationError) as exc:
                raise ParameterError(f"ir_proximity: model_file: {exc}") from exc
        # always advertised (the graph's connection check expects it); only a ball is localized
        self.pub_pose = self.create_publisher(ObjectPoseFrame, "/ir/object_pose", STREAM)
        self._last_q = None
        self.inputs = PolledInputs(self, self.stats)
        self.truth = GroundTruthInputs(self.inputs, self.arm)
        self.clock = SampleClock(self.period)
        self.pending: list[IrSample] = []
        rtf = p["real_time_factor"] or scenario.real_time_factor
        # One loop pass per message: each pass makes every sample that is due.
        self.loop = RateLoop(min(p["sample_rate"] / self.batch, 1000.0) * rtf, self._step, "ir_sampling")
        self.loop.start()
        self.watch_loop()

    def _sample(self, t: float) -> IrSample:
        centre, orientation = self.truth.object_at(t)
        rotation = quaternion_to_matrix(*orientation)
        flange = fk(self.truth.q, self.arm)
        voltages, in_range = [], []
        for sensor in self.sensors:
            pose = flange @ sensor.transform
            distance, incidence = distance_to_object(pose[:3, 3], pose[:3, 2], self.obj, centre, rotation)
            v, ok = self.model.measure(distance, incidence, self.obj.albedo, self.rng)
            voltages.append(v)
            in_range.append(ok)
        return IrSample(stamp=to_stamp(t), voltage=voltages, in_range=in_range)

    def _step(self) -> None:
        self.truth.update()
        if not self.truth.ready or self.truth.q is None:
            return
        for t in self.clock.due(self.truth.sim_time):
            self.pending.append(self._sample(t))
            if len(self.pending) >= self.batch:
                self._publish()

    def _publish(self) -> None:
        msg = IrProximity()
        msg.header.stamp = self.pending[-1].stamp
        msg.header.frame_id = "dh_frame_7"
        msg.sequence = self.stats.published["/ir/proximity"]
        msg.sensor_ids = [s.sensor_id for s in self.sensors]
        msg.min_range = self.model.params.min_range
        msg.max_range = self.model.params.max_range
        msg.sample_period = self.period
        msg.samples = self.pending
        self.pending = []
        self.pub.publish(msg)
        self.stats.published["/ir/proximity"] += 1
        if self.localizer is not None:
            self._publish_localized(msg.samples[-1])

    def _publish_localized(self, sample: IrSample) -> None:
        """The ball's centre from the newest readings, if they determine it (near contact)."""
        q = self.truth.q
        try:
            centre, cov = self.localizer.locate(list(sample.voltage), self.arm.hand.grasp_point[:3, 3],
                                                height_sigma=0.01)
        except LocalizationError:
            return
        flange = fk(q, self.arm)
        R = flange[:3, :3]
        position = flange[:3, 3] + R @ centre
        cov_base = R @ cov @ R.T
        frame = ObjectPoseFrame()
        frame.header.stamp = sample.stamp
        frame.header.frame_id = "base"
        frame.sequence = self.stats.published["/ir/object_pose"]
        out = ObjectPoseSample()
        out.stamp = sample.stamp
        out.position.x, out.position.y, out.position.z = (float(v) for v in position)
        out.valid = True
        out.visible_markers = 0
        out.position_covariance = [float(v) for v in cov_base.ravel()]
        frame.samples = [out]
        self.pub_pose.publish(frame)
        self.stats.published["/ir/object_pose"] += 1

    def destroy_node(self) -> None:
        self.stats.extra["inputs_rejected"] = dict(self.truth.validator.rejected)
        super().destroy_node()


def main(args=None) -> int:
    return run_node(IrProximityNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
