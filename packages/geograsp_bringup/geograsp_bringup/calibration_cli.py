"""``geograsp calibrate kinematics`` and ``geograsp calibrate gravity`` (thesis 3.2, 3.4)."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from geograsp_core.arm_model import load_arm_model
from geograsp_core.errors import CliError
from geograsp_core.gravity_identification import (
    GravityIdentificationError,
    identify_gravity,
    read_torques,
)
from geograsp_core.kinematic_calibration import (
    CalibrationError,
    KinematicParameters,
    calibrate,
    nominal_parameters,
    read_measurements,
)


def _mm(value: float) -> str:
    return "n/a" if math.isnan(value) else f"{value * 1e3:.3f} mm"


def cmd_kinematics(args: argparse.Namespace) -> int:
    try:
        C, M = read_measurements(Path(args.data))
        nominal = (
            KinematicParameters.load(Path(args.nominal))
            if args.nominal
            else nominal_parameters(load_arm_model())
        )
        report = calibrate(C, M, nominal, holdout=args.holdout, seed=args.seed)
    except CalibrationError as exc:
        raise CliError(str(exc)) from exc
    print(
        f"{len(C)} rows: {report.training_rows} for the fit, {report.holdout_rows} held out; "
        f"{report.iterations} iterations"
    )
    print(f"{'marker RMS':<28}{'training':>12}{'held out':>12}")
    for label, a, b in (
        ("nominal", report.rms_nominal, report.holdout_rms_nominal),
        ("base registered (Kabsch)", report.rms_registered, report.holdout_rms_registered),
        ("calibrated", report.rms_calibrated, report.holdout_rms_calibrated),
    ):
        print(f"{label:<28}{_mm(a):>12}{_mm(b):>12}")
    print(
        f"identifiable: {report.rank} combinations of {report.free_parameters} free parameters; "
        f"{len(report.identifiable)} individually"
    )
    print(
        "not individually identifiable (kept at nominal along the unseen directions): "
        + ", ".join(report.unidentifiable)
    )
    report.parameters.save(Path(args.out), report=report.to_dict())
    print(f"wrote {args.out}")
    return 0


def register_kinematics(subparsers) -> None:
    p = subparsers.add_parser(
        "kinematics",
        help="kinematic calibration from joint readings and marker positions (thesis 3.2)",
    )
    p.add_argument(
        "--data", required=True, metavar="MEAS.csv", help="c1..c7 raw joint readings, mx,my,mz (m)"
    )
    p.add_argument(
        "--nominal",
        metavar="NOMINAL.yaml",
        help=(
            "start parameters (default: the thesis DH table, "
            "identity base, zero offsets, configured gains)"
        ),
    )
    p.add_argument(
        "--holdout",
        type=float,
        default=0.2,
        metavar="FRACTION",
        help="rows kept out of the fit to measure accuracy (default 0.2)",
    )
    p.add_argument("--seed", type=int, default=0, help="seed of the hold-out split")
    p.add_argument("--out", required=True, metavar="CALIB.yaml")
    p.set_defaults(func=cmd_kinematics)


def cmd_gravity(args: argparse.Namespace) -> int:
    try:
        Q, TAU = read_torques(Path(args.data))
        report = identify_gravity(Q, TAU, load_arm_model(), holdout=args.holdout, seed=args.seed)
    except GravityIdentificationError as exc:
        raise CliError(str(exc)) from exc
    print(
        f"{report.rows} static poses; {report.rank} identifiable combinations of 28 mass"
        " parameters"
    )
    print(f"{'torque RMS':<22}{'training':>12}{'held out':>12}")
    print(
        f"{'configured model':<22}{report.residual_rms_prior:>10.4f} N"
        f" m{report.holdout_rms_prior:>8.4f} N m"
    )
    print(f"{'identified':<22}{report.residual_rms:>10.4f} N m{report.holdout_rms:>8.4f} N m")
    print("identifiable combinations (kg, kg m):")
    for line in report.combinations:
        print(f"  {line}")
    report.model.save(Path(args.out), report=report.to_dict())
    print(f"wrote {args.out} (load it in the simulator with gravity_file:=...)")
    return 0


def register_gravity(subparsers) -> None:
    p = subparsers.add_parser(
        "gravity", help="identify the gravity parameters from static torques (thesis 3.4)"
    )
    p.add_argument(
        "--data", required=True, metavar="TORQUES.csv", help="q1..q7 (rad), tau1..tau7 (N m)"
    )
    p.add_argument("--holdout", type=float, default=0.2, metavar="FRACTION")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", required=True, metavar="GRAVITY.yaml")
    p.set_defaults(func=cmd_gravity)
