"""geograsp_controller node: the control loop of the cell (thesis Fig 3.9).

Each cycle at ``control_rate`` (paced on the wall clock, scaled by the real-time factor):
read the sensors (``/joint_states``, ``/optotrak/object_pose``, ``/ir/proximity``, drained from their
queues), run the task state machine, compute the joint setpoint, publish ``/sarcos/joint_command``.
``/controller/desired_pose``, ``/controller/diagnostics`` and ``/grasp/status`` are published at their
own rates. Time is the simulated/robot clock carried by the ``/joint_states`` stamps.

This revision implements the states SENSOR_INIT (wait for joint states) and HOME (a joint-space move
to the home pose within the velocity limits, then holding it); the estimator, the geometric controller
and the grasp states are documented in the README's roadmap.
"""
from __future__ import annotations

import statistics
import time

import numpy as np
from geometry_msgs.msg import PoseStamped
from grasp_msgs.msg import ControllerDiagnostics, GraspStatus, IrProximity, ObjectPoseFrame
from rclpy.node import Node
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from .arm_model import load_arm_model
from .kinematics import fk
from .node_runtime import PolledInputs, RateLoop, TrafficStats, run_node
from .parameters import ParameterError, ParamSpec, declare_parameters
from .qos import LATCHED, LATEST, STREAM
from .scenario import load_scenario
from .stamps import to_seconds, to_stamp
from .transforms import matrix_to_quaternion

PARAMS = [
    ParamSpec("scenario_file", "", "Scenario YAML (grasp surface, controller, rates); required"),
    ParamSpec("control_rate", 500.0, "Control loop rate", "Hz", 10.0, 2000.0),
    ParamSpec("desired_pose_rate", 100.0, "Rate of /controller/desired_pose", "Hz", 1.0, 2000.0),
    ParamSpec("diagnostics_rate", 10.0, "Rate of /controller/diagnostics", "Hz", 0.1, 1000.0),
    ParamSpec("status_rate", 2.0, "Rate of periodic /grasp/status (also sent on every transition)", "Hz", 0.1, 100.0),
    ParamSpec("home_speed_fraction", 0.3, "Joint speed of the home move, as a fraction of each joint's limit", "",
              0.01, 1.0),
    ParamSpec("real_time_factor", 0.0, "Wall pacing of the loop; 0 takes the scenario's value", "", 0.0, 4.0),
]


class GeograspControllerNode(Node):
    def __init__(self, **node_kwargs) -> None:
        super().__init__("geograsp_controller", **node_kwargs)
        self.stats = TrafficStats(self.get_name())
        p = declare_parameters(self, PARAMS)
        if not p["scenario_file"]:
            raise ParameterError("geograsp_controller: parameter 'scenario_file' is required")
        self.scenario = load_scenario(p["scenario_file"])
        self.arm = load_arm_model()
        self.period = 1.0 / p["control_rate"]
        self.home_speed = p["home_speed_fraction"] * self.arm.max_velocity
        rate = p["control_rate"]
        self.every = {name: max(1, round(rate / p[f"{name}_rate"])) for name in ("desired_pose", "diagnostics", "status")}
        self.pub_cmd = self.create_publisher(JointTrajectory, "/sarcos/joint_command", STREAM)
        self.pub_desired = self.create_publisher(PoseStamped, "/controller/desired_pose", STREAM)
        self.pub_diag = self.create_publisher(ControllerDiagnostics, "/controller/diagnostics", STREAM)
        self.pub_status = self.create_publisher(GraspStatus, "/grasp/status", LATCHED)
        self.inputs = PolledInputs(self, self.stats)
        self.inputs.add(JointState, "/joint_states", LATEST)
        self.inputs.add(ObjectPoseFrame, "/optotrak/object_pose", STREAM)
        self.inputs.add(IrProximity, "/ir/proximity", STREAM)
        self.state = GraspStatus.STATE_SENSOR_INIT
        self.previous_state = self.state
        self.reason = "waiting for /joint_states"
        self.transitions = 0
        self.q: np.ndarray | None = None
        self.now = 0.0
        self.setpoint: np.ndarray | None = None
        self.setpoint_velocity = np.zeros(7)
        self.cycle_times: list[float] = []
        self.last_cycle_time = 0.0
        self.cycle_max = 0.0
        self.overruns = 0
        self.cycles = 0
        self.latest_pose_stamp = -np.inf
        self.cmd = JointTrajectory()
        self.cmd.joint_names = list(self.arm.joint_names)
        rtf = p["real_time_factor"] or self.scenario.real_time_factor
        self.loop = RateLoop(rate * rtf, self._cycle, "control_loop")
        self.loop.start()
        self.create_timer(0.5, self._check_loop)

    # ------------------------------------------------------------------ state machine
    def _transition(self, state: int, reason: str) -> None:
        if state == self.state:
            return
        self.previous_state, self.state, self.reason = self.state, state, reason
        self.transitions += 1
        self.get_logger().info(f"state {_state_name(self.previous_state)} -> {_state_name(state)}: {reason}")
        self._publish_status()

    def _read_sensors(self) -> None:
        for msg in self.inputs.drain("/joint_states"):
            names = list(msg.name)
            try:
                q = np.array([msg.position[names.index(n)] for n in self.arm.joint_names])
            except (ValueError, IndexError):
                continue
            if np.all(np.isfinite(q)):
                self.q = q
                self.now = to_seconds(msg.header.stamp)
        for frame in self.inputs.drain("/optotrak/object_pose"):
            if frame.samples:
                self.latest_pose_stamp = to_seconds(frame.samples[-1].stamp)
        self.inputs.drain("/ir/proximity")

    def _cycle(self) -> None:
        start = time.perf_counter()
        self._read_sensors()
        if self.state == GraspStatus.STATE_SENSOR_INIT:
            if self.q is not None:
                self.setpoint = self.q.copy()
                self._transition(GraspStatus.STATE_HOME, "joint states received: moving to the home pose")
        if self.state == GraspStatus.STATE_HOME and self.setpoint is not None:
            self._step_home()
            self._publish_command()
        self.cycles += 1
        if self.setpoint is not None and self.cycles % self.every["desired_pose"] == 0:
            self._publish_desired_pose()
        if self.cycles % self.every["status"] == 0:
            self._publish_status()
        elapsed = time.perf_counter() - start
        self.last_cycle_time = elapsed
        self.cycle_times.append(elapsed)
        if elapsed > self.loop.period:
            self.overruns += 1
        if self.cycles % self.every["diagnostics"] == 0:
            self._publish_diagnostics()

    def _step_home(self) -> None:
        """Move the setpoint toward home at home_speed (per joint), then hold."""
        dt = self.period
        error = self.arm.home - self.setpoint
        step = np.clip(error, -self.home_speed * dt, self.home_speed * dt)
        self.setpoint = self.setpoint + step
        self.setpoint_velocity = step / dt

    # ------------------------------------------------------------------ publishing
    def _publish_command(self) -> None:
        point = JointTrajectoryPoint()
        point.positions = self.setpoint.tolist()
        point.velocities = self.setpoint_velocity.tolist()
        point.accelerations = [0.0] * 7
        self.cmd.header.stamp = to_stamp(self.now)
        self.cmd.points = [point]
        self.pub_cmd.publish(self.cmd)
        self.stats.published["/sarcos/joint_command"] += 1

    def _publish_desired_pose(self) -> None:
        T = fk(self.setpoint, self.arm) @ self.arm.hand.grasp_point
        msg = PoseStamped()
        msg.header.stamp = to_stamp(self.now)
        msg.header.frame_id = "base"
        msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = T[:3, 3].tolist()
        (msg.pose.orientation.x, msg.pose.orientation.y, msg.pose.orientation.z,
         msg.pose.orientation.w) = matrix_to_quaternion(T[:3, :3])
        self.pub_desired.publish(msg)
        self.stats.published["/controller/desired_pose"] += 1

    def _publish_diagnostics(self) -> None:
        msg = ControllerDiagnostics()
        msg.header.stamp = to_stamp(self.now)
        msg.header.frame_id = "base"
        msg.sequence = self.stats.published["/controller/diagnostics"]
        msg.period = self.loop.period
        msg.cycle_time = self.last_cycle_time
        window = self.cycle_times or [0.0]
        msg.cycle_time_median = statistics.median(window)
        msg.cycle_time_max = max(window)
        self.cycle_times = []
        msg.cycles = self.cycles
        msg.overruns = self.overruns
        msg.estimator_valid = False
        msg.object_position.x = msg.object_position.y = msg.object_position.z = float("nan")
        msg.object_position_covariance = [float("nan")] * 9
        msg.time_since_measurement = (self.now - self.latest_pose_stamp) if np.isfinite(self.latest_pose_stamp) \
            else float("inf")
        msg.controller_name = self.scenario.controller
        self.pub_diag.publish(msg)
        self.stats.published["/controller/diagnostics"] += 1

    def _publish_status(self) -> None:
        msg = GraspStatus()
        msg.header.stamp = to_stamp(self.now)
        msg.state = self.state
        msg.state_name = _state_name(self.state)
        msg.previous_state = self.previous_state
        msg.reason = self.reason
        msg.transitions = self.transitions
        msg.result = GraspStatus.RESULT_PENDING
        msg.contact_time = msg.position_error = msg.velocity_error = msg.acceleration_error = float("nan")
        self.pub_status.publish(msg)
        self.stats.published["/grasp/status"] += 1

    def _check_loop(self) -> None:
        self.loop.raise_if_failed()

    def destroy_node(self) -> None:
        self.loop.stop()
        self.inputs.destroy()
        super().destroy_node()


_STATE_NAMES = {getattr(GraspStatus, n): n[len("STATE_"):] for n in dir(GraspStatus) if n.startswith("STATE_")}


def _state_name(state: int) -> str:
    return _STATE_NAMES.get(state, f"UNKNOWN_{state}")


def main(args=None) -> int:
    return run_node(GeograspControllerNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
