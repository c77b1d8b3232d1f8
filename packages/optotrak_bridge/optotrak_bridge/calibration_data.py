"""Calibration data from the simulated cell.

A deliberately miscalibrated "true" arm seen by the simulated OPTOTRAK (``geograsp calibrate
collect``).

The true arm differs from the nominal one in every parameter kinematic calibration estimates (joint
offsets, RVDT gains, DH lengths and twists, the base pose in the OPTOTRAK frame, the marker
position on the hand). Random configurations within the joint limits are visited; a pose is kept
when the marker's lines of sight to every OPTOTRAK receiver are clear of the arm (the same capsule
test the bridge uses); its position is measured with the tracker's noise; the joint readings are
what the sensors would report: integer encoder counts for joints 1-5 and RVDT readings with their
own noise for joints 6-7. Units: m, rad.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from geograsp_core.arm_model import N_JOINTS, ArmModel
from geograsp_core.kinematic_calibration import KinematicParameters

from .arm_geometry import arm_capsules, blocked_sight_lines
from .tracker_model import TrackerConfig

# The OPTOTRAK frame of the simulated cell: the camera bar 1.6 m in front of the robot, looking
# back at it.
DEFAULT_BASE_XYZ = (1.62, 0.08, -1.18)  # robot base origin in the OPTOTRAK frame, m
DEFAULT_BASE_RPY = (0.012, -0.021, math.pi - 0.035)
DEFAULT_TOOL = (0.02, -0.015, 0.205)  # marker in frame 7, m: on the hand, beyond the fingertips


@dataclass(frozen=True)
class Miscalibration:
    """Standard deviations of the true arm's departures from nominal."""

    offset: float = math.radians(1.5)  # rad
    rvdt_gain: float = 0.03  # relative
    length: float = 0.004  # m, d and a
    twist: float = math.radians(0.4)  # rad, alpha
    tool: float = 0.005  # m


def true_parameters(
    rng: np.random.Generator,
    nominal: KinematicParameters,
    spread: Miscalibration = Miscalibration(),
) -> KinematicParameters:
    """Return a miscalibrated arm: nominal plus random departures, in the cell's OPTOTRAK frame."""
    true = KinematicParameters.from_vector(nominal.vector())
    true.base_xyz = np.array(DEFAULT_BASE_XYZ) + rng.normal(0.0, 0.01, 3)
    true.base_rpy = np.array(DEFAULT_BASE_RPY) + rng.normal(0.0, math.radians(0.5), 3)
    true.offset = nominal.offset + rng.normal(0.0, spread.offset, N_JOINTS)
    true.gain = nominal.gain.copy()
    true.gain[5:] *= 1.0 + rng.normal(0.0, spread.rvdt_gain, 2)
    true.d = nominal.d + rng.normal(0.0, spread.length, N_JOINTS)
    true.a = nominal.a + rng.normal(0.0, spread.length, N_JOINTS)
    true.alpha = nominal.alpha + rng.normal(0.0, spread.twist, N_JOINTS)
    true.tool = np.array(DEFAULT_TOOL) + rng.normal(0.0, spread.tool, 3)
    return true


def _marker_visible(
    params: KinematicParameters, theta: np.ndarray, arm: ArmModel, receivers_base: np.ndarray
) -> bool:
    """Return True when every receiver sees the marker of ``params`` at joint angles ``theta``."""
    T_base = params.base_transform()
    readings = (theta - params.offset) / params.gain
    marker = params.marker_positions(readings[None, :])[0]
    marker_base = T_base[:3, :3].T @ (marker - T_base[:3, 3])
    capsules = arm_capsules(theta, arm)
    return not blocked_sight_lines(marker_base[None, :], receivers_base, capsules)[0]


def visible_configurations(
    nominal: KinematicParameters,
    count: int,
    rng: np.random.Generator,
    arm: ArmModel,
    tracker: TrackerConfig = TrackerConfig(),
    limit_margin: float = math.radians(5.0),
    max_attempts: int = 100,
) -> np.ndarray:
    """Return ``count`` random in-limit configurations (rad) where the tracker sees the marker.

    Visibility is judged on ``nominal``: the candidates of a pose plan for an arm not yet
    calibrated.
    """
    receivers_base = np.array(tracker.receivers, dtype=float)
    out = []
    for _ in range(count * max_attempts):
        if len(out) == count:
            break
        theta = rng.uniform(arm.lower + limit_margin, arm.upper - limit_margin)
        if _marker_visible(nominal, theta, arm, receivers_base):
            out.append(theta)
    if len(out) < count:
        raise RuntimeError(f"only {len(out)} of {count} configurations had the marker in view")
    return np.array(out)


def collect_measurements(
    true: KinematicParameters,
    rows: int,
    rng: np.random.Generator,
    arm: ArmModel,
    tracker: TrackerConfig = TrackerConfig(),
    rvdt_noise_counts: float = 2.0,
    limit_margin: float = math.radians(5.0),
    max_attempts: int = 100,
    configurations: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, int]:
    """Raw joint readings and measured marker positions of the visible poses.

    (C (rows, 7) raw readings, M (rows, 3) measured marker positions, occluded poses skipped).
    ``configurations`` (k, 7, rad): visit these, in order, instead of random ones; all of them
    when ``rows`` is larger.
    """
    receivers_base = np.array(tracker.receivers, dtype=float)
    C_out, M_out = [], []
    skipped = 0
    planned = iter(configurations) if configurations is not None else None
    for _ in range(rows * max_attempts):
        if len(C_out) == rows:
            break
        if planned is None:
            theta = rng.uniform(arm.lower + limit_margin, arm.upper - limit_margin)
        else:
            theta = next(planned, None)
            if theta is None:
                break
        readings = (theta - true.offset) / true.gain
        readings[:5] = np.round(readings[:5])
        readings[5:] += rng.normal(0.0, rvdt_noise_counts, 2)
        q = true.joint_angles(readings[None, :])[0]
        if not _marker_visible(true, q, arm, receivers_base):
            skipped += 1
            continue
        C_out.append(readings)
        marker = true.marker_positions(readings[None, :])[0]  # OPTOTRAK frame
        M_out.append(marker + rng.normal(0.0, tracker.noise_sigma, 3))
    if len(C_out) < rows and configurations is None:
        raise RuntimeError(f"only {len(C_out)} of {rows} poses had the marker in view")
    return np.array(C_out), np.array(M_out), skipped
