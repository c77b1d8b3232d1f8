"""The task's accounting on its own: the contact report and the overrun window."""

from __future__ import annotations

import math

import numpy as np

from geograsp_controller.body_frame import BodyFrame, BodyState
from geograsp_controller.geometric import KinematicState
from geograsp_controller.grasp_task import TaskConfig
from geograsp_controller.orientation import OrientationState
from geograsp_controller.task_accounting import InputHealth, OverrunWindow, contact_report
from geograsp_core import rotations


def test_a_short_stall_is_counted_and_sustained_overruns_end_the_window():
    """A short stall is counted; sustained overruns are reported once the window is full.

    Pass: a 1 s window at 4 ms (250 cycles) with at most half allowed to overrun: a stall of 20
    overruns in a row is counted but not reported, nor once the window has filled; overrunning from
    then on, it is reported on the cycle that makes 126 of the last 250 (the stall's 20 slide out
    first), not before.
    """
    window = OverrunWindow(1.0, 0.004)
    assert not any(window.count(True, 0.5) for _ in range(20))
    assert window.overruns == 20 and window.cycles == 20
    assert not any(window.count(False, 0.5) for _ in range(230))
    assert window.cycles == 250 and window.overruns == 20
    reported = [window.count(True, 0.5) for _ in range(130)]
    assert reported.index(True) == 125  # the 126th: 20 slid out, 106 new, 126 of 250
    assert window.cycles == 250


def test_the_contact_report_compares_the_hand_with_the_object_and_its_frame():
    """The contact report compares the hand with the object, and with its grasp frame.

    Pass: a hand 3 mm and 40 mm/s off a ball reports those, no orientation error; off a body whose
    grasp frame is turned 2 deg and spins 0.1 rad/s faster, it also reports 2 deg and 0.1 rad/s.
    """
    ball = KinematicState(np.array([0.5, 0.1, 0.4]), np.array([0.0, 0.0, -0.5]), np.zeros(3))
    hand = np.eye(4)
    hand[:3, 3] = ball.position + [0.003, 0.0, 0.0]
    twist = np.concatenate((ball.velocity + [0.0, 0.04, 0.0], [0.0, 0.0, 1.0]))
    report = contact_report(0.8, hand, twist, BodyState(ball, ball), 0.2)
    assert math.isclose(report.position_error, 0.003) and math.isclose(report.velocity_error, 0.04)
    assert report.time == 0.8 and report.acceleration_error == 0.2
    assert math.isnan(report.orientation_error) and math.isnan(report.angular_velocity_error)
    turned = rotations.exp(np.array([0.0, 0.0, math.radians(2.0)]))
    frame = OrientationState(turned, np.array([0.0, 0.0, 1.1]), np.zeros(3))
    report = contact_report(0.8, hand, twist, BodyState(ball, ball, frame), 0.2)
    assert math.isclose(math.degrees(report.orientation_error), 2.0)
    assert math.isclose(report.angular_velocity_error, 0.1)


class _Estimator:
    """Stands in for the estimator: a sample age, a restart count and whether it converged."""

    initialized = True
    config = type("Config", (), {"reinit_after_rejections": 10})()

    def __init__(self) -> None:
        self.age, self.reinitialized, self.converged = 0.0, 0, True

    def time_since_measurement(self, now: float) -> float:
        return self.age

    def ready(self) -> bool:
        return self.converged


def test_the_inputs_are_fresh_until_the_samples_stop_or_the_object_jumps_mid_approach():
    """The inputs are fresh until the samples stop, or the object jumps mid-approach.

    Pass: fresh cycles count up a streak; a sample older than ``lost_timeout`` is not fresh
    (named, in ms) and resets the streak; an estimate that restarts while approaching is not
    fresh until it has converged again ("jumped"), but one that restarts while not approaching
    (the hand stopping the object after the close) is taken as it is; a known-dead tracker's
    reason is passed on.
    """
    config = TaskConfig()
    health = InputHealth(config, BodyFrame(None, 1, None, config))
    estimator = _Estimator()
    for _ in range(3):
        assert health.check(0.0, estimator, None, False, True)[0]
    assert health.valid_streak == 3
    estimator.age = config.lost_timeout + 0.01
    fresh, reason = health.check(0.0, estimator, None, False, True)
    assert not fresh and f"{config.lost_timeout * 1e3:.0f} ms" in reason
    assert health.valid_streak == 0
    estimator.age, estimator.reinitialized, estimator.converged = 0.0, 1, False
    fresh, reason = health.check(0.0, estimator, None, False, True)
    assert not fresh and "jumped" in reason
    estimator.converged = True
    assert health.check(0.0, estimator, None, False, True)[0]
    estimator.reinitialized, estimator.converged = 2, False
    assert health.check(0.0, estimator, None, True, False)[0]
    dead = "the bridge died"
    assert health.check(0.0, estimator, dead, False, True) == (False, dead)
