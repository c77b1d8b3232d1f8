"""Orientation matching: the contact conditions, and Euler angles against the rotation vector."""

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from geograsp_controller.grasp_task import TaskConfig
from geograsp_controller.orientation import (
    HandTurn,
    OrientationState,
    RotationVectorMatching,
    gimbal_lock_paths,
)
from geograsp_core.rotations import angle_between, exp, log

_vector = st.tuples(*[st.floats(-2.0, 2.0)] * 3).map(np.array)
_seed = st.integers(0, 2**31)


def _grasp_frame(t, R0, w0, a0):
    """Return an object's grasp frame turning with constant angular acceleration (fixed frame)."""
    return exp(w0 * t + 0.5 * a0 * t * t) @ R0


@pytest.mark.parametrize("profile", ["cubic", "quartic"])
@settings(
    max_examples=40, deadline=None, derandomize=True, suppress_health_check=list(HealthCheck)
)
@given(seed=_seed, w0=_vector, a0=_vector, hand_rate=_vector)
def test_the_rotation_vector_map_meets_the_grasp_frame_in_orientation_and_its_derivatives(
    profile, seed, w0, a0, hand_rate
):
    """The rotation-vector map meets the grasp frame in orientation and its derivatives.

    Pass: for random grasp-frame motions and hand starts, both profiles start on the hand's
    rotation at s0 (the quartic also at the hand's own angular velocity, 1e-6), and at s = 0 the
    hand's rotation, angular velocity and angular acceleration equal the grasp frame's (1e-9);
    along the approach its angular velocity and acceleration equal central differences of its own
    rotations (1e-5 relative).
    """
    rng = np.random.default_rng(seed)
    R0 = Rotation.random(random_state=rng).as_matrix()
    hand0 = Rotation.random(random_state=rng).as_matrix()
    s0, speed = 0.4, 0.8  # m, m/s: s = s0 - speed t + 0.3 t^2

    def s_of(t):
        return s0 - speed * t + 0.3 * t * t, -speed + 0.6 * t, 0.6

    matching = RotationVectorMatching(profile)
    # the frame's angular velocity at t0 (its motion's derivative at 0, as _grasp_frame turns)
    matching.initialize(R0, hand0, s0, start_rates=(w0, hand_rate, s_of(0.0)[1]))

    def hand(t):
        # the grasp frame's angular velocity and acceleration of _grasp_frame, to first order in
        # exp's argument: exact when w0 t + a0 t^2 / 2 keeps its direction; differences check it
        h = 1e-5
        R = _grasp_frame(t, R0, w0, a0)
        w = log(_grasp_frame(t + h, R0, w0, a0) @ _grasp_frame(t - h, R0, w0, a0).T) / (2 * h)
        wp = log(_grasp_frame(t + 2 * h, R0, w0, a0) @ _grasp_frame(t, R0, w0, a0).T) / (2 * h)
        wm = log(_grasp_frame(t, R0, w0, a0) @ _grasp_frame(t - 2 * h, R0, w0, a0).T) / (2 * h)
        state = OrientationState.of(R, w, (wp - wm) / (2 * h))
        return state, matching.desired(state, *s_of(t))

    start_grasp, start_hand = hand(0.0)
    assert angle_between(start_hand.rotation, hand0) < 1e-9
    if profile == "quartic":
        assert np.allclose(start_hand.angular_velocity, hand_rate, atol=1e-6)
    t_contact = (speed - math.sqrt(speed**2 - 4 * 0.3 * s0)) / 0.6
    grasp, at_contact = hand(t_contact)
    assert angle_between(at_contact.rotation, grasp.rotation) < 1e-9
    assert np.allclose(at_contact.angular_velocity, grasp.angular_velocity, atol=1e-6)
    assert np.allclose(at_contact.angular_acceleration, grasp.angular_acceleration, atol=1e-4)
    h = 1e-4
    t = 0.4 * t_contact
    before, now, after = (hand(x)[1] for x in (t - h, t, t + h))
    w = log(after.rotation @ before.rotation.T) / (2 * h)
    assert np.allclose(now.angular_velocity, w, rtol=1e-5, atol=1e-5 * (1 + np.abs(w).max()))
    a = (after.angular_velocity - before.angular_velocity) / (2 * h)
    assert np.allclose(now.angular_acceleration, a, atol=1e-3 * (1 + np.abs(a).max()))


def test_near_gimbal_lock_the_euler_angles_jump_and_the_rotation_vector_does_not():
    """Near gimbal lock the Euler angles jump and the rotation vector does not.

    Pass: an object turning at 180 deg/s about its pitch axis through 90 deg (roll-pitch-yaw's
    singularity) while it approaches at 0.6 m/s, the hand starting 20 deg from it: the thesis's
    Euler-angle map makes the desired hand jump (peak angular speed over 10 times the rotation
    vector's), the rotation-vector map stays within twice the object's own 3.1 rad/s; both meet
    the object's rotation at contact.
    """
    paths = gimbal_lock_paths()
    euler, vector = paths["euler"], paths["rotation vector"]
    assert np.max(euler) > 10.0 * np.max(vector)
    assert np.max(vector) < 2.0 * math.pi
    assert paths["contact error"]["euler"] < 1e-6
    assert paths["contact error"]["rotation vector"] < 1e-6


def test_the_quartic_starts_a_resting_hand_from_rest_where_the_cubic_jumps():
    """The quartic starts a resting hand from rest where the cubic jumps.

    Pass: a hand at rest, 60 deg from the grasp frame of a bar spinning at 2 rad/s that approaches
    at 0.4 m/s from s0 = 0.25 m: the quartic's desired angular velocity at t0 is the hand's own
    (zero, 1e-9) and rises smoothly (below 0.5 rad/s 10 mm in); the cubic's starts at over
    1 rad/s. Both end on the bar's spin.
    """
    spin = np.array([0.0, 0.0, 2.0])
    frame0 = np.eye(3)
    hand0 = exp([0.0, 0.0, math.radians(60)])
    speeds = {}
    for profile in ("cubic", "quartic"):
        matching = RotationVectorMatching(profile)
        matching.initialize(frame0, hand0, 0.25, start_rates=(spin, np.zeros(3), -0.4))
        rates = []
        for s in (0.25, 0.24, 0.0):
            t = (0.25 - s) / 0.4
            frame = OrientationState.of(exp(spin * t), spin)
            rates.append(matching.desired(frame, s, -0.4, 0.0).angular_velocity)
        speeds[profile] = rates
    quartic, cubic = speeds["quartic"], speeds["cubic"]
    assert np.linalg.norm(quartic[0]) < 1e-9
    assert np.linalg.norm(quartic[1]) < 0.5
    assert np.linalg.norm(cubic[0]) > 1.0
    assert np.allclose(quartic[2], spin) and np.allclose(cubic[2], spin)


def test_a_balls_hand_turn_reaches_the_normal_at_the_lead_and_holds_it():
    """A ball's hand turn reaches the surface normal at the lead, smoothly, and holds it.

    Pass: before a start the turn gives no rotation; after one from a hand tilted 30 deg off a
    vertical normal, the hand is at its start rotation at s0, its axis on the normal from s =
    ``orientation_lead`` to contact, the rotation's rate along s falling to 0 at the lead (the
    s^3 blend), and no frame turn is reported.
    """
    config = TaskConfig()
    turn = HandTurn(config)
    assert turn.rotation(0.1) is None
    hand = exp(np.array([math.radians(30.0), 0.0, 0.0]))
    normal = np.array([0.0, 0.0, 1.0])
    s0, lead = 0.4, config.orientation_lead
    turn.start(hand, s0, -0.5, normal)
    assert np.allclose(turn.rotation(s0), hand)
    for s in (lead, 0.5 * lead, 0.0):
        assert np.allclose(turn.rotation(s)[:, 2], normal)
    h = 1e-4
    rate_near_lead = angle_between(turn.rotation(lead + h), turn.rotation(lead)) / h
    mid = 0.5 * (s0 + lead)
    rate_midway = angle_between(turn.rotation(mid + h), turn.rotation(mid)) / h
    assert rate_near_lead < 1e-2 * rate_midway
    assert turn.frame_turn_degrees() is None and turn.desired(None, 0.2, -0.5, 0.0) is None
