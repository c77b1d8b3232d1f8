"""Seeded object paths with the published parameters of two dynamic-grasping benchmarks.

Our own generators, written from the papers' descriptions (no code or data of theirs):

- **DGBench** (Burgess-Limerick et al. 2022): a radiused random walk in a horizontal plane, 30
  direction changes 50 mm apart, 10 mm corner radius, inside a +-140 mm square, at 100-200 mm/s.
- **The Columbia dynamic-grasping benchmark** (Akinola et al., IROS 2021): 1 m paths of five
  kinds (a linear chord, a circle, a chord whose speed falls to 0.6 v, a chord whose height varies
  within 0.01-0.30 m above its plane, a sinusoid of 12.5 cm amplitude and 33.3 cm wavelength), at
  1-5 cm/s.

Each returns a ``waypoints`` or ``circle`` motion mapping as a scenario file holds it. Units: m,
m/s, rad; the base frame.
"""

from __future__ import annotations

import math

import numpy as np

WALK_HALF_WIDTH = 0.14  # m: the walk stays within +-140 mm of its centre
WALK_SEGMENT = 0.05  # m between direction changes
WALK_TURNS = 30  # direction changes
WALK_CORNER_RADIUS = 0.01  # m
# the sharpest turn a 10 mm corner fits on 50 mm lines (its arc takes r tan(turn / 2) of each
# half line): 2 atan(25 / 10) = 136 deg; and the gentlest that is a change of direction
WALK_TURN_DEG = (20.0, 130.0)

COLUMBIA_LENGTH = 1.0  # m of path
COLUMBIA_SPEEDS = (0.01, 0.05)  # m/s
COLUMBIA_SINE_AMPLITUDE = 0.125  # m
COLUMBIA_SINE_WAVELENGTH = 0.333  # m
COLUMBIA_HEIGHT_RANGE = (0.01, 0.30)  # m above the plate's plane
COLUMBIA_SLOWDOWN = 0.6  # the varying-speed kind ends at this fraction of its start speed
COLUMBIA_KINDS = ("chord", "circle", "varying-speed", "varying-height", "sinusoid")


def planar_walk(
    rng: np.random.Generator, centre, speed: float, turns: int = WALK_TURNS, start_time=0.0
) -> dict:
    """Return a DGBench random walk around ``centre`` (its plane horizontal), at ``speed`` m/s.

    From the centre, each 50 mm line turns by 20-130 deg either way from the last (drawn until the
    next point stays inside the square); the first heading is uniform. A walk that runs head-on
    into a corner, where no allowed turn stays inside, steps back a line and draws again.
    """
    centre = np.asarray(centre, dtype=float)
    points = [centre.copy()]
    headings = [rng.uniform(0.0, 2.0 * math.pi)]  # the heading of the line that ends at each point
    lo, hi = (math.radians(d) for d in WALK_TURN_DEG)
    backtracks = 0
    while len(points) < turns + 2:
        k = len(points) - 1
        nxt = None
        for _attempt in range(1000):
            turn = 0.0 if k == 0 and _attempt == 0 else rng.uniform(lo, hi) * rng.choice((-1, 1))
            candidate = headings[-1] + turn
            step = WALK_SEGMENT * np.array([math.cos(candidate), math.sin(candidate), 0.0])
            if np.all(np.abs(points[-1][:2] + step[:2] - centre[:2]) <= WALK_HALF_WIDTH):
                nxt = points[-1] + step
                break
        if nxt is None:  # a dead end (a corner met head-on): step back a line and draw again
            if len(points) == 1 or backtracks >= 1000:
                raise RuntimeError("planar_walk: no direction keeps the walk inside its square")
            points.pop()
            headings.pop()
            backtracks += 1
            continue
        headings.append(candidate)
        points.append(nxt)
    return {
        "kind": "waypoints",
        "points": [[float(v) for v in p] for p in points],
        "speed": float(speed),
        "corner_radius": WALK_CORNER_RADIUS,
        "start_time": float(start_time),
    }


def columbia_path(kind: str, rng: np.random.Generator, start, speed: float, start_time=0.0):
    """Return a Columbia path of ``kind`` (chord, circle, varying-speed, varying-height, sinusoid).

    Beginning at ``start`` (its plane horizontal) with a heading uniform in +-90 deg of the
    base's y axis (Columbia's chords run in any direction around the robot), 1 m long, at
    ``speed`` m/s.
    """
    start = np.asarray(start, dtype=float)
    heading = math.pi / 2 + rng.uniform(-math.pi / 2, math.pi / 2)
    along = np.array([math.cos(heading), math.sin(heading), 0.0])
    across = np.array([-along[1], along[0], 0.0])
    if kind == "circle":
        radius = COLUMBIA_LENGTH / (2 * math.pi)
        angle = float(rng.uniform(0.0, 2 * math.pi))
        centre = start - radius * np.array([math.cos(angle), math.sin(angle), 0.0])
        return {
            "kind": "circle",
            "centre": [float(v) for v in centre],
            "radius": radius,
            "speed": float(speed) * float(rng.choice((-1.0, 1.0))),
            "start_angle": angle,
            "start_time": float(start_time),
        }
    if kind in ("chord", "varying-speed"):
        points = [start, start + COLUMBIA_LENGTH * along]
    elif kind == "varying-height":
        # the plate rises and falls within the benchmark's heights: five levels along the chord,
        # the first at the start's
        lo, hi = COLUMBIA_HEIGHT_RANGE
        levels = np.concatenate(([0.0], rng.uniform(lo, hi, 4) - lo))
        reach = COLUMBIA_LENGTH  # m along the chord: shortened until the path is 1 m long
        for _ in range(20):
            s = np.linspace(0.0, reach, 5)
            reach *= COLUMBIA_LENGTH / _length(np.column_stack((s, levels)))
        points = [start + si * along + np.array([0.0, 0.0, z]) for si, z in zip(s, levels)]
    elif kind == "sinusoid":
        # 1 m of path along a sine of 12.5 cm amplitude and 33.3 cm wavelength: its chord is
        # shorter than 1 m, found from the sine's arc length
        k = 2 * math.pi / COLUMBIA_SINE_WAVELENGTH
        x = np.linspace(0.0, 0.6, 2001)
        y = COLUMBIA_SINE_AMPLITUDE * np.sin(k * x)
        arc = np.concatenate(([0.0], np.cumsum(np.hypot(np.diff(x), np.diff(y)))))
        x_end = float(np.interp(COLUMBIA_LENGTH, arc, x))
        phase = rng.uniform(0.0, 2 * math.pi)
        for _ in range(20):  # the samples' polyline 1 m long, not the sine it cuts across
            xs = np.linspace(0.0, x_end, 121)
            ys = COLUMBIA_SINE_AMPLITUDE * (np.sin(k * xs + phase) - math.sin(phase))
            x_end *= COLUMBIA_LENGTH / _length(np.column_stack((xs, ys)))
        points = [start + xi * along + yi * across for xi, yi in zip(xs, ys)]
    else:
        raise ValueError(
            f"unknown Columbia path {kind!r}; choose from {', '.join(COLUMBIA_KINDS)}"
        )
    motion = {
        "kind": "waypoints",
        "points": [[float(v) for v in p] for p in points],
        "speed": float(speed),
        # rounded as far as the lines allow (the sine's samples are 8 mm apart): the velocity is
        # continuous
        "corner_radius": {"varying-height": 0.02, "sinusoid": 1.0}.get(kind, 0.0),
        "start_time": float(start_time),
    }
    if kind == "varying-speed":
        motion["end_speed"] = float(speed) * COLUMBIA_SLOWDOWN
    return motion


def _length(points: np.ndarray) -> float:
    """Return the length of the polyline through ``points`` (m)."""
    return float(np.sum(np.linalg.norm(np.diff(points, axis=0), axis=1)))
