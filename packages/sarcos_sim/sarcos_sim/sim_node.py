"""sarcos_sim node: steps the simulated cell at the physics rate and publishes its state.

Publishes ``/clock``, ``/joint_states``, ``/sim/object_truth``, ``/sim/status``; reads
``/sarcos/joint_command`` (trajectory_msgs/JointTrajectory, one point) and ``/sarcos/hand_command``
(grasp_msgs/HandCommand) in its own loop. Every stamp is simulated time, anchored at the wall-clock time
the node started (so at real-time factor 1 it matches the wall clock).
"""
from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
from builtin_interfaces.msg import Time
from grasp_msgs.msg import HandCommand, ObjectState, SimStatus
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Bool, Empty
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from geograsp_controller.arm_model import load_arm_model
from geograsp_controller.node_runtime import LoopNode, NodeFinished, PolledInputs, RateLoop, TrafficStats, run_node
from geograsp_controller.parameters import ParameterError, ParamSpec, declare_parameters
from geograsp_controller.stamps import to_stamp
from geograsp_controller.qos import CLOCK, LATCHED, STREAM
from geograsp_controller.gravity_identification import GravityIdentificationError, GravityModel
from geograsp_controller.scenario import load_scenario

from .cell import FINGER_NAMES, SarcosCell, ServoGains
from .command_guard import CommandGuard, CommandRejected
from .urdf import FINGER_EFFORT

ESTOP_POLL_STEPS = 10          # physics steps between reads of /estop

PARAMS = [
    ParamSpec("scenario_file", "", "Scenario YAML (object, motion, grasp surface); required"),
    ParamSpec("physics_rate", 1000.0, "Physics and servo rate", "Hz", 100.0, 5000.0),
    ParamSpec("joint_state_rate", 500.0, "Rate of /joint_states (a divisor of physics_rate)", "Hz", 1.0, 5000.0),
    ParamSpec("truth_rate", 250.0, "Rate of /sim/object_truth", "Hz", 1.0, 5000.0),
    ParamSpec("clock_rate", 100.0, "Rate of /clock", "Hz", 1.0, 1000.0),
    ParamSpec("status_rate", 10.0, "Rate of /sim/status", "Hz", 0.1, 100.0),
    ParamSpec("real_time_factor", 0.0, "Simulated s per wall s; 0 takes the scenario's value", "", 0.0, 4.0),
    ParamSpec("watchdog_timeout", 0.1, "Hold the arm when no valid command came for this long", "s", 0.005, 5.0),
    ParamSpec("jump_tolerance", 0.05, "Allowed distance of a command from the current state beyond v_max*dt",
              "rad", 0.0, 1.0),
    ParamSpec("servo_kp", list(ServoGains().kp), "Joint servo stiffness per joint", "N m/rad", 0.0, 1e5),
    ParamSpec("servo_kd", list(ServoGains().kd), "Joint servo damping per joint", "N m s/rad", 0.0, 1e4),
    ParamSpec("finger_force", 4.0, "Default finger force limit (at most the fingers' rating)", "N", 0.1, FINGER_EFFORT),
    ParamSpec("gravity_file", "", "GRAVITY.yaml (geograsp calibrate gravity) for the servo's gravity compensation; "
              "empty: the arm config's masses"),
    ParamSpec("min_subscribers", 0, "Start the physics only once /joint_states has this many subscribers", "",
              0, 100),
    ParamSpec("wait_for_start", False, "Start the physics only when a message arrives on /sim/start (run.py sends it "
              "once every node's topics are connected)"),
    ParamSpec("start_timeout", 30.0, "Start anyway after waiting this long for min_subscribers", "s", 0.0, 600.0),
    ParamSpec("duration", 0.0, "Stop after this much simulated time (0: run until shut down)", "s", 0.0, 1e6),
]


class SarcosSimNode(LoopNode):
    def __init__(self, **node_kwargs) -> None:
        super().__init__("sarcos_sim", **node_kwargs)
        self.stats = TrafficStats(self.get_name())
        p = declare_parameters(self, PARAMS)
        if not p["scenario_file"]:
            raise ParameterError("sarcos_sim: parameter 'scenario_file' is required")
        scenario = load_scenario(p["scenario_file"])
        self.arm = load_arm_model()
        motion = scenario.motion
        gains = ServoGains(np.array(p["servo_kp"], dtype=float), np.array(p["servo_kd"], dtype=float))
        if gains.kp.shape != (7,) or gains.kd.shape != (7,):
            raise ParameterError("servo_kp and servo_kd need 7 values each")
        self.physics_dt = 1.0 / p["physics_rate"]
        gravity_model = None
        if p["gravity_file"]:
            try:
                gravity_model = GravityModel.load(Path(p["gravity_file"]))
            except GravityIdentificationError as exc:
                raise ParameterError(f"sarcos_sim: gravity_file: {exc}") from exc
        self.cell = SarcosCell(self.arm, scenario.object, motion, self.physics_dt, gains,
                               finger_force=p["finger_force"], gravity_model=gravity_model)
        self.rtf = p["real_time_factor"] or scenario.real_time_factor
        self.duration = p["duration"]
        self.guard = CommandGuard(self.arm, p["watchdog_timeout"], p["jump_tolerance"])
        self.watchdog_timeout = p["watchdog_timeout"]
        self.every = {name: max(1, round(p["physics_rate"] / p[f"{name}_rate"]))
                      for name in ("joint_state", "truth", "clock", "status")}
        self.pub_js = self.create_publisher(JointState, "/joint_states", STREAM)
        self.pub_truth = self.create_publisher(ObjectState, "/sim/object_truth", STREAM)
        self.pub_clock = self.create_publisher(Clock, "/clock", CLOCK)
        self.pub_status = self.create_publisher(SimStatus, "/sim/status", LATCHED)
        self.inputs = PolledInputs(self, self.stats)
        self.inputs.add(JointTrajectory, "/sarcos/joint_command", STREAM)
        self.inputs.add(HandCommand, "/sarcos/hand_command", LATCHED)
        self.inputs.add(Bool, "/estop", LATCHED)
        self.ignored_estop = 0
        self.t0_wall = time.time()
        self.steps = 0
        self.accepted = 0
        self.rejected = 0
        self.last_rejection = ""
        self._last_warn = -math.inf
        self.last_valid_command = 0.0
        self.watchdog_holding = False
        self._rtf_window = (time.monotonic(), 0.0)
        self.achieved_rtf = 0.0
        self.js_msg = JointState()
        self.js_msg.name = list(self.arm.joint_names) + list(FINGER_NAMES)
        self.loop = RateLoop(p["physics_rate"] * self.rtf, self._step, "sarcos_sim_physics", catch_up=True)
        self.min_subscribers = p["min_subscribers"]
        self.wait_for_start = p["wait_for_start"]
        self._start_signal = False
        if self.wait_for_start:
            self.create_subscription(Empty, "/sim/start", self._on_start, LATCHED)
        self.start_deadline = time.monotonic() + p["start_timeout"]
        self.create_timer(0.5, self._check_loop)
        self._start_timer = self.create_timer(0.02, self._maybe_start)
        self.get_logger().info(
            f"scenario '{scenario.name}': physics {p['physics_rate']:.0f} Hz at real-time factor {self.rtf}, "
            f"joint states every {self.every['joint_state']} steps")

    # ------------------------------------------------------------------ loop
    def _on_start(self, _msg) -> None:
        self._start_signal = True

    def _maybe_start(self) -> None:
        """Start the physics once every expected /joint_states subscriber is matched (nothing is missed), and,
        with wait_for_start, once /sim/start says the whole graph is connected."""
        subscribers = self.count_subscribers("/joint_states")
        waiting = subscribers < self.min_subscribers or (self.wait_for_start and not self._start_signal)
        if waiting and time.monotonic() < self.start_deadline:
            return
        if self.wait_for_start and not self._start_signal:
            self.get_logger().warning("no /sim/start within start_timeout: starting anyway")
        if subscribers < self.min_subscribers:
            self.get_logger().warning(f"starting with {subscribers} of {self.min_subscribers} expected subscribers")
        self._start_timer.cancel()
        self.t0_wall = time.time()
        self._rtf_window = (time.monotonic(), 0.0)
        self.loop.start()

    def _now(self) -> float:
        return self.t0_wall + self.cell.time

    def _warn_throttled(self, text: str) -> None:
        now = time.monotonic()
        if now - self._last_warn > 1.0:
            self._last_warn = now
            self.get_logger().warning(f"{text} ({self.rejected} rejected so far)")

    def _read_estop(self) -> None:
        for msg in self.inputs.drain("/estop"):
            if msg.data and not self.cell.estop_engaged:
                self.cell.engage_estop()
                self.get_logger().warning("E-STOP engaged: braking to rest and holding; commands ignored until reset")
                self._publish_status(to_stamp(self._now()))
            elif not msg.data and self.cell.estop_engaged:
                self.cell.reset_estop()
                self.get_logger().info("e-stop reset: holding until the next valid command")
                self._publish_status(to_stamp(self._now()))

    def _read_commands(self) -> None:
        if self.steps % ESTOP_POLL_STEPS == 0:      # 100 Hz at the default 1 kHz: braking starts within 10 ms
            self._read_estop()
        commands = self.inputs.drain("/sarcos/joint_command")
        if commands and self.cell.estop_engaged:
            self.ignored_estop += len(commands)
            commands = []
        current = self.cell.arm_state().position if commands else None
        for msg in commands:
            if len(msg.points) != 1:
                self._reject(f"trajectory must have exactly one point, got {len(msg.points)}")
                continue
            point = msg.points[0]
            try:
                setpoint = self.guard.check(list(msg.joint_names), point.positions, point.velocities,
                                            point.accelerations, current)
            except CommandRejected as exc:
                self._reject(str(exc))
                continue
            self.accepted += 1
            self.cell.set_setpoint(setpoint)
            self.last_valid_command = self.cell.time
            if self.watchdog_holding:
                self.watchdog_holding = False
                self.get_logger().info("valid commands again: watchdog released")
        for msg in self.inputs.drain("/sarcos/hand_command"):
            if msg.command not in (HandCommand.OPEN, HandCommand.CLOSE):
                self._reject(f"hand command {msg.command} is neither OPEN (0) nor CLOSE (1)")
                continue
            try:
                force = CommandGuard.check_hand_force(msg.max_force, FINGER_EFFORT)
            except CommandRejected as exc:
                self._reject(str(exc))
                continue
            self.cell.set_hand(msg.command == HandCommand.CLOSE, force)

    def _reject(self, reason: str) -> None:
        self.rejected += 1
        self.last_rejection = reason
        self._warn_throttled(f"rejected joint command: {reason}")

    def _step(self) -> None:
        self._read_commands()
        if not self.watchdog_holding and self.cell.time - self.last_valid_command > self.watchdog_timeout:
            self.watchdog_holding = True
            self.cell.hold_current()
            if self.accepted:
                self.get_logger().warning(
                    f"no valid joint command for {self.watchdog_timeout * 1e3:.0f} ms: watchdog holds the arm")
        self.cell.step()
        self.steps += 1
        stamp = to_stamp(self._now())
        if self.steps % self.every["joint_state"] == 0:
            self._publish_joint_states(stamp)
        if self.steps % self.every["truth"] == 0:
            self._publish_truth(stamp)
        if self.steps % self.every["clock"] == 0:
            self.pub_clock.publish(Clock(clock=stamp))
            self.stats.published["/clock"] += 1
        if self.steps % self.every["status"] == 0:
            self._publish_status(stamp)
        if self.duration and self.cell.time >= self.duration:
            self.loop.stop(timeout=0)

    def _publish_joint_states(self, stamp: Time) -> None:
        s = self.cell.arm_state()
        msg = self.js_msg
        msg.header.stamp = stamp
        msg.position = s.position.tolist() + s.finger_position.tolist()
        msg.velocity = s.velocity.tolist() + s.finger_velocity.tolist()
        msg.effort = s.effort.tolist() + s.finger_effort.tolist()
        self.pub_js.publish(msg)
        self.stats.published["/joint_states"] += 1

    def _publish_truth(self, stamp: Time) -> None:
        truth = self.cell.object_truth()
        msg = ObjectState()
        msg.header.stamp = stamp
        msg.header.frame_id = "base"
        msg.sequence = self.stats.published["/sim/object_truth"]
        msg.position.x, msg.position.y, msg.position.z = truth.position.tolist()
        msg.velocity.x, msg.velocity.y, msg.velocity.z = truth.velocity.tolist()
        msg.acceleration.x, msg.acceleration.y, msg.acceleration.z = truth.acceleration.tolist()
        msg.orientation.x, msg.orientation.y, msg.orientation.z, msg.orientation.w = truth.orientation.tolist()
        msg.scripted = truth.scripted
        self.pub_truth.publish(msg)
        self.stats.published["/sim/object_truth"] += 1

    def _publish_status(self, stamp: Time) -> None:
        now = time.monotonic()
        wall0, sim0 = self._rtf_window
        if now > wall0:
            self.achieved_rtf = (self.cell.time - sim0) / (now - wall0)
        self._rtf_window = (now, self.cell.time)
        msg = SimStatus()
        msg.header.stamp = stamp
        msg.sim_time = self.cell.time
        msg.real_time_factor = self.achieved_rtf
        msg.target_real_time_factor = self.rtf
        msg.overruns = self.loop.overruns
        msg.watchdog_holding = self.watchdog_holding
        msg.estop_engaged = self.cell.estop_engaged
        msg.commands_ignored_estop = self.ignored_estop
        msg.watchdog_timeout = self.watchdog_timeout
        msg.commands_accepted = self.accepted
        msg.commands_rejected = self.rejected
        msg.last_rejection = self.last_rejection
        msg.hand_closed = self.cell.hand_closed
        self.pub_status.publish(msg)
        self.stats.published["/sim/status"] += 1

    def _check_loop(self) -> None:
        self.loop.raise_if_failed()
        if not self.loop.running and self.duration and self.cell.time >= self.duration:
            self.get_logger().info(f"simulated {self.cell.time:.2f} s: duration reached, stopping")
            raise NodeFinished("duration reached")

    def destroy_node(self) -> None:
        self.loop.stop()
        wall = self.stats.wall_elapsed()
        self.get_logger().info(
            f"{self.steps} physics steps ({self.steps / wall:.0f}/s wall, target {self.loop.period ** -1:.0f}/s), "
            f"{self.loop.overruns} overruns, {self.accepted} commands accepted, {self.rejected} rejected")
        super().destroy_node()
        self.cell.close()


def main(args=None) -> int:
    return run_node(SarcosSimNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
