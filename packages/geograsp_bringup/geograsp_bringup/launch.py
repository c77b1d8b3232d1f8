"""Start and stop geograsp nodes as processes (the runner's and the test harness's launch layer).

ros2launch is not available from the pip wheels; this is the part of it the project needs: each
node runs as ``python -m <module> --ros-args --params-file config/<node>.yaml -p ...`` on a given
ROS_DOMAIN_ID, its output is prefixed with its name, its ``GEOGRASP_STATS`` line is parsed, and it
is stopped with SIGINT, then SIGTERM, then SIGKILL.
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
from geograsp_ros.node_runtime import PARENT_PID_ENV, STATS_PREFIX


@dataclass(frozen=True)
class NodeSpec:
    name: str
    module: str
    params_file: str | None  # in config/, or None


# The graph, in start order (consumers first, the simulator last so nothing it publishes is
# missed).
GRAPH: tuple[NodeSpec, ...] = (
    NodeSpec("recorder", "geograsp_recorder.recorder_node", None),
    NodeSpec(
        "geograsp_controller", "geograsp_controller.controller_node", "geograsp_controller.yaml"
    ),
    NodeSpec("ir_proximity", "ir_proximity.ir_node", "ir_proximity.yaml"),
    NodeSpec("optotrak_bridge", "optotrak_bridge.bridge_node", "optotrak_bridge.yaml"),
    NodeSpec("sarcos_sim", "sarcos_sim.sim_node", "sarcos_sim.yaml"),
)
NODE_NAMES = tuple(spec.name for spec in GRAPH)
# Started on request (run.py --live): serves the graph to Foxglove; never holds the simulation
# back.
LIVE_VIEW = NodeSpec("live_view", "geograsp_recorder.live_node", None)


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
    spec: NodeSpec
    popen: subprocess.Popen
    log: Callable[[str], None]
    stats: dict | None = None
    tail: collections.deque = field(default_factory=lambda: collections.deque(maxlen=40))
    _reader: threading.Thread | None = None

    @property
    def name(self) -> str:
        return self.spec.name

    def _read(self) -> None:
        for raw in self.popen.stdout:
            line = raw.rstrip("\n")
            if line.startswith(STATS_PREFIX):
                try:
                    self.stats = json.loads(line[len(STATS_PREFIX):])
                except json.JSONDecodeError:
                    self.tail.append(line)
                continue
            self.tail.append(line)
            self.log(f"[{self.name}] {line}")

    def poll(self) -> int | None:
        return self.popen.poll()

    def stop(self, timeout: float = 8.0, frozen: bool = False) -> int:
        """SIGINT, then SIGTERM after ``timeout``, then SIGKILL.

        Returns the exit code. ``frozen``: the node stalled (stopped or hung): SIGCONT first, and
        SIGKILL after 2 s.
        """
        steps = ((signal.SIGINT, timeout), (signal.SIGTERM, 3.0), (signal.SIGKILL, 3.0))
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


def node_environment(domain_id: int) -> dict[str, str]:
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(domain_id)
    env[PARENT_PID_ENV] = str(
        os.getpid()
    )  # the node exits when this process dies (die_with_parent)
    env["PYTHONUNBUFFERED"] = "1"
    env.setdefault("RCUTILS_CONSOLE_OUTPUT_FORMAT", "[{severity}] {message}")
    env["RCUTILS_COLORIZED_OUTPUT"] = "0"
    return env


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
    cmd = [python, "-m", spec.module, "--ros-args"]
    if spec.params_file:
        cmd += ["--params-file", str(config_dir() / spec.params_file)]
    for key, value in (params or {}).items():
        cmd += ["-p", _param_arg(key, value)]
    for remap in remaps:
        cmd += ["-r", remap]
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
    proc = NodeProcess(spec, popen, log)
    proc._reader = threading.Thread(target=proc._read, name=f"log-{spec.name}", daemon=True)
    proc._reader.start()
    return proc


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


def run_runner(args: list[str], timeout: float = 180.0, root: Path | None = None) -> RunResult:
    """Run ``run.py ARGS`` with this interpreter; returns its exit code and combined output."""
    root = root or repo_root()
    start = time.monotonic()
    proc = subprocess.run(
        [sys.executable, str(root / "run.py"), *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        timeout=timeout,
        stdin=subprocess.DEVNULL,
    )
    return RunResult(proc.returncode, proc.stdout, time.monotonic() - start)
