"""GraspTask state machine without the simulator: overrun policy, start-up."""

import dataclasses
import math

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from geograsp_controller.geometric import KinematicState
from geograsp_core.arm_model import load_arm_model
from geograsp_controller.grasp_task import (
    ABORTED,
    DYNAMIC_GRASP,
    HOME,
    JOINT_TRACKING,
    OVERRUN_ABORT,
    GraspTask,
    TaskConfig,
)
from geograsp_controller.object_estimator import ObjectEstimator
from geograsp_core.surfaces import PlaneSurface

ARM = load_arm_model()
PERIOD = 0.004


def _task(**config) -> GraspTask:
    surface = PlaneSurface(normal=np.array([0.0, 0.0, 1.0]), offset=0.30)
    return GraspTask(ARM, surface, TaskConfig(**config), period=PERIOD)


def _run(task: GraspTask, overruns, t0: float = 0.0) -> float:
    estimator = ObjectEstimator()
    t = t0
    for overrun in overruns:
        out = task.step(t, ARM.home.copy(), np.zeros(7), estimator, overrun=overrun)
        assert out is not None and np.all(np.isfinite(out.q))
        t += PERIOD
    return t


def test_a_short_stall_is_counted_but_does_not_abort():
    """A short stall is counted but does not abort.

    Pass: 60 overrunning cycles in a row (240 ms of a stalled machine) inside a 1 s window do not
    stop the task.
    """
    task = _task(overrun_window=1.0, max_overrun_fraction=0.5)
    _run(task, [False] * 300 + [True] * 60 + [False] * 300)
    assert task.state in (JOINT_TRACKING, HOME)


def test_sustained_overruns_abort_the_task_and_hold_still():
    """Sustained overruns abort the task and hold still.

    Pass: when more than half of the last second's cycles overran, the task goes to OVERRUN_ABORT
    with result ABORTED and from then on commands zero velocity at the last setpoint.
    """
    task = _task(overrun_window=1.0, max_overrun_fraction=0.5)
    window = round(1.0 / PERIOD)
    _run(task, [True, False, True] * (window // 3 + 1))  # two thirds overran
    assert task.state == OVERRUN_ABORT and task.result == ABORTED
    assert "of the last 250 control cycles overran" in task.transitions[-1].reason
    held = task.setpoint.q.copy()
    out = task.step(100.0, ARM.home.copy(), np.zeros(7), ObjectEstimator())
    assert np.array_equal(out.q, held) and not np.any(out.qd)


def test_half_or_fewer_overruns_never_abort():
    """Pass: exactly half of the cycles overrunning, for 3 s, is below the threshold."""
    task = _task(overrun_window=1.0, max_overrun_fraction=0.5)
    _run(task, [True, False] * 375)
    assert task.state != OVERRUN_ABORT


# ---------------------------------------------------------------------------- fuzzed targets


class _ScriptedEstimator:
    """Stands in for the Kalman filter: reports whatever object state the test scripts."""

    def __init__(self) -> None:
        self.state = None
        self.initialized = True
        self.sigma_v = 0.0

    def velocity_sigma(self):
        return self.sigma_v

    def reported_velocity_sigma(self):
        return self.sigma_v

    def time_since_measurement(self, t):
        return 0.0

    def ready(self):
        return True

    def acceleration_sigma(self):
        return 0.1

    def acceleration_known(self, max_sigma):
        return self.acceleration_sigma() <= max_sigma  # the scripted motion does not change

    def state_at(self, t, smooth_velocity=False):
        return self.state, np.eye(3) * 1e-8


_coord = st.floats(-1.5, 1.5, allow_nan=False)
_speed = st.floats(-5.0, 5.0, allow_nan=False)
_accel = st.floats(-50.0, 50.0, allow_nan=False)
_vec = lambda elem: st.tuples(elem, elem, elem).map(np.array)  # noqa: E731
_object = st.tuples(_vec(_coord), _vec(_speed), _vec(_accel))
# singular and unreachable places on purpose: on the base axis, at the shoulder, far out of reach
_special = st.sampled_from(
    [
        np.array([0.0, 0.0, 0.5]),
        np.array([0.0, 0.0, 0.1628]),
        np.array([2.0, 0.0, 0.3]),
        np.array([0.3, 0.0, 0.3]),
    ]
)


@settings(
    max_examples=3_000, deadline=None, derandomize=True, suppress_health_check=list(HealthCheck)
)
@given(
    st.lists(
        st.one_of(_object, st.tuples(_special, _vec(_speed), _vec(_accel))), min_size=1, max_size=6
    ),
    st.sampled_from(["geometric-quintic", "geometric-cubic", "replan-cv"]),
)
def test_every_setpoint_stays_finite_and_inside_the_limits_for_fuzzed_targets(objects, controller):
    """Every setpoint stays finite and inside the limits for fuzzed targets.

    Pass: over 3000 fuzzed sequences of object states (anywhere within 1.5 m, up to 5 m/s and 50
    m/s^2, including singular and unreachable places), every setpoint the task commands is finite,
    inside the joint limits, and within the velocity and acceleration limits, and moves no joint
    farther than its speed limit allows in one period; an IK failure holds the last valid setpoint.
    """
    task = GraspTask(
        ARM,
        PlaneSurface(normal=np.array([0.0, 0.0, 1.0]), offset=0.30),
        TaskConfig(controller=controller),
        period=PERIOD,
    )
    estimator = _ScriptedEstimator()
    t, q_prev = 0.0, ARM.home.copy()
    task.step(t, ARM.home.copy(), np.zeros(7), estimator)  # -> JOINT_TRACKING, then HOME
    for position, velocity, acceleration in objects:
        estimator.state = KinematicState(position, velocity, acceleration)
        t += PERIOD
        out = task.step(t, task.setpoint.q.copy(), task.setpoint.qd.copy(), estimator)
        for values in (out.q, out.qd, out.qdd):
            assert np.all(np.isfinite(values))
        assert np.all(out.q >= ARM.lower - 1e-9) and np.all(out.q <= ARM.upper + 1e-9)
        assert np.all(np.abs(out.qd) <= ARM.max_velocity + 1e-9)
        assert np.all(np.abs(out.qdd) <= ARM.max_acceleration + 1e-9)
        assert np.all(np.abs(out.q - q_prev) <= ARM.max_velocity * PERIOD * (1 + 1e-6) + 1e-12)
        q_prev = out.q.copy()
    assert math.isfinite(float(task.setpoint.q.sum()))


def test_estop_stops_the_task_for_good_and_brakes_within_the_limits():
    """Estop stops the task for good and brakes within the limits.

    Pass: engaged mid-motion, the task goes to ESTOP (result ABORTED), its setpoint velocity falls
    to zero no faster than the acceleration limits allow, and nothing restarts it.
    """
    task = _task()
    estimator = ObjectEstimator()
    start = ARM.home.copy()
    start[0] -= 0.5  # far from home: the task moves towards it
    t = 0.0
    for _ in range(50):
        out = task.step(
            t,
            task.setpoint.q.copy() if task.setpoint.q is not None else start,
            np.zeros(7),
            estimator,
        )
        t += PERIOD
    moving = np.abs(out.qd).max()
    assert moving > 0.1
    task.engage_estop(t)
    previous = out.qd.copy()
    for _ in range(400):
        out = task.step(t, task.setpoint.q.copy(), task.setpoint.qd.copy(), estimator)
        assert np.all(np.abs(out.qd - previous) <= ARM.max_acceleration * PERIOD + 1e-9)
        previous = out.qd.copy()
        t += PERIOD
    assert not np.any(out.qd)
    assert task.transitions[-1].to_state == "ESTOP" and task.result == ABORTED


def test_a_slightly_late_sample_is_carried_forward_and_a_stale_one_refused():
    """A slightly late sample is carried forward and a stale one refused.

    Pass: a sample 5 ms older than the filter (another sensor's batching) is fused when allowed
    (max_lag), carried along the estimated motion; without max_lag, or 50 ms old, it is counted
    invalid.
    """
    est = ObjectEstimator()
    cov = (np.eye(3) * 1e-8).ravel()
    for k in range(300):
        t = k * 1e-3
        est.update(t, (0.5 + 0.2 * t, 0.1, 0.3), cov)
    before = est.invalid
    assert not est.update(0.294, (0.5 + 0.2 * 0.294, 0.1, 0.3), cov)
    assert est.invalid == before + 1
    assert est.update(0.294, (0.5 + 0.2 * 0.294, 0.1, 0.3), cov, max_lag=0.02)
    assert not est.update(0.249, (0.5 + 0.2 * 0.249, 0.1, 0.3), cov, max_lag=0.02)
    state, _ = est.state_at(0.299)
    assert abs(state.position[0] - (0.5 + 0.2 * 0.299)) < 1e-4


def test_speed_limits_shrink_near_a_singularity_and_vanish_at_it():
    """Speed limits shrink near a singularity and vanish at it.

    Pass: the allowed fraction of the joint speed limits is 1 at home, between 0 and 1 with the
    elbow bent 0.1 rad (sigma about 0.013, inside the default slow zone 0.01-0.03), and 0 with it
    stretched.
    """
    task = _task()
    assert task.setpoint.singularity_speed_scale(ARM.home) == 1.0
    q = ARM.home.copy()
    q[3] = 0.1
    assert 0.0 < task.setpoint.singularity_speed_scale(q) < 0.5
    q[3] = 0.0
    setpoint = task.setpoint
    assert setpoint.singularity_sigma(q) < 1e-9 and setpoint.singularity_speed_scale(q) == 0.0


def test_tracking_slows_then_halts_before_a_stretched_arm():
    """Tracking slows then halts before a stretched arm.

    Pass: a grasp whose target then runs outward, beyond the reach, drives the arm towards the
    stretched-elbow singularity: once sigma is below singularity_slow_sigma every commanded joint
    speed is within that fraction of its limit, no setpoint ever has sigma below
    singularity_stop_sigma, the task halts in IK_FAILURE naming the singularity, and the setpoint
    then brakes to rest.
    """
    from geograsp_controller.grasp_task import DYNAMIC_GRASP, IK_FAILURE

    task = _task(singularity_slow_sigma=0.06, singularity_stop_sigma=0.03)
    estimator = _ScriptedEstimator()
    t = 0.0
    position, velocity = np.array([0.55, 0.10, 0.75]), np.array([0.0, 0.0, -0.3])
    estimator.state = KinematicState(position, velocity, np.zeros(3))
    task.step(t, ARM.home.copy(), np.zeros(7), estimator)
    for _ in range(1000):  # home, then the grasp starts on the falling object
        t += PERIOD
        task.step(t, task.setpoint.q.copy(), task.setpoint.qd.copy(), estimator)
        if task.state == DYNAMIC_GRASP:
            break
    assert task.state == DYNAMIC_GRASP, task.reason
    velocity = np.array([0.25, 0.0, -0.02])  # now it drifts outward, slowly down
    slowed = 0
    for _ in range(2000):
        position = position + velocity * PERIOD
        estimator.state = KinematicState(position, velocity, np.zeros(3))
        t += PERIOD
        out = task.step(t, task.setpoint.q.copy(), task.setpoint.qd.copy(), estimator)
        sigma = task.setpoint.singularity_sigma(out.q)
        assert sigma >= 0.03
        if task.state != DYNAMIC_GRASP:
            break
        allowed = task.setpoint.singularity_speed_scale(out.q)
        if allowed < 1.0:
            slowed += 1
            assert np.all(np.abs(out.qd) <= ARM.max_velocity * allowed + 1e-9)
    assert slowed > 0
    assert task.state == IK_FAILURE and "singularity" in task.reason, task.reason
    for _ in range(500):
        t += PERIOD
        out = task.step(t, task.setpoint.q.copy(), task.setpoint.qd.copy(), estimator)
    assert not np.any(out.qd)


def test_a_knocked_object_stops_the_grasp_as_target_lost():
    """A knocked object stops the grasp as target lost.

    Pass: mid-grasp the measured object jumps 5 cm (knocked): once the estimator restarts after its
    run of outliers, the task goes to TARGET_LOST saying the object jumped, and its setpoints stay
    finite.
    """
    from geograsp_controller.grasp_task import DYNAMIC_GRASP, TARGET_LOST

    task = _task()
    estimator = ObjectEstimator()
    rng = np.random.default_rng(3)
    cov = np.eye(3) * 1e-8
    start, velocity = np.array([0.55, 0.10, 0.75]), np.array([0.0, 0.0, -0.3])
    t, k, offset = 0.0, 0, np.zeros(3)
    task.step(t, ARM.home.copy(), np.zeros(7), estimator)
    for _ in range(1000):
        for _ in range(4):  # 1 kHz samples, 250 Hz control
            k += 1
            estimator.update(
                k * 1e-3, start + velocity * k * 1e-3 + offset + rng.normal(0.0, 1e-4, size=3), cov
            )
        t = k * 1e-3
        out = task.step(t, task.setpoint.q.copy(), task.setpoint.qd.copy(), estimator)
        assert np.all(np.isfinite(out.q))
        if task.state == DYNAMIC_GRASP and not offset.any():
            offset = np.array([0.05, 0.0, 0.0])
        if task.state == TARGET_LOST:
            break
    assert estimator.reinitialized == 1
    assert task.state == TARGET_LOST and "jumped" in task.reason, task.reason


def test_a_refused_start_costs_only_the_coarse_path_check(monkeypatch):
    """A refused start costs only the coarse path check.

    Pass: an approaching ball the arm cannot reach (1.95 m out) is refused on every 4 ms cycle for
    0.4 s (the task stays at HOME with the reason), and each refusal costs at most the coarse
    pass's 5 IK solutions per candidate controller, not the fine pass's 20.
    """
    import geograsp_controller.start_checks as start_checks_module
    from geograsp_controller.grasp_start import GraspStart

    task = _task()
    estimator = _ScriptedEstimator()
    checks, solves = [], []
    original_check = GraspStart.predicted_reach_problem
    original_ik = start_checks_module.ik_nearest
    monkeypatch.setattr(
        GraspStart,
        "predicted_reach_problem",
        lambda self, *a, **k: checks.append(1) or original_check(self, *a, **k),
    )
    monkeypatch.setattr(
        start_checks_module,
        "ik_nearest",
        lambda *a, **k: solves.append(1) or original_ik(*a, **k),
    )
    estimator.state = KinematicState(
        np.array([1.95, 0.05, 0.75]), np.zeros(3), np.zeros(3)
    )  # still
    t = 0.0
    task.step(t, ARM.home.copy(), np.zeros(7), estimator)
    for _ in range(100):  # reach HOME first
        t += PERIOD
        task.step(t, task.setpoint.q.copy(), task.setpoint.qd.copy(), estimator)
    assert task.state == HOME
    estimator.state = KinematicState(
        np.array([1.95, 0.05, 0.75]), np.array([0.0, 0.0, -0.6]), np.zeros(3)
    )
    checks.clear()
    solves.clear()
    cycles = 100
    for _ in range(cycles):
        t += PERIOD
        task.step(t, task.setpoint.q.copy(), task.setpoint.qd.copy(), estimator)
    assert task.state == HOME and "cannot start the grasp" in task.reason
    assert cycles <= len(checks) <= 2 * cycles
    assert len(solves) <= 5 * len(checks)


_AT_HOME: list[GraspTask] = []


def _task_at_home() -> GraspTask:
    """Return a task that has reached HOME (built once, copied per use)."""
    import copy

    if not _AT_HOME:
        task = _task()
        estimator = _ScriptedEstimator()
        estimator.state = KinematicState(np.array([1.95, 0.05, 0.75]), np.zeros(3), np.zeros(3))
        t = 0.0
        task.step(t, ARM.home.copy(), np.zeros(7), estimator)
        while task.state != HOME and t < 2.0:
            t += PERIOD
            task.step(t, task.setpoint.q.copy(), task.setpoint.qd.copy(), estimator)
        assert task.state == HOME
        _AT_HOME.append(task)
    return copy.deepcopy(_AT_HOME[0])


def test_an_approach_within_the_velocity_noise_does_not_start_a_grasp():
    """An approach within the velocity noise does not start a grasp.

    Pass: at HOME, a ball 0.3 m above the surface estimated at 0.2 m/s down (above the 0.08 m/s
    minimum) stays unstarted while the estimate's velocity sigma is 0.1 m/s (the approach is within
    3 sigma: a still ball's noise), and starts the grasp once the sigma is 0.01 m/s.
    """
    task = _task_at_home()
    estimator = _ScriptedEstimator()
    estimator.state = KinematicState(
        np.array([0.56, 0.14, 0.60]), np.array([0.0, 0.0, -0.2]), np.zeros(3)
    )
    estimator.sigma_v = 0.1
    t = 10.0
    for _ in range(5):
        t += PERIOD
        task.step(t, task.setpoint.q.copy(), task.setpoint.qd.copy(), estimator)
    assert task.state == HOME
    estimator.sigma_v = 0.01
    for _ in range(5):
        t += PERIOD
        task.step(t, task.setpoint.q.copy(), task.setpoint.qd.copy(), estimator)
    assert task.state == DYNAMIC_GRASP, task.reason


@settings(
    max_examples=150, deadline=None, derandomize=True, suppress_health_check=list(HealthCheck)
)
@given(
    st.tuples(st.floats(0.45, 0.65), st.floats(0.0, 0.25), st.floats(0.4, 0.8)).map(np.array),
    st.tuples(st.floats(-0.08, 0.08), st.floats(-0.08, 0.08), st.floats(-1.2, -0.1)).map(np.array),
    st.floats(-5.0, 0.0),
)
def test_the_coarse_path_pass_refuses_only_what_the_fine_pass_refuses(position, velocity, az):
    """The coarse path pass refuses only what the fine pass refuses.

    Pass: for balls approaching the hand-up workspace (x 0.45-0.65, y 0-0.25, z 0.4-0.8 m; down at
    0.1-1.2 m/s, up to 8 cm/s sideways, 0-5 m/s^2 down; about 40 % of them startable), the start
    decision with the coarse 5-point pass first is the one the 20-point pass alone makes: started
    with the same controller, or refused (the coarse pass only saves work).
    """
    from geograsp_controller.grasp_start import GraspStart

    obj = KinematicState(position, velocity, np.array([0.0, 0.0, az]))
    decisions = []
    for coarse in (5, 0):
        task = _task_at_home()
        original = GraspStart.predicted_reach_problem
        try:
            GraspStart.predicted_reach_problem = (
                lambda self, *a, _c=coarse, _o=original, **k: _o(
                    self, *a, **{**k, "coarse_samples": _c}
                )
            )
            task._start_grasp(1.0, task.setpoint.q.copy(), task.setpoint.qd.copy(), obj, None)
        finally:
            GraspStart.predicted_reach_problem = original
        decisions.append((task.state, task.grasp.started_with if task.state != HOME else None))
    assert decisions[0] == decisions[1]


def test_the_setpoint_velocity_is_the_velocity_of_its_positions_on_a_fast_weaving_approach():
    """The setpoint velocity is the velocity of its positions on a fast weaving approach.

    Pass: a ball falling at 0.3 m/s onto z = 0.3 m while weaving 15 mm sideways at 4 Hz (the fast
    sinusoid family) needs joint accelerations beyond the limits. Through the grasp, the commanded
    joint velocity agrees with the motion of the commanded positions (central difference against
    the mean of two setpoints' velocities, within 0.05 rad/s): the servo's P and D terms never pull
    opposite ways. (Holding the velocity's change to the acceleration limit broke this by up to 2
    rad/s.) The first cycle is left out: the geometric map starts with the object's velocity
    mapped, not the hand's (zero).
    """
    task = _task(controller="geometric-cubic")
    estimator = _ScriptedEstimator()
    start, w, amplitude = np.array([0.55, 0.15, 0.75]), 2 * math.pi * 4.0, 0.015
    t = 0.0
    task.step(t, ARM.home.copy(), np.zeros(7), estimator)
    previous, checked, worst, cycles = None, 0, 0.0, 0
    while t < 1.6 and task.state in (HOME, JOINT_TRACKING, DYNAMIC_GRASP):
        t += PERIOD
        estimator.state = KinematicState(
            start + np.array([amplitude * math.sin(w * t), 0.0, -0.3 * t]),
            np.array([amplitude * w * math.cos(w * t), 0.0, -0.3]),
            np.array([-amplitude * w * w * math.sin(w * t), 0.0, 0.0]),
        )
        out = task.step(t, task.setpoint.q.copy(), task.setpoint.qd.copy(), estimator)
        grasping = task.state == DYNAMIC_GRASP and task.setpoint.jump_time == 0.0
        cycles = cycles + 1 if grasping else 0
        if (
            grasping and cycles > 2
        ):  # from the second grasp cycle: the start's velocity step is the map's
            difference = (out.q - previous.q) / PERIOD
            worst = max(worst, float(np.max(np.abs(difference - 0.5 * (out.qd + previous.qd)))))
            checked += 1
        previous = out if grasping else None
    assert checked > 200, task.transitions
    assert worst < 0.05, worst


def test_a_ball_falling_faster_than_the_cubic_can_follow_is_still_tried_within_the_limits():
    """A ball falling faster than the cubic can follow is still tried within the limits.

    Pass: a ball 20 cm above the grasp surface falling at 0.8 m/s: the cubic's predicted path needs
    more than the joint speed limits, so with cubic_speed_fraction = 1 the grasp is refused with
    that reason; with the default (1.5) it starts, and its setpoints stay within the velocity
    limits while they catch up over the next 100 ms of the fall.
    """

    def falling(t: float) -> KinematicState:
        return KinematicState(
            np.array([0.56, 0.14, 0.50 - 0.8 * t - 4.905 * t * t]),
            np.array([0.0, 0.0, -0.8 - 9.81 * t]),
            np.array([0.0, 0.0, -9.81]),
        )

    for fraction in (1.0, TaskConfig.cubic_speed_fraction):
        task = _task_at_home()
        task.config = dataclasses.replace(
            task.config, controller="geometric-cubic", cubic_speed_fraction=fraction
        )
        estimator = _ScriptedEstimator()
        estimator.state = falling(0.0)
        task.step(10.0, task.setpoint.q.copy(), task.setpoint.qd.copy(), estimator)
        if fraction == 1.0:
            assert (
                task.state == HOME
                and "speed limit" in task.reason
                and "(allowed: 1.00x)" in task.reason
            )
            continue
        assert task.state == DYNAMIC_GRASP
        for k in range(1, 26):
            estimator.state = falling(k * PERIOD)
            sp = task.setpoint
            out = task.step(10.0 + k * PERIOD, sp.q.copy(), sp.qd.copy(), estimator)
            assert out is not None and np.all(np.abs(out.qd) <= ARM.max_velocity + 1e-9)


def test_the_hand_faces_a_conveyor_before_the_ball_reaches_its_fingers():
    """The hand faces a conveyor before the ball reaches its fingers.

    Pass: a ball carried at 0.19 m/s along -y across the vertical plane y = 0.05 m (the conveyor
    family), grasped from the hand-up home pose. The desired hand rotation turns the hand axis onto
    the plane's normal by the time the ball is ``orientation_lead`` from the plane, and holds it
    from there to contact, for the last hand's length of the approach. With orientation_lead = 0
    (the thesis's blend, ending at contact) the axis is still 3 degrees or more off at that point.
    """
    surface = PlaneSurface(normal=np.array([0.0, 1.0, 0.0]), offset=0.05)
    normal = np.array([0.0, 1.0, 0.0])
    for lead in (TaskConfig.orientation_lead, 0.0):
        task = GraspTask(
            ARM,
            surface,
            TaskConfig(controller="geometric-cubic", orientation_lead=lead),
            period=PERIOD,
        )
        estimator = _ScriptedEstimator()
        t = 0.0
        estimator.state = KinematicState(np.array([0.556, 0.45, 0.33]), np.zeros(3), np.zeros(3))
        task.step(t, ARM.home.copy(), np.zeros(7), estimator)
        while task.state != HOME and t < 3.0:
            t += PERIOD
            task.step(t, task.setpoint.q.copy(), task.setpoint.qd.copy(), estimator)
        t_home, angles = t, []
        while t < t_home + 2.5 and task.state in (HOME, DYNAMIC_GRASP):
            t += PERIOD
            y = 0.45 - 0.19 * (t - t_home)
            estimator.state = KinematicState(
                np.array([0.556, y, 0.33]), np.array([0.0, -0.19, 0.0]), np.zeros(3)
            )
            task.step(t, task.setpoint.q.copy(), task.setpoint.qd.copy(), estimator)
            if task.state == DYNAMIC_GRASP and y - 0.05 <= TaskConfig.orientation_lead:
                axis = task._desired[:3, 2]
                angles.append(math.degrees(math.acos(min(1.0, float(axis @ normal)))))
        assert len(angles) > 50, task.transitions
        if lead > 0:
            assert max(angles) < 1e-6
        else:
            assert angles[0] >= 3.0


def test_task_states_and_results_are_the_status_message_constants():
    """Task states and results are the status message constants.

    Pass: every TaskState and TaskResult equals grasp_msgs/GraspStatus's STATE_<name> /
    RESULT_<name>, and the message has no state or result the enums lack.
    """
    from grasp_msgs.msg import GraspStatus

    from geograsp_controller.grasp_task import TaskResult, TaskState

    for state in TaskState:
        assert getattr(GraspStatus, f"STATE_{state.name}") == state
    for result in TaskResult:
        assert getattr(GraspStatus, f"RESULT_{result.name}") == result
    constants = {
        name
        for name in dir(GraspStatus)
        if name.startswith(("STATE_", "RESULT_")) and name.isupper()
    }
    assert constants == {f"STATE_{s.name}" for s in TaskState} | {
        f"RESULT_{r.name}" for r in TaskResult
    }


def test_every_catch_controller_plays_the_same_role():
    """Every catch controller plays the same role.

    Pass: the geometric controllers and the replanners all satisfy the CatchController protocol,
    and a started one gives a finite desired state through the same call.
    """
    from geograsp_controller.catch_controller import CatchController
    from geograsp_controller.geometric import GeometricController, KinematicState
    from geograsp_controller.replanning import Replanner, RuckigReplanner

    surface = PlaneSurface((0.0, 0.0, 1.0), 0.3)
    obj = KinematicState.of([0.5, 0.0, 0.6], [0.0, 0.0, -0.5], [0.0, 0.0, -1.0])
    hand = KinematicState.of([0.5, 0.1, 0.2])
    for controller in (
        GeometricController(surface, "cubic"),
        GeometricController(surface, "quintic"),
        Replanner(surface, "ca"),
        Replanner(surface, "cv"),
        RuckigReplanner(surface, 0.004),
    ):
        assert isinstance(controller, CatchController)
        controller.initialize(obj, hand)
        assert controller.desired(obj, 0.004).finite()


def test_a_runtime_parameter_change_reaches_the_setpoint_and_the_start_checks():
    """A runtime parameter change reaches the setpoint and the start checks.

    Pass: after the task's config is replaced (as the node does on ``ros2 param set``) with
    ``home_speed_fraction`` 0.05, the move home from a pose 0.5 rad off runs at most 5 % of each
    joint's speed limit, and the task's parts (setpoint, body, hand turn, start checks, carry,
    input health) all hold the new config.
    """
    task = _task()
    start = ARM.home + 0.5 * np.sign(0.5 * (ARM.lower + ARM.upper) - ARM.home)
    task.step(0.0, start, np.zeros(7), _ScriptedEstimator())
    task.config = dataclasses.replace(task.config, home_speed_fraction=0.05)
    peak = 0.0
    for k in range(1, 200):
        sp = task.setpoint
        out = task.step(k * PERIOD, sp.q.copy(), sp.qd.copy(), _ScriptedEstimator())
        peak = max(peak, float(np.max(np.abs(out.qd) / ARM.max_velocity)))
    assert 0.0 < peak <= 0.05 + 1e-9
    parts = (task.setpoint, task.body_frame, task.hand_turn, task.starter, task.carry, task.health)
    assert all(part.config is task.config for part in parts)
