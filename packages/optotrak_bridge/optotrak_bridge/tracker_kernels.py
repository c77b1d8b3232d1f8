"""Compiled kernels of the simulated OPTOTRAK (numba, cached on disk).

One sample of the markers on the object's stick and the line-of-sight test against the arm's
capsules. Each mirrors its documented Python counterpart (:mod:`optotrak_bridge.tracker_model`,
:mod:`optotrak_bridge.arm_geometry`) and is tested against it. Units: m.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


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
def _segment_distance(p0, p1, q0, q1):
    """Shortest distance between segments p0-p1 and q0-q1 (Ericson 5.1.9; non-degenerate)."""
    d1 = p1 - p0
    d2 = q1 - q0
    r = p0 - q0
    a = d1 @ d1
    e = d2 @ d2
    f = d2 @ r
    c = d1 @ r
    b = d1 @ d2
    denom = a * e - b * b
    s = min(max((b * f - c * e) / denom, 0.0), 1.0) if denom > 1e-15 else 0.0
    t = (b * s + f) / e
    if t < 0.0:
        s = min(max(-c / a, 0.0), 1.0)
    elif t > 1.0:
        s = min(max((b - c) / a, 0.0), 1.0)
    t = min(max(t, 0.0), 1.0)
    dx = p0 + d1 * s - (q0 + d2 * t)
    return math.sqrt(dx @ dx)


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
