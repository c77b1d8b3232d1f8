#!/usr/bin/env python3
"""What ``run.py --live`` costs the graph: runs with and without it, alternated, side by side.

A benchmark script, not a test.

    .venv/bin/python bench/live_overhead.py [--pairs 5] [--duration 4] [--busy-loops 0]

Each pair is one plain run and one ``--live`` run with a Foxglove client (Foxglove's own WebSocket
client, ``tools/foxglove_reader/live.mjs``, decoding every message) subscribed for the whole run to
what the layout ``docs/foxglove_layout.json`` shows: the 3D scene (the robot, the frames, the four
``*/scene`` topics) and the topics of its plots and panels. Prints each run's result and speed
(simulated s per wall s, from the run report), the median speed of each kind, their ratio, and
whether the two kinds recorded the same payloads (lockstep: the live view must not change the run).
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
_spec = importlib.util.spec_from_file_location("repeat_runs", ROOT / "bench" / "repeat_runs.py")
_repeat = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(_repeat)
payload_hashes = _repeat.payload_hashes


def layout_topics() -> list[str]:
    """Return the topics docs/foxglove_layout.json shows.

    Its 3D panel's and those its plots and panels read.
    """
    layout = json.loads((ROOT / "docs" / "foxglove_layout.json").read_text())
    topics = {"/tf", "/tf_static"}
    for config in layout["configById"].values():
        topics.update(config.get("topics", {}))
        paths = [p["value"] for p in config.get("paths", [])] + (
            [config["topicPath"]] if "topicPath" in config else []
        )
        topics.update(path.split(".", 1)[0] for path in paths)
    return sorted(topics)


WATCHED = layout_topics()


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def one_run(live: bool, duration: float) -> dict:
    tmp = Path(tempfile.mkdtemp(prefix="geograsp_live_"))
    report = tmp / "report.json"
    cmd = [
        sys.executable,
        str(ROOT / "run.py"),
        "--quiet",
        "--duration",
        str(duration),
        "--report",
        str(report),
        "--record",
        str(tmp / "rec"),
    ]
    client = None
    if live:
        port = _free_port()
        cmd += ["--live", str(port)]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    if live:
        for line in proc.stdout:
            if "graph connected" in line:
                break
        client = subprocess.Popen(
            [
                "node",
                str(ROOT / "tools/foxglove_reader/live.mjs"),
                f"ws://localhost:{port}",
                "600",
                *WATCHED,
            ],
            stdout=subprocess.PIPE,
            text=True,
        )
    proc.communicate()
    if client is not None:
        client.terminate()
        client.wait(10)
    data = json.loads(report.read_text())
    return {
        "live": live,
        "result": data["result"],
        "speed": data["real_time_factor"],
        "hashes": payload_hashes(Path(data["mcap"])),
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--pairs", type=int, default=5)
    parser.add_argument("--duration", type=float, default=4.0, help="simulated s per run")
    parser.add_argument(
        "--busy-loops", type=int, default=0, help="CPU-bound processes running meanwhile"
    )
    args = parser.parse_args()
    busy = [
        subprocess.Popen([sys.executable, "-c", "while True: pass"])
        for _ in range(args.busy_loops)
    ]
    runs = []
    try:
        for i in range(args.pairs):
            for live in ((False, True) if i % 2 == 0 else (True, False)):
                started = time.monotonic()
                row = one_run(live, args.duration)
                runs.append(row)
                print(
                    f"pair {i + 1} {'live ' if live else 'plain'}  {row['result']:8s} speed"
                    f" {row['speed']:.3f}x  ({time.monotonic() - started:.1f} s wall)",
                    flush=True,
                )
    finally:
        for p in busy:
            p.kill()
    plain = [r["speed"] for r in runs if not r["live"]]
    live = [r["speed"] for r in runs if r["live"]]
    print(
        f"median speed: plain {statistics.median(plain):.3f}x, live"
        f" {statistics.median(live):.3f}x; live / plain ="
        f" {statistics.median(live) / statistics.median(plain):.3f}"
    )
    print(
        "successes: plain"
        f" {sum(r['result'] == 'SUCCESS' for r in runs if not r['live'])}/{len(plain)}, live"
        f" {sum(r['result'] == 'SUCCESS' for r in runs if r['live'])}/{len(live)}"
    )
    same = len({json.dumps(r["hashes"], sort_keys=True) for r in runs}) == 1
    print("payloads: identical in every run" if same else "payloads: DIFFER between runs")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
