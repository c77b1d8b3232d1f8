"""Compiled kernels of the weave fit's least squares (numba, cached on disk).

The normal equations of the polynomial columns (1, u, u^2), the fit with a sinusoid of one
frequency added (5 columns), and the chi-square of the residuals under the samples' inverse
covariances. They mirror :class:`geograsp_controller.weave_fit._Problem` (tested against it).

Shapes: tau, u (n,); Z (n, 3); W (n, 3, 3). A solve is equilibrated by the diagonal with a 1e-12
ridge (nearly collinear columns), by Gaussian elimination with partial pivoting.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def _solve_scaled(G, b, out):
    """Solve out = G^-1 b for a symmetric positive (semi-)definite G (k x k), b (k x 3)."""
    k = G.shape[0]
    scale = np.empty(k)
    for i in range(k):
        scale[i] = math.sqrt(G[i, i]) if G[i, i] > 0 else 1.0
    A = np.empty((k, k + 3))
    for i in range(k):
        for j in range(k):
            A[i, j] = G[i, j] / (scale[i] * scale[j]) + (1e-12 if i == j else 0.0)
        for c in range(3):
            A[i, k + c] = b[i, c] / scale[i]
    for col in range(k):
        pivot = col
        for r in range(col + 1, k):
            if abs(A[r, col]) > abs(A[pivot, col]):
                pivot = r
        if pivot != col:
            for c in range(k + 3):
                A[col, c], A[pivot, c] = A[pivot, c], A[col, c]
        d = A[col, col]
        for r in range(col + 1, k):
            f = A[r, col] / d
            if f != 0.0:
                for c in range(col, k + 3):
                    A[r, c] -= f * A[col, c]
    for c in range(3):
        for i in range(k - 1, -1, -1):
            s = A[i, k + c]
            for j in range(i + 1, k):
                s -= A[i, j] * out[j, c]
            out[i, c] = s / A[i, i]
    for i in range(k):
        for c in range(3):
            out[i, c] /= scale[i]


@njit(cache=True)
def polynomial(u, Z, G, b, coef):
    """Fill the polynomial's normal equations G, b (3, 3) and its coefficients coef (3, 3).

    Returns (residual sum of squares, sum of Z^2).
    """
    n = u.shape[0]
    for i in range(3):
        for j in range(3):
            G[i, j] = 0.0
            b[i, j] = 0.0
    zz = 0.0
    for s in range(n):
        c0, c1, c2 = 1.0, u[s], u[s] * u[s]
        cols = (c0, c1, c2)
        for i in range(3):
            for j in range(3):
                G[i, j] += cols[i] * cols[j]
            for a in range(3):
                b[i, a] += cols[i] * Z[s, a]
        for a in range(3):
            zz += Z[s, a] * Z[s, a]
    _solve_scaled(G, b, coef)
    fit = 0.0
    for i in range(3):
        for a in range(3):
            fit += coef[i, a] * b[i, a]
    return zz - fit, zz


@njit(cache=True)
def sinusoid(tau, u, Z, G3, b3, zz, omega, coef):
    """Coefficients of the polynomial plus one sinusoid, and the residual.

    Coefficients coef (5, 3) of the polynomial plus alpha sin(omega tau) + beta cos(omega tau), and
    the residual sum of squares, from the polynomial's normal equations G3, b3 and sum of Z^2
    ``zz``.
    """
    n = tau.shape[0]
    G = np.zeros((5, 5))
    b = np.zeros((5, 3))
    for i in range(3):
        for j in range(3):
            G[i, j] = G3[i, j]
        for a in range(3):
            b[i, a] = b3[i, a]
    for s in range(n):
        sn, cs = math.sin(omega * tau[s]), math.cos(omega * tau[s])
        c1, c2 = u[s], u[s] * u[s]
        G[0, 3] += sn
        G[1, 3] += c1 * sn
        G[2, 3] += c2 * sn
        G[0, 4] += cs
        G[1, 4] += c1 * cs
        G[2, 4] += c2 * cs
        G[3, 3] += sn * sn
        G[3, 4] += sn * cs
        G[4, 4] += cs * cs
        for a in range(3):
            b[3, a] += sn * Z[s, a]
            b[4, a] += cs * Z[s, a]
    for i in range(3):
        G[3, i] = G[i, 3]
        G[4, i] = G[i, 4]
    G[4, 3] = G[3, 4]
    _solve_scaled(G, b, coef)
    fit = 0.0
    for i in range(5):
        for a in range(3):
            fit += coef[i, a] * b[i, a]
    return zz - fit


@njit(cache=True)
def chi2(tau, u, Z, W, coef, ncoef, omega, recent):
    """Chi-square of the residuals under the inverse covariances W.

    (chi-square of all residuals, of the newest ``recent``) under the inverse covariances W, for
    the model of ``ncoef`` (3: polynomial, 5: with the sinusoid at omega) coefficients.
    """
    n = tau.shape[0]
    total = 0.0
    newest = 0.0
    r = np.empty(3)
    for s in range(n):
        sn = math.sin(omega * tau[s]) if ncoef == 5 else 0.0
        cs = math.cos(omega * tau[s]) if ncoef == 5 else 0.0
        for a in range(3):
            model = coef[0, a] + coef[1, a] * u[s] + coef[2, a] * u[s] * u[s]
            if ncoef == 5:
                model += coef[3, a] * sn + coef[4, a] * cs
            r[a] = Z[s, a] - model
        term = 0.0
        for i in range(3):
            for j in range(3):
                term += r[i] * W[s, i, j] * r[j]
        total += term
        if s >= n - recent:
            newest += term
    return total, newest


def warm_up() -> None:
    """Compile (or load from the on-disk cache) every kernel of this module."""
    tau = -np.linspace(0.0, 0.3, 200)[::-1]
    u = tau / 0.3
    Z = np.stack([np.sin(20 * tau), np.cos(20 * tau), tau], axis=1)
    G, b, coef = np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3))
    _, zz = polynomial(u, Z, G, b, coef)
    coef5 = np.empty((5, 3))
    sinusoid(tau, u, Z, G, b, zz, 20.0, coef5)
    chi2(tau, u, Z, np.tile(np.eye(3), (200, 1, 1)), coef5, 5, 20.0, 20)
