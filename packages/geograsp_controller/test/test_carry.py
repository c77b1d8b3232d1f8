"""After the contact on its own: the fingers' close, and the carry's target, move and verdict."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from geograsp_controller.body_frame import BodyFrame
from geograsp_controller.carry import Carry, FingerClose, HandClosing
from geograsp_controller.geometric import KinematicState
from geograsp_controller.grasp_start import grasp_point_pose
from geograsp_controller.grasp_task import TaskConfig
from geograsp_controller.setpoint_shaping import JointSetpoint
from geograsp_core.arm_model import load_arm_model
from geograsp_core.kinematics import KinematicsError, ik_nearest

ARM = load_arm_model()
PERIOD = 0.004


class _Estimator:
    """The object where the test puts it; its newest sample (stamp, centre) likewise."""

    def __init__(self, position) -> None:
        self.position = np.asarray(position, dtype=float)
        self.newest_sample = None

    def state_at(self, now, smooth_velocity=False):
        return KinematicState(self.position, np.zeros(3), np.zeros(3)), None


def _carry(config: TaskConfig) -> tuple[Carry, JointSetpoint]:
    setpoint = JointSetpoint(ARM, config, PERIOD)
    setpoint.q = ARM.home.copy()
    return Carry(ARM, config, ARM.home), setpoint


def test_the_carry_lifts_straight_up_and_judges_by_a_sample_taken_there():
    """The carry lifts straight up, and judges by a sample taken there.

    Pass: from home the target is the grasp point 80 mm higher ("lifted 80 mm"); the
    move gets there and holds; the verdict waits for a sample taken since it arrived (at most
    ``lost_timeout``) and judges by it: held with the object 1 mm off, lost 60 mm off; without a
    lift the target is home.
    """
    config = TaskConfig(lift_height=0.08)
    for offset, held in ((0.001, True), (0.06, False)):
        carry, setpoint = _carry(config)
        start = grasp_point_pose(ARM, setpoint.q)[:3, 3]
        assert carry.begin(setpoint.q) == f"lifted {config.lift_height * 1e3:.0f} mm"
        lifted = start + [0.0, 0.0, config.lift_height]
        estimator = _Estimator(lifted + [offset, 0.0, 0.0])
        body_frame = BodyFrame(None, 1, None, config)
        now, verdict, arrived = 0.0, None, None
        while verdict is None and now < 3.0:
            now += PERIOD
            verdict = carry.step(now, setpoint, body_frame, estimator)
            at_target = np.allclose(grasp_point_pose(ARM, setpoint.q)[:3, 3], lifted, atol=1e-6)
            if at_target and arrived is None:
                arrived = now
            if arrived is not None and now >= arrived + 0.02 and estimator.newest_sample is None:
                estimator.newest_sample = (now, estimator.position)  # the first sample there
        assert verdict is not None and verdict.held == held, verdict
        assert now >= arrived + 0.02 - 1e-9  # it waited for the sample taken there
        assert f"{offset * 1e3:.1f} mm from the grasp point" in verdict.text
        assert ("the object was lost" in verdict.text) != held
    home = Carry(ARM, dataclasses.replace(config, lift_height=0.0), ARM.home)
    assert home.begin(ARM.home) == "home"


def test_an_object_that_sank_in_the_hand_is_lifted_the_lift_height_above_where_it_was_met():
    """An object that sank in the hand is lifted the lift height above where it was met.

    Pass: met at 0.45 m (its grasp point's estimate), then 44 mm lower in the closed hand (a 30 mm
    cube settling as the fingers close): the carry's target is the grasp point 124 mm higher
    ("lifted 80 mm (124 mm: it sank in the hand)"); an object 3 mm lower (the estimate's noise)
    gets the plain 80 mm.
    """
    config = TaskConfig(lift_height=0.08)
    for sunk, label, rise in (
        (0.044, "lifted 80 mm (124 mm: it sank in the hand)", 0.124),
        (0.003, "lifted 80 mm", 0.08),
    ):
        carry, setpoint = _carry(config)
        start = grasp_point_pose(ARM, setpoint.q)[:3, 3]
        carry.note_contact(0.45)
        assert carry.begin(setpoint.q, 0.45 - sunk) == label
        target = grasp_point_pose(ARM, carry._target[0])[:3, 3]
        assert target == pytest.approx(start + [0.0, 0.0, rise], abs=1e-6)


def test_a_lift_out_of_reach_straight_up_is_drawn_in_towards_the_base():
    """A lift out of reach straight up is drawn in towards the base.

    Pass: with the grasp point moved out from home, horizontally, to the first place where the
    pose 80 mm straight up has no IK solution, the carry's target is still 80 mm higher, drawn in
    towards the base's z axis ("lifted 80 mm, drawn in ..."), not home.
    """
    config = TaskConfig(lift_height=0.08)
    tool = np.linalg.inv(ARM.hand.grasp_point)
    start = grasp_point_pose(ARM, ARM.home)
    out = np.append(start[:2, 3] / np.linalg.norm(start[:2, 3]), 0.0)
    q = None
    for reach in np.arange(0.0, 0.8, 0.005):
        T = start.copy()
        T[:3, 3] += reach * out
        try:
            here = ik_nearest(T @ tool, ARM.home if q is None else q, ARM).q
        except KinematicsError:
            break
        up = T.copy()
        up[2, 3] += config.lift_height
        try:
            ik_nearest(up @ tool, here, ARM)
        except KinematicsError:
            q = here
            break
        q = here
    else:
        raise AssertionError("no edge of the reach found")
    edge = grasp_point_pose(ARM, q)
    carry = Carry(ARM, config, ARM.home)
    assert carry.begin(q).startswith("lifted 80 mm, drawn in")
    target = grasp_point_pose(ARM, carry._target[0])
    assert target[2, 3] == pytest.approx(edge[2, 3] + config.lift_height, abs=1e-6)
    assert np.linalg.norm(target[:2, 3]) < np.linalg.norm(edge[:2, 3]) - 0.04


def test_the_fingers_close_at_their_speed_or_at_once_and_the_hand_follows_then_brakes():
    """The fingers close at their speed, or at once, and the hand follows, then brakes.

    Pass: a close at 10 rad/s from t = 1 s commands 0.04 rad for the first 4 ms period, 0.24 rad 20
    ms later (at 10 rad/s), and the closed angle (at rest) from 120 ms on; a second close while one
    is under way changes nothing; a catch (infinite speed, ``caught``) commands the closed angle at
    once; open is 0 at once. The hand follows the object for ``closing_follow_time`` (50 ms) after
    the contact unless told not to (a bounce), and the carry may begin after ``closing_time``.
    """
    close_angle = ARM.hand.finger_close_angle
    fingers = FingerClose(close_angle, PERIOD)
    assert fingers.command(1.0) == (0.0, 0.0)
    fingers.close(1.0, 10.0)
    assert fingers.command(1.0) == (0.04, 10.0)
    fingers.close(1.01, math.inf)  # under way: no change
    angle, speed = fingers.command(1.02)
    assert math.isclose(angle, 0.24) and speed == 10.0
    assert fingers.command(1.0 + close_angle / 10.0) == (close_angle, 0.0)
    fingers.open()
    assert fingers.command(1.2) == (0.0, 0.0)
    assert not fingers.caught
    fingers.close(2.0, math.inf)
    assert fingers.command(2.0) == (close_angle, 0.0) and fingers.caught

    config = TaskConfig()
    closing = HandClosing(config)
    closing.begin(0.0, follow=True)
    assert closing.follows(config.closing_follow_time - 1e-6)
    assert not closing.follows(config.closing_follow_time)
    assert not closing.closed(config.closing_time - 1e-6) and closing.closed(config.closing_time)
    closing.begin(3.0, follow=False)
    assert not closing.follows(3.0)
