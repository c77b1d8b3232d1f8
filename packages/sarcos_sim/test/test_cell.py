"""The simulated cell without ROS: the servo tracks steps and sines, a dropped object falls."""

from __future__ import annotations

import math

import numpy as np
import pytest

from geograsp_core.arm_model import load_arm_model
from geograsp_core.object_motion import DropMotion, Polynomial2Motion, Turning, TurningMotion
from geograsp_core.rotations import angle_between, exp
from geograsp_core.scenario import ObjectSpec
from sarcos_sim import servo_kernels as servo
from sarcos_sim.cell import SarcosCell, ServoGains
from sarcos_sim.command_guard import CommandGuard, CommandRejected, JointSetpoint

ARM = load_arm_model()
FINGER_EFFORT = ARM.hand.finger_effort
BALL = ObjectSpec("ball", 0.0508, (0.08, 0.08, 0.08), 0.15, 0.1, 1.0, {})
AWAY = np.array([0.0, -0.6, 1.2])  # far from the arm


@pytest.fixture
def cell():
    c = SarcosCell(ARM, BALL, DropMotion(AWAY, 10.0))
    yield c
    c.close()


def test_servo_holds_home_against_gravity(cell):
    """Servo holds home against gravity.

    Pass: holding home for 1 s, every joint stays within 1e-4 rad (gravity compensation works).
    """
    for _ in range(1000):
        cell.step()
    assert np.max(np.abs(cell.arm_state().position - ARM.home)) < 1e-4


def test_servo_tracks_a_step_and_a_sine(cell):
    """Servo tracks a step and a sine.

    Pass (the servo performance the README documents): a 0.2 rad step on every joint is within
    0.025 rad after 0.3 s, 0.005 rad after 0.5 s and 1e-3 rad after 1 s; a 0.5 Hz, 0.2 rad sine
    with velocity feed-forward is tracked within 0.02 rad.
    """
    target = ARM.home + 0.2
    cell.set_setpoint(JointSetpoint(target, np.zeros(7), np.zeros(7)))
    errors = []
    for _ in range(1000):
        cell.step()
        errors.append(np.max(np.abs(cell.arm_state().position - target)))
    assert errors[299] < 0.025 and errors[499] < 0.005 and errors[999] < 1e-3
    w = 2 * math.pi * 0.5
    worst = 0.0
    for i in range(2000):
        t = i * 1e-3
        qd = target + 0.2 * math.sin(w * t)
        cell.set_setpoint(JointSetpoint(qd, np.full(7, 0.2 * w * math.cos(w * t)), np.zeros(7)))
        cell.step()
        if i > 300:
            worst = max(worst, np.max(np.abs(cell.arm_state().position - qd)))
    assert worst < 0.02


def test_servo_tracks_a_fast_sine_with_full_feed_forward(cell):
    """Servo tracks a fast sine with full feed forward.

    Pass: every joint at once on a 2 Hz, 0.15 rad sine (1.9 rad/s, 24 rad/s^2 peaks), its setpoint
    carrying velocity and acceleration, is tracked within 2 mrad after the first 0.5 s. The joints'
    viscous friction is fed forward too: without it the wrist's soft servo (kp 60 N m/rad) lagged
    13 mrad.
    """
    w, amplitude, worst = 2 * math.pi * 2.0, 0.15, 0.0
    for i in range(2000):
        t = i * 1e-3
        cell.set_setpoint(
            JointSetpoint(
                ARM.home + amplitude * math.sin(w * t),
                np.full(7, amplitude * w * math.cos(w * t)),
                np.full(7, -amplitude * w * w * math.sin(w * t)),
            )
        )
        cell.step()
        if i >= 500:
            worst = max(
                worst,
                float(
                    np.max(
                        np.abs(
                            cell.arm_state().position
                            - ARM.home
                            - amplitude * math.sin(w * (t + 1e-3))
                        )
                    )
                ),
            )
    assert worst < 2e-3


def test_dropped_object_falls_when_the_hand_does_not_close():
    """Dropped object falls when the hand does not close.

    Pass: a ball released at 1.2 m falls freely (z after 0.3 s matches g t^2 / 2 to 1 cm) and
    leaves its script.
    """
    c = SarcosCell(ARM, BALL, DropMotion(AWAY, 0.1))
    try:
        for _ in range(400):
            c.step()
        truth = c.object_truth()
        assert not truth.scripted
        assert truth.position[2] == pytest.approx(AWAY[2] - 0.5 * 9.81 * 0.3**2, abs=0.01)
        assert truth.velocity[2] == pytest.approx(-9.81 * 0.3, abs=0.05)
    finally:
        c.close()


def test_a_scripted_object_turns_as_its_script_says():
    """A scripted object turns as its script says.

    Pass: a bar (a cylinder) on a conveyor, spinning at 2 rad/s about a tilted axis for 0.2 s from
    a 30 deg start rotation, has PyBullet's orientation of the script at every 50th step within
    1e-5 rad (after a step, as its position, the script one physics step on), and then holds its
    last rotation.
    """
    bar = ObjectSpec("cylinder", 0.02, (0.04, 0.04, 0.3), 0.3, 0.2, 1.0, {})
    axis = np.array([0.2, 0.3, 0.93]) / np.linalg.norm([0.2, 0.3, 0.93])
    turning = Turning(exp(np.radians([30.0, 0.0, 0.0])), 2.0 * axis, 0.0, 0.2)
    motion = TurningMotion(Polynomial2Motion(AWAY, np.array([0.1, 0, 0]), np.zeros(3)), turning)
    c = SarcosCell(ARM, bar, motion)
    try:
        for k in range(1, 301):
            c.step()
            if k % 50 == 0:
                q = c.object_truth().orientation
                R = np.array(c._p.getMatrixFromQuaternion(q.tolist())).reshape(3, 3)
                assert angle_between(R, motion.state(c.time + c.dt).rotation) < 1e-5, k
        expected = exp(2.0 * axis * 0.2) @ turning.rotation0
        assert angle_between(R, expected) < 1e-5
    finally:
        c.close()


def test_a_scripted_objects_true_velocity_is_its_scripts():
    """A scripted object's true velocity is its script's, not the integrator's.

    Pass: a ball carried at 0.1 m/s and accelerating at 0.5 m/s^2 (base x, z) reports, after every
    step, the script's velocity one physics step on (as its position) within 1e-9 m/s: the step's
    integrator adds gravity's g dt (9.8 mm/s down) to the velocity it was given, which the carrier
    never lets the object have.
    """
    motion = Polynomial2Motion(AWAY, np.array([0.1, 0.0, 0.0]), np.array([0.5, 0.0, 0.5]))
    c = SarcosCell(ARM, BALL, motion)
    try:
        for _ in range(200):
            c.step()
            truth = c.object_truth()
            assert truth.scripted
            expected = motion.state(c.time + c.dt)
            np.testing.assert_allclose(truth.velocity, expected.velocity, atol=1e-9)
            np.testing.assert_allclose(truth.position, expected.position, atol=2e-5)
    finally:
        c.close()


@pytest.mark.parametrize(
    "change, reason",
    [
        (lambda q: q.__setitem__(1, math.nan) or q, "NaN"),
        (lambda q: q.__setitem__(0, ARM.upper[0] + 0.01) or q, "outside"),
        (lambda q: q.__setitem__(3, q[3] + 0.5) or q, "jumps"),
    ],
)
def test_guard_rejects_unsafe_commands(change, reason):
    guard = CommandGuard(ARM, jump_period=0.1, jump_tolerance=0.05)
    q = change(ARM.home.copy())
    with pytest.raises(CommandRejected, match=reason):
        guard.check(list(ARM.joint_names), q, [], [], ARM.home)


def test_guard_rejects_wrong_names_fast_velocities_and_hard_accelerations():
    guard = CommandGuard(ARM, jump_period=0.1)
    with pytest.raises(CommandRejected, match="joint names"):
        guard.check(["a"] * 7, ARM.home, [], [], ARM.home)
    with pytest.raises(CommandRejected, match="velocity"):
        guard.check(list(ARM.joint_names), ARM.home, list(ARM.max_velocity * 1.5), [], ARM.home)
    with pytest.raises(
        CommandRejected, match="sarcos_joint_1 acceleration 1e\\+06|acceleration 1000000"
    ):
        guard.check(list(ARM.joint_names), ARM.home, [], [1e6] + [0.0] * 6, ARM.home)
    names = list(reversed(ARM.joint_names))
    setpoint = guard.check(names, list(reversed(ARM.home)), [], [], ARM.home)
    assert np.allclose(setpoint.position, ARM.home)  # reordered by name


def test_hand_forces_beyond_the_finger_rating_are_refused():
    """Hand forces beyond the finger rating are refused.

    Pass: a hand command's grip force is taken within (0, 5 N] (0: the default), and refused with
    the allowed range when negative, beyond the fingers' rating or not finite (a 10^300 N close
    threw the arm off its joints in the message fuzzing test).
    """
    assert CommandGuard.check_hand_force(0.0, FINGER_EFFORT) is None
    assert CommandGuard.check_hand_force(3.0, FINGER_EFFORT) == 3.0
    for bad in (-1.0, 5.5, 1e300, math.inf, math.nan):
        with pytest.raises(CommandRejected, match=r"outside \[0, 5\]"):
            CommandGuard.check_hand_force(bad, FINGER_EFFORT)


def test_the_carrier_lets_go_when_the_fingers_take_the_object_and_the_touch_is_reported():
    """The carrier lets go when the fingers take the object, and the touch is reported.

    Pass: with the hand closed but nothing near it, a scripted ball far away stays on its script
    (no touch). A cube held at the grasp point by its script, corner-on along the hand's axis (its
    three-fold axis), is let go as the closing fingers reach it: the touch report gives the hand
    against the cube's grasp frame (0.5 mm, 0.5 deg; the cube is still), and the hand holds it.
    """
    from geograsp_core.kinematics import fk

    far = SarcosCell(ARM, BALL, DropMotion(AWAY, 10.0))
    try:
        far.set_hand(True)
        for _ in range(300):
            far.step()
        assert far.scripted and far.touch is None
    finally:
        far.close()
    diagonal = np.array([1.0, 1.0, 1.0]) / math.sqrt(3.0)
    x = np.cross([0.0, 0.0, 1.0], diagonal)
    x /= np.linalg.norm(x)
    G = np.eye(4)
    G[:3, :3] = np.column_stack([x, np.cross(diagonal, x), diagonal])
    box = ObjectSpec(
        "box", 0.03, (0.07, 0.07, 0.07), 0.15, 0.1, 1.0, {}, ((0.02, 0.0, 0.035),), G, 3
    )
    hand = fk(ARM.home, ARM) @ ARM.hand.grasp_point
    R = hand[:3, :3] @ G[:3, :3].T  # the cube's rotation that puts its grasp frame on the hand
    held = TurningMotion(DropMotion(hand[:3, 3], 100.0), Turning(R, np.zeros(3)))
    c = SarcosCell(ARM, box, held)
    try:
        c.set_hand(True)
        for _ in range(1500):
            c.step()
        assert c.touch is not None and not c.scripted
        assert c.touch.position_error < 5e-4
        assert math.degrees(c.touch.orientation_error) < 0.5
        assert c.object_in_hand()
    finally:
        c.close()


def test_the_fingers_close_at_most_at_their_rated_speed(cell):
    """The fingers close at most at their rated speed.

    Pass: closing an empty hand, no finger ever turns faster than the hand's finger_max_velocity
    (plus 5 % for the motor's overshoot), it comes within 5 % of that speed on the way (the limit,
    not the force, bounds it), and every finger reaches its closed angle within the time the
    rated speed allows plus 0.1 s.
    """
    hand = ARM.hand
    cell.set_hand(True)
    peak = 0.0
    steps = int((hand.finger_close_angle / hand.finger_max_velocity + 0.1) / cell.dt)
    for _ in range(steps):
        cell.step()
        peak = max(peak, float(np.max(np.abs(cell.arm_state().finger_velocity))))
    assert 0.95 * hand.finger_max_velocity < peak <= 1.05 * hand.finger_max_velocity
    assert np.all(np.abs(cell.arm_state().finger_position - hand.finger_close_angle) < 0.02)


def test_a_joint_catching_up_near_its_speed_limit_stays_within_it():
    """A joint catching up near its speed limit stays within it.

    Pass: each joint in turn, with a setpoint that runs it at 94 % of its speed limit (the
    controller's velocity margin; accelerating to it in 0.1 s, the acceleration fed forward)
    from 0.1 rad ahead of the arm: the servo catches the lag up without its measured speed
    reaching the limit (a plain PD asked kp / kd times the lag on top of the setpoint's speed,
    and the feed-forward pushed on: 1.03-1.26 times the limit; a velocity loop held at the limit
    itself still reached 1.007). The lag is caught up at the servo's guard speed, 95 % of the
    limit: a speed limit costs tracking, not safety.
    """
    limit = ARM.max_velocity
    for j in range(7):
        cell = SarcosCell(ARM, BALL, DropMotion(AWAY, 10.0))
        try:
            direction = np.zeros(7)
            direction[j] = 1.0 if ARM.home[j] < 0.5 * (ARM.lower[j] + ARM.upper[j]) else -1.0
            start = ARM.home + 0.1 * direction
            peak = 0.0
            for k in range(300):
                t = k * 1e-3
                travel = 0.94 * limit * (0.5 * t * t / 0.1 if t < 0.1 else t - 0.05)
                speed = 0.94 * limit * min(t / 0.1, 1.0)
                acceleration = 0.94 * limit / 0.1 if t < 0.1 else np.zeros(7)
                cell.set_setpoint(
                    JointSetpoint(
                        start + direction * travel, direction * speed, direction * acceleration
                    )
                )
                cell.step()
                peak = max(peak, abs(cell.arm_state().velocity[j]) / limit[j])
            assert peak < 1.0, (j, peak)
        finally:
            cell.close()


def test_a_joint_carried_past_its_guard_speed_is_braked_and_past_its_limit_only_brakes():
    """A joint carried past its guard speed is braked, and past its limit it only brakes.

    Pass: on the servo's torque law, with a setpoint that runs every joint at 94 % of its limit,
    a joint that the others' motion carries faster loses torque at least twice as steeply per
    rad/s between 97 and 99 % of its limit (past the 95 % guard) as between 94 and 95 % (the
    velocity loop alone); at 101 % its torque is below gravity's, on the side that slows it,
    and in proportion to the excess: well inside the torque limit (a brake at the torque limit
    jolted the other joints by up to 0.1 of their limits in 1 ms). Both directions of motion.
    """
    limit, gains = ARM.max_velocity, ServoGains()
    gravity = np.full(7, 1.0)
    zeros = np.zeros(7)
    for sign in (1.0, -1.0):
        qd_des = sign * 0.94 * limit

        def torque(ratio):
            out = np.empty(7)
            qd = sign * ratio * limit
            servo.torques(
                *(zeros, qd, zeros, qd_des, gravity, gains.kp, gains.kd, zeros, zeros, zeros),
                *(False, limit, ARM.max_effort, out),
            )
            return out

        loop_slope = sign * (torque(0.94) - torque(0.95)) / (0.01 * limit)
        guard_slope = sign * (torque(0.97) - torque(0.99)) / (0.02 * limit)
        assert np.all(guard_slope >= 2.0 * loop_slope) and np.all(loop_slope > 0.0)
        beyond = sign * (torque(1.01) - gravity)
        assert np.all(beyond < 0.0) and np.all(np.abs(beyond) < 0.5 * ARM.max_effort)
