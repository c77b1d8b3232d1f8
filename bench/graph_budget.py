#!/usr/bin/env python3
"""The graph's CPU budget.

CPU per node per simulated second, where it goes, and messages per topic.

    .venv/bin/python bench/graph_budget.py [--runs 5] [--duration 6] [--window 3] [-- run.py
    options]

Runs ``run.py`` (lockstep, recording on unless ``--no-record`` is passed through) ``--runs`` times.
In each run it samples every node process's CPU time from /proc over a steady window of
``--window`` wall seconds after the graph is connected, and takes the simulated time that passed in
that window from the recording (the /clock messages' log and publish times). It prints, per run,
the real-time factor; then the medians over the runs: CPU seconds per simulated second for each
node and the total (2.0 is both cores of a 2-core machine at real time), the node's own accounting
of its work loop by phase (from its report, whole run), and messages per simulated second per
topic.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

from geograsp_bringup.launch import GRAPH  # noqa: E402


def _cpu_seconds(pid: int) -> float:
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _node_pids(parent: int) -> dict[str, int]:
    out = subprocess.run(
        ["ps", "-eo", "pid,ppid,args"], capture_output=True, text=True
    ).stdout.splitlines()[1:]
    names = {spec.module: spec.name for spec in GRAPH}
    pids = {}
    for line in out:
        pid, ppid, *args = line.split()
        if int(ppid) == parent and "-m" in args and args[args.index("-m") + 1] in names:
            pids[names[args[args.index("-m") + 1]]] = int(pid)
    return pids


def _window_messages(path: Path, wall0: int, wall1: int) -> tuple[float, dict[str, int]]:
    """Return simulated time and messages per topic between two wall times.

    (simulated s that passed between wall times wall0 and wall1 ns, messages per topic published
    then).
    """
    from mcap.reader import make_reader

    counts: dict[str, int] = {}
    clock: list[int] = []
    with open(path, "rb") as f:
        for _schema, channel, message in make_reader(f).iter_messages():
            if wall0 <= message.publish_time <= wall1:
                counts[channel.topic] = counts.get(channel.topic, 0) + 1
                if channel.topic == "/clock":
                    clock.append(message.log_time)
    return ((max(clock) - min(clock)) * 1e-9 if len(clock) > 1 else 0.0), counts


def one_run(args, extra: list[str]) -> dict:
    report = Path(tempfile.mkdtemp()) / "report.json"
    cmd = [
        sys.executable,
        str(ROOT / "run.py"),
        "--duration",
        str(args.duration),
        "--quiet",
        "--report",
        str(report),
        *extra,
    ]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    for line in proc.stdout:
        if "graph connected" in line:
            break
    time.sleep(args.settle)
    pids = _node_pids(proc.pid)
    before = {n: _cpu_seconds(p) for n, p in pids.items()}
    wall0 = time.time_ns()
    time.sleep(args.window)
    after = {n: _cpu_seconds(p) for n, p in pids.items() if os.path.exists(f"/proc/{p}")}
    wall1 = time.time_ns()
    proc.communicate()
    data = json.loads(report.read_text())
    sim_s, counts = (
        _window_messages(Path(data["mcap"]), wall0, wall1) if data.get("mcap") else (0.0, {})
    )
    return {
        "rtf": data.get("real_time_factor"),
        "result": data.get("result"),
        "sim_s": sim_s,
        "cpu": {n: after[n] - before[n] for n in after},
        "counts": counts,
        "phases": {n: s.get("cpu_by_phase_s", {}) for n, s in data.get("nodes", {}).items()},
        "sim_total_s": data.get("sim_time_s") or 0.0,
    }


def _median(values: list[float]) -> float:
    return statistics.median(values) if values else float("nan")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument(
        "--duration", type=float, default=6.0, help="simulated seconds of each run"
    )
    parser.add_argument(
        "--settle", type=float, default=1.0, help="wall s after connection before sampling"
    )
    parser.add_argument("--window", type=float, default=3.0, help="sampling window, wall s")
    parser.add_argument("extra", nargs="*", help="more run.py options (after --)")
    args = parser.parse_args()
    runs = []
    for i in range(args.runs):
        run = one_run(args, args.extra)
        runs.append(run)
        print(
            f"run {i + 1}/{args.runs}: {run['result']}, {run['rtf']}x real time,"
            f" {run['sim_s']:.2f} simulated s in the window",
            flush=True,
        )
    good = [r for r in runs if r["sim_s"] > 0]
    if not good:
        print("no run advanced simulated time in its window")
        return 1
    rtfs = [r["rtf"] for r in runs if r["rtf"]]
    print(
        f"\nreal-time factor: median {_median(rtfs):.2f}x of {len(rtfs)} runs (min"
        f" {min(rtfs):.2f}, max {max(rtfs):.2f})"
    )
    nodes = sorted({n for r in good for n in r["cpu"]})
    print(f"\n{'node':<22}{'CPU s per sim s':>16}   work loop by phase (s per sim s, whole run)")
    total = []
    for r in good:
        total.append(sum(r["cpu"].values()) / r["sim_s"])
    for name in nodes:
        cpu = _median([r["cpu"][name] / r["sim_s"] for r in good if name in r["cpu"]])
        phases = {}
        for r in good:
            for phase, s in r["phases"].get(name, {}).items():
                phases.setdefault(phase, []).append(
                    s / r["sim_total_s"] if r["sim_total_s"] else 0.0
                )
        text = ", ".join(
            f"{p} {_median(v):.3f}"
            for p, v in sorted(phases.items(), key=lambda kv: -_median(kv[1]))
        )
        print(f"{name:<22}{cpu:>16.3f}   {text}")
    print(
        f"{'total':<22}{_median(total):>16.3f}   ({os.cpu_count()} cores: {os.cpu_count():.1f} CPU"
        " s per wall s)"
    )
    topics = sorted({t for r in good for t in r["counts"]})
    print(f"\n{'topic':<30}{'messages per sim s':>20}")
    for topic in topics:
        print(
            f"{topic:<30}{_median([r['counts'].get(topic, 0) / r['sim_s'] for r in good]):>20.1f}"
        )
    total_msgs = _median([sum(r["counts"].values()) / r["sim_s"] for r in good])
    print(f"{'all':<30}{total_msgs:>20.1f}")
    return 0 if all(r["result"] == "SUCCESS" for r in runs) else 1


if __name__ == "__main__":
    sys.exit(main())
