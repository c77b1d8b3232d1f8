"""How a node's process stops: at once on SIGINT, its exit handlers run, nothing left behind."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap

import pytest

from geograsp_bringup.launch import node_environment
from geograsp_ros.node_runtime import PARENT_PID_ENV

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
    script = tmp_path / "quiet.py"
    script.write_text(QUIET_NODE)
    marker = tmp_path / "marker"
    env = node_environment(domain)
    env.pop(PARENT_PID_ENV, None)  # started by the test, not by a launcher
    proc = subprocess.Popen(
        [sys.executable, str(script), str(marker)],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        env=env,
    )
    try:
        assert proc.stdout.readline().strip() == "up", proc.stdout.read()
        os.kill(proc.pid, signal.SIGINT)
        output, _ = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0, output
    assert marker.read_text() == "exit handlers ran"
