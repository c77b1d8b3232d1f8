"""Start and stop geograsp nodes as processes (the runner's and the test harness's launch layer).

ros2launch is not available from the pip wheels; this is the part of it the project needs: each
node runs as ``python -m <module> --ros-args --params-file config/<node>.yaml -p ...`` on a given
ROS_DOMAIN_ID, its output is prefixed with its name, its ``GEOGRASP_STATS`` line is parsed, and it
is stopped with SIGINT, then SIGTERM, then SIGKILL. Composed (:data:`COMPOSED`), several nodes run
in one process (:mod:`geograsp_bringup.container`), each with the arguments it would have had on
its own command line.
"""

from __future__ import annotations

import collections
import contextlib
import json
import os
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

from geograsp_core.config_paths import config_dir
from geograsp_ros.node_runtime import PARENT_PID_ENV, STACK_DUMP_SIGNAL, STATS_PREFIX
from .discovery import middleware_environment


@dataclass(frozen=True)
class NodeSpec:
    name: str
    module: str  # the module of its class (and of its ros2 run entry point)
    params_file: str | None  # in config/, or None
    node_class: str = ""  # in ``module``: what a container builds
    lockstep: bool = True  # a participant of the lockstep (the simulator runs the barrier)


# The graph, in start order (consumers first, the simulator last so nothing it publishes is
# missed).
GRAPH: tuple[NodeSpec, ...] = (
    NodeSpec("recorder", "geograsp_recorder.recorder_node", None, "RecorderNode"),
    NodeSpec(
        "geograsp_controller",
        "geograsp_controller.controller_node",
        "geograsp_controller.yaml",
        "GeograspControllerNode",
    ),
    NodeSpec("ir_proximity", "ir_proximity.ir_node", "ir_proximity.yaml", "IrProximityNode"),
    NodeSpec(
        "optotrak_bridge",
        "optotrak_bridge.bridge_node",
        "optotrak_bridge.yaml",
        "OptotrakBridgeNode",
    ),
    NodeSpec("sarcos_sim", "sarcos_sim.sim_node", "sarcos_sim.yaml", "SarcosSimNode", False),
)
NODE_NAMES = tuple(spec.name for spec in GRAPH)
PARTICIPANTS = tuple(spec.name for spec in GRAPH if spec.lockstep)  # the barrier waits for them
# Started on request (run.py --live): serves the graph to Foxglove; never holds the simulation
# back.
LIVE_VIEW = NodeSpec("live_view", "geograsp_recorder.live_node", None, "LiveViewNode", False)
# The composed graph's processes (run.py --compose), each a container of nodes in start order: the
# controller with the recorder, and the cell (the sensors and the simulator).
COMPOSED: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("control", ("recorder", "geograsp_controller")),
    ("cell", ("ir_proximity", "optotrak_bridge", "sarcos_sim")),
)


def spec_of(name: str) -> NodeSpec:
    for spec in (*GRAPH, LIVE_VIEW):
        if spec.name == name:
            return spec
    raise KeyError(f"unknown node {name!r}; nodes are {', '.join(NODE_NAMES)}")


def _param_arg(key: str, value) -> str:
    if isinstance(value, bool):
        text = "true" if value else "false"
    elif isinstance(value, (list, tuple)):
        text = "[" + ",".join(str(v) for v in value) + "]"
    else:
        text = str(value)
    return f"{key}:={text}"


@dataclass
class NodeProcess:
    """One process of the graph: one node, or a container of several (:attr:`specs`)."""

    specs: tuple[NodeSpec, ...]
    popen: subprocess.Popen
    log: Callable[[str], None]
    label: str = ""  # a container's name ("cell"); a single node's process is its node's name
    stats_by_node: dict[str, dict] = field(default_factory=dict)  # each node's GEOGRASP_STATS
    tail: collections.deque = field(default_factory=lambda: collections.deque(maxlen=40))
    _reader: threading.Thread | None = None
    _capture: list[str] | None = None  # lines read while :meth:`stacks` waits for a dump

    @property
    def name(self) -> str:
        return self.label or self.specs[0].name

    @property
    def node_names(self) -> tuple[str, ...]:
        return tuple(spec.name for spec in self.specs)

    @property
    def stats(self) -> dict | None:
        """The stats of a single node's process (None before it stopped, or for a container)."""
        return self.stats_by_node.get(self.specs[0].name) if len(self.specs) == 1 else None

    def _read(self) -> None:
        for raw in self.popen.stdout:
            line = raw.rstrip("\n")
            if line.startswith(STATS_PREFIX):
                try:
                    stats = json.loads(line[len(STATS_PREFIX):])
                except json.JSONDecodeError:
                    self.tail.append(line)
                    continue
                node = str(stats.get("node", self.specs[0].name)).rsplit("/", 1)[-1]
                self.stats_by_node[node] = stats
                continue
            self.tail.append(line)
            capture = self._capture
            if capture is not None:
                capture.append(line)
            self.log(f"[{self.name}] {line}")

    def poll(self) -> int | None:
        return self.popen.poll()

    def stacks(self, timeout: float = 3.0, quiet: float = 0.3) -> list[str] | None:
        """Return the Python stacks of the process's threads now, most recent call first.

        The process prints them on :data:`STACK_DUMP_SIGNAL` (faulthandler) and goes on; what it
        prints until ``quiet`` s pass without a line (at most ``timeout`` s) is returned. None:
        the process has ended, or does not catch the signal yet (its interpreter is still starting,
        e.g. importing), which it is then not sent, since it would end the process.
        """
        if self.popen.poll() is not None or not catches_signal(self.popen.pid, STACK_DUMP_SIGNAL):
            return None
        self._capture = captured = []
        try:
            self.popen.send_signal(STACK_DUMP_SIGNAL)
            end = time.monotonic() + timeout
            seen, last_change = 0, time.monotonic()
            while time.monotonic() < end:
                time.sleep(0.05)
                if len(captured) != seen:
                    seen, last_change = len(captured), time.monotonic()
                elif seen and time.monotonic() - last_change >= quiet:
                    break
        except ProcessLookupError:
            return None
        finally:
            self._capture = None
        return list(captured)

    def stop(self, timeout: float = 8.0, frozen: bool = False, starting: bool = False) -> int:
        """SIGINT, then SIGTERM after ``timeout``, then SIGKILL.

        Returns the exit code. ``frozen``: the node stalled (stopped or hung): SIGCONT first, and
        SIGKILL after 2 s. ``starting``: the graph never came up, so the process may still be in
        its interpreter's start-up, where a SIGINT prints a traceback: SIGTERM first (it ends a
        starting interpreter silently, and a running node takes it as SIGINT).
        """
        steps = ((signal.SIGINT, timeout), (signal.SIGTERM, 3.0), (signal.SIGKILL, 3.0))
        if starting:
            steps = ((signal.SIGTERM, timeout), (signal.SIGKILL, 3.0))
        if frozen:
            with contextlib.suppress(ProcessLookupError):
                self.popen.send_signal(signal.SIGCONT)
            steps = ((signal.SIGINT, 2.0), (signal.SIGKILL, 3.0))
        for sig, wait in steps:
            if self.popen.poll() is not None:
                break
            try:
                self.popen.send_signal(sig)
            except ProcessLookupError:
                break
            try:
                self.popen.wait(wait)
            except subprocess.TimeoutExpired:
                self.log(f"[{self.name}] did not stop after {signal.Signals(sig).name}")
        code = self.popen.wait()
        if self._reader is not None:
            self._reader.join(2.0)
        return code


def catches_signal(pid: int, sig: signal.Signals) -> bool:
    """Whether process ``pid`` has a handler for ``sig`` (Linux: ``SigCgt`` of /proc/PID/status).

    False when it has ended or cannot be read.
    """
    try:
        with open(f"/proc/{pid}/status") as status:
            for line in status:
                if line.startswith("SigCgt:"):
                    return bool(int(line.split()[1], 16) >> (int(sig) - 1) & 1)
    except (OSError, ValueError):
        return False
    return False


def stop_in_waves(
    procs: list[NodeProcess],
    first: Callable[[NodeProcess], bool],
    last: Callable[[NodeProcess], bool],
    stop: Callable[[NodeProcess], None],
) -> None:
    """Stop ``procs`` in three waves, each wave's processes together (one thread each).

    The processes for which ``first`` holds, then the others, then those for which ``last`` holds
    (and not ``first``). ``stop(proc)`` stops one process (:meth:`NodeProcess.stop`). Within a
    wave a graph stops in about the time of its slowest node instead of the sum (a node may wait up
    to 0.5 s for its reliable writers' acknowledgements).
    """
    lead = [p for p in procs if first(p)]
    tail = [p for p in procs if last(p) and p not in lead]
    middle = [p for p in procs if p not in lead and p not in tail]
    for wave in (lead, middle, tail):
        threads = [
            threading.Thread(target=stop, args=(proc,), name=f"stop-{proc.name}") for proc in wave
        ]
        for thread in threads:
            thread.start()
        for thread in threads:
            thread.join()


def node_environment(domain_id: int) -> dict[str, str]:
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(domain_id)
    env[PARENT_PID_ENV] = str(
        os.getpid()
    )  # the node exits when this process dies (die_with_parent)
    env["PYTHONUNBUFFERED"] = "1"
    env.setdefault("RCUTILS_CONSOLE_OUTPUT_FORMAT", "[{severity}] {message}")
    env["RCUTILS_COLORIZED_OUTPUT"] = "0"
    env.update(middleware_environment())  # Fast DDS's timings for a graph on one machine
    return env


def node_arguments(spec: NodeSpec, params: dict | None, remaps: tuple[str, ...]) -> list[str]:
    """Return a node's ROS arguments: its params file, then ``params`` (``-p``), ``remaps``."""
    args = ["--ros-args"]
    if spec.params_file:
        args += ["--params-file", str(config_dir() / spec.params_file)]
    for key, value in (params or {}).items():
        args += ["-p", _param_arg(key, value)]
    for remap in remaps:
        args += ["-r", remap]
    return args


def _spawn(
    cmd: list[str],
    specs: tuple[NodeSpec, ...],
    domain_id: int,
    log: Callable[[str], None],
    label: str = "",
) -> NodeProcess:
    popen = subprocess.Popen(
        cmd,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        stdin=subprocess.DEVNULL,
        text=True,
        bufsize=1,
        env=node_environment(domain_id),
        start_new_session=True,
    )
    proc = NodeProcess(specs, popen, log, label)
    proc._reader = threading.Thread(target=proc._read, name=f"log-{proc.name}", daemon=True)
    proc._reader.start()
    return proc


def start_node(
    spec: NodeSpec,
    domain_id: int,
    params: dict | None = None,
    log: Callable[[str], None] = print,
    python: str = sys.executable,
    remaps: tuple[str, ...] = (),
) -> NodeProcess:
    """Start one node process.

    ``params`` are passed as ``-p key:=value`` after its params file, ``remaps`` as ``-r FROM:=TO``
    (``__ns:=/cell1`` puts the node in a namespace). The node ends when this process dies; call
    from a thread that lives as long as the node (the kernel's parent-death signal follows the
    thread that started it).
    """
    cmd = [python, "-m", "geograsp_bringup.container", _container_entry(spec, params, remaps)]
    return _spawn(cmd, (spec,), domain_id, log)


def _container_entry(spec: NodeSpec, params: dict | None, remaps: tuple[str, ...]) -> str:
    """Return the NODE_JSON of one node for :mod:`geograsp_bringup.container`."""
    return json.dumps(
        {
            "name": spec.name,
            "factory": f"{spec.module}:{spec.node_class}",
            "arguments": node_arguments(spec, params, remaps),
        }
    )


def start_container(
    label: str,
    specs: tuple[NodeSpec, ...],
    domain_id: int,
    params: dict[str, dict],
    log: Callable[[str], None] = print,
    python: str = sys.executable,
    remaps: tuple[str, ...] = (),
) -> NodeProcess:
    """Start several nodes in one process (:mod:`geograsp_bringup.container`), built in order.

    Each gets the arguments :func:`start_node` would give it (``params[name]``, ``remaps``). Its
    output is prefixed with ``label``; the process ends when this one dies, as a node does.
    """
    nodes = [_container_entry(spec, params.get(spec.name), remaps) for spec in specs]
    cmd = [python, "-m", "geograsp_bringup.container", *nodes]
    return _spawn(cmd, tuple(specs), domain_id, log, label)


def wait_for(predicate: Callable[[], bool], timeout: float, interval: float = 0.05) -> bool:
    """Poll ``predicate`` until it is true or ``timeout`` s pass.

    Returns its last value.
    """
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(interval)
    return predicate()


def repo_root() -> Path:
    return config_dir().parent


@dataclass
class RunResult:
    """What one ``run.py`` run gave: its exit status, its whole output and its wall time (s)."""

    returncode: int
    output: str
    wall_time: float


# s a test's run.py may take to connect its graph: a test judges what the graph does, not how fast
# a machine loaded by other tests starts its processes (pytest's timeout, 300 s, still bounds it)
HARNESS_CONNECT_TIMEOUT = 240.0


def harness_runner_arguments(args: list[str]) -> list[str]:
    """Return ``args`` for a test's run.py, with ``--connect-timeout`` unless they give one."""
    if any(a == "--connect-timeout" or a.startswith("--connect-timeout=") for a in args):
        return list(args)
    return [*args, "--connect-timeout", f"{HARNESS_CONNECT_TIMEOUT:g}"]


def run_runner(args: list[str], timeout: float = 180.0, root: Path | None = None) -> RunResult:
    """Run ``run.py ARGS`` with this interpreter; returns its exit code and combined output.

    The run gets :data:`HARNESS_CONNECT_TIMEOUT` to connect unless ``args`` give a
    ``--connect-timeout``.
    """
    root = root or repo_root()
    start = time.monotonic()
    proc = subprocess.run(
        [sys.executable, str(root / "run.py"), *harness_runner_arguments(args)],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        timeout=timeout,
        stdin=subprocess.DEVNULL,
    )
    return RunResult(proc.returncode, proc.stdout, time.monotonic() - start)
