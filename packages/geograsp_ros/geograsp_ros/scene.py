"""The 3D scene as ``visualization_msgs/MarkerArray``, as Foxglove and RViz render it.

Each node draws what it knows, on its own ``*/scene`` topic: the simulator the true object, the
OPTOTRAK bridge the markers it sees, the IR node each sensor's ray coloured by its voltage, the
controller its estimate with the covariance ellipsoid, the grasp surface and the desired hand pose.
Markers are stamped with simulated time; a marker in a link or object frame is ``frame_locked`` so
that it moves with the transform tree (``/tf``). Positions are in m, colours RGBA in [0, 1].
"""

from __future__ import annotations

import math

import numpy as np
from geometry_msgs.msg import Point
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from geograsp_core.transforms import matrix_to_quaternion

from .stamps import from_ns

Rgba = tuple[float, float, float, float]

BALL = (0.95, 0.45, 0.10, 1.0)  # the true object
ESTIMATE = (0.20, 0.55, 0.95, 0.6)  # the controller's estimate
COVARIANCE = (0.20, 0.55, 0.95, 0.25)
SURFACE = (0.30, 0.80, 0.40, 0.25)
MARKERS = (0.10, 0.90, 0.20, 1.0)  # OPTOTRAK markers seen


def _base(ns: str, marker_id: int, frame: str, stamp_ns: int, kind: int, rgba: Rgba) -> Marker:
    m = Marker()
    m.header.frame_id = frame
    m.header.stamp = from_ns(stamp_ns)
    m.ns = ns
    m.id = marker_id
    m.type = kind
    m.action = Marker.ADD
    m.pose.orientation.w = 1.0
    m.color = ColorRGBA(r=float(rgba[0]), g=float(rgba[1]), b=float(rgba[2]), a=float(rgba[3]))
    m.frame_locked = frame not in ("base", "base_link")
    return m


def _place(m: Marker, T: np.ndarray) -> None:
    m.pose.position.x, m.pose.position.y, m.pose.position.z = (float(v) for v in T[:3, 3])
    q = matrix_to_quaternion(T[:3, :3])
    m.pose.orientation.x, m.pose.orientation.y, m.pose.orientation.z, m.pose.orientation.w = q


def sphere(
    ns: str, marker_id: int, frame: str, stamp_ns: int, centre, diameter: float, rgba: Rgba
) -> Marker:
    m = _base(ns, marker_id, frame, stamp_ns, Marker.SPHERE, rgba)
    m.pose.position.x, m.pose.position.y, m.pose.position.z = (float(v) for v in centre)
    m.scale.x = m.scale.y = m.scale.z = float(diameter)
    return m


def ellipsoid(
    ns: str,
    marker_id: int,
    frame: str,
    stamp_ns: int,
    centre,
    covariance,
    rgba: Rgba,
    sigmas: float = 3.0,
    min_diameter: float = 1e-4,
) -> Marker:
    """Return the ``sigmas``-sigma ellipsoid of a 3x3 position covariance (m^2) at ``centre``.

    A covariance that is not finite and symmetric positive semi-definite draws nothing (an empty
    DELETE marker).
    """
    C = np.asarray(covariance, dtype=float).reshape(3, 3)
    m = _base(ns, marker_id, frame, stamp_ns, Marker.SPHERE, rgba)
    if not np.all(np.isfinite(C)) or not np.allclose(C, C.T, atol=1e-12):
        m.action = Marker.DELETE
        return m
    values, vectors = np.linalg.eigh(C)
    if values[0] < -1e-12:
        m.action = Marker.DELETE
        return m
    if np.linalg.det(vectors) < 0:
        vectors[:, 0] = -vectors[:, 0]
    T = np.eye(4)
    T[:3, :3] = vectors
    T[:3, 3] = np.asarray(centre, dtype=float)
    _place(m, T)
    m.scale.x, m.scale.y, m.scale.z = (
        max(min_diameter, 2.0 * sigmas * math.sqrt(max(v, 0.0))) for v in values
    )
    return m


def axes(
    ns: str,
    first_id: int,
    frame: str,
    stamp_ns: int,
    T: np.ndarray,
    length: float = 0.08,
    width: float = 0.006,
) -> list[Marker]:
    """Return a pose as three arrows along its x (red), y (green) and z (blue) axes."""
    out = []
    for k, rgba in enumerate(((0.9, 0.1, 0.1, 1.0), (0.1, 0.8, 0.1, 1.0), (0.1, 0.3, 0.95, 1.0))):
        m = _base(ns, first_id + k, frame, stamp_ns, Marker.ARROW, rgba)
        tip = T[:3, 3] + length * T[:3, k]
        m.points = [Point(x=float(a), y=float(b), z=float(c)) for a, b, c in (T[:3, 3], tip)]
        m.scale.x, m.scale.y, m.scale.z = width, 2.0 * width, 2.0 * width
        out.append(m)
    return out


def segments(
    ns: str, marker_id: int, frame: str, stamp_ns: int, pairs, colours, width: float = 0.004
) -> Marker:
    """Return a LINE_LIST marker of segments from p to q, one colour each (per vertex)."""
    m = _base(ns, marker_id, frame, stamp_ns, Marker.LINE_LIST, (1.0, 1.0, 1.0, 1.0))
    m.scale.x = width
    for (p, q), rgba in zip(pairs, colours):
        colour = ColorRGBA(r=float(rgba[0]), g=float(rgba[1]), b=float(rgba[2]), a=float(rgba[3]))
        for point in (p, q):
            m.points.append(Point(x=float(point[0]), y=float(point[1]), z=float(point[2])))
            m.colors.append(colour)
    return m


def points(
    ns: str, marker_id: int, frame: str, stamp_ns: int, centres, diameter: float, rgba: Rgba
) -> Marker:
    """Spheres of one size and colour (a SPHERE_LIST); no centres draws nothing."""
    m = _base(ns, marker_id, frame, stamp_ns, Marker.SPHERE_LIST, rgba)
    m.scale.x = m.scale.y = m.scale.z = float(diameter)
    m.points = [Point(x=float(c[0]), y=float(c[1]), z=float(c[2])) for c in centres]
    if not m.points:
        m.action = Marker.DELETE
    return m


def plane(
    ns: str,
    marker_id: int,
    frame: str,
    stamp_ns: int,
    normal,
    point,
    size: float,
    rgba: Rgba,
    thickness: float = 0.002,
) -> Marker:
    """Return a square ``size`` m wide of the plane through ``point`` with unit ``normal``.

    A thin box.
    """
    n = np.asarray(normal, dtype=float)
    n = n / np.linalg.norm(n)
    helper = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, n)
    x /= np.linalg.norm(x)
    T = np.eye(4)
    T[:3, :3] = np.column_stack((x, np.cross(n, x), n))
    T[:3, 3] = np.asarray(point, dtype=float)
    m = _base(ns, marker_id, frame, stamp_ns, Marker.CUBE, rgba)
    _place(m, T)
    m.scale.x = m.scale.y = float(size)
    m.scale.z = thickness
    return m


def text(
    ns: str,
    marker_id: int,
    frame: str,
    stamp_ns: int,
    position,
    words: str,
    rgba: Rgba = (1, 1, 1, 1),
    height: float = 0.04,
) -> Marker:
    m = _base(ns, marker_id, frame, stamp_ns, Marker.TEXT_VIEW_FACING, rgba)
    m.pose.position.x, m.pose.position.y, m.pose.position.z = (float(v) for v in position)
    m.scale.z = height
    m.text = words
    return m


def voltage_colour(voltage: float, lo: float = 0.0, hi: float = 3.0) -> Rgba:
    """Blue (``lo`` V, nothing near) through yellow to red (``hi`` V, close)."""
    if not math.isfinite(voltage):
        return (0.5, 0.5, 0.5, 0.8)
    u = min(1.0, max(0.0, (voltage - lo) / (hi - lo)))
    return (u, 1.0 - abs(2.0 * u - 1.0), 1.0 - u, 0.9)


def scene(markers: list[Marker]) -> MarkerArray:
    return MarkerArray(markers=list(markers))
