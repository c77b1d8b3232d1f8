"""Compiled kernels of the analytic inverse kinematics (numba, cached on disk).

The closed-form solution of one branch at one elbow angle, the elbow angle of a configuration, and
the joint rates along a translating target, and the whole nearest-solution search of
:func:`geograsp_core.kinematics.ik_nearest` (branch search over the closed-form feasible psi
intervals, Newton refinement of psi). They mirror :mod:`geograsp_core.kinematics` (its module
docstring derives the geometry; its Python functions stay the readable reference) and are tested
against it.

``arm`` is (s3, s5, d1): upper arm and forearm lengths and the shoulder height (m). Status codes
are the ``STATUS_*`` constants; the Python side turns them into its typed exceptions.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .arm_model import N_JOINTS
from .kinematics_kernels import frames

# ArmModel.ik_model: the arm's three lengths, the DH table (4 x N_JOINTS), lower and upper limits
_DH_END = 3 + 4 * N_JOINTS
_LOWER_END = _DH_END + N_JOINTS
_UPPER_END = _LOWER_END + N_JOINTS

OK = 0
UNREACHABLE = 1  # wrist out of reach
STRETCHED = 2  # theta_4 = 0 or pi: psi undefined
VERTICAL = 3  # shoulder-wrist line vertical: psi undefined
SHOULDER_SINGULAR = 4  # theta_2 = 0
WRIST_SINGULAR = 5  # theta_6 = 0
OUT_OF_LIMITS = 6  # the solution leaves a joint's limits
NO_SOLUTION = 7  # no in-limit solution on any branch at any elbow angle
POSE_NOT_FINITE = 8  # the target has a NaN or inf entry
POSE_NOT_RIGID = 9  # the target's rotation is not a proper rotation
JOINTS_NOT_FINITE = 10  # the reference configuration has a NaN or inf entry
SINGULAR_SIN = 1e-9
VERTICAL_TOLERANCE = 1e-9
TWO_PI = 2.0 * math.pi


@njit(cache=True)
def pose_status(T):
    """Status of a target transform: 0 rigid, 1 not finite, 2 not a proper rotation.

    0 for a finite rigid transform (rotation orthonormal to 1e-6, determinant positive), 1 when an
    entry is not finite, 2 when the rotation is not a proper rotation.
    """
    for r in range(4):
        for c in range(4):
            if not np.isfinite(T[r, c]):
                return 1
    worst = 0.0
    for r in range(3):
        for c in range(3):
            dot = T[0, r] * T[0, c] + T[1, r] * T[1, c] + T[2, r] * T[2, c]
            worst = max(worst, abs(dot - (1.0 if r == c else 0.0)))
    det = (
        T[0, 0] * (T[1, 1] * T[2, 2] - T[1, 2] * T[2, 1])
        - T[0, 1] * (T[1, 0] * T[2, 2] - T[1, 2] * T[2, 0])
        + T[0, 2] * (T[1, 0] * T[2, 1] - T[1, 1] * T[2, 0])
    )
    return 2 if worst > 1e-6 or det < 0 else 0


@njit(cache=True)
def _euler(coeffs, sp, cp, sign, out, first):
    """Z-Y-Z Euler angles of a group from its entries affine in psi.

    Angles (first, middle, last) of a Z-Y-Z group Rz(a) Ry(-b) Rz(c) from its entries affine in
    psi: ``coeffs`` (5, 3) rows X22, X12, X02, X21, X20 as (a, b, c) with X = a sin + b cos + c.
    False if singular.
    """
    x22 = coeffs[0, 0] * sp + coeffs[0, 1] * cp + coeffs[0, 2]
    x12 = coeffs[1, 0] * sp + coeffs[1, 1] * cp + coeffs[1, 2]
    x02 = coeffs[2, 0] * sp + coeffs[2, 1] * cp + coeffs[2, 2]
    x21 = coeffs[3, 0] * sp + coeffs[3, 1] * cp + coeffs[3, 2]
    x20 = coeffs[4, 0] * sp + coeffs[4, 1] * cp + coeffs[4, 2]
    middle = sign * math.acos(max(-1.0, min(1.0, x22)))
    s = math.sin(middle)
    if abs(s) < SINGULAR_SIN:
        return False
    out[first] = math.atan2(-x12 / s, -x02 / s)
    out[first + 1] = middle
    out[first + 2] = math.atan2(-x21 / s, x20 / s)
    return True


@njit(cache=True)
def _circle_reference(n0, n1, n2):
    """Return the elbow circle's direction at psi = 0 for the shoulder-wrist axis n (unit).

    n's perpendicular in the vertical plane through n, unit: (found, x, y, z); not found when n is
    vertical (within ``VERTICAL_TOLERANCE``), where psi has no reference.
    """
    rx, ry, rz = -n2 * n0, -n2 * n1, 1.0 - n2 * n2
    norm = math.sqrt(rx * rx + ry * ry + rz * rz)
    if norm < VERTICAL_TOLERANCE:
        return False, 0.0, 0.0, 0.0
    return True, rx / norm, ry / norm, rz / norm


@njit(cache=True)
def _rotation_parts(n0, n1, n2):
    """Return Rot(n, psi) = sin(psi) parts[0] + cos(psi) parts[1] + parts[2] (3, 3, 3), unit n."""
    n = (n0, n1, n2)
    parts = np.empty((3, 3, 3))
    for i in range(3):
        for j in range(3):
            nn = n[i] * n[j]
            parts[1, i, j] = (1.0 if i == j else 0.0) - nn
            parts[2, i, j] = nn
    parts[0, 0, 0] = 0.0
    parts[0, 0, 1] = -n2
    parts[0, 0, 2] = n1
    parts[0, 1, 0] = n2
    parts[0, 1, 1] = 0.0
    parts[0, 1, 2] = -n0
    parts[0, 2, 0] = -n1
    parts[0, 2, 1] = n0
    parts[0, 2, 2] = 0.0
    return parts


@njit(cache=True)
def _circle_tables(parts, R03_0, T, s4, cos4, m, w):
    """Fill the coefficient tables m (shoulder) and w (wrist), (5, 3), of the elbow circle.

    Each column is one part of ``parts`` (sin(psi), cos(psi), constant) applied to R_03 at
    psi = 0 (``R03_0``); ``T``: the target (4x4, frame 7); s4, cos4: theta_4's sine and cosine.
    """
    R = np.empty((3, 3))
    P = np.empty((3, 3))
    for part in range(3):
        for i in range(3):
            for j in range(3):
                R[i, j] = (
                    parts[part, i, 0] * R03_0[0, j]
                    + parts[part, i, 1] * R03_0[1, j]
                    + parts[part, i, 2] * R03_0[2, j]
                )
        # M = R_03 Rx(90 deg)^T: M22 = R21, M12 = R11, M02 = R01, M21 = -R22, M20 = R20
        m[0, part], m[1, part], m[2, part], m[3, part], m[4, part] = (
            R[2, 1],
            R[1, 1],
            R[0, 1],
            -R[2, 2],
            R[2, 0],
        )
        # W = R_34^T R_03^T R_07 with R_34 = Rz(t4) Rx(-90 deg); P = R_03^T R_07
        for k in range(3):
            for j in range(3):
                P[k, j] = R[0, k] * T[0, j] + R[1, k] * T[1, j] + R[2, k] * T[2, j]
        # w rows: (w2[2], w1[2], w0[2], w2[1], w2[0]) with w0 = cos4 P0 + s4 P1, w1 = -P2, w2 = -s4
        # P0 + cos4 P1
        w[0, part] = -s4 * P[0, 2] + cos4 * P[1, 2]
        w[1, part] = -P[2, 2]
        w[2, part] = cos4 * P[0, 2] + s4 * P[1, 2]
        w[3, part] = -s4 * P[0, 1] + cos4 * P[1, 1]
        w[4, part] = -s4 * P[0, 0] + cos4 * P[1, 0]


@njit(cache=True)
def elbow_circle(T, arm, elbow_sign, m, w):
    """Return the psi-independent data of target T (4x4, frame 7) for the sign of theta_4.

    The coefficient tables m (shoulder) and w (wrist), each (5, 3). Returns (status, theta_4).
    """
    s3, s5, d1 = arm[0], arm[1], arm[2]
    px, py, pz = T[0, 3], T[1, 3], T[2, 3] - d1
    length = math.sqrt(px * px + py * py + pz * pz)
    if length > s3 + s5 + 1e-12 or length < abs(s3 - s5) - 1e-12:
        return UNREACHABLE, 0.0
    cos4 = max(-1.0, min(1.0, (length * length - s3 * s3 - s5 * s5) / (2.0 * s3 * s5)))
    sin4 = math.sqrt(max(0.0, 1.0 - cos4 * cos4))
    if sin4 < SINGULAR_SIN:
        return STRETCHED, 0.0
    n0, n1, n2 = px / length, py / length, pz / length
    found, r0x, r0y, r0z = _circle_reference(n0, n1, n2)
    if not found:
        return VERTICAL, 0.0
    r0 = (r0x, r0y, r0z)
    n = (n0, n1, n2)
    p_w = (px, py, pz)
    along = (s3 * s3 - s5 * s5 + length * length) / (2.0 * length)
    radius = math.sqrt(max(0.0, s3 * s3 - along * along))
    u0 = np.empty(3)
    f0 = np.empty(3)
    for k in range(3):
        e = along * n[k] + radius * r0[k]
        u0[k] = e / s3
        f0[k] = (p_w[k] - e) / s5
    parts = _rotation_parts(n0, n1, n2)  # sin(psi), cos(psi) and constant parts of Rot(n, psi)
    s4 = elbow_sign * sin4
    x3 = np.empty(3)
    for k in range(3):
        x3[k] = (cos4 * u0[k] - f0[k]) / s4
    z3 = np.empty(3)
    z3[0] = x3[1] * u0[2] - x3[2] * u0[1]
    z3[1] = x3[2] * u0[0] - x3[0] * u0[2]
    z3[2] = x3[0] * u0[1] - x3[1] * u0[0]
    R03_0 = np.empty((3, 3))
    for i in range(3):
        R03_0[i, 0], R03_0[i, 1], R03_0[i, 2] = x3[i], u0[i], z3[i]
    _circle_tables(parts, R03_0, T, s4, cos4, m, w)
    return OK, math.atan2(s4, cos4)


@njit(cache=True)
def joints(m, w, theta4, psi, shoulder_sign, wrist_sign, out):
    """Compute the joint angles (7,) of a branch at elbow angle psi into ``out``; return status."""
    sp, cp = math.sin(psi), math.cos(psi)
    if not _euler(m, sp, cp, shoulder_sign, out, 0):
        return SHOULDER_SINGULAR
    if not _euler(w, sp, cp, wrist_sign, out, 4):
        return WRIST_SINGULAR
    out[3] = theta4
    return OK


@njit(cache=True)
def into_limits(q, lower, upper, tol):
    """Shift angles by 2 pi where that brings them inside the limits.

    False if a joint stays outside.
    """
    for i in range(N_JOINTS):
        value, lo, hi = q[i], lower[i], upper[i]
        if value < lo - tol and value + TWO_PI <= hi + tol:
            value += TWO_PI
        elif value > hi + tol and value - TWO_PI >= lo - tol:
            value -= TWO_PI
        if value < lo - tol or value > hi + tol:
            return False
        q[i] = value
    return True


@njit(cache=True)
def solve(T, arm, psi, elbow_sign, shoulder_sign, wrist_sign, lower, upper, out):
    """Compute the in-limit solution of one branch at psi (``out`` (7,)); return a status."""
    m = np.empty((5, 3))
    w = np.empty((5, 3))
    status, theta4 = elbow_circle(T, arm, elbow_sign, m, w)
    if status != OK:
        return status
    status = joints(m, w, theta4, psi, shoulder_sign, wrist_sign, out)
    if status != OK:
        return status
    return OK if into_limits(out, lower, upper, 1e-12) else OUT_OF_LIMITS


@njit(cache=True)
def _roots_sin_cos(a, b, c, roots, n):
    """Append the psi in (-pi, pi] with a sin(psi) + b cos(psi) + c = 0 to ``roots``.

    Returns the new count (``n`` on entry).
    """
    amplitude = math.hypot(a, b)
    if amplitude < 1e-14:
        return n
    ratio = -c / amplitude
    if abs(ratio) > 1.0:
        return n
    phase = math.atan2(b, a)
    base = math.asin(ratio)
    for value in (base - phase, math.pi - base - phase):
        roots[n] = math.atan2(math.sin(value), math.cos(value))
        n += 1
    return n


@njit(cache=True)
def _branch_at(m, w, theta4, psi, shoulder, wrist, lower, upper, out):
    """Return whether the branch at psi is regular and within the limits (solution in ``out``)."""
    if joints(m, w, theta4, psi, shoulder, wrist, out) != OK:
        return False
    return into_limits(out, lower, upper, 1e-12)


@njit(cache=True)
def _limit_roots(m, w, shoulder, wrist, lower, upper, roots):
    """Fill ``roots`` with the psi where a joint of the branch reaches a limit; return how many."""
    n = 0
    for group in range(2):
        X = m if group == 0 else w
        sign = shoulder if group == 0 else wrist
        first = 0 if group == 0 else 4
        middle, last = first + 1, first + 2
        for limit in (lower[middle], upper[middle]):  # cos(theta) = X22
            n = _roots_sin_cos(X[0, 0], X[0, 1], X[0, 2] - math.cos(limit), roots, n)
        for limit in (lower[first], upper[first]):  # theta = atan2(-sign X12, -sign X02)
            cl, sl = math.cos(limit), math.sin(limit)
            n = _roots_sin_cos(
                -sign * (X[1, 0] * cl - X[2, 0] * sl),
                -sign * (X[1, 1] * cl - X[2, 1] * sl),
                -sign * (X[1, 2] * cl - X[2, 2] * sl),
                roots,
                n,
            )
        for limit in (lower[last], upper[last]):  # theta = atan2(-sign X21, sign X20)
            cl, sl = math.cos(limit), math.sin(limit)
            n = _roots_sin_cos(
                sign * (-X[3, 0] * cl - X[4, 0] * sl),
                sign * (-X[3, 1] * cl - X[4, 1] * sl),
                sign * (-X[3, 2] * cl - X[4, 2] * sl),
                roots,
                n,
            )
    return n


@njit(cache=True)
def _intervals(m, w, theta4, shoulder, wrist, lower, upper, out, scratch):
    """Fill ``out`` (k, 2) with the branch's feasible psi intervals; return k.

    As :func:`geograsp_core.kinematics._intervals_for`: the limit roots cut the circle of psi
    into arcs, an arc is feasible when its midpoint is, and touching arcs merge (across +-pi too).
    """
    if not (lower[3] - 1e-12 <= theta4 <= upper[3] + 1e-12):
        return 0
    raw = np.empty(24)
    count = _limit_roots(m, w, shoulder, wrist, lower, upper, raw)
    roots = np.sort(np.round(raw[:count], 15))
    unique = 0
    for k in range(count):
        if unique == 0 or roots[k] != roots[unique - 1]:
            roots[unique] = roots[k]
            unique += 1
    if unique == 0:
        if _branch_at(m, w, theta4, 0.0, shoulder, wrist, lower, upper, scratch):
            out[0, 0], out[0, 1] = -math.pi, math.pi
            return 1
        return 0
    k = 0
    for i in range(unique):
        lo = roots[i]
        hi = roots[i + 1] if i + 1 < unique else roots[0] + TWO_PI
        if hi - lo < 1e-12:
            continue
        mid = 0.5 * (lo + hi)
        mid = math.atan2(math.sin(mid), math.cos(mid))
        if not _branch_at(m, w, theta4, mid, shoulder, wrist, lower, upper, scratch):
            continue
        if k and abs(lo - out[k - 1, 1]) < 1e-12:
            out[k - 1, 1] = hi
        else:
            out[k, 0], out[k, 1] = lo, hi
            k += 1
    if k > 1 and abs(out[k - 1, 1] - (out[0, 0] + TWO_PI)) < 1e-12:
        out[0, 0] = out[k - 1, 0] - TWO_PI
        k -= 1
    return k


@njit(cache=True)
def _nearest_psi(psi, intervals, count, margin):
    """Return (found, psi'): the point of the intervals (less ``margin``) nearest psi, mod 2 pi."""
    best, best_dist = 0.0, math.inf
    for i in range(count):
        lo, hi = intervals[i, 0], intervals[i, 1]
        if hi - lo > 2 * margin:
            lo_m, hi_m = lo + margin, hi - margin
        else:
            lo_m = hi_m = (lo + hi) / 2
        for shift in (-TWO_PI, 0.0, TWO_PI):
            p = psi + shift
            candidate = min(max(p, lo_m), hi_m)
            dist = abs(candidate - p)
            if dist < best_dist:
                best, best_dist = math.atan2(math.sin(candidate), math.cos(candidate)), dist
    return best_dist < math.inf, best


@njit(cache=True)
def _distance2(q, q_ref):
    total = 0.0
    for j in range(N_JOINTS):
        d = q[j] - q_ref[j]
        total += d * d
    return total


@njit(cache=True)
def _refine(m, w, theta4, shoulder, wrist, psi, q, q_ref, lower, upper, iterations):
    """Newton steps on f(psi) = |q(psi) - q_ref|^2 within the limits; returns the final psi.

    ``q`` holds the solution at psi on entry and at the returned psi on exit.
    """
    h = 1e-5
    q_plus, q_minus, q_new = np.empty(N_JOINTS), np.empty(N_JOINTS), np.empty(N_JOINTS)
    for _ in range(iterations):
        if not _branch_at(m, w, theta4, psi + h, shoulder, wrist, lower, upper, q_plus):
            break
        if not _branch_at(m, w, theta4, psi - h, shoulder, wrist, lower, upper, q_minus):
            break
        f0 = _distance2(q, q_ref)
        fp, fm = _distance2(q_plus, q_ref), _distance2(q_minus, q_ref)
        d1, d2 = (fp - fm) / (2 * h), (fp - 2 * f0 + fm) / (h * h)
        if d2 <= 1e-12 or abs(d1) < 1e-14:
            break
        step = max(-0.2, min(0.2, -d1 / d2))
        candidate = psi + step
        candidate = math.atan2(math.sin(candidate), math.cos(candidate))
        if not _branch_at(m, w, theta4, candidate, shoulder, wrist, lower, upper, q_new):
            break
        if _distance2(q_new, q_ref) >= f0:
            break
        psi = candidate
        q[:] = q_new
    return psi


@njit(cache=True)
def _search_branches(
    circles_m, circles_w, theta4, branch, psi_ref, psi_margin, q_ref, lower, upper, iterations, out
):
    """Search the branches for the in-limit solution nearest ``q_ref``; :func:`nearest`'s result.

    ``branch``: q_ref's own (elbow, shoulder, wrist), tried first: its in-limit psi nearest
    ``psi_ref`` wins at once; else the nearest solution of the other seven, branch_changed True.
    """
    elbow, shoulder, wrist = branch
    intervals = np.empty((24, 2))
    q = np.empty(N_JOINTS)
    best_q = np.empty(N_JOINTS)
    best_dist, best_psi = math.inf, 0.0
    best_branch = (0, 0, 0)
    for order in range(9):
        if order == 0:
            e, s, w = elbow, shoulder, wrist
        else:
            k = order - 1
            e, s, w = 1 - 2 * (k // 4), 1 - 2 * ((k // 2) % 2), 1 - 2 * (k % 2)
            if e == elbow and s == shoulder and w == wrist:
                continue
        c = 0 if e > 0 else 1
        count = _intervals(circles_m[c], circles_w[c], theta4[c], s, w, lower, upper, intervals, q)
        found, psi = _nearest_psi(psi_ref, intervals, count, psi_margin)
        if not found:
            continue
        if not _branch_at(circles_m[c], circles_w[c], theta4[c], psi, s, w, lower, upper, q):
            continue
        psi = _refine(
            circles_m[c], circles_w[c], theta4[c], s, w, psi, q, q_ref, lower, upper, iterations
        )
        if order == 0:
            return OK, q, psi, e, s, w, False
        dist = _distance2(q, q_ref)
        if dist < best_dist:
            best_dist, best_psi, best_branch = dist, psi, (e, s, w)
            best_q[:] = q
    if best_dist == math.inf:
        return NO_SOLUTION, out, 0.0, elbow, shoulder, wrist, False
    return OK, best_q, best_psi, best_branch[0], best_branch[1], best_branch[2], True


@njit(cache=True)
def nearest(T, model, q_ref, psi_margin, iterations):
    """Find the in-limit solution nearest ``q_ref`` (:func:`~geograsp_core.kinematics.ik_nearest`).

    ``model``: the arm's :attr:`~geograsp_core.arm_model.ArmModel.ik_model`, one array (one
    argument to pass is cheaper than six). Returns (status, q (7,), psi, elbow, shoulder, wrist,
    branch_changed): status OK, an input status (POSE_NOT_FINITE, POSE_NOT_RIGID,
    JOINTS_NOT_FINITE), a reach or singularity status of the target (UNREACHABLE, STRETCHED,
    VERTICAL), or NO_SOLUTION.
    """
    out = np.zeros(N_JOINTS)
    arm, dh = model[:3], model[3:_DH_END].reshape(4, N_JOINTS)
    lower, upper = model[_DH_END:_LOWER_END], model[_LOWER_END:_UPPER_END]
    pose = pose_status(T)
    if pose:
        return POSE_NOT_FINITE if pose == 1 else POSE_NOT_RIGID, out, 0.0, 1, 1, 1, False
    for j in range(N_JOINTS):
        if not math.isfinite(q_ref[j]):
            return JOINTS_NOT_FINITE, out, 0.0, 1, 1, 1, False
    status, psi_ref = arm_angle(q_ref, dh)
    if status != OK:
        psi_ref = 0.0
    elbow = 1 if q_ref[3] >= 0 else -1
    shoulder = 1 if q_ref[1] >= 0 else -1
    wrist = 1 if q_ref[5] >= 0 else -1
    circles_m = np.empty((2, 5, 3))
    circles_w = np.empty((2, 5, 3))
    theta4 = np.empty(2)
    for c in range(2):
        status, theta4[c] = elbow_circle(T, arm, 1 if c == 0 else -1, circles_m[c], circles_w[c])
        if status != OK:
            return status, out, 0.0, elbow, shoulder, wrist, False
    ref = 0 if elbow > 0 else 1
    if _branch_at(
        circles_m[ref], circles_w[ref], theta4[ref], psi_ref, shoulder, wrist, lower, upper, out
    ):
        psi = psi_ref
        if iterations:
            psi = _refine(
                circles_m[ref],
                circles_w[ref],
                theta4[ref],
                shoulder,
                wrist,
                psi,
                out,
                q_ref,
                lower,
                upper,
                iterations,
            )
        return OK, out, psi, elbow, shoulder, wrist, False
    return _search_branches(
        circles_m,
        circles_w,
        theta4,
        (elbow, shoulder, wrist),
        psi_ref,
        psi_margin,
        q_ref,
        lower,
        upper,
        iterations,
        out,
    )


@njit(cache=True)
def arm_angle(q, dh):
    """(status, psi) of configuration q: the elbow's angle about the shoulder-wrist line."""
    R = np.empty((8, 3, 3))
    o = np.empty((8, 3))
    frames(q, dh, R, o)
    lx, ly, lz = o[5, 0] - o[1, 0], o[5, 1] - o[1, 1], o[5, 2] - o[1, 2]
    length = math.sqrt(lx * lx + ly * ly + lz * lz)
    if length < 1e-12:
        return VERTICAL, 0.0
    n0, n1, n2 = lx / length, ly / length, lz / length
    found, r0x, r0y, r0z = _circle_reference(n0, n1, n2)
    if not found:
        return VERTICAL, 0.0
    y0x, y0y, y0z = n1 * r0z - n2 * r0y, n2 * r0x - n0 * r0z, n0 * r0y - n1 * r0x
    vx, vy, vz = o[3, 0] - o[1, 0], o[3, 1] - o[1, 1], o[3, 2] - o[1, 2]
    along = vx * n0 + vy * n1 + vz * n2
    vx, vy, vz = vx - along * n0, vy - along * n1, vz - along * n2
    if math.sqrt(vx * vx + vy * vy + vz * vz) < 1e-12:
        return STRETCHED, 0.0
    return OK, math.atan2(vx * y0x + vy * y0y + vz * y0z, vx * r0x + vy * r0y + vz * r0z)


@njit(cache=True)
def rates_along(
    T,
    velocity,
    acceleration,
    angular_velocity,
    angular_acceleration,
    point,
    arm,
    psi,
    elbow_sign,
    shoulder_sign,
    wrist_sign,
    h,
    qd,
    qdd,
):
    """Joint velocity and acceleration of the branch at psi along a moving frame-7 target.

    The target moves rigidly: the point ``point`` (frame-7 coordinates) with ``velocity`` and
    ``acceleration``, the frame turning at ``angular_velocity`` with ``angular_acceleration``
    (base frame), R(tau) = Exp(w tau + a tau^2 / 2) R. Central differences of the closed form over
    +-h s (psi held). Returns a status (the neighbouring poses may have no solution).
    """
    Tt = T.copy()
    q = np.empty((3, N_JOINTS))
    m = np.empty((5, 3))
    w = np.empty((5, 3))
    p0 = np.empty(3)
    for r in range(3):
        p0[r] = T[r, 3] + T[r, 0] * point[0] + T[r, 1] * point[1] + T[r, 2] * point[2]
    for k in range(3):
        tau = (k - 1) * h
        turn = np.empty(3)
        for r in range(3):
            turn[r] = angular_velocity[r] * tau + 0.5 * angular_acceleration[r] * tau * tau
        E = _exp(turn)
        for r in range(3):
            for c in range(3):
                Tt[r, c] = E[r, 0] * T[0, c] + E[r, 1] * T[1, c] + E[r, 2] * T[2, c]
        for r in range(3):
            moved = p0[r] + velocity[r] * tau + 0.5 * acceleration[r] * tau * tau
            Tt[r, 3] = moved - (Tt[r, 0] * point[0] + Tt[r, 1] * point[1] + Tt[r, 2] * point[2])
        status, theta4 = elbow_circle(Tt, arm, elbow_sign, m, w)
        if status != OK:
            return status
        status = joints(m, w, theta4, psi, shoulder_sign, wrist_sign, q[k])
        if status != OK:
            return status
    for j in range(N_JOINTS):
        d_plus = q[2, j] - q[1, j]
        d_plus = math.atan2(math.sin(d_plus), math.cos(d_plus))
        d_minus = q[1, j] - q[0, j]
        d_minus = math.atan2(math.sin(d_minus), math.cos(d_minus))
        qd[j] = (d_plus + d_minus) / (2 * h)
        qdd[j] = (d_plus - d_minus) / (h * h)
    return OK


@njit(cache=True)
def _exp(v):
    """Return the rotation matrix of the rotation vector v (Rodrigues)."""
    angle = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    R = np.eye(3)
    if angle < 1e-12:
        return R
    x, y, z = v[0] / angle, v[1] / angle, v[2] / angle
    c, s = math.cos(angle), math.sin(angle)
    t = 1.0 - c
    R[0, 0], R[0, 1], R[0, 2] = c + x * x * t, x * y * t - z * s, x * z * t + y * s
    R[1, 0], R[1, 1], R[1, 2] = x * y * t + z * s, c + y * y * t, y * z * t - x * s
    R[2, 0], R[2, 1], R[2, 2] = x * z * t - y * s, y * z * t + x * s, c + z * z * t
    return R


def warm_up() -> None:
    """Compile (or load from the on-disk cache) every kernel of this module."""
    T = np.eye(4)
    T[:3, 3] = (0.4, 0.1, 0.5)
    arm = np.array([0.3467, 0.32004, 0.1628])
    lower, upper = np.full(N_JOINTS, -4.0), np.full(N_JOINTS, 4.0)
    solve(T, arm, 0.3, 1, 1, 1, lower, upper, np.empty(N_JOINTS))
    pose_status(T)
    dh = np.zeros((4, 7))
    dh[2] = 1.0
    arm_angle(np.zeros(N_JOINTS), dh)
    nearest(T, np.concatenate((arm, dh.ravel(), lower, upper)), np.full(N_JOINTS, 0.1), 1e-6, 2)
    zero = np.zeros(3)
    q0, q1 = np.empty(N_JOINTS), np.empty(N_JOINTS)
    rates_along(T, zero, zero, zero, zero, zero, arm, 0.3, 1, 1, 1, 2e-3, q0, q1)
