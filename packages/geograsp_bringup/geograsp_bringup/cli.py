"""``geograsp``: one command, one subcommand per tool (each a thin layer over the modules).

    geograsp plan --object OBJECT.csv --surface SPEC --start X,Y,Z [--start-vel VX,VY,VZ]
                  [--start-acc AX,AY,AZ] --controller NAME --out DESIRED.csv [--plot FILE.png]
    geograsp figures --out DIR
    geograsp inspect BAG
    geograsp plot BAG --out DIR
    geograsp render BAG --out CLIP.gif|CLIP.mp4 [--fps F] [--width W] [--height H] [--speed S]
    [--start S] [--end S]
    geograsp view BAG [--port 8765] [--host ADDR] [--speed S] [--loop]
    geograsp recover BAG [--out FILE.mcap]
    geograsp calibrate {kinematics,gravity,collect,ir,albedo} ...

Other packages add subcommands through entry points: group ``geograsp.commands`` (a top-level
command) and ``geograsp.calibrate`` (a ``calibrate`` subcommand); each names a
``register(subparsers)`` function that adds its parser and sets ``func``. A missing package leaves
its commands out; ``--help`` lists what is installed.

Exit status 0 on success, 2 on bad input (the message names the file, row or option).
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
from pathlib import Path

import numpy as np

from geograsp_controller.geometric import GeometricControllerError, KinematicState
from geograsp_controller.catch_controller import CONTROLLERS
from geograsp_controller.trajectory_planning import plan
from geograsp_core.errors import CliError
from geograsp_core.surfaces import SurfaceError, parse_surface
from geograsp_core.trajectory_csv import (
    TrajectoryFileError,
    finite_difference,
    read_trajectory_csv,
)


def _vector(text: str, option: str) -> np.ndarray:
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError as exc:
        raise CliError(f"{option}: expected three comma-separated numbers, got {text!r}") from exc
    if len(values) != 3 or not all(math.isfinite(v) for v in values):
        raise CliError(f"{option}: expected three finite numbers, got {text!r}")
    return np.array(values)


def cmd_plan(args: argparse.Namespace) -> int:
    try:
        surface = parse_surface(args.surface)
    except SurfaceError as exc:
        raise CliError(f"--surface: {exc}") from exc
    start = KinematicState(
        _vector(args.start, "--start"),
        _vector(args.start_vel, "--start-vel"),
        _vector(args.start_acc, "--start-acc"),
    )
    try:
        t, p, v, a = read_trajectory_csv(Path(args.object))
    except TrajectoryFileError as exc:
        raise CliError(str(exc)) from exc
    estimated = []
    if v is None:
        v = finite_difference(t, p)
        estimated.append("velocity")
    if a is None:
        a = finite_difference(t, v)
        estimated.append("acceleration")
    try:
        result = plan(args.controller, surface, t, p, v, a, start)
    except GeometricControllerError as exc:
        raise CliError(f"{args.controller}: {exc}") from exc
    out = Path(args.out)
    with out.open("w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["t", "x", "y", "z", "vx", "vy", "vz", "ax", "ay", "az"])
        for i in range(len(t)):
            writer.writerow(
                [
                    f"{t[i]:.9g}",
                    *(f"{x:.12g}" for x in result.position[i]),
                    *(f"{x:.12g}" for x in result.velocity[i]),
                    *(f"{x:.12g}" for x in result.acceleration[i]),
                ]
            )
    if estimated:
        print(
            f"object {' and '.join(estimated)} estimated by second-order central differences of"
            " the samples (one-sided at the ends)"
        )
    print(_summary(result))
    if args.plot:
        _plot(Path(args.plot), t, p, result, surface.spec())
        print(f"plot written to {args.plot}")
    return 0


def _fmt(value: float | None, unit: str, scale: float = 1.0) -> str:
    return "n/a" if value is None else f"{value * scale:.6g} {unit}"


def _summary(r) -> str:
    us = r.step_us
    lines = [
        f"controller: {r.controller} ({r.method})",
        f"contact time: {_fmt(r.contact_time, 's')}"
        + ("" if r.contact_time is not None else " (the object never reaches the surface)"),
        (
            f"mismatch at contact: position {_fmt(r.position_error, 'mm', 1e3)}, velocity"
            f" {_fmt(r.velocity_error, 'mm/s', 1e3)}, acceleration"
            f" {_fmt(r.acceleration_error, 'm/s^2')}"
        ),
        (
            "condition 2 (hand stays behind the object):"
            f" {'holds' if r.condition2_holds else 'VIOLATED'}, margin"
            f" {r.condition2_margin * 1e3:.4g} mm"
        ),
        (
            f"compute per step: median {np.median(us):.2f} us, p99 {np.percentile(us, 99):.2f} us,"
            f" max {np.max(us):.2f} us"
        ),
    ]
    return "\n".join(lines)


def _plot(path: Path, t, p, result, spec: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(13, 4))
    for k, (ax, label) in enumerate(zip(axes, "xyz")):
        ax.plot(t, p[:, k], "k--", label="object")
        ax.plot(t, result.position[:, k], "C0", label=f"desired ({result.controller})")
        if result.contact_time is not None:
            ax.axvline(result.contact_time, color="grey", lw=0.8)
        ax.set(xlabel="t (s)", ylabel=f"{label} (m)")
    axes[0].legend(fontsize=8)
    fig.suptitle(f"geograsp plan: {result.controller} on {spec}")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def cmd_figures(args: argparse.Namespace) -> int:
    from geograsp_controller.planar_comparison import run

    out = Path(args.out)
    metrics = run(out)
    (out / "planar_metrics.json").write_text(json.dumps(metrics, indent=2) + "\n")
    for case, per in metrics.items():
        print(f"{case}:")
        print(
            f"  {'controller':<20}{'path m':>9}{'peak acc':>10}{'rms to geometric m':>20}"
            f"{'contact err mm':>16}"
        )
        for name, m in per.items():
            err = m["contact_position_error_m"]
            err_mm = err * 1e3 if err is not None else math.nan
            print(
                f"  {name:<20}{m['path_length_m']:>9.3f}{m['peak_acceleration_mps2']:>10.2f}"
                f"{m['rms_distance_to_geometric_m']:>20.4f}{err_mm:>16.3g}"
            )
    from geograsp_controller import approach_figure

    approach = approach_figure.run(out)
    (out / "approach_metrics.json").write_text(json.dumps(approach, indent=2) + "\n")
    print(
        f"approach (a walk met by a rising grasp plane, {approach['method']}): contact after"
        f" {approach['contact_time_s']:.3f} s, mismatch"
        f" {approach['position_mismatch_m'] * 1e3:.3g} mm,"
        f" {approach['velocity_mismatch_mps'] * 1e3:.3g} mm/s,"
        f" {approach['acceleration_mismatch_mps2']:.3g} m/s^2"
    )
    print(f"figures written to {out}")
    return 0


def cmd_inspect(args: argparse.Namespace) -> int:
    from geograsp_recorder.bag_tools import BagError, format_summary, summarize

    try:
        print(format_summary(summarize(args.bag)))
    except BagError as exc:
        raise CliError(str(exc)) from exc
    return 0


def cmd_plot(args: argparse.Namespace) -> int:
    from geograsp_recorder.bag_plots import main_progress, plot
    from geograsp_recorder.bag_tools import BagError

    try:
        written = plot(args.bag, args.out, progress=main_progress)
    except BagError as exc:
        raise CliError(str(exc)) from exc
    print(f"{len(written)} figures written to {args.out}")
    return 0


def cmd_render(args: argparse.Namespace) -> int:
    from geograsp_recorder.bag_render import RenderError, RenderOptions, render
    from geograsp_recorder.bag_tools import BagError

    options = RenderOptions(
        fps=args.fps,
        width=args.width,
        height=args.height,
        speed=args.speed,
        start=args.start,
        end=args.end,
    )
    try:
        out, frames = render(args.bag, args.out, options)
    except (RenderError, BagError) as exc:
        raise CliError(str(exc)) from exc
    print(
        f"{frames} frames ({options.width}x{options.height}, {options.fps:g} fps) written to {out}"
    )
    return 0


def cmd_view(args: argparse.Namespace) -> int:
    from geograsp_recorder.bag_tools import BagError
    from geograsp_recorder.bag_view import BagPlayer

    if not 0 <= args.port <= 65535:
        raise CliError(f"--port {args.port}: a TCP port is 0 .. 65535")
    try:
        player = BagPlayer(
            args.bag, host=args.host, port=args.port, speed=args.speed, loop=args.loop
        )
    except BagError as exc:
        raise CliError(str(exc)) from exc
    except RuntimeError as exc:  # the port is taken
        raise CliError(f"cannot serve on {args.host}:{args.port}: {exc}") from exc
    span = (player.end - player.start) * 1e-9
    print(
        f"serving {len(player.messages)} messages on {len(player.channels)} topics ({span:.2f} s)"
        f" on ws://{args.host}:{player.port}: open it in Foxglove (Open connection, Foxglove"
        " WebSocket); play, pause, seek and speed from its playback bar; Ctrl-C ends"
        + (
            f" ({player.outside} messages stamped on the wall clock, outside the simulated span,"
            " are not played)"
            if player.outside
            else ""
        ),
        flush=True,
    )
    try:
        player.serve()
    except KeyboardInterrupt:
        pass
    finally:
        player.stop()
    return 0


def cmd_recover(args: argparse.Namespace) -> int:
    from geograsp_recorder.bag_tools import BagError, mcap_path, recover

    try:
        source = mcap_path(args.bag)
        out = Path(args.out) if args.out else source.with_name(source.stem + "_recovered.mcap")
        copied, stopped = recover(source, out)
    except BagError as exc:
        raise CliError(str(exc)) from exc
    print(
        f"{copied} messages copied to {out}"
        + (f" (the source ends in a torn record: {stopped})" if stopped else "")
    )
    return 0


def build_parser() -> argparse.ArgumentParser:
    """Return the ``geograsp`` command line: its own commands and those its plugins register."""
    parser = argparse.ArgumentParser(prog="geograsp", description="geograsp tools")
    sub = parser.add_subparsers(dest="command", required=True)
    _add_plan(sub)
    _add_figures(sub)
    _add_recording_tools(sub)
    c = sub.add_parser(
        "calibrate", help="calibration and identification tools (thesis 3.2, 3.4, 4.4-4.6)"
    )
    calibrate = c.add_subparsers(dest="calibration", required=True)
    _register_plugins("geograsp.calibrate", calibrate)
    _register_plugins("geograsp.commands", sub)
    return parser


def _add_plan(sub) -> None:
    """``geograsp plan``: the desired hand trajectory for an object trajectory (CSV)."""
    p = sub.add_parser("plan", help="desired hand trajectory for an object trajectory (CSV)")
    p.add_argument(
        "--object",
        required=True,
        metavar="OBJECT.csv",
        help="t,x,y,z (s, m) and optionally vx,vy,vz,ax,ay,az; other columns ignored",
    )
    p.add_argument(
        "--surface",
        required=True,
        metavar="SPEC",
        help="plane:NX,NY,NZ,OFFSET or sphere:CX,CY,CZ,R",
    )
    p.add_argument("--start", required=True, metavar="X,Y,Z", help="robot hand position at t0 (m)")
    p.add_argument("--start-vel", default="0,0,0", metavar="VX,VY,VZ", help="m/s (default 0)")
    p.add_argument("--start-acc", default="0,0,0", metavar="AX,AY,AZ", help="m/s^2 (default 0)")
    p.add_argument("--controller", required=True, choices=CONTROLLERS)
    p.add_argument("--out", required=True, metavar="DESIRED.csv")
    p.add_argument("--plot", metavar="FILE.png")
    p.set_defaults(func=cmd_plan)


def _add_figures(sub) -> None:
    """``geograsp figures``: the planar comparison and the approach onto a walk."""
    f = sub.add_parser(
        "figures",
        help="the planar comparison of thesis 2.6 and the approach onto a walk (PNGs and metrics)",
    )
    f.add_argument("--out", required=True, metavar="DIR")
    f.set_defaults(func=cmd_figures)


def _add_recording_tools(sub) -> None:
    """``geograsp inspect, plot, render, view, recover``: what a recording holds, shown."""
    i = sub.add_parser(
        "inspect", help="per-topic counts, rates, durations and the grasp outcome of a recording"
    )
    i.add_argument("bag", metavar="BAG", help="the recorder's bag folder or its .mcap file")
    i.set_defaults(func=cmd_inspect)
    pl = sub.add_parser(
        "plot", help="PNGs of a recording: grasp in z and x/y, joints, IR, estimator error, cycles"
    )
    pl.add_argument("bag", metavar="BAG")
    pl.add_argument("--out", required=True, metavar="DIR")
    pl.set_defaults(func=cmd_plot)
    rd = sub.add_parser(
        "render", help="a clip of a recording (arm, hand, object, grasp surface; time and state)"
    )
    rd.add_argument("bag", metavar="BAG", help="the recorder's bag folder or its .mcap file")
    rd.add_argument("--out", required=True, metavar="CLIP.gif|CLIP.mp4")
    rd.add_argument("--fps", type=float, default=25.0, help="frames per second (default 25)")
    rd.add_argument("--width", type=int, default=640, help="px (default 640)")
    rd.add_argument("--height", type=int, default=480, help="px (default 480)")
    rd.add_argument(
        "--speed",
        type=float,
        default=1.0,
        help="simulated seconds per clip second (default 1; 0.5 is slow motion)",
    )
    rd.add_argument(
        "--start", type=float, default=0.0, metavar="S", help="from this simulated time (s)"
    )
    rd.add_argument(
        "--end", type=float, metavar="S", help="up to this simulated time (s; default the end)"
    )
    rd.set_defaults(func=cmd_render)
    v = sub.add_parser(
        "view",
        help="serve a recording to Foxglove over its WebSocket protocol (play, pause, seek)",
    )
    v.add_argument("bag", metavar="BAG", help="the recorder's bag folder or its .mcap file")
    v.add_argument(
        "--port", type=int, default=8765, help="TCP port (default 8765; 0: any free one)"
    )
    v.add_argument("--host", default="127.0.0.1", help="address to listen on (default 127.0.0.1)")
    v.add_argument(
        "--speed",
        type=float,
        default=1.0,
        help="playback speed, simulated s per wall s (default 1)",
    )
    v.add_argument("--loop", action="store_true", help="start again from the beginning at the end")
    v.set_defaults(func=cmd_view)
    r = sub.add_parser(
        "recover", help="write a finalised copy of a recording whose recorder was killed"
    )
    r.add_argument("bag", metavar="BAG")
    r.add_argument(
        "--out", metavar="FILE.mcap", help="default: <name>_recovered.mcap beside the source"
    )
    r.set_defaults(func=cmd_recover)


def _register_plugins(group: str, subparsers) -> None:
    from importlib.metadata import entry_points

    for entry in sorted(entry_points(group=group), key=lambda e: e.name):
        entry.load()(subparsers)


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except CliError as exc:
        name = args.command + (
            f" {args.calibration}" if getattr(args, "calibration", None) else ""
        )
        print(f"geograsp {name}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
