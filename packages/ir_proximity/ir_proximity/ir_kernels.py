"""Compiled kernels of the fingertip IR readings (numba, cached on disk).

Each sensor's ray against the object (sphere, box, cylinder: :mod:`ir_proximity.ray_geometry`) and
the physical sensor law (:mod:`ir_proximity.sensor_physics`), for all sensors of one sample in one
call. Each mirrors its documented Python counterpart and is tested against it.

Shapes: ``SPHERE`` (``radius``), ``BOX`` (edge lengths ``size`` in the object frame), ``CYLINDER``
(``radius``, ``length`` along the object's z axis). Units: m, rad, V.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from geograsp_core.kinematics_kernels import frames

SPHERE, BOX, CYLINDER = 0, 1, 2
SHAPES = {"ball": SPHERE, "box": BOX, "cylinder": CYLINDER}


@njit(cache=True)
def _incidence(dx, dy, dz, nx, ny, nz):
    norm = math.sqrt(nx * nx + ny * ny + nz * nz)
    c = -(dx * nx + dy * ny + dz * nz) / norm
    return math.acos(max(-1.0, min(1.0, c)))


@njit(cache=True)
def ray_sphere(o, d, centre, radius):
    """(distance, incidence) along the unit ray o + t d to a sphere; (inf, nan) when it misses."""
    ox, oy, oz = o[0] - centre[0], o[1] - centre[1], o[2] - centre[2]
    b = ox * d[0] + oy * d[1] + oz * d[2]
    c = ox * ox + oy * oy + oz * oz - radius * radius
    disc = b * b - c
    if disc < 0.0:
        return math.inf, math.nan
    root = math.sqrt(disc)
    t = -b - root
    if t < 0.0:
        if -b + root < 0.0:
            return math.inf, math.nan
        return 0.0, 0.0
    hx, hy, hz = (
        o[0] + t * d[0] - centre[0],
        o[1] + t * d[1] - centre[1],
        o[2] + t * d[2] - centre[2],
    )
    return t, _incidence(d[0], d[1], d[2], hx, hy, hz)


@njit(cache=True)
def _to_object(o, d, centre, R, lo, ld):
    for k in range(3):
        lo[k] = (
            R[0, k] * (o[0] - centre[0])
            + R[1, k] * (o[1] - centre[1])
            + R[2, k] * (o[2] - centre[2])
        )
        ld[k] = R[0, k] * d[0] + R[1, k] * d[1] + R[2, k] * d[2]


@njit(cache=True)
def ray_box(o, d, centre, R, size):
    """Box with edge lengths ``size`` centred at ``centre``, orientation R (object to base)."""
    lo, ld = np.empty(3), np.empty(3)
    _to_object(o, d, centre, R, lo, ld)
    t_near, t_far, axis_near = -math.inf, math.inf, -1
    for k in range(3):
        half = size[k] / 2
        if abs(ld[k]) < 1e-15:
            if abs(lo[k]) > half:
                return math.inf, math.nan
            continue
        t1, t2 = (-half - lo[k]) / ld[k], (half - lo[k]) / ld[k]
        if t1 > t2:
            t1, t2 = t2, t1
        if t1 > t_near:
            t_near, axis_near = t1, k
        t_far = min(t_far, t2)
        if t_near > t_far:
            return math.inf, math.nan
    if t_far < 0.0:
        return math.inf, math.nan
    if t_near < 0.0:
        return 0.0, 0.0
    n = np.zeros(3)
    n[axis_near] = -math.copysign(1.0, ld[axis_near])
    return t_near, _incidence(ld[0], ld[1], ld[2], n[0], n[1], n[2])


@njit(cache=True)
def ray_cylinder(o, d, centre, R, radius, length):
    """Finite cylinder (with caps) along the object's z axis."""
    lo, ld = np.empty(3), np.empty(3)
    _to_object(o, d, centre, R, lo, ld)
    best_t, best_inc = math.inf, math.nan
    a = ld[0] ** 2 + ld[1] ** 2
    if a > 1e-15:
        b = lo[0] * ld[0] + lo[1] * ld[1]
        c = lo[0] ** 2 + lo[1] ** 2 - radius * radius
        disc = b * b - a * c
        if disc >= 0.0:
            t = (-b - math.sqrt(disc)) / a
            if t >= 0.0 and abs(lo[2] + t * ld[2]) <= length / 2:
                best_t = t
                best_inc = _incidence(
                    ld[0], ld[1], ld[2], lo[0] + t * ld[0], lo[1] + t * ld[1], 0.0
                )
    if abs(ld[2]) > 1e-15:
        for cap in (-length / 2, length / 2):
            t = (cap - lo[2]) / ld[2]
            if t >= 0.0 and t < best_t:
                hx, hy = lo[0] + t * ld[0], lo[1] + t * ld[1]
                if hx * hx + hy * hy <= radius * radius:
                    best_t = t
                    best_inc = _incidence(ld[0], ld[1], ld[2], 0.0, 0.0, math.copysign(1.0, cap))
    return best_t, best_inc


@njit(cache=True)
def ideal_voltage(distance, incidence, albedo, law):
    """Return the noise-free output (V).

    ``law`` = (gain, lens_offset, near_field, angle_exponent, saturation, ambient).
    """
    gain, lens, near_field, exponent, saturation, ambient = (
        law[0],
        law[1],
        law[2],
        law[3],
        law[4],
        law[5],
    )
    if not math.isfinite(distance) or not math.isfinite(incidence) or incidence >= math.pi / 2:
        return ambient
    near = 1.0 - math.exp(-((distance / near_field) ** 2))
    signal = albedo * gain * math.cos(incidence) ** exponent * near / (distance + lens) ** 2
    return ambient + saturation * math.tanh(signal / saturation)


@njit(cache=True)
def ball_voltages(origins, axes, centre, radius, albedo, law, angle_lo, angle_hi, out):
    """Noise-free voltages (V) of the sensors for a ball at ``centre`` (frame 7).

    Noise-free voltages (V) of the sensors (origins, axes (n, 3), frame 7) for a ball at ``centre``
    (frame 7), the incidence clamped to the model's [angle_lo, angle_hi] rad: the physical model's
    prediction the IR localizer inverts. Returns the first sensor whose ray misses, or -1.
    """
    for s in range(origins.shape[0]):
        distance, incidence = ray_sphere(origins[s], axes[s], centre, radius)
        if not math.isfinite(distance):
            return s
        incidence = min(max(incidence, angle_lo), angle_hi)
        out[s] = ideal_voltage(distance, incidence, albedo, law)
    return -1


LOCATED, RAY_MISSED, NOT_CONVERGED, NOT_DETERMINED = 0, 1, 2, 3  # :func:`locate_ball` status


@njit(cache=True)
def _gauss_newton(origins, axes, voltages, model, iterations, tol, centre, J):
    """Damped Gauss-Newton on the ball's (x, y) in frame 7 from ``centre`` (its z held).

    ``model``: (radius, albedo, law, angle_lo, angle_hi) of :func:`ball_voltages`. Moves
    ``centre`` and leaves the last forward-difference Jacobian (n, 2) in ``J``. Returns (status,
    sensor): LOCATED once a step is under ``tol`` m, RAY_MISSED (and the sensor), NOT_CONVERGED.
    """
    radius, albedo, law, angle_lo, angle_hi = model
    n = origins.shape[0]
    h = 1e-5
    predicted = np.empty(n)
    shifted = np.empty(n)
    r = np.empty(n)
    trial = np.empty(3)
    for _ in range(iterations):
        missed = ball_voltages(
            origins, axes, centre, radius, albedo, law, angle_lo, angle_hi, predicted
        )
        if missed >= 0:
            return RAY_MISSED, missed
        for s in range(n):
            r[s] = predicted[s] - voltages[s]
        for j in range(2):
            for k in range(3):
                trial[k] = centre[k]
            trial[j] += h
            missed = ball_voltages(
                origins, axes, trial, radius, albedo, law, angle_lo, angle_hi, shifted
            )
            if missed >= 0:
                return RAY_MISSED, missed
            for s in range(n):
                J[s, j] = (shifted[s] - voltages[s] - r[s]) / h
        a00 = a01 = a11 = g0 = g1 = 0.0
        for s in range(n):
            a00 += J[s, 0] * J[s, 0]
            a01 += J[s, 0] * J[s, 1]
            a11 += J[s, 1] * J[s, 1]
            g0 += J[s, 0] * r[s]
            g1 += J[s, 1] * r[s]
        damping = 1e-9 * max(1.0, a00 + a11)
        b00, b11 = a00 + damping, a11 + damping
        det = b00 * b11 - a01 * a01
        step0 = -(b11 * g0 - a01 * g1) / det
        step1 = -(b00 * g1 - a01 * g0) / det
        norm = math.sqrt(step0 * step0 + step1 * step1)
        if norm > 0.01:  # at most 1 cm per iteration: stay on the ball
            step0 *= 0.01 / norm
            step1 *= 0.01 / norm
        centre[0] += step0
        centre[1] += step1
        if norm < tol:
            return LOCATED, -1
    return NOT_CONVERGED, -1


@njit(cache=True)
def _located_covariance(
    origins, axes, model, J, centre, noise_sigma, height_sigma, axis_sigma, covariance
):
    """Fill the located ball's covariance (3, 3): sigma_v^2 (J^T J)^-1 J^T, and more.

    The effect of a ``height_sigma`` error on the readings added across the axis, ``axis_sigma``
    along it. Returns (status, sensor): LOCATED, RAY_MISSED (and the sensor) or NOT_DETERMINED.
    """
    radius, albedo, law, angle_lo, angle_hi = model
    n = origins.shape[0]
    predicted = np.empty(n)
    shifted = np.empty(n)
    trial = np.empty(3)
    # what a height error of height_sigma does to the readings (a finite step: at the sensors'
    # plane the first derivative is zero and the effect is of second order)
    for k in range(3):
        trial[k] = centre[k]
    trial[2] += height_sigma
    missed = ball_voltages(origins, axes, trial, radius, albedo, law, angle_lo, angle_hi, shifted)
    if missed >= 0:
        return RAY_MISSED, missed
    missed = ball_voltages(
        origins, axes, centre, radius, albedo, law, angle_lo, angle_hi, predicted
    )
    if missed >= 0:
        return RAY_MISSED, missed
    a00 = a01 = a11 = 0.0
    for s in range(n):
        a00 += J[s, 0] * J[s, 0]
        a01 += J[s, 0] * J[s, 1]
        a11 += J[s, 1] * J[s, 1]
    det = a00 * a11 - a01 * a01
    if det == 0.0 or not math.isfinite(det):
        return NOT_DETERMINED, -1
    G = np.empty((2, n))  # (J^T J)^-1 J^T
    for s in range(n):
        G[0, s] = (a11 * J[s, 0] - a01 * J[s, 1]) / det
        G[1, s] = (a00 * J[s, 1] - a01 * J[s, 0]) / det
    var = noise_sigma * noise_sigma
    for i in range(3):
        for j in range(3):
            covariance[i, j] = 0.0
    for i in range(2):
        for j in range(2):
            total = 0.0
            for s in range(n):
                dzs = shifted[s] - predicted[s]
                for t in range(n):
                    dzt = shifted[t] - predicted[t]
                    noise = dzs * dzt + (var if s == t else 0.0)
                    total += G[i, s] * noise * G[j, t]
            covariance[i, j] = total
    if not (
        math.isfinite(covariance[0, 0] + covariance[0, 1] + covariance[1, 1])
        and covariance[0, 0] > 0
        and covariance[1, 1] > 0
    ):
        return NOT_DETERMINED, -1
    covariance[2, 2] = axis_sigma * axis_sigma
    return LOCATED, -1


@njit(cache=True)
def locate_ball(
    origins,
    axes,
    voltages,
    guess,
    radius,
    albedo,
    law,
    angle_lo,
    angle_hi,
    iterations,
    tol,
    noise_sigma,
    height_sigma,
    axis_sigma,
    centre,
    covariance,
):
    """Locate a ball in frame 7 from the sensors' voltages with the physical model.

    :meth:`ir_proximity.hand_localization.BallInHandLocalizer.locate` compiled: damped
    Gauss-Newton on (x, y) from ``guess`` (its z held), a forward-difference Jacobian, steps of at
    most 1 cm, then the covariance sigma_v^2 (J^T J)^-1 J^T with the effect of a ``height_sigma``
    error on the readings added across the axis and ``axis_sigma`` along it. Fills ``centre`` (3,)
    and ``covariance`` (3, 3). Returns (status, sensor): LOCATED, RAY_MISSED (and the sensor whose
    ray missed), NOT_CONVERGED or NOT_DETERMINED.
    """
    n = origins.shape[0]
    J = np.empty((n, 2))
    for k in range(3):
        centre[k] = guess[k]
    model = (radius, albedo, law, angle_lo, angle_hi)
    status, missed = _gauss_newton(origins, axes, voltages, model, iterations, tol, centre, J)
    if status != LOCATED:
        return status, missed
    return _located_covariance(
        origins, axes, model, J, centre, noise_sigma, height_sigma, axis_sigma, covariance
    )


@njit(cache=True)
def readings(
    q,
    dh,
    sensors,
    shape,
    centre,
    R,
    size,
    radius,
    length,
    albedo,
    law,
    limits,
    noise,
    volts,
    in_range,
    flange,
):
    """Every sensor's reading at joints q.

    ``sensors`` (n, 4, 4) their frames in DH frame 7 (axis +z); ``law`` as :func:`ideal_voltage`;
    ``limits`` = (electrical min, max, min range, max range); ``noise`` (n,) V added to each. Fills
    ``volts``, ``in_range`` (n,) and ``flange`` (4, 4), the pose of frame 7.
    """
    Rf = np.empty((8, 3, 3))
    of = np.empty((8, 3))
    frames(q, dh, Rf, of)
    for r in range(3):
        for c in range(3):
            flange[r, c] = Rf[7, r, c]
        flange[r, 3] = of[7, r]
        flange[3, r] = 0.0
    flange[3, 3] = 1.0
    o = np.empty(3)
    d = np.empty(3)
    saturation, ambient = law[4], law[5]
    for s in range(sensors.shape[0]):
        for r in range(3):
            o[r] = (
                of[7, r]
                + Rf[7, r, 0] * sensors[s, 0, 3]
                + Rf[7, r, 1] * sensors[s, 1, 3]
                + Rf[7, r, 2] * sensors[s, 2, 3]
            )
            d[r] = (
                Rf[7, r, 0] * sensors[s, 0, 2]
                + Rf[7, r, 1] * sensors[s, 1, 2]
                + Rf[7, r, 2] * sensors[s, 2, 2]
            )
        if shape == SPHERE:
            distance, incidence = ray_sphere(o, d, centre, radius)
        elif shape == BOX:
            distance, incidence = ray_box(o, d, centre, R, size)
        else:
            distance, incidence = ray_cylinder(o, d, centre, R, radius, length)
        v = ideal_voltage(distance, incidence, albedo, law) + noise[s]
        v = min(max(v, limits[0]), limits[1])
        volts[s] = v
        in_range[s] = (limits[2] <= distance <= limits[3]) and v < ambient + 0.98 * saturation


def warm_up() -> None:
    """Compile (or load from the on-disk cache) every kernel of this module."""
    dh = np.zeros((4, 7))
    dh[2] = 1.0
    sensors = np.tile(np.eye(4), (3, 1, 1))
    law = np.array([3e-4, 0.004, 0.003, 2.0, 4.8, 0.05])
    limits = np.array([0.0, 5.0, 0.005, 0.1])
    ball_voltages(
        np.zeros((3, 3)),
        np.tile(np.array([0.0, 0.0, 1.0]), (3, 1)),
        np.array([0.0, 0.0, 0.1]),
        0.05,
        1.0,
        law,
        0.0,
        0.6,
        np.empty(3),
    )
    locate_ball(
        np.zeros((3, 3)),
        np.tile(np.array([0.0, 0.0, 1.0]), (3, 1)),
        np.ones(3),
        np.array([0.0, 0.0, 0.1]),
        0.05,
        1.0,
        law,
        0.0,
        0.6,
        15,
        1e-7,
        1e-3,
        5e-3,
        1.0,
        np.empty(3),
        np.empty((3, 3)),
    )
    for shape in (SPHERE, BOX, CYLINDER):
        readings(
            np.zeros(7),
            dh,
            sensors,
            shape,
            np.array([0.0, 0.0, 1.0]),
            np.eye(3),
            np.ones(3),
            0.05,
            0.1,
            1.0,
            law,
            limits,
            np.zeros(3),
            np.empty(3),
            np.empty(3, dtype=np.bool_),
            np.empty((4, 4)),
        )
