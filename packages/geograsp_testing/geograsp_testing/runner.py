"""``run.py`` as a process a test drives: start it, read its output, find and signal its nodes.

:func:`geograsp_bringup.launch.run_runner` runs ``run.py`` to its end; :class:`RunPy` is for the
tests that act while it runs (kill a node, freeze one, stop the run):

.. code-block:: python

    run = RunPy(["--duration", "30", "--no-compose"])
    run.read_until_connected()
    os.kill(run.pid_of("optotrak_bridge"), signal.SIGKILL)
    output = run.finish(timeout=60)

Every wait has a deadline. The process is killed if the test leaves it running (:meth:`close`,
or use it as a context manager).
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from typing import Callable

from geograsp_bringup.launch import HARNESS_CONNECT_TIMEOUT, harness_runner_arguments, repo_root


class RunPy:
    """One ``run.py`` process with its combined output read line by line."""

    def __init__(self, args: list[str]) -> None:
        """Start ``run.py ARGS``, with the harness's ``--connect-timeout`` unless ARGS have one."""
        self.proc = subprocess.Popen(
            [sys.executable, str(repo_root() / "run.py"), *harness_runner_arguments(args)],
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
        )
        self.lines: list[str] = []

    @property
    def pid(self) -> int:
        return self.proc.pid

    def read_until(self, predicate: Callable[[str], bool], timeout: float = 120.0) -> list[str]:
        """Read lines up to and including the first for which ``predicate`` holds, or the end."""
        deadline = time.monotonic() + timeout
        read: list[str] = []
        while time.monotonic() < deadline:
            line = self.proc.stdout.readline()
            if not line:
                break
            read.append(line)
            if predicate(line):
                break
        self.lines += read
        return read

    def read_until_connected(self, timeout: float = HARNESS_CONNECT_TIMEOUT + 30.0) -> list[str]:
        """Read up to and including "graph connected".

        Raises AssertionError with run.py's output so far when the run ends or ``timeout`` passes
        first: a test that acts on a connected graph then fails saying why it never was. The
        default outlasts the connect wait the harness gives run.py, so run.py says what is missing.
        """
        read = self.read_until(lambda line: "graph connected" in line, timeout)
        if not self.connected:
            raise AssertionError(
                f"run.py's graph did not connect within {timeout} s:\n"
                + "".join(self.lines)[-4000:]
            )
        return read

    @property
    def connected(self) -> bool:
        return any("graph connected" in line for line in self.lines)

    def started(self) -> dict[str, int]:
        """Return each process run.py said it started, by name ("started NAME (pid N...")."""
        out = {}
        for line in self.lines:
            if "] started " in line and " (pid " in line:
                name = line.split("] started ", 1)[1].split(" (pid ")[0]
                out[name] = int(line.split(" (pid ")[1].split(")")[0].split(":")[0])
        return out

    def pid_of(self, name: str) -> int:
        """Return the pid of the process run.py started as ``name`` (a node, or a container)."""
        started = self.started()
        if name not in started:
            raise AssertionError(f"run.py started no {name}: {''.join(self.lines)[-2000:]}")
        return started[name]

    def finish(self, timeout: float = 120.0) -> str:
        """Wait for run.py to end; return its whole output."""
        rest, _ = self.proc.communicate(timeout=timeout)
        return "".join(self.lines) + rest

    @property
    def returncode(self) -> int | None:
        return self.proc.returncode

    def close(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(10)

    def __enter__(self) -> "RunPy":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def alive(pid: int) -> bool:
    """Return whether process ``pid`` exists and is not a zombie."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    with open(f"/proc/{pid}/stat") as f:  # a zombie waiting for its (dead) parent's reaper is gone
        return f.read().split(") ")[1].split()[0] != "Z"


def children(parent_pid: int) -> list[str]:
    """Return the ``ps`` lines of the processes whose parent is ``parent_pid``."""
    out = subprocess.run(
        ["ps", "-eo", "ppid,pid,args"], capture_output=True, text=True
    ).stdout.splitlines()
    return [line for line in out if line.split()[0] == str(parent_pid)]


def free_port() -> int:
    """Return a TCP port free on this host now."""
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]
