#!/usr/bin/env python3
"""Run ``run.py`` several times and print what each run gave.

Result, speed, and a hash per topic of every message payload in its recording (a benchmark script,
not a test).

    .venv/bin/python bench/repeat_runs.py [--runs 5] [--busy-loops 2] [--seed N] [--scenario FILE]
                                          [-- more run.py options]

``--busy-loops N`` starts N ``python3 -c "while True: pass"`` processes for the whole measurement
(CPU taken away, as on a loaded CI machine). Each run records; the hashes are SHA-256 over the
serialized messages of ``/sarcos/joint_command``, ``/optotrak/object_pose``, ``/ir/proximity`` and
``/grasp/status`` in the order they were recorded. In lockstep, runs with the same seed must give
identical hashes and identical report numbers, whatever the load; the last lines say whether they
did.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
TOPICS = ("/sarcos/joint_command", "/optotrak/object_pose", "/ir/proximity", "/grasp/status")
REPORT_KEYS = (
    "result",
    "contact_time_s",
    "position_error_m",
    "velocity_error_mps",
    "acceleration_error_mps2",
    "transitions",
)


def payload_hashes(mcap: Path) -> dict[str, str]:
    """SHA-256 per topic over the messages' serialized payloads, in the file's order."""
    from mcap.reader import make_reader

    digests = {t: hashlib.sha256() for t in TOPICS}
    with open(mcap, "rb") as f:
        reader = make_reader(f)
        for _schema, channel, message in reader.iter_messages(
            topics=list(TOPICS), log_time_order=False
        ):
            digests[channel.topic].update(message.data)
    return {t: d.hexdigest()[:16] for t, d in digests.items()}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument(
        "--busy-loops", type=int, default=0, help="CPU-bound processes running meanwhile"
    )
    parser.add_argument("--seed", type=int, help="run.py --seed (default: the scenario's)")
    parser.add_argument("--scenario", default=str(ROOT / "config/scenarios/parabola.yaml"))
    parser.add_argument("--no-hash", action="store_true", help="do not record (no payload hashes)")
    args, extra = parser.parse_known_args()
    extra = [a for a in extra if a != "--"]
    busy = [
        subprocess.Popen([sys.executable, "-c", "while True: pass"])
        for _ in range(args.busy_loops)
    ]
    rows = []
    try:
        for i in range(args.runs):
            tmp = Path(tempfile.mkdtemp(prefix="geograsp_repeat_"))
            report = tmp / "report.json"
            cmd = [
                sys.executable,
                str(ROOT / "run.py"),
                "--scenario",
                args.scenario,
                "--quiet",
                "--report",
                str(report),
            ]
            cmd += ["--no-record"] if args.no_hash else ["--record", str(tmp / "rec")]
            if args.seed is not None:
                cmd += ["--seed", str(args.seed)]
            start = time.monotonic()
            code = subprocess.run(
                cmd + extra, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
            ).returncode
            wall = time.monotonic() - start
            data = json.loads(report.read_text()) if report.exists() else {}
            hashes = payload_hashes(Path(data["mcap"])) if data.get("mcap") else {}
            rows.append((code, data, hashes))
            err = data.get("position_error_m")
            print(
                f"run {i + 1}: exit {code}, {data.get('result')}, {data.get('time_mode')}, seed"
                f" {data.get('seed')}, contact"
                f" {1e3 * err if err is not None else float('nan'):.4f} mm,"
                f" {data.get('real_time_factor')}x real time, {wall:.1f} s wall"
                + "".join(f"\n    {t:24s} {h}" for t, h in hashes.items()),
                flush=True,
            )
    finally:
        for p in busy:
            p.kill()
    ok = sum(1 for code, data, _ in rows if code == 0 and data.get("result") == "SUCCESS")
    print(
        f"successes: {ok} of {len(rows)}"
        + (f" with {args.busy_loops} busy loops" if args.busy_loops else "")
    )
    speeds = [d["real_time_factor"] for _, d, _ in rows if d.get("real_time_factor")]
    if speeds:
        print(
            f"speed: median {statistics.median(speeds):.2f}x real time (min {min(speeds):.2f}, max"
            f" {max(speeds):.2f})"
        )
    if not args.no_hash and rows:
        same_hashes = all(h == rows[0][2] and h for _, _, h in rows)
        same_numbers = all(
            all(d.get(k) == rows[0][1].get(k) for k in REPORT_KEYS) for _, d, _ in rows
        )
        print(f"payload hashes identical in every run: {'yes' if same_hashes else 'NO'}")
        print(f"report numbers identical in every run: {'yes' if same_numbers else 'NO'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
