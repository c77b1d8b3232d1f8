"""Compiled kernel of the rigid-body pose fit (numba, cached on disk).

:func:`fit` is :func:`geograsp_core.rigid_body.fit_pose` (Kabsch's fit of the markers to the
body's marker model and its 6x6 covariance sigma^2 (J^T J)^-1) in one call: the OPTOTRAK model fits
every sample of a body at 1 kHz. It mirrors its Python counterpart and is tested against it.
Units: m, rad.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

FITTED, TOO_FEW, COLLINEAR = 0, 1, 2  # :func:`fit` status


@njit(cache=True)
def fit(model, measured, noise_sigma, collinear_tolerance, rotation, position, covariance):
    """Fit the body's pose: rotation (3, 3), position (3,) and covariance (6, 6) filled.

    ``measured`` (n, 3) rows with a NaN are hidden markers. Returns (status, visible markers, rms
    residual m): FITTED, TOO_FEW (under three visible) or COLLINEAR (the visible markers within
    ``collinear_tolerance`` m of one line).
    """
    n = model.shape[0]
    seen = np.zeros(n, dtype=np.bool_)
    count = 0
    for i in range(n):
        if (
            math.isfinite(measured[i, 0])
            and math.isfinite(measured[i, 1])
            and math.isfinite(measured[i, 2])
        ):
            seen[i] = True
            count += 1
    if count < 3:
        return TOO_FEW, count, math.nan
    m = np.empty((count, 3))
    z = np.empty((count, 3))
    k = 0
    for i in range(n):
        if seen[i]:
            m[k] = model[i]
            z[k] = measured[i]
            k += 1
    mc = np.empty(3)
    zc = np.empty(3)
    for c in range(3):
        mc[c] = m[:, c].mean()
        zc[c] = z[:, c].mean()
    mm = m - mc
    zz = z - zc
    spread = np.linalg.svd(mm, False)[1]
    if spread[1] < collinear_tolerance:
        return COLLINEAR, count, math.nan
    U, _, Vt = np.linalg.svd(mm.T @ zz)
    D = np.eye(3)
    D[2, 2] = np.sign(np.linalg.det(Vt.T @ U.T))
    R = Vt.T @ D @ U.T
    t = zc - R @ mc
    p = m @ R.T
    total = 0.0
    for i in range(count):
        for c in range(3):
            d = p[i, c] + t[c] - z[i, c]
            total += d * d
    # residual r_i = R m_i + t - z_i; d r_i / d t = I, d r_i / d (fixed-frame rotation) = -[p_i]x
    # with p_i = R m_i, so J^T J = [[n I, -[P]x], [[P]x, sum(|p_i|^2 I - p_i p_i^T)]], P = sum p_i
    P = np.zeros(3)
    for i in range(count):
        P += p[i]
    skew = np.array([[0.0, -P[2], P[1]], [P[2], 0.0, -P[0]], [-P[1], P[0], 0.0]])
    JTJ = np.zeros((6, 6))
    squares = 0.0
    for i in range(count):
        squares += p[i, 0] * p[i, 0] + p[i, 1] * p[i, 1] + p[i, 2] * p[i, 2]
    pp = p.T @ p
    for r in range(3):
        JTJ[r, r] = count
        for c in range(3):
            JTJ[r, 3 + c] = -skew[r, c]
            JTJ[3 + r, c] = skew[r, c]
            JTJ[3 + r, 3 + c] = (squares if r == c else 0.0) - pp[r, c]
    covariance[:, :] = noise_sigma * noise_sigma * np.linalg.inv(JTJ)
    rotation[:, :] = R
    position[:] = t
    return FITTED, count, math.sqrt(total / count)


def warm_up() -> None:
    """Compile (or load from the on-disk cache) every kernel of this module."""
    model = np.array([[0.0, 0.0, 0.1], [0.05, 0.0, 0.0], [0.0, 0.05, 0.0]])
    fit(model, model + 0.01, 1e-4, 1e-3, np.empty((3, 3)), np.empty(3), np.empty((6, 6)))
