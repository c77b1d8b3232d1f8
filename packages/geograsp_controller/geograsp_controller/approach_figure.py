"""The geometric map with a grasp surface that moves: a walk met from below (docs/controller.md).

A ball walks at 150 mm/s in the horizontal plane z = 0.45 m (50 mm lines, 10 mm corners, as
DGBench's walks); the hand waits at rest at z = 0.30 m, pointing up. The grasp plane starts through
the hand and rises at 0.15 m/s: the object's approach coordinate s = n . b - d - delta(t) falls
although the object never moves along n. The desired hand is the map of the object's state and the
plane's, x_r = x_b + sum_n K_n s^n (the quintic, n = 3..5), its gains fixed once at the start; it
meets the ball where s reaches 0 with matched position, velocity and acceleration. No IK, servo or
sensing here: the map alone, evaluated at 1 kHz.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from geograsp_core.object_motion import motion_from_config
from geograsp_core.surfaces import PlaneSurface, SurfaceState

from .geometric import GeometricController, KinematicState

SURFACE = PlaneSurface(np.array([0.0, 0.0, 1.0]), 0.30)
HAND = KinematicState.of([0.55, 0.15, 0.30])  # at rest, the upturned hand's grasp point
APPROACH_SPEED = 0.15  # m/s
START = 0.5  # s: the grasp starts (the ball has been walking since 0)
WALK = {
    "kind": "waypoints",
    "points": [
        [0.50, 0.05, 0.45],
        [0.55, 0.05, 0.45],
        [0.58, 0.09, 0.45],
        [0.56, 0.14, 0.45],
        [0.60, 0.17, 0.45],
        [0.64, 0.14, 0.45],
        [0.66, 0.09, 0.45],
    ],
    "speed": 0.15,
    "corner_radius": 0.01,
}


def run(out: Path) -> dict:
    """Write ``approach_walk.png`` to ``out``; return the contact's metrics (m, m/s, m/s^2, s)."""
    motion = motion_from_config(WALK, Path("."))
    controller = GeometricController(SURFACE, "quintic")

    def surface_at(t: float) -> SurfaceState:
        return SurfaceState(APPROACH_SPEED * (t - START), APPROACH_SPEED, 0.0)

    def ball(t: float) -> KinematicState:
        s = motion.state(t)
        return KinematicState(s.position, s.velocity, s.acceleration)

    gains = controller.initialize(ball(START), HAND, surface_at(START))
    rows = []
    t = START
    while True:
        obj, plane = ball(t), surface_at(t)
        s = SURFACE.approach(obj.position, obj.velocity, obj.acceleration, plane)[0]
        if s <= 0.0:
            break
        hand = controller.desired(obj, surface=plane)
        rows.append((t, s, obj, hand, plane))
        t += 1e-3
    t_c = rows[-1][0]
    _, _, obj_c, hand_c, _ = rows[-1]
    metrics = {
        "method": gains.method,
        "contact_time_s": t_c - START,
        "position_mismatch_m": float(np.linalg.norm(hand_c.position - obj_c.position)),
        "velocity_mismatch_mps": float(np.linalg.norm(hand_c.velocity - obj_c.velocity)),
        "acceleration_mismatch_mps2": float(
            np.linalg.norm(hand_c.acceleration - obj_c.acceleration)
        ),
        "peak_hand_speed_mps": max(float(np.linalg.norm(r[3].velocity)) for r in rows),
    }
    _draw(out, rows, motion, metrics)
    return {k: (v if isinstance(v, str) else round(v, 9)) for k, v in metrics.items()}


def _draw(out: Path, rows: list, motion, metrics: dict) -> None:
    """Draw ``approach_walk.png``: heights, the walk seen from above, the velocity mismatch."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t_c = rows[-1][0]
    times = np.array([r[0] for r in rows])
    ball_p = np.array([r[2].position for r in rows])
    hand_p = np.array([r[3].position for r in rows])
    rel_v = np.array([np.linalg.norm(r[3].velocity - r[2].velocity) for r in rows])
    plane_z = np.array([SURFACE.offset + r[4].displacement for r in rows])
    whole = np.array([motion.state(x).position for x in np.linspace(0.0, t_c + 0.6, 400)])

    fig, axes = plt.subplots(1, 3, figsize=(13, 4))
    ax = axes[0]
    ax.plot(times, ball_p[:, 2], label="ball z")
    ax.plot(times, plane_z, "--", label="grasp plane z (rising at 0.15 m/s)")
    ax.plot(times, hand_p[:, 2], label="desired hand z")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("z (m)")
    ax.set_title("heights: the plane brought onto the ball")
    ax.legend(fontsize=8)
    ax = axes[1]
    ax.plot(whole[:, 0], whole[:, 1], color="0.8", label="the walk")
    ax.plot(ball_p[:, 0], ball_p[:, 1], label="ball during the approach")
    ax.plot(hand_p[:, 0], hand_p[:, 1], label="desired hand")
    ax.plot(*hand_p[-1, :2], "k*", markersize=10, label="contact")
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title("seen from above")
    ax.legend(fontsize=8)
    ax = axes[2]
    ax.semilogy(times, np.maximum(rel_v, 1e-9))
    ax.set_xlabel("t (s)")
    ax.set_ylabel("|hand velocity - ball velocity| (m/s)")
    ax.set_title("velocity mismatch falls to 0 at contact")
    fig.suptitle(
        "geometric quintic with a rising grasp plane: contact after"
        f" {metrics['contact_time_s']:.2f} s, velocity mismatch"
        f" {metrics['velocity_mismatch_mps'] * 1e3:.3f} mm/s"
    )
    fig.tight_layout()
    out.mkdir(parents=True, exist_ok=True)
    fig.savefig(out / "approach_walk.png", dpi=100)
    plt.close(fig)
