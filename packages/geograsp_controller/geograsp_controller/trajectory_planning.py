"""Run a catch controller (geometric or replanning) over a sampled object trajectory.

The common layer under ``geograsp plan``, ``geograsp figures``, the property tests and the
benchmark: :func:`plan` feeds the object's state at each sample to the controller and returns the
desired hand states, the contact (the first crossing of the grasp surface, interpolated between
samples) with the position, velocity and acceleration mismatches there, the Condition 2 margin and
the compute time of every step.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from geograsp_core.surfaces import GraspSurface, PlaneSurface

from .catch_controller import make_controller
from .geometric import (
    GeometricController,
    GeometricControllerError,
    KinematicState,
    PlaneCubicStep,
)


@dataclass
class PlanResult:
    controller: str
    t: np.ndarray  # (N,) s
    position: np.ndarray  # (N, 3) desired hand position, m
    velocity: np.ndarray  # (N, 3) m/s
    acceleration: np.ndarray  # (N, 3) m/s^2
    contact_time: float | None  # s, None if the object never reaches the surface
    position_error: float | None  # |desired - object| at contact, m
    velocity_error: float | None  # m/s
    acceleration_error: float | None  # m/s^2
    condition2_margin: (
        float  # m: geometric: analytic (see geometric.py); replanners: min over samples
    )
    condition2_holds: bool
    step_us: np.ndarray  # compute time of each step, us
    method: str  # how the gains were obtained (geometric) or the prediction model


def plan(name: str, surface: GraspSurface, t, p, v, a, start: KinematicState) -> PlanResult:
    """Desired hand states for object samples, from the robot state ``start``."""
    t = np.asarray(t, dtype=float)
    p, v, a = (np.asarray(x, dtype=float) for x in (p, v, a))
    n = len(t)
    if n < 2:
        raise GeometricControllerError("the trajectory needs at least two samples")
    dt0 = float(t[1] - t[0])
    controller = make_controller(name, surface, dt0)
    obj0 = KinematicState(p[0], v[0], a[0])
    out_p, out_v, out_a = np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((n, 3))
    step_us = np.zeros(n)
    geometric = isinstance(controller, GeometricController)
    if geometric:
        gains = controller.initialize(obj0, start)
        method = gains.method
        fast = (
            PlaneCubicStep(controller)
            if (controller.order == "cubic" and isinstance(surface, PlaneSurface))
            else None
        )
    else:
        controller.initialize(obj0, start)
        method = name
        fast = None
    out_p[0], out_v[0], out_a[0] = start.position, start.velocity, start.acceleration
    for i in range(1, n):
        if fast is not None:
            bi, bdi, bddi = tuple(p[i]), tuple(v[i]), tuple(a[i])
            t0 = time.perf_counter()
            d = fast.step(bi, bdi, bddi)
            step_us[i] = (time.perf_counter() - t0) * 1e6
            out_p[i], out_v[i], out_a[i] = d
            continue
        obj = KinematicState(p[i], v[i], a[i])
        t0 = time.perf_counter()
        d = controller.desired(obj, float(t[i] - t[i - 1]))
        step_us[i] = (time.perf_counter() - t0) * 1e6
        out_p[i], out_v[i], out_a[i] = d.position, d.velocity, d.acceleration
    contact = _contact(surface, t, p, v, a, out_p, out_v, out_a)
    s_obj = np.array([surface.approach(p[i], v[i], a[i])[0] for i in range(n)])
    s_hand = np.array([surface.approach(out_p[i], out_v[i], out_a[i])[0] for i in range(n)])
    before = s_obj > 0
    if geometric:
        holds, margin = controller.gains.condition2_holds, controller.gains.condition2_margin
    else:
        gaps = (s_obj - s_hand)[before]
        margin = float(np.min(gaps)) if gaps.size else math.nan
        holds = bool(gaps.size and np.all(gaps[:-1] > 0))
    return PlanResult(name, t, out_p, out_v, out_a, *contact, margin, holds, step_us[1:], method)


def _contact(surface, t, p, v, a, rp, rv, ra):
    s = np.array([surface.approach(p[i], v[i], a[i])[0] for i in range(len(t))])
    crossing = np.nonzero((s[:-1] > 0) & (s[1:] <= 0))[0]
    if crossing.size == 0:
        return None, None, None, None
    i = int(crossing[0])
    f = s[i] / (s[i] - s[i + 1])

    def lerp(x):
        return x[i] + f * (x[i + 1] - x[i])

    return (
        float(lerp(t)),
        float(np.linalg.norm(lerp(rp) - lerp(p))),
        float(np.linalg.norm(lerp(rv) - lerp(v))),
        float(np.linalg.norm(lerp(ra) - lerp(a))),
    )
