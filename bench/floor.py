#!/usr/bin/env python3
"""The simulator's floor: the same seeds run bare, as an in-process trial, and through the graph.

    .venv/bin/python bench/floor.py [--families LIST] [--seeds N] [--no-graph] [--graph-runs N]
    [--compose | --no-compose]

For each family (``geograsp_evaluation.families``) and seed it runs, side by side in this process:

- **trial**: the full in-process trial (``geograsp_evaluation.trial.run_trial``: simulator,
  OPTOTRAK and IR models, estimator, task, IK), keeping the joint commands it issued;
- **bare**: the bare simulator (servo, dynamics and physics, no sensors, estimator or task)
  replaying those commands over the same simulated span (``replay_physics``): the floor the trial
  stands on.

Each seed's trial runs once untimed first (its commands for the bare replay, and every compiled
kernel loaded from numba's cache, as in a campaign's steady state); the timed trial and the bare
replay then alternate which goes first from seed to seed, so that a machine whose speed drifts
slows both alike. For the default scenario (``config/scenarios/parabola.yaml``, its own seed, its
whole duration) it also runs **graph**: ``run.py`` in lockstep with recording on, from the moment
the graph is connected to the end.

It prints CPU s and wall s per simulated s for each way (medians over the seeds), and the two
ratios the project is judged by: trial / bare in CPU (per family; the median of the per-seed
ratios) and graph / trial in wall time (the graph has both cores, the trial one). Graph CPU is
every node process's CPU from the moment the graph is connected to its exit. It also prints the
trials per second that two cores run (each family's, and over all of them): with nothing but the
bare physics, the ceiling no campaign of those families can pass, and whole in-process trials.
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

from geograsp_bringup.run_report import process_cpu  # noqa: E402
from geograsp_core.arm_model import load_arm_model  # noqa: E402
from geograsp_core.scenario import load_scenario  # noqa: E402
from geograsp_evaluation.families import FAMILIES, sample_trial, trial_seed  # noqa: E402
from geograsp_evaluation.trial import TrialConfig, replay_physics, run_trial  # noqa: E402

DEFAULT_SCENARIO = ROOT / "config" / "scenarios" / "parabola.yaml"


def _timed(function):
    """Run ``function()``; return (its value, CPU s of this process, wall s)."""
    cpu, wall = time.process_time(), time.perf_counter()
    value = function()
    return value, time.process_time() - cpu, time.perf_counter() - wall


def trial_and_bare(scenario, seed, config, arm, bare_first: bool, stop_at_end: bool = True):
    """Run the trial and the bare replay of its commands; return both ways' figures per sim s."""

    def trial():
        return run_trial(
            scenario, seed, config, arm=arm, stop_at_end=stop_at_end, keep_commands=True
        )

    result = trial()  # untimed: the commands for the bare replay, and every kernel loaded
    if not bare_first:
        result, trial_cpu, trial_wall = _timed(trial)
    steps = round(result.sim_time * config.physics_rate)
    commands = result.extra["commands"]
    sim, bare_cpu, bare_wall = _timed(
        lambda: replay_physics(scenario, commands, steps, config, arm=arm)
    )
    if bare_first:
        result, trial_cpu, trial_wall = _timed(trial)
    span = result.sim_time
    return {
        "result": result.result,
        "sim_s": span,
        "trial_cpu": trial_cpu / span,
        "trial_wall": trial_wall / span,
        "bare_cpu": bare_cpu / sim,
        "bare_wall": bare_wall / sim,
    }


def _cpu_seconds(pid: int) -> float:
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _children(parent: int) -> list[int]:
    lines = subprocess.run(
        ["ps", "-eo", "pid,ppid"], capture_output=True, text=True
    ).stdout.splitlines()[1:]
    return [int(p) for p, pp in (line.split() for line in lines) if int(pp) == parent]


def graph_run(scenario_path: Path, compose: bool | None) -> dict:
    """Run ``run.py`` on the scenario (lockstep, recording on); its figures per simulated s."""
    folder = Path(tempfile.mkdtemp(prefix="floor_"))
    report = folder / "report.json"
    cmd = [
        sys.executable,
        str(ROOT / "run.py"),
        "--scenario",
        str(scenario_path),
        "--record",
        str(folder),
        "--quiet",
        "--report",
        str(report),
    ]
    if compose is not None:
        cmd.append("--compose" if compose else "--no-compose")
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    at_connect = 0.0
    output = []
    for line in proc.stdout:
        output.append(line)
        if "graph connected" in line:
            at_connect = sum(_cpu_seconds(pid) for pid in _children(proc.pid))
            break
    output += proc.stdout.readlines()
    proc.wait()
    if not report.exists():
        raise RuntimeError("run.py wrote no report:\n" + "".join(output[-20:]))
    data = json.loads(report.read_text())
    sim = data["sim_time_s"]
    cpu = sum(p["cpu_s"] for p in process_cpu(data).values()) - at_connect
    return {
        "result": data["result"],
        "sim_s": sim,
        "graph_wall": data["running_wall_time_s"] / sim,
        "graph_cpu": cpu / sim,
        "connected_s": data.get("connected_after_s"),
    }


def _median(values) -> float:
    values = [v for v in values if v == v]
    return statistics.median(values) if values else float("nan")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--families", default=",".join(FAMILIES), help="comma-separated")
    parser.add_argument("--seeds", type=int, default=3, help="trials per family")
    parser.add_argument("--base-seed", type=int, default=0)
    parser.add_argument("--controller", default="geometric-quintic")
    parser.add_argument("--no-graph", action="store_true", help="skip the graph run")
    parser.add_argument("--graph-runs", type=int, default=1)
    layout = parser.add_mutually_exclusive_group()
    layout.add_argument("--compose", dest="compose", action="store_true", default=None)
    layout.add_argument("--no-compose", dest="compose", action="store_false")
    args = parser.parse_args()
    arm = load_arm_model()
    families = [f.strip() for f in args.families.split(",") if f.strip()]
    print(
        f"{'family':<17}{'bare CPU':>9}{'trial CPU':>10}{'trial/bare':>11}"
        f"{'bare wall':>10}{'trial wall':>11}{'floor/s':>9}{'trial/s':>9}   (s per simulated s;"
        f" median of {args.seeds} seeds; floor/s, trial/s: trials per s on two cores, bare and"
        " whole)",
        flush=True,
    )
    worst, bare_trials, whole_trials = 0.0, [], []
    for family in families:
        rows = []
        for i in range(args.seeds):
            seed = trial_seed(args.base_seed, family, i)
            scenario, config = sample_trial(family, args.controller, seed, arm.home).build()
            rows.append(trial_and_bare(scenario, seed, config, arm, bare_first=bool(i % 2)))
        ratio = _median([r["trial_cpu"] / r["bare_cpu"] for r in rows])
        worst = max(worst, ratio)
        bare_trials += [r["bare_wall"] * r["sim_s"] for r in rows]
        whole_trials += [r["trial_wall"] * r["sim_s"] for r in rows]
        print(
            f"{family:<17}{_median([r['bare_cpu'] for r in rows]):>9.3f}"
            f"{_median([r['trial_cpu'] for r in rows]):>10.3f}{ratio:>10.2f}x"
            f"{_median([r['bare_wall'] for r in rows]):>10.3f}"
            f"{_median([r['trial_wall'] for r in rows]):>11.3f}"
            f"{2.0 / _median([r['bare_wall'] * r['sim_s'] for r in rows]):>9.2f}"
            f"{2.0 / _median([r['trial_wall'] * r['sim_s'] for r in rows]):>9.2f}",
            flush=True,
        )
    print(f"worst family: trial / bare {worst:.2f}x in CPU (goal: at most 1.5x)")
    print(
        "trials per s on two cores over these families:"
        f" {2.0 * len(bare_trials) / sum(bare_trials):.2f} with nothing but the physics (the"
        " ceiling of `geograsp evaluate`),"
        f" {2.0 * len(whole_trials) / sum(whole_trials):.2f} whole trials (in process, without"
        " the campaign's own work)"
    )
    if args.no_graph:
        return 0
    scenario = load_scenario(DEFAULT_SCENARIO)
    print(f"\ndefault scenario '{scenario.name}', seed {scenario.seed}, its whole duration:")
    for run in range(args.graph_runs):
        ways = trial_and_bare(
            scenario, scenario.seed, TrialConfig(), arm, bool(run % 2), stop_at_end=False
        )
        ways.update(graph_run(DEFAULT_SCENARIO, args.compose))
        print(
            f"run {run + 1}: bare {ways['bare_cpu']:.3f} CPU / {ways['bare_wall']:.3f} wall,"
            f" trial {ways['trial_cpu']:.3f} / {ways['trial_wall']:.3f},"
            f" graph {ways['graph_cpu']:.3f} / {ways['graph_wall']:.3f} s per simulated s"
            f" ({ways['result']}; graph connected after {ways['connected_s']} s):"
            f" trial / bare {ways['trial_cpu'] / ways['bare_cpu']:.2f}x in CPU,"
            f" graph / trial {ways['graph_wall'] / ways['trial_wall']:.2f}x in wall time"
            f" (goal: at most 2x), graph at {1.0 / ways['graph_wall']:.2f}x real time",
            flush=True,
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
