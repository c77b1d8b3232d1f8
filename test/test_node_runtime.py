"""How a node's process stops: at once on SIGINT, its exit handlers run, nothing left behind."""

from __future__ import annotations

import os
import select
import signal
import struct
import subprocess
import sys
import textwrap
import time

import pytest

from geograsp_bringup.launch import node_environment
from geograsp_ros.node_runtime import PARENT_PID_ENV
from geograsp_ros.shm_ports import SHM_DIR, held_paths

pytestmark = pytest.mark.graph

QUIET_NODE = textwrap.dedent(
    """
    import atexit, sys
    from pathlib import Path
    from rclpy.node import Node
    from geograsp_ros.node_runtime import end_process, run_node

    marker = Path(sys.argv[1])
    atexit.register(lambda: marker.write_text("exit handlers ran"))


    class QuietNode(Node):
        # no subscription and a timer a minute apart: only the signal wakes its executor sooner
        def __init__(self):
            super().__init__("quiet_node")
            self.create_timer(60.0, lambda: None)
            print("up", flush=True)


    end_process(run_node(QuietNode))
    """
)


def test_a_quiet_node_stops_on_sigint_with_exit_0_and_runs_its_exit_handlers(domain, tmp_path):
    """A quiet node stops on SIGINT with exit 0 and runs its exit handlers.

    Pass: a node whose executor waits for a timer a minute away exits 0 within 30 s of SIGINT, and
    the exit handlers it registered have run (end_process skips only the interpreter's teardown).
    Without the signal's wake the executor would sleep until its timer, past the deadline.
    """
    proc = _start_quiet_node(domain, tmp_path)
    _, output = _until_up_then_sigint(proc)
    assert proc.returncode == 0, output
    assert (tmp_path / "marker").read_text() == "exit handlers ran"


def _start_quiet_node(domain, tmp_path) -> subprocess.Popen:
    script = tmp_path / "quiet.py"
    script.write_text(QUIET_NODE)
    env = node_environment(domain)
    env.pop(PARENT_PID_ENV, None)  # started by the test, not by a launcher
    return subprocess.Popen(
        [sys.executable, str(script), str(tmp_path / "marker")],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        env=env,
    )


def _until_up_then_sigint(proc: subprocess.Popen, up_timeout: float = 60.0):
    """Wait for the node's "up", send it SIGINT; return (its lines up to "up", its later output).

    A node still running 30 s after the SIGINT, or after a failed wait, is killed.
    """
    try:
        lines = _lines_until_up(proc, up_timeout)
        assert lines and lines[-1] == "up", "\n".join(lines) or f"(no output in {up_timeout} s)"
        os.kill(proc.pid, signal.SIGINT)
        output, _ = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    return lines, output


def _lines_until_up(proc: subprocess.Popen, timeout: float) -> list[str]:
    """Return the node's output lines up to its "up", or all of ``timeout`` s (wall) of them."""
    lines: list[str] = []
    end = time.monotonic() + timeout
    while time.monotonic() < end and (not lines or lines[-1] != "up"):
        ready, _, _ = select.select([proc.stdout], [], [], max(0.0, end - time.monotonic()))
        if not ready:
            break
        line = proc.stdout.readline()
        if not line:
            break
        lines.append(line.strip())
    return lines


@pytest.mark.skipif(not SHM_DIR.is_dir(), reason="no POSIX shared-memory folder")
def test_a_node_comes_up_past_the_half_made_shared_memory_ports_a_killed_process_left(
    domain, tmp_path
):
    """A node comes up although a killed process left its domain's shared-memory ports half-made.

    Pass: with an unbuilt Fast DDS port segment (state word 0, an hour old, held by nobody) at
    every user-traffic port of the first eight participants of the node's domain, the node says
    "up" within 60 s, names the segments it removed, and stops on SIGINT with exit 0. Without the
    removal its participant's creation waits on the first such segment forever (checked: no "up"
    in 60 s).
    """
    base = 7400 + 250 * domain + 11  # RTPS user unicast port of participant 0 (gain 2 per index)
    ports = [SHM_DIR / f"fastrtps_port{base + 2 * index}" for index in range(8)]
    live = held_paths({str(path) for path in ports})
    planted = [path for path in ports if str(path) not in live]  # never touch a live port
    then = time.time() - 3600.0
    for path in planted:  # the domain is the test's: a file there is a leftover nobody holds
        path.write_bytes(struct.pack("<I", 0) + bytes(52400 - 4))
        os.utime(path, (then, then))
    try:
        proc = _start_quiet_node(domain, tmp_path)
        lines, output = _until_up_then_sigint(proc)
    finally:
        for path in planted:
            if path.exists() and path.read_bytes()[:4] == bytes(4):
                path.unlink()  # still unbuilt: the test's own
    assert proc.returncode == 0, output
    removal = " ".join(line for line in lines if "half-made" in line)
    assert all(path.name in removal for path in planted), "\n".join(lines)


STUCK_NODE = textwrap.dedent(
    """
    import time
    from geograsp_ros.node_runtime import end_process, run_node


    def build_a_node_that_never_finishes():
        print("building", flush=True)
        time.sleep(120)


    end_process(run_node(build_a_node_that_never_finishes))
    """
)


def test_a_node_that_is_not_up_tells_what_it_is_doing_and_goes_on(domain, tmp_path):
    """A node process that is not up tells its threads' stacks on request, and goes on.

    Pass: of a node process stuck building its node, ``NodeProcess.stacks`` returns its threads'
    Python stacks within 3 s, naming the function it is stuck in, and the process is still alive
    afterwards; a process that does not catch the dump signal (an interpreter still starting) is
    not sent it (None) and lives on too.
    """
    from geograsp_bringup.launch import NodeSpec, _spawn

    script = tmp_path / "stuck.py"
    script.write_text(STUCK_NODE)
    spec = NodeSpec("stuck_node", "stuck", None)
    lines: list[str] = []
    stuck = _spawn([sys.executable, str(script)], (spec,), domain, lines.append)
    starting = _spawn(
        [sys.executable, "-c", "import time; print('up', flush=True); time.sleep(120)"],
        (spec,),
        domain,
        lines.append,
    )
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and not (
            "building" in stuck.tail and "up" in starting.tail
        ):
            time.sleep(0.05)
        assert "building" in stuck.tail and "up" in starting.tail, "\n".join(lines)
        stacks = stuck.stacks()
        assert stacks is not None, "\n".join(lines)
        assert any("build_a_node_that_never_finishes" in line for line in stacks), "\n".join(
            stacks
        )
        assert any("most recent call first" in line for line in stacks), "\n".join(stacks)
        assert starting.stacks() is None
        time.sleep(0.5)
        assert stuck.poll() is None and starting.poll() is None, "\n".join(lines)
    finally:
        for proc in (stuck, starting):
            proc.stop(timeout=2.0, starting=True)
