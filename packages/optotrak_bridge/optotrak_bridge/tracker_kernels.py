"""Compiled kernels of the simulated OPTOTRAK (numba, cached on disk).

One sample of the markers on the object's stick and the line-of-sight test against the arm's
capsules. Each mirrors its documented Python counterpart (:mod:`optotrak_bridge.tracker_model`,
:mod:`optotrak_bridge.arm_geometry`) and is tested against it. Units: m.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from geograsp_core import rigid_body_kernels
from geograsp_core.kinematics_kernels import frames


@njit(cache=True)
def sample(
    centre, quat, distances, noise, visible, var_along, var_across, positions, centre_out, cov_out
):
    """Sample the markers along the object's +z axis and locate its centre.

    Markers at ``distances`` along the object's +z axis from ``centre`` (orientation ``quat`` x, y,
    z, w), seen with ``noise`` (n, 3) where ``visible``, NaN elsewhere, into ``positions`` (n, 3);
    the centre located from the first two into ``centre_out`` with its covariance ``cov_out`` (NaN
    unless both are visible). Returns whether the sample is valid.
    """
    x, y, z, w = quat[0], quat[1], quat[2], quat[3]
    ax = 2.0 * (x * z + w * y)
    ay = 2.0 * (y * z - w * x)
    az = 1.0 - 2.0 * (x * x + y * y)
    n = distances.shape[0]
    for k in range(n):
        d = distances[k]
        if visible[k]:
            positions[k, 0] = centre[0] + d * ax + noise[k, 0]
            positions[k, 1] = centre[1] + d * ay + noise[k, 1]
            positions[k, 2] = centre[2] + d * az + noise[k, 2]
        else:
            positions[k, 0] = positions[k, 1] = positions[k, 2] = math.nan
    if not (visible[0] and visible[1]):
        for r in range(3):
            centre_out[r] = math.nan
            for c in range(3):
                cov_out[r, c] = math.nan
        return False
    ux, uy, uz = (
        positions[1, 0] - positions[0, 0],
        positions[1, 1] - positions[0, 1],
        positions[1, 2] - positions[0, 2],
    )
    norm = math.sqrt(ux * ux + uy * uy + uz * uz)
    u = (ux / norm, uy / norm, uz / norm)
    for r in range(3):
        centre_out[r] = positions[0, r] - distances[0] * u[r]
        for c in range(3):
            along = u[r] * u[c]
            cov_out[r, c] = var_along * along + var_across * ((1.0 if r == c else 0.0) - along)
    return True


@njit(cache=True)
def _quaternion(m, out):
    """Write the unit quaternion (x, y, z, w; w >= 0) of rotation matrix m into ``out``.

    As :func:`geograsp_core.transforms.matrix_to_quaternion`.
    """
    trace = m[0, 0] + m[1, 1] + m[2, 2]
    if trace > 0.0:
        s = 2.0 * math.sqrt(trace + 1.0)
        w, x = 0.25 * s, (m[2, 1] - m[1, 2]) / s
        y, z = (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        w, x = (m[2, 1] - m[1, 2]) / s, 0.25 * s
        y, z = (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s
    elif m[1, 1] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        w, x = (m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s
        y, z = 0.25 * s, (m[1, 2] + m[2, 1]) / s
    else:
        s = 2.0 * math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        w, x = (m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s
        y, z = (m[1, 2] + m[2, 1]) / s, 0.25 * s
    if w < 0.0:
        x, y, z, w = -x, -y, -z, -w
    out[0], out[1], out[2], out[3] = x, y, z, w


@njit(cache=True)
def sample_body(
    centre,
    quat,
    model,
    noise,
    visible,
    noise_sigma,
    positions,
    fit_position,
    fit_quaternion,
    pose_covariance,
):
    """Observe every marker of a rigid body and fit its pose.

    The markers of ``model`` (n, 3, object frame: the stick's, then the body's) at the body's
    pose (``centre``, ``quat`` x, y, z, w), seen with ``noise`` (n, 3) where ``visible``, NaN
    elsewhere, into ``positions`` (n, 3); then the rigid fit of
    :func:`geograsp_core.rigid_body_kernels.fit` with ``noise_sigma`` (m) into ``fit_position``,
    ``fit_quaternion`` and ``pose_covariance`` (6, 6). Returns whether the markers fixed the pose.
    """
    norm = math.sqrt(quat[0] ** 2 + quat[1] ** 2 + quat[2] ** 2 + quat[3] ** 2)
    x, y, z, w = quat[0] / norm, quat[1] / norm, quat[2] / norm, quat[3] / norm
    R = np.empty((3, 3))
    R[0, 0], R[0, 1], R[0, 2] = 1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)
    R[1, 0], R[1, 1], R[1, 2] = 2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)
    R[2, 0], R[2, 1], R[2, 2] = 2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)
    for k in range(model.shape[0]):
        for r in range(3):
            if visible[k]:
                positions[k, r] = (
                    centre[r]
                    + R[r, 0] * model[k, 0]
                    + R[r, 1] * model[k, 1]
                    + R[r, 2] * model[k, 2]
                    + noise[k, r]
                )
            else:
                positions[k, r] = math.nan
    rotation = np.empty((3, 3))
    status, _, _ = rigid_body_kernels.fit(
        model, positions, noise_sigma, 1e-3, rotation, fit_position, pose_covariance
    )
    if status != rigid_body_kernels.FITTED:
        return False
    _quaternion(rotation, fit_quaternion)
    return True


@njit(cache=True)
def _segment_distance(p, q, a, b):
    """Shortest distance between segments p-q and a-b (rows of 3; Ericson 5.1.9, non-degenerate).

    In scalars: a small-array expression in a compiled loop allocates, and this runs tens of times
    per line-of-sight test.
    """
    d1x, d1y, d1z = q[0] - p[0], q[1] - p[1], q[2] - p[2]
    d2x, d2y, d2z = b[0] - a[0], b[1] - a[1], b[2] - a[2]
    rx, ry, rz = p[0] - a[0], p[1] - a[1], p[2] - a[2]
    aa = d1x * d1x + d1y * d1y + d1z * d1z
    e = d2x * d2x + d2y * d2y + d2z * d2z
    f = d2x * rx + d2y * ry + d2z * rz
    c = d1x * rx + d1y * ry + d1z * rz
    bb = d1x * d2x + d1y * d2y + d1z * d2z
    denom = aa * e - bb * bb
    s = min(max((bb * f - c * e) / denom, 0.0), 1.0) if denom > 1e-15 else 0.0
    t = (bb * s + f) / e
    if t < 0.0:
        s = min(max(-c / aa, 0.0), 1.0)
    elif t > 1.0:
        s = min(max((bb - c) / aa, 0.0), 1.0)
    t = min(max(t, 0.0), 1.0)
    dx = rx + d1x * s - d2x * t
    dy = ry + d1y * s - d2y * t
    dz = rz + d1z * s - d2z * t
    return math.sqrt(dx * dx + dy * dy + dz * dz)


@njit(cache=True)
def blocked(points, receivers, starts, ends, radii, out):
    """out[i] True where the line from points[i] to any receiver passes through a capsule.

    starts[k]-ends[k] with radius radii[k].
    """
    for i in range(points.shape[0]):
        hit = False
        for j in range(receivers.shape[0]):
            for k in range(starts.shape[0]):
                if _segment_distance(points[i], receivers[j], starts[k], ends[k]) < radii[k]:
                    hit = True
                    break
            if hit:
                break
        out[i] = hit


@njit(cache=True)
def capsules(q, dh, arm_radii, hand_segments, starts, ends):
    """Compute the arm's capsules at joints q (:func:`~optotrak_bridge.arm_geometry.arm_capsules`).

    Into ``starts`` and ``ends`` (3 + k, 3): the base column, shoulder -> elbow, elbow -> wrist
    (radii ``arm_radii``), then the hand's k segments fixed in frame 7 (``hand_segments`` (k, 2,
    3), frame-7 coordinates from the wrist) moved to the base frame.
    """
    R = np.empty((8, 3, 3))
    o = np.empty((8, 3))
    frames(q, dh, R, o)
    for r in range(3):
        starts[0, r], ends[0, r] = 0.0, o[1, r]
        starts[1, r], ends[1, r] = o[1, r], o[3, r]
        starts[2, r], ends[2, r] = o[3, r], o[5, r]
    for k in range(hand_segments.shape[0]):
        for r in range(3):
            for end in range(2):
                point = hand_segments[k, end]
                value = o[5, r] + R[7, r, 0] * point[0] + R[7, r, 1] * point[1]
                value += R[7, r, 2] * point[2]
                if end == 0:
                    starts[3 + k, r] = value
                else:
                    ends[3 + k, r] = value


@njit(cache=True)
def hidden(points, receivers, q, dh, hand_segments, radii, out):
    """out[i] True where points[i]'s line of sight to a receiver is blocked by the arm at q.

    The capsules of :func:`capsules` (``radii``: theirs, the arm's three first) and
    :func:`blocked` in one call.
    """
    count = 3 + hand_segments.shape[0]
    starts = np.empty((count, 3))
    ends = np.empty((count, 3))
    capsules(q, dh, radii, hand_segments, starts, ends)
    blocked(points, receivers, starts, ends, radii, out)


def warm_up() -> None:
    """Compile (or load from the on-disk cache) every kernel of this module."""
    sample(
        np.zeros(3),
        np.array([0.0, 0.0, 0.0, 1.0]),
        np.array([0.15, 0.25]),
        np.zeros((2, 3)),
        np.ones(2, dtype=np.bool_),
        1e-8,
        2e-8,
        np.empty((2, 3)),
        np.empty(3),
        np.empty((3, 3)),
    )
    blocked(
        np.zeros((2, 3)),
        np.ones((3, 3)),
        np.zeros((2, 3)),
        np.ones((2, 3)) * 0.5,
        np.full(2, 0.05),
        np.empty(2, dtype=np.bool_),
    )
    model = np.array([[0.0, 0.0, 0.15], [0.0, 0.0, 0.25], [0.05, 0.0, 0.0]])
    sample_body(
        np.zeros(3),
        np.array([0.0, 0.0, 0.0, 1.0]),
        model,
        np.zeros((3, 3)),
        np.ones(3, dtype=np.bool_),
        1e-4,
        np.empty((3, 3)),
        np.empty(3),
        np.empty(4),
        np.empty((6, 6)),
    )
    dh = np.zeros((4, 7))
    dh[0] = (0.16, 0.0, 0.35, 0.0, 0.32, 0.0, 0.0)  # an arm along z: no segment of zero length
    dh[2] = 1.0
    hidden(
        np.zeros((2, 3)),
        np.ones((3, 3)),
        np.zeros(7),
        dh,
        np.array([[[0.0, 0.0, 0.0], [0.0, 0.0, 0.1]]]),
        np.full(4, 0.05),
        np.empty(2, dtype=np.bool_),
    )
