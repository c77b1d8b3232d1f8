"""``geograsp calibrate collect``.

MEAS.csv from a miscalibrated simulated arm seen by the simulated OPTOTRAK.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from geograsp_core.arm_model import load_arm_model
from geograsp_core.errors import CliError
from geograsp_core.calibration_design import observability, plan_poses
from geograsp_core.kinematic_calibration import (
    CalibrationError,
    nominal_parameters,
    write_measurements,
)
from geograsp_core.numeric_csv import write_columns

from .calibration_data import (
    DEFAULT_TOOL,
    collect_measurements,
    true_parameters,
    visible_configurations,
)
from .tracker_model import TrackerConfig


def _progress(text: str) -> None:
    print(f"calibrate collect: {text}", file=sys.stderr, flush=True)


def _plan(args, nominal, arm, rng, tracker):
    """Return planned configurations (rad), printing their observability against random ones.

    The search's progress goes to stderr as it runs (it takes tens of seconds).
    """
    _progress(f"drawing {args.candidates} random poses the OPTOTRAK sees ...")
    candidates = visible_configurations(nominal, args.candidates, rng, arm, tracker=tracker)
    readings = (candidates - nominal.offset) / nominal.gain
    _progress(f"planning {args.rows} of them ...")
    try:
        chosen, planned = plan_poses(
            nominal, readings, args.rows, seed=args.seed, progress=_progress
        )
    except CalibrationError as exc:
        raise CliError(str(exc)) from exc
    random = observability(nominal, readings[rng.choice(len(readings), args.rows, replace=False)])
    print(
        f"planned {args.rows} poses from {len(candidates)} the OPTOTRAK sees: scaled Jacobian "
        f"smallest singular value {planned.smallest:.4g} (random poses: {random.smallest:.4g}), "
        f"condition number {planned.condition_number:.0f} (random: {random.condition_number:.0f})"
    )
    configurations = candidates[chosen]
    if args.poses_out:
        write_columns(
            Path(args.poses_out), [f"q{i}" for i in range(1, 8)], configurations, ["{:.9f}"] * 7
        )
        print(f"wrote {args.poses_out}: the planned joint configurations (rad)")
    return configurations


def cmd_collect(args: argparse.Namespace) -> int:
    if args.rows < 1:
        raise CliError(f"--rows must be positive, got {args.rows}")
    if not args.noise >= 0:
        raise CliError(f"--noise must be >= 0, got {args.noise}")
    if args.plan and args.candidates < args.rows:
        raise CliError(f"--candidates ({args.candidates}) must be at least --rows ({args.rows})")
    rng = np.random.default_rng(args.seed)
    arm = load_arm_model()
    tracker = TrackerConfig(noise_sigma=args.noise)
    nominal = nominal_parameters(arm, tool=DEFAULT_TOOL)
    true = true_parameters(rng, nominal)
    try:
        configurations = _plan(args, nominal, arm, rng, tracker) if args.plan else None
        C, M, skipped = collect_measurements(
            true, args.rows, rng, arm, tracker=tracker, configurations=configurations
        )
    except RuntimeError as exc:
        raise CliError(str(exc)) from exc
    write_measurements(Path(args.out), C, M)
    print(
        f"wrote {args.out}: {len(C)} poses ({skipped} skipped: marker hidden by the arm), "
        f"marker noise {args.noise * 1e3:g} mm per axis"
    )
    if args.truth:
        true.save(Path(args.truth))
        print(
            f"wrote {args.truth}: the true (miscalibrated) parameters, to compare a calibration"
            " with"
        )
    return 0


def register_collect(subparsers) -> None:
    p = subparsers.add_parser(
        "collect", help="MEAS.csv from a miscalibrated simulated arm and OPTOTRAK"
    )
    p.add_argument("--out", required=True, metavar="MEAS.csv")
    p.add_argument("--rows", type=int, default=150, help="poses to record (default 150)")
    p.add_argument(
        "--noise", type=float, default=1e-4, help="OPTOTRAK noise per axis (m, default 1e-4)"
    )
    p.add_argument("--seed", type=int, default=0)
    p.add_argument(
        "--truth", metavar="TRUE.yaml", help="also write the true parameters (CALIB.yaml schema)"
    )
    p.add_argument(
        "--plan",
        action="store_true",
        help=(
            "visit planned poses instead of random ones: those of --candidates visible ones that"
            " maximise the smallest singular value of the scaled Jacobian"
        ),
    )
    p.add_argument(
        "--candidates",
        type=int,
        default=1000,
        metavar="N",
        help="visible random poses the plan chooses from (default 1000)",
    )
    p.add_argument(
        "--poses-out",
        metavar="POSES.csv",
        help="with --plan: also write the planned joint configurations q1..q7 (rad)",
    )
    p.set_defaults(func=cmd_collect)
