"""The planar comparison of thesis 2.6 (Fig 2.4-2.6): geometric controller against replanning.

Three object trajectories in the vertical x-z plane cross the grasp surface z = 0 from above: a
parabola (a thrown ball just before its apex), and a descent with a superposed low- (1 Hz) and
high-frequency (4 Hz) sinusoid. The hand starts at rest below the surface. For each case every
controller plans from the same start, at 100 Hz (the thesis's control rate); the metrics say how
the trajectories differ: path length of the desired hand point, its peak acceleration, the mismatch
at contact, and the RMS distance between the geometric controller's path and each replanner's (the
thesis: "the geometric controller performs close to the better replanner"). The thesis's figures
are lost in the OCR text, so the trajectories' numbers are ours; the qualitative claims are what is
compared.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from geograsp_core.surfaces import PlaneSurface

from .geometric import GeometricController, KinematicState, orientation_cubic, orientation_desired
from .orientation import gimbal_lock_figure
from .catch_controller import CONTROLLERS
from .trajectory_planning import PlanResult, plan

SURFACE = PlaneSurface(np.array([0.0, 0.0, 1.0]), 0.0)
START = KinematicState.of([0.0, 0.0, -0.25])
DT = 0.01
G = 9.81


@dataclass(frozen=True)
class PlanarCase:
    name: str
    title: str
    t: np.ndarray
    p: np.ndarray
    v: np.ndarray
    a: np.ndarray


def _case(name: str, title: str, duration: float, pos, vel, acc) -> PlanarCase:
    t = np.arange(0.0, duration + 1e-9, DT)
    return PlanarCase(
        name,
        title,
        t,
        np.array([pos(x) for x in t]),
        np.array([vel(x) for x in t]),
        np.array([acc(x) for x in t]),
    )


def cases() -> list[PlanarCase]:
    def sinusoid(freq, amp):
        w = 2 * math.pi * freq
        return (
            lambda t: np.array([0.6 - 0.3 * t + amp * math.sin(w * t), 0.0, 0.8 - 0.5 * t]),
            lambda t: np.array([-0.3 + amp * w * math.cos(w * t), 0.0, -0.5]),
            lambda t: np.array([-amp * w * w * math.sin(w * t), 0.0, 0.0]),
        )

    return [
        _case(
            "parabola",
            "parabolic object trajectory (Fig 2.5)",
            0.6,
            lambda t: np.array([0.5 - 0.8 * t, 0.0, 0.8 + 0.2 * t - 0.5 * G * t * t]),
            lambda t: np.array([-0.8, 0.0, 0.2 - G * t]),
            lambda t: np.array([0.0, 0.0, -G]),
        ),
        _case(
            "sinusoid-low",
            "low-frequency sinusoidal object trajectory (Fig 2.6)",
            1.8,
            *sinusoid(1.0, 0.1),
        ),
        _case(
            "sinusoid-high",
            "high-frequency sinusoidal object trajectory (Fig 2.6)",
            1.8,
            *sinusoid(4.0, 0.03),
        ),
    ]


def _until_contact(result: PlanResult, case: PlanarCase) -> np.ndarray:
    s = case.p[:, 2]
    idx = np.nonzero(s <= 0)[0]
    end = int(idx[0]) + 1 if idx.size else len(s)
    return np.arange(end)


def metrics(case: PlanarCase, results: dict[str, PlanResult]) -> dict[str, dict[str, float]]:
    out = {}
    ref = results["geometric-cubic"]
    for name, r in results.items():
        k = _until_contact(r, case)
        path = float(np.sum(np.linalg.norm(np.diff(r.position[k], axis=0), axis=1)))
        rms = float(np.sqrt(np.mean(np.sum((r.position[k] - ref.position[k]) ** 2, axis=1))))
        out[name] = {
            "path_length_m": path,
            "peak_acceleration_mps2": float(np.max(np.linalg.norm(r.acceleration[k], axis=1))),
            "contact_position_error_m": r.position_error,
            "contact_velocity_error_mps": r.velocity_error,
            "rms_distance_to_geometric_m": rms,
        }
    return out


def run(out_dir: Path) -> dict[str, dict[str, dict[str, float]]]:
    """Write the comparison PNGs into out_dir; return the metrics per case and controller."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir.mkdir(parents=True, exist_ok=True)
    all_metrics = {}
    styles = {
        "geometric-cubic": ("-", "C0"),
        "geometric-quintic": ("-", "C4"),
        "replan-ca": ("-.", "C1"),
        "replan-cv": (":", "C2"),
        "replan-ruckig": ("--", "C3"),
    }
    for case in cases():
        results = {
            name: plan(name, SURFACE, case.t, case.p, case.v, case.a, START)
            for name in CONTROLLERS
        }
        all_metrics[case.name] = metrics(case, results)
        fig, (ax_path, ax_z) = plt.subplots(1, 2, figsize=(11, 4.5))
        k_obj = _until_contact(results["geometric-cubic"], case)
        ax_path.plot(case.p[k_obj, 0], case.p[k_obj, 2], "k--", label="1: object")
        ax_z.plot(case.t[k_obj], case.p[k_obj, 2], "k--", label="1: object")
        for name, r in results.items():
            ls, colour = styles[name]
            k = _until_contact(r, case)
            ax_path.plot(r.position[k, 0], r.position[k, 2], ls, color=colour, label=name)
            ax_z.plot(r.t[k], r.position[k, 2], ls, color=colour, label=name)
        ax_path.axhline(0.0, color="grey", lw=0.8)
        ax_path.set(xlabel="x (m)", ylabel="z (m)", title=case.title, aspect="equal")
        ax_z.axhline(0.0, color="grey", lw=0.8)
        ax_z.set(xlabel="t (s)", ylabel="z (m)", title="height over time (grasp surface z = 0)")
        ax_path.legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(out_dir / f"planar_{case.name}.png", dpi=110)
        plt.close(fig)
    _orientation_figure(out_dir, plt)
    gimbal_lock_figure(out_dir / "orientation_gimbal_lock.png")
    return all_metrics


def _orientation_figure(out_dir: Path, plt) -> None:
    """Fig 2.4: the hand's orientation (2.32) matches the object's.

    The parabola's tangent angle.
    """
    case = cases()[0]
    controller = GeometricController(SURFACE, "cubic")
    controller.initialize(KinematicState(case.p[0], case.v[0], case.a[0]), START)
    angle = np.arctan2(case.v[:, 2], case.v[:, 0])  # object angle: direction of travel in x-z
    rate = (case.v[:, 0] * case.a[:, 2] - case.v[:, 2] * case.a[:, 0]) / (
        case.v[:, 0] ** 2 + case.v[:, 2] ** 2
    )
    s0 = case.p[0, 2]
    kappa = orientation_cubic([angle[0]], [math.pi / 2], s0)
    fig, ax = plt.subplots(figsize=(6, 5))
    k = np.nonzero(case.p[:, 2] > 0)[0]
    for i in k[::4]:
        d = controller.desired(KinematicState(case.p[i], case.v[i], case.a[i]))
        s, sd, sdd = case.p[i, 2], case.v[i, 2], case.a[i, 2]
        hand_angle = orientation_desired(kappa, [angle[i]], [rate[i]], [0.0], s, sd, sdd)[0][0]
        ax.plot(
            [case.p[i, 0], d.position[0]],
            [case.p[i, 2], d.position[2]],
            color="0.8",
            lw=0.6,
            ls="--",
        )
        for x, z, th, colour in (
            (case.p[i, 0], case.p[i, 2], angle[i], "k"),
            (d.position[0], d.position[2], hand_angle, "C0"),
        ):
            ax.plot(
                [x - 0.03 * math.cos(th), x + 0.03 * math.cos(th)],
                [z - 0.03 * math.sin(th), z + 0.03 * math.sin(th)],
                color=colour,
                lw=2,
            )
    ax.axhline(0.0, color="grey", lw=0.8)
    ax.set(
        xlabel="x (m)",
        ylabel="z (m)",
        aspect="equal",
        title="orientation matching, parabola (Fig 2.4): 1 object (black), 2 hand (blue)",
    )
    fig.tight_layout()
    fig.savefig(out_dir / "planar_orientation_parabola.png", dpi=110)
    plt.close(fig)
