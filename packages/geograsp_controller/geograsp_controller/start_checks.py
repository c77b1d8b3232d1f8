"""The start checks: whether the hand's path along the object's predicted motion is feasible.

Before a grasp commits, the task follows the object's predicted motion to the grasp surface and
asks for the grasp-point pose the controller would command at each of a few instants ahead
(``pose_ahead(tau)``, base frame, 4x4). This module checks that path and says what is wrong with
it: every pose keeps the wrist within the arm's reach, has an in-limit IK solution near the one
before it, and needs joint speeds within the allowed fraction of the limits between samples.
Pure: no rclpy, no task state.

A coarse pass over ``coarse_samples`` points (a subset of the fine ones) runs first: a joint that
is too fast on average over a coarse step is too fast on some fine step, so a path the coarse pass
refuses the fine pass would refuse too. Refusals, repeated every cycle while an object approaches
out of reach, thus cost about 5 IK solutions (~0.5 ms); an accepted start about 25, once per grasp.

Units: m, s, rad.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from geograsp_core.arm_model import ArmModel
from geograsp_core.kinematics import KinematicsError, ik_nearest

# fraction of the joints' speed (and acceleration) limits that the setpoints use: the simulated
# servo (sarcos_sim.servo_kernels) holds a joint within 95 % of its limit, and the other joints'
# motion carries a joint at most a few per cent past the speed it is commanded
VELOCITY_MARGIN = 0.94

PoseAhead = Callable[[float], np.ndarray]  # tau (s ahead) -> the grasp point's pose (4x4, base)


@dataclass(frozen=True)
class PathLimits:
    """What a feasible hand path keeps to.

    ``reach_margin`` (m) kept from the arm's full reach (upper arm plus forearm, from the
    shoulder); joint speeds within ``velocity_margin * speed_fraction`` of the arm's limits;
    every joint at least ``joint_limit_margin`` (rad) inside its position limits.
    """

    reach_margin: float = 0.02
    velocity_margin: float = VELOCITY_MARGIN
    speed_fraction: float = 1.0
    joint_limit_margin: float = 0.0


def beyond_reach(T: np.ndarray, arm: ArmModel, reach_margin: float) -> bool:
    """Return whether the grasp-point pose T (4x4, base) puts the wrist out of reach.

    Out of reach: farther from the shoulder than the upper arm plus the forearm, less
    ``reach_margin`` (m).
    """
    wrist = T[:3, 3] - T[:3, :3] @ arm.hand.grasp_point[:3, 3]
    return float(np.linalg.norm(wrist - arm.shoulder)) > arm.reach - reach_margin


def path_problem(
    pose_ahead: PoseAhead,
    t_c: float,
    samples: int,
    q_start: np.ndarray,
    arm: ArmModel,
    limits: PathLimits,
) -> str | None:
    """Return the first infeasibility of the hand path in ``samples`` steps up to t_c (s).

    The path starts from the joints ``q_start`` (rad); None when the whole path is feasible.
    """
    tool_inverse = np.linalg.inv(arm.hand.grasp_point)
    q_prev = q_start
    dt = t_c / samples
    speed_limit = arm.max_velocity * limits.velocity_margin * limits.speed_fraction
    for k in range(1, samples + 1):
        tau = t_c * k / samples
        T = pose_ahead(tau)
        if beyond_reach(T, arm, limits.reach_margin):
            return f"its hand path leaves the arm's reach {tau:.2f} s ahead"
        try:
            q = ik_nearest(T @ tool_inverse, q_prev, arm, refine_iterations=0).q
        except KinematicsError as exc:
            return f"its hand path has no IK solution {tau:.2f} s ahead ({exc})"
        if limits.joint_limit_margin > 0.0:
            room = np.minimum(q - arm.lower, arm.upper - q)
            j = int(np.argmin(room))
            if room[j] < limits.joint_limit_margin:
                return (
                    f"its hand path takes {arm.joint_names[j]} within"
                    f" {math.degrees(max(room[j], 0.0)):.1f} deg of its limit {tau:.2f} s ahead"
                    f" (margin {math.degrees(limits.joint_limit_margin):.1f} deg)"
                )
        ratio = np.abs(q - q_prev) / (dt * speed_limit)
        j = int(np.argmax(ratio))
        if ratio[j] > 1.0:
            return (
                f"its hand path needs {arm.joint_names[j]} at"
                f" {ratio[j] * limits.speed_fraction:.2f}x its speed limit {tau:.2f} s ahead"
                f" (allowed: {limits.speed_fraction:.2f}x)"
            )
        q_prev = q
    return None


def predicted_path_problem(
    pose_ahead: PoseAhead,
    t_c: float,
    q_start: np.ndarray,
    arm: ArmModel,
    limits: PathLimits,
    samples: int = 20,
    coarse_samples: int = 5,
) -> str | None:
    """Return why the hand path up to the predicted contact t_c (s) is infeasible, else None.

    The coarse pass first (when ``coarse_samples`` divides ``samples``), then the fine one.
    """
    passes = (
        (coarse_samples, samples)
        if 0 < coarse_samples < samples and samples % coarse_samples == 0
        else (samples,)
    )
    for n in passes:
        problem = path_problem(pose_ahead, t_c, n, q_start, arm, limits)
        if problem:
            return problem
    return None
