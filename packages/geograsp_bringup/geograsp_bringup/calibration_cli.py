"""``geograsp calibrate kinematics`` and ``geograsp calibrate gravity`` (thesis 3.2, 3.4)."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from geograsp_core.arm_model import load_arm_model
from geograsp_core.errors import CliError
from geograsp_core.gravity_identification import (
    GravityIdentificationError,
    identify_gravity,
    read_torques,
)
from geograsp_core.kinematic_calibration import (
    MARKER_NOISE,
    CalibrationError,
    KinematicParameters,
    calibrate,
    free_parameter_mask,
    nominal_parameters,
    read_measurements,
)


def _mm(value: float) -> str:
    return "n/a" if math.isnan(value) else f"{value * 1e3:.3f} mm"


def _in_units(name: str):
    """Return (conversion from SI, unit) for the parameter ``name`` in the table."""
    if name.endswith(".gain"):
        return float, "rad/count"
    if name.endswith(("roll", "pitch", "yaw", "offset", "alpha")):
        return math.degrees, "deg"
    return (lambda v: 1e3 * v), "mm"


def parameter_table(fitted: KinematicParameters, nominal, truth, unidentifiable) -> list[str]:
    """Return the thesis's table of identified parameters, beside the nominal and the truth.

    Only the estimated parameters: the encoders' known gains are left out.
    """
    lines = [
        f"  {'parameter':<16}{'nominal':>13}{'identified':>13}"
        + (f"{'true':>13}{'error':>12}" if truth is not None else "")
    ]
    columns = [KinematicParameters.names(), nominal.vector(), fitted.vector()]
    if truth is not None:
        columns.append(truth.vector())
    for estimated, (name, *values) in zip(free_parameter_mask(), zip(*columns)):
        if not estimated:
            continue
        conv, unit = _in_units(name)
        start, identified = conv(values[0]), conv(values[1])
        mark = " *" if name in unidentifiable else ""
        line = f"  {name + mark:<16}{start:>13.6g}{identified:>13.6g}"
        if truth is not None:
            true = conv(values[2])
            error = identified - true
            if unit == "deg":
                error = (error + 180.0) % 360.0 - 180.0
            line += f"{true:>13.6g}{error:>+12.4g}"
        lines.append(f"{line}  {unit}")
    lines.append(
        "  * not individually identifiable: the data see it only in a combination with others"
    )
    return lines


def cmd_kinematics(args: argparse.Namespace) -> int:
    try:
        C, M = read_measurements(Path(args.data))
        nominal = (
            KinematicParameters.load(Path(args.nominal))
            if args.nominal
            else nominal_parameters(load_arm_model())
        )
        truth = KinematicParameters.load(Path(args.truth)) if args.truth else None
        report = calibrate(
            C,
            M,
            nominal,
            holdout=args.holdout,
            seed=args.seed,
            marker_noise=args.marker_noise,
            max_starts=args.starts,
        )
    except CalibrationError as exc:
        raise CliError(str(exc)) from exc
    print(
        f"{len(C)} rows: {report.training_rows} for the fit, {report.holdout_rows} held out; "
        f"{report.iterations} iterations, {report.starts} start(s), {report.time_s:.2f} s"
    )
    print(f"{'marker RMS':<28}{'training':>12}{'held out':>12}")
    for label, a, b in (
        ("nominal", report.rms_nominal, report.holdout_rms_nominal),
        ("base and marker registered", report.rms_registered, report.holdout_rms_registered),
        ("calibrated", report.rms_calibrated, report.holdout_rms_calibrated),
        ("calibrated, inlier rows", report.rms_inliers, report.holdout_rms_inliers),
    ):
        print(f"{label:<28}{_mm(a):>12}{_mm(b):>12}")
    print(
        f"noise floor {_mm(report.noise_floor)} ({args.marker_noise * 1e3:g} mm per axis; "
        f"estimated from the residuals: {report.sigma_estimate * 1e3:.3f} mm per axis)"
    )
    if report.outlier_rows:
        rows = ", ".join(
            f"{r + 2} ({e * 1e3:.1f} mm)"
            for r, e in zip(report.outlier_rows, report.outlier_residuals)
        )
        print(f"down-weighted outlier rows (file line, residual): {rows}")
    print(
        f"identifiable: {report.rank} combinations of {report.free_parameters} free parameters; "
        f"{len(report.identifiable)} individually; condition number "
        f"{report.condition_number:.0f}"
    )
    print(
        "not individually identifiable (seen only in combinations with others): "
        + ", ".join(report.unidentifiable)
    )
    if args.table or truth is not None:
        table = parameter_table(report.parameters, nominal, truth, report.unidentifiable)
        print("\n".join(table))
    report.parameters.save(Path(args.out), extra={"report": report.to_dict()})
    if not report.converged:
        print(
            f"the fit did not converge: inlier RMS {_mm(report.rms_inliers)} is above "
            f"{report.converged_factor:g} x the noise floor ({_mm(report.noise_floor)}) after "
            f"{report.starts} start(s); wrote {args.out} anyway, marked converged: false",
            file=sys.stderr,
        )
        return 1
    print(f"wrote {args.out}")
    return 0


def register_kinematics(subparsers) -> None:
    p = subparsers.add_parser(
        "kinematics",
        help="kinematic calibration from joint readings and marker positions (thesis 3.2)",
        description=(
            "Exit status: 0 converged (inlier marker RMS within 3 noise floors), 1 did not "
            "converge (the result is written anyway, marked converged: false), 2 bad input."
        ),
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
    p.add_argument("--seed", type=int, default=0, help="seed of the hold-out split and the starts")
    p.add_argument(
        "--marker-noise",
        type=float,
        default=MARKER_NOISE,
        metavar="M",
        help=f"the tracker's noise per axis (m, default {MARKER_NOISE:g}: the OPTOTRAK's)",
    )
    p.add_argument(
        "--starts",
        type=int,
        default=8,
        metavar="N",
        help="starts of the multi-start fit, tried until one converges (default 8)",
    )
    p.add_argument(
        "--truth",
        metavar="TRUE.yaml",
        help="print the identified parameters beside these true ones (CALIB.yaml schema)",
    )
    p.add_argument(
        "--table", action="store_true", help="print the table of identified parameters"
    )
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
    report.model.save(Path(args.out), extra={"report": report.to_dict()})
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
