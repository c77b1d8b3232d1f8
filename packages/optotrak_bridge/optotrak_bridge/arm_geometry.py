"""The arm as capsules (segments with radii) for line-of-sight tests.

Segments in the base frame: base column, shoulder->elbow, elbow->wrist, wrist->palm, the palm disc
(a short capsule across it) and each open finger from its joint to its tip. Radii follow the URDF's
collision shapes (m).
"""

from __future__ import annotations

import numpy as np

from geograsp_core.arm_model import ArmModel
from geograsp_core.kinematics import frame_arrays

UPPER_ARM_RADIUS = 0.05
FOREARM_RADIUS = 0.04
PALM_THICKNESS = 0.02
FINGER_RADIUS = 0.013


def arm_capsules(q, arm: ArmModel) -> list[tuple[np.ndarray, np.ndarray, float]]:
    """(start, end, radius) of each capsule in the base frame.

    The compiled :func:`~optotrak_bridge.tracker_kernels.capsules` computes the same from
    :func:`hand_segments`.
    """
    R, o = frame_arrays(q, arm)
    shoulder, elbow, wrist = o[1], o[3], o[5]
    R7 = R[7]
    hand = arm.hand
    palm = wrist + R7 @ hand.palm[:3, 3]
    palm_radius = hand.finger_radius + 0.01
    across = R7[:, 0] * (palm_radius - PALM_THICKNESS / 2)
    capsules = [
        (np.zeros(3), shoulder, 0.08),
        (shoulder, elbow, UPPER_ARM_RADIUS),
        (elbow, wrist, FOREARM_RADIUS),
        (wrist, palm, FOREARM_RADIUS),
        (palm - across, palm + across, PALM_THICKNESS / 2 + palm_radius - PALM_THICKNESS / 2),
    ]
    for k in range(3):
        base = wrist + R7 @ hand.finger_base(k)
        tip = base + R7[:, 2] * hand.finger_span
        capsules.append((base, tip, FINGER_RADIUS))
    return capsules


def segment_distances(
    p0: np.ndarray, p1: np.ndarray, q0: np.ndarray, q1: np.ndarray
) -> np.ndarray:
    """Shortest distances (m) between segments p0[i]-p1[i] and q0[j]-q1[j], as an (n, m) array.

    Vectorised over all pairs (Ericson, Real-Time Collision Detection, 5.1.9); segments are
    non-degenerate.
    """
    d1 = (p1 - p0)[:, None, :]
    d2 = (q1 - q0)[None, :, :]
    r = p0[:, None, :] - q0[None, :, :]
    a = np.sum(d1 * d1, axis=-1)
    e = np.sum(d2 * d2, axis=-1)
    f = np.sum(d2 * r, axis=-1)
    c = np.sum(d1 * r, axis=-1)
    b = np.sum(d1 * d2, axis=-1)
    denom = a * e - b * b
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(denom > 1e-15, np.clip((b * f - c * e) / denom, 0.0, 1.0), 0.0)
        t = (b * s + f) / e
        s = np.where(
            t < 0.0,
            np.clip(-c / a, 0.0, 1.0),
            np.where(t > 1.0, np.clip((b - c) / a, 0.0, 1.0), s),
        )
    t = np.clip(t, 0.0, 1.0)
    closest = (p0[:, None, :] + d1 * s[..., None]) - (q0[None, :, :] + d2 * t[..., None])
    return np.sqrt(np.sum(closest * closest, axis=-1))


def blocked_sight_lines(
    points: np.ndarray, receivers: np.ndarray, capsules: list[tuple[np.ndarray, np.ndarray, float]]
) -> np.ndarray:
    """(n_points,) True where the line from a point to any receiver passes through a capsule."""
    starts = np.repeat(points, len(receivers), axis=0)
    ends = np.tile(receivers, (len(points), 1))
    c0 = np.array([c[0] for c in capsules])
    c1 = np.array([c[1] for c in capsules])
    radii = np.array([c[2] for c in capsules])
    hits = segment_distances(starts, ends, c0, c1) < radii[None, :]
    return hits.any(axis=1).reshape(len(points), len(receivers)).any(axis=1)


def hand_segments(arm: ArmModel) -> tuple[np.ndarray, np.ndarray]:
    """Return the hand's capsules fixed in frame 7, and every capsule's radius (compiled test).

    ((k, 2, 3) start and end of the palm's, the palm disc's and each finger's capsule, frame-7
    coordinates from the wrist; (3 + k,) radii: the base column's, the upper arm's and the
    forearm's, then the hand's), in :func:`arm_capsules`' order.
    """
    hand = arm.hand
    palm = hand.palm[:3, 3]
    palm_radius = hand.finger_radius + 0.01
    across = np.array([palm_radius - PALM_THICKNESS / 2, 0.0, 0.0])
    segments = [(np.zeros(3), palm), (palm - across, palm + across)]
    radii = [0.08, UPPER_ARM_RADIUS, FOREARM_RADIUS, FOREARM_RADIUS, palm_radius]
    for k in range(3):
        base = hand.finger_base(k)
        segments.append((base, base + np.array([0.0, 0.0, hand.finger_span])))
        radii.append(FINGER_RADIUS)
    return np.ascontiguousarray(np.array(segments, dtype=float)), np.array(radii)
