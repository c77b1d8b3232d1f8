"""Miscalibrated arms and their readings from a forward model of their own, for calibration tests.

The calibration code predicts markers with its vectorised DH frames and an Euler-angle base; this
module does not use them: it chains 4x4 homogeneous matrices per pose, A_i = Rz(theta_i) Tz(d_i)
Tx(a_i) Rx(alpha_i) (thesis 3.1), from a base given as a rotation matrix, so that a test of the
calibration does not check the code against itself. Readings follow the thesis's sensors:
theta_i = gain_i c_i + offset_i, integer encoder counts for joints 1-5, RVDT readings with noise
for joints 6-7. Units: m, rad.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from geograsp_core.arm_model import N_JOINTS, ArmModel
from geograsp_core.kinematic_calibration import KinematicParameters


@dataclass(frozen=True)
class PlausibleRanges:
    """How far a true arm may be from its nominal: the ranges calibration must converge from."""

    base_cube: float = 3.0  # m: edge of the cube (centred on the tracker's origin) of base origins
    tool: float = 0.15  # m: largest distance of the marker from the nominal tool point
    offset: float = math.radians(5.0)  # rad: largest joint offset
    rvdt_gain: float = 0.10  # relative: largest RVDT gain error (joints 6-7)
    length: float = 0.01  # m: largest error of d_i and a_i
    twist: float = math.radians(1.0)  # rad: largest error of alpha_i


@dataclass(frozen=True)
class TrueArm:
    """A true arm: base pose in the tracker frame, DH table, joint sensors, marker in frame 7."""

    base_rotation: np.ndarray  # (3, 3)
    base_position: np.ndarray  # (3,) m
    gain: np.ndarray  # (7,) rad/count
    offset: np.ndarray  # (7,) rad
    d: np.ndarray  # (7,) m
    a: np.ndarray  # (7,) m
    alpha: np.ndarray  # (7,) rad
    tool: np.ndarray  # (3,) m

    def marker(self, theta: np.ndarray) -> np.ndarray:
        """Return the marker position (3,) in the tracker frame at joint angles ``theta`` (7,)."""
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = self.base_rotation, self.base_position
        for i in range(N_JOINTS):
            ct, st = math.cos(theta[i]), math.sin(theta[i])
            ca, sa = math.cos(self.alpha[i]), math.sin(self.alpha[i])
            rz = np.array([[ct, -st, 0, 0], [st, ct, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])
            tz = np.eye(4)
            tz[2, 3] = self.d[i]
            tx = np.eye(4)
            tx[0, 3] = self.a[i]
            rx = np.array([[1, 0, 0, 0], [0, ca, -sa, 0], [0, sa, ca, 0], [0, 0, 0, 1.0]])
            T = T @ rz @ tz @ tx @ rx
        return (T @ np.append(self.tool, 1.0))[:3]

    def as_parameters(self) -> KinematicParameters:
        """Return the arm in the calibration's parameter form (to compare tables)."""
        from scipy.spatial.transform import Rotation

        return KinematicParameters(
            self.base_position.copy(),
            Rotation.from_matrix(self.base_rotation).as_euler("xyz"),
            self.gain.copy(),
            self.offset.copy(),
            self.d.copy(),
            self.a.copy(),
            self.alpha.copy(),
            self.tool.copy(),
        )


def true_arm_from(
    nominal: KinematicParameters,
    base_rotation: np.ndarray,
    base_position: np.ndarray,
    unit_tool: np.ndarray,
    unit_offset: np.ndarray,
    unit_gain: np.ndarray,
    unit_length: np.ndarray,
    unit_twist: np.ndarray,
    ranges: PlausibleRanges = PlausibleRanges(),
) -> TrueArm:
    """Return the true arm whose departures are the ``unit_*`` values times the ranges.

    ``unit_tool`` (3,) lies in the unit ball; ``unit_offset`` (7,), ``unit_gain`` (2,),
    ``unit_length`` (14,: d then a) and ``unit_twist`` (7,) in [-1, 1].
    """
    gain = nominal.gain.copy()
    gain[5:] *= 1.0 + ranges.rvdt_gain * np.asarray(unit_gain)
    lengths = ranges.length * np.asarray(unit_length)
    return TrueArm(
        np.asarray(base_rotation, dtype=float),
        np.asarray(base_position, dtype=float),
        gain,
        nominal.offset + ranges.offset * np.asarray(unit_offset),
        nominal.d + lengths[:7],
        nominal.a + lengths[7:],
        nominal.alpha + ranges.twist * np.asarray(unit_twist),
        nominal.tool + ranges.tool * np.asarray(unit_tool),
    )


def draw_true_arm(
    rng: np.random.Generator,
    nominal: KinematicParameters,
    ranges: PlausibleRanges = PlausibleRanges(),
) -> TrueArm:
    """Draw a true arm uniformly from the ranges (any base orientation)."""
    from scipy.spatial.transform import Rotation

    direction = rng.normal(size=3)
    unit_tool = direction / np.linalg.norm(direction) * rng.uniform() ** (1.0 / 3.0)
    return true_arm_from(
        nominal,
        Rotation.random(random_state=rng).as_matrix(),
        rng.uniform(-ranges.base_cube / 2, ranges.base_cube / 2, 3),
        unit_tool,
        rng.uniform(-1, 1, 7),
        rng.uniform(-1, 1, 2),
        rng.uniform(-1, 1, 14),
        rng.uniform(-1, 1, 7),
        ranges,
    )


def measure(
    true: TrueArm,
    arm: ArmModel,
    rows: int,
    rng: np.random.Generator,
    marker_noise: float = 1e-4,
    rvdt_noise_counts: float = 2.0,
    limit_margin: float = math.radians(5.0),
    glitch_fraction: float = 0.0,
    glitch_size: tuple[float, float] = (0.005, 0.05),
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return (C (rows, 7) readings, M (rows, 3) markers, glitched row indices) at random poses.

    A glitched row's marker is off by a random ``glitch_size`` distance (m): a reflection, or half
    of them swapped with another row's marker.
    """
    theta = rng.uniform(arm.lower + limit_margin, arm.upper - limit_margin, size=(rows, 7))
    C = (theta - true.offset) / true.gain
    C[:, :5] = np.round(C[:, :5])
    C[:, 5:] += rng.normal(0.0, rvdt_noise_counts, (rows, 2))
    actual = C * true.gain + true.offset  # the angles the readings stand for
    M = np.array([true.marker(q) for q in actual]) + rng.normal(0.0, marker_noise, (rows, 3))
    glitched = np.sort(rng.choice(rows, int(round(glitch_fraction * rows)), replace=False))
    for n, i in enumerate(glitched):
        if n % 2:
            M[i] = M[(i + 1 + rng.integers(rows - 1)) % rows]  # a swapped marker
        else:
            direction = rng.normal(size=3)
            M[i] += direction / np.linalg.norm(direction) * rng.uniform(*glitch_size)
    return C, M, glitched
