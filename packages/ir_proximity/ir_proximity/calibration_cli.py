"""``geograsp calibrate ir`` and ``geograsp calibrate albedo``.

The thesis's IR calibration on the simulated sensor (registered through the ``geograsp.calibrate``
entry point group).
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from geograsp_core.errors import CliError

from .calibration import (
    ThesisSensor,
    albedo_experiment,
    calibrate_ir,
    localization_experiment,
    scan_sensor,
)
from .model import IrModelError, PhysicalIrModel, PolynomialIrModel, thesis_model
from .sensor_physics import IrSensorModel, IrSensorParameters

LINEARISED = "the linearised voltage 1/sqrt(v - ambient)"


def _stats_line(label: str, errors: np.ndarray, requirement: float) -> str:
    if len(errors) == 0:
        return f"{label}: no successful trial"
    return (
        f"{label}: mean {np.mean(errors):+.3f}, median |e| {np.median(np.abs(errors)):.3f}, "
        f"p95 |e| {np.percentile(np.abs(errors), 95):.3f} mm (requirement {requirement:.2f} mm: "
        f"{'met' if np.percentile(np.abs(errors), 95) <= requirement else 'NOT met'})"
    )


def cmd_ir(args: argparse.Namespace) -> int:
    rng = np.random.default_rng(args.seed)
    sensor = IrSensorModel(IrSensorParameters(noise_sigma=args.noise))
    scan = scan_sensor(sensor, rng, args.distances, args.angles, args.readings)
    cal = calibrate_ir(scan)
    for name, fit in cal.fits.items():
        print(
            "fit on"
            f" {'the voltage' if name == 'none' else LINEARISED:<45}"
            f" residual RMS {fit.residual_rms * 1e3:7.2f} mV, max {fit.residual_max * 1e3:7.2f} mV"
            f" ({fit.samples} poses)"
        )
    model = cal.best.model
    print(f"kept: transform {model.transform} (ambient {model.ambient * 1e3:.1f} mV)")
    model.save(
        Path(args.out),
        extra={
            "calibration": {
                "source": "simulated sensor scan",
                "seed": args.seed,
                "noise_sigma_V": args.noise,
                "poses": cal.best.samples,
                "readings_per_pose": args.readings,
                "residual_rms_V": cal.best.residual_rms,
                "residual_max_V": cal.best.residual_max,
            }
        },
    )
    print(f"wrote {args.out}")
    print(
        f"thesis 4.6 with noise ({args.trials} trials, d1 = 5 mm, d2 = 20 mm, alpha = 15 deg, "
        f"sensor noise {args.noise * 1e3:g} mV):"
    )
    for label, s, m in (
        ("fitted model on the simulated sensor", sensor, model),
        (
            "thesis model as the sensor (its own fit)",
            ThesisSensor(thesis_model(), args.noise),
            thesis_model(),
        ),
    ):
        st = localization_experiment(s, m, rng, args.trials)
        print(f"  {label}: {st.trials - st.failures}/{st.trials} localized")
        print("    " + _stats_line("d1 error", st.d1_error_mm, st.requirement_d1_mm))
        print("    " + _stats_line("d2 error", st.d2_error_mm, st.requirement_d2_mm))
        if len(st.alpha_error_deg):
            print(
                f"    alpha error: mean {np.mean(st.alpha_error_deg):+.3f}, median |e| "
                f"{np.median(np.abs(st.alpha_error_deg)):.3f} deg"
            )
    print("  (thesis: 0.18 mm and -0.08 mm, one trial)")
    if args.plot:
        _plot_surface(Path(args.plot), scan, model)
        print(f"wrote {args.plot}")
    return 0


def _plot_surface(path: Path, scan, model: PolynomialIrModel) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    d = np.linspace(*model.distance_range_mm, 60)
    a = np.linspace(*model.angle_range_deg, 40)
    D, A = np.meshgrid(d, a)
    V = np.vectorize(model.voltage)(D, A)
    fig = plt.figure(figsize=(8, 6))
    ax = fig.add_subplot(projection="3d")
    ax.plot_surface(D, A, V, cmap="viridis", alpha=0.6, linewidth=0)
    ax.scatter(scan.d_mm, scan.alpha_deg, scan.volts, color="k", s=6, label="scan (mean readings)")
    ax.set_xlabel("distance d (mm)")
    ax.set_ylabel("incidence alpha (deg)")
    ax.set_zlabel("voltage (V)")
    ax.set_title(f"IR calibration (Fig 4.8 style): thesis family, transform {model.transform}")
    ax.legend()
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def cmd_albedo(args: argparse.Namespace) -> int:
    try:
        model = PolynomialIrModel.load(Path(args.model)) if args.model else PhysicalIrModel()
    except IrModelError as exc:
        raise CliError(str(exc)) from exc
    try:
        albedos = [float(x) for x in args.albedos.split(",")]
    except ValueError:
        albedos = []
    if not albedos or any(not (math.isfinite(x) and x > 0) for x in albedos):
        raise CliError(f"--albedos: positive numbers separated by commas, got {args.albedos!r}")
    rng = np.random.default_rng(args.seed)
    sensor = IrSensorModel()
    results = albedo_experiment(sensor, model, albedos, rng, position_sigma_mm=args.position_sigma)
    print(f"{'surface albedo':>15}{'estimated':>11}{'error':>9}{'fit RMS mV':>12}")
    for r in results:
        print(
            f"{r.true_albedo:>15.3f}{r.estimated:>11.3f}{r.estimated - r.true_albedo:>+9.3f}"
            f"{r.residual_rms * 1e3:>12.2f}"
        )
    if args.plot:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(7, 4.5))
        d = np.linspace(8, 70, 100)
        for r in results:
            line = ax.plot(
                d,
                [model.voltage(x, 0.0, r.estimated) for x in d],
                label=f"lambda = {r.estimated:.3f}",
            )
            ax.scatter(r.distances_mm, r.volts, color=line[0].get_color(), s=14)
        ax.set_xlabel("distance (mm), known from global sensing")
        ax.set_ylabel("voltage (V)")
        ax.set_title("Albedo calibration by sensor fusion (Fig 4.9 style)")
        ax.legend()
        fig.tight_layout()
        Path(args.plot).parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(args.plot, dpi=110)
        plt.close(fig)
        print(f"wrote {args.plot}")
    return 0


def register_ir(subparsers) -> None:
    p = subparsers.add_parser(
        "ir",
        help=(
            "fit the thesis IR model to a scan of the simulated sensor (Fig 4.8) and "
            "reproduce the localization experiment (4.6)"
        ),
    )
    p.add_argument("--out", required=True, metavar="MODEL.yaml", help="the fitted model")
    p.add_argument("--plot", metavar="FILE.png", help="surface plot of the fit over the scan")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument(
        "--noise", type=float, default=0.002, help="sensor noise per reading (V, default 0.002)"
    )
    p.add_argument(
        "--distances", type=int, default=16, help="scan distances over 5-80 mm (default 16)"
    )
    p.add_argument("--angles", type=int, default=12, help="scan angles over 0-33 deg (default 12)")
    p.add_argument(
        "--readings", type=int, default=20, help="readings averaged per pose (default 20)"
    )
    p.add_argument(
        "--trials", type=int, default=200, help="noisy trials of the 4.6 experiment (default 200)"
    )
    p.set_defaults(func=cmd_ir)


def register_albedo(subparsers) -> None:
    p = subparsers.add_parser(
        "albedo", help="albedo of several surfaces by sensor fusion (Fig 4.5, 4.9)"
    )
    p.add_argument(
        "--model", metavar="MODEL.yaml", help="IR model (default: the simulated sensor's own law)"
    )
    p.add_argument(
        "--albedos", default="1.0,0.7,0.45,0.2", help="true albedos of the simulated surfaces"
    )
    p.add_argument(
        "--position-sigma", type=float, default=0.2, help="global sensing error (mm, default 0.2)"
    )
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--plot", metavar="FILE.png")
    p.set_defaults(func=cmd_albedo)
