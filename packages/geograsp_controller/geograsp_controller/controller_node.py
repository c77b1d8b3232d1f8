"""geograsp_controller node: the control loop of the cell (thesis Fig 3.9).

Each cycle at ``control_rate`` (paced on the wall clock, scaled by the real-time factor): read the sensors
(``/joint_states``, every ``/optotrak/object_pose`` sample into the Kalman filter, ``/ir/proximity``),
run the task state machine (:mod:`geograsp_controller.grasp_task`: home, dynamic grasp with the scenario's
controller, close the hand, carry home), publish ``/sarcos/joint_command`` (and ``/sarcos/hand_command``
when the hand should close). ``/controller/desired_pose``, ``/controller/diagnostics`` and ``/grasp/status``
go out at their own rates, status also on every transition. Time is the robot's clock, carried by the
``/joint_states`` stamps. A cycle whose compute exceeds its period is counted (and logged, throttled);
more than ``max_overrun_fraction`` of the cycles in the last ``overrun_window`` overrunning abort the task
(OVERRUN_ABORT).
"""
from __future__ import annotations

import dataclasses
import math
import statistics
import time

import numpy as np
from geometry_msgs.msg import PoseStamped
from grasp_msgs.msg import ControllerDiagnostics, GraspStatus, HandCommand, IrProximity, ObjectPoseFrame
from sensor_msgs.msg import JointState
from rclpy.event_handler import QoSSubscriptionEventType, SubscriptionEventCallbacks
from std_msgs.msg import Bool
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from .arm_model import load_arm_model
from .input_validation import InputValidator
from .grasp_task import ESTOP, STATE_NAMES, GraspTask, TaskConfig
from .node_runtime import LoopNode, PolledInputs, RateLoop, TrafficStats, run_node
from .object_estimator import EstimatorConfig, ObjectEstimator
from .parameters import ParameterError, ParamSpec, declare_parameters
from .qos import LATCHED, LATEST, STREAM, TRACKED_STREAM, TRACKER_DEADLINE, TRACKER_LEASE
from .scenario import CONTROLLERS, load_scenario
from .stamps import to_seconds, to_stamp
from .transforms import matrix_to_quaternion

PARAMS = [
    ParamSpec("scenario_file", "", "Scenario YAML (grasp surface, controller, rates); required"),
    ParamSpec("controller", "", "Catch controller; empty takes the scenario's", choices=("",) + CONTROLLERS),
    ParamSpec("control_rate", 250.0, "Control loop rate", "Hz", 10.0, 2000.0),
    ParamSpec("desired_pose_rate", 125.0, "Rate of /controller/desired_pose (a divisor of control_rate)", "Hz", 1.0,
              2000.0),
    ParamSpec("diagnostics_rate", 10.0, "Rate of /controller/diagnostics", "Hz", 0.1, 1000.0),
    ParamSpec("status_rate", 2.0, "Rate of periodic /grasp/status (also sent on every transition)", "Hz", 0.1, 100.0),
    ParamSpec("home_speed_fraction", 0.3, "Joint speed of home moves, as a fraction of each joint's limit", "",
              0.01, 1.0, read_only=False),
    ParamSpec("jerk_sigma", EstimatorConfig.jerk_sigma, "Kalman filter process noise (white jerk), fast filter",
              "m/s^3", 0.01, 1000.0),
    ParamSpec("steady_jerk_sigma", EstimatorConfig.steady_jerk_sigma,
              "White jerk of the steady filter, reported while its model fits", "m/s^3",
              0.01, 1000.0),
    ParamSpec("weave_window", EstimatorConfig.weave_window,
              "Span of the weave fit (constant acceleration plus one sinusoid), whose acceleration is reported "
              "while it fits; 0 turns it off", "s", 0.0, 2.0),
    ParamSpec("lost_timeout", TaskConfig.lost_timeout, "No valid OPTOTRAK sample this long: TARGET_LOST", "s",
              0.005, 10.0, read_only=False),
    ParamSpec("close_lead", TaskConfig.close_lead, "Close the hand this long before the predicted contact", "s",
              0.0, 1.0, read_only=False),
    ParamSpec("overrun_window", TaskConfig.overrun_window, "Recent cycles over which overruns are counted", "s",
              0.01, 60.0),
    ParamSpec("max_overrun_fraction", TaskConfig.max_overrun_fraction,
              "Abort when more than this fraction of the window's cycles overran", "", 0.0, 1.0),
    ParamSpec("singularity_slow_sigma", TaskConfig.singularity_slow_sigma,
              "Below this smallest singular value of the grasp point's Jacobian, Cartesian tracking slows", "m/rad",
              0.0, 1.0),
    ParamSpec("singularity_stop_sigma", TaskConfig.singularity_stop_sigma,
              "At this smallest singular value the task halts (IK_FAILURE); must be below the slow one", "m/rad",
              0.0, 1.0),
    ParamSpec("quintic_max_tangential_swing", TaskConfig.quintic_max_tangential_swing,
              "A quintic whose sideways hand path strays further from the cubic's straight path in takes its "
              "tangential rows; 0 keeps the thesis quintic", "m", 0.0, 1.0),
    ParamSpec("cubic_speed_fraction", TaskConfig.cubic_speed_fraction,
              "The cubic starts only if its predicted hand path needs at most this fraction of the joint speed "
              "limits (above 1 the setpoints saturate at the limits and catch up)", "", 0.1, 3.0),
    ParamSpec("orientation_lead", TaskConfig.orientation_lead,
              "Approach distance left when the hand's rotation reaches the grasp rotation (at most half the "
              "start's); 0 ends the turn at contact, as in the thesis", "m", 0.0, 1.0),
    ParamSpec("real_time_factor", 0.0, "Wall pacing of the loop; 0 takes the scenario's value", "", 0.0, 4.0),
    ParamSpec("fuse_ir", True, "Fuse the ball localized by the fingertip IR sensors (/ir/object_pose) near contact"),
]

RESULTS = {0: GraspStatus.RESULT_PENDING, 1: GraspStatus.RESULT_SUCCESS, 2: GraspStatus.RESULT_FAILED,
           3: GraspStatus.RESULT_ABORTED}


class GeograspControllerNode(LoopNode):
    def __init__(self, **node_kwargs) -> None:
        super().__init__("geograsp_controller", **node_kwargs)
        self.stats = TrafficStats(self.get_name())
        p = declare_parameters(self, PARAMS, on_change=self._on_parameters)
        if not p["scenario_file"]:
            raise ParameterError("geograsp_controller: parameter 'scenario_file' is required")
        self.scenario = load_scenario(p["scenario_file"])
        self.arm = load_arm_model()
        self.controller_name = p["controller"] or self.scenario.controller
        self.period = 1.0 / p["control_rate"]
        try:
            self.estimator = ObjectEstimator(EstimatorConfig(jerk_sigma=p["jerk_sigma"],
                                                              steady_jerk_sigma=p["steady_jerk_sigma"],
                                                              weave_window=p["weave_window"]))
            config = TaskConfig(controller=self.controller_name, home_speed_fraction=p["home_speed_fraction"],
                                lost_timeout=p["lost_timeout"], close_lead=p["close_lead"],
                                overrun_window=p["overrun_window"], max_overrun_fraction=p["max_overrun_fraction"],
                                singularity_slow_sigma=p["singularity_slow_sigma"],
                                singularity_stop_sigma=p["singularity_stop_sigma"],
                                quintic_max_tangential_swing=p["quintic_max_tangential_swing"],
                                cubic_speed_fraction=p["cubic_speed_fraction"],
                                orientation_lead=p["orientation_lead"])
        except ValueError as exc:
            raise ParameterError(f"geograsp_controller: {exc}") from exc
        self.task = GraspTask(self.arm, self.scenario.surface, config, period=self.period)
        rate = p["control_rate"]
        self.every = {name: max(1, round(rate / p[f"{name}_rate"])) for name in ("desired_pose", "diagnostics", "status")}
        self.pub_cmd = self.create_publisher(JointTrajectory, "/sarcos/joint_command", STREAM)
        self.pub_hand = self.create_publisher(HandCommand, "/sarcos/hand_command", LATCHED)
        self.pub_desired = self.create_publisher(PoseStamped, "/controller/desired_pose", STREAM)
        self.pub_diag = self.create_publisher(ControllerDiagnostics, "/controller/diagnostics", STREAM)
        self.pub_status = self.create_publisher(GraspStatus, "/grasp/status", LATCHED)
        self.inputs = PolledInputs(self, self.stats)
        self.inputs.add(JointState, "/joint_states", LATEST)
        # the middleware's watchdogs on the tracker (qos.TRACKED_STREAM): liveliness tells a dead bridge
        # within one lease; missed deadlines are counted. Our own timer (lost_timeout) backs them up.
        self.tracker_alive = False               # a live publisher of /optotrak/object_pose is known
        self.tracker_ever_alive = False
        self.tracker_deadline_misses = 0
        self.inputs.add(ObjectPoseFrame, "/optotrak/object_pose", TRACKED_STREAM,
                        events=SubscriptionEventCallbacks(liveliness=self._on_tracker_liveliness,
                                                          deadline=self._on_tracker_deadline))
        self.inputs.add(IrProximity, "/ir/proximity", STREAM)
        self.inputs.add(ObjectPoseFrame, "/ir/object_pose", STREAM)
        self.ir_fused = 0
        self.inputs.add(Bool, "/estop", LATCHED)
        self.q: np.ndarray | None = None
        self.qd: np.ndarray | None = None
        self.now = 0.0
        self.output = None
        self.cycle_times: list[float] = []
        self.last_cycle_time = 0.0
        self.overruns = 0
        self.validator = InputValidator()
        self.use_ir = p["fuse_ir"]
        self._reported_rejections = 0
        self._last_rejection_log = -math.inf
        self.cycles = 0
        self._last_overrun_log = -math.inf
        self._reported_transitions = 0
        self._newest_sample = -math.inf          # stamp of the newest OPTOTRAK sample received
        self._used_sample = -math.inf            # ... already counted in the latency statistics
        self.latencies: list[float] = []         # s, sample stamp -> joint command published
        self.transport_latencies: list[float] = []   # s, frame published (wall) -> joint command published
        self._newest_frame_ns = 0
        self._used_frame_ns = 0
        self._frame_arrived_ns = 0               # wall arrival of the newest frame read in this cycle
        self.frame_ages: list[float] = []        # s, newest frame's age when a cycle that read it started
        self.all_cycle_times: list[float] = []
        self.cmd = JointTrajectory()
        self.cmd.joint_names = list(self.arm.joint_names)
        rtf = p["real_time_factor"] or self.scenario.real_time_factor
        self.loop = RateLoop(rate * rtf, self._cycle, "control_loop")
        self.loop.start()
        self.watch_loop()
        self.get_logger().info(f"controller {self.controller_name} at {rate:.0f} Hz on {self.scenario.surface.spec()}")

    def _on_parameters(self, changed: dict) -> None:
        """Runtime changes of the tunable task parameters (the others are read-only)."""
        if not hasattr(self, "task"):
            return
        fields = {k: v for k, v in changed.items() if k in ("home_speed_fraction", "lost_timeout", "close_lead")}
        if fields:
            self.task.config = dataclasses.replace(self.task.config, **fields)
            self.get_logger().info("parameters changed: " + ", ".join(f"{k} = {v}" for k, v in fields.items()))

    def _on_tracker_liveliness(self, info) -> None:
        """The liveliness status of /optotrak/object_pose (polled every cycle): live publishers."""
        alive = info.alive_count > 0
        if alive == self.tracker_alive:
            return
        self.tracker_alive = alive
        if alive:
            self.tracker_ever_alive = True
            self.get_logger().info("OPTOTRAK bridge alive (liveliness asserted)")
        else:
            self.get_logger().warning(f"OPTOTRAK bridge lost: no liveliness within its {TRACKER_LEASE * 1e3:.0f} ms "
                                      "lease (node dead or frozen): holding")

    def _on_tracker_deadline(self, info) -> None:
        self.tracker_deadline_misses = info.total_count

    def _tracker_lost(self) -> str | None:
        """Why the task must treat the tracker as gone, or None. Before its first liveliness the task's own
        freshness timer decides (nothing is tracked yet); a lost liveliness counts once the newest sample is
        also older than the deadline (samples still arriving prove the bridge alive)."""
        if self.tracker_ever_alive and not self.tracker_alive and \
                self.estimator.time_since_measurement(self.now) > TRACKER_DEADLINE:
            return f"OPTOTRAK bridge lost (liveliness lease {TRACKER_LEASE * 1e3:.0f} ms expired)"
        return None

    # ------------------------------------------------------------------ cycle
    def _read_sensors(self) -> None:
        events = (QoSSubscriptionEventType.RCL_SUBSCRIPTION_LIVELINESS_CHANGED,)
        if self.cycles % 25 == 0:             # the deadline status costs ~0.1 ms: every 25th cycle
            events += (QoSSubscriptionEventType.RCL_SUBSCRIPTION_REQUESTED_DEADLINE_MISSED,)
        self.inputs.poll_events("/optotrak/object_pose", *events)
        for msg in self.inputs.drain("/estop"):
            if msg.data and self.task.state != ESTOP:
                self.get_logger().warning("E-STOP engaged: the task stops and holds (a reset does not restart it)")
                self.task.engage_estop(self.now)
        for msg in self.inputs.drain("/joint_states"):
            checked = self.validator.joint_state(msg.name, msg.position, msg.velocity, self.arm.joint_names)
            if isinstance(checked, str):
                continue
            self.q, self.qd = checked
            self.now = to_seconds(msg.header.stamp)
        self._frame_arrived_ns = 0
        for frame, info in self.inputs.drain_with_info("/optotrak/object_pose"):
            published = info.get("source_timestamp")
            if published:
                self._newest_frame_ns = max(self._newest_frame_ns, published)
            arrived = info.get("received_timestamp") or published
            if arrived:
                self._frame_arrived_ns = max(self._frame_arrived_ns, arrived)
            for stamp, position, covariance in self._checked_samples(frame):
                self._newest_sample = max(self._newest_sample, stamp)
                self.estimator.update(stamp, position, covariance)
        for msg in self.inputs.drain("/ir/proximity"):
            for sample in msg.samples:
                self.validator.ir_sample(sample.voltage)
        if self.use_ir:
            # local sensing near contact: the ball localized from the fingertip IR readings, fused with
            # its own covariance (tight across the palm axis), gated like every sample
            for frame in self.inputs.drain("/ir/object_pose"):
                for stamp, position, covariance in self._checked_samples(frame):
                    if self.estimator.initialized and self.estimator.update(stamp, position, covariance, max_lag=0.02):
                        self.ir_fused += 1
        else:
            self.inputs.drain("/ir/object_pose")
        total = self.validator.total_rejected
        if total > self._reported_rejections:
            wall = time.monotonic()
            if wall - self._last_rejection_log > 1.0:
                self._last_rejection_log = wall
                self._reported_rejections = total
                self.get_logger().warning("refused sensor inputs so far: " + ", ".join(
                    f"{reason} x{count}" for reason, count in sorted(self.validator.rejected.items())))

    def _checked_samples(self, frame: ObjectPoseFrame):
        """(stamp s, position m, covariance) of the frame's valid samples that pass the input checks."""
        now = self.now if self.q is not None else None
        for sample in frame.samples:
            if not sample.valid:
                continue
            stamp = to_seconds(sample.stamp)
            position = (sample.position.x, sample.position.y, sample.position.z)
            if self.validator.pose_sample(stamp, position, sample.position_covariance, now) is None:
                yield stamp, position, sample.position_covariance

    def _cycle(self) -> None:
        start = time.perf_counter()
        started_ns = time.time_ns()
        self._read_sensors()
        if self._frame_arrived_ns:
            # how long the newest frame waited for this cycle (middleware arrival to cycle start, wall)
            self.frame_ages.append((started_ns - self._frame_arrived_ns) * 1e-9)
        overrun = self.last_cycle_time > self.loop.period
        out = self.task.step(self.now, self.q, self.qd, self.estimator, overrun=overrun,
                             tracker_lost=self._tracker_lost())
        if out is None:
            # no joint state yet (the simulator has not started): publish nothing, so that every topic's
            # first message comes after the whole graph, the recorder included, is connected
            return
        self.output = out
        self._publish_command(out)
        if self._newest_sample > self._used_sample:
            # the stamps are the simulated clock anchored at the wall clock (real-time factor 1: wall time)
            self.latencies.append(time.time() - self._newest_sample)
            self._used_sample = self._newest_sample
        if self._newest_frame_ns > self._used_frame_ns:
            # wall clock at both ends (the middleware's source timestamp): free of the simulator's lag
            self.transport_latencies.append((time.time_ns() - self._newest_frame_ns) * 1e-9)
            self._used_frame_ns = self._newest_frame_ns
        if out.close_hand is not None:
            self._publish_hand(out.close_hand)
        self.cycles += 1
        if len(self.task.transitions) > self._reported_transitions:
            for t, a, b, why in self.task.transitions[self._reported_transitions:]:
                since = t - (self.task.t_start if self.task.t_start is not None else t)
                self.get_logger().info(f"state {a} -> {b} at t = {since:.3f} s: {why}")
            self._reported_transitions = len(self.task.transitions)
            self._publish_status()
        elif self.cycles % self.every["status"] == 0:
            self._publish_status()
        if self.output is not None and self.cycles % self.every["desired_pose"] == 0:
            self._publish_desired_pose(self.output.desired_grasp_point)
        elapsed = time.perf_counter() - start
        self.last_cycle_time = elapsed
        self.cycle_times.append(elapsed)
        if len(self.all_cycle_times) < 2_000_000:
            self.all_cycle_times.append(elapsed)
        if elapsed > self.loop.period:
            self.overruns += 1
            wall = time.monotonic()
            if wall - self._last_overrun_log > 1.0:
                self._last_overrun_log = wall
                self.get_logger().warning(f"control cycle took {elapsed * 1e3:.2f} ms (period "
                                          f"{self.loop.period * 1e3:.2f} ms); {self.overruns} overruns so far")
        if self.cycles % self.every["diagnostics"] == 0:
            self._publish_diagnostics()

    # ------------------------------------------------------------------ publishing
    def _publish_command(self, out) -> None:
        point = JointTrajectoryPoint()
        point.positions = out.q.tolist()
        point.velocities = out.qd.tolist()
        point.accelerations = out.qdd.tolist()
        self.cmd.header.stamp = to_stamp(self.now)
        self.cmd.points = [point]
        self.pub_cmd.publish(self.cmd)
        self.stats.published["/sarcos/joint_command"] += 1

    def _publish_hand(self, close: bool) -> None:
        msg = HandCommand()
        msg.header.stamp = to_stamp(self.now)
        msg.command = HandCommand.CLOSE if close else HandCommand.OPEN
        self.pub_hand.publish(msg)
        self.stats.published["/sarcos/hand_command"] += 1

    def _publish_desired_pose(self, T: np.ndarray) -> None:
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
        msg.estimator_valid = self.estimator.initialized
        msg.inputs_rejected = self.validator.total_rejected
        reasons = sorted(self.validator.rejected.items())
        msg.rejection_reasons = [r for r, _ in reasons]
        msg.rejection_counts = [c for _, c in reasons]
        if self.estimator.initialized:
            state, cov = self.estimator.state_at(self.now)
            msg.object_position.x, msg.object_position.y, msg.object_position.z = state.position.tolist()
            msg.object_velocity.x, msg.object_velocity.y, msg.object_velocity.z = state.velocity.tolist()
            msg.object_acceleration.x, msg.object_acceleration.y, msg.object_acceleration.z = state.acceleration.tolist()
            msg.object_position_covariance = cov.ravel().tolist()
        else:
            msg.object_position.x = msg.object_position.y = msg.object_position.z = float("nan")
            msg.object_position_covariance = [float("nan")] * 9
        msg.time_since_measurement = self.estimator.time_since_measurement(self.now)
        msg.tracker_alive = self.tracker_alive
        msg.tracker_deadline_misses = self.tracker_deadline_misses
        msg.controller_name = self.controller_name
        gains = self.task.gains
        if gains is not None and hasattr(gains, "named"):
            named = gains.named()
            msg.gain_names = list(named)
            msg.gain_values = list(named.values())
        self.pub_diag.publish(msg)
        self.stats.published["/controller/diagnostics"] += 1

    def _publish_status(self) -> None:
        msg = GraspStatus()
        msg.header.stamp = to_stamp(self.now)
        msg.state = self.task.state
        msg.state_name = STATE_NAMES[self.task.state]
        previous = self.task.transitions[-1][1] if self.task.transitions else STATE_NAMES[self.task.state]
        msg.previous_state = next(k for k, v in STATE_NAMES.items() if v == previous)
        msg.reason = self.task.reason
        msg.transitions = len(self.task.transitions)
        msg.result = RESULTS[self.task.result]
        contact = self.task.contact
        if contact is None:
            msg.contact_time = msg.position_error = msg.velocity_error = msg.acceleration_error = float("nan")
        else:
            msg.contact_time = contact.time
            msg.position_error = contact.position_error
            msg.velocity_error = contact.velocity_error
            msg.acceleration_error = contact.acceleration_error
        self.pub_status.publish(msg)
        self.stats.published["/grasp/status"] += 1

    def destroy_node(self) -> None:
        self.loop.stop()
        self.get_logger().info(
            f"{self.cycles} cycles, {self.overruns} overruns; estimator accepted {self.estimator.accepted}, "
            f"gated out {self.estimator.rejected}, invalid {self.estimator.invalid} samples; restarted "
            f"{self.estimator.reinitialized} times (outlier runs)")
        self.stats.extra.update(cycles=self.cycles, overruns=self.overruns, ir_fused=self.ir_fused,
                                latency_ms=_percentiles(self.latencies),
                                frame_to_command_ms=_percentiles(self.transport_latencies),
                                frame_age_at_cycle_ms=_percentiles(self.frame_ages),
                                cycle_ms=_percentiles(self.all_cycle_times))
        super().destroy_node()


def _percentiles(values: list[float]) -> dict[str, float]:
    """p50, p99 and max of durations in s, as ms (empty dict when there are none)."""
    if not values:
        return {}
    arr = np.array(values) * 1e3
    return {"n": int(arr.size), "p50": round(float(np.percentile(arr, 50)), 4),
            "p99": round(float(np.percentile(arr, 99)), 4), "max": round(float(arr.max()), 4)}


def main(args=None) -> int:
    return run_node(GeograspControllerNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
