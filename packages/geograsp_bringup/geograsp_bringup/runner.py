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

import json
import signal
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

from geograsp_core.errors import GeograspError
from geograsp_core.scenario import ScenarioError, load_scenario
from geograsp_ros.ros_domain import NoFreeDomain, lease_free_domain, try_lease
from geograsp_ros.shm_ports import clear_unbuilt_ports

from .discovery import discovery_environment
from .graph_watch import GraphWatch, spin_until_stopped, unconnected
from .launch import repo_root, wait_for
from .run_options import build_parser, checked_options, resolve_scenario
from .run_report import build_report, final_result, summary_line
from .supervisor import RunError, Runner

PROGRESS_AFTER = 3.0  # s of wall time before the first progress line, then every PROGRESS_EVERY
PROGRESS_EVERY = 2.0
# real time: warn once when the run goes slower than this fraction of the requested pace, measured
# from this long after the graph connected (its first second includes the nodes' warm-up)
BEHIND = 0.9
BEHIND_AFTER = 3.0  # s

EXIT_OK, EXIT_GRASP_FAILED, EXIT_ERROR, EXIT_INTERRUPTED = 0, 1, 2, 130


def main(argv: list[str], root: Path | None = None, early_signals: list | None = None) -> int:
    """Run the graph as ``run.py ARGV`` says; return the exit status.

    ``early_signals``: a list that run.py's own SIGINT handler fills while the runner loads; one
    in it when the runner takes over its signals ends the run before any node starts (exit 130).
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    args.early_signals = early_signals if early_signals is not None else []
    root = root or repo_root()
    nodes = checked_options(parser, args)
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


@dataclass
class _RunState:
    """What a run has come to: its exit code so far, and when and whether the graph came up."""

    started: float  # monotonic s when the nodes were started
    exit_code: int = EXIT_OK
    signal: str | None = None  # the signal that stopped the run (SIGINT, SIGTERM)
    running_since: float | None = None  # monotonic s when the graph connected
    codes: dict[str, int] = field(default_factory=dict)  # node -> its exit code

    @property
    def graph_up(self) -> bool:
        return self.running_since is not None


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
    run = _RunState(started=time.monotonic())

    def on_signal(signum, _frame):
        run.signal = signal.Signals(signum).name
        runner.stop_requested.set()

    previous = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    if args.early_signals:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        runner.say("interrupted before any node was started (exit 130)")
        return EXIT_INTERRUPTED
    clear_unbuilt_ports(runner.say)  # before any participant of the run opens a port
    rclpy.init(args=[], signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    monitor_node = Node(
        "geograsp_runner", cli_args=["--ros-args", *[a for r in runner.remaps for a in ("-r", r)]]
    )
    watch = GraphWatch(monitor_node)
    start_pub = monitor_node.create_publisher(Empty, topics.SIM_START, LATCHED)
    spin_thread = threading.Thread(
        target=spin_until_stopped, args=(monitor_node, runner.stop_requested), daemon=True
    )
    spin_thread.start()
    mode, rtf, seed = _announce(runner, args, scenario, nodes, domain_id, duration)
    run.started = time.monotonic()
    try:
        runner.start(nodes, domain_id, scenario_path, record_dir, duration)
        _connect_and_follow(
            runner, run, monitor_node, watch, nodes, start_pub, duration=duration, rtf=rtf
        )
    except RunError as exc:
        runner.failure = str(exc)
        runner.say(f"error: {exc}")
        run.exit_code = EXIT_ERROR
    except KeyboardInterrupt:
        run.exit_code = EXIT_INTERRUPTED
        if not run.graph_up:
            runner.say(
                f"{run.signal or 'SIGINT'} received before the graph came up:"
                " stopping the nodes started so far; nothing ran (exit 130)"
            )
    finally:
        ran_for = time.monotonic() - run.running_since if run.graph_up else 0.0
        run.codes = runner.stop_all(starting=not run.graph_up)
        runner.stop_requested.set()
        spin_thread.join(2.0)
        monitor_node.destroy_node()
        rclpy.try_shutdown()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    _settle_exit_code(runner, run, final_result(runner, watch), nodes)
    report = build_report(
        runner, watch, scenario, domain_id, run.codes, run.started, ran_for, mode, seed
    )
    if run.graph_up:
        report["connected_after_s"] = round(run.running_since - run.started, 3)
    runner.say(summary_line(report))
    return _render_and_write(runner, args, report, run.exit_code)


def _announce(runner, args, scenario, nodes, domain_id, duration) -> tuple[str, float, int]:
    """Say what runs how; return the mode, the real-time factor (None: uncapped) and the seed."""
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
    return mode, rtf, seed


def _connect_and_follow(
    runner, run: _RunState, monitor_node, watch, nodes, start_pub, *, duration: float, rtf
) -> None:
    """Wait for the graph to connect, start the simulation, and follow it to its end.

    ``start_pub``: the runner's ``/sim/start`` publisher; ``duration``: simulated s; ``rtf``: the
    real-time factor, or None. RunError when the graph does not connect within
    ``--connect-timeout``; KeyboardInterrupt when a stop came before it did.
    """
    from std_msgs.msg import Empty

    def connected() -> bool:
        runner.check_alive()
        return runner.stop_requested.is_set() or not unconnected(monitor_node, watch, nodes)

    timeout = runner.args.connect_timeout
    if not wait_for(connected, timeout):
        missing = unconnected(monitor_node, watch, nodes)
        runner.say_what_is_not_up(missing)
        raise RunError(
            f"the graph did not connect within {timeout:g} s (--connect-timeout); missing:"
            f" {', '.join(missing)}"
        )
    if runner.stop_requested.is_set():
        raise KeyboardInterrupt
    if "sarcos_sim" in nodes:
        start_pub.publish(Empty())  # the simulator starts its physics now (latched)
    run.running_since = time.monotonic()
    runner.say(f"graph connected after {run.running_since - run.started:.1f} s; running")
    real_time = runner.args.real_time
    _follow(runner, watch, nodes, duration, rtf if real_time else None, run.running_since)
    if runner.stop_requested.is_set():
        runner.say(f"{run.signal or 'stop'} received: stopping the graph")


def _settle_exit_code(runner, run: _RunState, result: str, nodes) -> None:
    """Set the run's exit code from the nodes' exit codes and the task's result.

    A node that exited non-zero is an error; a finished run whose task did not succeed is a failed
    grasp; a run stopped by a signal after the graph came up is not an error.
    """
    bad = {name: code for name, code in run.codes.items() if code != 0}
    if bad and run.exit_code == EXIT_OK:
        runner.failure = "nodes exited non-zero: " + ", ".join(
            f"{n} ({c})" for n, c in bad.items()
        )
        runner.say(f"error: {runner.failure}")
        run.exit_code = EXIT_ERROR
    finished = run.signal is None  # a run stopped by Ctrl-C/SIGTERM did not finish its task
    if (
        run.exit_code == EXIT_OK
        and finished
        and "geograsp_controller" in nodes
        and result != "SUCCESS"
    ):
        run.exit_code = EXIT_GRASP_FAILED
    if run.exit_code == EXIT_INTERRUPTED and run.graph_up:
        run.exit_code = EXIT_OK if not bad else EXIT_ERROR


def _render_and_write(runner, args, report: dict, exit_code: int) -> int:
    """Render the clip and write the report as asked; return the exit code (2 if no clip)."""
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
            if status is not None:
                _raise_if_stalled(runner, status, mine_only=False)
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
    ``--connect-timeout`` before its first /sim/status, and a remote simulator waiting on one of
    this run's nodes longer than the stall timeout stops the run as a local one does.
    """
    status, status_at = watch.status()
    if status is None:
        if now - since > runner.args.connect_timeout:
            raise RunError(
                f"no simulator: no /sim/status within {runner.args.connect_timeout:g} s (start"
                " sarcos_sim on its host, on the same --domain-id, naming this host with --peers)"
            )
        if not runner.remote_wait_said:
            runner.remote_wait_said = True
            runner.say("waiting for the simulator (sarcos_sim is not started by this run)")
        return False
    if not watch.simulator_present():
        ended = "at its duration" if status.sim_time >= duration - 1e-6 else "early"
        runner.say(f"the simulator ended {ended}, at t = {status.sim_time:.2f} s simulated")
        return True
    _raise_if_stalled(runner, status, mine_only=True)
    return False


def _raise_if_stalled(runner: Runner, status, mine_only: bool) -> None:
    """Stop the run (RunError) when the simulator has waited past the stall timeout for a node.

    ``mine_only``: count only the nodes this run started (the simulator is on another host).
    """
    if not (status.waiting_for and status.waiting_time >= runner.args.stall_timeout):
        return
    names = [n for n in status.waiting_for if not mine_only or runner.process_of(n) is not None]
    if names:
        runner.stalled = names[0]
        raise RunError(
            f"{names[0]} stalled: the simulator waited {status.waiting_time:.1f} s"
            f" for its answer at step {status.step} (t = {status.sim_time:.3f} s)"
            + (f"; {', '.join(names[1:])} waited for it too" if names[1:] else "")
        )
