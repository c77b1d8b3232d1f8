#!/usr/bin/env python3
"""Every shipped scenario through the node graph, against its in-process trial.

    .venv/bin/python bench/scenarios_graph.py [--scenarios NAME,...] [--no-compose]

For each scenario of ``config/scenarios`` (or the named ones) it runs ``run.py --stop-at-end
--no-record`` in lockstep and the in-process trial of the same scenario and seed, and prints, per
scenario: the result, the contact errors, the first touch, the wall time of the run, and whether
the graph gave the trial (the same transitions at the same simulated times with the same reasons,
and the same contact errors to 1e-9). Exit status 1 when a scenario is not grasped or differs. The
suite runs three of them (test/test_scenarios.py); this runs them all.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
from pathlib import Path

from geograsp_bringup.launch import run_runner
from geograsp_core.arm_model import load_arm_model
from geograsp_core.scenario import load_scenario
from geograsp_evaluation.trial import run_trial

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = ROOT / "config" / "scenarios"


def _same(a: float | None, b: float) -> bool:
    if a is None or not math.isfinite(b):
        return a is None and not math.isfinite(b)
    return abs(a - b) <= 1e-9 * max(1.0, abs(b))


def check(path: Path, compose: bool, arm) -> tuple[bool, str]:
    """Run one scenario both ways; return (grasped and equal, the line to print)."""
    report = Path(tempfile.mkdtemp(prefix="scenario_")) / "report.json"
    args = ["--scenario", str(path), "--no-record", "--quiet", "--stop-at-end"]
    args += ["--report", str(report)] + ([] if compose else ["--no-compose"])
    run = run_runner(args, timeout=600)
    if not report.exists():
        return False, f"{path.stem:<16} run.py exit {run.returncode}, no report"
    data = json.loads(report.read_text())
    scenario = load_scenario(path)
    trial = run_trial(scenario, seed=scenario.seed, arm=arm)
    equal = [tuple(t) for t in data["transitions"]] == [tuple(t) for t in trial.transitions]
    for key, value in (
        ("position_error_m", trial.position_error),
        ("velocity_error_mps", trial.velocity_error),
        ("acceleration_error_mps2", trial.acceleration_error),
        ("orientation_error_rad", trial.orientation_error),
        ("angular_velocity_error_radps", trial.angular_velocity_error),
    ):
        equal = equal and _same(data.get(key), value)
    grasped = data["result"] == "SUCCESS" and run.returncode == 0
    touch = data.get("touch") or {}
    line = (
        f"{path.stem:<16} {data['result']:<8} contact {1e3 * (data['position_error_m'] or 0):5.1f}"
        f" mm {1e3 * (data['velocity_error_mps'] or 0):4.0f} mm/s, first touch"
        f" {touch.get('position_error_mm', float('nan')):5.1f} mm"
        f" {touch.get('velocity_error_mmps', float('nan')):4.0f} mm/s,"
        f" {data['running_wall_time_s']:5.1f} s wall; graph == trial: {'yes' if equal else 'NO'}"
    )
    return grasped and equal, line


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenarios", help="comma-separated names (default: every one)")
    parser.add_argument("--no-compose", action="store_true", help="one process per node")
    args = parser.parse_args()
    names = (
        [n.strip() for n in args.scenarios.split(",") if n.strip()]
        if args.scenarios
        else sorted(p.stem for p in SCENARIOS.glob("*.yaml"))
    )
    arm = load_arm_model()
    ok = True
    for name in names:
        passed, line = check(SCENARIOS / f"{name}.yaml", not args.no_compose, arm)
        ok = ok and passed
        print(line, flush=True)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
