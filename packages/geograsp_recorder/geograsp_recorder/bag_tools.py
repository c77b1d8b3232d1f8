"""Reading recordings: summary, grasp outcome, and recovery.

Per-topic summary and grasp outcome (``geograsp inspect``), and recovery of a recording whose
writer was killed (``geograsp recover``).

A bag is the recorder's folder (``metadata.yaml`` + one ``.mcap``) or the ``.mcap`` file itself. A
graph run under a namespace (``run.py --namespace /cell1``) records its topics under it
(``/cell1/joint_states``); :func:`graph_namespace` finds it, and the readers here, ``plot`` and
``render`` read the graph's topics there.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass, field
from pathlib import Path

from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Attachment, Channel, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer

from geograsp_core.errors import GeograspError
from geograsp_ros import topics as graph_topics

from .message_definitions import repair_definition


class BagError(GeograspError):
    """The path is not a readable recording; the message says why."""


MCAP_MAGIC = b"\x89MCAP0\r\n"


def is_finalised(path: Path) -> bool:
    """Return whether an MCAP file ends as a finished one does (its closing magic bytes).

    A file whose recorder was killed ends inside a record instead.
    """
    try:
        with path.open("rb") as f:
            f.seek(0, 2)
            if f.tell() < 2 * len(MCAP_MAGIC):
                return False
            f.seek(-len(MCAP_MAGIC), 2)
            return f.read() == MCAP_MAGIC
    except OSError:
        return False


def mcap_path(bag: Path | str) -> Path:
    """Return the recording a path names: the file, or the one in a bag folder.

    In a folder with several, a finished one before a torn one (``geograsp recover`` writes
    ``NAME_recovered.mcap`` beside the torn ``NAME.mcap``), the newest of those.
    """
    bag = Path(bag)
    if bag.is_dir():
        files = sorted(bag.glob("*.mcap"))
        if not files:
            raise BagError(f"{bag}: no .mcap file in this folder")
        finished = [f for f in files if is_finalised(f)]
        if len(files) > 1 and finished:
            return max(finished, key=lambda f: (f.stat().st_mtime, f.name))
        return files[0]
    if not bag.is_file():
        raise BagError(f"{bag}: no such file or folder")
    return bag


def default_names(*names: str) -> tuple[str, ...]:
    """Return the topics' names in the default namespace (``geograsp_ros.topics`` are relative)."""
    return tuple("/" + name for name in names)


def graph_namespace(path: Path) -> str:
    """Return the namespace the recorded graph ran in: "" by default, or e.g. "/cell1".

    Found from the channel of the simulator's joint states (``JOINT_STATES`` under the namespace).
    A recording without one is read in the default namespace; one with several graphs' is refused
    (BagError naming them).
    """
    suffix = "/" + graph_topics.JOINT_STATES
    with path.open("rb") as f:
        if is_finalised(path):
            summary = make_reader(f).get_summary()
            names = [c.topic for c in summary.channels.values()] if summary else []
        else:  # a torn file: its channels as they were written, up to the first joint states
            names = []
            for record in StreamReader(f, skip_magic=False).records:
                if isinstance(record, Channel):
                    names.append(record.topic)
                    if record.topic.endswith(suffix):
                        break
    spaces = sorted({n[: -len(suffix)] for n in names if n.endswith(suffix)})
    if len(spaces) > 1:
        raise BagError(
            f"{path}: the joint states of several graphs ({', '.join(s or '/' for s in spaces)});"
            " split the recording per namespace first"
        )
    return spaces[0] if spaces else ""


def unreadable(path: Path, exc: BaseException) -> BagError:
    """Return the BagError for a recording the reader stopped in; a torn one points to recover."""
    hint = (
        f"; it was cut short (its recorder killed?): `geograsp recover {path}` writes a readable"
        " copy"
        if not is_finalised(path)
        else ""
    )
    return BagError(f"{path}: cannot read ({describe_error(exc)}){hint}")


# what the mcap reader raises on a torn or corrupt file
READ_ERRORS = (McapError, EOFError, ValueError, struct.error)


MIN_RATE_SPAN = 0.1  # s: a topic's messages spread over less than this have no rate


@dataclass
class TopicSummary:
    topic: str
    type: str
    count: int
    first_ns: int
    last_ns: int

    @property
    def duration_s(self) -> float:
        return (self.last_ns - self.first_ns) * 1e-9

    @property
    def rate_hz(self) -> float:
        """Messages per second over the topic's span; NaN for one message or a burst.

        A burst: all within MIN_RATE_SPAN (the nodes' /parameter_events at start-up, 50 messages
        in 10 ms, is no 4900 Hz stream).
        """
        return (
            (self.count - 1) / self.duration_s
            if self.count > 1 and self.duration_s >= MIN_RATE_SPAN
            else math.nan
        )


@dataclass
class BagSummary:
    path: Path
    topics: list[TopicSummary] = field(default_factory=list)
    grasp: dict | None = None  # the last /grasp/status, decoded
    states: list[str] = field(default_factory=list)
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)

    @property
    def message_count(self) -> int:
        return sum(t.count for t in self.topics)


def summarize(bag: Path | str) -> BagSummary:
    """Return counts, rates and durations per topic, and the grasp outcome from its status topic.

    The grasp status (``GRASP_STATUS``) in the recorded graph's namespace.
    """
    path = mcap_path(bag)
    from mcap_ros2.decoder import DecoderFactory

    summary = BagSummary(path)
    topics: dict[int, TopicSummary] = {}
    try:
        status = graph_namespace(path) + "/" + graph_topics.GRASP_STATUS
        with path.open("rb") as f:
            reader = make_reader(f, decoder_factories=[DecoderFactory()])
            for schema, channel, message, decoded in reader.iter_decoded_messages(
                topics=[status]
            ):
                if not summary.states or summary.states[-1] != decoded.state_name:
                    summary.states.append(decoded.state_name)
                summary.grasp = {
                    "state": decoded.state_name,
                    "result": int(decoded.result),
                    "reason": decoded.reason,
                    "contact_time_s": decoded.contact_time,
                    "position_error_m": decoded.position_error,
                    "velocity_error_mps": decoded.velocity_error,
                    "acceleration_error_mps2": decoded.acceleration_error,
                }
            f.seek(0)
            reader = make_reader(f)
            for schema, channel, message in reader.iter_messages():
                entry = topics.get(channel.id)
                if entry is None:
                    entry = topics[channel.id] = TopicSummary(
                        channel.topic,
                        schema.name if schema else "",
                        0,
                        message.log_time,
                        message.log_time,
                    )
                entry.count += 1
                entry.first_ns = min(entry.first_ns, message.log_time)
                entry.last_ns = max(entry.last_ns, message.log_time)
            f.seek(0)
            for record in make_reader(f).iter_metadata():
                summary.metadata[record.name] = dict(record.metadata)
    except (McapError, OSError, EOFError) as exc:
        raise BagError(
            f"{path}: cannot read ({describe_error(exc)}); if its recorder was killed, try"
            f" `geograsp recover {path}`"
        ) from exc
    summary.topics = sorted(topics.values(), key=lambda t: t.topic)
    return summary


RESULT_NAMES = {0: "PENDING", 1: "SUCCESS", 2: "FAILED", 3: "ABORTED"}


def describe_error(exc: BaseException) -> str:
    """Return ``exc`` as its type and message, or what it means when it has none.

    mcap's EndOfFile carries no message: "the file ends inside a record".
    """
    text = str(exc).strip()
    if not text and type(exc).__name__ in ("EndOfFile", "EOFError"):
        text = "the file ends inside a record (cut short: its writer was stopped)"
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def _rate(hz: float) -> str:
    return "-" if math.isnan(hz) else f"{hz:.1f}"


def format_summary(s: BagSummary) -> str:
    lines = [f"{s.path}: {s.message_count} messages on {len(s.topics)} topics"]
    lines.append(f"  {'topic':<28}{'type':<36}{'count':>8}{'rate Hz':>10}{'duration s':>12}")
    for t in s.topics:
        lines.append(
            f"  {t.topic:<28}{t.type:<36}{t.count:>8}{_rate(t.rate_hz):>10}{t.duration_s:>12.2f}"
        )
    if s.grasp is None:
        lines.append("grasp: no /grasp/status in the recording")
    else:
        g = s.grasp
        lines.append(
            f"grasp: {RESULT_NAMES.get(g['result'], g['result'])}; states {' -> '.join(s.states)}"
        )
        if math.isfinite(g["position_error_m"]):
            lines.append(
                f"  contact at {g['contact_time_s']:.3f} s: position"
                f" {g['position_error_m'] * 1e3:.1f} mm, velocity"
                f" {g['velocity_error_mps'] * 1e3:.0f} mm/s, acceleration"
                f" {g['acceleration_error_mps2']:.2f} m/s^2"
            )
        lines.append(f"  last reason: {g['reason']}")
    for name, data in s.metadata.items():
        lines.append(f"metadata {name}: " + ", ".join(f"{k}={v}" for k, v in sorted(data.items())))
    return "\n".join(lines)


def _repaired(schema: Schema) -> bytes:
    """Return a schema's data, with old ``ros2msg`` delimiters renamed as rosbag2 spells them.

    A schema's data, with the ``ros2msg`` delimiters of recordings made before geograsp spelled
    them as rosbag2 does renamed (see
    :func:`~geograsp_recorder.message_definitions.repair_definition`).
    """
    if schema.encoding != "ros2msg":
        return schema.data
    try:
        text = schema.data.decode("utf-8")
    except UnicodeDecodeError:
        return schema.data
    return repair_definition(text).encode("utf-8")


def recover(bag: Path | str, out: Path | str) -> tuple[int, str | None]:
    """Copy every complete record of a (possibly truncated) MCAP into a finalised file ``out``.

    ``ros2msg`` schemas written before geograsp spelled their delimiters as rosbag2 does are
    repaired on the way.

    Returns (messages copied, the reason reading stopped early or None). Reads the file as a
    stream, so a missing summary, index or footer, or a torn last chunk, only ends the copy there.
    """
    path = mcap_path(bag)
    out = Path(out)
    if out.resolve() == path.resolve():
        raise BagError("the recovered copy must be a different file")
    copied, stopped = 0, None
    schemas: dict[int, int] = {}
    channels: dict[int, int] = {}
    with path.open("rb") as src, out.open("wb") as dst:
        writer = Writer(dst, compression=CompressionType.ZSTD)
        writer.start(profile="ros2", library="geograsp recover")
        try:
            for record in StreamReader(src, skip_magic=False).records:
                if isinstance(record, Schema) and record.id not in schemas:
                    schemas[record.id] = writer.register_schema(
                        record.name, record.encoding, _repaired(record)
                    )
                elif isinstance(record, Channel) and record.id not in channels:
                    channels[record.id] = writer.register_channel(
                        record.topic,
                        record.message_encoding,
                        schemas.get(record.schema_id, 0),
                        record.metadata,
                    )
                elif isinstance(record, Message) and record.channel_id in channels:
                    writer.add_message(
                        channels[record.channel_id],
                        record.log_time,
                        record.data,
                        record.publish_time,
                        record.sequence,
                    )
                    copied += 1
                elif isinstance(record, Metadata):
                    writer.add_metadata(record.name, record.metadata)
                elif isinstance(record, Attachment):
                    writer.add_attachment(
                        record.create_time,
                        record.log_time,
                        record.name,
                        record.media_type,
                        record.data,
                    )
        except (McapError, EOFError, ValueError, struct.error) as exc:
            # a torn record at the end of a killed file (struct.error: a fixed-size field cut
            # short)
            stopped = describe_error(exc)
        writer.finish()
    return copied, stopped
