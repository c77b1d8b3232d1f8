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
import statistics
import time

import numpy as np
from geometry_msgs.msg import PoseStamped
from grasp_msgs.msg import ControllerDiagnostics, GraspStatus, LockstepConfig, ObjectPoseFrame
from rclpy.event_handler import QoSSubscriptionEventType, SubscriptionEventCallbacks
from rclpy.qos import QoSProfile
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
from visualization_msgs.msg import MarkerArray

from geograsp_core.arm_model import load_arm_model
from geograsp_core.config_fields import parameter_fields
from geograsp_core.scenario import CONTROLLERS, load_scenario
from geograsp_core.transforms import matrix_to_quaternion
from geograsp_core.surfaces import PlaneSurface
from geograsp_core import ik_kernels, kinematics_kernels
from geograsp_ros import scene, topics
from geograsp_ros.lockstep_node import register_participant
from geograsp_ros.node_runtime import (
    load_kernels,
    LoopNode,
    PolledInputs,
    TrafficStats,
    WorkLoop,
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
from .grasp_task import ESTOP, TaskConfig, TaskResult, TaskState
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


class GeograspControllerNode(LoopNode):
    def __init__(self, **node_kwargs) -> None:
        super().__init__("geograsp_controller", **node_kwargs)
        # numba loads cached kernels on a first call: now, not at the first lockstep step
        load_kernels(
            ik_kernels, kinematics_kernels, kalman_kernels, rotation_kernels, weave_kernels
        )
        self.stats = TrafficStats(self.get_name())
        p = declare_parameters(self, PARAMS, on_change=self._on_parameters)
        if not p["scenario_file"]:
            raise ParameterError("geograsp_controller: parameter 'scenario_file' is required")
        self.scenario = load_scenario(p["scenario_file"])
        self.arm = load_arm_model()
        self.controller_name = p["controller"] or self.scenario.controller
        self.period = 1.0 / p["control_rate"]
        self.period_ns = round(1e9 / p["control_rate"])
        if abs(self.period_ns * p["control_rate"] - 1e9) > 1e-3:
            raise ParameterError(
                f"geograsp_controller: control_rate {p['control_rate']} Hz has no whole-nanosecond"
                " period"
            )
        try:
            estimator_config = EstimatorConfig(**{name: p[name] for name in ESTIMATOR_PARAMETERS})
            config = TaskConfig(
                controller=self.controller_name, **{name: p[name] for name in TASK_PARAMETERS}
            )
            pose_stamped_config = PoseStampedConfig(
                **{name: p[name] for name in POSE_STAMPED_PARAMETERS}
            )
        except ValueError as exc:
            raise ParameterError(f"geograsp_controller: {exc}") from exc
        try:
            self.cycle = ControlCycle(
                self.arm,
                self.scenario.surface,
                config,
                estimator_config,
                period=self.period,
                fuse_ir=p["fuse_ir"],
                grasp_frame=self.scenario.object.grasp_frame,
                grasp_symmetry=self.scenario.object.grasp_symmetry,
                approach=self.scenario.approach,
                home=self.scenario.home,
            )
        except ValueError as exc:  # the scenario's home pose outside the arm's limits
            raise ParameterError(f"geograsp_controller: {exc}") from exc
        self.task = self.cycle.task
        self.estimator = self.cycle.estimator
        self.validator = self.cycle.validator
        # the object's pose input: the OPTOTRAK bridge's frames, or a motion-capture PoseStamped
        self.pose_key = (
            topics.OBJECT_POSE if p["object_pose_input"] == POSE_STAMPED_INPUT
            else topics.OPTOTRAK_POSE
        )
        self.pose_reader = PoseStampedReader(
            pose_stamped_config,
            self.validator,
            oriented=self.scenario.object.grasp_frame is not None,
        )
        rate = p["control_rate"]
        self.every = {
            name: max(1, round(rate / p[f"{name}_rate"]))
            for name in ("desired_pose", "diagnostics", "status", "scene")
        }
        self.late_input_timeout = p["late_input_timeout"]
        self.pub_cmd = self.create_publisher(JointTrajectory, topics.JOINT_COMMAND, STREAM)
        self.pub_desired = self.create_publisher(PoseStamped, topics.DESIRED_POSE, STREAM)
        self.pub_diag = self.create_publisher(ControllerDiagnostics, topics.DIAGNOSTICS, STREAM)
        self.pub_status = self.create_publisher(GraspStatus, topics.GRASP_STATUS, LATCHED)
        self.pub_scene = self.create_publisher(MarkerArray, topics.CONTROLLER_SCENE, STREAM)
        self.inputs = PolledInputs(self, self.stats)
        self.inputs.add(JointState, topics.JOINT_STATES, JOINT_STATE_QOS)
        # the middleware's watchdogs on the tracker (qos.TRACKED_STREAM): liveliness tells a dead
        # bridge within one lease; missed deadlines are counted. Our own timer (lost_timeout) backs
        # them up. They are wall-clock watchdogs: used in real time only (in lockstep a dead bridge
        # stops the simulation).
        self.tracker_alive = False  # a live publisher of /optotrak/object_pose is known
        self.tracker_ever_alive = False
        self.tracker_deadline_misses = 0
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
        sensors = (self.pose_key, topics.IR_POSE) if p["fuse_ir"] else (self.pose_key,)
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
        self.sim_config: LockstepConfig | None = None
        self.upstream: dict[str, str] = (
            {}
        )  # input key -> the participant whose frames the cycle waits for
        self.joint_states: dict[int, JointState] = {}  # stamp ns -> newest valid joint state
        self.frames: dict[str, list] = {
            self.pose_key: [],
            topics.IR_POSE: [],
        }  # (stamp ns, frame or PoseStamped, info)
        self.next_due_ns: int | None = None
        self._js_arrival: dict[int, float] = {}
        self._js_received: dict[int, int] = {}  # stamp ns -> the middleware's reception time, ns
        self._last_input: str | None = None  # the input that completed the previous cycle
        self.ir_fused = 0
        self.output = None
        self.cycle_times: list[float] = []
        self.last_cycle_time = 0.0
        self.overruns = 0
        self.late_inputs = 0
        self.use_ir = p["fuse_ir"]
        self._reported_rejections = 0
        self._last_rejection_log = -math.inf
        self.cycles = 0
        self._last_overrun_log = -math.inf
        self._last_wait_log = -math.inf
        self._waiting_since: float | None = None
        self._awaiting_setup = False  # a simulator's set-up was awaited (and that logged)
        self._reported_transitions = 0
        self.latencies: list[float] = (
            []
        )  # s, sample stamp -> joint command published (simulated clock)
        self.transport_latencies: list[float] = (
            []
        )  # s, frame published (wall) -> joint command published
        self.frame_ages: list[float] = (
            []
        )  # s, newest frame's age when the cycle that read it started (wall)
        self.all_cycle_times: list[float] = []
        self.cmd = JointTrajectory()
        self.cmd.joint_names = list(self.arm.joint_names)
        self.loop = WorkLoop(self._work, "control_loop", self.inputs.wake)
        self.loop.start()
        self.watch_loop()
        self.get_logger().info(
            f"controller {self.controller_name} at {rate:.0f} Hz on {self.scenario.surface.spec()}"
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
        alive = info.alive_count > 0
        if alive == self.tracker_alive:
            return
        self.tracker_alive = alive
        if alive:
            self.tracker_ever_alive = True
            self.get_logger().info("OPTOTRAK bridge alive (liveliness asserted)")
        elif self.sim_config is not None and not self.lockstep:
            self.get_logger().warning(
                f"OPTOTRAK bridge lost: no liveliness within its {TRACKER_LEASE * 1e3:.0f} ms "
                "lease (node dead or frozen): holding"
            )

    def _on_tracker_deadline(self, info) -> None:
        self.tracker_deadline_misses = info.total_count

    @property
    def lockstep(self) -> bool:
        return self.sim_config is not None and self.sim_config.lockstep

    def _tracker_lost(self) -> str | None:
        """Why the task must treat the tracker as gone, or None.

        Real time only. Before its first liveliness the task's own freshness timer decides (nothing
        is tracked yet); a lost liveliness counts once the newest sample is also older than the
        deadline (samples still arriving prove the bridge alive).
        """
        if self.lockstep:
            return None
        if (
            self.tracker_ever_alive
            and not self.tracker_alive
            and self.estimator.time_since_measurement(self.cycle.now) > TRACKER_DEADLINE
        ):
            return f"OPTOTRAK bridge lost (liveliness lease {TRACKER_LEASE * 1e3:.0f} ms expired)"
        return None

    # ------------------------------------------------------------------ inputs
    @timed("take inputs")
    def _take_inputs(self) -> None:
        for config in self.inputs.drain(topics.LOCKSTEP):
            self._use_config(config)
        events = (QoSSubscriptionEventType.RCL_SUBSCRIPTION_LIVELINESS_CHANGED,)
        if self.cycles % 25 == 0:  # the deadline status costs ~0.1 ms: every 25th cycle
            events += (QoSSubscriptionEventType.RCL_SUBSCRIPTION_REQUESTED_DEADLINE_MISSED,)
        if self.pose_key == topics.OPTOTRAK_POSE:
            self.inputs.poll_events(topics.OPTOTRAK_POSE, *events)
        now = time.monotonic()
        for msg, info in self.inputs.drain_with_info(topics.JOINT_STATES):
            # checked on arrival, so that every malformed one is counted (only valid ones drive a
            # cycle)
            if not self.validator.joint_state(
                msg.name, msg.position, msg.velocity, self.arm.joint_names
            ).accepted:
                continue
            stamp = to_ns(msg.header.stamp)
            if stamp not in self.joint_states:
                self._js_arrival[stamp] = now
                self._js_received[stamp] = info.get("received_timestamp") or 0
            self.joint_states[stamp] = msg
        for key in self.frames:
            for frame, info in self.inputs.drain_with_info(key):
                self.frames[key].append((to_ns(frame.header.stamp), frame, info))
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
        mine = {key: self.inputs.resolved(key) for key in self.frames}
        self.upstream = {}
        for participant in config.participants:
            for key, topic in mine.items():
                if topic in participant.outputs and (key != topics.IR_POSE or self.use_ir):
                    self.upstream[key] = participant.name
        mode = "lockstep" if config.lockstep else "real time"
        waits = ", ".join(f"{name} ({key})" for key, name in self.upstream.items()) or "nobody"
        self.get_logger().info(
            f"simulation in {mode}; each cycle waits for the joint state and the frames of {waits}"
        )

    def _due_step(self) -> tuple[int, bool] | None:
        """(stamp ns, late) of the cycle to run now, or None to wait.

        ``late``: real time only, the sensors' frames of that step did not come within
        ``late_input_timeout``.
        """
        if not self.joint_states:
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
        stamps = sorted(self.joint_states)
        if self.next_due_ns is None:
            # the first cycle: the newest joint state on one of this node's steps (a node that
            # joins a running simulation starts where it is)
            candidates = (
                [s for s in stamps if s % self.period_ns == 0] if self.sim_config else stamps
            )
            if not candidates:
                self._forget_joint_states_before(stamps[-1])
                return None
            self.next_due_ns = candidates[-1]
        if self.lockstep:
            due = self.next_due_ns
            if due not in self.joint_states:
                return None
            for key in self.upstream:
                if not any(stamp == due for stamp, _, _ in self.frames[key]):
                    return None
            return due, False
        ready = [s for s in stamps if s >= self.next_due_ns]
        if not ready:
            return None
        due = ready[-1]
        missing = [
            key
            for key in self.upstream
            if not any(stamp >= due for stamp, _, _ in self.frames[key])
        ]
        if missing and time.monotonic() - self._js_arrival.get(due, 0.0) < self.late_input_timeout:
            return None
        return due, bool(missing)

    def _forget_joint_states_before(self, stamp: int) -> None:
        for old in [s for s in self.joint_states if s < stamp]:
            del self.joint_states[old]
            self._js_arrival.pop(old, None)
            self._js_received.pop(old, None)

    def _work(self) -> None:
        keys = self._wake_keys()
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
            self._last_input = self._newest_input(due[0])
            self._run_cycle(*due)

    def _missing_inputs(self, due: int) -> list[str]:
        """Lockstep: the input keys without their message of step ``due``."""
        missing = [] if due in self.joint_states else [topics.JOINT_STATES]
        return missing + [
            key for key in self.upstream if not any(s == due for s, _, _ in self.frames[key])
        ]

    def _wake_keys(self) -> tuple[str, ...] | None:
        """Lockstep: the input topics a cycle waits for.

        Lockstep: the topics to wake for, so that a cycle wakes about once however its inputs
        interleave: the input that came last to the previous cycle when it is still missing, else
        every missing one. None (every topic) in real time or before the first cycle.
        """
        if not self.lockstep or self.next_due_ns is None:
            return None
        missing = self._missing_inputs(self.next_due_ns)
        if not missing:
            return None
        return (self._last_input,) if self._last_input in missing else tuple(missing)

    def _newest_input(self, due: int) -> str | None:
        """Return the input of step ``due`` that arrived last (by the middleware's reception)."""
        arrivals = {topics.JOINT_STATES: self._js_received.get(due, 0)}
        for key in self.upstream:
            arrivals[key] = max(
                (
                    info.get("received_timestamp") or 0
                    for s, _, info in self.frames[key]
                    if s == due
                ),
                default=0,
            )
        return max(arrivals, key=arrivals.get) if arrivals else None

    def _note_waiting(self) -> None:
        """In lockstep, warn after a second without the inputs of the next step.

        Who is missing.
        """
        if not self.lockstep or self.next_due_ns is None:
            return
        last = self.sim_config.last_step
        if last and self.next_due_ns >= last * self.sim_config.step_period_ns:
            return  # the simulation ended (its last step runs no cycle): nothing more comes
        now = time.monotonic()
        if self._waiting_since is None:
            self._waiting_since = now
            return
        if now - self._waiting_since > 1.0 and now - self._last_wait_log > 1.0:
            self._last_wait_log = now
            due = self.next_due_ns
            missing = (
                [] if due in self.joint_states else [self.inputs.resolved(topics.JOINT_STATES)]
            ) + [
                f"{self.inputs.resolved(key)} from {name}"
                for key, name in self.upstream.items()
                if not any(stamp == due for stamp, _, _ in self.frames[key])
            ]
            self.get_logger().warning(
                f"waiting {now - self._waiting_since:.1f} s for the inputs of t = "
                f"{due / 1e9:.3f} s: {', '.join(missing)}"
            )

    def _run_cycle(self, due_ns: int, late: bool) -> None:
        start = time.perf_counter()
        started_ns = time.time_ns()
        js = self.joint_states[due_ns]
        self._forget_joint_states_before(due_ns + 1)
        poses, ir_fixes = [], []
        newest_frame_ns = arrived_ns = 0
        for key, out in ((self.pose_key, poses), (topics.IR_POSE, ir_fixes)):
            taken = [f for f in self.frames[key] if f[0] <= due_ns or not self.lockstep]
            self.frames[key] = [
                f for f in self.frames[key] if not (f[0] <= due_ns or not self.lockstep)
            ]
            for stamp_ns, frame, info in taken:
                out.extend(self._pose_inputs(key, stamp_ns, frame))
                if key == self.pose_key:
                    newest_frame_ns = max(newest_frame_ns, info.get("source_timestamp") or 0)
                    arrived_ns = max(arrived_ns, info.get("received_timestamp") or 0)
        if arrived_ns:
            self.frame_ages.append((started_ns - arrived_ns) * 1e-9)
        self.late_inputs += late
        overrun = not self.lockstep and self.last_cycle_time > self.period
        newest_before = self.cycle.newest_sample_ns
        with self.stats.phase("control cycle"):
            out = self.cycle.step(
                due_ns,
                JointStateInput(js.name, js.position, js.velocity),
                poses,
                ir_fixes,
                overrun=overrun,
                tracker_lost=self._tracker_lost(),
            )
        self.next_due_ns = due_ns + self.period_ns
        self.ir_fused = self.cycle.ir_fused
        self._log_rejections()
        if out is None:
            return
        self.output = out
        if out.close_hand is not None:
            self._note_hand(out.close_hand, due_ns)
        self._publish_command(out, due_ns)
        if self.cycle.newest_sample_ns > newest_before:
            self.latencies.append((due_ns - self.cycle.newest_sample_ns) * 1e-9)
        if newest_frame_ns:
            # wall clock at both ends (the middleware's source timestamp)
            self.transport_latencies.append((time.time_ns() - newest_frame_ns) * 1e-9)
        self.cycles += 1
        if len(self.task.transitions) > self._reported_transitions:
            for index in range(self._reported_transitions, len(self.task.transitions)):
                t, a, b, why = self.task.transitions[index]  # a Transition
                since = t - (self.task.t_start if self.task.t_start is not None else t)
                self.get_logger().info(f"state {a} -> {b} at t = {since:.3f} s: {why}")
                self._publish_status(due_ns, transition=index)
            self._reported_transitions = len(self.task.transitions)
        elif self.cycles % self.every["status"] == 0:
            self._publish_status(due_ns)
        if self.cycles % self.every["scene"] == 0:
            self._publish_scene(due_ns)
        if self.cycles % self.every["desired_pose"] == 0:
            self._publish_desired_pose(self.output.desired_grasp_point, due_ns)
        elapsed = time.perf_counter() - start
        self.last_cycle_time = elapsed
        self.cycle_times.append(elapsed)
        if len(self.all_cycle_times) < 2_000_000:
            self.all_cycle_times.append(elapsed)
        if elapsed > self.period:
            self.overruns += 1
            wall = time.monotonic()
            if not self.lockstep and wall - self._last_overrun_log > 1.0:
                self._last_overrun_log = wall
                self.get_logger().warning(
                    f"control cycle took {elapsed * 1e3:.2f} ms (period "
                    f"{self.period * 1e3:.2f} ms); {self.overruns} overruns so far"
                )
        if self.cycles % self.every["diagnostics"] == 0:
            self._publish_diagnostics(due_ns)

    def _pose_inputs(self, key: str, stamp_ns: int, msg) -> list[PoseInput]:
        """Return the pose inputs of one message on an object-pose topic (``key``).

        An ObjectPoseFrame (OPTOTRAK, IR) gives each of its samples; a PoseStamped gives one, or
        none when :class:`~geograsp_controller.pose_input.PoseStampedReader` refuses it.
        """
        if key == topics.OBJECT_POSE:
            position, orientation = msg.pose.position, msg.pose.orientation
            pose = self.pose_reader.read(
                stamp_ns,
                msg.header.frame_id,
                (position.x, position.y, position.z),
                (orientation.x, orientation.y, orientation.z, orientation.w),
            )
            return [] if pose is None else [pose]
        return [
            PoseInput(
                to_ns(s.stamp),
                s.valid,
                (s.position.x, s.position.y, s.position.z),
                s.position_covariance,
                (
                    (s.orientation.x, s.orientation.y, s.orientation.z, s.orientation.w)
                    if s.orientation_valid
                    else None
                ),
                s.pose_covariance if s.orientation_valid else None,
            )
            for s in msg.samples
        ]

    def _log_rejections(self) -> None:
        total = self.validator.total_rejected
        if total > self._reported_rejections:
            wall = time.monotonic()
            if wall - self._last_rejection_log > 1.0:
                self._last_rejection_log = wall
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
        cmd = joint_command(out, self.arm, self.task.hand_closed)
        point = JointTrajectoryPoint()
        point.positions = list(cmd.positions)
        point.velocities = list(cmd.velocities)
        point.accelerations = list(cmd.accelerations)
        self.cmd.joint_names = list(cmd.names)
        self.cmd.header.stamp = from_ns(stamp_ns)
        self.cmd.points = [point]
        self.pub_cmd.publish(self.cmd)
        self.stats.published[self.pub_cmd.topic_name] += 1

    def _note_hand(self, close: bool, stamp_ns: int) -> None:
        """Note that the hand opens or closes: the joint commands carry it from now on.

        Their finger joints.
        """
        self.get_logger().info(
            f"hand {'closing' if close else 'opening'} at t = {stamp_ns / 1e9:.3f} s"
        )

    @timed("publish desired pose")
    def _publish_desired_pose(self, T: np.ndarray, stamp_ns: int) -> None:
        msg = PoseStamped()
        msg.header.stamp = from_ns(stamp_ns)
        msg.header.frame_id = "base"
        msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = T[:3, 3].tolist()
        (
            msg.pose.orientation.x,
            msg.pose.orientation.y,
            msg.pose.orientation.z,
            msg.pose.orientation.w,
        ) = matrix_to_quaternion(T[:3, :3])
        self.pub_desired.publish(msg)
        self.stats.published[self.pub_desired.topic_name] += 1

    @timed("publish scene")
    def _publish_scene(self, stamp_ns: int) -> None:
        """Publish /controller/scene: what the controller believes.

        The estimate (a sphere of the object's size) and its 3-sigma position ellipsoid, the grasp
        surface near the estimate, the desired grasp-point pose (axes) and the task state above
        the object.
        """
        markers = []
        surface = self.scenario.surface
        centre = None
        if self.estimator.initialized:
            state, covariance = self.estimator.state_at(self.cycle.now)
            centre = state.position
            markers.append(
                scene.sphere(
                    "estimate",
                    0,
                    "base",
                    stamp_ns,
                    centre,
                    2.0 * self.scenario.object.radius,
                    scene.ESTIMATE,
                )
            )
            markers.append(
                scene.ellipsoid(
                    "estimate", 1, "base", stamp_ns, centre, covariance, scene.COVARIANCE
                )
            )
        desired = self.output.desired_grasp_point if self.output is not None else None
        near = (
            centre
            if centre is not None
            else (desired[:3, 3] if desired is not None else np.zeros(3))
        )
        if isinstance(surface, PlaneSurface):
            markers.append(
                scene.plane(
                    "surface",
                    0,
                    "base",
                    stamp_ns,
                    surface.normal,
                    surface.closest_point(near),
                    0.6,
                    scene.SURFACE,
                )
            )
        else:
            markers.append(
                scene.sphere(
                    "surface",
                    0,
                    "base",
                    stamp_ns,
                    surface.centre,
                    2.0 * surface.radius,
                    scene.SURFACE,
                )
            )
        if desired is not None:
            markers += scene.axes("desired", 0, "base", stamp_ns, desired)
        markers.append(
            scene.text(
                "state",
                0,
                "base",
                stamp_ns,
                np.asarray(near) + (0.0, 0.0, 0.12),
                TaskState(self.task.state).name,
            )
        )
        self.pub_scene.publish(scene.scene(markers))
        self.stats.published[self.pub_scene.topic_name] += 1

    @timed("publish diagnostics")
    def _publish_diagnostics(self, stamp_ns: int) -> None:
        now = self.cycle.now
        msg = ControllerDiagnostics()
        msg.header.stamp = from_ns(stamp_ns)
        msg.header.frame_id = "base"
        msg.sequence = self.stats.published[self.pub_diag.topic_name]
        msg.period = self.period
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
            state, cov = self.estimator.state_at(now)
            msg.object_position.x, msg.object_position.y, msg.object_position.z = (
                state.position.tolist()
            )
            msg.object_velocity.x, msg.object_velocity.y, msg.object_velocity.z = (
                state.velocity.tolist()
            )
            msg.object_acceleration.x, msg.object_acceleration.y, msg.object_acceleration.z = (
                state.acceleration.tolist()
            )
            msg.object_position_covariance = cov.ravel().tolist()
        else:
            msg.object_position.x = msg.object_position.y = msg.object_position.z = float("nan")
            msg.object_position_covariance = [float("nan")] * 9
        msg.time_since_measurement = self.estimator.time_since_measurement(now)
        msg.tracker_alive = self.tracker_alive
        msg.tracker_deadline_misses = self.tracker_deadline_misses
        msg.controller_name = self.controller_name
        gains = self.task.gains
        if gains is not None and hasattr(gains, "named"):
            named = gains.named()
            msg.gain_names = list(named)
            msg.gain_values = list(named.values())
        self.pub_diag.publish(msg)
        self.stats.published[self.pub_diag.topic_name] += 1

    @timed("publish status")
    def _publish_status(self, stamp_ns: int, transition: int | None = None) -> None:
        """Publish the task's status at ``stamp_ns``.

        With ``transition`` (an index into the task's transitions), the status right after that
        transition, so that a follower sees every transition even when one cycle makes several.
        """
        task = self.task
        msg = GraspStatus()
        msg.header.stamp = from_ns(stamp_ns)
        if transition is None:
            state, reason, count = task.state, task.reason, len(task.transitions)
            previous = (
                task.transitions[-1].from_state if task.transitions else TaskState(task.state).name
            )
        else:
            change = task.transitions[transition]
            previous, reason = change.from_state, change.reason
            state, count = TaskState[change.to_state], transition + 1
        msg.state = int(state)
        msg.state_name = TaskState(state).name
        msg.previous_state = int(TaskState[previous])
        msg.reason = reason
        msg.transitions = count
        msg.result = int(task.result)
        contact = task.contact
        if contact is None:
            msg.contact_time = msg.position_error = msg.velocity_error = msg.acceleration_error = (
                float("nan")
            )
            msg.orientation_error = msg.angular_velocity_error = float("nan")
        else:
            msg.contact_time = contact.time
            msg.position_error = contact.position_error
            msg.velocity_error = contact.velocity_error
            msg.acceleration_error = contact.acceleration_error
            msg.orientation_error = contact.orientation_error
            msg.angular_velocity_error = contact.angular_velocity_error
        self.pub_status.publish(msg)
        self.stats.published[self.pub_status.topic_name] += 1

    def destroy_node(self) -> None:
        self.loop.stop()
        self.get_logger().info(
            f"{self.cycles} cycles, {self.overruns} "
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
            cycles=self.cycles,
            overruns=self.overruns,
            ir_fused=self.ir_fused,
            late_inputs=self.late_inputs,
            latency_ms=_percentiles(self.latencies),
            frame_to_command_ms=_percentiles(self.transport_latencies),
            frame_age_at_cycle_ms=_percentiles(self.frame_ages),
            cycle_ms=_percentiles(self.all_cycle_times),
        )
        super().destroy_node()


def _percentiles(values: list[float]) -> dict[str, float]:
    """p50, p99 and max of durations in s, as ms (empty dict when there are none)."""
    if not values:
        return {}
    arr = np.array(values) * 1e3
    return {
        "n": int(arr.size),
        "p50": round(float(np.percentile(arr, 50)), 4),
        "p99": round(float(np.percentile(arr, 99)), 4),
        "max": round(float(arr.max()), 4),
    }


def main(args=None) -> int:
    return run_node(GeograspControllerNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
