"""sarcos_sim node: the simulated cell, and the owner of simulated time.

The simulator counts physics steps; every stamp it publishes is step k's time, ``k * dt`` in
integer nanoseconds from 0 (:mod:`geograsp_core.sim_clock`). It publishes ``/clock``,
``/joint_states``, ``/sim/object_truth``, ``/sim/status``, ``/sim/ground_truth`` (the exact state
at every step, for the sensor models) and ``/sim/lockstep`` (its set-up); it reads
``/sarcos/joint_command`` (trajectory_msgs/JointTrajectory, one point), ``/sarcos/hand_command``
and ``/estop``.

**Lockstep** (``lockstep: true``, the default): the nodes that take part register on
``/lockstep/participants``; the simulator starts once every one named in ``lockstep_participants``
has, then at each barrier step (every control period) publishes the ground-truth frame and the
joint state, and advances past a step only when every participant due at it has answered (the
controller with its joint command stamped with that step, the sensors with their frames, the
recorder with its progress). A command for step k applies at step k + ``actuation_delay``. Nothing
steps with a stale command, and a run gives the same result on any machine at any speed. After 1 s
of waiting the simulator warns, naming who it waits for, and says so in ``/sim/status``.

**Real time** (``lockstep: false``): the physics free-runs on the wall clock at
``real_time_factor``, commands apply when they arrive, nobody is waited for (latency and jitter
studies).
"""

from __future__ import annotations

import dataclasses
import math
import time
from pathlib import Path

import numpy as np
from grasp_msgs.msg import GroundTruthFrame
from grasp_msgs.msg import HandCommand as HandCommandMsg
from grasp_msgs.msg import LockstepConfig, LockstepParticipant, ObjectState, SimStatus
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Empty, String
from tf2_msgs.msg import TFMessage
from trajectory_msgs.msg import JointTrajectory
from visualization_msgs.msg import MarkerArray

from geograsp_core.arm_model import N_JOINTS, ArmModel, load_arm_model
from geograsp_core.gravity_identification import GravityIdentificationError, GravityModel
from geograsp_core.lockstep import AnswerWait, StartGate, StartState
from geograsp_core.scenario import Scenario, load_scenario
from geograsp_core.sim_clock import SimPace, StepClock, StepClockError
from geograsp_core import kinematics_kernels
from geograsp_ros import topics
from geograsp_ros.node_runtime import (
    LoopNode,
    NodeFinished,
    PolledInputs,
    RateLoop,
    TrafficStats,
    WorkLoop,
    end_process,
    load_kernels,
    run_node,
    timed,
)
from geograsp_ros.parameters import ParameterError, ParamSpec, declare_parameters
from geograsp_ros.qos import CLOCK, LATCHED, STATIC, STREAM
from geograsp_ros.stamps import from_ns, to_ns

from . import servo_kernels
from .cell import SarcosCell, ServoGains, touch_stats
from .command_guard import CommandGuard
from .sim_core import PHYSICS_RATE, SimCore, StepState
from .lockstep_answers import LockstepAnswers
from .sim_messages import (
    fill_joint_state,
    hand_command_of,
    joint_command_of,
    ground_truth_frame,
    moving_transforms,
    object_scene,
    object_truth_message,
    static_transforms,
    status_message,
)

ESTOP_POLL_STEPS = 10  # lockstep: physics steps between reads of the inputs when no answer is due
WAIT_WARNING = 1.0  # s of waiting at one step before the simulator names who it waits for
WAIT_SLICE = 0.1  # s: a wait wakes this often to check for a stop, warn and report
PARAMS = [
    ParamSpec("scenario_file", "", "Scenario YAML (object, motion, grasp surface); required"),
    ParamSpec(
        "lockstep",
        True,
        "Lockstep simulated time: wait at each step for every participant due (false: "
        "free-run on the wall clock)",
    ),
    ParamSpec(
        "lockstep_participants",
        [],
        "Nodes (fully qualified names) that must register before the physics "
        "starts; others that register are waited for too",
        item_type=str,
    ),
    ParamSpec(
        "seed",
        -1,
        "Seed of every random draw of the run, announced on /sim/lockstep; -1 takes the "
        "scenario's",
        "",
        -1,
        2**62,
    ),
    ParamSpec("physics_rate", PHYSICS_RATE, "Physics and servo rate", "Hz", 100.0, 5000.0),
    ParamSpec(
        "frame_rate",
        250.0,
        "Rate of /sim/ground_truth frames when no participant has a period of its own",
        "Hz",
        1.0,
        5000.0,
    ),
    ParamSpec(
        "joint_state_rate",
        250.0,
        "Rate of /joint_states (also sent at every barrier step)",
        "Hz",
        1.0,
        5000.0,
    ),
    ParamSpec(
        "truth_rate",
        100.0,
        "Rate of /sim/object_truth (position, velocity, acceleration; the pose at every step is in"
        " /sim/ground_truth)",
        "Hz",
        1.0,
        5000.0,
    ),
    ParamSpec("clock_rate", 100.0, "Rate of /clock (simulated time)", "Hz", 1.0, 1000.0),
    ParamSpec(
        "tf_rate",
        100.0,
        "Rate of /tf: the moving joints' and the object's transforms (simulated time; the "
        "fixed joints go once on /tf_static)",
        "Hz",
        1.0,
        1000.0,
    ),
    ParamSpec(
        "status_rate",
        10.0,
        "Rate of /sim/status (simulated time; also every second while waiting)",
        "Hz",
        0.1,
        100.0,
    ),
    ParamSpec(
        "real_time_factor",
        0.0,
        "Real time: simulated s per wall s (0 takes the scenario's). Lockstep: the "
        "most simulated s per wall s (0: as fast as the participants answer)",
        "",
        0.0,
        100.0,
    ),
    ParamSpec(
        "actuation_delay",
        0.0,
        "A command stamped with step k applies at k plus this (lockstep); a whole "
        "number of physics steps",
        "s",
        0.0,
        0.1,
    ),
    ParamSpec(
        "initial_q",
        [],
        "Joint positions the arm starts at (7 values; empty: the scenario's home_deg, else the"
        " arm's home pose)",
        "rad",
        item_type=float,
    ),
    ParamSpec(
        "watchdog_timeout",
        0.1,
        "Hold the arm when no valid command came for this long",
        "s",
        0.005,
        5.0,
    ),
    ParamSpec(
        "jump_tolerance",
        0.05,
        "Allowed distance of a command from the current state beyond v_max*dt",
        "rad",
        0.0,
        1.0,
    ),
    ParamSpec(
        "servo_kp", list(ServoGains().kp), "Joint servo stiffness per joint", "N m/rad", 0.0, 1e5
    ),
    ParamSpec(
        "servo_kd", list(ServoGains().kd), "Joint servo damping per joint", "N m s/rad", 0.0, 1e4
    ),
    ParamSpec(
        "finger_force",
        4.0,
        "Default finger force limit (at most the fingers' rating, the arm config's "
        "hand.finger_effort)",
        "N m",
        0.1,
        100.0,
    ),
    ParamSpec(
        "gravity_file",
        "",
        "GRAVITY.yaml (geograsp calibrate gravity) for the servo's gravity compensation; "
        "empty: the arm config's masses",
    ),
    ParamSpec(
        "min_subscribers",
        0,
        "Start the physics only once /joint_states has this many subscribers",
        "",
        0,
        100,
    ),
    ParamSpec(
        "wait_for_start",
        False,
        "Start the physics only when a message arrives on /sim/start (run.py sends it "
        "once every node is up)",
    ),
    ParamSpec(
        "start_timeout",
        60.0,
        "Give up (exit 2) when the expected participants have not registered by then; "
        "start anyway after this long without /sim/start or min_subscribers",
        "s",
        0.0,
        600.0,
    ),
    ParamSpec(
        "duration",
        0.0,
        "Stop after this much simulated time (0: run until shut down)",
        "s",
        0.0,
        1e6,
    ),
]


@dataclasses.dataclass(frozen=True)
class SimSetup:
    """What the simulator's parameters build: the scenario, the arm, the step clock, the cell."""

    scenario: Scenario
    arm: ArmModel
    clock: StepClock
    delay_steps: int  # a command stamped with step k applies at k + delay_steps (lockstep)
    frame_steps: int  # steps between ground-truth frames when nobody has a period
    core: SimCore  # the cell behind its command guard and watchdog

    @classmethod
    def from_parameters(cls, p: dict) -> SimSetup:
        """Build it from the declared parameters ``p``; a bad one raises ParameterError."""
        if not p["scenario_file"]:
            raise ParameterError("sarcos_sim: parameter 'scenario_file' is required")
        scenario = load_scenario(p["scenario_file"])
        arm = load_arm_model()
        gains = ServoGains(
            np.array(p["servo_kp"], dtype=float), np.array(p["servo_kd"], dtype=float)
        )
        if gains.kp.shape != (N_JOINTS,) or gains.kd.shape != (N_JOINTS,):
            raise ParameterError("servo_kp and servo_kd need 7 values each")
        initial_q = scenario.home  # None: the arm's home
        what = "the scenario's home_deg"
        if p["initial_q"]:
            initial_q, what = np.array(p["initial_q"], dtype=float), "initial_q"
        if initial_q is not None and (
            initial_q.shape != (N_JOINTS,)
            or np.any(initial_q < arm.lower)
            or np.any(initial_q > arm.upper)
        ):
            raise ParameterError(
                f"sarcos_sim: {what} needs {N_JOINTS} joint positions within the limits, got "
                f"{np.asarray(initial_q).tolist()}"
            )
        try:
            clock = StepClock.from_rate(p["physics_rate"])
            delay_steps = clock.delay_steps(p["actuation_delay"], "actuation_delay")
            frame_steps = clock.steps_in(1.0 / p["frame_rate"], "frame_rate")
        except StepClockError as exc:
            raise ParameterError(f"sarcos_sim: {exc}") from exc
        gravity_model = None
        if p["gravity_file"]:
            try:
                gravity_model = GravityModel.load(Path(p["gravity_file"]))
            except GravityIdentificationError as exc:
                raise ParameterError(f"sarcos_sim: gravity_file: {exc}") from exc
        if p["finger_force"] > arm.hand.finger_effort:
            raise ParameterError(
                f"sarcos_sim: finger_force {p['finger_force']} N m exceeds the fingers' rating "
                f"{arm.hand.finger_effort} N m"
            )
        cell = SarcosCell(
            arm,
            scenario.object,
            scenario.motion,
            clock.dt,
            gains,
            finger_force=p["finger_force"],
            gravity_model=gravity_model,
            initial_q=initial_q,
        )
        core = SimCore(
            cell,
            clock,
            CommandGuard(arm, p["watchdog_timeout"], p["jump_tolerance"]),
            p["watchdog_timeout"],
            arm.hand.finger_effort,
        )
        return cls(scenario, arm, clock, delay_steps, frame_steps, core)


class SarcosSimNode(LoopNode):
    def __init__(self, **node_kwargs) -> None:
        super().__init__("sarcos_sim", **node_kwargs)
        # numba loads cached kernels on a first call: now, not at the first lockstep step
        load_kernels(kinematics_kernels, servo_kernels)
        self.stats = TrafficStats(self.get_name())
        p = declare_parameters(self, PARAMS)
        setup = SimSetup.from_parameters(p)
        scenario, self.arm, self.clock = setup.scenario, setup.arm, setup.clock
        self.delay_steps, self.frame_steps = setup.delay_steps, setup.frame_steps
        self.core = setup.core
        self.cell = cell = setup.core.cell
        self.lockstep = p["lockstep"]
        self.seed = scenario.seed if p["seed"] < 0 else p["seed"]
        self.expected = [
            topics.qualified(self.get_namespace(), n) for n in p["lockstep_participants"]
        ]
        self.rtf = p["real_time_factor"] or (0.0 if self.lockstep else scenario.real_time_factor)
        self.duration_steps = round(p["duration"] * 1e9 / self.clock.dt_ns) if p["duration"] else 0
        self.watchdog_timeout = p["watchdog_timeout"]
        self.every = {
            name: max(1, round(p["physics_rate"] / p[f"{name}_rate"]))
            for name in ("joint_state", "truth", "clock", "status", "tf")
        }
        self.pub_js = self.create_publisher(JointState, topics.JOINT_STATES, STREAM)
        self.pub_truth = self.create_publisher(ObjectState, topics.OBJECT_TRUTH, STREAM)
        self.pub_frame = self.create_publisher(GroundTruthFrame, topics.GROUND_TRUTH, STREAM)
        self.pub_clock = self.create_publisher(Clock, topics.CLOCK, CLOCK)
        self.pub_status = self.create_publisher(SimStatus, topics.SIM_STATUS, LATCHED)
        self.pub_config = self.create_publisher(LockstepConfig, topics.LOCKSTEP, LATCHED)
        self.pub_description = self.create_publisher(String, topics.ROBOT_DESCRIPTION, STATIC)
        self.pub_tf = self.create_publisher(TFMessage, topics.TF, STREAM)
        self.pub_tf_static = self.create_publisher(TFMessage, topics.TF_STATIC, STATIC)
        self.pub_scene = self.create_publisher(MarkerArray, topics.SIM_SCENE, STATIC)
        self.pub_description.publish(String(data=cell.urdf))
        self._publish(self.pub_tf_static, static_transforms(self.cell, self.core.ns))
        self._publish(self.pub_scene, object_scene(scenario.object, self.core.ns))
        self.inputs = PolledInputs(self, self.stats)
        self.inputs.add(JointTrajectory, topics.JOINT_COMMAND, STREAM)
        self.inputs.add(HandCommandMsg, topics.HAND_COMMAND, LATCHED)
        self.inputs.add(Bool, topics.ESTOP, LATCHED)
        self.inputs.add(LockstepParticipant, topics.LOCKSTEP_PARTICIPANTS, LATCHED_DEEP)
        self.inputs.add(Empty, topics.SIM_START, LATCHED)
        # who owes an answer for which step (the barrier's bookkeeping, geograsp_core.lockstep)
        self.answers = LockstepAnswers(
            self.inputs, self.clock, self.pub_frame.topic_name, self.frame_steps, self.get_logger()
        )
        self.ledger = self.answers.ledger
        self._frame_for = -1  # the barrier the newest frame was sent for
        self._frame_end = 0  # the newest step a frame held
        self.frame: list[StepState] = []  # the steps since the last barrier
        self.ignored_estop = 0
        self.started = False
        self.start_gate = StartGate(
            self.expected,
            p["start_timeout"],
            time.monotonic(),
            wait_for_start=p["wait_for_start"],
            min_subscribers=p["min_subscribers"],
        )
        self._last_warn = -math.inf
        self.wait = AnswerWait(WAIT_WARNING)  # how long and for whom the barrier waits
        self.pace = SimPace(self.rtf if self.lockstep else 0.0, time.monotonic())
        self.js_msg = JointState()
        self.js_msg.name = list(self.arm.joint_names) + list(self.arm.hand.finger_joint_names)
        if self.lockstep:
            self.loop = WorkLoop(self._lockstep_cycle, "sarcos_sim_lockstep", self.inputs.wake)
        else:
            self.loop = RateLoop(
                p["physics_rate"] * self.rtf,
                self._real_time_step,
                "sarcos_sim_physics",
                catch_up=True,
            )
        self.create_timer(0.5, self._check_loop)
        self._start_timer = self.create_timer(0.02, self._maybe_start)
        mode = "lockstep" if self.lockstep else f"real time at factor {self.rtf}"
        self.get_logger().info(
            f"scenario '{scenario.name}', seed {self.seed}: physics {p['physics_rate']:.0f} Hz,"
            f" {mode}" + (f"; waiting for {', '.join(self.expected)}" if self.expected else "")
        )

    # ------------------------------------------------------------------ start
    def _take_registrations(self) -> None:
        for name, rejoined in self.answers.take_registrations():
            self.start_gate.registered.add(name)
            if self.started:
                self.get_logger().info(
                    f"lockstep participant {'re-' if rejoined else ''}joined: {name}"
                )
                self._reschedule()

    def _reschedule(self) -> None:
        self.pub_config.publish(
            self.answers.reschedule(self.lockstep, self.seed, self.duration_steps)
        )

    def _maybe_start(self) -> None:
        """Start once the :class:`~geograsp_core.lockstep.StartGate` says so."""
        self.inputs.poll((topics.LOCKSTEP_PARTICIPANTS, topics.SIM_START))
        self._take_registrations()
        if self.inputs.drain(topics.SIM_START):
            self.start_gate.signal = True
        verdict = self.start_gate.verdict(
            time.monotonic(), self.count_subscribers(topics.JOINT_STATES)
        )
        missing = ", ".join(verdict.missing)
        if verdict.state is StartState.GIVE_UP:
            self.get_logger().error(
                f"no lockstep registration from {missing} within "
                f"{self.start_gate.start_timeout:.0f} s: giving up"
            )
            self._start_timer.cancel()
            self._start_failed = f"participants {missing} never registered"
            return
        if verdict.note:
            self.get_logger().info(f"waiting for the lockstep participants {missing} to register")
        if verdict.state is StartState.WAIT:
            return
        for warning in verdict.warnings:
            self.get_logger().warning(warning)
        self._start_timer.cancel()
        self.started = True
        self._reschedule()
        names = ", ".join(
            f"{n} ({f'every {p.period_steps} steps' if p.period_steps else 'every frame'})"
            for n, p in self.ledger.participants.items()
        )
        if self.lockstep:
            self.get_logger().info(
                "lockstep with " + (names or "no participants: stepping as fast as it can")
            )
        self.pace.restart(time.monotonic())
        self.frame = [self.core.state()]
        self.loop.start()

    _start_failed: str | None = None

    # ------------------------------------------------------------------ inputs
    def _read_estop(self) -> None:
        for msg in self.inputs.drain(topics.ESTOP):
            if msg.data and not self.cell.estop_engaged:
                self.cell.engage_estop()
                self.get_logger().warning(
                    "E-STOP engaged: braking to rest and holding; commands ignored until reset"
                )
                self._publish_status()
            elif not msg.data and self.cell.estop_engaged:
                self.cell.reset_estop()
                self.get_logger().info("e-stop reset: holding until the next valid command")
                self._publish_status()

    def _read_commands(self) -> None:
        """Queue the hand and joint commands that came in, each at the step it applies."""
        controller = self.ledger.controllers()
        for msg in self.inputs.drain(topics.HAND_COMMAND):
            # an operator's or a tool's: it applies at once (the controller commands the fingers
            # with the arm)
            command = hand_command_of(msg)
            if isinstance(command, str):
                self.core.reject(command)
            else:
                self.core.queue(command, self.core.step)
        for msg in self.inputs.drain(topics.JOINT_COMMAND):
            stamp = to_ns(msg.header.stamp)
            answers = self.lockstep and any(
                self.ledger.record_answer(name, stamp, self.core.step) for name in controller
            )
            if self.cell.estop_engaged:
                self.ignored_estop += 1  # answered, but ignored while the e-stop holds
                continue
            command = joint_command_of(msg)
            if isinstance(command, str):
                self.core.reject(command)
                continue
            self.core.queue(
                command,
                stamp // self.clock.dt_ns + self.delay_steps if answers else self.core.step,
            )

    def _report_rejections(self) -> None:
        reasons = self.core.take_rejections()
        if reasons:
            now = time.monotonic()
            if now - self._last_warn > 1.0:
                self._last_warn = now
                self.get_logger().warning(
                    f"rejected command: {reasons[-1]} ({self.core.counters.rejected} "
                    "rejected so far)"
                )

    # ------------------------------------------------------------------ lockstep
    def _lockstep_cycle(self) -> None:
        """One lockstep barrier: publish, wait for the due answers, step to the next.

        One barrier: publish the step's joint state (and its frame, unless it went out ahead), wait
        for the due answers, step to the next barrier, sending its frame ``lead_steps`` ahead of
        it.
        """
        core = self.core
        k = core.step
        if self._frame_for < k:
            self._publish_frame(k)
        self._publish_joint_states()
        self.ledger.open_barrier(k)
        next_barrier = self.ledger.schedule.next_barrier(k)
        frame_step = self.ledger.schedule.frame_step(next_barrier)
        while core.step < next_barrier:
            if core.step == frame_step and self._frame_for < next_barrier:
                self._publish_frame(next_barrier)
            if not self._wait_for_answers(core.step):
                return  # stopping
            self._read_commands()
            self._step_once()
            if self.loop.stopping:
                return
        ahead = self.pace.ahead(time.monotonic(), self.core.time)  # lockstep with a cap set
        if ahead > 0:
            time.sleep(ahead)

    @timed("answers and commands")
    def _wait_for_answers(self, step: int) -> bool:
        """Block until every pending answer needed before ``step`` runs has come.

        False when stopping. A step that needs no answer reads its inputs only every
        ``ESTOP_POLL_STEPS`` steps (every step when no participant answers with joint commands:
        then commands come from outside the lockstep).
        """
        ledger = self.ledger
        if not ledger.missing(step) and step % ESTOP_POLL_STEPS and ledger.controllers():
            return True
        self.inputs.poll()
        while True:
            self._take_registrations()
            self._read_estop()
            self._read_commands()
            self.answers.read_answers(self.core.step)
            missing = ledger.missing(step)
            now = time.monotonic()
            if not missing:
                waited = self.wait.answered(now)
                if waited is not None:
                    self.get_logger().info(f"answers in after {waited:.1f} s: stepping again")
                return True
            if self.loop.stopping:
                return False
            if self.wait.still_missing(missing, now):
                self.answers.observe_implied()
                first, others = missing[0], missing[1:]
                self.get_logger().warning(
                    f"waiting {self.wait.elapsed(now):.1f} s at step {step} "
                    f"(t = {self.clock.time(step):.3f} s) for {first}"
                    + (f" (and {', '.join(others)}, waiting too)" if others else "")
                )
                self._publish_status()
            self.inputs.wait(WAIT_SLICE)

    # ------------------------------------------------------------------ stepping
    def _real_time_step(self) -> None:
        """Real time: the commands that came in apply now; one physics step.

        Publish what is due.
        """
        self.inputs.poll()
        self._take_registrations()
        self._read_estop()
        self._read_commands()
        self.answers.read_answers(self.core.step)
        self.ledger.pending.clear()
        k = self.core.step
        if self.ledger.schedule.is_barrier(k):
            self._publish_frame(k)
            self._publish_joint_states()
        self._step_once()

    @timed("physics and servo")
    def _step_once(self) -> None:
        core = self.core
        holding = core.watchdog_holding
        core.advance()
        self._report_rejections()
        if core.watchdog_holding and not holding and core.counters.accepted:
            self.get_logger().warning(
                f"no valid joint command for {self.watchdog_timeout * 1e3:.0f} ms: watchdog "
                "holds the arm"
            )
        elif holding and not core.watchdog_holding:
            self.get_logger().info("valid commands again: watchdog released")
        j = core.step
        self.frame.append(self.core.state())
        barrier = self.ledger.schedule.is_barrier(j)
        if j % self.every["joint_state"] == 0 and not barrier:
            self._publish_joint_states()
        if j % self.every["truth"] == 0:
            self._publish_truth()
        if j % self.every["clock"] == 0:
            self._publish_clock()
        if j % self.every["tf"] == 0:
            self._publish_transforms()
        if j % self.every["status"] == 0:
            self._publish_status()
        if self.duration_steps and j >= self.duration_steps:
            self.loop.stop(timeout=0)

    @timed("publish ground truth")
    def _publish_frame(self, barrier: int) -> None:
        """Publish the ground-truth frame of the steps since the last one, for ``barrier``.

        Empty when the lead reaches back to steps an earlier frame held: at the start.
        """
        states, self.frame = self.frame, []
        if states:
            self._frame_end = states[-1].step
        n = len(self.arm.joint_names)
        self._publish(
            self.pub_frame,
            ground_truth_frame(states, self.clock.ns(self._frame_end), n, barrier),
        )
        self._frame_for = barrier

    def _publish(self, publisher, msg) -> None:
        """Publish ``msg`` and count it."""
        publisher.publish(msg)
        self.stats.published[publisher.topic_name] += 1

    @timed("publish transforms")
    def _publish_transforms(self) -> None:
        self._publish(self.pub_tf, moving_transforms(self.cell, self.core.ns))

    @timed("publish clock")
    def _publish_clock(self) -> None:
        self._publish(self.pub_clock, Clock(clock=from_ns(self.core.ns)))

    @timed("publish joint states")
    def _publish_joint_states(self) -> None:
        self._publish(self.pub_js, fill_joint_state(self.js_msg, self.cell, self.core.ns))

    @timed("publish object truth")
    def _publish_truth(self) -> None:
        sequence = self.stats.published[self.pub_truth.topic_name]
        self._publish(self.pub_truth, object_truth_message(self.cell, self.core.ns, sequence))

    @timed("publish status")
    def _publish_status(self) -> None:
        now = time.monotonic()
        msg = status_message(
            self.core,
            self.cell,
            lockstep=self.lockstep,
            real_time_factor=self.pace.measure(now, self.core.time),
            target_real_time_factor=self.rtf,
            overruns=getattr(self.loop, "overruns", 0),
            commands_ignored_estop=self.ignored_estop,
            watchdog_timeout=self.watchdog_timeout,
            waiting_for=self.wait.waiting_for,
            waiting_time=self.wait.elapsed(now),
        )
        self._publish(self.pub_status, msg)

    def _check_loop(self) -> None:
        if self._start_failed:
            raise ParameterError(f"sarcos_sim: {self._start_failed}")
        self.loop.raise_if_failed()
        if (
            self.started
            and not self.loop.running
            and self.duration_steps
            and self.core.step >= self.duration_steps
        ):
            self.get_logger().info(f"simulated {self.core.time:.2f} s: duration reached, stopping")
            raise NodeFinished("duration reached")

    def destroy_node(self) -> None:
        self.loop.stop()
        wall = self.stats.wall_elapsed()
        c = self.core.counters
        self.stats.extra.update(
            steps=self.core.step,
            sim_time_s=round(self.core.time, 6),
            waited_s=round(self.wait.waited, 3),
            lockstep=self.lockstep,
            seed=self.seed,
            touch=touch_stats(self.cell.touch),
        )
        self.get_logger().info(
            f"{self.core.step} physics steps ({self.core.step / wall:.0f}/s wall), "
            + (
                f"{self.wait.waited:.1f} s waiting for answers, "
                if self.lockstep
                else f"{getattr(self.loop, 'overruns', 0)} overruns, "
            )
            + f"{c.accepted} commands accepted, {c.rejected} rejected"
        )
        super().destroy_node()
        self.cell.close()


LATCHED_DEEP = LATCHED.__class__(
    history=LATCHED.history,
    depth=100,
    reliability=LATCHED.reliability,
    durability=LATCHED.durability,
)


def main(args=None) -> int:
    return run_node(SarcosSimNode, args)


if __name__ == "__main__":
    end_process(main())
