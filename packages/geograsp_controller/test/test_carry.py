"""The carry on its own: its target, its move and its verdict, without a task."""

from __future__ import annotations

import dataclasses

import numpy as np

from geograsp_controller.body_frame import BodyFrame
from geograsp_controller.carry import Carry
from geograsp_controller.geometric import KinematicState
from geograsp_controller.grasp_start import grasp_point_pose
from geograsp_controller.grasp_task import TaskConfig
from geograsp_controller.setpoint_shaping import JointSetpoint
from geograsp_core.arm_model import load_arm_model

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
