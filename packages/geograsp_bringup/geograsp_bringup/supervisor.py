"""The runner's node processes: start them (composed or one per node), restart, stop in waves.

:class:`Runner` owns the processes of one run and what it prints; the graph they form is watched
by :mod:`.graph_watch`, and the run is driven by :mod:`.runner`.
"""

from __future__ import annotations

import argparse
import threading
from pathlib import Path

from geograsp_ros.topics import qualified

from .launch import (
    COMPOSED,
    GRAPH,
    LIVE_VIEW,
    PARTICIPANTS,
    NodeProcess,
    start_container,
    start_node,
    stop_in_waves,
)
from .run_options import remap_arguments


class RunError(RuntimeError):
    """The run cannot go on (a node failed, the graph did not connect).

    The message says which and why.
    """


class Runner:
    """The node processes of one run, what it prints, and how it stops them."""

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
        # the simulator starts once these have registered: this run's own, or with --peers every
        # participant of the graph, wherever it runs (one found late would join a running
        # simulation, and the run would differ from a one-host run)
        split = bool(getattr(args, "peer_addresses", ()))
        expected = PARTICIPANTS if split else [n for n in nodes if n in PARTICIPANTS]
        participants = [qualified(args.namespace, n) for n in expected]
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

    def say_what_is_not_up(self, missing: list[str]) -> None:
        """Say what each live process whose nodes the graph misses is doing.

        ``missing``: :func:`~geograsp_bringup.graph_watch.unconnected`'s entries. Its threads'
        Python stacks (:meth:`NodeProcess.stacks`), or that its interpreter is still starting.
        """
        absent = {entry.split(" ", 1)[0].rsplit("/", 1)[-1] for entry in missing}
        for proc in self.procs:
            names = [name for name in proc.node_names if name in absent]
            if not names or proc.poll() is not None:
                continue
            what = f"{proc.name} (pid {proc.popen.pid}; {', '.join(names)} not up)"
            stacks = proc.stacks()
            if stacks is None:
                self.say(f"{what}: its interpreter is still starting (importing), no node built")
            elif self.args.quiet:
                self.say(f"{what}: its threads now, most recent call first:")
                with self._print_lock:
                    print("\n".join(f"    {line}" for line in stacks), flush=True)
            else:
                self.say(f"{what}: its threads now are printed above, most recent call first")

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

        def stop(proc: NodeProcess) -> None:
            frozen = bool(stalled) and stalled in proc.node_names
            code = proc.stop(frozen=frozen, starting=starting)
            for name in proc.node_names:
                codes[name] = code

        # the simulator's process first, with a stalled one's (it records nothing any more)
        stop_in_waves(
            order,
            first=lambda p: bool({"sarcos_sim", stalled} & set(p.node_names)),
            last=lambda p: "recorder" in p.node_names,
            stop=stop,
        )
        return {name: codes[name] for proc in order for name in proc.node_names}
