"""One grasp trial stepped in-process.

The same simulator core (:class:`sarcos_sim.sim_core.SimCore`), sensor samplers
(:class:`optotrak_bridge.sampler.OptotrakSampler`, :class:`ir_proximity.sampler.IrSampler`) and
control cycle (:class:`geograsp_controller.control_cycle.ControlCycle`) the nodes run, on the same
lockstep schedule (:class:`geograsp_core.lockstep.BarrierSchedule`), without ROS transport.

At each barrier step k (every control period): the sensors see the simulator's states since the
last barrier and deliver what is due by step k; the control cycle runs on the joint state of step
k; its command applies at step k + the actuation delay; the simulator steps to the next barrier. A
trial through the node graph runs exactly this, with messages in between, so the two give the same
trial. Everything random comes from the trial's seed, per (seed, node, step). Units: m, rad, s.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field

import numpy as np

from geograsp_controller.control_cycle import (
    CONTROL_RATE,
    ControlCycle,
    JointStateInput,
    PoseInput,
    joint_command,
)
from geograsp_controller.grasp_start import grasp_point_state
from geograsp_controller.grasp_task import (
    DYNAMIC_GRASP,
    END,
    IK_FAILURE,
    OVERRUN_ABORT,
    PENDING,
    SUCCESS,
    TaskState,
    TaskConfig,
)
from geograsp_controller.object_estimator import EstimatorConfig
from geograsp_core.arm_model import ArmModel
from geograsp_core.config_fields import parameter_fields
from geograsp_core.lockstep import BarrierSchedule, Participant
from geograsp_core.scenario import Scenario
from geograsp_core.sim_clock import StepClock
from geograsp_core.transforms import quaternion_to_matrix
from ir_proximity.sampler import IrSampler, IrSamplingConfig
from optotrak_bridge.sampler import OptotrakSampler, SamplingConfig
from optotrak_bridge.tracker_model import TrackerConfig
from sarcos_sim.cell import SarcosCell
from sarcos_sim.command_guard import CommandGuard
from sarcos_sim.sim_core import PHYSICS_RATE, JointCommand, SimCore

RESULT_NAMES = {0: "PENDING", 1: "SUCCESS", 2: "FAILED", 3: "ABORTED"}
SIM_WATCHDOG_TIMEOUT = (
    0.1  # s: the simulator node's defaults (sarcos_sim watchdog_timeout, jump_tolerance)
)
SIM_JUMP_TOLERANCE = 0.05  # rad
FINAL_STATES = (END, OVERRUN_ABORT, IK_FAILURE)


@dataclass(frozen=True)
class TrialConfig:
    """Rates, sensing and disturbances of one trial (defaults: the node graph's defaults).

    Each field is a node parameter of the same name (:func:`graph_parameters`), so a trial runs
    through the graph as it runs in-process. The defaults are read from where the nodes declare
    theirs (the sensor models' configs, the simulator's and the control cycle's rates).
    """

    controller: str = TaskConfig.controller
    physics_rate: float = PHYSICS_RATE  # Hz
    control_rate: float = CONTROL_RATE  # Hz
    sample_rate: float = SamplingConfig.sample_rate  # Hz of OPTOTRAK samples
    latency: float = SamplingConfig.latency  # s from an OPTOTRAK sample to its arrival
    latency_jitter: float = SamplingConfig.latency_jitter  # s, uniform extra delay per sample
    noise_sigma: float = TrackerConfig.noise_sigma  # m per marker axis
    occlusion: bool = True  # markers hidden by the arm
    occlusion_rate: float = SamplingConfig.occlusion_rate  # Hz of the line-of-sight test
    dropout: tuple[float, float] | None = None  # (start, duration) s: every marker hidden
    sample_drop_probability: float = SamplingConfig.sample_drop_probability
    duration: float | None = None  # s; None: the scenario's
    initial_q: tuple[float, ...] | None = None  # rad: the robot's start pose (None: home)
    fuse_ir: bool = True  # localize the ball from the fingertip IR sensors and fuse it
    ir_latency: float = IrSamplingConfig.latency  # s from an IR reading to the controller
    actuation_delay: float = 0.0  # s from a command's step to the step it applies at
    task_params: tuple[
        tuple[str, float], ...
    ] = ()  # TaskConfig fields to change, e.g. (("close_lead", 0.03),)
    # EstimatorConfig fields to change (those the controller node declares), e.g.
    # (("jerk_sigma", 0.05),): a sensing condition's (geograsp_evaluation.sensing)
    estimator_params: tuple[tuple[str, float], ...] = ()
    # s the trial runs on after a successful END, to judge the benchmarks' criterion (lifted
    # PEER_LIFT and still held this long after); 0: stop at END. The trial's alone, no node's
    hold_time: float = 0.0


PEER_LIFT = 0.07  # m: DGBench's and Columbia's success is lifted 7 cm and still held 2 s later


@dataclass
class TrialResult:
    seed: int
    controller: str
    result: str  # SUCCESS, FAILED, ABORTED, PENDING
    states: list[str]
    transitions: list[tuple[float, str, str, str]]
    position_error: float = math.nan  # m at contact
    velocity_error: float = math.nan  # m/s
    acceleration_error: float = math.nan  # m/s^2
    orientation_error: float = math.nan  # rad at contact, hand against the grasp frame (a body)
    angular_velocity_error: float = math.nan  # rad/s at contact
    cycle_time_p50: float = math.nan  # s of controller compute per cycle
    cycle_time_p99: float = math.nan
    peak_joint_velocity_ratio: float = 0.0  # max |qd| / limit over the trial (measured)
    peak_torque_ratio: float = 0.0  # max |tau| / limit
    limit_violations: int = 0  # setpoints outside the joint position or velocity limits
    nonfinite_setpoints: int = 0
    max_desired_step: float = 0.0  # m: largest move of the desired grasp point between two cycles
    controller_used: str = (
        ""  # what drove the (last) grasp: e.g. geometric-cubic, or quintic -> cubic
    )
    true_position_error: float = (
        math.nan
    )  # m at contact: actual grasp point against the TRUE object (the
    # errors above are against the estimate, what the task saw; the fingers have been closing for
    # close_lead by then)
    ir_fused: int = 0  # IR localizations fused into the filter
    # the hand against the true object as a finger first touches it (sarcos_sim.cell.TouchReport):
    # m, m/s, rad, rad/s (the last two NaN without a grasp frame); NaN when nothing touched
    touch_position_error: float = math.nan
    touch_velocity_error: float = math.nan
    touch_orientation_error: float = math.nan
    touch_angular_velocity_error: float = math.nan
    # the benchmarks' criterion (TrialConfig.hold_time > 0): the true object at least PEER_LIFT
    # above where the hand met it and still in the hand hold_time after the task's END; None when
    # not judged
    lifted_and_held: bool | None = None
    lift: float = math.nan  # m the true object rose from contact to the trial's end
    failure: str = ""  # why it did not succeed
    sim_time: float = 0.0
    wall_time: float = 0.0
    extra: dict = field(default_factory=dict)


def _typed_changes(what: str, defaults: dict[str, object], params) -> dict[str, object]:
    """Return the (name, value) pairs of ``params`` as fields of the defaults' types.

    ``what`` names the config in errors. ValueError names an unknown field or a value that is not
    a finite number of the field's type.
    """
    changes = {}
    for name, value in params:
        if name not in defaults:
            raise ValueError(
                f"unknown {what} parameter {name!r}; choose from {', '.join(sorted(defaults))}"
            )
        kind = type(defaults[name])  # a float, an int or a str (a choice)
        if kind is str:
            changes[name] = str(value)
            continue
        try:
            number = float(value)
        except (TypeError, ValueError):
            number = math.nan
        if not math.isfinite(number) or (kind is int and not number.is_integer()):
            raise ValueError(f"{what} parameter {name}: {value!r} is not a finite {kind.__name__}")
        changes[name] = kind(number)
    return changes


def estimator_config(params=()) -> EstimatorConfig:
    """Return the EstimatorConfig with the (name, value) pairs of ``params`` changed.

    Only the fields the controller node declares as parameters, within their ranges (so that the
    graph can run the same trial). ValueError names an unknown field or a bad value.
    """
    fields = {name: (default, info) for name, default, info in parameter_fields(EstimatorConfig)}
    changes = _typed_changes("estimator", {k: v[0] for k, v in fields.items()}, params)
    for name, value in changes.items():
        info = fields[name][1]
        if (info.min_value is not None and value < info.min_value) or (
            info.max_value is not None and value > info.max_value
        ):
            raise ValueError(
                f"estimator parameter {name}: {value} is outside {info.min_value} .."
                f" {info.max_value} {info.unit}".rstrip()
            )
    return EstimatorConfig(**changes)


def task_config(controller: str, params=()) -> TaskConfig:
    """Return the TaskConfig for ``controller`` with the (name, value) pairs of ``params`` changed.

    ValueError names an unknown field or a bad value.
    """
    fields = {f.name: f.default for f in dataclasses.fields(TaskConfig) if f.name != "controller"}
    changes = _typed_changes("task", fields, params)
    try:
        return TaskConfig(controller=controller, **changes)
    except ValueError as exc:
        raise ValueError(f"task parameters: {exc}") from exc


def graph_parameters(config: TrialConfig) -> dict[str, dict[str, object]]:
    """Return the node parameters that make a run of the graph the trial ``config`` describes.

    {node: {name: value}} (``run.py --param NODE:NAME=VALUE``). Task parameters go to the
    controller.
    """
    bridge: dict[str, object] = {
        "sample_rate": config.sample_rate,
        "latency": config.latency,
        "latency_jitter": config.latency_jitter,
        "noise_sigma": config.noise_sigma,
        "occlusion": config.occlusion,
        "occlusion_rate": config.occlusion_rate,
        "sample_drop_probability": config.sample_drop_probability,
    }
    if config.dropout is not None:
        bridge["dropout_start"], bridge["dropout_duration"] = (float(v) for v in config.dropout)
    sim: dict[str, object] = {
        "physics_rate": config.physics_rate,
        "actuation_delay": config.actuation_delay,
    }
    if config.initial_q is not None:
        sim["initial_q"] = [float(v) for v in config.initial_q]
    controller: dict[str, object] = {
        "controller": config.controller,
        "control_rate": config.control_rate,
        "fuse_ir": config.fuse_ir,
        **dict(config.task_params),
        **dict(config.estimator_params),
    }
    return {
        "sarcos_sim": sim,
        "optotrak_bridge": bridge,
        "ir_proximity": {"latency": config.ir_latency},
        "geograsp_controller": controller,
    }


@dataclass
class _Rig:
    """What one trial steps: the simulator, the two sensor models and the control cycle."""

    clock: StepClock
    schedule: BarrierSchedule
    delay_steps: int  # physics steps from a command's step to the step it applies at
    steps: int  # physics steps of the trial's duration
    sim: SimCore
    bridge: OptotrakSampler
    ir: IrSampler
    control: ControlCycle
    joint_names: tuple[str, ...]  # the arm's, in the order of the joint state the cycle reads

    def control_due(self, step: int) -> bool:
        """Whether the control cycle runs at physics step ``step``."""
        return any(p.period_steps and step % p.period_steps == 0 for p in self.schedule.due(step))


def _build_rig(scenario: Scenario, seed: int, config: TrialConfig, arm: ArmModel) -> _Rig:
    """Set a trial up: clock, lockstep schedule, simulator, sensors and control cycle."""
    clock = StepClock.from_rate(config.physics_rate)
    control_every = clock.steps_in(1.0 / config.control_rate, "control_rate")
    delay_steps = clock.delay_steps(config.actuation_delay, "actuation_delay")
    schedule = BarrierSchedule(
        [Participant("geograsp_controller", (), control_every, delay_steps)],
        default_period_steps=control_every,
    )
    dropout = config.dropout or (0.0, 0.0)
    bridge = OptotrakSampler.create(
        arm,
        clock,
        TrackerConfig(
            noise_sigma=config.noise_sigma,
            occlusion=config.occlusion,
            body_markers=scenario.object.markers,
        ),
        SamplingConfig(
            sample_rate=config.sample_rate,
            latency=config.latency,
            latency_jitter=config.latency_jitter,
            occlusion_rate=config.occlusion_rate,
            dropout_start=dropout[0],
            dropout_duration=dropout[1],
            sample_drop_probability=config.sample_drop_probability,
        ),
        seed,
    )
    ir = IrSampler(arm, scenario.object, clock, IrSamplingConfig(latency=config.ir_latency), seed)
    control = ControlCycle(
        arm,
        scenario.surface,
        task_config(config.controller, config.task_params),
        estimator_config(config.estimator_params),
        period=clock.time(control_every),
        fuse_ir=config.fuse_ir,
        grasp_frame=scenario.object.grasp_frame,
        grasp_symmetry=scenario.object.grasp_symmetry,
        approach=scenario.approach,
        home=scenario.home,
    )
    duration = config.duration if config.duration is not None else scenario.duration
    sim = _sim_core(scenario, config, arm, clock)
    return _Rig(
        clock,
        schedule,
        delay_steps,
        int(round(duration / clock.dt)),
        sim,
        bridge,
        ir,
        control,
        tuple(arm.joint_names),
    )


@dataclass
class _Tally:
    """What a trial measures while it runs: the raw material of its :class:`TrialResult`."""

    peak_speed: np.ndarray  # rad/s: max |qd| per joint, measured
    peak_effort: np.ndarray  # N m: max |tau| per joint
    cycle_times: list[float] = field(default_factory=list)  # s of compute per control cycle
    violations: int = 0  # setpoints outside the joint position or velocity limits
    nonfinite: int = 0  # setpoints with a non-finite value
    max_step: float = 0.0  # m: largest move of the desired grasp point between two cycles
    last_desired: np.ndarray | None = None
    true_contact: float | None = None  # m: the hand's grasp point from the TRUE one at contact
    contact_z: float | None = None  # m: the true object's height at contact
    hold_until: float | None = None  # s: a successful END's hold_time ends here
    commands: list[tuple[int, JointCommand]] = field(default_factory=list)

    def setpoint(self, out, arm: ArmModel) -> None:
        """Count the cycle's setpoint: the desired point's step, non-finite values, limits."""
        desired = out.desired_grasp_point[:3, 3]
        if self.last_desired is not None:
            self.max_step = max(self.max_step, float(np.linalg.norm(desired - self.last_desired)))
        self.last_desired = desired.copy()
        if not all(np.all(np.isfinite(v)) for v in (out.q, out.qd, out.qdd)):
            self.nonfinite += 1
        elif (
            np.any(out.q < arm.lower - 1e-9)
            or np.any(out.q > arm.upper + 1e-9)
            or np.any(np.abs(out.qd) > arm.max_velocity + 1e-9)
        ):
            self.violations += 1


def _sense(rig: _Rig, frame: list, now_ns: int) -> tuple[list[PoseInput], list[PoseInput]]:
    """Show the sensors the states since the last barrier; return what they deliver by now.

    (OPTOTRAK samples, IR fixes) due by ``now_ns``, as the control cycle takes them.
    """
    for state in frame:
        rig.bridge.observe(state.step, state.q, state.object_position, state.object_orientation)
        rig.ir.observe(state.step, state.q, state.object_position, state.object_orientation)
    poses = [_pose_input(d.stamp_ns, d.sample) for d in rig.bridge.release(now_ns)]
    _, fix = rig.ir.release(now_ns, readings=False)  # nobody publishes the readings here
    if fix is None:
        return poses, []
    position, covariance = tuple(fix.position.tolist()), fix.covariance.ravel().tolist()
    return poses, [PoseInput(fix.stamp_ns, True, position, covariance)]


def _control(
    rig: _Rig,
    tally: _Tally,
    scenario: Scenario,
    arm: ArmModel,
    step: int,
    sensed: tuple[list[PoseInput], list[PoseInput]],
    keep_commands: bool,
) -> None:
    """One control cycle at ``step``: the task's step, the truth at contact, the command queued."""
    task, sim = rig.control.task, rig.sim
    arm_state = sim.arm_state()
    start = time.perf_counter()
    before = task.state
    out = rig.control.step(
        rig.clock.ns(step),
        JointStateInput(
            rig.joint_names, arm_state.position.tolist(), arm_state.velocity.tolist()
        ),
        *sensed,
    )
    tally.cycle_times.append(time.perf_counter() - start)
    if (
        tally.true_contact is None
        and before == DYNAMIC_GRASP
        and task.state != DYNAMIC_GRASP
        and task.contact is not None
    ):
        truth = sim.object_truth()
        hand = grasp_point_state(task.arm, arm_state.position, arm_state.velocity)
        point = truth.position + scenario.object.grasp_offset(
            quaternion_to_matrix(*truth.orientation)
        )  # the body's grasp point, off its centre
        tally.true_contact = float(np.linalg.norm(hand.position - point))
        tally.contact_z = float(truth.position[2])
    if out is None:
        return
    tally.setpoint(out, arm)
    cmd = joint_command(out, arm)
    command = JointCommand(cmd.names, cmd.positions, cmd.velocities, cmd.accelerations)
    sim.queue(command, step + rig.delay_steps)
    if keep_commands:
        tally.commands.append((step + rig.delay_steps, command))


def _task_over(task, tally: _Tally, config: TrialConfig, now: float) -> bool:
    """Whether a trial that stops at the task's end is over at simulated time ``now`` (s).

    A successful END with a ``hold_time`` runs on that long (the benchmarks' criterion).
    """
    if task.state not in FINAL_STATES or task.result == PENDING:
        return False
    if config.hold_time <= 0.0 or task.result != SUCCESS:
        return True
    if tally.hold_until is None:
        tally.hold_until = now + config.hold_time
    return now >= tally.hold_until


def _advance(rig: _Rig, tally: _Tally, step: int) -> list:
    """Step the physics to the next barrier; return its states (the sensors' next frame)."""
    frame = []
    for _ in range(min(rig.schedule.next_barrier(step), rig.steps) - step):
        rig.sim.advance()
        state = rig.sim.arm_state()
        np.maximum(tally.peak_speed, np.abs(state.velocity), out=tally.peak_speed)
        np.maximum(tally.peak_effort, np.abs(state.effort), out=tally.peak_effort)
        frame.append(rig.sim.state())
    return frame


def run_trial(
    scenario: Scenario,
    seed: int,
    config: TrialConfig | None = None,
    *,
    arm: ArmModel,
    stop_at_end: bool = True,
    keep_commands: bool = False,
) -> TrialResult:
    """Run the task once on ``scenario`` and return the outcome and metrics.

    ``stop_at_end``: stop once the task has ended (else simulate the whole duration);
    ``keep_commands``: keep every joint command with the step it applied at in
    ``extra["commands"]`` (what :func:`replay_physics` replays). The module docstring gives the
    loop: sense, control at the barriers, advance the physics to the next one.
    """
    config = config or TrialConfig()
    wall0 = time.perf_counter()
    rig = _build_rig(scenario, seed, config, arm)
    joints = len(arm.joint_names)
    tally = _Tally(np.zeros(joints), np.zeros(joints))
    cell, task = rig.sim.cell, rig.control.task
    frame = [rig.sim.state()]  # the ground-truth frame of the next barrier
    try:
        step = 0
        while step < rig.steps:
            sensed = _sense(rig, frame, rig.clock.ns(step))
            if rig.control_due(step):
                _control(rig, tally, scenario, arm, step, sensed, keep_commands)
                if stop_at_end and _task_over(task, tally, config, cell.time):
                    break
            frame = _advance(rig, tally, step)
            step = rig.sim.step
        held, touch = cell.object_in_hand(), cell.touch
        lift = (
            math.nan
            if tally.contact_z is None
            else float(rig.sim.object_truth().position[2]) - tally.contact_z
        )
        lifted_and_held = None
        if config.hold_time > 0.0:
            lifted_and_held = bool(
                held
                and tally.hold_until is not None
                and cell.time >= tally.hold_until - 1e-9
                and lift >= PEER_LIFT - 1e-9
            )
    finally:
        sim_time = cell.time
        cell.close()
    return _result(
        seed,
        config,
        arm,
        rig.control,
        tally,
        touch,
        held,
        lift,
        lifted_and_held,
        sim_time,
        time.perf_counter() - wall0,
        keep_commands,
    )


def _result(
    seed, config, arm, control, tally, touch, held, lift, lifted_and_held, sim_time, wall, keep
) -> TrialResult:
    """Return the :class:`TrialResult` of a finished trial from its task and tally."""
    task = control.task
    names = ["SENSOR_INIT"] + [t.to_state for t in task.transitions]
    result = RESULT_NAMES.get(task.result, str(task.result))
    failure = ""
    if result != "SUCCESS":
        last = task.transitions[-1] if task.transitions else None
        failure = f"{last[2]}: {last[3]}" if last else "never left SENSOR_INIT"
        if result == "PENDING":
            failure = (
                f"timed out in {TaskState(task.state).name} after {sim_time:.2f} s ({task.reason})"
            )
    times = np.array(tally.cycle_times) if tally.cycle_times else np.array([math.nan])
    contact = task.contact
    return TrialResult(
        seed=seed,
        controller=config.controller,
        result=result,
        states=names,
        transitions=list(task.transitions),
        position_error=contact.position_error if contact else math.nan,
        velocity_error=contact.velocity_error if contact else math.nan,
        acceleration_error=contact.acceleration_error if contact else math.nan,
        orientation_error=contact.orientation_error if contact else math.nan,
        angular_velocity_error=contact.angular_velocity_error if contact else math.nan,
        cycle_time_p50=float(np.median(times)),
        cycle_time_p99=float(np.percentile(times, 99)),
        peak_joint_velocity_ratio=float(np.max(tally.peak_speed / arm.max_velocity)),
        peak_torque_ratio=float(np.max(tally.peak_effort / arm.max_effort)),
        limit_violations=tally.violations,
        nonfinite_setpoints=tally.nonfinite,
        max_desired_step=tally.max_step,
        controller_used=task.controller_used(),
        true_position_error=tally.true_contact if tally.true_contact is not None else math.nan,
        ir_fused=control.ir_fused,
        touch_position_error=touch.position_error if touch else math.nan,
        touch_velocity_error=touch.velocity_error if touch else math.nan,
        touch_orientation_error=touch.orientation_error if touch else math.nan,
        touch_angular_velocity_error=touch.angular_velocity_error if touch else math.nan,
        lifted_and_held=lifted_and_held,
        lift=lift,
        failure=failure,
        sim_time=sim_time,
        wall_time=wall,
        extra={"held_at_end": held, **({"commands": tally.commands} if keep else {})},
    )


def _pose_input(stamp_ns: int, sample) -> PoseInput:
    """Return the control cycle's input of one OPTOTRAK sample (what the node's message holds)."""
    oriented = sample.orientation_valid
    return PoseInput(
        stamp_ns,
        sample.valid,
        tuple(sample.centre.tolist()),
        sample.covariance.ravel().tolist(),
        tuple(sample.orientation.tolist()) if oriented else None,
        sample.pose_covariance.ravel().tolist() if oriented else None,
    )


def _sim_core(
    scenario: Scenario, config: TrialConfig, arm: ArmModel, clock: StepClock
) -> SimCore:
    """Return the trial's simulator (cell and command guard) for ``scenario`` and ``config``.

    The arm starts at ``config.initial_q``, else at the scenario's home, else at the arm's.
    """
    initial_q = scenario.home if config.initial_q is None else config.initial_q
    initial_q = None if initial_q is None else np.asarray(initial_q, dtype=float)
    cell = SarcosCell(arm, scenario.object, scenario.motion, clock.dt, initial_q=initial_q)
    return SimCore(
        cell,
        clock,
        CommandGuard(arm, SIM_WATCHDOG_TIMEOUT, SIM_JUMP_TOLERANCE),
        SIM_WATCHDOG_TIMEOUT,
        arm.hand.finger_effort,
    )


def replay_physics(
    scenario: Scenario,
    commands: list[tuple[int, JointCommand]],
    steps: int,
    config: TrialConfig | None = None,
    *,
    arm: ArmModel,
) -> float:
    """Step the bare simulator ``steps`` steps with ``commands`` and return the simulated time (s).

    The servo, the dynamics and the physics alone (no sensors, estimator or task): the floor a
    trial stands on. ``commands`` are (step it applies at, command), e.g. a trial's
    ``extra["commands"]``, so that the servo does the same work as in that trial.
    """
    config = config or TrialConfig()
    sim = _sim_core(scenario, config, arm, StepClock.from_rate(config.physics_rate))
    try:
        for apply_step, command in commands:
            sim.queue(command, apply_step)
        for _ in range(steps):
            sim.advance()
        return sim.time
    finally:
        sim.cell.close()
