"""The runner behind ``./run.py``: start the graph, watch it, stop it, report.

See ``run.py --help``. The runner itself joins the graph as node ``geograsp_runner`` to see when every
node's topics are connected and to follow ``/grasp/status``.
"""
from __future__ import annotations

import argparse
import json
import math
import signal
import sys
import threading
import time
from pathlib import Path

from .launch import GRAPH, NODE_NAMES, NodeProcess, repo_root, start_node, wait_for
from .ros_domain import NoFreeDomain, lease_free_domain, try_lease
from .scenario import ScenarioError, load_scenario

DEFAULT_SCENARIO = "config/scenarios/parabola.yaml"
CONNECT_TIMEOUT = 60.0
MATCH_SETTLE = 1.0   # s between "every endpoint is in the graph" and starting the simulator

# Which node publishes which topics (for the connection check and the README table).
PUBLISHES = {
    "sarcos_sim": ("/clock", "/joint_states", "/sim/object_truth", "/sim/status"),
    "optotrak_bridge": ("/optotrak/markers", "/optotrak/object_pose"),
    "ir_proximity": ("/ir/proximity", "/ir/object_pose"),
    "geograsp_controller": ("/sarcos/joint_command", "/sarcos/hand_command", "/controller/desired_pose",
                            "/controller/diagnostics", "/grasp/status"),
    "recorder": (),
    "runner": ("/sim/start",),       # run.py itself, once the graph is connected
}
SUBSCRIBES = {
    "sarcos_sim": ("/sarcos/joint_command", "/sarcos/hand_command", "/sim/start"),
    "optotrak_bridge": ("/sim/object_truth", "/joint_states"),
    "ir_proximity": ("/sim/object_truth", "/joint_states"),
    "geograsp_controller": ("/joint_states", "/optotrak/object_pose", "/ir/proximity", "/ir/object_pose"),
    "recorder": (),
}

EXIT_OK, EXIT_GRASP_FAILED, EXIT_ERROR, EXIT_INTERRUPTED = 0, 1, 2, 130


class RunError(RuntimeError):
    """The run cannot go on (a node failed, the graph did not connect); the message says which and why."""


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="run.py", description="Run the geograsp node graph (simulated Sarcos cell, OPTOTRAK, IR sensors, "
                                   "controller, recorder) on one scenario.",
        epilog="Exit status: 0 the grasp succeeded (or, without the controller, the run completed), 1 the run "
               "finished but the grasp failed or did not happen, 2 error.")
    parser.add_argument("--scenario", default=DEFAULT_SCENARIO, metavar="FILE",
                        help=f"scenario YAML (default: {DEFAULT_SCENARIO})")
    parser.add_argument("--duration", type=float, metavar="S",
                        help="simulated seconds to run (default: the scenario's duration)")
    parser.add_argument("--record", metavar="DIR", help="write the MCAP recording under DIR (default: recordings/)")
    parser.add_argument("--no-record", action="store_true", help="do not start the recorder")
    parser.add_argument("--report", metavar="FILE.json", help="write the run report (JSON) to this file")
    parser.add_argument("--domain-id", type=int, metavar="N",
                        help="ROS_DOMAIN_ID for every node (default: a free one, so parallel runs never hear "
                             "each other)")
    parser.add_argument("--only", metavar="NODE,...",
                        help=f"start only these nodes (of: {', '.join(NODE_NAMES)})")
    parser.add_argument("--real-time-factor", type=float, metavar="F",
                        help="simulated s per wall s for every node (default: the scenario's)")
    parser.add_argument("--quiet", action="store_true", help="do not echo the nodes' output")
    parser.add_argument("--param", action="append", default=[], metavar="NODE:NAME=VALUE",
                        help="set one node parameter (repeatable), e.g. sarcos_sim:joint_state_rate=1000; the node "
                             "checks it at start-up and refuses a bad value")
    parser.add_argument("--respawn", type=int, default=0, metavar="N",
                        help="restart a node that dies, at most N times per node (default 0: a death stops the run)")
    return parser


class Runner:
    def __init__(self, args: argparse.Namespace, root: Path) -> None:
        self.args = args
        self.root = root
        self.procs: list[NodeProcess] = []
        self.stop_requested = threading.Event()
        self.status_history: list[dict] = []
        self.failure: str | None = None
        self._print_lock = threading.Lock()
        self._launch: dict[str, tuple] = {}          # name -> (spec, domain id, params) to restart it
        self.respawned: dict[str, int] = {}          # name -> restarts so far

    def log(self, line: str) -> None:
        if not self.args.quiet:
            with self._print_lock:
                print(line, flush=True)

    def say(self, line: str) -> None:
        with self._print_lock:
            print(f"[run.py] {line}", flush=True)

    # ------------------------------------------------------------------ graph
    def start(self, nodes: list[str], domain_id: int, scenario_path: Path, rtf: float | None,
              record_dir: Path | None) -> None:
        common = {"scenario_file": str(scenario_path)}
        if rtf is not None:
            common["real_time_factor"] = rtf
        for spec in GRAPH:
            if spec.name not in nodes:
                continue
            params = dict(common)
            if spec.name == "recorder":
                params = {"output_dir": str(record_dir), "scenario_file": str(scenario_path)}
            if spec.name == "sarcos_sim":
                params["min_subscribers"] = len([n for n in nodes if "/joint_states" in SUBSCRIBES[n]]) + (
                    1 if "recorder" in nodes else 0)
                params["wait_for_start"] = True
            params.update(getattr(self.args, "overrides", {}).get(spec.name, {}))
            proc = start_node(spec, domain_id, params, log=self.log)
            self.procs.append(proc)
            self._launch[spec.name] = (spec, domain_id, params)
            self.say(f"started {spec.name} (pid {proc.popen.pid})")

    def dead_nodes(self) -> list[NodeProcess]:
        return [p for p in self.procs if p.poll() is not None]

    def check_alive(self) -> None:
        """Raise RunError for a dead node, unless ``--respawn`` has restarts left for it."""
        for p in self.dead_nodes():
            tail = "\n    ".join(list(p.tail)[-8:])
            death = f"node {p.name} exited with code {p.poll()}"
            used = self.respawned.get(p.name, 0)
            if used >= self.args.respawn:
                raise RunError(death + (f" (after {used} restarts)" if used else "")
                               + (f"; its last output:\n    {tail}" if tail else ""))
            spec, domain_id, params = self._launch[p.name]
            self.respawned[p.name] = used + 1
            fresh = start_node(spec, domain_id, params, log=self.log)
            self.procs[self.procs.index(p)] = fresh
            self.say(f"{death}: restarted it (pid {fresh.popen.pid}, restart {used + 1} of {self.args.respawn})")

    def stop_all(self) -> dict[str, int]:
        codes = {}
        for proc in reversed(self.procs):  # the simulator first: nothing new to record after it
            codes[proc.name] = proc.stop()
        return codes


def _connected(node, nodes: list[str]) -> list[str]:
    """Topics of the started nodes whose publishers and subscribers have not all appeared yet."""
    missing = []
    for name in nodes:
        for topic in PUBLISHES[name]:
            if node.count_publishers(topic) < 1:
                missing.append(f"{topic} (publisher {name})")
        for topic in SUBSCRIBES[name]:
            publisher = next((n for n, topics in PUBLISHES.items() if topic in topics), None)
            if (publisher in nodes or publisher == "runner") and node.count_subscribers(topic) < 1:
                missing.append(f"{topic} (subscriber {name})")
    if "recorder" in nodes:
        # the recorder subscribes to topics as it discovers them: wait until it has every one, so that each
        # topic's first message is recorded
        for name in nodes:
            for topic in PUBLISHES[name]:
                subscribers = node.get_subscriptions_info_by_topic(topic)
                if not any(info.node_name.startswith("recorder") for info in subscribers):
                    missing.append(f"{topic} (subscriber recorder)")
    return missing


def main(argv: list[str], root: Path | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    root = root or repo_root()
    nodes = list(NODE_NAMES)
    if args.only:
        nodes = [n.strip() for n in args.only.split(",") if n.strip()]
        unknown = [n for n in nodes if n not in NODE_NAMES]
        if unknown:
            parser.error(f"--only: unknown node(s) {', '.join(unknown)}; nodes are {', '.join(NODE_NAMES)}")
    if args.no_record and "recorder" in nodes:
        nodes.remove("recorder")
    overrides: dict[str, dict[str, str]] = {}
    for item in args.param:
        node, _, rest = item.partition(":")
        name, eq, value = rest.partition("=")
        if node not in NODE_NAMES or not name or not eq:
            parser.error(f"--param {item!r}: expected NODE:NAME=VALUE with NODE one of {', '.join(NODE_NAMES)}")
        overrides.setdefault(node, {})[name] = value
    args.overrides = overrides
    for value, name in ((args.duration, "--duration"), (args.real_time_factor, "--real-time-factor")):
        if value is not None and not (math.isfinite(value) and value > 0):
            parser.error(f"{name} must be a positive number, got {value}")
    scenario_path = Path(args.scenario)
    if not scenario_path.is_absolute():
        scenario_path = (Path.cwd() / scenario_path) if (Path.cwd() / scenario_path).exists() else root / scenario_path
    try:
        scenario = load_scenario(scenario_path)
    except ScenarioError as exc:
        print(f"run.py: invalid scenario: {exc}", file=sys.stderr)
        return EXIT_ERROR
    if args.domain_id is not None:
        if not 0 <= args.domain_id <= 232:
            parser.error(f"--domain-id must be in 0..232, got {args.domain_id}")
        lease = try_lease(args.domain_id)
        if lease is None:
            print(f"run.py: ROS domain {args.domain_id} is in use by another geograsp run", file=sys.stderr)
            return EXIT_ERROR
    else:
        try:
            lease = lease_free_domain()
        except NoFreeDomain as exc:
            print(f"run.py: {exc}", file=sys.stderr)
            return EXIT_ERROR
    rtf = args.real_time_factor or scenario.real_time_factor
    duration = args.duration or scenario.duration
    record_dir = None
    if "recorder" in nodes:
        record_dir = Path(args.record or root / "recordings").resolve()
    with lease:
        return _run(args, root, nodes, scenario, scenario_path, lease.domain_id, rtf, duration, record_dir)


def _run(args, root, nodes, scenario, scenario_path, domain_id, rtf, duration, record_dir) -> int:
    import os

    os.environ["ROS_DOMAIN_ID"] = str(domain_id)
    import rclpy
    from rclpy.node import Node

    from .status_monitor import StatusMonitor

    runner = Runner(args, root)
    interrupted = {"signal": None}

    def on_signal(signum, _frame):
        interrupted["signal"] = signal.Signals(signum).name
        runner.stop_requested.set()

    previous = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    rclpy.init(args=[], signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    monitor_node = Node("geograsp_runner")
    monitor = StatusMonitor(monitor_node)
    from std_msgs.msg import Empty

    from .qos import LATCHED

    start_pub = monitor_node.create_publisher(Empty, "/sim/start", LATCHED)
    spin_thread = threading.Thread(target=_spin, args=(monitor_node, runner.stop_requested), daemon=True)
    spin_thread.start()
    runner.say(f"scenario '{scenario.name}' on ROS_DOMAIN_ID={domain_id}, real-time factor {rtf}, "
               f"{duration:g} s simulated; nodes: {', '.join(nodes)}")
    exit_code = EXIT_OK
    codes: dict[str, int] = {}
    started = time.monotonic()
    graph_up = False
    try:
        runner.start(nodes, domain_id, scenario_path, args.real_time_factor, record_dir)

        def connected() -> bool:
            runner.check_alive()
            return runner.stop_requested.is_set() or not _connected(monitor_node, nodes)

        if not wait_for(connected, CONNECT_TIMEOUT):
            raise RunError("the graph did not connect within "
                           f"{CONNECT_TIMEOUT:.0f} s; missing: {', '.join(_connected(monitor_node, nodes))}")
        if runner.stop_requested.is_set():
            raise KeyboardInterrupt
        graph_up = True
        if "sarcos_sim" in nodes:
            # The graph shows an endpoint as soon as it is announced; the writer-reader matching inside each
            # process can lag it. A short settle keeps the first messages of every topic in the recording.
            time.sleep(MATCH_SETTLE)
            start_pub.publish(Empty())          # the simulator starts its physics now (latched)
        runner.say(f"graph connected after {time.monotonic() - started:.1f} s; running")
        deadline = time.monotonic() + duration / rtf
        while time.monotonic() < deadline and not runner.stop_requested.is_set():
            runner.check_alive()
            time.sleep(0.05)
        if runner.stop_requested.is_set():
            runner.say(f"{interrupted['signal'] or 'stop'} received: stopping the graph")
    except RunError as exc:
        runner.failure = str(exc)
        runner.say(f"error: {exc}")
        exit_code = EXIT_ERROR
    except KeyboardInterrupt:
        exit_code = EXIT_INTERRUPTED
    finally:
        codes = runner.stop_all()
        runner.stop_requested.set()
        spin_thread.join(2.0)
        monitor_node.destroy_node()
        rclpy.try_shutdown()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    bad = {name: code for name, code in codes.items() if code != 0}
    if bad and exit_code == EXIT_OK:
        runner.failure = "nodes exited non-zero: " + ", ".join(f"{n} ({c})" for n, c in bad.items())
        runner.say(f"error: {runner.failure}")
        exit_code = EXIT_ERROR
    result = monitor.result_name()
    finished = interrupted["signal"] is None      # a run stopped by Ctrl-C/SIGTERM did not finish its task
    if exit_code == EXIT_OK and finished and "geograsp_controller" in nodes and result != "SUCCESS":
        exit_code = EXIT_GRASP_FAILED
    if exit_code == EXIT_INTERRUPTED and graph_up:
        exit_code = EXIT_OK if not bad else EXIT_ERROR
    report = _report(runner, monitor, scenario, domain_id, codes, record_dir, started)
    runner.say(_summary(report))
    if args.report:
        Path(args.report).write_text(json.dumps(report, indent=2) + "\n")
        runner.say(f"report written to {args.report}")
    return exit_code


def _spin(node, stop: threading.Event) -> None:
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    executor = SingleThreadedExecutor()
    executor.add_node(node)
    while not stop.is_set() and rclpy.ok():
        executor.spin_once(timeout_sec=0.1)


def _report(runner: Runner, monitor, scenario, domain_id: int, codes: dict, record_dir, started: float) -> dict:
    topic_counts: dict[str, int] = {}
    node_stats = {}
    for proc in runner.procs:
        if proc.stats:
            node_stats[proc.name] = {k: proc.stats[k] for k in ("wall_s", "cpu_s", "cpu_percent", "rates_hz",
                                                                 "published", "received", "latency_ms", "frame_to_command_ms",
                                                                 "frame_age_at_cycle_ms",
                                                                 "cycle_ms",
                                                                 "cycles", "overruns", "ir_fused") if k in proc.stats}
            for topic, n in proc.stats.get("published", {}).items():
                topic_counts[topic] = topic_counts.get(topic, 0) + n
    contact = monitor.contact()
    mcap_path = None
    for proc in runner.procs:
        if proc.name == "recorder" and proc.stats and proc.stats.get("file"):
            mcap_path = proc.stats["file"]
    return {
        "scenario": scenario.name,
        "scenario_file": str(scenario.path),
        "seed": scenario.seed,
        "controller": scenario.controller,
        "ros_domain_id": domain_id,
        "success": monitor.result_name() == "SUCCESS",
        "result": monitor.result_name(),
        "contact_time_s": contact["contact_time"],
        "position_error_m": contact["position_error"],
        "velocity_error_mps": contact["velocity_error"],
        "acceleration_error_mps2": contact["acceleration_error"],
        "states": monitor.states(),
        "reason": monitor.last().reason if monitor.last() is not None else None,
        "topic_counts": dict(sorted(topic_counts.items())),
        "nodes": node_stats,
        "exit_codes": codes,
        "failure": runner.failure,
        "restarts": dict(runner.respawned),
        "wall_time_s": round(time.monotonic() - started, 3),
        "mcap": mcap_path,
    }


def _summary(report: dict) -> str:
    cpu = ", ".join(f"{n} {s['cpu_percent']:.0f}%" for n, s in report["nodes"].items())
    states = " -> ".join(report["states"]) or "none"
    why = f" ({report['reason']})" if report.get("reason") and report["result"] != "SUCCESS" else ""
    return (f"result {report['result']}{why}; states {states}; CPU per node: {cpu or 'n/a'}; "
            f"messages: {sum(report['topic_counts'].values())}")
