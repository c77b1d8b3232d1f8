"""geograsp_controller node: the control loop of the cell (thesis Fig 3.9), on the robot's clock.

A cycle runs every ``1/control_rate`` s of the robot's clock, carried by the ``/joint_states``
stamps: it reads the joint state of its step, the ``/optotrak/object_pose`` samples and the
``/ir/object_pose`` fixes, and hands them to
:class:`~geograsp_controller.control_cycle.ControlCycle` (input checks, estimator updates, the task
state machine of :mod:`geograsp_controller.grasp_task`: home, dynamic grasp with the scenario's
controller, close the hand, carry home). It publishes ``/sarcos/joint_command`` stamped with the
cycle's step (and ``/sarcos/hand_command`` when the hand should close);
``/controller/desired_pose``, ``/controller/diagnostics`` and ``/grasp/status`` go out every so
many cycles, status also on every transition.

- **Lockstep** (the simulator's ``/sim/lockstep`` says so): a cycle runs once it holds its step's
  joint state and the frame of that step from every sensor node taking part, never on arrival order
  or a clock; the joint command is its answer for the step. Overruns are counted, not acted on.
- **Real time**: a cycle runs when its joint state arrives, waiting at most ``late_input_timeout``
  for the sensors' frames of the same step (counted as late when they miss it). A cycle whose
  compute exceeds its period counts as an overrun; more than ``max_overrun_fraction`` of the cycles
  in the last ``overrun_window`` overrunning abort the task (OVERRUN_ABORT). The tracker's
  liveliness watchdog applies.
- **No simulator** (joint states from elsewhere): a cycle runs on each joint state at least a
  period after the last, with whatever sensor data came.
"""

from __future__ import annotations

import dataclasses
import math
import time

from geometry_msgs.msg import PoseStamped
from grasp_msgs.msg import ControllerDiagnostics, GraspStatus, LockstepConfig, ObjectPoseFrame
from rclpy.event_handler import QoSSubscriptionEventType, SubscriptionEventCallbacks
from rclpy.qos import QoSProfile
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
from visualization_msgs.msg import MarkerArray

from geograsp_core.arm_model import ArmModel, load_arm_model
from geograsp_core.config_fields import parameter_fields
from geograsp_core.scenario import CONTROLLERS, Scenario, load_scenario
from geograsp_core import ik_kernels, kinematics_kernels
from geograsp_ros import topics
from geograsp_ros.lockstep_node import register_participant
from geograsp_ros.node_runtime import (
    LoopNode,
    PolledInputs,
    TrafficStats,
    WorkLoop,
    end_process,
    load_kernels,
    run_node,
    timed,
)
from geograsp_ros.parameters import ParameterError, ParamSpec, declare_parameters, specs_of
from geograsp_ros.qos import (
    LATCHED,
    POSE_STREAM,
    STREAM,
    TRACKED_STREAM,
    TRACKER_DEADLINE,
    TRACKER_LEASE,
)
from geograsp_ros.stamps import from_ns, to_ns

from . import kalman_kernels, rotation_kernels, weave_kernels
from .control_cycle import CONTROL_RATE, ControlCycle, JointStateInput, PoseInput, joint_command
from .controller_messages import (
    CycleTimings,
    desired_pose_message,
    diagnostics_message,
    frame_pose_inputs,
    pose_stamped_inputs,
    scene_message,
    status_message,
)
from .cycle_inputs import CycleInputs, TrackerWatch
from .grasp_task import ESTOP, TaskConfig, TaskResult
from .object_estimator import EstimatorConfig
from .pose_input import PoseStampedConfig, PoseStampedReader

WAIT_SLICE = 0.1  # s: a wait for the next step's inputs wakes this often to check for a stop
# the simulator's joint states: a short queue (the cycle needs the one of its step; more than one
# can be waiting only when something else publishes joint states too), transient local like every
# lockstep stream
JOINT_STATE_QOS = QoSProfile(
    history=STREAM.history, depth=10, reliability=STREAM.reliability, durability=STREAM.durability
)


OPTOTRAK_INPUT = "optotrak"
POSE_STAMPED_INPUT = "pose_stamped"


def to_ns_seconds(seconds: float) -> int:
    return round(seconds * 1e9)


PARAMS = [
    ParamSpec("scenario_file", "", "Scenario YAML (grasp surface, controller, rates); required"),
    ParamSpec(
        "controller",
        "",
        "Catch controller; empty takes the scenario's",
        choices=("",) + CONTROLLERS,
    ),
    ParamSpec("control_rate", CONTROL_RATE, "Control loop rate", "Hz", 10.0, 2000.0),
    ParamSpec(
        "scene_rate",
        25.0,
        "Rate of /controller/scene: the estimate and its 3-sigma ellipsoid, the grasp "
        "surface, the desired hand pose and the task state (a divisor of control_rate)",
        "Hz",
        1.0,
        1000.0,
    ),
    ParamSpec(
        "desired_pose_rate",
        125.0,
        "Rate of /controller/desired_pose (a divisor of control_rate)",
        "Hz",
        1.0,
        2000.0,
    ),
    ParamSpec("diagnostics_rate", 10.0, "Rate of /controller/diagnostics", "Hz", 0.1, 1000.0),
    ParamSpec(
        "status_rate",
        2.0,
        "Rate of periodic /grasp/status (also sent on every transition)",
        "Hz",
        0.1,
        100.0,
    ),
    ParamSpec(
        "late_input_timeout",
        0.002,
        "Real time only: how long a cycle waits, after its joint state came, "
        "for the sensors' frames of the same step before it runs without them (wall time)",
        "s",
        0.0,
        0.1,
    ),
    ParamSpec(
        "object_pose_input",
        OPTOTRAK_INPUT,
        "Where the object's pose comes from: optotrak, grasp_msgs/ObjectPoseFrame on "
        "/optotrak/object_pose (the OPTOTRAK bridge, with covariances); pose_stamped, "
        "geometry_msgs/PoseStamped on /object/pose, as motion-capture drivers publish it "
        "(remap the topic to your driver's)",
        choices=(OPTOTRAK_INPUT, POSE_STAMPED_INPUT),
    ),
    ParamSpec(
        "fuse_ir",
        True,
        "Fuse the ball localized by the fingertip IR sensors (/ir/object_pose) near contact",
    ),
    *specs_of(TaskConfig),  # declared on the config dataclasses (geograsp_core.config_fields)
    *specs_of(EstimatorConfig),
    *specs_of(PoseStampedConfig),
]
TASK_PARAMETERS = tuple(name for name, _, _ in parameter_fields(TaskConfig))
ESTIMATOR_PARAMETERS = tuple(name for name, _, _ in parameter_fields(EstimatorConfig))
POSE_STAMPED_PARAMETERS = tuple(name for name, _, _ in parameter_fields(PoseStampedConfig))
RUNTIME_TASK_PARAMETERS = tuple(
    name for name, _, info in parameter_fields(TaskConfig) if not info.read_only
)


@dataclasses.dataclass(frozen=True)
class ControllerSetup:
    """What the node's parameters build: the scenario, the arm and the control cycle."""

    scenario: Scenario
    arm: ArmModel
    controller_name: str
    period: float  # s, the control period
    period_ns: int
    cycle: ControlCycle  # the task, the estimator and the input checks
    pose_key: str  # the object's pose input: /optotrak/object_pose or /object/pose
    pose_reader: PoseStampedReader

    @classmethod
    def from_parameters(cls, p: dict) -> ControllerSetup:
        """Build it from the declared parameters ``p``; a bad one raises ParameterError."""
        if not p["scenario_file"]:
            raise ParameterError("geograsp_controller: parameter 'scenario_file' is required")
        scenario = load_scenario(p["scenario_file"])
        arm = load_arm_model()
        controller_name = p["controller"] or scenario.controller
        period, period_ns = 1.0 / p["control_rate"], round(1e9 / p["control_rate"])
        if abs(period_ns * p["control_rate"] - 1e9) > 1e-3:
            raise ParameterError(
                f"geograsp_controller: control_rate {p['control_rate']} Hz has no whole-nanosecond"
                " period"
            )
        try:
            estimator_config = EstimatorConfig(**{name: p[name] for name in ESTIMATOR_PARAMETERS})
            config = TaskConfig(
                controller=controller_name, **{name: p[name] for name in TASK_PARAMETERS}
            )
            pose_stamped_config = PoseStampedConfig(
                **{name: p[name] for name in POSE_STAMPED_PARAMETERS}
            )
            cycle = ControlCycle(
                arm,
                scenario.surface,
                config,
                estimator_config,
                period=period,
                fuse_ir=p["fuse_ir"],
                grasp_frame=scenario.object.grasp_frame,
                grasp_symmetry=scenario.object.grasp_symmetry,
                approach=scenario.approach,
                home=scenario.home,
            )
        except ValueError as exc:  # a bad value, or the scenario's home outside the arm's limits
            raise ParameterError(f"geograsp_controller: {exc}") from exc
        pose_stamped = p["object_pose_input"] == POSE_STAMPED_INPUT
        return cls(
            scenario,
            arm,
            controller_name,
            period,
            period_ns,
            cycle,
            topics.OBJECT_POSE if pose_stamped else topics.OPTOTRAK_POSE,
            PoseStampedReader(
                pose_stamped_config,
                cycle.validator,
                oriented=scenario.object.grasp_frame is not None,
            ),
        )


class GeograspControllerNode(LoopNode):
    """The control loop as a node: takes its inputs, runs the cycle, publishes what it decided."""

    def __init__(self, **node_kwargs) -> None:
        super().__init__("geograsp_controller", **node_kwargs)
        # numba loads cached kernels on a first call: now, not at the first lockstep step
        load_kernels(
            ik_kernels, kinematics_kernels, kalman_kernels, rotation_kernels, weave_kernels
        )
        self.stats = TrafficStats(self.get_name())
        p = declare_parameters(self, PARAMS, on_change=self._on_parameters)
        setup = ControllerSetup.from_parameters(p)
        self.scenario, self.arm, self.cycle = setup.scenario, setup.arm, setup.cycle
        self.controller_name = setup.controller_name
        self.period, self.period_ns = setup.period, setup.period_ns
        self.pose_key, self.pose_reader = setup.pose_key, setup.pose_reader
        self.task = self.cycle.task
        self.estimator = self.cycle.estimator
        self.validator = self.cycle.validator
        rate = p["control_rate"]
        self.every = {
            name: max(1, round(rate / p[f"{name}_rate"]))
            for name in ("desired_pose", "diagnostics", "status", "scene")
        }
        self.late_input_timeout = p["late_input_timeout"]
        self.use_ir = p["fuse_ir"]
        self._create_interfaces()
        self.sim_config: LockstepConfig | None = None
        self.schedule = CycleInputs(
            (self.pose_key, topics.IR_POSE), self.period_ns, joint_states_key=topics.JOINT_STATES
        )
        self.timings = CycleTimings(self.period)
        self.ir_fused = 0
        self.output = None
        self.late_inputs = 0
        self._reported_rejections = 0
        self._reported_transitions = 0
        self._last_log = {"rejection": -math.inf, "overrun": -math.inf, "wait": -math.inf}
        self._waiting_since: float | None = None
        self._awaiting_setup = False  # a simulator's set-up was awaited (and that logged)
        self.cmd = JointTrajectory()
        self.cmd.joint_names = list(self.arm.joint_names)
        self.loop = WorkLoop(self._work, "control_loop", self.inputs.wake)
        self.loop.start()
        self.watch_loop()
        self.get_logger().info(
            f"controller {self.controller_name} at {rate:.0f} Hz on {self.scenario.surface.spec()}"
        )

    def _create_interfaces(self) -> None:
        """Create the publishers, the polled inputs and the lockstep registration."""
        self.pub_cmd = self.create_publisher(JointTrajectory, topics.JOINT_COMMAND, STREAM)
        self.pub_desired = self.create_publisher(PoseStamped, topics.DESIRED_POSE, STREAM)
        self.pub_diag = self.create_publisher(ControllerDiagnostics, topics.DIAGNOSTICS, STREAM)
        self.pub_status = self.create_publisher(GraspStatus, topics.GRASP_STATUS, LATCHED)
        self.pub_scene = self.create_publisher(MarkerArray, topics.CONTROLLER_SCENE, STREAM)
        self.inputs = PolledInputs(self, self.stats)
        self.inputs.add(JointState, topics.JOINT_STATES, JOINT_STATE_QOS)
        # the middleware's watchdogs on the tracker (qos.TRACKED_STREAM), in real time only
        self.tracker = TrackerWatch(TRACKER_LEASE, TRACKER_DEADLINE)
        if self.pose_key == topics.OPTOTRAK_POSE:
            self.inputs.add(
                ObjectPoseFrame,
                topics.OPTOTRAK_POSE,
                TRACKED_STREAM,
                events=SubscriptionEventCallbacks(
                    liveliness=self._on_tracker_liveliness, deadline=self._on_tracker_deadline
                ),
            )
        else:  # a lab's own tracker: no liveliness to watch; lost_timeout decides
            self.inputs.add(PoseStamped, topics.OBJECT_POSE, POSE_STREAM)
        self.inputs.add(ObjectPoseFrame, topics.IR_POSE, STREAM)
        self.inputs.add(Bool, topics.ESTOP, LATCHED)
        self.inputs.add(LockstepConfig, topics.LOCKSTEP, LATCHED)
        sensors = (self.pose_key, topics.IR_POSE) if self.use_ir else (self.pose_key,)
        self._registration = register_participant(
            self,
            self.pub_cmd,
            period_ns=self.period_ns,
            inputs=[
                self.inputs.resolved(t)
                for t in (topics.JOINT_STATES, self.pose_key, topics.IR_POSE)
            ],
            outputs=[
                pub.topic_name
                for pub in (self.pub_cmd, self.pub_desired, self.pub_diag, self.pub_status)
            ],
            waits_for=[self.inputs.resolved(t) for t in sensors],
        )

    def _on_parameters(self, changed: dict) -> None:
        """Runtime changes of the tunable task parameters (the others are read-only)."""
        if not hasattr(self, "task"):
            return
        fields = {k: v for k, v in changed.items() if k in RUNTIME_TASK_PARAMETERS}
        if fields:
            self.task.config = dataclasses.replace(self.task.config, **fields)
            self.get_logger().info(
                "parameters changed: " + ", ".join(f"{k} = {v}" for k, v in fields.items())
            )

    def _on_tracker_liveliness(self, info) -> None:
        """Note the liveliness of /optotrak/object_pose (polled every cycle): live publishers."""
        alive = self.tracker.liveliness(info.alive_count)
        if alive:
            self.get_logger().info("OPTOTRAK bridge alive (liveliness asserted)")
        elif alive is not None and self.sim_config is not None and not self.lockstep:
            self.get_logger().warning(
                f"OPTOTRAK bridge lost: no liveliness within its {TRACKER_LEASE * 1e3:.0f} ms "
                "lease (node dead or frozen): holding"
            )

    def _on_tracker_deadline(self, info) -> None:
        self.tracker.deadline_misses = info.total_count

    @property
    def lockstep(self) -> bool:
        return self.sim_config is not None and self.sim_config.lockstep

    # ------------------------------------------------------------------ inputs
    @timed("take inputs")
    def _take_inputs(self) -> None:
        for config in self.inputs.drain(topics.LOCKSTEP):
            self._use_config(config)
        events = (QoSSubscriptionEventType.RCL_SUBSCRIPTION_LIVELINESS_CHANGED,)
        if self.timings.cycles % 25 == 0:  # the deadline status costs ~0.1 ms: every 25th cycle
            events += (QoSSubscriptionEventType.RCL_SUBSCRIPTION_REQUESTED_DEADLINE_MISSED,)
        if self.pose_key == topics.OPTOTRAK_POSE:
            self.inputs.poll_events(topics.OPTOTRAK_POSE, *events)
        now = time.monotonic()
        for msg, info in self.inputs.drain_with_info(topics.JOINT_STATES):
            # checked on arrival, so that every malformed one is counted (only valid ones drive a
            # cycle)
            if self.validator.joint_state(
                msg.name, msg.position, msg.velocity, self.arm.joint_names
            ).accepted:
                self.schedule.add_joint_state(
                    to_ns(msg.header.stamp), msg, now, info.get("received_timestamp") or 0
                )
        for key in self.schedule.frames:
            for frame, info in self.inputs.drain_with_info(key):
                self.schedule.add_frame(key, to_ns(frame.header.stamp), frame, info)
        for msg in self.inputs.drain(topics.ESTOP):
            if msg.data and self.task.state != ESTOP:
                self.get_logger().warning(
                    "E-STOP engaged: the task stops and holds (a reset does not restart it)"
                )
                self.cycle.engage_estop(to_ns_seconds(self.cycle.now))

    def _use_config(self, config: LockstepConfig) -> None:
        """Apply the simulator's set-up.

        In lockstep, wait at each step for the frames of the participants that publish this node's
        sensor inputs.
        """
        self.sim_config = config
        mine = {key: self.inputs.resolved(key) for key in self.schedule.frames}
        upstream = {}
        for participant in config.participants:
            for key, topic in mine.items():
                if topic in participant.outputs and (key != topics.IR_POSE or self.use_ir):
                    upstream[key] = participant.name
        self.schedule.upstream = upstream
        mode = "lockstep" if config.lockstep else "real time"
        waits = ", ".join(f"{name} ({key})" for key, name in upstream.items()) or "nobody"
        self.get_logger().info(
            f"simulation in {mode}; each cycle waits for the joint state and the frames of {waits}"
        )

    def _due_step(self) -> tuple[int, bool] | None:
        """(stamp ns, late) of the cycle to run now, or None to wait (:meth:`CycleInputs.due`)."""
        if not self.schedule.joint_states:
            return None
        if self.sim_config is None and self.inputs.publisher_count(topics.LOCKSTEP):
            # a simulator is there: its latched set-up says lockstep or real time before the first
            # cycle (a real-time cycle takes every frame that came, a later step's too, which a
            # lockstep cycle then waits for in vain)
            if not self._awaiting_setup:
                self._awaiting_setup = True
                self.get_logger().info(
                    f"a simulator publishes {self.inputs.resolved(topics.LOCKSTEP)}: waiting for"
                    " its set-up before the first cycle"
                )
            return None
        return self.schedule.due(
            self.lockstep, self.sim_config is not None, time.monotonic(), self.late_input_timeout
        )

    def _work(self) -> None:
        keys = self.schedule.wake_keys(self.lockstep)
        with self.stats.phase("wait"):
            self.inputs.wait(WAIT_SLICE, keys)
            if keys is not None:
                self.inputs.poll()  # what came meanwhile on the other topics
        self._take_inputs()
        while True:
            due = self._due_step()
            if due is None:
                self._note_waiting()
                return
            self._waiting_since = None
            self._run_cycle(*due)

    def _note_waiting(self) -> None:
        """In lockstep, warn after a second without the inputs of the next step: who is missing."""
        due = self.schedule.next_due_ns
        if not self.lockstep or due is None:
            return
        last = self.sim_config.last_step
        if last and due >= last * self.sim_config.step_period_ns:
            return  # the simulation ended (its last step runs no cycle): nothing more comes
        now = time.monotonic()
        if self._waiting_since is None:
            self._waiting_since = now
            return
        if now - self._waiting_since > 1.0 and self._may_log("wait", now):
            missing = [
                self.inputs.resolved(key)
                + (f" from {self.schedule.upstream[key]}" if key in self.schedule.upstream else "")
                for key in self.schedule.missing_inputs(due)
            ]
            self.get_logger().warning(
                f"waiting {now - self._waiting_since:.1f} s for the inputs of t = "
                f"{due / 1e9:.3f} s: {', '.join(missing)}"
            )

    def _may_log(self, what: str, now: float) -> bool:
        """Whether a repeated warning about ``what`` may go out now (at most one a second)."""
        if now - self._last_log[what] <= 1.0:
            return False
        self._last_log[what] = now
        return True

    def _read_frames(self, taken: dict, started_ns: int) -> tuple[list, list, int]:
        """Return the cycle's pose inputs, its IR fixes and the newest pose frame's source ns."""
        poses, ir_fixes = [], []
        newest_frame_ns = arrived_ns = 0
        for key, out in ((self.pose_key, poses), (topics.IR_POSE, ir_fixes)):
            for frame in taken[key]:
                out.extend(self._pose_inputs(key, frame.stamp_ns, frame.message))
                if key == self.pose_key:
                    newest_frame_ns = max(newest_frame_ns, frame.info.get("source_timestamp") or 0)
                    arrived_ns = max(arrived_ns, frame.info.get("received_timestamp") or 0)
        if arrived_ns:
            self.timings.frame_ages.append((started_ns - arrived_ns) * 1e-9)
        return poses, ir_fixes, newest_frame_ns

    def _run_cycle(self, due_ns: int, late: bool) -> None:
        start = time.perf_counter()
        js, taken = self.schedule.take(due_ns, self.lockstep)
        poses, ir_fixes, newest_frame_ns = self._read_frames(taken, time.time_ns())
        self.late_inputs += late
        overrun = not self.lockstep and self.timings.last > self.period
        newest_before = self.cycle.newest_sample_ns
        with self.stats.phase("control cycle"):
            out = self.cycle.step(
                due_ns,
                JointStateInput(js.name, js.position, js.velocity),
                poses,
                ir_fixes,
                overrun=overrun,
                tracker_lost=self.tracker.lost(
                    self.lockstep, self.estimator.time_since_measurement(self.cycle.now)
                ),
            )
        self.ir_fused = self.cycle.ir_fused
        self._log_rejections()
        if out is None:
            return
        self.output = out
        if out.close_hand is not None:
            self.get_logger().info(
                f"hand {'closing' if out.close_hand else 'opening'} at t = {due_ns / 1e9:.3f} s"
            )
        self._publish_command(out, due_ns)
        if self.cycle.newest_sample_ns > newest_before:
            self.timings.latencies.append((due_ns - self.cycle.newest_sample_ns) * 1e-9)
        if newest_frame_ns:
            # wall clock at both ends (the middleware's source timestamp)
            self.timings.transport.append((time.time_ns() - newest_frame_ns) * 1e-9)
        self.timings.cycles += 1
        self._publish_periodic(due_ns)
        elapsed = time.perf_counter() - start
        if self.timings.cycle_done(elapsed) and not self.lockstep:
            if self._may_log("overrun", time.monotonic()):
                self.get_logger().warning(
                    f"control cycle took {elapsed * 1e3:.2f} ms (period "
                    f"{self.period * 1e3:.2f} ms); {self.timings.overruns} overruns so far"
                )
        if self.timings.cycles % self.every["diagnostics"] == 0:
            with self.stats.phase("publish diagnostics"):
                msg = diagnostics_message(
                    due_ns,
                    self.stats.published[self.pub_diag.topic_name],
                    self.timings,
                    self.cycle,
                    self.controller_name,
                    self.tracker.alive,
                    self.tracker.deadline_misses,
                )
                self._publish(self.pub_diag, msg)

    def _publish_periodic(self, due_ns: int) -> None:
        """Publish the status (every transition, else at its rate), the scene and the pose."""
        cycles = self.timings.cycles
        transitions = self.task.transitions
        if len(transitions) > self._reported_transitions:
            for index in range(self._reported_transitions, len(transitions)):
                t, a, b, why = transitions[index]  # a Transition
                since = t - (self.task.t_start if self.task.t_start is not None else t)
                self.get_logger().info(f"state {a} -> {b} at t = {since:.3f} s: {why}")
                with self.stats.phase("publish status"):
                    self._publish(self.pub_status, status_message(self.task, due_ns, index))
            self._reported_transitions = len(transitions)
        elif cycles % self.every["status"] == 0:
            with self.stats.phase("publish status"):
                self._publish(self.pub_status, status_message(self.task, due_ns))
        if cycles % self.every["scene"] == 0:
            with self.stats.phase("publish scene"):
                estimate = (
                    self.estimator.state_at(self.cycle.now) if self.estimator.initialized else None
                )
                desired = self.output.desired_grasp_point if self.output is not None else None
                msg = scene_message(self.scenario, estimate, desired, self.task.state, due_ns)
                self._publish(self.pub_scene, msg)
        if cycles % self.every["desired_pose"] == 0:
            with self.stats.phase("publish desired pose"):
                msg = desired_pose_message(self.output.desired_grasp_point, due_ns)
                self._publish(self.pub_desired, msg)

    def _pose_inputs(self, key: str, stamp_ns: int, msg) -> list[PoseInput]:
        """Return the pose inputs of one message on an object-pose topic (``key``)."""
        if key == topics.OBJECT_POSE:
            return pose_stamped_inputs(self.pose_reader, stamp_ns, msg)
        return frame_pose_inputs(msg)

    def _log_rejections(self) -> None:
        total = self.validator.total_rejected
        if total > self._reported_rejections and self._may_log("rejection", time.monotonic()):
            self._reported_rejections = total
            self.get_logger().warning(
                "refused sensor inputs so far: "
                + ", ".join(
                    f"{reason} x{count}"
                    for reason, count in sorted(self.validator.rejected.items())
                )
            )

    # ------------------------------------------------------------------ publishing
    @timed("publish command")
    def _publish_command(self, out, stamp_ns: int) -> None:
        """Publish the joint setpoint and the fingers' targets in one message.

        Stamped with the cycle's step (in lockstep the controller's answer for it), so that the
        simulator applies arm and hand at the same step.
        """
        cmd = joint_command(out, self.arm)
        point = JointTrajectoryPoint()
        point.positions = list(cmd.positions)
        point.velocities = list(cmd.velocities)
        point.accelerations = list(cmd.accelerations)
        self.cmd.joint_names = list(cmd.names)
        self.cmd.header.stamp = from_ns(stamp_ns)
        self.cmd.points = [point]
        self._publish(self.pub_cmd, self.cmd)

    def _publish(self, publisher, msg) -> None:
        """Publish ``msg`` and count it."""
        publisher.publish(msg)
        self.stats.published[publisher.topic_name] += 1

    def destroy_node(self) -> None:
        self.loop.stop()
        self.get_logger().info(
            f"{self.timings.cycles} cycles, {self.timings.overruns} "
            + (
                "computed longer than the control period (in lockstep "
                "that slows the run; it changes nothing)"
                if self.lockstep
                else "overruns"
            )
            + f"; estimator accepted {self.estimator.accepted}, gated out"
            f" {self.estimator.rejected}, invalid {self.estimator.invalid} samples; restarted"
            f" {self.estimator.reinitialized} times (outlier runs)"
        )
        self.stats.extra.update(
            controller=self.task.config.controller,
            controller_used=self.task.controller_used(),
            result=TaskResult(self.task.result).name,  # PENDING, SUCCESS, FAILED, ABORTED
            cycles=self.timings.cycles,
            overruns=self.timings.overruns,
            ir_fused=self.ir_fused,
            late_inputs=self.late_inputs,
            **self.timings.summary(),
        )
        super().destroy_node()


def main(args=None) -> int:
    return run_node(GeograspControllerNode, args)


if __name__ == "__main__":
    end_process(main())
