"""Integration-test harness over topics (launch_testing is not available as pip wheels).

- :class:`IsolatedDomain`: leases a ROS_DOMAIN_ID no other geograsp run or test uses.
- :class:`TopicProbe`: an rclpy node in the test process, on that domain, with its own context;
  :meth:`TopicProbe.collect` waits for messages with a deadline (never a bare sleep).
- :class:`NodeGraph`: starts chosen nodes as processes on the domain; :meth:`NodeGraph.stop` stops them
  and returns their exit codes; nothing is left running.
- :func:`run_runner`: runs ``run.py`` as a subprocess with a timeout.

``test/conftest.py`` wraps these as pytest fixtures (``domain``, ``probe``, ``graph``).
"""
from __future__ import annotations

import subprocess
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node

from .launch import NodeProcess, repo_root, spec_of, start_node, wait_for
from .ros_domain import DomainLease, lease_free_domain


class DeadlineExceeded(AssertionError):
    """A wait in a test did not complete before its deadline."""


class IsolatedDomain:
    def __init__(self) -> None:
        self.lease: DomainLease = lease_free_domain()
        self.domain_id = self.lease.domain_id

    def release(self) -> None:
        self.lease.release()


class TopicProbe:
    """Subscribe, publish and wait on topics from the test process."""

    def __init__(self, domain_id: int, name: str = "test_probe") -> None:
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain_id, signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
        self.node = Node(name, context=self.context)
        self._executor = SingleThreadedExecutor(context=self.context)
        self._executor.add_node(self.node)
        self._lock = threading.Lock()
        self._messages: dict[str, list] = {}
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        while not self._stop.is_set() and self.context.ok():
            self._executor.spin_once(timeout_sec=0.05)

    def subscribe(self, msg_type, topic: str, qos) -> None:
        """Start keeping every message on ``topic`` (call before the publisher starts to miss nothing)."""
        with self._lock:
            self._messages.setdefault(topic, [])

        def keep(msg) -> None:
            with self._lock:
                self._messages[topic].append(msg)

        self.node.create_subscription(msg_type, topic, keep, qos)

    def messages(self, topic: str) -> list:
        with self._lock:
            return list(self._messages.get(topic, []))

    def collect(self, topic: str, count: int, timeout: float, where: Callable[[Any], bool] | None = None) -> list:
        """Wait until ``count`` messages (matching ``where``) arrived on ``topic``; raise DeadlineExceeded."""
        def matching() -> list:
            msgs = self.messages(topic)
            return [m for m in msgs if where(m)] if where else msgs

        if not wait_for(lambda: len(matching()) >= count, timeout):
            raise DeadlineExceeded(f"{topic}: {len(matching())} of {count} messages within {timeout} s")
        return matching()

    def publisher(self, msg_type, topic: str, qos):
        return self.node.create_publisher(msg_type, topic, qos)

    def wait_for_subscribers(self, topic: str, count: int, timeout: float) -> None:
        if not wait_for(lambda: self.node.count_subscribers(topic) >= count, timeout):
            raise DeadlineExceeded(f"{topic}: {self.node.count_subscribers(topic)} of {count} subscribers "
                                   f"within {timeout} s")

    def close(self) -> None:
        self._stop.set()
        self._thread.join(2.0)
        self.node.destroy_node()
        self.context.try_shutdown()


class NodeGraph:
    """Node processes started by a test on its domain."""

    def __init__(self, domain_id: int, log: Callable[[str], None] | None = None) -> None:
        self.domain_id = domain_id
        self.procs: list[NodeProcess] = []
        self.output: list[str] = []
        self._log = log or self.output.append

    def start(self, name: str, **params) -> NodeProcess:
        proc = start_node(spec_of(name), self.domain_id, params, log=self._log, python=sys.executable)
        self.procs.append(proc)
        return proc

    def stop(self) -> dict[str, int]:
        """Stop every node (SIGINT first); returns {node: exit code}."""
        return {proc.name: proc.stop() for proc in reversed(self.procs)}

    def alive(self) -> list[str]:
        return [p.name for p in self.procs if p.poll() is None]


@dataclass
class RunResult:
    returncode: int
    output: str
    wall_time: float


def run_runner(args: list[str], timeout: float = 180.0, root: Path | None = None) -> RunResult:
    """Run ``run.py ARGS`` with this interpreter; returns its exit code and combined output."""
    root = root or repo_root()
    start = time.monotonic()
    proc = subprocess.run([sys.executable, str(root / "run.py"), *args], stdout=subprocess.PIPE,
                          stderr=subprocess.STDOUT, text=True, timeout=timeout, stdin=subprocess.DEVNULL)
    return RunResult(proc.returncode, proc.stdout, time.monotonic() - start)
