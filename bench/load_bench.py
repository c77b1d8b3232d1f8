#!/usr/bin/env python3
"""Load and chaos (#10 item 7; a benchmark, not a test).

    .venv/bin/python bench/load_bench.py [--duration 60] [--trials 20] [--skip-graph]
    [--skip-chaos]

1. **Doubled sensor rates through the graph**: run.py for ``--duration`` simulated s with every
   sensor stream at twice its default rate (joint states 1 kHz, object truth 500 Hz, OPTOTRAK 2
   kHz, IR 2 kHz), recording on. Prints per topic the messages published (publisher counters) and
   recorded, the drops the recorder found in the sequence numbers, and each node's resident memory
   early and late in the run (bounded memory: the late value should not keep growing).
2. **Chaos in-process** (the evaluation harness): marker noise x3 (0.3 mm), 50 ms uniform latency
   jitter and 10 % of the OPTOTRAK samples dropped; success rate (95 % Wilson) and safety
   violations per family and controller, side by side with the nominal conditions on the same
   trials.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "bench"))

from graph_budget import _node_pids  # noqa: E402

# the sensors sample on physics steps: doubling their rates doubles the physics rate too
DOUBLED = [
    "sarcos_sim:physics_rate=2000.0",
    "sarcos_sim:joint_state_rate=1000.0",
    "sarcos_sim:truth_rate=500.0",
    "optotrak_bridge:sample_rate=2000.0",
    "ir_proximity:sample_rate=2000.0",
]


def _rss_mb(pid: int) -> float:
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    return float("nan")


def doubled_rates(duration: float) -> None:
    from geograsp_recorder.bag_tools import summarize

    out = Path(tempfile.mkdtemp(prefix="load_bench_"))
    report = out / "report.json"
    cmd = [
        sys.executable,
        str(ROOT / "run.py"),
        "--duration",
        str(duration),
        "--record",
        str(out / "rec"),
        "--quiet",
        "--report",
        str(report),
    ] + [a for p in DOUBLED for a in ("--param", p)]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    for line in proc.stdout:
        if "graph connected" in line:
            break
    time.sleep(min(10.0, duration / 4))
    pids = _node_pids(proc.pid)
    early = {n: _rss_mb(p) for n, p in pids.items()}
    time.sleep(max(0.0, duration - min(10.0, duration / 4) - 5.0))
    late = {n: _rss_mb(p) for n, p in pids.items()}
    proc.communicate()
    data = json.loads(report.read_text())
    summary = summarize(data["mcap"])
    in_file = {t.topic: t.count for t in summary.topics}
    print(
        f"doubled sensor rates for {duration:g} s (exit {proc.returncode}, grasp"
        f" {data['result']}):"
    )
    print(f"  {'topic':<28}{'published':>10}{'recorded':>10}{'rate Hz':>10}")
    for t in summary.topics:
        sent = data["topic_counts"].get(t.topic)
        if sent is not None:
            print(f"  {t.topic:<28}{sent:>10}{in_file[t.topic]:>10}{t.rate_hz:>10.1f}")
    print(f"  drops found by the recorder: {summary.metadata.get('geograsp_drops', {})}")
    print(f"  {'node':<22}{'RSS early MB':>14}{'RSS late MB':>13}")
    for n in sorted(early):
        print(f"  {n:<22}{early[n]:>14.1f}{late.get(n, float('nan')):>13.1f}")


def chaos(trials: int) -> None:
    import dataclasses

    from geograsp_core.arm_model import load_arm_model
    from geograsp_evaluation.campaign import run_campaign
    from geograsp_evaluation.families import sample_trial, trial_seed
    from geograsp_evaluation.report import summarize

    home = load_arm_model().home
    families, controllers = ("parabola", "sinusoid-low", "handover"), (
        "geometric-quintic",
        "replan-cv",
    )
    nominal = [
        sample_trial(f, c, trial_seed(0, f, i), home)
        for i in range(trials)
        for f in families
        for c in controllers
    ]
    rough = []
    for spec in nominal:
        config = dict(
            spec.config,
            noise_sigma=3 * spec.config["noise_sigma"],
            latency_jitter=0.05,
            sample_drop_probability=0.1,
        )
        rough.append(dataclasses.replace(spec, config=config))
    results = {}
    for label, specs in (("nominal", nominal), ("noise x3, 50 ms jitter, 10 % drops", rough)):
        run = run_campaign(specs, jobs=2, progress=False)
        results[label] = summarize(run.records)
    print(
        f"\nchaos in-process ({trials} trials per family and controller, the same trials in both"
        " conditions):"
    )
    print(f"  {'controller':<20}{'family':<15}{'nominal':>22}{'chaos':>22}{'violations':>12}")
    for c in controllers:
        for f in families:
            a, b = results["nominal"][c][f], results["noise x3, 50 ms jitter, 10 % drops"][c][f]

            def cell(e):
                return (
                    f"{100 * e['success_rate']:.0f} % [{100 * e['ci95'][0]:.0f},"
                    f" {100 * e['ci95'][1]:.0f}]"
                )

            print(f"  {c:<20}{f:<15}{cell(a):>22}{cell(b):>22}{b['safety_violations']:>12}")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=60.0)
    parser.add_argument("--trials", type=int, default=20)
    parser.add_argument("--skip-graph", action="store_true")
    parser.add_argument("--skip-chaos", action="store_true")
    args = parser.parse_args()
    if not args.skip_graph:
        doubled_rates(args.duration)
    if not args.skip_chaos:
        chaos(args.trials)
    return 0


if __name__ == "__main__":
    sys.exit(main())
