"""The start checks on their own: a hand path's reach, IK and joint speeds, without a task."""

from __future__ import annotations

import numpy as np

from geograsp_controller.start_checks import PathLimits, path_problem, predicted_path_problem
from geograsp_core.arm_model import load_arm_model
from geograsp_core.kinematics import fk

ARM = load_arm_model()
HOME_POSE = fk(ARM.home, model=ARM) @ ARM.hand.grasp_point  # the grasp point at home (4x4)


def _line(velocity):
    """Return tau -> the home grasp-point pose moved along ``velocity`` (m/s), rotation kept."""

    def pose(tau: float) -> np.ndarray:
        T = HOME_POSE.copy()
        T[:3, 3] = T[:3, 3] + np.asarray(velocity, dtype=float) * tau
        return T

    return pose


def test_a_slow_reachable_path_passes_and_a_fast_one_names_its_joint():
    """A slow reachable path passes, and a fast one names its joint.

    Pass: 5 cm in 0.5 s from home passes both passes; the same 5 cm in 5 ms needs some joint far
    above its limit and says which one, how fast and at what time ahead; the slow path is refused
    when only 0.1 % of the speed limits is allowed.
    """
    limits = PathLimits()
    assert predicted_path_problem(_line([0.0, 0.0, 0.1]), 0.5, ARM.home, ARM, limits) is None
    problem = predicted_path_problem(_line([0.0, 0.0, 10.0]), 0.005, ARM.home, ARM, limits)
    assert problem and "its speed limit" in problem and "s ahead" in problem
    assert any(name in problem for name in ARM.joint_names)
    pose = _line([0.0, 0.0, 0.1])
    assert path_problem(pose, 0.5, 20, ARM.home, ARM, PathLimits(speed_fraction=1e-3))
    assert path_problem(pose, 0.5, 20, ARM.home, ARM, PathLimits(speed_fraction=1.0)) is None


def test_a_path_out_of_the_arms_reach_is_refused_before_any_ik():
    """A path out of the arm's reach is refused before any IK.

    Pass: a path that carries the grasp point 3 m away is refused as leaving the arm's reach, at
    the first sample beyond it.
    """
    problem = path_problem(_line([3.0, 0.0, 0.0]), 1.0, 5, ARM.home, ARM, PathLimits())
    assert problem and "leaves the arm's reach" in problem
    assert "0.20 s ahead" in problem or "0.40 s ahead" in problem


def test_a_path_near_a_joint_limit_is_refused_with_a_margin_and_passes_without():
    """A path near a joint limit is refused with a margin and passes without.

    Pass: the slow path from home passes with no margin; with a margin wider than the room its
    tightest joint has anywhere on the path, it is refused naming that joint, how close it comes
    (deg) and when; with a margin below that room it passes.
    """
    from geograsp_core.kinematics import ik_nearest

    pose = _line([0.0, 0.0, 0.1])
    tool_inverse = np.linalg.inv(ARM.hand.grasp_point)
    q, room = ARM.home, np.inf
    for k in range(1, 21):
        q = ik_nearest(pose(0.5 * k / 20) @ tool_inverse, q, ARM, refine_iterations=0).q
        room = min(room, float(np.min(np.minimum(q - ARM.lower, ARM.upper - q))))

    def check(margin):
        return path_problem(pose, 0.5, 20, ARM.home, ARM, PathLimits(joint_limit_margin=margin))

    assert check(0.0) is None
    problem = check(room + 0.01)
    assert problem and "deg of its limit" in problem and "s ahead" in problem, problem
    assert any(name in problem for name in ARM.joint_names)
    assert check(room - 0.01) is None
