"""Compiled kernels of the estimator's filter bank (numba, cached on disk).

The equations of filterpy's KalmanFilter.predict/update for a bank of 9-state constant-acceleration
filters measured in position, evaluated for every filter of the bank in one call.

The state of filter f is x[f] = [x, vx, ax, y, vy, ay, z, vz, az] (base frame, m, s), its
covariance P[f] (9x9). A measurement is a position z (3,) with covariance R (3x3).
:func:`predict_update` predicts every filter over dt with the shared transition F and each one's
process noise Q[f], gates the measurement on filter ``gate_filter`` (squared Mahalanobis distance
of its innovation against ``gate``), and when it passes updates every filter (Joseph form) and
returns each filter's normalized innovation squared. Checked against filterpy to 1e-10 in the
tests.
"""

from __future__ import annotations

import numpy as np
from numba import njit

POS = (0, 3, 6)


@njit(cache=True, fastmath=False)
def _inv3(S, out):
    """Invert the symmetric positive definite 3x3 S into ``out`` (cofactors).

    Returns False when singular.
    """
    a, b, c = S[0, 0], S[0, 1], S[0, 2]
    d, e, f = S[1, 0], S[1, 1], S[1, 2]
    g, h, i = S[2, 0], S[2, 1], S[2, 2]
    c00 = e * i - f * h
    c01 = -(d * i - f * g)
    c02 = d * h - e * g
    det = a * c00 + b * c01 + c * c02
    if not (abs(det) > 0.0):
        return False
    inv = 1.0 / det
    out[0, 0] = c00 * inv
    out[1, 0] = c01 * inv
    out[2, 0] = c02 * inv
    out[0, 1] = -(b * i - c * h) * inv
    out[1, 1] = (a * i - c * g) * inv
    out[2, 1] = -(a * h - b * g) * inv
    out[0, 2] = (b * f - c * e) * inv
    out[1, 2] = -(a * f - c * d) * inv
    out[2, 2] = (a * e - b * d) * inv
    return True


@njit(cache=True)
def _product(A, B, out):
    """Fill ``out`` (9, 9) with the matrix product A B (each 9 x 9)."""
    for r in range(9):
        for c in range(9):
            s = 0.0
            for k in range(9):
                s += A[r, k] * B[k, c]
            out[r, c] = s


@njit(cache=True)
def predict(x, P, F, Q):
    """x[f] <- F x[f]; P[f] <- F P[f] F^T + Q[f] for every filter f (in place)."""
    n = x.shape[0]
    xt = np.empty(9)
    FP = np.empty((9, 9))
    for f in range(n):
        for r in range(9):
            s = 0.0
            for k in range(9):
                s += F[r, k] * x[f, k]
            xt[r] = s
        for r in range(9):
            x[f, r] = xt[r]
        _product(F, P[f], FP)
        for r in range(9):
            for c in range(9):
                s = 0.0
                for k in range(9):
                    s += FP[r, k] * F[c, k]
                P[f, r, c] = s + Q[f, r, c]


@njit(cache=True)
def gate_and_update(x, P, z, R, gate_filter, gate, nis):
    """Gate ``z`` on filter ``gate_filter`` and, if it passes, update every filter (Joseph form).

    Returns (accepted, d2, norm of the gating filter's innovation); ``nis[f]`` receives each
    filter's normalized innovation squared when accepted. A singular innovation covariance rejects
    the sample.
    """
    n = x.shape[0]
    y = np.empty((n, 3))
    SI = np.empty((n, 3, 3))
    S = np.empty((3, 3))
    for f in range(n):
        for r in range(3):
            y[f, r] = z[r] - x[f, 3 * r]
            for c in range(3):
                S[r, c] = P[f, 3 * r, 3 * c] + R[r, c]
        if not _inv3(S, SI[f]):
            return False, np.inf, 0.0
    g = gate_filter
    d2 = 0.0
    for r in range(3):
        for c in range(3):
            d2 += y[g, r] * SI[g, r, c] * y[g, c]
    ynorm = np.sqrt(y[g, 0] ** 2 + y[g, 1] ** 2 + y[g, 2] ** 2)
    if d2 > gate:
        return False, d2, ynorm
    K = np.empty((9, 3))
    A = np.empty((9, 9))
    AP = np.empty((9, 9))
    for f in range(n):
        # K = P H^T SI: P[:, pos] is 9x3
        for r in range(9):
            for c in range(3):
                s = 0.0
                for k in range(3):
                    s += P[f, r, 3 * k] * SI[f, k, c]
                K[r, c] = s
        for r in range(9):
            s = 0.0
            for k in range(3):
                s += K[r, k] * y[f, k]
            x[f, r] += s
        # A = I - K H (H selects x, y, z)
        for r in range(9):
            for c in range(9):
                A[r, c] = 1.0 if r == c else 0.0
            for k in range(3):
                A[r, 3 * k] -= K[r, k]
        _product(A, P[f], AP)
        for r in range(9):
            for c in range(9):
                s = 0.0
                for k in range(9):
                    s += AP[r, k] * A[c, k]
                # + K R K^T
                t = 0.0
                for a in range(3):
                    ka = K[r, a]
                    for b in range(3):
                        t += ka * R[a, b] * K[c, b]
                P[f, r, c] = s + t
        v = 0.0
        for r in range(3):
            for c in range(3):
                v += y[f, r] * SI[f, r, c] * y[f, c]
        nis[f] = v
    return True, d2, ynorm


@njit(cache=True)
def measurement_covariance(C, sigma2, R, W):
    """Symmetrised measurement covariance R and its inverse W.

    R = (C + C^T) / 2 + sigma2 I from the 9 row-major values C (sigma2 I alone when C is not
    finite), and W = R^-1. Returns the mean variance of the three axes, or -1 when R is singular.
    """
    finite = True
    for k in range(9):
        if not np.isfinite(C[k]):
            finite = False
    for r in range(3):
        for c in range(3):
            R[r, c] = 0.5 * (C[3 * r + c] + C[3 * c + r]) if finite else 0.0
        R[r, r] += sigma2
    if not _inv3(R, W):
        return -1.0
    return (R[0, 0] + R[1, 1] + R[2, 2]) / 3.0


@njit(cache=True)
def fuse(x, P, F, Q, C, sigma2, z, gate_filter, gate, nis, R, W):
    """Fuse one sample into the bank in one call.

    :func:`measurement_covariance`, :func:`predict` over the step of ``F`` and ``Q`` (skipped when
    ``F`` is None), then :func:`gate_and_update`.

    Returns (status, d2, innovation norm): status -1 when the covariance is singular (nothing
    changed), 0 gated out (predicted only), 1 accepted.
    """
    if measurement_covariance(C, sigma2, R, W) < 0:
        return -1, np.inf, 0.0
    if F is not None:
        predict(x, P, F, Q)
    accepted, d2, norm = gate_and_update(x, P, z, R, gate_filter, gate, nis)
    return (1 if accepted else 0), d2, norm


def warm_up() -> None:
    """Compile (or load from the on-disk cache) every kernel of this module."""
    x = np.zeros((3, 9))
    P = np.tile(np.eye(9), (3, 1, 1))
    F = np.eye(9)
    predict(x, P, F, np.zeros((3, 9, 9)))
    gate_and_update(x, P, np.zeros(3), np.eye(3), 0, 16.0, np.zeros(3))
    measurement_covariance(np.eye(3).ravel(), 1e-8, np.empty((3, 3)), np.empty((3, 3)))
    Q = np.zeros((3, 9, 9))
    # the estimator calls it with and without a prediction, and without its noise
    for transition, noise in ((F, Q), (None, Q), (None, None)):
        fuse(
            x,
            P,
            transition,
            noise,
            np.eye(3).ravel(),
            1e-8,
            np.zeros(3),
            0,
            16.0,
            np.zeros(3),
            np.empty((3, 3)),
            np.empty((3, 3)),
        )
