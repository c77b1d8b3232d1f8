"""recorder node: records every topic of the graph to a rosbag2-style MCAP bag folder.

``<output_dir>/<bag_name>/<bag_name>.mcap`` plus ``metadata.yaml``. Topics are discovered every
``discovery_period`` (topics that appear later are recorded from their first message), subscribed
raw (serialized CDR, no deserialization) with reliability and durability matched to their
publishers, and drained by the recorder's own loop. Schemas are ``ros2msg`` complete definitions
(as rosbag2 writes them), messages ``cdr``. A chunk is closed every ``flush_period`` s so a killed
recorder leaves a file readable up to its last complete chunk. The scenario file and the arm model
are attached, and run metadata (scenario name, seed, domain, time mode) is stored as MCAP metadata
``geograsp``.

Log times are simulated time, one clock for the whole recording: a message's header stamp (or a
first ``builtin_interfaces/Time`` field, as ``/clock`` has), else the simulated time of the newest
``/clock``. ``/rosout`` and ``/parameter_events`` are stamped by the nodes on the wall clock: they
are logged at the newest ``/clock`` too (as rosbag2 with simulated time logs every message at its
arrival on that clock), their own stamps kept in the message. In lockstep the
recorder takes part (:mod:`geograsp_core.lockstep`): after each drain it answers on
``/recorder/progress`` for the newest ``/clock`` it has, and the simulator lets it trail by at most
``max_lag`` of simulated time, so it never falls behind the graph far enough to lose a message,
however slow the disk.

Drops are counted, never silent: each message's publication sequence number (from the middleware,
per writer) is compared with the previous one on its topic. A gap on a topic with one publisher is
a drop; a first number above 1 means messages sent before the recorder matched; a number going back
is a restarted publisher. On close the recorder logs any drop and writes the counts to MCAP
metadata ``geograsp_drops`` and to ``metadata.yaml`` (``custom_data``); topics with several
publishers (whose numbers interleave) are listed as not checkable.
"""

from __future__ import annotations

import os
import threading
import time
from datetime import datetime, timezone
from pathlib import Path

import yaml
from grasp_msgs.msg import LockstepAck, LockstepConfig
from mcap.writer import CompressionType, Writer
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Header

from geograsp_core.config_paths import arm_config_path
from geograsp_ros import topics
from geograsp_ros.lockstep_node import header_stamp_ns, register_participant
from geograsp_ros.node_runtime import (
    LoopNode,
    PolledInputs,
    RateLoop,
    TrafficStats,
    end_process,
    run_node,
)
from geograsp_ros.parameters import ParameterError, ParamSpec, declare_parameters
from geograsp_ros.qos import LATCHED, STREAM
from geograsp_ros.stamps import from_ns

from .message_definitions import MessageDefinitionError, message_type, stamp_first
from .sequence_gaps import SequenceGaps

# types whose stamp is the publishing node's wall clock, not simulated time (ROS logs and
# parameter events): logged at the newest /clock
WALL_STAMPED = frozenset({"rcl_interfaces/msg/Log", "rcl_interfaces/msg/ParameterEvent"})

PARAMS = [
    ParamSpec("output_dir", "recordings", "Folder that receives the bag folder"),
    ParamSpec("bag_name", "", "Bag folder and file name; empty: geograsp_<scenario>_<UTC time>"),
    ParamSpec("scenario_file", "", "Scenario YAML to attach (optional)"),
    ParamSpec("discovery_period", 0.1, "Interval between topic discovery passes", "s", 0.01, 10.0),
    ParamSpec(
        "drain_period",
        0.02,
        "Interval between reads of the subscription queues (wall time; each topic queues "
        "up to 200 messages between reads)",
        "s",
        0.0005,
        0.1,
    ),
    ParamSpec(
        "flush_period",
        0.25,
        "A chunk is closed at least this often (crash safety)",
        "s",
        0.01,
        10.0,
    ),
    ParamSpec("compression", "zstd", "Chunk compression", choices=("zstd", "lz4", "none")),
    ParamSpec("queue_depth", 2000, "Subscription queue depth per topic", "", 1, 100000),
    ParamSpec(
        "max_lag",
        0.1,
        "Lockstep: how far the recording may trail the simulation (simulated time)",
        "s",
        0.0,
        10.0,
    ),
]

COMPRESSION = {
    "zstd": CompressionType.ZSTD,
    "lz4": CompressionType.LZ4,
    "none": CompressionType.NONE,
}


def _qos_yaml(profiles) -> str:
    """Return publishers' QoS in rosbag2's offered_qos_profiles YAML form."""
    entries = []
    for qos in profiles:
        entries.append(
            {
                "history": int(qos.history),
                "depth": int(qos.depth),
                "reliability": int(qos.reliability),
                "durability": int(qos.durability),
                "deadline": {
                    "sec": qos.deadline.nanoseconds // 10**9,
                    "nsec": qos.deadline.nanoseconds % 10**9,
                },
                "lifespan": {
                    "sec": qos.lifespan.nanoseconds // 10**9,
                    "nsec": qos.lifespan.nanoseconds % 10**9,
                },
                "liveliness": int(qos.liveliness),
                "liveliness_lease_duration": {
                    "sec": qos.liveliness_lease_duration.nanoseconds // 10**9,
                    "nsec": qos.liveliness_lease_duration.nanoseconds % 10**9,
                },
                "avoid_ros_namespace_conventions": False,
            }
        )
    return yaml.safe_dump(entries, sort_keys=False)


class RecorderNode(LoopNode):
    def __init__(self, **node_kwargs) -> None:
        super().__init__("recorder", **node_kwargs)
        self.stats = TrafficStats(self.get_name())
        p = declare_parameters(self, PARAMS)
        self._open_bag(p)
        self.queue_depth = p["queue_depth"]
        self.inputs = PolledInputs(self, self.stats)
        self.pub_progress = self.create_publisher(LockstepAck, topics.RECORDER_PROGRESS, STREAM)
        self._config_key = self.inputs.add(
            LockstepConfig, topics.LOCKSTEP, LATCHED, key="recorder:lockstep_config"
        )
        self.lockstep = False
        self.sim_config: LockstepConfig | None = None
        self.sim_ns = 0  # simulated time of the newest /clock recorded
        self._answered_ns = -1
        self._clock_topic = self.resolve_topic_name(topics.CLOCK)
        self._stamped: dict[str, bool] = {}  # topic -> its messages start with a stamp (log time)
        self.channels: dict[str, int] = {}
        self.topic_meta: dict[str, dict] = {}
        self.counts: dict[str, int] = {}
        self.first_ns: int | None = None
        self.last_ns = 0
        self.skipped: dict[str, str] = {}
        self.gaps = SequenceGaps()  # drops from publication sequence numbers
        self._last_flush = time.monotonic()
        self.flush_period = p["flush_period"]
        self._closed = False  # the file is finished (close)
        self._lock = (
            threading.Lock()
        )  # the writer is shared by discovery (executor) and draining (loop)
        self._discover()
        self._registration = register_participant(
            self,
            self.pub_progress,
            max_lag_ns=round(p["max_lag"] * 1e9),
            outputs=[self.pub_progress.topic_name],
        )
        self.create_timer(p["discovery_period"], self._discover)
        self.loop = RateLoop(1.0 / p["drain_period"], self._drain, "recorder_drain")
        self.loop.start()
        self.watch_loop()
        self.get_logger().info(f"recording to {self.file_path}")

    def _open_bag(self, p: dict) -> None:
        """Create the bag folder and its MCAP file, with the run's metadata and attachments.

        The metadata ``geograsp`` (scenario, ROS domain, start time), the scenario file and the
        arm's configuration attached. ParameterError when the scenario cannot be read or the
        folder cannot be made.
        """
        scenario_path = Path(p["scenario_file"]) if p["scenario_file"] else None
        scenario_name = "run"
        scenario_text = ""
        if scenario_path is not None:
            try:
                scenario_text = scenario_path.read_text()
            except OSError as exc:
                raise ParameterError(
                    f"recorder: cannot read scenario_file {scenario_path}: {exc}"
                ) from exc
            scenario_name = scenario_path.stem
        name = (
            p["bag_name"] or f"geograsp_{scenario_name}_{datetime.now(timezone.utc):%Y%m%dT%H%M%S}"
        )
        self.bag_dir = Path(p["output_dir"]).resolve() / name
        try:
            self.bag_dir.mkdir(parents=True, exist_ok=False)
        except OSError as exc:
            raise ParameterError(
                f"recorder: cannot create bag folder {self.bag_dir}: {exc}"
            ) from exc
        self.file_path = self.bag_dir / f"{name}.mcap"
        self.stream = open(self.file_path, "wb")
        self.writer = Writer(
            self.stream, compression=COMPRESSION[p["compression"]], chunk_size=4 * 1024 * 1024
        )
        self.writer.start(profile="ros2", library="geograsp recorder")
        self.writer.add_metadata(
            "geograsp",
            {
                "scenario_name": scenario_name,
                "scenario_file": str(scenario_path or ""),
                "ros_domain_id": os.environ.get("ROS_DOMAIN_ID", "0"),
                "started_utc": datetime.now(timezone.utc).isoformat(),
            },
        )
        now_ns = time.time_ns()
        if scenario_text:
            self.writer.add_attachment(
                now_ns, now_ns, scenario_path.name, "application/yaml", scenario_text.encode()
            )
        arm_path = arm_config_path()
        self.writer.add_attachment(
            now_ns, now_ns, arm_path.name, "application/yaml", arm_path.read_bytes()
        )

    def _discover(self) -> None:
        with self._lock:
            if not self._closed:  # the timer may fire once more while the node closes the file
                self._discover_locked()

    def _discover_locked(self) -> None:
        for topic, types in self.get_topic_names_and_types():
            if (
                topic in self.channels
                and topic not in self.gaps.unchecked
                and self.count_publishers(topic) > 1
            ):
                self.gaps.mark_several_writers(topic)  # their sequence numbers interleave
            if topic in self.channels or topic in self.skipped or not types:
                continue
            type_name = types[0]
            publishers = self.get_publishers_info_by_topic(topic)
            if not publishers:
                continue
            try:
                msg_type, schema_text = message_type(type_name)
            except MessageDefinitionError as exc:
                self.skipped[topic] = str(exc)
                self.get_logger().warning(f"cannot record {topic} ({type_name}): {exc}")
                continue
            profiles = [info.qos_profile for info in publishers]
            reliable = all(q.reliability == ReliabilityPolicy.RELIABLE for q in profiles)
            latched = all(q.durability == DurabilityPolicy.TRANSIENT_LOCAL for q in profiles)
            qos = QoSProfile(
                history=HistoryPolicy.KEEP_LAST,
                depth=self.queue_depth,
                reliability=(
                    ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT
                ),
                durability=(
                    DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE
                ),
            )
            self.inputs.add(msg_type, topic, qos, raw=True)
            self._stamped[topic] = stamp_first(type_name) and type_name not in WALL_STAMPED
            schema_id = self.writer.register_schema(type_name, "ros2msg", schema_text.encode())
            qos_text = _qos_yaml(profiles)
            self.channels[topic] = self.writer.register_channel(
                topic, "cdr", schema_id, {"offered_qos_profiles": qos_text}
            )
            self.topic_meta[topic] = {
                "name": topic,
                "type": type_name,
                "serialization_format": "cdr",
                "offered_qos_profiles": qos_text,
                "type_description_hash": "",
            }
            self.counts[topic] = 0

    def _drain(self) -> None:
        with self._lock:
            self._drain_locked()

    def _drain_locked(self) -> None:
        with self.stats.phase("poll"):
            self.inputs.poll()
        for config in self.inputs.drain(self._config_key):
            self.sim_config = config
            self.lockstep = config.lockstep
        for topic in self.inputs.topics():
            channel = self.channels.get(topic)
            if channel is None:
                continue
            stamped = self._stamped[topic]
            for data, info in self.inputs.drain_with_info(topic):
                self.gaps.see(topic, info.get("publication_sequence_number"))
                log_ns = self.sim_ns
                if stamped and len(data) >= 12:
                    log_ns = header_stamp_ns(data)
                    if topic == self._clock_topic:
                        self.sim_ns = max(self.sim_ns, log_ns)
                pub_ns = info.get("source_timestamp") or time.time_ns()
                self.writer.add_message(channel, log_ns, data, pub_ns, sequence=self.counts[topic])
                self.counts[topic] += 1
                if self.first_ns is None or log_ns < self.first_ns:
                    self.first_ns = log_ns
                self.last_ns = max(self.last_ns, log_ns)
        now = time.monotonic()
        if now - self._last_flush >= self.flush_period:
            self.writer.flush()
            self._last_flush = now
        if self.lockstep and self.sim_ns > self._answered_ns:
            # everything up to the newest /clock is in the file: the simulator may go on
            self._answered_ns = self.sim_ns
            self.pub_progress.publish(
                LockstepAck(
                    header=Header(stamp=from_ns(self.sim_ns)),
                    participant=self.get_fully_qualified_name(),
                )
            )
            self.stats.published[self.pub_progress.topic_name] += 1

    def close(self) -> None:
        self.loop.stop()
        # under the lock: discovery (the executor's timer) adds schemas and channels to the writer
        with self._lock:
            self._closed = True
            if self.loop.error is None:
                self._drain_locked()  # whatever arrived before the stop
            report = self.gaps.report()
            if self.sim_config is not None:
                c = self.sim_config
                self.writer.add_metadata(
                    "geograsp_run",
                    {
                        "time": "lockstep" if c.lockstep else "real time",
                        "seed": str(c.seed),
                        "step_period_ns": str(c.step_period_ns),
                        "participants": ", ".join(p.name for p in c.participants) or "none",
                    },
                )

            def listing(counts: dict) -> str:
                return ", ".join(f"{t} {n}" for t, n in counts.items()) or "none"

            self.writer.add_metadata(
                "geograsp_drops",
                {
                    "dropped": listing(report["dropped"]),
                    "sent_before_recording": listing(report["sent_before_recording"]),
                    "not_checkable": ", ".join(report["not_checkable"]) or "none",
                },
            )
            if report["dropped"]:
                self.get_logger().warning(
                    "messages lost before the recorder (publication sequence gaps): "
                    + ", ".join(f"{t} {n}" for t, n in report["dropped"].items())
                )
            self.writer.finish()
            self.stream.close()
            self._write_metadata()
        total = sum(self.counts.values())
        self.get_logger().info(
            f"closed {self.file_path}: {total} messages on {len(self.counts)} topics"
        )
        self.stats.extra.update(
            file=str(self.file_path), messages=dict(sorted(self.counts.items())), drops=report
        )

    def _write_metadata(self) -> None:
        start = self.first_ns if self.first_ns is not None else 0  # simulated time: 0 is a time
        duration = max(0, self.last_ns - start)
        total = sum(self.counts.values())
        info = {
            "rosbag2_bagfile_information": {
                "version": 9,
                "storage_identifier": "mcap",
                "duration": {"nanoseconds": duration},
                "starting_time": {"nanoseconds_since_epoch": start},
                "message_count": total,
                "topics_with_message_count": [
                    {"topic_metadata": self.topic_meta[t], "message_count": n}
                    for t, n in sorted(self.counts.items())
                ],
                "compression_format": "",
                "compression_mode": "",
                "relative_file_paths": [self.file_path.name],
                "files": [
                    {
                        "path": self.file_path.name,
                        "starting_time": {"nanoseconds_since_epoch": start},
                        "duration": {"nanoseconds": duration},
                        "message_count": total,
                    }
                ],
                "custom_data": {
                    "recorder": "geograsp",
                    "dropped_messages": (
                        ", ".join(f"{t} {n}" for t, n in sorted(self.gaps.dropped.items()))
                        or "none"
                    ),
                    "sent_before_recording": (
                        ", ".join(f"{t} {n}" for t, n in sorted(self.gaps.before_first.items()))
                        or "none"
                    ),
                },
                "ros_distro": "jazzy",
            }
        }
        (self.bag_dir / "metadata.yaml").write_text(yaml.safe_dump(info, sort_keys=False))

    def destroy_node(self) -> None:
        self.close()
        super().destroy_node()


def main(args=None) -> int:
    return run_node(RecorderNode, args)


if __name__ == "__main__":
    end_process(main())
