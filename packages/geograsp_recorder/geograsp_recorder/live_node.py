"""``live_view``: the running graph over the Foxglove WebSocket protocol.

``run.py --live [PORT]``.

A plain ROS node (not a lockstep participant: it never holds the simulation back) that serves every
topic of the graph with ``foxglove-sdk``'s WebSocket server, so that Foxglove
(``ws://localhost:8765``) shows the 3D scene, the plots and the messages while the run goes on:

- every topic it discovers is advertised as a channel with the recorder's schema (``ros2msg``, the
  complete definition as rosbag2 writes it) and ``cdr`` messages, the middleware's bytes unchanged;
- a topic is subscribed on the ROS side only while a Foxglove client subscribes to its channel, so
  an idle live view costs the graph almost nothing; streams are taken best effort (a viewer wants
  the newest state; the graph's publishers then track no acknowledgements for it), latched topics
  reliably;
- the server announces the time capability and broadcasts simulated time from ``/clock``, and logs
  each message at the newest simulated time: in lockstep the view follows simulated time, however
  fast or slow the graph runs.
"""

from __future__ import annotations

import queue
import threading

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

from geograsp_ros import topics
from geograsp_ros.node_runtime import end_process, run_node
from geograsp_ros.parameters import ParameterError, ParamSpec, declare_parameters
from geograsp_ros.qos import CLOCK

from .message_definitions import MessageDefinitionError, message_class, message_type

LATCHED_DEPTH = (
    10  # a transient-local publisher this shallow is latched state (the streams keep 200)
)

PARAMS = [
    ParamSpec(
        "port",
        8765,
        "TCP port of the Foxglove WebSocket server (0: any free port, logged)",
        "",
        0,
        65535,
    ),
    ParamSpec("host", "127.0.0.1", "Address the server listens on (0.0.0.0: every interface)"),
    ParamSpec(
        "discovery_period",
        0.5,
        "Interval between topic discovery passes (wall time)",
        "s",
        0.05,
        10.0,
    ),
]


class _Listener:
    """foxglove-sdk's server callbacks (its own thread).

    Hand (un)subscriptions to the node's executor.
    """

    def __init__(self, requests: queue.Queue) -> None:
        self._requests = requests

    def on_subscribe(self, client, channel) -> None:
        self._requests.put(("subscribe", channel.topic))

    def on_unsubscribe(self, client, channel) -> None:
        self._requests.put(("unsubscribe", channel.topic))


class LiveViewNode(Node):
    def __init__(self, **node_kwargs) -> None:
        super().__init__("live_view", **node_kwargs)
        import foxglove

        self._fox = foxglove
        p = declare_parameters(self, PARAMS)
        self._requests: queue.Queue = queue.Queue()
        self._lock = threading.Lock()
        self.channels: dict[str, object] = {}  # topic -> foxglove Channel
        self.types: dict[str, str] = {}
        self.subscriptions_by_topic: dict[str, object] = {}
        self.watchers: dict[str, int] = {}  # topic -> Foxglove subscribers
        self.skipped: dict[str, str] = {}
        self.sim_ns = 0
        self.forwarded = 0
        try:
            self.server = foxglove.start_server(
                name="geograsp",
                host=p["host"],
                port=p["port"],
                capabilities=[foxglove.Capability.Time],
                supported_encodings=["cdr"],
                server_listener=_Listener(self._requests),
            )
        except Exception as exc:  # the port is taken, the address is not ours
            raise ParameterError(
                f"live_view: cannot serve on {p['host']}:{p['port']}: {exc}"
            ) from exc
        self.create_subscription(Clock, topics.CLOCK, self._on_clock, CLOCK)
        self._discover()
        self.create_timer(p["discovery_period"], self._discover)
        self.create_timer(0.02, self._serve_requests)
        self.get_logger().info(f"Foxglove live view on ws://{p['host']}:{self.server.port}")

    def _on_clock(self, msg: Clock) -> None:
        self.sim_ns = msg.clock.sec * 1_000_000_000 + msg.clock.nanosec
        self.server.broadcast_time(self.sim_ns)

    def _discover(self) -> None:
        for topic, types in self.get_topic_names_and_types():
            if (
                topic in self.channels
                or topic in self.skipped
                or not types
                or not self.count_publishers(topic)
            ):
                continue
            type_name = types[0]
            try:
                _, schema = message_type(type_name)
            except MessageDefinitionError as exc:
                self.skipped[topic] = str(exc)
                self.get_logger().warning(f"cannot serve {topic} ({type_name}): {exc}")
                continue
            self.types[topic] = type_name
            self.channels[topic] = self._fox.Channel(
                topic,
                message_encoding="cdr",
                schema=self._fox.Schema(name=type_name, encoding="ros2msg", data=schema.encode()),
            )

    def _serve_requests(self) -> None:
        """Subscribe on the ROS side while some client watches a channel.

        Unsubscribe when none does.
        """
        while True:
            try:
                action, topic = self._requests.get_nowait()
            except queue.Empty:
                return
            if topic not in self.channels:
                continue
            count = self.watchers.get(topic, 0) + (1 if action == "subscribe" else -1)
            self.watchers[topic] = max(count, 0)
            if count > 0 and topic not in self.subscriptions_by_topic:
                self.subscriptions_by_topic[topic] = self._subscribe(topic)
                self.get_logger().info(f"a Foxglove client watches {topic}: subscribed")
            elif count <= 0 and topic in self.subscriptions_by_topic:
                self.destroy_subscription(self.subscriptions_by_topic.pop(topic))
                self.get_logger().info(
                    f"no Foxglove client watches {topic} any more: unsubscribed"
                )

    def _subscribe(self, topic: str):
        publishers = self.get_publishers_info_by_topic(topic)
        latched = bool(publishers) and all(
            i.qos_profile.depth <= LATCHED_DEPTH
            and i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
            for i in publishers
        )
        # a viewer needs the newest state, not every message: a stream is taken best effort (no
        # acknowledgements for the graph's publishers to track); a latched topic reliably, with its
        # history
        qos = QoSProfile(
            history=HistoryPolicy.KEEP_LAST,
            depth=10 if latched else 50,
            reliability=ReliabilityPolicy.RELIABLE if latched else ReliabilityPolicy.BEST_EFFORT,
            durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
        )
        channel = self.channels[topic]

        def forward(data: bytes) -> None:
            channel.log(data, log_time=self.sim_ns)
            self.forwarded += 1

        return self.create_subscription(
            message_class(self.types[topic]), topic, forward, qos, raw=True
        )

    def destroy_node(self) -> None:
        self.server.stop()
        print(
            # the launcher prefixes every line with the process's name
            f"served {len(self.channels)} topics, forwarded {self.forwarded} messages",
            flush=True,
        )
        super().destroy_node()


def main(args=None) -> int:
    return run_node(LiveViewNode, args)


if __name__ == "__main__":
    end_process(main())
