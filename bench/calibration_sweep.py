#!/usr/bin/env python3
"""Kinematic calibration on many true arms it has never seen (a benchmark script, not a test).

    .venv/bin/python bench/calibration_sweep.py [--arms 200] [--rows 80] [--noise 1e-4]
                                                [--glitches 0.0] [--seed 0] [--table]

Each arm is drawn uniformly from the plausible ranges (base anywhere in a 3 m cube with any
orientation, marker up to 0.15 m from the nominal tool point, joint offsets up to 5 deg, RVDT
gains within 10 %, lengths within 1 cm, twists within 1 deg); ``--rows`` random in-limit poses
are read as the thesis's sensors read them and measured with ``--noise`` m per axis by a forward
model independent of the calibration's (:mod:`geograsp_testing.calibration_arms`), with
``--glitches`` of the rows glitched. It prints the median and the worst arm: held-out marker
RMS against the noise floor, Jacobian evaluations, starts and time; ``--table`` adds the worst
arm's identified parameters beside its true ones.
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys

import numpy as np
from scipy.spatial.transform import Rotation

from geograsp_bringup.calibration_cli import parameter_table
from geograsp_core.arm_model import load_arm_model
from geograsp_core.kinematic_calibration import calibrate, noise_floor, nominal_parameters
from geograsp_testing.calibration_arms import draw_true_arm, measure

TOOL = (0.02, -0.015, 0.2)  # nominal marker in frame 7, m


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--arms", type=int, default=200)
    parser.add_argument("--rows", type=int, default=80)
    parser.add_argument("--noise", type=float, default=1e-4, help="m per axis")
    parser.add_argument("--glitches", type=float, default=0.0, help="fraction of glitched rows")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--table", action="store_true")
    args = parser.parse_args()
    arm = load_arm_model()
    nominal = nominal_parameters(arm, tool=TOOL)
    floor = noise_floor(args.noise)
    results = []
    for k in range(args.arms):
        rng = np.random.default_rng([args.seed, k])
        true = draw_true_arm(rng, nominal)
        C, M, _ = measure(
            true, arm, args.rows, rng, marker_noise=args.noise, glitch_fraction=args.glitches
        )
        report = calibrate(C, M, nominal, marker_noise=args.noise)
        results.append((report.holdout_rms_inliers, k, report, true))
        print(
            f"\rarm {k + 1}/{args.arms}: held out {report.holdout_rms_inliers * 1e3:.3f} mm",
            end="",
            file=sys.stderr,
            flush=True,
        )
    print(file=sys.stderr)
    rms = [r[0] for r in results]
    converged = sum(r[2].converged for r in results)
    print(
        f"{args.arms} arms, {args.rows} poses each, {args.noise * 1e3:g} mm noise per axis "
        f"(noise floor {floor * 1e3:.3f} mm), {100 * args.glitches:g} % glitched rows"
    )
    print(f"converged: {converged} of {args.arms}")
    print(
        f"held-out inlier RMS: median {statistics.median(rms) * 1e3:.3f} mm "
        f"({statistics.median(rms) / floor:.2f} floors), worst {max(rms) * 1e3:.3f} mm "
        f"({max(rms) / floor:.2f} floors)"
    )
    times = [r[2].time_s for r in results]
    evaluations = [r[2].iterations for r in results]
    print(
        f"time per arm: median {statistics.median(times):.2f} s, max {max(times):.2f} s; "
        f"Jacobian evaluations: median {statistics.median(evaluations):.0f}, "
        f"max {max(evaluations)}; starts: max {max(r[2].starts for r in results)}"
    )
    worst_rms, k, report, true = max(results, key=lambda r: r[0])
    base_angle = math.degrees(
        np.linalg.norm(Rotation.from_matrix(true.base_rotation).as_rotvec())
    )
    print(
        f"worst arm: #{k} (base {np.linalg.norm(true.base_position):.2f} m from the tracker, "
        f"turned {base_angle:.0f} deg; marker {np.linalg.norm(true.tool - nominal.tool) * 1e3:.0f}"
        f" mm from nominal): held out {worst_rms * 1e3:.3f} mm, training "
        f"{report.rms_inliers * 1e3:.3f} mm, {report.iterations} Jacobian evaluations, "
        f"{report.starts} start(s), {report.time_s:.2f} s"
    )
    if args.table:
        truth = true.as_parameters()
        table = parameter_table(report.parameters, nominal, truth, report.unidentifiable)
        print("\n".join(table))
    return 0


if __name__ == "__main__":
    sys.exit(main())
