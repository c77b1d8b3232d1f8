"""What every geograsp node shares.

Counting what it sends and receives, reporting achieved rates and CPU when it stops, and the Jazzy
``main()`` shape.

At shutdown each node prints one line ``GEOGRASP_STATS {json}`` on stdout:
``{"node", "wall_s", "cpu_s", "cpu_percent", "published": {topic: n}, "received": {topic: n},
"rates_hz": {topic: n / wall_s}}``; run.py collects these lines into its report.
"""

from __future__ import annotations

import abc
import atexit
import contextlib
import ctypes
import faulthandler
import functools
import json
import os
import signal
import sys
import threading
import time
from collections import Counter
from pathlib import Path
from typing import Callable, NoReturn

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from geograsp_core.errors import GeograspError

from .shm_ports import clear_unbuilt_ports

STATS_PREFIX = "GEOGRASP_STATS "
PARENT_PID_ENV = (  # set by the launcher: the node exits when that process dies
    "GEOGRASP_PARENT_PID"
)
_PR_SET_PDEATHSIG = 1
PARENT_EXIT_GRACE = 1.5  # s a node orphaned by its runner has to stop cleanly before it is ended
SIGNAL_CHECK_PERIOD = 0.05  # s: the executor's longest wait, so the longest a SIGINT waits
# a node process prints every thread's Python stack on this signal (faulthandler), and goes on: how
# a launcher asks a node that is not up what it is doing
STACK_DUMP_SIGNAL = signal.SIGUSR1
PROFILE_ENV = (  # set: each node's work loop is profiled (cProfile) into this folder
    "GEOGRASP_PROFILE_DIR"
)


class NodeFinished(Exception):
    """Raised from a callback when the node has finished its work (e.g. its duration elapsed).

    Exit code 0.
    """


class TrafficStats:
    """Message counters and CPU accounting for one node."""

    def __init__(self, node_name: str) -> None:
        self.node_name = node_name
        self.published: Counter[str] = Counter()
        self.received: Counter[str] = Counter()
        self.extra: dict = {}
        self.phase_cpu: Counter[str] = (
            Counter()
        )  # s of thread CPU time per named part of the work loop
        self._wall0 = time.monotonic()
        self._cpu0 = time.process_time()

    @contextlib.contextmanager
    def phase(self, name: str):
        """Count the CPU time of the enclosed code (this thread's) under ``name``.

        About 1 us per use.
        """
        start = time.thread_time()
        try:
            yield
        finally:
            self.phase_cpu[name] += time.thread_time() - start

    def wall_elapsed(self) -> float:
        return max(time.monotonic() - self._wall0, 1e-9)

    def report(self) -> dict:
        wall = self.wall_elapsed()
        cpu = time.process_time() - self._cpu0
        rates = {
            t: round(n / wall, 2) for t, n in sorted((self.published + self.received).items())
        }
        return {
            "node": self.node_name,
            "wall_s": round(wall, 3),
            "cpu_s": round(cpu, 3),
            "cpu_percent": round(100.0 * cpu / wall, 1),
            "published": dict(sorted(self.published.items())),
            "received": dict(sorted(self.received.items())),
            "rates_hz": rates,
            "cpu_by_phase_s": {k: round(v, 4) for k, v in self.phase_cpu.most_common()},
            **self.extra,
        }

    def print_report(self) -> None:
        print(STATS_PREFIX + json.dumps(self.report()), flush=True)


def timed(phase: str):
    """Return a method decorator that counts the method's CPU time under ``phase``.

    Counted in its object's ``stats`` (:meth:`TrafficStats.phase`), for the node's report and
    ``bench/graph_budget.py``.
    """

    def wrap(method):
        @functools.wraps(method)
        def timed_method(self, *args, **kwargs):
            stats = self.stats
            start = time.thread_time()
            try:
                return method(self, *args, **kwargs)
            finally:
                stats.phase_cpu[phase] += time.thread_time() - start

        return timed_method

    return wrap


def _wait_for_acks(node: Node, timeout: float = 0.5) -> None:
    """Give reliable subscribers the node's last messages before the process exits.

    A reliable writer that exits cannot resend, so the last few messages of a stopping node could
    otherwise be lost.
    """
    from rclpy.duration import Duration

    deadline = time.monotonic() + timeout
    for publisher in list(node.publishers):
        remaining = deadline - time.monotonic()
        if remaining <= 0:
            break
        try:
            publisher.wait_for_all_acked(Duration(nanoseconds=int(remaining * 1e9)))
        except (RuntimeError, ValueError):
            continue  # middleware without acknowledgements, or best-effort publisher


def _raise_keyboard_interrupt(_signum, _frame) -> None:
    raise KeyboardInterrupt


def die_with_parent() -> None:
    """End this process when the process that launched it dies.

    The launcher is named by ``GEOGRASP_PARENT_PID``. No node outlives its runner, even one killed
    with SIGKILL (as a CI timeout does).

    Two guards: the kernel's parent-death signal (``prctl(PR_SET_PDEATHSIG, SIGTERM)``: SIGTERM as
    soon as the parent goes, which the node takes as a clean stop), and a watch thread that checks
    the parent every 0.2 s and, once it is gone, ends the process after ``PARENT_EXIT_GRACE`` s
    even if the clean stop hangs. The launcher must start the node from a thread that lives as long
    as the node (the kernel signals the death of the forking thread). No-op when the variable is
    unset (a node started by hand or by colcon).
    """
    text = os.environ.get(PARENT_PID_ENV)
    if not text:
        return
    try:
        parent = int(text)
    except ValueError:
        return
    with contextlib.suppress(OSError, AttributeError):
        ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, int(signal.SIGTERM), 0, 0, 0)
    if os.getppid() != parent:  # the parent died before the signal was armed
        os._exit(3)

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(0.2)
        with contextlib.suppress(OSError):
            os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(PARENT_EXIT_GRACE)
        os._exit(3)

    threading.Thread(target=watch, name="parent-watch", daemon=True).start()


@contextlib.contextmanager
def profiled(name: str):
    """Profile the enclosed code of this thread with cProfile when asked.

    Asked by setting ``GEOGRASP_PROFILE_DIR``: the profile goes to
    ``$GEOGRASP_PROFILE_DIR/<name>-<pid>.prof`` (a no-op without it), where a node's time goes,
    thread by thread.
    """
    folder = os.environ.get(PROFILE_ENV)
    if not folder:
        yield
        return
    import cProfile

    profiler = cProfile.Profile()
    profiler.enable()
    try:
        yield
    finally:
        profiler.disable()
        Path(folder).mkdir(parents=True, exist_ok=True)
        profiler.dump_stats(str(Path(folder) / f"{name}-{os.getpid()}.prof"))


def run_node(make_node: Callable[[], Node], args=None) -> int:
    """Init rclpy, build the node, spin until SIGINT/SIGTERM, print its stats.

    Returns the exit code. One node in its process: :func:`run_nodes` with one maker.
    """
    return run_nodes([make_node], args)


def run_nodes(makers: list[Callable[[], Node]], args=None) -> int:
    """Init rclpy, build the nodes in order, spin them until SIGINT/SIGTERM, print their stats.

    Returns the exit code. Several nodes share the process (ROS 2 composition: each is still its
    own node, with its name, parameters, topics and lockstep registration), one executor and one
    context; each node's work loop keeps its own thread.

    Every thread's Python stack is printed on :data:`STACK_DUMP_SIGNAL` (the process goes on).
    rclpy's own signal handlers are not installed: they shut the context down while a node's loop
    thread may still publish. Instead SIGINT and SIGTERM raise KeyboardInterrupt in the spinning
    thread (within :data:`SIGNAL_CHECK_PERIOD`), the nodes stop their loops, then rclpy shuts
    down. A node that finishes its work (:class:`NodeFinished`, the simulator at the end of its
    duration) ends the process with exit code 0. Start-up errors (bad parameters or config) are
    reported in one line and give exit code 2. At the end the nodes stop and are destroyed one by
    one in reverse order (a recorder built first records what the others said on their way out),
    and each prints its stats. A process started by a geograsp launcher exits when the launcher
    dies (:func:`die_with_parent`).
    """
    from rclpy.executors import SingleThreadedExecutor

    faulthandler.enable()  # a crash in native code prints every thread's Python stack
    faulthandler.register(STACK_DUMP_SIGNAL, all_threads=True)  # and so does this signal
    die_with_parent()
    clear_unbuilt_ports(lambda line: print(f"[startup] {line}", file=sys.stderr, flush=True))
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    signal.signal(signal.SIGINT, _raise_keyboard_interrupt)
    signal.signal(signal.SIGTERM, _raise_keyboard_interrupt)
    nodes: list[Node] = []
    code = 0
    try:
        for make in makers:
            nodes.append(make())
        name = "_".join(node.get_name() for node in nodes)
        executor = SingleThreadedExecutor()
        for node in nodes:
            executor.add_node(node)
        with profiled(f"{name}_executor"):
            # bounded waits: the main thread runs Python (so a signal's handler) at least every
            # SIGNAL_CHECK_PERIOD; an unbounded one slept until the next timer, up to seconds
            while executor.context.ok():
                executor.spin_once(timeout_sec=SIGNAL_CHECK_PERIOD)
    except (KeyboardInterrupt, ExternalShutdownException, NodeFinished):
        pass
    except GeograspError as exc:  # bad parameters, configuration or scenario: its message names it
        print(f"[startup error] {exc}", file=sys.stderr, flush=True)
        code = 2
    finally:
        for node in reversed(nodes):  # the others' loops still run: a recorder still records
            loop = getattr(node, "loop", None)
            if isinstance(loop, _LoopThread):
                loop.stop()  # no more publishing
            _wait_for_acks(node)
            node.destroy_node()  # may add to its stats (e.g. the recorder's file)
            stats = getattr(node, "stats", None)
            if isinstance(stats, TrafficStats):
                stats.print_report()
        rclpy.try_shutdown()
    return code


def end_process(code: int) -> NoReturn:
    """End a node's process with exit code ``code`` once :func:`run_nodes` has returned.

    The exit handlers run (temporary folders are removed) and the output is flushed, but the
    interpreter is not torn down: collecting a node's heap (numba, SciPy, PyBullet) took 0.6-0.8 s
    per process, which every stop of a graph waited for. Use it as ``end_process(main())``
    under ``if __name__ == "__main__"``, never in a process that goes on.
    """
    atexit._run_exitfuncs()
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(Exception):
            stream.flush()
    os._exit(code)


def load_kernels(*modules) -> None:
    """Load the compiled kernels of ``modules`` (each a ``*_kernels`` module) before they are due.

    numba loads a kernel's cached machine code on its first call, 0.1-1 s a module here; a node
    that did that at its first lockstep step held the whole graph up that long (on a loaded
    machine past the runner's stall timeout). Called while the node starts, before it registers.
    """
    for module in modules:
        module.warm_up()


def inputs_node_name(node_name: str) -> str:
    """Return the name of the node holding ``node_name``'s subscriptions (:class:`PolledInputs`).

    Graph tools find a node's subscriptions there.
    """
    return node_name + "_inputs"


class PolledInputs:
    """Subscriptions read by a node's own loop instead of the executor (the lean receive path).

    The subscriptions live on a helper node that no executor spins. :meth:`wait` blocks on an rcl
    wait set until one of them has messages and notes which; :meth:`poll` notes it without
    blocking; :meth:`drain` then takes every queued message of a topic it noted (and returns [] for
    the others without a call into the middleware: most loops wake for one topic of several). A
    message that arrives after a drain stays queued and is noted by the next wait or poll, so none
    is lost. Fits loops that run at a fixed rate anyway (thesis Fig 3.9: each cycle reads the
    sensors, then computes).
    """

    def __init__(self, owner: Node, stats: TrafficStats) -> None:
        self._node = Node(
            inputs_node_name(owner.get_name()),
            namespace=owner.get_namespace(),
            context=owner.context,
            enable_rosout=False,
            start_parameter_services=False,
            **getattr(owner, "node_arguments", {}),
        )
        self._stats = stats
        self._subs = {}
        self._ready: set[str] = (
            set()
        )  # keys a wait or poll saw with messages (or not looked at yet)
        self._guard = _rclpy.GuardCondition(owner.context.handle)
        # one rcl wait set per tuple of keys waited on (a lockstep cycle waits on its missing
        # input, then polls them all: building a wait set each time cost a cycle ~0.1 ms)
        self._waitsets: dict[tuple[str, ...], object] = {}

    def add(
        self, msg_type, topic: str, qos, raw: bool = False, events=None, key: str | None = None
    ) -> str:
        """Subscribe ``topic`` (relative names resolve in the owner's namespace).

        ``events``: rclpy SubscriptionEventCallbacks (liveliness, deadline, ...), delivered by
        :meth:`poll_events`. Returns the key to :meth:`drain` it by: ``key``, by default ``topic``
        as given.
        """
        key = key or topic
        self._subs[key] = self._node.create_subscription(
            msg_type, topic, lambda _msg: None, qos, raw=raw, event_callbacks=events
        )
        self._ready.add(key)
        self._waitsets.clear()
        return key

    def resolved(self, key: str) -> str:
        """Return the resolved name of a polled topic (after namespace and remapping)."""
        return self._subs[key].topic_name

    def wait(self, timeout: float, keys=None) -> set[str]:
        """Block until a message is queued, :meth:`wake` is called, or ``timeout`` s pass.

        Block until a message is queued on one of the subscriptions (of ``keys``, by default all),
        :meth:`wake` is called, or ``timeout`` s pass (an rcl wait set: no executor, no callback).
        Returns the keys with messages; the caller then drains them.
        """
        keys = tuple(self._subs) if keys is None else tuple(keys)
        ws = self._waitsets.get(keys)
        if ws is None:
            ws = _rclpy.WaitSet(len(keys), 1, 0, 0, 0, 0, self._node.context.handle)
            self._waitsets[keys] = ws
        subs = [self._subs[k] for k in keys]
        with contextlib.ExitStack() as stack:
            for sub in subs:
                stack.enter_context(sub.handle)
            stack.enter_context(self._guard)
            ws.clear_entities()
            for sub in subs:
                ws.add_subscription(sub.handle)
            ws.add_guard_condition(self._guard)
            ws.wait(max(0, int(timeout * 1e9)))
            ready_pointers = set(ws.get_ready_entities("subscription"))
            ready = {k for k, sub in zip(keys, subs) if sub.handle.pointer in ready_pointers}
        self._ready |= ready
        return ready

    def poll(self, keys=None) -> set[str]:
        """:meth:`wait` without blocking: note which subscriptions have messages now."""
        return self.wait(0.0, keys)

    def wake(self) -> None:
        """End a :meth:`wait` now (from another thread: the node is stopping)."""
        self._guard.trigger_guard_condition()

    def poll_events(self, topic: str, *event_types) -> None:
        """Hand the newest status of each of ``topic``'s middleware events to its callback.

        Take the newest status of each of ``topic``'s middleware events of ``event_types`` (e.g.
        QoSSubscriptionEventType.RCL_SUBSCRIPTION_LIVELINESS_CHANGED) and hand it to its callback,
        on the caller's thread. This is what an executor does when the wait set reports the event
        (rclpy's EventHandler: mark ready, take, call); polled instead because rmw_fastrtps wakes
        an event's wait set on every incoming message too, and a spun executor then costs half a
        core at 500 msg/s. About 6 us for liveliness, 80-170 us for a deadline status.
        """
        for handler in self._subs[topic].event_handlers:
            if handler.event_type in event_types:
                handler._ready_to_take_data = True
                status = handler.take_data()
                if status is not None:
                    handler.callback(status)

    def drain(self, topic: str, limit: int = 10000) -> list:
        """Return the messages queued on ``topic`` if the last wait saw some.

        The messages queued on ``topic`` (oldest first, at most ``limit``) if the last :meth:`wait`
        or :meth:`poll` saw some (or it was never looked at); [] otherwise.
        """
        return [msg for msg, _info in self.drain_with_info(topic, limit)]

    def drain_with_info(self, topic: str, limit: int = 10000) -> list[tuple]:
        """Like :meth:`drain`, with each message's info dict.

        ``source_timestamp``, ``received_timestamp`` in ns, ``publication_sequence_number``, ...
        """
        if topic not in self._ready:
            if topic not in self._subs:
                raise KeyError(f"not a polled topic: {topic}")
            return []
        sub = self._subs[topic]
        out = []
        with sub.handle:
            while len(out) < limit:
                taken = sub.handle.take_message(sub.msg_type, sub.raw)
                if taken is None:
                    self._ready.discard(topic)
                    break
                out.append(taken)
        self._stats.received[topic] += len(out)
        return out

    def topics(self) -> list[str]:
        return list(self._subs)

    def node(self) -> Node:
        """Return the helper node that owns the polled subscriptions (for graph queries)."""
        return self._node

    def publisher_count(self, topic: str) -> int:
        return self._node.count_publishers(topic)

    def destroy(self) -> None:
        self._node.destroy_node()
        self._guard.destroy_when_not_in_use()


LOOP_STOP_TIMEOUT = 5.0  # s a stopping node waits for its loop's current step to end


class _LoopThread(abc.ABC):
    """A node's work loop on a thread of its own.

    Start, stop (waking a blocked step), and the failure that ended it, re-raised in the node's
    thread so that the node exits non-zero.
    """

    def __init__(self, name: str, wake: Callable[[], None] | None = None) -> None:
        self._stop = threading.Event()
        self._wake = wake
        self._thread = threading.Thread(target=self._guarded, name=name, daemon=True)
        self.cycles = 0
        self.overruns = 0
        self.error: BaseException | None = None

    def start(self) -> None:
        self._thread.start()

    @property
    def stopping(self) -> bool:
        return self._stop.is_set()

    def stop(self, timeout: float = LOOP_STOP_TIMEOUT) -> None:
        """Ask the loop to stop, wake it, and wait up to ``timeout`` s for its thread to end.

        The node destroys the loop's inputs and publishers after this: on a loaded machine a step
        can take seconds, and destroying them under a running step crashed the process (SIGSEGV).
        """
        self._stop.set()
        if self._wake is not None:
            self._wake()
        if self._thread.is_alive() and threading.current_thread() is not self._thread:
            self._thread.join(timeout)

    def raise_if_failed(self) -> None:
        """Re-raise, in the caller's thread, an exception that ended the loop.

        The node then exits non-zero.
        """
        if self.error is not None:
            raise RuntimeError(f"loop {self._thread.name} failed: {self.error!r}") from self.error

    @property
    def running(self) -> bool:
        return self._thread.is_alive() and not self._stop.is_set()

    def _guarded(self) -> None:
        try:
            with profiled(self._thread.name):
                self._run()
        except BaseException as exc:  # surfaced by the owning node, which then exits non-zero
            self.error = exc
            raise

    @abc.abstractmethod
    def _run(self) -> None:
        """Run the loop's body on its thread until stopped.

        RateLoop: paced steps; WorkLoop: work calls.
        """


class RateLoop(_LoopThread):
    """Calls ``step()`` at ``rate_hz`` on its own thread, paced by the monotonic wall clock.

    Real time only.

    A step that ends after its period's deadline counts as an overrun. Without ``catch_up`` the
    loop then skips to the next future deadline (``missed`` counts the skipped periods): right for
    a control loop, which must not burst. With ``catch_up`` (a simulator keeping its real-time
    factor) the late steps run back to back, at most ``max_burst`` in a row, before periods are
    skipped.
    """

    def __init__(
        self,
        rate_hz: float,
        step: Callable[[], None],
        name: str,
        catch_up: bool = False,
        max_burst: int = 20,
    ) -> None:
        if not rate_hz > 0:
            raise ValueError(f"loop rate must be positive, got {rate_hz}")
        super().__init__(name)
        self.period = 1.0 / rate_hz
        self._step = step
        self.catch_up = catch_up
        self.max_burst = max_burst
        self.missed = 0

    def _run(self) -> None:
        deadline = time.monotonic() + self.period
        burst = 0
        while not self._stop.is_set():
            self._step()
            self.cycles += 1
            now = time.monotonic()
            if now <= deadline:
                burst = 0
                wait = deadline - now
                if wait > 0.002:
                    self._stop.wait(wait)
                else:
                    time.sleep(wait)
                deadline += self.period
                continue
            self.overruns += 1
            if self.catch_up and burst < self.max_burst:
                burst += 1
                deadline += self.period
                continue
            burst = 0
            skipped = int((now - deadline) / self.period)
            self.missed += skipped
            deadline += (skipped + 1) * self.period


class WorkLoop(_LoopThread):
    """Calls ``step()`` over and over on its own thread, with no clock.

    Each call blocks on the node's inputs (:meth:`PolledInputs.wait`) until it has work, does it,
    and returns. :meth:`stop` ends the loop, waking a blocked step through ``wake``.
    """

    def __init__(self, step: Callable[[], None], name: str, wake: Callable[[], None]) -> None:
        super().__init__(name, wake)
        self._step = step

    def _run(self) -> None:
        while not self._stop.is_set():
            self._step()
            self.cycles += 1


class LoopNode(Node):
    """A node whose work runs in a :class:`RateLoop` (``self.loop``) reading :class:`PolledInputs`.

    Its node-specific arguments (``cli_args``: remappings, a namespace, as a composed node gets
    them) apply to the helper node of its polled inputs too.

    ``self.inputs``. :meth:`watch_loop` re-raises a loop failure in the executor thread (so the
    node exits non-zero); ``destroy_node`` stops the loop before the inputs and the node go away.
    """

    loop: _LoopThread
    inputs: PolledInputs

    def __init__(self, name: str, **node_kwargs) -> None:
        super().__init__(name, **node_kwargs)
        self.node_arguments = {
            key: node_kwargs[key]
            for key in ("cli_args", "use_global_arguments")
            if key in node_kwargs
        }

    def watch_loop(self, period: float = 0.5) -> None:
        self.create_timer(period, self.loop.raise_if_failed)

    def destroy_node(self) -> None:
        self.loop.stop()
        self.inputs.destroy()
        super().destroy_node()
