#!/usr/bin/env python3
"""Per-cycle compute cost of every catch controller on the same trajectories.

A benchmark, not a test.

    .venv/bin/python bench/controller_bench.py [--rate 1000] [--repeat 3]

Runs each controller over the planar comparison's three object trajectories (parabola, low- and
high-frequency sinusoid) sampled at ``--rate`` Hz, ``--repeat`` times, all in one process, and
prints median, p99 and max of the per-step time (us) with the ratio of medians to the geometric
cubic. The geometric cubic on a plane runs its plain-float step (PlaneCubicStep); the replanners
include their intercept prediction.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from geograsp_controller.planar_comparison import SURFACE, START, cases
from geograsp_controller.catch_controller import CONTROLLERS
from geograsp_controller.trajectory_planning import plan


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rate", type=float, default=1000.0)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    times = {name: [] for name in CONTROLLERS}
    for _ in range(args.repeat):
        for case in cases():
            t = np.arange(0.0, case.t[-1], 1.0 / args.rate)
            p = np.array([np.interp(t, case.t, case.p[:, k]) for k in range(3)]).T
            v = np.array([np.interp(t, case.t, case.v[:, k]) for k in range(3)]).T
            a = np.array([np.interp(t, case.t, case.a[:, k]) for k in range(3)]).T
            for name in CONTROLLERS:  # interleaved, so machine noise hits all alike
                times[name].append(plan(name, SURFACE, t, p, v, a, START).step_us)
    ref = float(np.median(np.concatenate(times["geometric-cubic"])))
    print(
        f"per-cycle cost, {args.repeat} x 3 trajectories at {args.rate:g} Hz "
        f"({sum(len(x) for x in times['geometric-cubic'])} steps per controller)"
    )
    print(f"{'controller':<20}{'median us':>11}{'p99 us':>10}{'max us':>10}{'median / cubic':>16}")
    for name in CONTROLLERS:
        us = np.concatenate(times[name])
        print(
            f"{name:<20}{np.median(us):>11.2f}{np.percentile(us, 99):>10.2f}{np.max(us):>10.1f}"
            f"{np.median(us) / ref:>16.1f}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
