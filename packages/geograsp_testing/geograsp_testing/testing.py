"""Integration-test harness over topics (launch_testing is not available as pip wheels).

- :class:`IsolatedDomain`: leases a ROS_DOMAIN_ID no other geograsp run or test uses.
- :class:`TopicProbe`: an rclpy node in the test process, on that domain, with its own context;
  :meth:`TopicProbe.collect` waits for messages with a deadline (never a bare sleep).
- :class:`NodeGraph`: starts chosen nodes as processes on the domain; :meth:`NodeGraph.stop` stops
  them and returns their exit codes; nothing is left running. The simulator is started in lockstep
  with the nodes started before it (and any :class:`LockstepProbe`) as its participants.
- :class:`LockstepProbe`: the test itself takes part in the lockstep. The simulator waits for it at
  every step of its period, and a callback acts at that exact simulated time (publishes commands,
  an e-stop), so a test over topics gives the same result however loaded the machine is.
- :func:`run_runner`: runs ``run.py`` as a subprocess with a timeout.

``test/conftest.py`` wraps these as pytest fixtures (``domain``, ``probe``, ``graph``).
"""

from __future__ import annotations

import sys
import threading
from dataclasses import dataclass
from typing import Any, Callable

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile

from geograsp_bringup.launch import NodeProcess, spec_of, start_node, stop_in_waves, wait_for
from geograsp_ros import topics
from geograsp_ros.lockstep_node import register_participant
from geograsp_ros.qos import STREAM
from geograsp_ros.ros_domain import DomainLease, lease_free_domain
from geograsp_ros.shm_ports import clear_unbuilt_ports
from geograsp_ros.stamps import from_ns, to_ns

PARTICIPANT_NODES = ("recorder", "geograsp_controller", "ir_proximity", "optotrak_bridge")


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
        clear_unbuilt_ports(print)
        rclpy.init(
            context=self.context,
            domain_id=domain_id,
            signal_handler_options=rclpy.signals.SignalHandlerOptions.NO,
        )
        self.node = Node(name, context=self.context)
        self._executor = SingleThreadedExecutor(context=self.context)
        self._executor.add_node(self.node)
        self._lock = threading.Lock()
        self._messages: dict[str, list] = {}
        self.steppers: list[LockstepProbe] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        while not self._stop.is_set() and self.context.ok():
            self._executor.spin_once(timeout_sec=0.05)

    def subscribe(self, msg_type, topic: str, qos) -> None:
        """Start keeping every message on ``topic``.

        Call before the publisher starts to miss nothing. The reader's history is deepened to
        100000 messages whatever ``qos`` says: a probe is not part of the lockstep, and a
        simulation running several times faster than real time must not overflow it while the test
        process is busy.
        """
        qos = QoSProfile(
            history=qos.history,
            depth=max(qos.depth, 100_000),
            reliability=qos.reliability,
            durability=qos.durability,
        )
        with self._lock:
            self._messages.setdefault(topic, [])

        def keep(msg) -> None:
            with self._lock:
                self._messages[topic].append(msg)

        self.node.create_subscription(msg_type, topic, keep, qos)

    def messages(self, topic: str) -> list:
        with self._lock:
            return list(self._messages.get(topic, []))

    def collect(
        self, topic: str, count: int, timeout: float, where: Callable[[Any], bool] | None = None
    ) -> list:
        """Wait until ``count`` messages (matching ``where``) arrived on ``topic``.

        Raise DeadlineExceeded.
        """

        def matching() -> list:
            msgs = self.messages(topic)
            return [m for m in msgs if where(m)] if where else msgs

        if not wait_for(lambda: len(matching()) >= count, timeout):
            raise DeadlineExceeded(
                f"{topic}: {len(matching())} of {count} messages within {timeout} s"
            )
        return matching()

    def publisher(self, msg_type, topic: str, qos):
        return self.node.create_publisher(msg_type, topic, qos)

    def wait_for_subscribers(self, topic: str, count: int, timeout: float) -> None:
        if not wait_for(lambda: self.node.count_subscribers(topic) >= count, timeout):
            raise DeadlineExceeded(
                f"{topic}: {self.node.count_subscribers(topic)} of {count} subscribers "
                f"within {timeout} s"
            )

    def close(self) -> None:
        for stepper in list(self.steppers):
            stepper.close()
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
        self.participants: list[str] = []  # lockstep participants the simulator must wait for
        self._log = log or self.output.append

    def start(self, name: str, **params) -> NodeProcess:
        """Start node ``name`` with ``params``.

        The simulator gets, unless given, the lockstep participants started so far (start it last,
        as run.py does).
        """
        if name in PARTICIPANT_NODES:
            self.participants.append(f"/{name}")
        if name == "sarcos_sim":
            params.setdefault("lockstep_participants", list(self.participants))
        proc = start_node(
            spec_of(name), self.domain_id, params, log=self._log, python=sys.executable
        )
        self.procs.append(proc)
        return proc

    def stop(self) -> dict[str, int]:
        """Stop every node (SIGINT first); returns {node: exit code}.

        As run.py does: the simulator first, then the other nodes together, a recorder last.
        """
        codes: dict[str, int] = {}

        def stop(proc: NodeProcess) -> None:
            codes[proc.name] = proc.stop()

        order = list(reversed(self.procs))
        stop_in_waves(
            order,
            first=lambda p: "sarcos_sim" in p.node_names,
            last=lambda p: "recorder" in p.node_names,
            stop=stop,
        )
        return {proc.name: codes[proc.name] for proc in order}

    def alive(self) -> list[str]:
        return [p.name for p in self.procs if p.poll() is None]


@dataclass(frozen=True)
class Step:
    """One step the simulator waited for a :class:`LockstepProbe` at."""

    t: float  # simulated time, s
    stamp_ns: int
    joint_state: Any  # sensor_msgs/JointState of that step


class LockstepProbe:
    """The test as a lockstep participant with a period.

    At every step of it the simulator waits until ``on_step(step)`` has run. ``on_step`` returns
    the messages to send at that step, as (publisher, message) pairs. A joint command on
    :attr:`commands` (stamped with the step by the probe) is the probe's answer for the step, so
    the simulator applies it at exactly that step; without one the probe answers with an
    acknowledgement. Other messages (an e-stop) arrive when the middleware delivers them, as an
    operator's would. Create it before starting the simulator (it registers with the graph's
    participants).

    ``commands=False``: the probe plays a sensor beside the graph's own controller and answers
    with acknowledgements only. (A joint command carries no sender, so the simulator credits
    one to the first participant that answers on that topic: two such participants would take
    each other's answers.)
    """

    def __init__(
        self,
        probe: TopicProbe,
        graph: NodeGraph,
        period: float,
        on_step: Callable[[Step], list],
        name: str = "test_stepper",
        commands: bool = True,
    ) -> None:
        from grasp_msgs.msg import LockstepAck
        from sensor_msgs.msg import JointState
        from trajectory_msgs.msg import JointTrajectory

        self.probe = probe
        self.period_ns = round(period * 1e9)
        self.on_step = on_step
        self.node = Node(name, context=probe.context)
        self._ack = self.node.create_publisher(LockstepAck, f"/{name}/ack", STREAM)
        self.commands = self.node.create_publisher(JointTrajectory, topics.JOINT_COMMAND, STREAM)
        self._registration = register_participant(
            self.node,
            [self._ack, self.commands] if commands else [self._ack],
            period_ns=self.period_ns,
        )
        self._states = self.node.create_subscription(
            JointState, topics.JOINT_STATES, lambda _m: None, STREAM
        )
        self.steps: list[Step] = []
        self.error: BaseException | None = None
        self._done = threading.Event()
        self._thread = threading.Thread(target=self._run, name=f"{name}-steps", daemon=True)
        graph.participants.append(f"/{name}")
        probe.steppers.append(self)
        self._thread.start()

    def publisher(self, msg_type, topic: str, qos=STREAM):
        return self.node.create_publisher(msg_type, topic, qos)

    def _take(self, sub) -> list:
        out = []
        with sub.handle:
            while True:
                taken = sub.handle.take_message(sub.msg_type, sub.raw)
                if taken is None:
                    return out
                out.append(taken[0])

    def _run(self) -> None:
        from grasp_msgs.msg import LockstepAck
        from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
        from std_msgs.msg import Header

        waitset = _rclpy.WaitSet(1, 0, 0, 0, 0, 0, self.probe.context.handle)
        try:
            while not self._done.is_set():
                with self._states.handle:
                    waitset.clear_entities()
                    waitset.add_subscription(self._states.handle)
                    waitset.wait(50_000_000)
                # the simulator sends the joint state of every barrier step: the probe's steps are
                # among them
                for msg in self._take(self._states):
                    ns = to_ns(msg.header.stamp)
                    if ns % self.period_ns or (self.steps and ns <= self.steps[-1].stamp_ns):
                        continue
                    step = Step(ns / 1e9, ns, msg)
                    answered = False
                    for publisher, message in self.on_step(step) or []:
                        if publisher is self.commands:
                            message.header.stamp = from_ns(ns)
                            answered = True
                        publisher.publish(message)
                    if not answered:
                        self._ack.publish(
                            LockstepAck(
                                header=Header(stamp=from_ns(ns)),
                                participant=self.node.get_fully_qualified_name(),
                            )
                        )
                    self.steps.append(step)
        except BaseException as exc:  # noqa: BLE001 - re-raised in the test by check()
            self.error = exc

    def check(self) -> None:
        """Re-raise, in the test, an exception raised by ``on_step``."""
        if self.error is not None:
            raise AssertionError(
                f"the lockstep probe's step failed: {self.error!r}"
            ) from self.error

    def close(self) -> None:
        self._done.set()
        self._thread.join(2.0)
        self.probe.steppers.remove(self)
        self.node.destroy_node()
