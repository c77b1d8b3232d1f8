"""ir_proximity node: fingertip IR voltages from the ground-truth geometry and the physical sensor model.

Reads ``/joint_states`` (hand pose by forward kinematics) and ``/sim/object_truth``; every
``1/sample_rate`` s of simulated time it casts each sensor's axis against the object (shape from the
scenario), computes distance and incidence angle, and turns them into a voltage
(:mod:`ir_proximity.sensor_physics`). Publishes ``/ir/proximity`` (grasp_msgs/IrProximity) with
``samples_per_message`` samples of all sensors per message.
"""
from __future__ import annotations

import math

import numpy as np
from builtin_interfaces.msg import Time
from grasp_msgs.msg import IrProximity, IrSample, ObjectState
from rclpy.node import Node
from sensor_msgs.msg import JointState

from geograsp_controller.arm_model import load_arm_model
from geograsp_controller.kinematics import fk
from geograsp_controller.node_runtime import PolledInputs, RateLoop, TrafficStats, run_node
from geograsp_controller.parameters import ParameterError, ParamSpec, declare_parameters
from geograsp_controller.stamps import to_seconds, to_stamp
from geograsp_controller.qos import LATEST, STREAM
from geograsp_controller.scenario import ObjectSpec, load_scenario
from geograsp_controller.transforms import quaternion_to_matrix

from .ray_geometry import MISS, ray_box, ray_cylinder, ray_sphere
from .sensor_physics import IrSensorModel, IrSensorParameters

PARAMS = [
    ParamSpec("scenario_file", "", "Scenario YAML (object shape, albedo, seed); required"),
    ParamSpec("sample_rate", 1000.0, "Sensor sampling rate (simulated time)", "Hz", 1.0, 5000.0),
    ParamSpec("samples_per_message", 5, "Samples batched into one /ir/proximity message", "", 1, 100),
    ParamSpec("noise_sigma", IrSensorParameters.noise_sigma, "Voltage noise", "V", 0.0, 1.0),
    ParamSpec("real_time_factor", 0.0, "Wall pacing of the loop; 0 takes the scenario's value", "", 0.0, 4.0),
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


class IrProximityNode(Node):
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
        self.inputs = PolledInputs(self, self.stats)
        self.inputs.add(ObjectState, "/sim/object_truth", LATEST)
        self.inputs.add(JointState, "/joint_states", LATEST)
        self.truth: ObjectState | None = None
        self.truth_time = -math.inf
        self.sim_time = -math.inf          # newest simulated time seen on any input
        self.q: np.ndarray | None = None
        self.next_sample_time: float | None = None
        self.pending: list[IrSample] = []
        rtf = p["real_time_factor"] or scenario.real_time_factor
        # One loop pass per message: each pass makes every sample that is due.
        self.loop = RateLoop(min(p["sample_rate"] / self.batch, 1000.0) * rtf, self._step, "ir_sampling")
        self.loop.start()
        self.create_timer(0.5, self._check_loop)

    def _latest_inputs(self) -> None:
        for msg in self.inputs.drain("/joint_states"):
            names = list(msg.name)
            try:
                self.q = np.array([msg.position[names.index(n)] for n in self.arm.joint_names])
            except (ValueError, IndexError):
                continue
            self.sim_time = max(self.sim_time, to_seconds(msg.header.stamp))
        for msg in self.inputs.drain("/sim/object_truth"):
            self.truth = msg
            self.truth_time = to_seconds(msg.header.stamp)
            self.sim_time = max(self.sim_time, self.truth_time)

    def _sample(self, t: float) -> IrSample:
        msg = self.truth
        dt = t - self.truth_time
        centre = np.array([msg.position.x + msg.velocity.x * dt + 0.5 * msg.acceleration.x * dt * dt,
                           msg.position.y + msg.velocity.y * dt + 0.5 * msg.acceleration.y * dt * dt,
                           msg.position.z + msg.velocity.z * dt + 0.5 * msg.acceleration.z * dt * dt])
        o = msg.orientation
        rotation = quaternion_to_matrix(o.x, o.y, o.z, o.w)
        flange = fk(self.q, self.arm)
        voltages, in_range = [], []
        for sensor in self.sensors:
            pose = flange @ sensor.transform
            distance, incidence = distance_to_object(pose[:3, 3], pose[:3, 2], self.obj, centre, rotation)
            v, ok = self.model.measure(distance, incidence, self.obj.albedo, self.rng)
            voltages.append(v)
            in_range.append(ok)
        return IrSample(stamp=to_stamp(t), voltage=voltages, in_range=in_range)

    def _step(self) -> None:
        self._latest_inputs()
        if self.truth is None or self.q is None:
            return
        now = self.sim_time
        if self.next_sample_time is None:
            self.next_sample_time = math.ceil(now / self.period) * self.period
        while self.next_sample_time <= now + 1e-9:
            self.pending.append(self._sample(self.next_sample_time))
            self.next_sample_time += self.period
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

    def _check_loop(self) -> None:
        if self.loop.error is not None:
            raise RuntimeError(f"sampling loop failed: {self.loop.error!r}") from self.loop.error

    def destroy_node(self) -> None:
        self.loop.stop()
        self.inputs.destroy()
        super().destroy_node()


def main(args=None) -> int:
    return run_node(IrProximityNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
