#!/usr/bin/env python3
"""Measure the CPU budget of the default graph: per-node CPU in steady state and achieved topic rates.

    .venv/bin/python bench/graph_budget.py [--duration 20] [--scenario FILE] [--no-record] [-- run.py options]

Starts ``run.py``, waits until the graph is connected plus a settling time, samples each node
process's CPU time from /proc over a window, and prints a table: node, CPU % of one core, messages/s
it published and received. Rates come from the run report (publisher counters over the node's life).
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

from geograsp_controller.launch import GRAPH  # noqa: E402


def _cpu_seconds(pid: int) -> float:
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _node_pids(parent: int) -> dict[str, int]:
    out = subprocess.run(["ps", "-eo", "pid,ppid,args"], capture_output=True, text=True).stdout.splitlines()[1:]
    pids = {}
    for line in out:
        pid, ppid, *args = line.split()
        if int(ppid) == parent and "-m" in args:
            module = args[args.index("-m") + 1]
            names = {spec.module: spec.name for spec in GRAPH}
            if module in names:
                pids[names[module]] = int(pid)
    return pids


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=20.0, help="simulated seconds of the run")
    parser.add_argument("--settle", type=float, default=4.0, help="seconds after connection before sampling")
    parser.add_argument("--window", type=float, default=10.0, help="sampling window, s")
    parser.add_argument("--scenario", default=str(ROOT / "config/scenarios/parabola.yaml"))
    parser.add_argument("--no-record", action="store_true")
    parser.add_argument("extra", nargs="*", help="more run.py options (after --)")
    args = parser.parse_args()
    report = Path(tempfile.mkdtemp()) / "report.json"
    cmd = [sys.executable, str(ROOT / "run.py"), "--duration", str(args.duration), "--scenario", args.scenario,
           "--quiet", "--report", str(report), *(["--no-record"] if args.no_record else []), *args.extra]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    for line in proc.stdout:
        if "graph connected" in line:
            break
    time.sleep(args.settle)
    pids = _node_pids(proc.pid)
    before = {n: _cpu_seconds(p) for n, p in pids.items()}
    t0, wall0 = time.monotonic(), time.time_ns()
    time.sleep(args.window)
    after = {n: _cpu_seconds(p) for n, p in pids.items()}
    window, wall1 = time.monotonic() - t0, time.time_ns()
    out, _ = proc.communicate()
    data = json.loads(report.read_text())
    print(f"{'node':<22}{'CPU % of a core':>16}{'published msg/s':>18}{'received msg/s':>16}")
    total = 0.0
    for name in sorted(pids):
        cpu = 100.0 * (after[name] - before[name]) / window
        total += cpu
        wall = data["nodes"].get(name, {}).get("wall_s", 1.0) or 1.0
        print(f"{name:<22}{cpu:>16.1f}{_sum(data, name, 'published', wall):>18.0f}"
              f"{_sum(data, name, 'received', wall):>16.0f}")
    print(f"{'total':<22}{total:>16.1f}   (of {100 * os.cpu_count():.0f} on {os.cpu_count()} cores)")
    if data.get("mcap"):
        print("topic rates in the same window (messages the recorder received):")
        for topic, n in sorted(_recorded_counts(Path(data["mcap"]), wall0, wall1).items()):
            print(f"  {topic:<28}{n * 1e9 / (wall1 - wall0):>10.1f} Hz")
    print(f"run.py exit {proc.returncode}; exit codes {data['exit_codes']}")
    return 0 if proc.returncode == 0 else 1


def _recorded_counts(path: Path, start_ns: int, end_ns: int) -> dict[str, int]:
    from mcap.reader import make_reader

    counts: dict[str, int] = {}
    with open(path, "rb") as f:
        for _schema, channel, message in make_reader(f).iter_messages(start_time=start_ns, end_time=end_ns):
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
    return counts


def _sum(data: dict, node: str, key: str, wall: float) -> float:
    return sum(data["nodes"].get(node, {}).get(key, {}).values()) / wall


if __name__ == "__main__":
    sys.exit(main())
