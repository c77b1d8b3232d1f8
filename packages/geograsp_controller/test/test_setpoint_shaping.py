"""The joint setpoint's shaping on its own: limits, catch-up, reach and braking, without a task."""

from __future__ import annotations

import numpy as np

from geograsp_controller.grasp_task import TaskConfig
from geograsp_controller.setpoint_shaping import REACH_EDGE_MARGIN, JointSetpoint
from geograsp_core.arm_model import load_arm_model
from geograsp_core.kinematics import fk

ARM = load_arm_model()
PERIOD = 0.002


def _setpoint(**config) -> JointSetpoint:
    setpoint = JointSetpoint(ARM, TaskConfig(**config), PERIOD)
    setpoint.q = ARM.home.copy()
    return setpoint


def test_a_far_pose_is_approached_at_the_velocity_limits_and_then_given_up():
    """A far pose is approached at the velocity limits, and then given up.

    Pass: a grasp-point pose 10 cm from the hand is approached one period at the velocity limits
    at a time (no joint moves more than v_max * margin * dt per cycle, none faster), and after
    ``max_catch_up`` of that the track is refused, naming the joint still away; a pose beyond the
    reach is pulled back to its edge, less the margin.
    """
    setpoint = _setpoint(max_catch_up=0.01)
    T = fk(ARM.home, model=ARM) @ ARM.hand.grasp_point
    T[:3, 3] += [0.0, 0.1, 0.0]
    limit = ARM.max_velocity * setpoint.config.velocity_margin
    results = []
    for _ in range(8):
        before = setpoint.q.copy()
        results.append(setpoint.track(T, np.zeros(3), np.zeros(3)))
        if results[-1]:
            assert np.all(np.abs(setpoint.q - before) <= limit * PERIOD + 1e-12)
            assert np.all(np.abs(setpoint.qd) <= limit + 1e-12)
    assert results[:5] == [True] * 5 and not results[-1]
    assert "stays out of reach" in setpoint.reason and "rad away after" in setpoint.reason
    far = np.eye(4)
    far[:3, 3] = [3.0, 0.0, ARM.d[0]]
    pulled, saturated = setpoint.within_reach(far)
    reach = ARM.upper_arm_length + ARM.forearm_length - REACH_EDGE_MARGIN
    assert saturated and np.isclose(np.linalg.norm(pulled[:3, 3] - [0.0, 0.0, ARM.d[0]]), reach)


def _brake_to_rest(setpoint: JointSetpoint, steps: int = 2000) -> np.ndarray:
    """Brake until at rest; return each step's velocity change (rad/s), one row per step."""
    changes = []
    for _ in range(steps):
        before = setpoint.qd.copy()
        setpoint.brake()
        changes.append(np.abs(setpoint.qd - before))
        assert np.all(setpoint.q <= ARM.upper) and np.all(setpoint.q >= ARM.lower)
    assert np.allclose(setpoint.qd, 0.0)
    return np.array(changes)


def test_braking_stays_within_the_acceleration_and_joint_limits_and_stops():
    """Braking stays within the acceleration and joint limits, and stops.

    Pass: from every joint at its speed limit, each brake step changes the velocity by at most
    a_max * dt / 2 where the joint has room to stop so; 0.1 rad from its upper limit, where half
    the acceleration would run it into the limit, by at most a_max * dt, and it stops at or
    before the limit instead of being cut off there; always within the joint limits, ending at
    rest.
    """
    setpoint = _setpoint()
    setpoint.q = 0.5 * (ARM.lower + ARM.upper)
    setpoint.qd = ARM.max_velocity.copy()
    room = np.minimum(ARM.upper - setpoint.q, setpoint.q - ARM.lower)
    assert np.all(room > ARM.max_velocity**2 / ARM.max_acceleration)  # room to stop gently
    assert np.all(_brake_to_rest(setpoint) <= ARM.max_acceleration * 0.5 * PERIOD + 1e-12)
    setpoint.q = ARM.upper - 0.1
    setpoint.qd = ARM.max_velocity.copy()
    assert np.all(_brake_to_rest(setpoint) <= ARM.max_acceleration * PERIOD + 1e-12)


def test_a_joint_space_move_accelerates_within_its_limits_from_rest_and_from_motion():
    """A joint-space move changes velocity within its limits, from rest and from motion.

    Pass: a move home from the middle of the joint ranges, once from rest and once from a setpoint
    moving at its speed limits away from home (a carry that starts mid-grasp), changes each
    joint's velocity by at most ``home_acceleration_fraction`` of its acceleration limit times the
    period per cycle (no jump at the start, none on arrival), keeps within the joint limits, runs
    at most ``home_speed_fraction`` of the speed limits once it has slowed to them, and arrives at
    rest at home, saying so; a moved ``home_speed_fraction`` takes effect.
    """
    config = TaskConfig()
    accel = ARM.max_acceleration * config.home_acceleration_fraction
    speed = ARM.max_velocity * config.home_speed_fraction
    middle = 0.5 * (ARM.lower + ARM.upper)
    for start_velocity in (np.zeros(7), np.sign(middle - ARM.home) * ARM.max_velocity):
        setpoint = _setpoint()
        setpoint.q, setpoint.qd = middle.copy(), start_velocity.copy()
        peak_after_slowing, slowed, arrived = 0.0, False, False
        for _ in range(5000):
            before = setpoint.qd.copy()
            arrived = setpoint.move_towards(ARM.home)
            assert np.all(np.abs(setpoint.qd - before) <= accel * PERIOD * (1 + 1e-6) + 1e-9)
            assert np.all(setpoint.q <= ARM.upper) and np.all(setpoint.q >= ARM.lower)
            slowed = slowed or bool(np.all(np.abs(setpoint.qd) <= speed + 1e-9))
            if slowed:
                peak_after_slowing = max(peak_after_slowing, np.max(np.abs(setpoint.qd) / speed))
            if arrived:
                break
        assert arrived and np.array_equal(setpoint.q, ARM.home)
        assert not np.any(setpoint.qd) and peak_after_slowing <= 1.0 + 1e-6
        assert setpoint.move_towards(ARM.home)  # at rest there: it holds
    slow = _setpoint(home_speed_fraction=0.1)
    slow.q = middle.copy()
    for _ in range(400):
        slow.move_towards(ARM.home)
    assert np.max(np.abs(slow.qd) / ARM.max_velocity) <= 0.1 + 1e-6


def test_a_joint_heading_for_its_limit_slows_so_that_a_brake_stops_inside_it():
    """A joint heading for its limit slows so that a brake from any cycle stops inside it.

    Pass: a pose whose IK solution puts the base joint 1 mrad inside its upper limit, 0.1 rad
    away, the pose's velocity turning the arm about the base towards that limit at 2 rad/s: each
    cycle the base joint runs no faster than it can stop in the room left (sqrt(2 a_max room));
    a brake taken from any of those cycles stops it inside its limit without ever changing its
    velocity by more than a_max * dt in one step.
    """
    import copy

    setpoint = _setpoint()
    q_target = ARM.home.copy()
    q_target[0] = ARM.upper[0] - 1e-3
    setpoint.q = q_target.copy()
    setpoint.q[0] -= 0.1
    T = fk(q_target, model=ARM) @ ARM.hand.grasp_point
    towards_limit = np.cross([0.0, 0.0, 2.0], T[:3, 3])  # m/s: the base joint turning at 2 rad/s
    a_max = ARM.max_acceleration[0] * setpoint.config.acceleration_margin
    moved = 0
    for _ in range(150):
        before = setpoint.q[0]
        assert setpoint.track(T, towards_limit, np.zeros(3))
        moved += setpoint.q[0] > before
        room = ARM.upper[0] - before
        assert abs(setpoint.qd[0]) <= np.sqrt(2.0 * a_max * room) + 1e-9
        stopping = copy.deepcopy(setpoint)
        for _ in range(200):
            previous = stopping.qd[0]
            stopping.brake()
            assert abs(stopping.qd[0] - previous) <= ARM.max_acceleration[0] * PERIOD + 1e-9
        assert stopping.qd[0] == 0.0 and stopping.q[0] <= ARM.upper[0]
    assert moved > 10 and setpoint.q[0] > ARM.upper[0] - 0.01
