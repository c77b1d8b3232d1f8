"""One grasp trial stepped in-process: the same simulator (:class:`sarcos_sim.cell.SarcosCell`), tracker
model (:class:`optotrak_bridge.tracker_model.OptotrakModel`), Kalman filter and task state machine the
nodes run, on one simulated clock and without ROS transport.

Timing follows the node graph: physics at ``physics_rate``, OPTOTRAK samples at ``sample_rate`` delivered
``latency`` s late, the controller at ``control_rate`` reading the joint state of the last physics step.
Everything random comes from the trial's seed, so a trial replays exactly. Units: m, rad, s.
"""
from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field
from collections import deque

import numpy as np

from geograsp_controller.arm_model import ArmModel, load_arm_model
from geograsp_controller.grasp_task import DYNAMIC_GRASP, END, IK_FAILURE, OVERRUN_ABORT, PENDING, STATE_NAMES, GraspTask, TaskConfig
from geograsp_controller.object_estimator import EstimatorConfig, ObjectEstimator
from geograsp_controller.kinematics import fk
from geograsp_controller.scenario import Scenario
from ir_proximity.hand_localization import BallInHandLocalizer
from ir_proximity.localize import LocalizationError
from ir_proximity.model import PhysicalIrModel
from ir_proximity.ray_geometry import ray_sphere
from ir_proximity.sensor_physics import IrSensorModel
from optotrak_bridge.tracker_model import OptotrakModel, TrackerConfig
from sarcos_sim.cell import SarcosCell
from sarcos_sim.command_guard import JointSetpoint

RESULT_NAMES = {0: "PENDING", 1: "SUCCESS", 2: "FAILED", 3: "ABORTED"}
FINAL_STATES = (END, OVERRUN_ABORT, IK_FAILURE)


@dataclass(frozen=True)
class TrialConfig:
    """Rates, sensing and disturbances of one trial (defaults: the node graph's defaults)."""

    controller: str = "geometric-quintic"
    physics_rate: float = 1000.0       # Hz
    control_rate: float = 250.0        # Hz
    sample_rate: float = 1000.0        # Hz of OPTOTRAK samples
    latency: float = 0.002             # s from an OPTOTRAK sample to its arrival at the controller
    latency_jitter: float = 0.0        # s, uniform extra delay per sample
    noise_sigma: float = 1e-4          # m per marker axis
    occlusion: bool = True             # markers hidden by the arm
    occlusion_rate: float = 250.0      # Hz of the line-of-sight test
    dropout: tuple[float, float] | None = None   # (start, duration) s: every marker hidden
    sample_drop_probability: float = 0.0
    duration: float | None = None      # s; None: the scenario's
    initial_q: tuple[float, ...] | None = None   # rad: the robot's start pose (None: home)
    fuse_ir: bool = True               # localize the ball from the fingertip IR sensors and fuse it
    ir_rate: float = 200.0             # Hz of IR localizations (the node localizes the newest of 5 samples)
    task_params: tuple[tuple[str, float], ...] = ()   # TaskConfig fields to change, e.g. (("close_lead", 0.03),)


@dataclass
class TrialResult:
    seed: int
    controller: str
    result: str                       # SUCCESS, FAILED, ABORTED, PENDING
    states: list[str]
    transitions: list[tuple[float, str, str, str]]
    position_error: float = math.nan  # m at contact
    velocity_error: float = math.nan  # m/s
    acceleration_error: float = math.nan  # m/s^2
    cycle_time_p50: float = math.nan  # s of controller compute per cycle
    cycle_time_p99: float = math.nan
    peak_joint_velocity_ratio: float = 0.0   # max |qd| / limit over the trial (measured)
    peak_torque_ratio: float = 0.0           # max |tau| / limit
    limit_violations: int = 0                # setpoints outside the joint position or velocity limits
    nonfinite_setpoints: int = 0
    max_desired_step: float = 0.0            # m: largest move of the desired grasp point between two cycles
    controller_used: str = ""                # what drove the (last) grasp: e.g. geometric-cubic, or quintic -> cubic
    true_position_error: float = math.nan    # m at contact: actual grasp point against the TRUE object (the
    #                                          errors above are against the estimate, what the task saw;
    #                                          the fingers have been closing for close_lead by then)
    ir_fused: int = 0                        # IR localizations fused into the filter
    failure: str = ""                 # why it did not succeed
    sim_time: float = 0.0
    wall_time: float = 0.0
    extra: dict = field(default_factory=dict)


class _IrPath:
    """The IR node's sensing and localization in-process: voltages from the true geometry and the sensor
    physics, the ball localized from them alone and fused into the filter (as the controller does)."""

    def __init__(self, arm: ArmModel, obj, rng: np.random.Generator) -> None:
        self.arm, self.obj, self.rng = arm, obj, rng
        self.sensor = IrSensorModel()
        self.transforms = [s.transform for s in arm.hand.ir_sensors]
        self.localizer = BallInHandLocalizer(self.transforms, obj.radius, PhysicalIrModel(), albedo=obj.albedo) \
            if obj.shape == "ball" else None
        self.fused = 0

    def fuse(self, truth, q, t: float, estimator: ObjectEstimator) -> None:
        if self.localizer is None:
            return
        flange = fk(q, self.arm)
        volts = []
        for T in self.transforms:
            pose = flange @ T
            distance, incidence = ray_sphere(pose[:3, 3], pose[:3, 2], truth.position, self.obj.radius)
            volts.append(self.sensor.measure(distance, incidence, self.obj.albedo, self.rng)[0])
        try:
            centre, cov = self.localizer.locate(volts, self.arm.hand.grasp_point[:3, 3], height_sigma=0.01)
        except LocalizationError:
            return
        R = flange[:3, :3]
        if estimator.update(t, flange[:3, 3] + R @ centre, R @ cov @ R.T, max_lag=0.02):
            self.fused += 1


def task_config(controller: str, params=()) -> TaskConfig:
    """TaskConfig for ``controller`` with the (name, value) pairs of ``params`` changed; ValueError names an
    unknown field or a bad value."""
    fields = {f.name: f for f in dataclasses.fields(TaskConfig) if f.name != "controller"}
    changes = {}
    for name, value in params:
        if name not in fields:
            raise ValueError(f"unknown task parameter {name!r}; choose from {', '.join(sorted(fields))}")
        kind = type(fields[name].default)          # every field is a float or an int
        try:
            number = float(value)
        except (TypeError, ValueError):
            number = math.nan
        if not math.isfinite(number) or (kind is int and not number.is_integer()):
            raise ValueError(f"task parameter {name}: {value!r} is not a finite {kind.__name__}")
        changes[name] = kind(number)
    return TaskConfig(controller=controller, **changes)


def _controller_used(task: GraspTask) -> str:
    """What drove the last grasp: its controller, "(tangential cubic)" when the quintic took the cubic's
    tangential rows, "-> geometric-cubic" when it fell back mid-grasp; "" when no grasp started."""
    used = task.started_with or ""
    if task.started_method == "quintic-tangential-cubic":
        used += " (tangential cubic)"
    return used + (" -> geometric-cubic" if task.switched_since_start else "")


def run_trial(scenario: Scenario, seed: int, config: TrialConfig | None = None,
              arm: ArmModel | None = None) -> TrialResult:
    """Run the task once on ``scenario`` (its motion and surface) and return the outcome and metrics."""
    config = config or TrialConfig()
    arm = arm or load_arm_model()
    rng = np.random.default_rng(seed)
    wall0 = time.perf_counter()
    physics_dt = 1.0 / config.physics_rate
    control_every = max(1, round(config.physics_rate / config.control_rate))
    sample_every = max(1, round(config.physics_rate / config.sample_rate))
    occlusion_every = max(1, round(config.physics_rate / config.occlusion_rate))
    period = control_every * physics_dt
    cell = SarcosCell(arm, scenario.object, scenario.motion, physics_dt,
                      initial_q=None if config.initial_q is None else np.asarray(config.initial_q, dtype=float))
    tracker = OptotrakModel(TrackerConfig(noise_sigma=config.noise_sigma, occlusion=config.occlusion), arm,
                            np.random.default_rng(rng.integers(2 ** 63)))
    estimator = ObjectEstimator(EstimatorConfig())
    task = GraspTask(arm, scenario.surface, task_config(config.controller, config.task_params), period=period)
    duration = config.duration if config.duration is not None else scenario.duration
    steps = int(round(duration / physics_dt))
    in_flight: deque = deque()        # (arrival time, sample time, TrackerSample)
    cycle_times: list[float] = []
    visible = None
    peak_v = peak_tau = 0.0
    violations = nonfinite = 0
    max_step, last_desired = 0.0, None
    ir = _IrPath(arm, scenario.object, np.random.default_rng(rng.integers(2 ** 63))) if config.fuse_ir else None
    ir_every = max(1, round(config.physics_rate / config.ir_rate))
    true_contact = None
    lower, upper = arm.lower, arm.upper
    vmax = arm.max_velocity
    try:
        for k in range(steps):
            t = cell.time
            state = cell.arm_state()
            peak_v = max(peak_v, float(np.max(np.abs(state.velocity) / vmax)))
            peak_tau = max(peak_tau, float(np.max(np.abs(state.effort) / arm.max_effort)))
            if k % sample_every == 0:
                truth = cell.object_truth()
                if visible is None or k % occlusion_every == 0:
                    visible = tracker.visibility(truth.position, truth.orientation, state.position)
                mask = visible
                if config.dropout is not None and config.dropout[0] <= t < config.dropout[0] + config.dropout[1]:
                    mask = np.zeros_like(visible)
                sample = tracker.sample(truth.position, truth.orientation, state.position, mask)
                if rng.random() >= config.sample_drop_probability:
                    delay = config.latency + (rng.uniform(0.0, config.latency_jitter) if config.latency_jitter else 0.0)
                    in_flight.append((t + delay, t, sample))
            if k % control_every == 0:
                start = time.perf_counter()
                while in_flight and in_flight[0][0] <= t + 1e-12:
                    _, ts, s = in_flight.popleft()
                    if s.valid:
                        estimator.update(ts, s.centre, s.covariance)
                if ir is not None and k % ir_every == 0 and estimator.initialized:
                    ir.fuse(cell.object_truth(), state.position, t, estimator)
                before = task.state
                out = task.step(t, state.position, state.velocity, estimator)
                elapsed = time.perf_counter() - start
                if true_contact is None and before == DYNAMIC_GRASP and task.state != DYNAMIC_GRASP \
                        and task.contact is not None:
                    truth = cell.object_truth()
                    hand = task._actual_grasp_point(state.position, state.velocity)
                    true_contact = float(np.linalg.norm(hand.position - truth.position))
                cycle_times.append(elapsed)
                if out is not None:
                    desired = out.desired_grasp_point[:3, 3]
                    if last_desired is not None:
                        max_step = max(max_step, float(np.linalg.norm(desired - last_desired)))
                    last_desired = desired.copy()
                    if not (np.all(np.isfinite(out.q)) and np.all(np.isfinite(out.qd)) and np.all(np.isfinite(out.qdd))):
                        nonfinite += 1
                    else:
                        if np.any(out.q < lower - 1e-9) or np.any(out.q > upper + 1e-9) or \
                                np.any(np.abs(out.qd) > vmax + 1e-9):
                            violations += 1
                        cell.set_setpoint(JointSetpoint(out.q, out.qd, out.qdd))
                    if out.close_hand is not None:
                        cell.set_hand(out.close_hand)
                if task.state in FINAL_STATES and task.result != PENDING:
                    break
            cell.step()
        held = cell.object_in_hand()
    finally:
        sim_time = cell.time
        cell.close()
    names = ["SENSOR_INIT"] + [b for _, _, b, _ in task.transitions]
    result = RESULT_NAMES.get(task.result, str(task.result))
    failure = ""
    if result != "SUCCESS":
        last = task.transitions[-1] if task.transitions else None
        failure = f"{last[2]}: {last[3]}" if last else "never left SENSOR_INIT"
        if result == "PENDING":
            failure = f"timed out in {STATE_NAMES[task.state]} after {sim_time:.2f} s ({task.reason})"
    times = np.array(cycle_times) if cycle_times else np.array([math.nan])
    contact = task.contact
    return TrialResult(
        seed=seed, controller=config.controller, result=result, states=names, transitions=list(task.transitions),
        position_error=contact.position_error if contact else math.nan,
        velocity_error=contact.velocity_error if contact else math.nan,
        acceleration_error=contact.acceleration_error if contact else math.nan,
        cycle_time_p50=float(np.median(times)), cycle_time_p99=float(np.percentile(times, 99)),
        peak_joint_velocity_ratio=peak_v, peak_torque_ratio=peak_tau, limit_violations=violations,
        nonfinite_setpoints=nonfinite, max_desired_step=max_step,
        controller_used=_controller_used(task),
        true_position_error=true_contact if true_contact is not None else math.nan,
        ir_fused=ir.fused if ir is not None else 0,
        failure=failure, sim_time=sim_time,
        wall_time=time.perf_counter() - wall0, extra={"held_at_end": held})
