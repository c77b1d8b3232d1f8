"""``geograsp calibrate collect``.

MEAS.csv from a miscalibrated simulated arm seen by the simulated OPTOTRAK.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from geograsp_core.arm_model import load_arm_model
from geograsp_core.errors import CliError
from geograsp_core.kinematic_calibration import nominal_parameters, write_measurements

from .calibration_data import DEFAULT_TOOL, collect_measurements, true_parameters
from .tracker_model import TrackerConfig


def cmd_collect(args: argparse.Namespace) -> int:
    if args.rows < 1:
        raise CliError(f"--rows must be positive, got {args.rows}")
    if not args.noise >= 0:
        raise CliError(f"--noise must be >= 0, got {args.noise}")
    rng = np.random.default_rng(args.seed)
    arm = load_arm_model()
    true = true_parameters(rng, nominal_parameters(arm, tool=DEFAULT_TOOL))
    try:
        C, M, skipped = collect_measurements(
            true, args.rows, rng, arm, tracker=TrackerConfig(noise_sigma=args.noise)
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
    p.set_defaults(func=cmd_collect)
