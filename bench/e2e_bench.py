#!/usr/bin/env python3
"""End-to-end numbers of the whole graph in real time (a benchmark script, not a test).

    .venv/bin/python bench/e2e_bench.py [--runs 3] [--scenario FILE] [--no-record] [--lockstep]
                                        [--param NODE:NAME=VALUE ...]

Runs ``run.py --real-time`` (the graph on the wall clock: latency and jitter are real-time notions)
on the scenario ``--runs`` times and prints, per run and pooled: the latency from an OPTOTRAK
frame's publication to the joint command computed from it (wall clock, the middleware's source
timestamp; p50, p99), and the part of it the newest frame waited for the cycle, the age of the
newest sample at its command (simulated time: the modelled latency plus what the cycle was late
by), the control-cycle compute time (p50, p99, max) and overruns, cycles that ran without their
sensors' frames, the CPU of each node, and the grasp result with its contact errors. ``--lockstep``
runs the default mode instead (the same numbers; latency then measures the graph's own hand-off,
not a deadline).
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--scenario", default=str(ROOT / "config/scenarios/parabola.yaml"))
    parser.add_argument("--no-record", action="store_true")
    parser.add_argument(
        "--lockstep", action="store_true", help="run in lockstep instead of real time"
    )
    parser.add_argument(
        "--param",
        action="append",
        default=[],
        metavar="NODE:NAME=VALUE",
        help="passed to run.py (e.g. geograsp_controller:control_rate=500)",
    )
    args = parser.parse_args()
    rows = []
    for i in range(args.runs):
        report = Path(tempfile.mkdtemp()) / "report.json"
        cmd = [
            sys.executable,
            str(ROOT / "run.py"),
            "--scenario",
            args.scenario,
            "--quiet",
            "--report",
            str(report),
        ]
        if args.no_record:
            cmd.append("--no-record")
        if not args.lockstep:
            cmd.append("--real-time")
        for param in args.param:
            cmd += ["--param", param]
        code = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL).returncode
        data = json.loads(report.read_text())
        ctrl = data["nodes"].get("geograsp_controller", {})
        rows.append((code, data, ctrl))
        lat, cyc, fr = (
            ctrl.get("latency_ms", {}),
            ctrl.get("cycle_ms", {}),
            ctrl.get("frame_to_command_ms", {}),
        )
        print(
            f"run {i + 1}: exit {code}, {data['result']}, contact error"
            f" {_mm(data['position_error_m'])} mm / {_mm(data['velocity_error_mps'])} mm/s;"
            f" latency p50 {lat.get('p50', float('nan')):.3f} ms p99"
            f" {lat.get('p99', float('nan')):.3f} ms (frame published -> command p50"
            f" {fr.get('p50', float('nan')):.3f} p99 {fr.get('p99', float('nan')):.3f} ms); cycle"
            f" p50 {cyc.get('p50', float('nan')):.3f} ms p99 {cyc.get('p99', float('nan')):.3f} ms"
            f" max {cyc.get('max', float('nan')):.1f} ms; overruns {ctrl.get('overruns', 0)} of"
            f" {ctrl.get('cycles', 0)}, late sensor frames {ctrl.get('late_inputs', 0)}"
        )
    print("median over runs:")
    for key, label in (
        ("latency_ms", "OPTOTRAK sample stamp -> joint command (simulated time)"),
        ("frame_to_command_ms", "pose frame published -> joint command (wall clock)"),
        (
            "frame_age_at_cycle_ms",
            "  of which the frame's wait for the next cycle (arrival -> cycle start)",
        ),
        ("cycle_ms", "control cycle compute"),
    ):
        for stat in ("p50", "p99"):
            vals = [r[2].get(key, {}).get(stat) for r in rows if r[2].get(key)]
            if vals:
                print(f"  {label} {stat}: {statistics.median(vals):.3f} ms")
    over = [r[2].get("overruns", 0) / max(1, r[2].get("cycles", 1)) for r in rows]
    print(f"  overruns: {100 * statistics.median(over):.2f} % of cycles")
    nodes = sorted({n for r in rows for n in r[1]["nodes"]})
    for n in nodes:
        cpu = [r[1]["nodes"][n]["cpu_percent"] for r in rows if n in r[1]["nodes"]]
        print(
            f"  CPU {n}: {statistics.median(cpu):.0f} % of a core (whole run, start-up included)"
        )
    ok = [r for r in rows if r[1]["result"] == "SUCCESS"]
    print(f"  grasps: {len(ok)} of {len(rows)}")
    if ok:
        print(
            "  contact position error: median"
            f" {statistics.median(_mm(r[1]['position_error_m']) for r in ok):.1f} mm; relative"
            " velocity: median"
            f" {statistics.median(_mm(r[1]['velocity_error_mps']) for r in ok):.0f} mm/s"
        )
    return 0


def _mm(x):
    return float("nan") if x is None else 1e3 * x


if __name__ == "__main__":
    sys.exit(main())
