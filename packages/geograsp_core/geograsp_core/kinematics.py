"""Kinematics of the 7-dof Sarcos Dextrous Arm (thesis 3.1).

Forward, analytic inverse with the elbow angle psi, the feasible-psi set under joint limits,
Jacobian and its derivative.

Frames and units: DH frames 0 (base, z up) to 7 (thesis convention, no tool), metres and radians.
Shoulder = origin of frame 1, elbow = origin of frame 3, wrist = origin of frame 5 (= origin of
frame 7).

Elbow angle convention: psi rotates the elbow about the shoulder-to-wrist line, right-handed about
n = (wrist - shoulder) / |wrist - shoulder|, measured from the reference elbow that lies in the
vertical plane through that line, above it ("elbow up"). psi = 0 or pi exactly when theta_3 = 0
(mod pi).

Inverse kinematics (derived here; the printed steps 3.18-3.45 are partly garbled): for a wrist
position the elbow lies on a circle about n; the shoulder frame 3 then follows as
R_03(psi) = Rot(n, psi) R_03(0), so every joint angle is an atan2 or an acos of expressions affine
in (sin psi, cos psi). The shoulder and wrist are both Z-Y-Z Euler groups:
R_03 = Rz(t1) Ry(-t2) Rz(t3) Rx(90 deg) and R_47 = Rz(t5) Ry(-t6) Rz(t7).
The 8 branches (3.46) are the signs of theta_2, theta_4 and theta_6. Joint limits bound psi by
intervals whose end points are the roots of a sin(psi) + b cos(psi) + c = 0 (one per limit).

Public API: :func:`fk`, :func:`ik`, :func:`arm_angle`, :func:`ik_nearest`,
:func:`feasible_psi_intervals`, :func:`jacobian`, :func:`jacobian_derivative`, :func:`joint_rates`,
:func:`flange_target`, :func:`tool_pose`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from . import ik_kernels as ikk
from . import kinematics_kernels as kk
from .arm_model import N_JOINTS, ArmModel
from .errors import GeograspError
from .transforms import cross3, invert_transform, make_transform

TWO_PI = 2.0 * math.pi
# Below this |sin| a joint pair of a spherical group is coupled (shoulder, wrist) or the arm is
# straight.
SINGULAR_SIN = 1e-9
# Shoulder-wrist line within this angle (rad) of vertical leaves psi undefined.
VERTICAL_TOLERANCE = 1e-9


class KinematicsError(GeograspError):
    """Base class of kinematics failures; the message gives the reason."""


class UnreachablePose(KinematicsError):
    """The target is outside the workspace (or, with limits, no in-limit solution exists)."""


class SingularConfiguration(KinematicsError):
    """The pose or configuration is singular.

    Shoulder-wrist line vertical, arm straight, theta_2 or theta_6 = 0.
    """


class InvalidInput(KinematicsError):
    """Non-finite or malformed input (NaN, inf, wrong shape, not a rigid transform)."""


@dataclass(frozen=True)
class Branch:
    """One of the 8 IK branches of thesis (3.46): signs of theta_4, theta_2 and theta_6.

    +1 or -1.
    """

    elbow: int
    shoulder: int
    wrist: int

    @staticmethod
    def of(q) -> "Branch":
        return Branch(1 if q[3] >= 0 else -1, 1 if q[1] >= 0 else -1, 1 if q[5] >= 0 else -1)


ALL_BRANCHES = tuple(Branch(e, s, w) for e in (1, -1) for s in (1, -1) for w in (1, -1))
_BRANCHES = {(b.elbow, b.shoulder, b.wrist): b for b in ALL_BRANCHES}


class IkResult(NamedTuple):
    """Solution chosen by :func:`ik_nearest` (a named tuple: one per control cycle, cheaply)."""

    q: np.ndarray
    psi: float
    branch: Branch
    branch_changed: bool  # True when the limits forced a branch other than q_ref's
    reason: str  # why the branch changed ("" otherwise)


def _check_q(q) -> np.ndarray:
    q = np.asarray(q, dtype=float)
    if q.shape != (N_JOINTS,):
        raise InvalidInput(f"joint vector must have 7 entries, got shape {q.shape}")
    if not math.isfinite(q[0] + q[1] + q[2] + q[3] + q[4] + q[5] + q[6]):
        raise InvalidInput(f"joint vector has non-finite entries: {q.tolist()}")
    return q


def _check_pose(T) -> np.ndarray:
    T = np.asarray(T, dtype=float)
    if T.shape != (4, 4):
        raise InvalidInput(f"pose must be a 4x4 homogeneous transform, got shape {T.shape}")
    status = ikk.pose_status(T)
    if status == 1:
        raise InvalidInput("pose has non-finite entries")
    if status == 2:
        raise InvalidInput("pose rotation is not a proper rotation matrix")
    return T


# -----------------------------------------------------------------------------------------------
# forward


def frame_axes(q, model: ArmModel) -> list[tuple[list[list[float]], list[float]]]:
    """Rotations and origins of DH frames 0..7 in the base frame, in plain floats.

    The fast path behind :func:`frames` (numpy on 3x3 blocks costs ~10x more per call).
    """
    arm = model
    q = _check_q(q).tolist()
    d_all, a_all = arm.dh_floats
    cos_alpha, sin_alpha = arm.cos_alpha, arm.sin_alpha
    R = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
    o = [0.0, 0.0, 0.0]
    out = [(R, o)]
    for i in range(N_JOINTS):
        ct, st = math.cos(q[i]), math.sin(q[i])
        ca, sa = cos_alpha[i], sin_alpha[i]
        d, a = d_all[i], a_all[i]
        # A = [[ct, -st ca, st sa, a ct], [st, ct ca, -ct sa, a st], [0, sa, ca, d]]
        a00, a01, a02 = ct, -st * ca, st * sa
        a10, a11, a12 = st, ct * ca, -ct * sa
        a21, a22 = sa, ca
        px, py, pz = a * ct, a * st, d
        R_new = [
            [
                r[0] * a00 + r[1] * a10,
                r[0] * a01 + r[1] * a11 + r[2] * a21,
                r[0] * a02 + r[1] * a12 + r[2] * a22,
            ]
            for r in R
        ]
        o = [o[k] + R[k][0] * px + R[k][1] * py + R[k][2] * pz for k in range(3)]
        R = R_new
        out.append((R, o))
    return out


def frame_arrays(q, model: ArmModel) -> tuple[np.ndarray, np.ndarray]:
    """Rotations (8, 3, 3) and origins (8, 3) of DH frames 0..7 in the base frame.

    Compiled kernel.
    """
    arm = model
    R, o = np.empty((8, 3, 3)), np.empty((8, 3))
    kk.frames(_check_q(q), arm.dh_array, R, o)
    return R, o


def frames(q, model: ArmModel) -> list[np.ndarray]:
    """Poses of DH frames 0..7 in the base frame (8 transforms, frame 0 = identity)."""
    R, o = frame_arrays(q, model)
    out = np.zeros((8, 4, 4))
    out[:, :3, :3] = R
    out[:, :3, 3] = o
    out[:, 3, 3] = 1.0
    return list(out)


def fk(q, model: ArmModel) -> np.ndarray:
    """Pose (4x4) of DH frame 7 in the base frame."""
    R, o = frame_arrays(q, model)
    T = np.eye(4)
    T[:3, :3] = R[N_JOINTS]
    T[:3, 3] = o[N_JOINTS]
    return T


def tool_pose(q, tool: np.ndarray, model: ArmModel) -> np.ndarray:
    """Pose in the base frame of a tool frame given in frame 7 (e.g. the hand's grasp point)."""
    return fk(q, model) @ tool


def flange_target(tool_target: np.ndarray, tool: np.ndarray) -> np.ndarray:
    """Frame-7 pose that puts the tool frame (given in frame 7) at ``tool_target`` (base frame)."""
    return np.asarray(tool_target, dtype=float) @ invert_transform(tool)


def arm_points(q, model: ArmModel) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Shoulder, elbow and wrist positions (origins of frames 1, 3, 5) in the base frame."""
    f = frame_axes(q, model)
    return np.array(f[1][1]), np.array(f[3][1]), np.array(f[5][1])


# -----------------------------------------------------------------------------------------------
# elbow angle


def _reference_axes(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return unit vectors r0 (psi = 0 direction: up, perpendicular to n) and n x r0."""
    up = np.array([0.0, 0.0, 1.0])
    r = up - n[2] * n
    norm = math.sqrt(r @ r)
    if norm < VERTICAL_TOLERANCE:
        raise SingularConfiguration(
            "the shoulder-wrist line is vertical: the elbow angle psi is undefined"
        )
    r0 = r / norm
    return r0, cross3(n, r0)


def arm_angle(q, model: ArmModel) -> float:
    """Elbow angle psi (rad, in (-pi, pi]) of configuration q.

    See the module docstring for the convention.
    """
    shoulder, elbow, wrist = arm_points(q, model)
    line = wrist - shoulder
    length = math.sqrt(line @ line)
    if length < 1e-12:
        raise SingularConfiguration("wrist coincides with the shoulder: psi is undefined")
    n = line / length
    r0, y0 = _reference_axes(n)
    v = elbow - shoulder
    v = v - (v @ n) * n
    if math.sqrt(v @ v) < 1e-12:
        raise SingularConfiguration(
            "the elbow lies on the shoulder-wrist line (arm straight): psi is undefined"
        )
    return math.atan2(v @ y0, v @ r0)


# -----------------------------------------------------------------------------------------------
# inverse

# The entries of a Z-Y-Z Euler group matrix X that give its three angles, and their order in the
# coefficient tuples below: X22 (cos of the middle angle), X12 and X02 (first angle), X21 and X20
# (last).
_EULER_ENTRIES = ((2, 2), (1, 2), (0, 2), (2, 1), (2, 0))


@dataclass(frozen=True)
class _ElbowCircle:
    """Everything about a target that does not depend on psi, for one sign of theta_4.

    ``m`` and ``w`` hold, for each entry of :data:`_EULER_ENTRIES`, the coefficients (a, b, c) with
    X(psi) = a sin(psi) + b cos(psi) + c, for M = R_03 Rx(90 deg)^T (shoulder) and W = R_47
    (wrist).
    """

    theta4: float
    m: tuple[tuple[float, float, float], ...]
    w: tuple[tuple[float, float, float], ...]


def _wrist_geometry(T: np.ndarray, arm: ArmModel):
    """Shoulder-wrist geometry of a target, in plain floats.

    Shoulder-to-wrist vector, its direction n, the psi = 0 axis r0, the elbow circle (distance
    along n and radius) and cos/sin of theta_4 (plain floats). Raises UnreachablePose /
    SingularConfiguration.
    """
    s3, s5 = arm.upper_arm_length, arm.forearm_length
    px, py, pz = float(T[0, 3]), float(T[1, 3]), float(T[2, 3]) - arm.dh_floats[0][0]
    length = math.sqrt(px * px + py * py + pz * pz)
    reach_max, reach_min = s3 + s5, abs(s3 - s5)
    if length > reach_max + 1e-12 or length < reach_min - 1e-12:
        raise UnreachablePose(
            f"wrist at {length:.4f} m from the shoulder; reachable range is [{reach_min:.4f},"
            f" {reach_max:.4f}] m"
        )
    cos4 = max(-1.0, min(1.0, (length * length - s3 * s3 - s5 * s5) / (2.0 * s3 * s5)))
    sin4 = math.sqrt(max(0.0, 1.0 - cos4 * cos4))
    if sin4 < SINGULAR_SIN:
        raise SingularConfiguration(
            "the arm is fully stretched or folded (theta_4 = 0 or pi): psi is undefined"
        )
    n = (px / length, py / length, pz / length)
    rx, ry, rz = -n[2] * n[0], -n[2] * n[1], 1.0 - n[2] * n[2]  # up minus its component along n
    norm = math.sqrt(rx * rx + ry * ry + rz * rz)
    if norm < VERTICAL_TOLERANCE:
        raise SingularConfiguration(
            "the shoulder-wrist line is vertical: the elbow angle psi is undefined"
        )
    r0 = (rx / norm, ry / norm, rz / norm)
    along = (s3 * s3 - s5 * s5 + length * length) / (2.0 * length)
    radius = math.sqrt(max(0.0, s3 * s3 - along * along))
    return (px, py, pz), n, r0, along, radius, cos4, sin4


def _matmul3(A, B):
    return [
        [A[i][0] * B[0][j] + A[i][1] * B[1][j] + A[i][2] * B[2][j] for j in range(3)]
        for i in range(3)
    ]


def _elbow_circles(T: np.ndarray, arm: ArmModel) -> tuple[_ElbowCircle, _ElbowCircle]:
    """Both theta_4 signs' psi-independent data.

    R_03(psi) = Rot(n, psi) R_03(0) with Rot(n, psi) = n n^T + cos(psi) (I - n n^T) + sin(psi) [n
    x].
    """
    s3, s5 = arm.upper_arm_length, arm.forearm_length
    p_w, n, r0, along, radius, cos4, sin4 = _wrist_geometry(T, arm)
    elbow0 = [along * n[k] + radius * r0[k] for k in range(3)]
    u0 = [e / s3 for e in elbow0]
    f0 = [(p_w[k] - elbow0[k]) / s5 for k in range(3)]
    nn = [[n[i] * n[j] for j in range(3)] for i in range(3)]
    rotation_parts = (
        [[0.0, -n[2], n[1]], [n[2], 0.0, -n[0]], [-n[1], n[0], 0.0]],  # sin(psi)
        [[(1.0 if i == j else 0.0) - nn[i][j] for j in range(3)] for i in range(3)],  # cos(psi)
        nn,  # constant
    )
    R07 = T[:3, :3].tolist()
    out = []
    for sign in (1, -1):
        s4 = sign * sin4
        x3 = [(cos4 * u0[k] - f0[k]) / s4 for k in range(3)]
        z3 = [
            x3[1] * u0[2] - x3[2] * u0[1],
            x3[2] * u0[0] - x3[0] * u0[2],
            x3[0] * u0[1] - x3[1] * u0[0],
        ]
        R03_0 = [[x3[i], u0[i], z3[i]] for i in range(3)]
        m_parts, w_parts = [], []
        for A in rotation_parts:
            R = _matmul3(A, R03_0)
            # M = R_03 Rx(90 deg)^T: M22 = R21, M12 = R11, M02 = R01, M21 = -R22, M20 = R20
            m_parts.append((R[2][1], R[1][1], R[0][1], -R[2][2], R[2][0]))
            # W = R_34^T R_03^T R_07 with R_34 = Rz(t4) Rx(-90 deg); P = R_03^T R_07
            P = [
                [R[0][k] * R07[0][j] + R[1][k] * R07[1][j] + R[2][k] * R07[2][j] for j in range(3)]
                for k in range(3)
            ]
            w0 = [cos4 * P[0][j] + s4 * P[1][j] for j in range(3)]
            w1 = [-P[2][j] for j in range(3)]
            w2 = [-s4 * P[0][j] + cos4 * P[1][j] for j in range(3)]
            w_parts.append((w2[2], w1[2], w0[2], w2[1], w2[0]))
        out.append(_ElbowCircle(math.atan2(s4, cos4), tuple(zip(*m_parts)), tuple(zip(*w_parts))))
    return out[0], out[1]


def _wrap(angle: float) -> float:
    return math.atan2(math.sin(angle), math.cos(angle))


def _euler_group(
    coeffs, sp: float, cp: float, sign: int, which: str
) -> tuple[float, float, float]:
    """Z-Y-Z Euler angles of a group from its affine entries at psi."""
    x22, x12, x02, x21, x20 = (a * sp + b * cp + c for a, b, c in coeffs)
    middle = sign * math.acos(max(-1.0, min(1.0, x22)))
    s = math.sin(middle)
    if abs(s) < SINGULAR_SIN:
        raise SingularConfiguration(which)
    return math.atan2(-x12 / s, -x02 / s), middle, math.atan2(-x21 / s, x20 / s)


_SHOULDER_SINGULAR = "shoulder singularity (theta_2 = 0): theta_1 and theta_3 are coupled"
_WRIST_SINGULAR = "wrist singularity (theta_6 = 0): theta_5 and theta_7 are coupled"
# the compiled kernels' status codes as the typed errors of this module
_STATUS_ERRORS = {
    ikk.UNREACHABLE: (UnreachablePose, "a pose along the motion is out of the arm's reach"),
    ikk.STRETCHED: (
        SingularConfiguration,
        "the arm is fully stretched or folded (theta_4 = 0 or pi): psi is undefined",
    ),
    ikk.VERTICAL: (
        SingularConfiguration,
        "the shoulder-wrist line is vertical: the elbow angle psi is undefined",
    ),
    ikk.SHOULDER_SINGULAR: (SingularConfiguration, _SHOULDER_SINGULAR),
    ikk.WRIST_SINGULAR: (SingularConfiguration, _WRIST_SINGULAR),
    ikk.OUT_OF_LIMITS: (UnreachablePose, "the solution leaves the joint limits"),
}


def _joint_list(
    circle: _ElbowCircle, psi: float, shoulder_sign: int, wrist_sign: int
) -> list[float]:
    sp, cp = math.sin(psi), math.cos(psi)
    t1, t2, t3 = _euler_group(circle.m, sp, cp, shoulder_sign, _SHOULDER_SINGULAR)
    t5, t6, t7 = _euler_group(circle.w, sp, cp, wrist_sign, _WRIST_SINGULAR)
    return [t1, t2, t3, circle.theta4, t5, t6, t7]


def _joints_at(
    circle: _ElbowCircle, psi: float, shoulder_sign: int, wrist_sign: int
) -> np.ndarray:
    return np.array(_joint_list(circle, psi, shoulder_sign, wrist_sign))


def _limited(q: list[float], arm: ArmModel, tol: float = 1e-12) -> list[float] | None:
    """Return q shifted by 2 pi where that brings it inside the limits, or None."""
    lower, upper = arm.limits_floats
    out = []
    for value, lo, hi in zip(q, lower, upper):
        if value < lo - tol and value + TWO_PI <= hi + tol:
            value += TWO_PI
        elif value > hi + tol and value - TWO_PI >= lo - tol:
            value -= TWO_PI
        if value < lo - tol or value > hi + tol:
            return None
        out.append(value)
    return out


def _into_limits(q: np.ndarray, arm: ArmModel, tol: float = 1e-12) -> np.ndarray:
    """Shift angles by 2 pi where that brings them inside the limits.

    E.g. pi vs -pi at a boundary.
    """
    q = q.copy()
    for i in range(N_JOINTS):
        if q[i] < arm.lower[i] - tol and q[i] + TWO_PI <= arm.upper[i] + tol:
            q[i] += TWO_PI
        elif q[i] > arm.upper[i] + tol and q[i] - TWO_PI >= arm.lower[i] - tol:
            q[i] -= TWO_PI
    return q


def ik(T, psi: float, within_limits: bool = True, *, model: ArmModel) -> list[np.ndarray]:
    """Every joint solution (up to 8 branches) putting frame 7 at T with elbow angle psi.

    Returns only in-limit solutions when ``within_limits`` (possibly an empty list).
    Raises :class:`UnreachablePose` (wrist out of reach), :class:`SingularConfiguration`
    (psi undefined, or every branch singular) and :class:`InvalidInput`.
    """
    arm = model
    T = _check_pose(T)
    if not math.isfinite(psi):
        raise InvalidInput(f"psi must be finite, got {psi}")
    circles = _elbow_circles(T, arm)
    solutions, singular = [], None
    for circle in circles:
        for shoulder_sign in (1, -1):
            for wrist_sign in (1, -1):
                try:
                    q = _joint_list(circle, psi, shoulder_sign, wrist_sign)
                except SingularConfiguration as exc:
                    singular = exc
                    continue
                if within_limits:
                    q = _limited(q, arm)
                    if q is None:
                        continue
                    solutions.append(np.array(q))
                else:
                    solutions.append(_into_limits(np.array(q), arm))
    if not solutions and singular is not None:
        raise singular
    return solutions


# -----------------------------------------------------------------------------------------------
# psi intervals


def _roots_sin_cos(a: float, b: float, c: float) -> list[float]:
    """Return the psi in (-pi, pi] with a sin(psi) + b cos(psi) + c = 0."""
    amplitude = math.hypot(a, b)
    if amplitude < 1e-14:
        return []
    ratio = -c / amplitude
    if abs(ratio) > 1.0:
        return []
    phase = math.atan2(b, a)  # a sin + b cos = amp sin(psi + phase)
    base = math.asin(ratio)
    return [_wrap(base - phase), _wrap(math.pi - base - phase)]


def _limit_roots(
    circle: _ElbowCircle, arm: ArmModel, shoulder_sign: int, wrist_sign: int
) -> list[float]:
    """Values of psi where some joint of this branch reaches one of its limits."""
    roots: list[float] = []
    lower, upper = arm.limits_floats
    for coeffs, sign, (i_first, i_mid, i_last) in (
        (circle.m, shoulder_sign, (0, 1, 2)),
        (circle.w, wrist_sign, (4, 5, 6)),
    ):
        x22, x12, x02, x21, x20 = coeffs
        # middle joint: cos(theta) = X22
        for limit in (lower[i_mid], upper[i_mid]):
            roots += _roots_sin_cos(x22[0], x22[1], x22[2] - math.cos(limit))
        # first joint: theta = atan2(-sign X12, -sign X02); limit L where N cos L - D sin L = 0
        for limit in (lower[i_first], upper[i_first]):
            cl, sl = math.cos(limit), math.sin(limit)
            roots += _roots_sin_cos(*(-sign * (n * cl - d * sl) for n, d in zip(x12, x02)))
        # last joint: theta = atan2(-sign X21, sign X20)
        for limit in (lower[i_last], upper[i_last]):
            cl, sl = math.cos(limit), math.sin(limit)
            roots += _roots_sin_cos(*(sign * (-n * cl - d * sl) for n, d in zip(x21, x20)))
    return roots


def _branch_ok(
    circle: _ElbowCircle, psi: float, branch: Branch, arm: ArmModel
) -> np.ndarray | None:
    try:
        q = _limited(_joint_list(circle, psi, branch.shoulder, branch.wrist), arm)
    except SingularConfiguration:
        return None
    return None if q is None else np.array(q)


def _circle_of(circles, branch: Branch) -> _ElbowCircle:
    return circles[0] if branch.elbow > 0 else circles[1]


def _intervals_for(circles, branch: Branch, arm: ArmModel) -> list[tuple[float, float]]:
    circle = _circle_of(circles, branch)
    if not (arm.lower[3] - 1e-12 <= circle.theta4 <= arm.upper[3] + 1e-12):
        return []
    roots = sorted(
        set(round(r, 15) for r in _limit_roots(circle, arm, branch.shoulder, branch.wrist))
    )
    if not roots:
        return [(-math.pi, math.pi)] if _branch_ok(circle, 0.0, branch, arm) is not None else []
    intervals = []
    bounds = roots + [roots[0] + TWO_PI]
    for lo, hi in zip(bounds[:-1], bounds[1:]):
        if hi - lo < 1e-12:
            continue
        if _branch_ok(circle, _wrap(0.5 * (lo + hi)), branch, arm) is not None:
            intervals.append((lo, hi))
    # merge touching intervals
    merged: list[tuple[float, float]] = []
    for lo, hi in intervals:
        if merged and abs(lo - merged[-1][1]) < 1e-12:
            merged[-1] = (merged[-1][0], hi)
        else:
            merged.append((lo, hi))
    if len(merged) > 1 and abs(merged[-1][1] - (merged[0][0] + TWO_PI)) < 1e-12:
        merged[0] = (merged[-1][0] - TWO_PI, merged[0][1])
        merged.pop()
    return merged


def feasible_psi_intervals(T, model: ArmModel) -> dict[Branch, list[tuple[float, float]]]:
    """For each branch, the psi intervals whose solutions respect every joint limit.

    For each branch, the psi intervals (rad, lo < hi, lo in [-pi, pi), hi may exceed pi) whose
    solutions respect every joint limit. End points are computed in closed form.
    """
    arm = model
    circles = _elbow_circles(_check_pose(T), arm)
    return {branch: _intervals_for(circles, branch, arm) for branch in ALL_BRANCHES}


def _nearest_in_intervals(
    psi: float, intervals: list[tuple[float, float]], margin: float
) -> float | None:
    best, best_dist = None, math.inf
    for lo, hi in intervals:
        lo_m, hi_m = (lo + margin, hi - margin) if hi - lo > 2 * margin else ((lo + hi) / 2,) * 2
        for shift in (-TWO_PI, 0.0, TWO_PI):
            p = psi + shift
            candidate = min(max(p, lo_m), hi_m)
            dist = abs(candidate - p)
            if dist < best_dist:
                best, best_dist = _wrap(candidate), dist
    return best


def ik_nearest(
    T, q_ref, model: ArmModel, psi_margin: float = 1e-6, refine_iterations: int = 2
) -> IkResult:
    """Return the in-limit IK solution nearest to ``q_ref`` (Euclidean in joint space).

    Keeps q_ref's branch whenever that branch has a feasible psi; starts from q_ref's elbow angle,
    clamps it into the feasible psi set (closed-form limit intervals) and refines psi by Newton
    steps on |q(psi) - q_ref|^2 inside the feasible interval. If q_ref's branch is infeasible the
    nearest solution over all branches is returned with ``branch_changed`` set and the reason.
    Raises :class:`UnreachablePose` when no in-limit solution exists.

    The search runs compiled (:func:`geograsp_core.ik_kernels.nearest`);
    :func:`ik_nearest_reference` is the same search in plain Python.
    """
    arm = model
    T = np.asarray(T, dtype=float)
    q_ref = np.asarray(q_ref, dtype=float)
    if T.shape != (4, 4) or q_ref.shape != (N_JOINTS,):
        _check_pose(T), _check_q(q_ref)  # raise InvalidInput naming the shape
    status, q, psi, elbow, shoulder, wrist, changed = ikk.nearest(
        T, arm.ik_model, q_ref, float(psi_margin), int(refine_iterations)
    )
    if status == ikk.NO_SOLUTION:
        raise UnreachablePose(
            "no in-limit solution for this pose on any branch and any elbow angle"
        )
    if status != ikk.OK:
        if status in (ikk.POSE_NOT_FINITE, ikk.POSE_NOT_RIGID, ikk.JOINTS_NOT_FINITE):
            _check_pose(T), _check_q(q_ref)  # raise InvalidInput with its reason
        _elbow_circles(T, arm)  # raises the typed error with its reason
        error, reason = _STATUS_ERRORS[status]
        raise error(reason)
    branch = _BRANCHES[elbow, shoulder, wrist]
    if not changed:
        return IkResult(q, psi, branch, False, "")
    return IkResult(
        q,
        psi,
        branch,
        True,
        f"joint limits exclude the reference branch {Branch.of(q_ref)} for this pose; switched"
        f" to {branch}",
    )


def ik_nearest_reference(
    T, q_ref, model: ArmModel, psi_margin: float = 1e-6, refine_iterations: int = 2
) -> IkResult:
    """:func:`ik_nearest` in plain Python: the reference the compiled search is tested against.

    The same search step by step, with the same result and errors (see :func:`ik_nearest`).
    """
    arm = model
    T = _check_pose(T)
    q_ref = _check_q(q_ref)
    status, psi_ref = ikk.arm_angle(q_ref, arm.dh_array)
    if status != ikk.OK:
        psi_ref = 0.0
    ref_branch = Branch.of(q_ref)
    # Fast path (compiled): q_ref's branch at q_ref's psi is within limits.
    q = np.empty(N_JOINTS)
    status = ikk.solve(
        T,
        arm.ik_array,
        psi_ref,
        ref_branch.elbow,
        ref_branch.shoulder,
        ref_branch.wrist,
        arm.lower,
        arm.upper,
        q,
    )
    if status == ikk.UNREACHABLE or status == ikk.STRETCHED or status == ikk.VERTICAL:
        _elbow_circles(T, arm)  # raises the typed error with its reason
    circles = _elbow_circles(T, arm) if status != ikk.OK or refine_iterations else None
    if status == ikk.OK:
        if refine_iterations:
            psi, q = _refine(
                _circle_of(circles, ref_branch),
                ref_branch,
                psi_ref,
                q,
                q_ref,
                arm,
                None,
                refine_iterations,
            )
            return IkResult(q, psi, ref_branch, False, "")
        return IkResult(q, psi_ref, ref_branch, False, "")
    best: tuple[float, np.ndarray, float, Branch] | None = None
    ordered = [ref_branch] + [b for b in ALL_BRANCHES if b != ref_branch]
    for branch in ordered:
        intervals = _intervals_for(circles, branch, arm)
        psi = _nearest_in_intervals(psi_ref, intervals, psi_margin)
        if psi is None:
            continue
        c = _circle_of(circles, branch)
        q = _branch_ok(c, psi, branch, arm)
        if q is None:
            continue
        psi, q = _refine(c, branch, psi, q, q_ref, arm, intervals, refine_iterations)
        dist = float(np.sum((q - q_ref) ** 2))
        if branch == ref_branch:
            return IkResult(q, psi, branch, False, "")
        if best is None or dist < best[0]:
            best = (dist, q, psi, branch)
    if best is None:
        raise UnreachablePose(
            "no in-limit solution for this pose on any branch and any elbow angle"
        )
    _, q, psi, branch = best
    return IkResult(
        q,
        psi,
        branch,
        True,
        f"joint limits exclude the reference branch {ref_branch} for this pose; switched to"
        f" {branch}",
    )


def _refine(circle, branch, psi, q, q_ref, arm, intervals, iterations):
    """Newton steps on f(psi) = |q(psi) - q_ref|^2, staying in limits."""
    h = 1e-5
    for _ in range(iterations):
        q_plus = _branch_ok(circle, psi + h, branch, arm)
        q_minus = _branch_ok(circle, psi - h, branch, arm)
        if q_plus is None or q_minus is None:
            break
        f0 = np.sum((q - q_ref) ** 2)
        fp, fm = np.sum((q_plus - q_ref) ** 2), np.sum((q_minus - q_ref) ** 2)
        d1, d2 = (fp - fm) / (2 * h), (fp - 2 * f0 + fm) / (h * h)
        if d2 <= 1e-12 or abs(d1) < 1e-14:
            break
        step = max(-0.2, min(0.2, -d1 / d2))
        candidate = _wrap(psi + step)
        q_new = _branch_ok(circle, candidate, branch, arm)
        if q_new is None or np.sum((q_new - q_ref) ** 2) >= f0:
            break
        psi, q = candidate, q_new
    return psi, q


# -----------------------------------------------------------------------------------------------
# differential


def jacobian(q, point=None, *, model: ArmModel) -> np.ndarray:
    """Geometric Jacobian (6x7) of a point fixed in frame 7, in the base frame.

    Linear rows first, then angular; ``point`` in frame-7 coordinates, default its origin.
    """
    R, o = frame_arrays(q, model)
    p = _point_in_base(R[N_JOINTS], o[N_JOINTS], point)
    z, d = R[:7, :, 2], p - o[:7]  # each joint's axis, and its origin's offset to the point
    J = np.empty((6, 7))
    J[0] = z[:, 1] * d[:, 2] - z[:, 2] * d[:, 1]  # z_i x (p - o_i), row by row
    J[1] = z[:, 2] * d[:, 0] - z[:, 0] * d[:, 2]
    J[2] = z[:, 0] * d[:, 1] - z[:, 1] * d[:, 0]
    J[3:] = z.T
    return J


def _point_in_base(R7: np.ndarray, o7: np.ndarray, point) -> np.ndarray:
    """Return a point given in frame 7 (default: its origin) in the base frame."""
    if point is None:
        return o7
    return (make_transform(R7, o7) @ np.append(np.asarray(point, dtype=float), 1.0))[:3]


def jacobian_derivative(q, qd, point=None, *, model: ArmModel) -> np.ndarray:
    """Time derivative dJ/dt (6x7) of :func:`jacobian` along joint velocity qd."""
    R, origins = frame_arrays(q, model)
    qd = _check_q(qd)
    p = _point_in_base(R[N_JOINTS], origins[N_JOINTS], point)
    z = [R[i][:, 2] for i in range(8)]
    o = list(origins)
    omega = [np.zeros(3)]  # angular velocity of frame i
    for i in range(7):
        omega.append(omega[i] + z[i] * qd[i])
    o_dot = [np.zeros(3)]
    for i in range(1, 8):
        o_dot.append(o_dot[i - 1] + cross3(omega[i], o[i] - o[i - 1]))
    p_dot = o_dot[7] + cross3(omega[7], p - o[7])
    Jd = np.zeros((6, 7))
    for i in range(7):
        z_dot = cross3(omega[i], z[i])
        Jd[:3, i] = cross3(z_dot, p - o[i]) + cross3(z[i], p_dot - o_dot[i])
        Jd[3:, i] = z_dot
    return Jd


def arm_angle_gradient(q, model: ArmModel, step: float = 1e-6) -> np.ndarray:
    """Return d psi / d q (7,) by central differences of :func:`arm_angle`."""
    q = _check_q(q)
    grad = np.zeros(7)
    for i in range(7):
        dq = np.zeros(7)
        dq[i] = step
        grad[i] = _wrap(arm_angle(q + dq, model) - arm_angle(q - dq, model)) / (2 * step)
    return grad


def joint_rates(
    q, twist, twist_dot=None, qd=None, point=None, psi_rate: float = 0.0, *, model: ArmModel
) -> tuple[np.ndarray, np.ndarray]:
    """Joint velocity and acceleration that realise a Cartesian twist and its derivative.

    The twist (v, w) is taken at ``point`` while the elbow angle changes at ``psi_rate`` (0 holds
    psi): the augmented Jacobian [J; dpsi/dq].

    Returns (qd, qdd); qdd uses the supplied ``qd`` (default: the computed one) for the dJ/dt q_dot
    term. Raises :class:`SingularConfiguration` when the augmented Jacobian is singular.
    """
    q = _check_q(q)
    twist = np.asarray(twist, dtype=float)
    if twist.shape != (6,) or not np.all(np.isfinite(twist)):
        raise InvalidInput("twist must be 6 finite numbers (v then w)")
    J = jacobian(q, point, model=model)
    g = arm_angle_gradient(q, model)
    J_aug = np.vstack((J, g))
    if np.linalg.cond(J_aug) > 1e8:
        raise SingularConfiguration("augmented Jacobian is singular at this configuration")
    rates = np.linalg.solve(J_aug, np.append(twist, psi_rate))
    if twist_dot is None:
        return rates, np.zeros(7)
    twist_dot = np.asarray(twist_dot, dtype=float)
    qd_used = rates if qd is None else _check_q(qd)
    Jd = jacobian_derivative(q, qd_used, point, model=model)
    h = 1e-6
    g_dot = (
        arm_angle_gradient(q + h * qd_used, model) - arm_angle_gradient(q - h * qd_used, model)
    ) / (2 * h)
    rhs = np.append(twist_dot - Jd @ qd_used, -g_dot @ qd_used)
    return rates, np.linalg.solve(J_aug, rhs)


def joint_rates_along(
    T,
    velocity,
    acceleration,
    psi: float,
    branch: Branch,
    h: float = 2e-3,
    *,
    model: ArmModel,
    angular_velocity=None,
    angular_acceleration=None,
    point=None,
) -> tuple[np.ndarray, np.ndarray]:
    """Joint velocity and acceleration of an IK branch along a moving target.

    Joint velocity and acceleration (rad/s, rad/s^2) of the IK solution on ``branch`` at elbow
    angle ``psi`` as the frame-7 target T moves rigidly: the point ``point`` (frame-7 coordinates,
    m; default its origin) with ``velocity`` and ``acceleration`` (m/s, m/s^2, base frame), the
    frame turning at ``angular_velocity`` with ``angular_acceleration`` (rad/s, rad/s^2, base
    frame; default 0: orientation held). By central differences of the closed-form IK over +-h
    seconds; psi is held, as :func:`joint_rates` does with its augmented Jacobian, at a fraction of
    its cost (three closed-form solutions). Raises KinematicsError when the neighbouring poses have
    no solution on that branch.
    """
    arm = model
    T = _check_pose(T)
    zero = np.zeros(3)
    # contiguous, so that the kernel has one compiled signature (a frame's column, e.g. a grasp
    # point, is a strided view: another type to numba, compiled or loaded at its first call)
    contiguous = np.ascontiguousarray
    v = contiguous(velocity, dtype=float)
    a = contiguous(acceleration, dtype=float)
    w = zero if angular_velocity is None else contiguous(angular_velocity, dtype=float)
    alpha = zero if angular_acceleration is None else contiguous(angular_acceleration, float)
    r = zero if point is None else contiguous(point, dtype=float)
    qd, qdd = np.empty(7), np.empty(7)
    status = ikk.rates_along(
        T,
        v,
        a,
        w,
        alpha,
        r,
        arm.ik_array,
        float(psi),
        branch.elbow,
        branch.shoulder,
        branch.wrist,
        h,
        qd,
        qdd,
    )
    if status != ikk.OK:
        error, reason = _STATUS_ERRORS[status]
        raise error(reason)
    return qd, qdd
