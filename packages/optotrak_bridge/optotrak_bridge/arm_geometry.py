"""The arm as capsules (segments with radii) for line-of-sight tests, from the DH forward kinematics.

Segments in the base frame: base column, shoulder->elbow, elbow->wrist, wrist->palm, palm->finger tips
(as one fat capsule around the hand). Radii follow the URDF's collision capsules (m).
"""
from __future__ import annotations

import numpy as np

from geograsp_controller.arm_model import ArmModel
from geograsp_controller.kinematics import frame_axes

UPPER_ARM_RADIUS = 0.05
FOREARM_RADIUS = 0.04
HAND_RADIUS = 0.085


def arm_capsules(q, arm: ArmModel) -> list[tuple[np.ndarray, np.ndarray, float]]:
    """(start, end, radius) of each capsule in the base frame."""
    f = frame_axes(q, arm)
    shoulder, elbow, wrist = np.array(f[1][1]), np.array(f[3][1]), np.array(f[5][1])
    R7 = np.array(f[7][0])
    palm = wrist + R7 @ arm.hand.palm[:3, 3]
    tips = wrist + R7 @ (arm.hand.palm[:3, 3] + np.array([0.0, 0.0, arm.hand.finger_span]))
    return [
        (np.zeros(3), shoulder, 0.08),
        (shoulder, elbow, UPPER_ARM_RADIUS),
        (elbow, wrist, FOREARM_RADIUS),
        (wrist, palm, FOREARM_RADIUS),
        (palm, tips, HAND_RADIUS),
    ]


def segment_distance(p0: np.ndarray, p1: np.ndarray, q0: np.ndarray, q1: np.ndarray) -> float:
    """Shortest distance between segments p0-p1 and q0-q1 (m)."""
    d1, d2, r = p1 - p0, q1 - q0, p0 - q0
    a, e, f = d1 @ d1, d2 @ d2, d2 @ r
    if a < 1e-15 and e < 1e-15:
        return float(np.linalg.norm(r))
    if a < 1e-15:
        s, t = 0.0, min(max(f / e, 0.0), 1.0)
    else:
        c = d1 @ r
        if e < 1e-15:
            s, t = min(max(-c / a, 0.0), 1.0), 0.0
        else:
            b = d1 @ d2
            denom = a * e - b * b
            s = min(max((b * f - c * e) / denom, 0.0), 1.0) if denom > 1e-15 else 0.0
            t = (b * s + f) / e
            if t < 0.0:
                s, t = min(max(-c / a, 0.0), 1.0), 0.0
            elif t > 1.0:
                s, t = min(max((b - c) / a, 0.0), 1.0), 1.0
    return float(np.linalg.norm(p0 + d1 * s - (q0 + d2 * t)))


def line_of_sight_blocked(point: np.ndarray, receiver: np.ndarray,
                          capsules: list[tuple[np.ndarray, np.ndarray, float]]) -> bool:
    """True when the segment from ``point`` to ``receiver`` passes through any capsule."""
    return any(segment_distance(point, receiver, a, b) < radius for a, b, radius in capsules)
