#!/usr/bin/env python3
"""Where a trial's time goes.

The per-step cost of each part of the in-process trial, in microseconds per simulated millisecond
(a benchmark script, not a test).

    .venv/bin/python bench/profile_trial.py [--families LIST] [--controller NAME] [--seed S]
    [--repeat N]

Runs one trial of each family (``geograsp_evaluation.families``) with the functions of each part
wrapped by a timer that counts its exclusive time (time in a nested wrapped part goes to that
part), and prints a table: one row per part, one column per family, in us of wall time per ms of
simulated time (1000 us/ms is real time on one core). The parts are the graph's per-step work,
which the nodes run too:

servo, dynamics and physics (the simulator), tracker and occlusion (the OPTOTRAK bridge), filters
and weave fit (the estimator), IR model and IR localization (the IR node), task and IK (the
controller), and the rest of the trial loop. ``--repeat N`` runs each trial N times and keeps the
fastest (the least disturbed).
"""

from __future__ import annotations

import argparse
import sys
import time
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

# part -> the functions whose exclusive time is that part's ("module:Class.method" or
# "module:function")
PARTS = {
    "servo": [
        "sarcos_sim.cell:SarcosCell.step",
        "sarcos_sim.cell:SarcosCell.arm_state",
        "sarcos_sim.cell:SarcosCell.object_truth",
        "sarcos_sim.sim_core:SimCore.advance",
        "sarcos_sim.sim_core:SimCore.state",
    ],
    "dynamics": [
        "sarcos_sim.cell:SarcosCell.gravity_compensation",
        # the servo's dynamic feed-forward (M qdd + C qd, PyBullet's inverse dynamics) and the
        # static torques
        "sarcos_sim.cell_arm:ArmInverseDynamics.feed_forward",
        "sarcos_sim.cell_arm:ArmInverseDynamics.torques",
    ],
    "physics": ["sarcos_sim.cell:_stepSimulation"],
    "tracker": [
        "optotrak_bridge.sampler:OptotrakSampler.observe",
        "optotrak_bridge.tracker_model:OptotrakModel.sample",
        "optotrak_bridge.sampler:OptotrakSampler.release",
    ],
    "occlusion": ["optotrak_bridge.tracker_model:OptotrakModel.visibility"],
    "filters": [
        "geograsp_controller.object_estimator:ObjectEstimator.update",
        "geograsp_controller.object_estimator:ObjectEstimator.state_at",
    ],
    "weave fit": [
        "geograsp_controller.weave_fit:WeaveFit.add",
        "geograsp_controller.weave_fit:WeaveFit.estimate",
    ],
    "IR model": ["ir_proximity.sampler:IrSampler.observe"],
    "IR localization": ["ir_proximity.sampler:IrSampler.localize"],
    "task": [
        "geograsp_controller.control_cycle:ControlCycle.step",
        "geograsp_controller.grasp_task:GraspTask.step",
    ],
    "IK": [
        "geograsp_core.kinematics:ik_nearest",
        "geograsp_core.kinematics:joint_rates_along",
        "geograsp_controller.setpoint_shaping:JointSetpoint.singularity_sigma",
    ],
}


class PartClock:
    """Exclusive wall time per part: entering a wrapped function pauses the part of the caller."""

    def __init__(self) -> None:
        self.total = defaultdict(float)
        self._stack: list[tuple[str, float]] = []

    def wrap(self, part: str, fn):
        clock = self

        def timed(*args, **kwargs):
            now = time.perf_counter()
            if clock._stack:
                outer, since = clock._stack[-1]
                clock.total[outer] += now - since
            clock._stack.append((part, now))
            try:
                return fn(*args, **kwargs)
            finally:
                end = time.perf_counter()
                _, since = clock._stack.pop()
                clock.total[part] += end - since
                if clock._stack:
                    outer, _ = clock._stack[-1]
                    clock._stack[-1] = (outer, end)

        timed.__wrapped__ = fn
        return timed


def _install(clock: PartClock) -> list:
    import importlib

    from geograsp_core.quiet_import import import_quietly

    pybullet = import_quietly("pybullet")  # without its build-time banner

    undo = []
    for part, names in PARTS.items():
        for name in names:
            module_name, attr = name.split(":")
            module = importlib.import_module(module_name)
            if attr == "_stepSimulation":
                # PyBullet's own step, called through the cell's bound client
                original = pybullet.stepSimulation
                pybullet.stepSimulation = clock.wrap(part, original)
                undo.append((pybullet, "stepSimulation", original))
                continue
            owner = module
            if "." in attr:
                cls, attr = attr.split(".")
                owner = getattr(module, cls)
            original = getattr(owner, attr)
            setattr(owner, attr, clock.wrap(part, original))
            undo.append((owner, attr, original))
            if owner is module:
                # modules that imported the function by name call their own reference
                for other in list(sys.modules.values()):
                    if (
                        other is not None
                        and getattr(other, attr, None) is original
                        and other is not module
                    ):
                        setattr(other, attr, clock.wrap(part, original))
                        undo.append((other, attr, original))
    return undo


def main() -> int:
    from geograsp_evaluation.families import FAMILIES, sample_trial, trial_seed
    from geograsp_evaluation.trial import run_trial

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--families", default=",".join(FAMILIES))
    parser.add_argument("--controller", default="geometric-quintic")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--repeat", type=int, default=1)
    args = parser.parse_args()
    families = [f.strip() for f in args.families.split(",") if f.strip()]
    from geograsp_core.arm_model import load_arm_model

    arm = load_arm_model()
    clock = PartClock()
    _install(clock)
    columns: dict[str, dict[str, float]] = {}
    for family in families:
        spec = sample_trial(family, args.controller, trial_seed(args.seed, family, 0), arm.home)
        best = None
        for _ in range(args.repeat):
            clock.total.clear()
            scenario, config = spec.build()
            start = time.perf_counter()
            result = run_trial(scenario, spec.seed, config, arm=arm)
            wall = time.perf_counter() - start
            parts = dict(clock.total)
            parts["rest of the loop"] = wall - sum(parts.values())
            per_ms = {k: 1e6 * v / (result.sim_time * 1e3) for k, v in parts.items()}
            per_ms["total"] = 1e6 * wall / (result.sim_time * 1e3)
            if best is None or per_ms["total"] < best["total"]:
                best = per_ms
        columns[family] = best
        print(
            f"{family}: {result.result}, {result.sim_time:.2f} s simulated in {wall:.2f} s",
            file=sys.stderr,
        )
    rows = list(PARTS) + ["rest of the loop", "total"]
    print(f"us per simulated ms ({args.controller}, one trial per family)")
    print(f"{'part':<18}" + "".join(f"{f:>15}" for f in families))
    for row in rows:
        print(f"{row:<18}" + "".join(f"{columns[f].get(row, 0.0):>15.1f}" for f in families))
    return 0


if __name__ == "__main__":
    sys.exit(main())
