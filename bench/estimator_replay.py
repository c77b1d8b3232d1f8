#!/usr/bin/env python3
"""Object-estimator variants on the Monte Carlo families' motions, offline.

A benchmark, not a test.

    .venv/bin/python bench/estimator_replay.py [--trials 8] [--seed 0] [--families a,b]
        [--variant NAME='{"steady_jerk_sigma": 1.0}' ...]

For each family it draws ``--trials`` trials exactly as ``geograsp evaluate`` does (same seeds),
samples the object's scripted motion with the simulated OPTOTRAK (its noise model, the trial's
marker noise and occlusion episode; no arm, so no occlusion by it) at 1 kHz until the object
reaches the grasp surface, and feeds every variant of the estimator (``EstimatorConfig`` fields as
JSON; the default variant is the shipped configuration) the same samples. It prints the rms error
against the script at 250 Hz (the control rate) of the reported position (mm), velocity (mm/s,
``smooth_velocity=True`` as the grasp cycle asks) and acceleration (m/s^2), after the first 0.3 s
and while samples arrive, and the share of cycles each filter was reported. A variant costs
seconds, so a filter idea is judged here before any closed-loop evaluation.
"""

from __future__ import annotations

import argparse
import json
import math
import sys

import numpy as np

from geograsp_controller.object_estimator import FAST, STEADY, EstimatorConfig, ObjectEstimator
from geograsp_core.arm_model import load_arm_model
from geograsp_evaluation.families import FAMILIES, sample_trial, trial_seed
from optotrak_bridge.tracker_model import OptotrakModel, TrackerConfig

SAMPLE_RATE = 1000.0  # Hz, as the evaluation's OPTOTRAK
CONTROL_EVERY = 4  # samples per control cycle (250 Hz)
SETTLE = 0.3  # s ignored at the start of each trial


def record(family: str, index: int, seed: int, arm) -> dict:
    """Stamped OPTOTRAK samples of one trial's object motion and the script's state at each stamp.

    Stamped OPTOTRAK samples of one trial's object motion, up to the grasp surface, and the
    script's state at each stamp.
    """
    spec = sample_trial(family, "geometric-quintic", trial_seed(seed, family, index))
    scenario, config = spec.build()
    rng = np.random.default_rng(spec.seed)
    tracker = OptotrakModel(TrackerConfig(noise_sigma=config.noise_sigma), arm, rng)
    rows = []
    for k in range(int(scenario.duration * SAMPLE_RATE)):
        t = k / SAMPLE_RATE
        truth = scenario.motion.state(t)
        if scenario.surface.approach(truth.position, truth.velocity, truth.acceleration)[0] <= 0.0:
            break  # at the grasp surface: the hand has it from here
        hidden = (
            config.dropout is not None
            and config.dropout[0] <= t < config.dropout[0] + config.dropout[1]
        )
        sample = tracker.sample(truth.position, (0.0, 0.0, 0.0, 1.0), None, np.full(2, not hidden))
        rows.append((t, sample, truth))
    return {"family": family, "rows": rows}


def replay(trial: dict, config: EstimatorConfig) -> tuple[np.ndarray, np.ndarray]:
    """Replay a trial's samples through the estimator variants.

    (errors (n, 9): position, velocity, acceleration against the script; reported filter (n,)).
    """
    estimator = ObjectEstimator(config)
    errors, reported = [], []
    for k, (t, sample, truth) in enumerate(trial["rows"]):
        if sample.valid:
            estimator.update(t, sample.centre, sample.covariance)
        if (
            k % CONTROL_EVERY
            or t < SETTLE
            or not estimator.initialized
            or estimator.time_since_measurement(t) > 0.003
        ):
            continue
        state, _ = estimator.state_at(t, smooth_velocity=True)
        errors.append(
            np.concatenate(
                [
                    state.position - truth.position,
                    state.velocity - truth.velocity,
                    state.acceleration - truth.acceleration,
                ]
            )
        )
        reported.append(estimator.reporting_filter)
    return np.array(errors), np.array(reported)


def _rms(errors: np.ndarray, columns: slice) -> float:
    return (
        float(np.sqrt(np.mean(np.sum(errors[:, columns] ** 2, axis=1))))
        if len(errors)
        else math.nan
    )


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=8, help="trials per family")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--families", default=",".join(FAMILIES))
    parser.add_argument(
        "--variant",
        action="append",
        default=[],
        metavar="NAME=JSON",
        help="EstimatorConfig fields as JSON, e.g. steady='{\"steady_jerk_sigma\": 1.0}'",
    )
    args = parser.parse_args()
    families = [f for f in args.families.split(",") if f]
    unknown = [f for f in families if f not in FAMILIES]
    if unknown or args.trials < 1:
        print(
            (
                f"error: unknown families {unknown}; choose from {', '.join(FAMILIES)}"
                if unknown
                else "error: --trials must be at least 1"
            ),
            file=sys.stderr,
        )
        return 2
    variants = {"shipped": EstimatorConfig()}
    for item in args.variant:
        name, _, text = item.partition("=")
        try:
            variants[name] = EstimatorConfig(**json.loads(text))
        except (json.JSONDecodeError, TypeError, ValueError) as exc:
            print(f"error: variant {item!r}: {exc}", file=sys.stderr)
            return 2
    arm = load_arm_model()
    print(
        f"{args.trials} trials per family, seed {args.seed}; rms after {SETTLE} s at 250 Hz"
        " (position mm / velocity mm/s / acceleration m/s^2; share of cycles reported by the"
        " steady filter)"
    )
    for family in families:
        trials = [record(family, i, args.seed, arm) for i in range(args.trials)]
        for name, config in variants.items():
            results = [replay(trial, config) for trial in trials]
            errors = np.concatenate([e for e, _ in results if len(e)])
            reported = np.concatenate([r for _, r in results if len(r)])
            steady = float(np.mean(reported == STEADY)) if len(reported) else math.nan
            print(
                f"  {family:14s} {name:12s} {1e3 * _rms(errors, slice(0, 3)):6.3f} /"
                f" {1e3 * _rms(errors, slice(3, 6)):6.1f} / {_rms(errors, slice(6, 9)):5.2f};"
                f" steady {100 * steady:3.0f} %, fast"
                f" {100 * float(np.mean(reported == FAST)):3.0f} %"
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
