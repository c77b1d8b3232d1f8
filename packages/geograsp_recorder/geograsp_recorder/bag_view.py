"""``geograsp view BAG [--port 8765]``: a recording served over the Foxglove WebSocket protocol.

Foxglove connects to ``ws://localhost:PORT`` as to a running graph (the same channels, schemas and
bytes as the recording) and controls the playback: play, pause, seek and speed (foxglove-sdk's
playback-control capability, within the recording's time range). Time is the recording's (simulated
time). After a seek, the latched topics (``/robot_description``, ``/tf_static``, ``/sim/scene``,
...) are sent again as of the new time, so the 3D view is whole wherever it lands.
"""

from __future__ import annotations

import bisect
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import yaml

from .bag_tools import BagError, mcap_path

TICK = 0.01  # s of wall time between playback steps
CLOCK_TOPIC = "/clock"  # its last stamp ends the recording's simulated time


@dataclass(frozen=True)
class _Message:
    log_time: int
    topic: str
    data: bytes


def _latched(metadata: dict) -> bool:
    """Whether the recorded publishers offered transient local durability (rosbag2's QoS YAML)."""
    try:
        profiles = yaml.safe_load(metadata.get("offered_qos_profiles", "")) or []
    except yaml.YAMLError:
        return False
    return bool(profiles) and all(int(p.get("durability", 0)) == 1 for p in profiles)


class BagPlayer:
    """Plays ``bag`` to Foxglove clients.

    :meth:`serve` blocks until :meth:`stop`.
    """

    def __init__(
        self,
        bag: Path | str,
        host: str = "127.0.0.1",
        port: int = 8765,
        speed: float = 1.0,
        loop: bool = False,
    ) -> None:
        import foxglove
        from foxglove.websocket import Capability
        from mcap.reader import make_reader

        if not 0.01 <= speed <= 100.0:
            raise BagError(f"speed must be within 0.01 .. 100, got {speed}")
        path = mcap_path(bag)
        self.messages: list[_Message] = []
        self.outside = 0  # messages stamped outside the simulated span: not played
        self.channels = {}
        self.latched: set[str] = set()
        try:
            with path.open("rb") as f:
                reader = make_reader(f)
                summary = reader.get_summary()
                if summary is None:
                    raise BagError(
                        f"{path}: no summary (a torn recording): run geograsp recover first"
                    )
                for channel in summary.channels.values():
                    schema = summary.schemas.get(channel.schema_id)
                    self.channels[channel.topic] = foxglove.Channel(
                        channel.topic,
                        message_encoding=channel.message_encoding,
                        schema=(
                            foxglove.Schema(
                                name=schema.name, encoding=schema.encoding, data=schema.data
                            )
                            if schema is not None
                            else None
                        ),
                    )
                    if _latched(channel.metadata):
                        self.latched.add(channel.topic)
                clock = [m.log_time for _, _, m in reader.iter_messages(topics=[CLOCK_TOPIC])]
                last = max(clock) if clock else None
                for _schema, channel, message in reader.iter_messages(log_time_order=True):
                    if last is not None and message.log_time > last:
                        # past the simulated span: a recording made before /rosout and
                        # /parameter_events were logged on the simulated clock had them here
                        self.outside += 1
                        continue
                    self.messages.append(
                        _Message(message.log_time, channel.topic, bytes(message.data))
                    )
        except (OSError, ValueError) as exc:
            raise BagError(f"{path}: cannot read: {exc}") from exc
        if not self.messages:
            raise BagError(f"{path}: no messages to play")
        self.times = [m.log_time for m in self.messages]
        self.start, self.end = self.times[0], self.times[-1]
        self.speed = speed
        self.loop = loop
        self.playing = True
        self.now = self.start
        self.next = 0  # index of the next message to send
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._resend: set[str] = set()  # latched topics a client just subscribed to
        self.server = foxglove.start_server(
            name="geograsp view",
            host=host,
            port=port,
            capabilities=[Capability.Time, Capability.PlaybackControl],
            playback_time_range=(self.start, self.end),
            server_listener=self,
        )

    @property
    def port(self) -> int:
        return self.server.port

    # ------------------------------------------------------------------ Foxglove's requests (its
    # thread)
    def on_subscribe(self, client, channel) -> None:
        """Send a latched topic's newest message to a client that subscribes to it.

        Next tick.
        """
        if channel.topic in self.latched:
            with self._lock:
                self._resend.add(channel.topic)

    def on_unsubscribe(self, client, channel) -> None:
        pass

    def on_playback_control_request(self, request):
        from foxglove.websocket import PlaybackCommand

        with self._lock:
            did_seek = request.seek_time is not None
            if did_seek:
                self._seek(min(max(int(request.seek_time), self.start), self.end))
            if request.playback_speed and request.playback_speed > 0:
                self.speed = float(request.playback_speed)
            self.playing = request.playback_command == PlaybackCommand.Play
            if self.playing and self.now >= self.end:
                self._seek(self.start)
                did_seek = True
            return self._state(did_seek, request.request_id)

    def _state(self, did_seek: bool = False, request_id: str | None = ""):
        from foxglove.websocket import PlaybackState, PlaybackStatus

        if self.now >= self.end and not self.playing:
            status = PlaybackStatus.Ended
        else:
            status = PlaybackStatus.Playing if self.playing else PlaybackStatus.Paused
        return PlaybackState(
            status=status,
            current_time=self.now,
            playback_speed=self.speed,
            did_seek=did_seek,
            request_id=request_id,
        )

    def _seek(self, t: int) -> None:
        """Jump to ``t``; the latched topics' newest messages up to ``t`` go out again."""
        self.now = t
        self.next = bisect.bisect_right(self.times, t)
        self._send_latched(self.latched)
        self.server.broadcast_time(t)

    def _send_latched(self, topics) -> None:
        """Send the newest message up to now of each of ``topics``.

        Its first one when none is due yet.
        """
        newest = {}
        for m in self.messages[: max(self.next, 1)]:
            if m.topic in topics:
                newest[m.topic] = m
        for topic in topics:
            if topic not in newest:
                first = next((m for m in self.messages if m.topic == topic), None)
                if first is not None:
                    newest[topic] = first
        for m in newest.values():
            self.channels[m.topic].log(m.data, log_time=m.log_time)

    # ------------------------------------------------------------------ playback (the caller's
    # thread)
    def step(self, wall_dt: float) -> bool:
        """Advance playback by ``wall_dt`` s of wall time; send what became due.

        False once it has ended.
        """
        with self._lock:
            if self._resend:
                self._send_latched(self._resend)
                self._resend = set()
            if not self.playing:
                return True
            self.now = min(self.end, self.now + round(wall_dt * self.speed * 1e9))
            while self.next < len(self.messages) and self.messages[self.next].log_time <= self.now:
                m = self.messages[self.next]
                self.channels[m.topic].log(m.data, log_time=m.log_time)
                self.next += 1
            self.server.broadcast_time(self.now)
            if self.now >= self.end:
                if self.loop:
                    self._seek(self.start)
                else:
                    self.playing = False
                    self.server.broadcast_playback_state(self._state())
                    return False
            return True

    def serve(self) -> None:
        last = time.monotonic()
        while not self._stop.wait(TICK):
            now = time.monotonic()
            self.step(now - last)
            last = now

    def stop(self) -> None:
        self._stop.set()
        self.server.stop()
