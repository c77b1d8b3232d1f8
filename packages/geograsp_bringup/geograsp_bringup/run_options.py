"""``run.py``'s command line: its options, their argument types, and the scenario it names.

Pure argument handling (no ROS): :func:`build_parser` declares every option with its help, and
:func:`checked_options` refuses a bad combination or value with argparse's usage error (exit 2)
before anything starts.
"""

from __future__ import annotations

import argparse
import math
import re
from pathlib import Path

from .discovery import PeerError, resolve_peers
from .launch import NODE_NAMES

DEFAULT_SCENARIO = "config/scenarios/parabola.yaml"
STALL_TIMEOUT = (
    5.0  # s of wall time the simulator may wait for one participant before the run stops
)
CONNECT_TIMEOUT = 60.0  # s of wall time for the graph to connect, and for a remote simulator


def namespace_argument(text: str) -> str:
    """``--namespace``: an absolute ROS namespace (``/cell1``, ``/lab/cell1``).

    A missing leading slash is added. Tokens are letters, digits and underscores, not starting with
    a digit.
    """
    ns = "/" + text.strip().strip("/")
    if ns != "/" and not all(
        re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", token) for token in ns[1:].split("/")
    ):
        raise argparse.ArgumentTypeError(
            f"{text!r} is not a ROS namespace (tokens of letters, digits and "
            "underscores, each starting with a letter or underscore)"
        )
    return ns


def remap_argument(text: str) -> str:
    """``--remap FROM:=TO``: a topic remapping rule, as ``ros2 run --ros-args -r`` takes it."""
    source, sep, target = text.partition(":=")
    if not sep or not source.strip() or not target.strip():
        raise argparse.ArgumentTypeError(
            f"{text!r} is not a remapping: write FROM:=TO, e.g. estop:=/operator/estop"
        )
    return f"{source.strip()}:={target.strip()}"


def remap_arguments(args) -> tuple[str, ...]:
    """Return the ``-r`` rules every node (and the runner's own node) gets.

    The namespace, then the remappings.
    """
    namespace = getattr(args, "namespace", "/")
    rules = () if namespace == "/" else (f"__ns:={namespace}",)
    return rules + tuple(getattr(args, "remap", ()) or ())


def build_parser() -> argparse.ArgumentParser:
    """Return run.py's argument parser, its options in titled groups."""
    parser = argparse.ArgumentParser(
        prog="run.py",
        description=(
            "Run the geograsp node graph (simulated Sarcos cell, OPTOTRAK, IR sensors, "
            "controller, recorder) on one scenario."
        ),
        epilog=(
            "Exit status: 0 the grasp succeeded (or, without the controller, the run completed), 1"
            " the run finished but the grasp failed or did not happen, 2 error."
        ),
    )
    _add_scenario_options(parser.add_argument_group("scenario", "what runs: scenario, span, seed"))
    _add_output_options(
        parser.add_argument_group("output", "what the run leaves: recording, report, clip, live")
    )
    _add_clock_options(parser.add_argument_group("clock", "lockstep or the wall clock"))
    _add_graph_options(
        parser.add_argument_group("graph", "which nodes, on which hosts, in which processes")
    )
    return parser


def _add_scenario_options(group) -> None:
    """Add the options of what runs: the scenario, its span and its seed."""
    group.add_argument(
        "--scenario",
        default=DEFAULT_SCENARIO,
        metavar="FILE|NAME",
        help=(
            f"scenario YAML, or a shipped scenario by its name, e.g. box_conveyor (default:"
            f" {DEFAULT_SCENARIO})"
        ),
    )
    group.add_argument(
        "--duration",
        type=float,
        metavar="S",
        help="simulated seconds to run (default: the scenario's duration)",
    )
    group.add_argument(
        "--seed",
        type=int,
        metavar="N",
        help="seed of every random draw (noise per seed, node and step; default: the scenario's)",
    )
    group.add_argument(
        "--stop-at-end",
        action="store_true",
        help=(
            "stop the run as soon as the task has ended (END or an abort) instead of "
            "simulating the whole duration"
        ),
    )


def _add_output_options(group) -> None:
    """Add the options of what the run leaves: recording, report, clip and live view."""
    group.add_argument(
        "--record", metavar="DIR", help="write the MCAP recording under DIR (default: recordings/)"
    )
    group.add_argument("--no-record", action="store_true", help="do not start the recorder")
    group.add_argument(
        "--render",
        nargs="?",
        const="",
        metavar="CLIP.gif|CLIP.mp4",
        help=(
            "at the end, render the recording to a clip (default: clip.gif in the bag folder); "
            "geograsp render does the same for any recording"
        ),
    )
    group.add_argument(
        "--report", metavar="FILE.json", help="write the run report (JSON) to this file"
    )
    group.add_argument("--quiet", action="store_true", help="do not echo the nodes' output")
    group.add_argument(
        "--live",
        nargs="?",
        type=int,
        const=8765,
        metavar="PORT",
        help=(
            "serve the running graph to Foxglove over its WebSocket protocol on "
            "ws://localhost:PORT (default 8765): the 3D scene and every topic, live, in "
            "simulated time"
        ),
    )


def _add_clock_options(group) -> None:
    """Add the options of the clock: lockstep or the wall clock, and the stall timeout."""
    group.add_argument(
        "--real-time",
        action="store_true",
        help=(
            "run on the wall clock (the simulator free-runs; nobody is waited for) instead of in "
            "lockstep: for latency and jitter studies"
        ),
    )
    group.add_argument(
        "--real-time-factor",
        type=float,
        metavar="F",
        help=(
            "with --real-time: simulated s per wall s (default: the scenario's); in lockstep: the "
            "most simulated s per wall s (default: as fast as the graph goes)"
        ),
    )
    group.add_argument(
        "--connect-timeout",
        type=float,
        default=CONNECT_TIMEOUT,
        metavar="S",
        help=(
            "stop the run (exit 2) when the graph has not connected this long after the start, "
            "or a simulator on another host has not been heard from (default "
            f"{CONNECT_TIMEOUT:g} s of wall time)"
        ),
    )
    group.add_argument(
        "--stall-timeout",
        type=float,
        default=STALL_TIMEOUT,
        metavar="S",
        help=(
            "lockstep: stop the run (exit 2) when the simulator has waited this long for one "
            f"participant (default {STALL_TIMEOUT:g} s of wall time)"
        ),
    )


def _add_graph_options(group) -> None:
    """Add the options of the graph: which nodes, on which hosts, in which processes."""
    group.add_argument(
        "--domain-id",
        type=int,
        metavar="N",
        help=(
            "ROS_DOMAIN_ID for every node (default: a free one, so parallel runs never hear "
            "each other)"
        ),
    )
    group.add_argument(
        "--peers",
        metavar="HOST,...",
        help=(
            "for a run split over hosts: also discover nodes on these hosts (addresses or names;"
            " ROS_STATIC_PEERS). Without it, discovery stays on this machine, so a node elsewhere"
            " on the network, even on the same domain, is never heard"
        ),
    )
    group.add_argument(
        "--only", metavar="NODE,...", help=f"start only these nodes (of: {', '.join(NODE_NAMES)})"
    )
    group.add_argument(
        "--namespace",
        type=namespace_argument,
        default="/",
        metavar="NS",
        help=(
            "run every node (and this runner) under ROS namespace NS, e.g. /cell1: the "
            "topics become /cell1/joint_states and so on (default: the root)"
        ),
    )
    group.add_argument(
        "--remap",
        type=remap_argument,
        action="append",
        default=[],
        metavar="FROM:=TO",
        help="remap a topic in every node, e.g. estop:=/operator/estop (repeatable)",
    )
    group.add_argument(
        "--param",
        action="append",
        default=[],
        metavar="NODE:NAME=VALUE",
        help=(
            "set one node parameter (repeatable), e.g. sarcos_sim:joint_state_rate=1000; the node "
            "checks it at start-up and refuses a bad value"
        ),
    )
    layout = group.add_mutually_exclusive_group()
    layout.add_argument(
        "--compose",
        dest="compose",
        action="store_true",
        default=True,
        help=(
            "run the nodes composed (the default), in two processes: the cell (simulator,"
            " OPTOTRAK, IR) and the controller with the recorder; each is still its own node"
            " (name, parameters, topics, lockstep registration)"
        ),
    )
    layout.add_argument(
        "--no-compose",
        dest="compose",
        action="store_false",
        help="one process per node (to kill, freeze or restart one node alone)",
    )
    group.add_argument(
        "--respawn",
        type=int,
        default=0,
        metavar="N",
        help=(
            "restart a node that dies, at most N times per node (default 0: a death stops the run)"
        ),
    )


def resolve_scenario(name: str, root: Path) -> Path:
    """Return the scenario file ``--scenario`` names.

    A path (absolute, from the working directory, or from the clone's root), else a shipped
    scenario by its name (``box_conveyor`` for ``config/scenarios/box_conveyor.yaml``). A name
    that is none of these is returned as given (loading it then says it does not exist, and which
    shipped scenarios there are).
    """
    path = Path(name)
    if path.is_absolute():
        return path
    for candidate in (Path.cwd() / path, root / path):
        if candidate.exists():
            return candidate
    shipped = root / "config" / "scenarios" / f"{path.stem if path.suffix else name}.yaml"
    if len(path.parts) == 1 and shipped.exists():
        return shipped
    return root / path


def checked_options(parser: argparse.ArgumentParser, args: argparse.Namespace) -> list[str]:
    """Check the parsed options together; return the nodes to start.

    A bad value or combination ends the program through ``parser.error`` (usage, exit 2), before
    anything starts. Adds ``args.overrides`` (node -> {parameter: text}) and
    ``args.peer_addresses``.
    """
    nodes = list(NODE_NAMES)
    if args.only:
        nodes = [n.strip() for n in args.only.split(",") if n.strip()]
        unknown = [n for n in nodes if n not in NODE_NAMES]
        if unknown:
            parser.error(
                f"--only: unknown node(s) {', '.join(unknown)}; nodes are {', '.join(NODE_NAMES)}"
            )
    if args.live is not None and not 0 <= args.live <= 65535:
        parser.error(f"--live {args.live}: a TCP port is 0 .. 65535")
    if args.render is not None and (args.no_record or "recorder" not in nodes):
        parser.error(
            "--render needs the recording: drop --no-record (and keep the recorder in --only)"
        )
    if args.render and Path(args.render).suffix.lower() not in (".gif", ".mp4"):
        parser.error(f"--render {args.render}: the clip must be .gif or .mp4")
    if args.no_record and "recorder" in nodes:
        nodes.remove("recorder")
    overrides: dict[str, dict[str, str]] = {}
    for item in args.param:
        node, _, rest = item.partition(":")
        name, eq, value = rest.partition("=")
        if node not in NODE_NAMES or not name or not eq:
            parser.error(
                f"--param {item!r}: expected NODE:NAME=VALUE with NODE one of"
                f" {', '.join(NODE_NAMES)}"
            )
        overrides.setdefault(node, {})[name] = value
    args.overrides = overrides
    try:
        args.peer_addresses = resolve_peers(args.peers) if args.peers is not None else ()
    except PeerError as exc:
        parser.error(f"--peers {args.peers!r}: {exc}")
    for value, name in (
        (args.duration, "--duration"),
        (args.real_time_factor, "--real-time-factor"),
        (args.stall_timeout, "--stall-timeout"),
        (args.connect_timeout, "--connect-timeout"),
    ):
        if value is not None and not (math.isfinite(value) and value > 0):
            parser.error(f"{name} must be a positive number, got {value}")
    if args.seed is not None and args.seed < 0:
        parser.error(f"--seed must be a non-negative integer, got {args.seed}")
    if args.domain_id is not None and not 0 <= args.domain_id <= 232:
        parser.error(f"--domain-id must be in 0..232, got {args.domain_id}")
    return nodes
