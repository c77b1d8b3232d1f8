"""The runner behind ``./run.py``: start the graph, watch it, stop it, report.

See ``run.py --help``. The runner itself joins the graph as node ``geograsp_runner`` to see when
every node's topics are connected and every lockstep participant has registered, to follow
``/grasp/status`` and ``/sim/status``, and to send ``/sim/start``.

Time is the simulator's. In lockstep (the default) the run lasts until the simulator has simulated
the duration, however long that takes on this machine; a participant that dies, or that the
simulator has waited for longer than ``--stall-timeout``, stops the run with exit 2 naming it.
``--real-time`` runs the graph on the wall clock instead.
"""

from __future__ import annotations

import argparse
import json
import math
import re
import signal
import sys
import threading
import time
from pathlib import Path

from geograsp_core.errors import GeograspError
from geograsp_core.scenario import ScenarioError, load_scenario
from geograsp_ros.ros_domain import NoFreeDomain, lease_free_domain, try_lease

from .discovery import PeerError, discovery_environment, resolve_peers
from .launch import (
    COMPOSED,
    GRAPH,
    LIVE_VIEW,
    NODE_NAMES,
    PARTICIPANTS,
    NodeProcess,
    repo_root,
    start_container,
    start_node,
    wait_for,
)

DEFAULT_SCENARIO = "config/scenarios/parabola.yaml"
CONNECT_TIMEOUT = 60.0
STALL_TIMEOUT = (
    5.0  # s of wall time the simulator may wait for one participant before the run stops
)
PROGRESS_AFTER = 3.0  # s of wall time before the first progress line, then every PROGRESS_EVERY
PROGRESS_EVERY = 2.0
# real time: warn once when the run goes slower than this fraction of the requested pace, measured
# from this long after the graph connected (its first second includes the nodes' warm-up)
BEHIND = 0.9
BEHIND_AFTER = 3.0  # s

EXIT_OK, EXIT_GRASP_FAILED, EXIT_ERROR, EXIT_INTERRUPTED = 0, 1, 2, 130


def qualified(namespace: str, name: str) -> str:
    """Return the fully qualified name of node ``name`` in ``namespace`` (root: "/" or "")."""
    return namespace.rstrip("/") + "/" + name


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


class RunError(RuntimeError):
    """The run cannot go on (a node failed, the graph did not connect).

    The message says which and why.
    """


def build_parser() -> argparse.ArgumentParser:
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
    parser.add_argument(
        "--scenario",
        default=DEFAULT_SCENARIO,
        metavar="FILE|NAME",
        help=(
            f"scenario YAML, or a shipped scenario by its name, e.g. box_conveyor (default:"
            f" {DEFAULT_SCENARIO})"
        ),
    )
    parser.add_argument(
        "--duration",
        type=float,
        metavar="S",
        help="simulated seconds to run (default: the scenario's duration)",
    )
    parser.add_argument(
        "--record", metavar="DIR", help="write the MCAP recording under DIR (default: recordings/)"
    )
    parser.add_argument("--no-record", action="store_true", help="do not start the recorder")
    parser.add_argument(
        "--render",
        nargs="?",
        const="",
        metavar="CLIP.gif|CLIP.mp4",
        help=(
            "at the end, render the recording to a clip (default: clip.gif in the bag folder); "
            "geograsp render does the same for any recording"
        ),
    )
    parser.add_argument(
        "--report", metavar="FILE.json", help="write the run report (JSON) to this file"
    )
    parser.add_argument(
        "--domain-id",
        type=int,
        metavar="N",
        help=(
            "ROS_DOMAIN_ID for every node (default: a free one, so parallel runs never hear "
            "each other)"
        ),
    )
    parser.add_argument(
        "--peers",
        metavar="HOST,...",
        help=(
            "for a run split over hosts: also discover nodes on these hosts (addresses or names;"
            " ROS_STATIC_PEERS). Without it, discovery stays on this machine, so a node elsewhere"
            " on the network, even on the same domain, is never heard"
        ),
    )
    parser.add_argument(
        "--only", metavar="NODE,...", help=f"start only these nodes (of: {', '.join(NODE_NAMES)})"
    )
    parser.add_argument(
        "--real-time",
        action="store_true",
        help=(
            "run on the wall clock (the simulator free-runs; nobody is waited for) instead of in "
            "lockstep: for latency and jitter studies"
        ),
    )
    parser.add_argument(
        "--real-time-factor",
        type=float,
        metavar="F",
        help=(
            "with --real-time: simulated s per wall s (default: the scenario's); in lockstep: the "
            "most simulated s per wall s (default: as fast as the graph goes)"
        ),
    )
    parser.add_argument(
        "--seed",
        type=int,
        metavar="N",
        help="seed of every random draw (noise per seed, node and step; default: the scenario's)",
    )
    parser.add_argument(
        "--stall-timeout",
        type=float,
        default=STALL_TIMEOUT,
        metavar="S",
        help=(
            "lockstep: stop the run (exit 2) when the simulator has waited this long for one "
            f"participant (default {STALL_TIMEOUT:g} s of wall time)"
        ),
    )
    parser.add_argument("--quiet", action="store_true", help="do not echo the nodes' output")
    parser.add_argument(
        "--stop-at-end",
        action="store_true",
        help=(
            "stop the run as soon as the task has ended (END or an abort) instead of "
            "simulating the whole duration"
        ),
    )
    parser.add_argument(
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
    parser.add_argument(
        "--namespace",
        type=namespace_argument,
        default="/",
        metavar="NS",
        help=(
            "run every node (and this runner) under ROS namespace NS, e.g. /cell1: the "
            "topics become /cell1/joint_states and so on (default: the root)"
        ),
    )
    parser.add_argument(
        "--remap",
        type=remap_argument,
        action="append",
        default=[],
        metavar="FROM:=TO",
        help="remap a topic in every node, e.g. estop:=/operator/estop (repeatable)",
    )
    parser.add_argument(
        "--param",
        action="append",
        default=[],
        metavar="NODE:NAME=VALUE",
        help=(
            "set one node parameter (repeatable), e.g. sarcos_sim:joint_state_rate=1000; the node "
            "checks it at start-up and refuses a bad value"
        ),
    )
    layout = parser.add_mutually_exclusive_group()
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
    parser.add_argument(
        "--respawn",
        type=int,
        default=0,
        metavar="N",
        help=(
            "restart a node that dies, at most N times per node (default 0: a death stops the run)"
        ),
    )
    return parser


class Runner:
    def __init__(self, args: argparse.Namespace, root: Path) -> None:
        self.args = args
        self.root = root
        self.procs: list[NodeProcess] = []
        self.stop_requested = threading.Event()
        self.failure: str | None = None
        self.stalled: str | None = None
        self.remote_wait_said = False  # said once that a simulator on another host is awaited
        self._print_lock = threading.Lock()
        self._launch: dict[str, tuple] = {}  # name -> (spec, domain id, params) to restart it
        self.remaps = remap_arguments(args)
        self.respawned: dict[str, int] = {}  # name -> restarts so far

    def log(self, line: str) -> None:
        if not self.args.quiet:
            with self._print_lock:
                print(line, flush=True)

    def say(self, line: str) -> None:
        with self._print_lock:
            print(f"[run.py] {line}", flush=True)

    # ------------------------------------------------------------------ graph
    def node_params(
        self, nodes: list[str], scenario_path: Path, record_dir: Path | None, duration: float
    ) -> dict[str, dict]:
        """Each started node's parameters.

        The scenario, the time mode, and what the command line set.
        """
        args = self.args
        participants = [qualified(args.namespace, n) for n in nodes if n in PARTICIPANTS]
        out: dict[str, dict] = {}
        for name in nodes:
            params: dict = {"scenario_file": str(scenario_path)}
            if name == "recorder":
                params = {"output_dir": str(record_dir), "scenario_file": str(scenario_path)}
            elif name == "sarcos_sim":
                params.update(
                    lockstep=not args.real_time,
                    lockstep_participants=participants,
                    wait_for_start=True,
                    duration=duration,
                )
                if args.real_time_factor is not None:
                    params["real_time_factor"] = args.real_time_factor
                if args.seed is not None:
                    params["seed"] = args.seed
            elif (
                name == "geograsp_controller"
                and "ir_proximity" not in nodes
                and not getattr(args, "peer_addresses", ())
            ):
                # no IR node here, nor on a peer host: nothing to wait for or fuse
                params["fuse_ir"] = False
            params.update(getattr(args, "overrides", {}).get(name, {}))
            out[name] = params
        return out

    def start(
        self,
        nodes: list[str],
        domain_id: int,
        scenario_path: Path,
        record_dir: Path | None,
        duration: float,
    ) -> None:
        params = self.node_params(nodes, scenario_path, record_dir, duration)
        groups: list[tuple[str, tuple]] = []  # (label, specs) in start order; "" a single node
        if self.args.live is not None:
            groups.append(("", (LIVE_VIEW,)))
            params[LIVE_VIEW.name] = {"port": self.args.live}
        specs = {spec.name: spec for spec in GRAPH if spec.name in nodes}
        if getattr(self.args, "compose", False):
            for label, members in COMPOSED:
                chosen = tuple(specs[name] for name in members if name in specs)
                if chosen:
                    groups.append((label if len(chosen) > 1 else "", chosen))
        else:
            groups += [("", (spec,)) for spec in specs.values()]
        for label, group in groups:
            self._launch_group(label, group, domain_id, params)

    def _launch_group(self, label: str, specs: tuple, domain_id: int, params: dict) -> NodeProcess:
        """Start one process of the graph: a node, or a container of several (``label``)."""
        if label:
            proc = start_container(
                label, specs, domain_id, params, log=self.log, remaps=self.remaps
            )
            what = f"{label} (pid {proc.popen.pid}: {', '.join(proc.node_names)})"
        else:
            proc = start_node(
                specs[0], domain_id, params[specs[0].name], log=self.log, remaps=self.remaps
            )
            what = f"{proc.name} (pid {proc.popen.pid})"
        self._launch[proc.name] = (label, specs, domain_id, params)
        self.procs.append(proc)
        self.say(f"started {what}")
        return proc

    def process_of(self, node: str) -> NodeProcess | None:
        """Return the process that runs ``node`` (a name, or a fully qualified one)."""
        name = node.rsplit("/", 1)[-1]
        return next((p for p in self.procs if name in p.node_names), None)

    def dead_nodes(self) -> list[NodeProcess]:
        return [p for p in self.procs if p.poll() is not None]

    def check_alive(self, finished_ok: tuple[str, ...] = ()) -> None:
        """Raise RunError for a dead process, unless ``--respawn`` has restarts left for it.

        A process that runs a node of ``finished_ok`` and exited 0 (the simulator at the end of its
        duration, alone or in its container) is not a death.
        """
        for p in self.dead_nodes():
            if set(finished_ok) & set(p.node_names) and p.poll() == 0:
                continue
            tail = "\n    ".join(list(p.tail)[-8:])
            death = (
                f"node {p.name} exited with code {p.poll()}"
                if len(p.node_names) == 1
                else f"nodes {', '.join(p.node_names)} (process {p.name}) exited with code"
                f" {p.poll()}"
            )
            used = self.respawned.get(p.name, 0)
            if used >= self.args.respawn:
                raise RunError(
                    death
                    + (f" (after {used} restarts)" if used else "")
                    + (f"; its last output:\n    {tail}" if tail else "")
                )
            label, specs, domain_id, params = self._launch[p.name]
            self.respawned[p.name] = used + 1
            self.procs.remove(p)
            fresh = self._launch_group(label, specs, domain_id, params)
            self.say(
                f"{death}: restarted it (pid {fresh.popen.pid}, restart {used + 1} of"
                f" {self.args.respawn})"
            )

    def stop_all(self, starting: bool = False) -> dict[str, int]:
        """Stop the graph in three waves; return each node's exit code.

        The simulator's process first (nothing new happens after it), with a stalled node's (a
        frozen one takes longest), then the sensors and the controller together (each may take
        seconds to stop), then the recorder's, so that it records everything the others said on
        the way out. ``starting``: the graph never came up (:meth:`NodeProcess.stop`).
        """
        codes: dict[str, int] = {}
        order = list(reversed(self.procs))
        stalled = (self.stalled or "").rsplit("/", 1)[-1]
        # the simulator's process first, with a stalled one's (it records nothing any more)
        first = [p for p in order if {"sarcos_sim", stalled} & set(p.node_names)]
        last = [p for p in order if "recorder" in p.node_names and p not in first]
        waves = [first, [p for p in order if p not in first and p not in last], last]

        def stop(proc: NodeProcess) -> None:
            frozen = bool(stalled) and stalled in proc.node_names
            code = proc.stop(frozen=frozen, starting=starting)
            for name in proc.node_names:
                codes[name] = code

        for wave in waves:
            threads = [
                threading.Thread(target=stop, args=(proc,), name=f"stop-{proc.name}")
                for proc in wave
            ]
            for thread in threads:
                thread.start()
            for thread in threads:
                thread.join()
        return {name: codes[name] for proc in order for name in proc.node_names}


class GraphWatch:
    """What the runner follows on the graph.

    Registrations, the simulator's status, the task's status.
    """

    def __init__(self, node) -> None:
        from grasp_msgs.msg import LockstepParticipant, SimStatus

        from geograsp_ros import topics
        from geograsp_ros.qos import LATCHED

        from .status_monitor import StatusMonitor

        deep = LATCHED.__class__(
            history=LATCHED.history,
            depth=100,
            reliability=LATCHED.reliability,
            durability=LATCHED.durability,
        )
        self._lock = threading.Lock()
        self.registered: dict[str, object] = (
            {}
        )  # node -> its LockstepParticipant (inputs, outputs)
        self.sim_status = None
        self.sim_status_at: float | None = None  # monotonic time of the newest /sim/status
        self.task = StatusMonitor(node)
        node.create_subscription(
            LockstepParticipant, topics.LOCKSTEP_PARTICIPANTS, self._on_participant, deep
        )
        self._status_sub = node.create_subscription(
            SimStatus, topics.SIM_STATUS, self._on_sim_status, LATCHED
        )
        self._node = node

    def simulator_present(self) -> bool:
        """Whether a simulator (here or on another host) publishes /sim/status now."""
        return self._node.count_publishers(self._status_sub.topic_name) > 0

    def _on_participant(self, msg) -> None:
        with self._lock:
            self.registered[msg.name] = msg

    def _on_sim_status(self, msg) -> None:
        with self._lock:
            self.sim_status = msg
            self.sim_status_at = time.monotonic()

    def status(self):
        with self._lock:
            return self.sim_status, self.sim_status_at

    def missing_registrations(self, names: list[str]) -> list[str]:
        with self._lock:
            return [n for n in names if n not in self.registered]

    def registration(self, name: str):
        with self._lock:
            return self.registered.get(name)


def _endpoints(node, name: str) -> tuple[set[str], set[str]]:
    """Return published and subscribed topics of node ``name``, as the graph shows them.

    (published, subscribed) topics of node ``name`` (in the runner's namespace), as the graph shows
    it: its own and those of the node that holds its subscriptions.
    """
    from rclpy.node import NodeNameNonExistentError

    from geograsp_ros.node_runtime import inputs_node_name

    namespace = node.get_namespace()
    published, subscribed = set(), set()
    for holder in (name, inputs_node_name(name)):
        try:
            published |= {
                t for t, _ in node.get_publisher_names_and_types_by_node(holder, namespace)
            }
            subscribed |= {
                t for t, _ in node.get_subscriber_names_and_types_by_node(holder, namespace)
            }
        except NodeNameNonExistentError:
            pass
    return published, subscribed


def _connected(node, watch: "GraphWatch", nodes: list[str]) -> list[str]:
    """Return what the started nodes declare and the graph does not show yet (empty: connected).

    The graph is learnt from the nodes: a lockstep participant's registration lists the topics it
    reads and publishes (its own publishers' and subscriptions' names); the simulator is up once it
    subscribes to the start signal (its last endpoint), and its topics are what the graph shows of
    it.
    """
    from geograsp_ros import topics

    missing, published, reads = [], {}, {}
    for name in nodes:
        fq = qualified(node.get_namespace(), name)
        if name == "sarcos_sim":
            pubs, subs = _endpoints(node, name)
            if node.resolve_topic_name(topics.SIM_START) not in subs:
                missing.append(
                    f"{name} (not up: no subscription to"
                    f" {node.resolve_topic_name(topics.SIM_START)})"
                )
                continue
            published[name], reads[name] = pubs, subs
        elif name in PARTICIPANTS:
            registration = watch.registration(fq)
            if registration is None:
                missing.append(f"{fq} (lockstep registration)")
                continue
            published[name], reads[name] = set(registration.outputs), set(registration.inputs)
    sources = {topic: name for name, outs in published.items() for topic in outs}
    for name, inputs in reads.items():
        for topic in sorted(inputs):
            if topic in sources and node.count_publishers(topic) < 1:
                missing.append(f"{topic} (publisher {sources[topic]} for {name})")
    if "recorder" in nodes and "recorder" in published:
        # the recorder subscribes to topics as it discovers them: wait until it has every one, so
        # that each topic's first message is recorded
        _, recorded = _endpoints(node, "recorder")
        missing += [
            f"{topic} (subscriber recorder)" for topic in sorted(sources) if topic not in recorded
        ]
    return missing


def main(argv: list[str], root: Path | None = None, early_signals: list | None = None) -> int:
    """Run the graph as ``run.py ARGV`` says; return the exit status.

    ``early_signals``: a list that run.py's own SIGINT handler fills while the runner loads; one
    in it when the runner takes over its signals ends the run before any node starts (exit 130).
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    args.early_signals = early_signals if early_signals is not None else []
    root = root or repo_root()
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
    ):
        if value is not None and not (math.isfinite(value) and value > 0):
            parser.error(f"{name} must be a positive number, got {value}")
    if args.seed is not None and args.seed < 0:
        parser.error(f"--seed must be a non-negative integer, got {args.seed}")
    scenario_path = resolve_scenario(args.scenario, root)
    try:
        scenario = load_scenario(scenario_path)
    except ScenarioError as exc:
        shipped = sorted(p.stem for p in (root / "config" / "scenarios").glob("*.yaml"))
        hint = (
            f" (the shipped scenarios, by name: {', '.join(shipped)})"
            if not scenario_path.exists()
            else ""
        )
        print(f"run.py: invalid scenario: {exc}{hint}", file=sys.stderr)
        return EXIT_ERROR
    if args.domain_id is not None:
        if not 0 <= args.domain_id <= 232:
            parser.error(f"--domain-id must be in 0..232, got {args.domain_id}")
        lease = try_lease(args.domain_id)
        if lease is None:
            print(
                f"run.py: ROS domain {args.domain_id} is in use by another geograsp run",
                file=sys.stderr,
            )
            return EXIT_ERROR
    else:
        try:
            lease = lease_free_domain()
        except NoFreeDomain as exc:
            print(f"run.py: {exc}", file=sys.stderr)
            return EXIT_ERROR
    duration = args.duration or scenario.duration
    record_dir = None
    if "recorder" in nodes:
        record_dir = Path(args.record or root / "recordings").resolve()
    with lease:
        return _run(
            args, root, nodes, scenario, scenario_path, lease.domain_id, duration, record_dir
        )


def _run(args, root, nodes, scenario, scenario_path, domain_id, duration, record_dir) -> int:
    import os

    os.environ["ROS_DOMAIN_ID"] = str(domain_id)
    # the runner's own node and every node it starts (they inherit this environment)
    os.environ.update(discovery_environment(args.peer_addresses))
    import rclpy
    from rclpy.node import Node
    from std_msgs.msg import Empty

    from geograsp_ros import topics
    from geograsp_ros.qos import LATCHED

    runner = Runner(args, root)
    interrupted = {"signal": None}

    def on_signal(signum, _frame):
        interrupted["signal"] = signal.Signals(signum).name
        runner.stop_requested.set()

    previous = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    if args.early_signals:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        runner.say("interrupted before any node was started (exit 130)")
        return EXIT_INTERRUPTED
    rclpy.init(args=[], signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    monitor_node = Node(
        "geograsp_runner", cli_args=["--ros-args", *[a for r in runner.remaps for a in ("-r", r)]]
    )
    watch = GraphWatch(monitor_node)
    start_pub = monitor_node.create_publisher(Empty, topics.SIM_START, LATCHED)
    spin_thread = threading.Thread(
        target=_spin, args=(monitor_node, runner.stop_requested), daemon=True
    )
    spin_thread.start()
    mode = "real time" if args.real_time else "lockstep"
    rtf = args.real_time_factor or (scenario.real_time_factor if args.real_time else None)
    seed = scenario.seed if args.seed is None else args.seed
    pace = (
        f"real-time factor {rtf}"
        if args.real_time
        else (f"at most {rtf}x real time" if rtf else "as fast as it goes")
    )
    runner.say(
        f"scenario '{scenario.name}' on ROS_DOMAIN_ID={domain_id}, {mode} ({pace}), seed {seed}, "
        f"{duration:g} s simulated; nodes: {', '.join(nodes)}"
        + (f"; peers: {', '.join(args.peer_addresses)}" if args.peer_addresses else "")
    )
    exit_code = EXIT_OK
    codes: dict[str, int] = {}
    started = time.monotonic()
    running_since = None
    graph_up = False
    try:
        runner.start(nodes, domain_id, scenario_path, record_dir, duration)

        def connected() -> bool:
            runner.check_alive()
            return runner.stop_requested.is_set() or not _connected(monitor_node, watch, nodes)

        if not wait_for(connected, CONNECT_TIMEOUT):
            missing = _connected(monitor_node, watch, nodes)
            raise RunError(
                f"the graph did not connect within {CONNECT_TIMEOUT:.0f} s; missing:"
                f" {', '.join(missing)}"
            )
        if runner.stop_requested.is_set():
            raise KeyboardInterrupt
        graph_up = True
        if "sarcos_sim" in nodes:
            start_pub.publish(Empty())  # the simulator starts its physics now (latched)
        running_since = time.monotonic()
        runner.say(f"graph connected after {running_since - started:.1f} s; running")
        _follow(runner, watch, nodes, duration, rtf if args.real_time else None, running_since)
        if runner.stop_requested.is_set():
            runner.say(f"{interrupted['signal'] or 'stop'} received: stopping the graph")
    except RunError as exc:
        runner.failure = str(exc)
        runner.say(f"error: {exc}")
        exit_code = EXIT_ERROR
    except KeyboardInterrupt:
        exit_code = EXIT_INTERRUPTED
        if not graph_up:
            runner.say(
                f"{interrupted['signal'] or 'SIGINT'} received before the graph came up:"
                " stopping the nodes started so far; nothing ran (exit 130)"
            )
    finally:
        ran_for = time.monotonic() - running_since if running_since is not None else 0.0
        codes = runner.stop_all(starting=not graph_up)
        runner.stop_requested.set()
        spin_thread.join(2.0)
        monitor_node.destroy_node()
        rclpy.try_shutdown()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    bad = {name: code for name, code in codes.items() if code != 0}
    if bad and exit_code == EXIT_OK:
        runner.failure = "nodes exited non-zero: " + ", ".join(
            f"{n} ({c})" for n, c in bad.items()
        )
        runner.say(f"error: {runner.failure}")
        exit_code = EXIT_ERROR
    result = final_result(runner, watch)
    finished = (
        interrupted["signal"] is None
    )  # a run stopped by Ctrl-C/SIGTERM did not finish its task
    if (
        exit_code == EXIT_OK
        and finished
        and "geograsp_controller" in nodes
        and result != "SUCCESS"
    ):
        exit_code = EXIT_GRASP_FAILED
    if exit_code == EXIT_INTERRUPTED and graph_up:
        exit_code = EXIT_OK if not bad else EXIT_ERROR
    report = _report(runner, watch, scenario, domain_id, codes, started, ran_for, mode, seed)
    if running_since is not None:
        report["connected_after_s"] = round(running_since - started, 3)
    runner.say(_summary(report))
    if args.render is not None and report.get("mcap"):
        clip = Path(args.render) if args.render else Path(report["mcap"]).parent / "clip.gif"
        try:
            from geograsp_recorder.bag_render import render

            _, frames = render(report["mcap"], clip)
            report["clip"] = str(clip)
            runner.say(f"clip of {frames} frames written to {clip}")
        except GeograspError as exc:
            runner.say(f"error: no clip: {exc}")
            exit_code = exit_code or EXIT_ERROR
    if args.report:
        Path(args.report).write_text(json.dumps(report, indent=2) + "\n")
        runner.say(f"report written to {args.report}")
    return exit_code


def _follow(
    runner: Runner,
    watch: GraphWatch,
    nodes: list[str],
    duration: float,
    rtf: float | None,
    since: float,
) -> None:
    """Watch the running graph until the run ends, a stop is requested, or something fails.

    Watch the running graph until the simulator has simulated ``duration`` (it then exits by
    itself), a stop is requested, or something fails (RunError). ``rtf``: real time's pace (a
    wall-clock deadline); None in lockstep, where only progress counts: a participant the simulator
    waits for longer than the stall timeout, or a simulator silent that long, stops the run.
    """
    args = runner.args
    has_sim = "sarcos_sim" in nodes
    deadline = since + duration / rtf + 10.0 if rtf else None
    next_progress = since + PROGRESS_AFTER
    behind_said = False
    while not runner.stop_requested.is_set():
        runner.check_alive(finished_ok=("sarcos_sim",))
        now = time.monotonic()
        if not has_sim:
            if _remote_simulator_done(runner, watch, duration, since, now):
                return
            time.sleep(0.05)
            continue
        sim = runner.process_of("sarcos_sim")
        if sim is not None and sim.poll() == 0:
            return  # the simulator reached the duration
        if args.stop_at_end and watch.task.result_name() not in ("PENDING", "NONE"):
            runner.say(
                f"the task ended ({watch.task.result_name()}): stopping the run (--stop-at-end)"
            )
            return
        status, status_at = watch.status()
        if deadline is not None and now > deadline:
            raise RunError(
                f"the simulation did not finish within {deadline - since:.0f} s of wall time"
            )
        if rtf is None:
            if (
                status is not None
                and status.waiting_for
                and status.waiting_time >= args.stall_timeout
            ):
                runner.stalled = status.waiting_for[0]
                others = list(status.waiting_for[1:])
                raise RunError(
                    f"{runner.stalled} stalled: the simulator waited {status.waiting_time:.1f} s"
                    f" for its answer at step {status.step} (t = {status.sim_time:.3f} s)"
                    + (f"; {', '.join(others)} waited for it too" if others else "")
                )
            silent = now - (status_at if status_at is not None else since)
            if silent > max(args.stall_timeout, 2.0) + 1.0:
                runner.stalled = "sarcos_sim"
                raise RunError(f"sarcos_sim stalled: no /sim/status for {silent:.1f} s")
        if now >= next_progress and status is not None:
            next_progress = now + PROGRESS_EVERY
            pace = status.sim_time / max(now - since, 1e-9)
            runner.say(
                f"t = {status.sim_time:.2f} of {duration:g} s simulated, {pace:.2f}x real time"
            )
            if rtf and not behind_said and now - since >= BEHIND_AFTER and pace < BEHIND * rtf:
                behind_said = True
                runner.say(
                    f"warning: falling behind real time: {pace:.2f}x against the requested"
                    f" {rtf:g}x"
                    " (the machine cannot keep up: the sensors' latencies and the controller's"
                    " deadlines are wall-clock ones, so this run is not the real-time one asked"
                    " for; lockstep, the default, gives the same result at any pace)"
                )
        time.sleep(0.05)


def _remote_simulator_done(
    runner: Runner, watch: GraphWatch, duration: float, since: float, now: float
) -> bool:
    """Follow a simulator this run did not start (``--only`` without sarcos_sim, another host).

    True once it has been seen and has gone (it exits at its duration); it is waited for up to
    ``CONNECT_TIMEOUT`` before its first /sim/status, and a remote simulator waiting on one of
    this run's nodes longer than the stall timeout stops the run as a local one does.
    """
    status, status_at = watch.status()
    if status is None:
        if now - since > CONNECT_TIMEOUT:
            raise RunError(
                f"no simulator: no /sim/status within {CONNECT_TIMEOUT:.0f} s (start sarcos_sim"
                " on its host, on the same --domain-id, naming this host with --peers)"
            )
        if not runner.remote_wait_said:
            runner.remote_wait_said = True
            runner.say("waiting for the simulator (sarcos_sim is not started by this run)")
        return False
    if not watch.simulator_present():
        ended = "at its duration" if status.sim_time >= duration - 1e-6 else "early"
        runner.say(f"the simulator ended {ended}, at t = {status.sim_time:.2f} s simulated")
        return True
    if status.waiting_for and status.waiting_time >= runner.args.stall_timeout:
        mine = [name for name in status.waiting_for if runner.process_of(name) is not None]
        if mine:
            runner.stalled = mine[0]
            raise RunError(
                f"{mine[0]} stalled: the simulator waited {status.waiting_time:.1f} s for its"
                f" answer at step {status.step} (t = {status.sim_time:.3f} s)"
            )
    return False


def final_result(runner, watch) -> str:
    """Return the task's result: the controller's own at its exit, else the last status seen.

    The controller's last /grasp/status can still be on its way when a run is stopped right after
    the task ended (a SIGTERM then reported PENDING for a grasp that succeeded); the node's exit
    statistics carry the result it ended with.
    """
    for proc in runner.procs:
        stats = proc.stats_by_node.get("geograsp_controller") or {}
        if stats.get("result"):
            return stats["result"]
    return watch.task.result_name()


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


def _spin(node, stop: threading.Event) -> None:
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    executor = SingleThreadedExecutor()
    executor.add_node(node)
    while not stop.is_set() and rclpy.ok():
        executor.spin_once(timeout_sec=0.1)


def _report(
    runner: Runner,
    watch: GraphWatch,
    scenario,
    domain_id: int,
    codes: dict,
    started: float,
    ran_for: float,
    mode: str,
    seed: int,
) -> dict:
    topic_counts: dict[str, int] = {}
    node_stats = {}
    for proc in runner.procs:
        for name, stats in proc.stats_by_node.items():
            node_stats[name] = {
                k: stats[k]
                for k in (
                    "wall_s",
                    "cpu_s",
                    "cpu_percent",
                    "rates_hz",
                    "published",
                    "received",
                    "latency_ms",
                    "frame_to_command_ms",
                    "frame_age_at_cycle_ms",
                    "cycle_ms",
                    "cycles",
                    "overruns",
                    "ir_fused",
                    "late_inputs",
                    "steps",
                    "sim_time_s",
                    "waited_s",
                    "cpu_by_phase_s",
                    "touch",
                    "controller",
                    "controller_used",
                    "result",
                )
                if k in stats
            }
            if len(proc.node_names) > 1:
                node_stats[name]["process"] = proc.name  # its CPU and wall are the process's
            for topic, n in stats.get("published", {}).items():
                topic_counts[topic] = topic_counts.get(topic, 0) + n
    task = watch.task
    contact = task.contact()
    mcap_path = None
    for proc in runner.procs:
        recorder = proc.stats_by_node.get("recorder") or {}
        if recorder.get("file"):
            mcap_path = recorder["file"]
    sim_stats = node_stats.get("sarcos_sim", {})
    sim_time = sim_stats.get("sim_time_s")
    result = final_result(runner, watch)
    return {
        "scenario": scenario.name,
        "scenario_file": str(scenario.path),
        "time_mode": mode,
        "seed": seed,
        # the controller the node ran (a --param may name another than the scenario's), and
        # what drove its grasp (the quintic may have taken the cubic's rows or fallen back to it)
        "controller": node_stats.get("geograsp_controller", {}).get(
            "controller", scenario.controller
        ),
        "controller_used": node_stats.get("geograsp_controller", {}).get("controller_used"),
        "ros_domain_id": domain_id,
        "success": result == "SUCCESS",
        "result": result,
        "contact_time_s": contact["contact_time"],
        "position_error_m": contact["position_error"],
        "velocity_error_mps": contact["velocity_error"],
        "acceleration_error_mps2": contact["acceleration_error"],
        "orientation_error_rad": contact["orientation_error"],
        "angular_velocity_error_radps": contact["angular_velocity_error"],
        # the simulator's ground truth as a finger first touched the object
        "touch": sim_stats.get("touch"),
        "states": task.states(),
        "transitions": task.transitions(),
        "reason": task.last().reason if task.last() is not None else None,
        "topic_counts": dict(sorted(topic_counts.items())),
        "nodes": node_stats,
        "exit_codes": codes,
        "failure": runner.failure,
        "stalled": runner.stalled,
        "restarts": dict(runner.respawned),
        "sim_time_s": sim_time,
        "running_wall_time_s": round(ran_for, 3),
        "real_time_factor": round(sim_time / ran_for, 3) if sim_time and ran_for > 0 else None,
        "wall_time_s": round(time.monotonic() - started, 3),
        "mcap": mcap_path,
    }


def process_cpu(report: dict) -> dict[str, dict]:
    """Return each process's figures (wall_s, cpu_s, cpu_percent) from a run report's nodes.

    A composed node reports its whole process's CPU: its process is counted once, by its name.
    """
    out: dict[str, dict] = {}
    for name, stats in report["nodes"].items():
        out.setdefault(stats.get("process", name), stats)
    return out


def _summary(report: dict) -> str:
    cpu = ", ".join(f"{n} {s['cpu_percent']:.0f}%" for n, s in process_cpu(report).items())
    states = " -> ".join(report["states"]) or "none"
    why = (
        f" ({report['reason']})" if report.get("reason") and report["result"] != "SUCCESS" else ""
    )
    speed = (
        f"{report['real_time_factor']:.2f}x real time"
        if report.get("real_time_factor")
        else "speed n/a"
    )
    return (
        f"result {report['result']}{why}; states {states}{_contact_summary(report)};"
        f" {report['time_mode']}, seed {report['seed']}, {speed}"
        f" ({report['running_wall_time_s']:.1f} s wall); CPU per node: {cpu or 'n/a'}; messages:"
        f" {sum(report['topic_counts'].values())}"
    )


def _contact_summary(report: dict) -> str:
    """Return "; contact ..." (the task's estimate) and "; first touch ..." (the truth), or ""."""

    def mismatch(label, mm, mmps, deg, radps) -> str:
        text = f"; {label} {mm:.1f} mm, {mmps:.0f} mm/s"
        return text + (f", {deg:.2f} deg, {radps:.3f} rad/s" if deg is not None else "")

    text = ""
    if report.get("position_error_m") is not None:
        angle = report.get("orientation_error_rad")
        text += mismatch(
            "contact",
            report["position_error_m"] * 1e3,
            report["velocity_error_mps"] * 1e3,
            None if angle is None else math.degrees(angle),
            report.get("angular_velocity_error_radps"),
        )
    touch = report.get("touch")
    if touch:
        text += mismatch(
            "first touch (truth)",
            touch["position_error_mm"],
            touch["velocity_error_mmps"],
            touch.get("orientation_error_deg"),
            touch.get("angular_velocity_error_radps"),
        )
    return text
