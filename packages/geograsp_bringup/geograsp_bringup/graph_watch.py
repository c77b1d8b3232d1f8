"""What the runner sees of the graph: registrations, the simulator's and the task's status.

:class:`GraphWatch` follows the lockstep registrations, ``/sim/status`` and ``/grasp/status`` on
the runner's own node; :func:`unconnected` lists what is still missing before the run may start.
"""

from __future__ import annotations

import threading
import time

from geograsp_ros.topics import qualified

from .launch import PARTICIPANTS


class GraphWatch:
    """What the runner follows on the graph.

    Registrations, the simulator's status, the task's status.
    """

    def __init__(self, node) -> None:
        from grasp_msgs.msg import LockstepParticipant, SimStatus

        from geograsp_ros import topics
        from geograsp_ros.qos import LATCHED

        from .status_monitor import StatusMonitor

        deep = LATCHED.__class__(
            history=LATCHED.history,
            depth=100,
            reliability=LATCHED.reliability,
            durability=LATCHED.durability,
        )
        self._lock = threading.Lock()
        self.registered: dict[str, object] = (
            {}
        )  # node -> its LockstepParticipant (inputs, outputs)
        self.sim_status = None
        self.sim_status_at: float | None = None  # monotonic time of the newest /sim/status
        self.task = StatusMonitor(node)
        node.create_subscription(
            LockstepParticipant, topics.LOCKSTEP_PARTICIPANTS, self._on_participant, deep
        )
        self._status_sub = node.create_subscription(
            SimStatus, topics.SIM_STATUS, self._on_sim_status, LATCHED
        )
        self._node = node

    def simulator_present(self) -> bool:
        """Whether a simulator (here or on another host) publishes /sim/status now."""
        return self._node.count_publishers(self._status_sub.topic_name) > 0

    def _on_participant(self, msg) -> None:
        with self._lock:
            self.registered[msg.name] = msg

    def _on_sim_status(self, msg) -> None:
        with self._lock:
            self.sim_status = msg
            self.sim_status_at = time.monotonic()

    def status(self):
        with self._lock:
            return self.sim_status, self.sim_status_at

    def missing_registrations(self, names: list[str]) -> list[str]:
        with self._lock:
            return [n for n in names if n not in self.registered]

    def registration(self, name: str):
        with self._lock:
            return self.registered.get(name)


def node_endpoints(node, name: str) -> tuple[set[str], set[str]]:
    """Return published and subscribed topics of node ``name``, as the graph shows them.

    (published, subscribed) topics of node ``name`` (in the runner's namespace), as the graph shows
    it: its own and those of the node that holds its subscriptions.
    """
    from rclpy.node import NodeNameNonExistentError

    from geograsp_ros.node_runtime import inputs_node_name

    namespace = node.get_namespace()
    published, subscribed = set(), set()
    for holder in (name, inputs_node_name(name)):
        try:
            published |= {
                t for t, _ in node.get_publisher_names_and_types_by_node(holder, namespace)
            }
            subscribed |= {
                t for t, _ in node.get_subscriber_names_and_types_by_node(holder, namespace)
            }
        except NodeNameNonExistentError:
            pass
    return published, subscribed


def unconnected(node, watch: "GraphWatch", nodes: list[str]) -> list[str]:
    """Return what the started nodes declare and the graph does not show yet (empty: connected).

    The graph is learnt from the nodes: a lockstep participant's registration lists the topics it
    reads and publishes (its own publishers' and subscriptions' names); the simulator is up once it
    subscribes to the start signal (its last endpoint), and its topics are what the graph shows of
    it.
    """
    from geograsp_ros import topics

    missing, published, reads = [], {}, {}
    for name in nodes:
        fq = qualified(node.get_namespace(), name)
        if name == "sarcos_sim":
            pubs, subs = node_endpoints(node, name)
            if node.resolve_topic_name(topics.SIM_START) not in subs:
                missing.append(
                    f"{name} (not up: no subscription to"
                    f" {node.resolve_topic_name(topics.SIM_START)})"
                )
                continue
            published[name], reads[name] = pubs, subs
        elif name in PARTICIPANTS:
            registration = watch.registration(fq)
            if registration is None:
                missing.append(f"{fq} (lockstep registration)")
                continue
            published[name], reads[name] = set(registration.outputs), set(registration.inputs)
    sources = {topic: name for name, outs in published.items() for topic in outs}
    for name, inputs in reads.items():
        for topic in sorted(inputs):
            if topic in sources and node.count_publishers(topic) < 1:
                missing.append(f"{topic} (publisher {sources[topic]} for {name})")
    if "recorder" in nodes and "recorder" in published:
        # the recorder subscribes to topics as it discovers them: wait until it has every one, so
        # that each topic's first message is recorded
        _, recorded = node_endpoints(node, "recorder")
        missing += [
            f"{topic} (subscriber recorder)" for topic in sorted(sources) if topic not in recorded
        ]
    return missing


def spin_until_stopped(node, stop: threading.Event) -> None:
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    executor = SingleThreadedExecutor()
    executor.add_node(node)
    while not stop.is_set() and rclpy.ok():
        executor.spin_once(timeout_sec=0.1)
