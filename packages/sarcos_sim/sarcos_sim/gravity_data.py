"""Static-torque data from the simulated arm for gravity identification.

``geograsp calibrate collect-torques``.

The "true" arm differs from the configured one in its link masses and centres of mass, so that
identification has something to find. For each random configuration within the joint limits, the
torques that hold the PyBullet arm static are read (inverse dynamics at zero velocity and
acceleration, what a static experiment measures once the arm has settled) and torque-sensor noise
is added. Units: rad, N m.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from geograsp_core.arm_model import N_JOINTS, ArmModel, LinkInertia
from geograsp_core.object_motion import Polynomial2Motion
from geograsp_core.scenario import ObjectSpec

from .cell import SarcosCell


def perturbed_arm(
    arm: ArmModel, rng: np.random.Generator, mass_error: float = 0.15, com_error: float = 0.02
) -> ArmModel:
    """Return the arm with each link's mass and centre of mass perturbed at random."""
    links = tuple(
        LinkInertia(
            max(0.05, link.mass * (1.0 + rng.normal(0.0, mass_error))),
            link.com + rng.normal(0.0, com_error, 3),
            link.inertia,
        )
        for link in arm.links
    )
    return dataclasses.replace(arm, links=links)


def collect_static_torques(
    true_arm: ArmModel,
    poses: int,
    rng: np.random.Generator,
    noise: float = 0.05,
    limit_margin: float = math.radians(5.0),
) -> tuple[np.ndarray, np.ndarray]:
    """Return (Q, TAU): poses (poses, joints) rad and holding torques N m of ``true_arm``."""
    far_away = Polynomial2Motion(np.array([5.0, 5.0, 0.0]), np.zeros(3), np.zeros(3), end_time=1e9)
    ball = ObjectSpec("sphere", 0.0508, (0.1, 0.1, 0.1), 0.3, 0.1, 1.0, {})
    cell = SarcosCell(true_arm, ball, far_away)
    try:
        Q = rng.uniform(
            true_arm.lower + limit_margin, true_arm.upper - limit_margin, size=(poses, N_JOINTS)
        )
        TAU = np.array([cell.static_torques(q) for q in Q])
        TAU += rng.normal(0.0, noise, (poses, N_JOINTS))
    finally:
        cell.close()
    return Q, TAU
