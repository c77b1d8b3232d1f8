"""Recordings: every message is in the file, inspect reports it, a killed one recovers."""

from __future__ import annotations

import json
import re
import subprocess
from pathlib import Path

import numpy as np
import pytest

from geograsp_bringup.cli import main as geograsp
from geograsp_bringup.launch import run_runner
from geograsp_recorder.bag_tools import BagError, recover, summarize

REPO = Path(__file__).resolve().parent.parent
pytestmark = pytest.mark.graph


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    out = tmp_path_factory.mktemp("bag")
    report = out / "report.json"
    result = run_runner(
        ["--duration", "2.5", "--record", str(out / "rec"), "--report", str(report), "--quiet"]
    )
    assert result.returncode in (0, 1), result.output[-2000:]
    return json.loads(report.read_text())


def test_every_published_message_is_recorded(recorded):
    """Every published message is recorded.

    Pass: for every topic our nodes publish, the file holds exactly as many messages as the
    publishers counted (the recorder is matched before the simulator starts and drains its queues
    before closing).
    """
    summary = summarize(recorded["mcap"])
    in_file = {t.topic: t.count for t in summary.topics}
    for topic, sent in recorded["topic_counts"].items():
        assert (
            in_file.get(topic) == sent
        ), f"{topic}: {in_file.get(topic)} recorded, {sent} published"
    # and the recorder's own accounting (publication sequence numbers) agrees: nothing lost,
    # nothing missed
    drops = summary.metadata["geograsp_drops"]
    assert drops["dropped"] == "none" and drops["sent_before_recording"] == "none", drops


def test_a_recording_is_on_one_clock(recorded):
    """A recording is on one clock.

    Pass: every message of a 2.5 s run, /rosout and /parameter_events included (their stamps are
    the nodes' wall clock), is logged within the simulated 0-2.5 s; /rosout holds the nodes' logs;
    metadata.yaml gives the same span (starting at 0, a duration over 2 s), not 0 or 57 years.
    """
    import yaml

    summary = summarize(recorded["mcap"])
    spans = {t.topic: (t.first_ns, t.last_ns) for t in summary.topics}
    assert "/rosout" in spans and "/parameter_events" in spans
    for topic, (first, last) in spans.items():
        assert 0 <= first <= last <= 2_500_000_000, (topic, first, last)
    info = yaml.safe_load((Path(recorded["mcap"]).parent / "metadata.yaml").read_text())
    info = info["rosbag2_bagfile_information"]
    assert info["starting_time"]["nanoseconds_since_epoch"] == 0
    assert 2_000_000_000 < info["duration"]["nanoseconds"] <= 2_500_000_000


def test_inspect_prints_topics_and_the_grasp_outcome(recorded, capsys):
    assert geograsp(["inspect", str(Path(recorded["mcap"]).parent)]) == 0
    text = capsys.readouterr().out
    assert "/joint_states" in text and "sensor_msgs/msg/JointState" in text
    assert "grasp:" in text and "metadata geograsp" in text


def test_a_torn_recording_is_recovered(recorded, tmp_path):
    """A torn recording is recovered.

    Pass: a file cut at two thirds (a recorder killed mid-write) is refused by the seeking reader
    with a pointer to recover; recover copies every complete chunk into a finalised file that reads
    back.
    """
    data = Path(recorded["mcap"]).read_bytes()
    torn = tmp_path / "torn.mcap"
    torn.write_bytes(data[: len(data) * 2 // 3])
    with pytest.raises(BagError, match="recover"):
        summarize(torn)
    copied, stopped = recover(torn, tmp_path / "fixed.mcap")
    assert stopped is not None and copied > 1000
    fixed = summarize(tmp_path / "fixed.mcap")
    assert fixed.message_count == copied


def test_every_tool_refuses_a_torn_recording_clearly_and_reads_it_once_recovered(
    recorded, tmp_path, capsys
):
    """Every tool refuses a torn recording clearly and reads it once recovered.

    Pass: on a bag folder whose file was cut at a sixth, `plot` and `render` exit 2 with the
    reason and `geograsp recover FILE`, no traceback; after `geograsp recover FILE` (which writes
    NAME_recovered.mcap beside it) the same folder gives the recovered file to `inspect` and
    `plot`; a recovered file too short to plot is refused with the reason, not an IndexError.
    """
    from geograsp_bringup.cli import main as geograsp

    data = Path(recorded["mcap"]).read_bytes()
    bag = tmp_path / "bag"
    bag.mkdir()
    torn = bag / "run.mcap"
    torn.write_bytes(data[: len(data) // 6])
    for argv in (
        ["plot", str(bag), "--out", str(tmp_path / "p")],
        ["render", str(bag), "--out", str(tmp_path / "c.gif")],
    ):
        code = geograsp(argv)
        err = capsys.readouterr().err
        assert code == 2 and f"geograsp recover {torn}" in err and "Traceback" not in err, err
    assert geograsp(["recover", str(torn)]) == 0
    capsys.readouterr()
    assert geograsp(["inspect", str(bag)]) == 0
    assert "run_recovered.mcap" in capsys.readouterr().out
    assert geograsp(["plot", str(bag), "--out", str(tmp_path / "plots")]) == 0
    short = tmp_path / "short.mcap"
    short.write_bytes(data[:20_000])
    recover(short, tmp_path / "short_fixed.mcap")
    capsys.readouterr()
    fixed = str(tmp_path / "short_fixed.mcap")
    assert geograsp(["plot", fixed, "--out", str(tmp_path / "q")]) == 2
    err = capsys.readouterr().err
    assert "too short to plot" in err and "Traceback" not in err, err


def test_both_independent_readers_decode_every_message_alike(recorded):
    """Both independent readers decode every message alike.

    Pass: the rosbags library (reading the bag folder and its metadata.yaml) and the mcap reader
    with the mcap-ros2-support decoder both decode every message; per topic they see the same
    number of messages, and the joint states and grasp status carry the same values in both.
    """
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    bag = Path(recorded["mcap"]).parent
    ours: dict[str, list] = {}
    with open(recorded["mcap"], "rb") as f:
        for _schema, channel, _message, decoded in make_reader(
            f, decoder_factories=[DecoderFactory()]
        ).iter_decoded_messages():
            ours.setdefault(channel.topic, []).append(decoded)
    theirs: dict[str, list] = {}
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        for connection, _t, raw in reader.messages():
            theirs.setdefault(connection.topic, []).append(
                reader.deserialize(raw, connection.msgtype)
            )
    assert {t: len(v) for t, v in ours.items()} == {t: len(v) for t, v in theirs.items()}
    for a, b in zip(ours["/joint_states"], theirs["/joint_states"]):
        assert list(a.name) == list(b.name) and list(a.position) == list(b.position)
    for a, b in zip(ours["/grasp/status"], theirs["/grasp/status"]):
        assert a.state_name == b.state_name and a.result == b.result


FOXGLOVE_READER = Path(__file__).resolve().parent.parent / "tools" / "foxglove_reader" / "read.mjs"


def _read_as_foxglove(path) -> tuple[int, dict]:
    result = subprocess.run(
        ["node", str(FOXGLOVE_READER), str(path)], capture_output=True, text=True, timeout=120
    )
    assert result.stdout, result.stderr
    return result.returncode, json.loads(result.stdout)


def test_foxglove_parses_every_schema_and_decodes_every_message(recorded):
    """Foxglove parses every schema and decodes every message.

    Pass: Foxglove's own reader (@mcap/core, @foxglove/rosmsg with ros2: true,
    @foxglove/rosmsg2-serialization) parses every schema of a real recording and decodes every
    message, as many per topic as the mcap reader finds.
    """
    code, report = _read_as_foxglove(recorded["mcap"])
    broken = {name: why for name, why in report["schemas"].items() if why != "ok"}
    errors = {topic: entry for topic, entry in report["topics"].items() if entry["errors"]}
    assert code == 0 and not broken and not errors, (broken, errors)
    summary = summarize(recorded["mcap"])
    # (a channel may exist without messages, e.g. /parameter_events: compare the topics that have
    # some)
    assert {t.topic: t.count for t in summary.topics if t.count} == {
        t: e["decoded"] for t, e in report["topics"].items() if e["decoded"]
    }


def test_recover_repairs_the_schemas_of_recordings_made_before_rosbag2_spelling(
    recorded, tmp_path
):
    """Recover repairs the schemas of recordings made before rosbag2 spelling.

    Pass: a recording whose schemas name their dependencies 'MSG: pkg/msg/Type' (as geograsp wrote
    them before) is refused by Foxglove's parser; geograsp recover writes a copy that it reads
    whole.
    """
    from mcap.reader import make_reader
    from mcap.writer import Writer

    old = tmp_path / "old.mcap"
    with open(recorded["mcap"], "rb") as src, old.open("wb") as dst:
        writer = Writer(dst)
        writer.start(profile="ros2", library="old geograsp")
        schemas, channels = {}, {}
        for schema, channel, message in make_reader(src).iter_messages():
            if schema.id not in schemas:
                text = re.sub(
                    r"^MSG: (\w+)/(\w+)$", r"MSG: \1/msg/\2", schema.data.decode(), flags=re.M
                )
                schemas[schema.id] = writer.register_schema(
                    schema.name, schema.encoding, text.encode()
                )
            if channel.id not in channels:
                channels[channel.id] = writer.register_channel(
                    channel.topic, channel.message_encoding, schemas[schema.id], channel.metadata
                )
            writer.add_message(
                channels[channel.id],
                message.log_time,
                message.data,
                message.publish_time,
                message.sequence,
            )
        writer.finish()
    code, report = _read_as_foxglove(old)
    assert (
        code == 1
        and "Expected 1 top level type definition"
        in report["schemas"]["sensor_msgs/msg/JointState"]
    )
    assert geograsp(["recover", str(old), "--out", str(tmp_path / "fixed.mcap")]) == 0
    code, report = _read_as_foxglove(tmp_path / "fixed.mcap")
    assert code == 0 and set(report["schemas"].values()) == {"ok"}


def test_plot_writes_the_figures(recorded, tmp_path, capsys):
    """Pass: `geograsp plot` writes the six PNGs (each a real image) and reports its progress."""
    assert geograsp(["plot", str(Path(recorded["mcap"]).parent), "--out", str(tmp_path)]) == 0
    names = {p.name for p in tmp_path.glob("*.png")}
    assert names == {
        "grasp_z.png",
        "grasp_xy.png",
        "joints.png",
        "ir.png",
        "estimator_error.png",
        "cycle_times.png",
    }
    assert all((tmp_path / n).stat().st_size > 5000 for n in names)
    assert "read" in capsys.readouterr().err


def test_the_recording_holds_the_robot_and_a_transform_tree_that_places_every_link_as_simulated(
    recorded,
):
    """The recording holds the robot and a transform tree that places every link as simulated.

    Pass (lockstep): a recording of the default run holds /robot_description (the URDF the
    simulator loaded, latched, one message) and a transform tree (/tf_static once, /tf at 100 Hz of
    simulated time) that reaches every link of that URDF, and the object, from ``base``. At every
    20 ms stamp where /tf and /joint_states meet, each link's pose composed down the tree equals
    the pose PyBullet gives that link with the recorded joint positions within 1e-6 m and 1e-6 rad.
    """
    import xml.etree.ElementTree as ET

    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    from geograsp_core.arm_model import load_arm_model
    from geograsp_core.scenario import load_scenario
    from geograsp_core.transforms import quaternion_to_matrix
    from sarcos_sim.cell import SarcosCell
    from sarcos_sim.transform_tree import compose

    mcap = recorded["mcap"]
    tf, static, joints, descriptions = {}, {}, {}, []
    with open(mcap, "rb") as f:
        for _, channel, message, msg in make_reader(
            f, decoder_factories=[DecoderFactory()]
        ).iter_decoded_messages(
            topics=["/tf", "/tf_static", "/joint_states", "/robot_description"]
        ):
            if channel.topic == "/robot_description":
                descriptions.append(msg.data)
                continue
            if channel.topic == "/joint_states":
                joints[msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec] = (
                    list(msg.name),
                    list(msg.position),
                )
                continue
            for t in msg.transforms:
                T = np.eye(4)
                r, p = t.transform.rotation, t.transform.translation
                T[:3, :3] = quaternion_to_matrix(r.x, r.y, r.z, r.w)
                T[:3, 3] = (p.x, p.y, p.z)
                stamp = t.header.stamp.sec * 10**9 + t.header.stamp.nanosec
                target = static if channel.topic == "/tf_static" else tf.setdefault(stamp, {})
                target[t.child_frame_id] = (t.header.frame_id, T)
    assert len(descriptions) == 1
    urdf_links = {link.get("name") for link in ET.fromstring(descriptions[0]).iter("link")}
    stamps = sorted(tf)
    assert len(stamps) >= 240 and all(
        b - a == 10_000_000 for a, b in zip(stamps, stamps[1:])
    ), stamps[:5]

    scenario = load_scenario(REPO / "config" / "scenarios" / "parabola.yaml")
    arm = load_arm_model()
    cell = SarcosCell(arm, scenario.object, scenario.motion)
    checked, worst = 0, 0.0
    try:
        for stamp in stamps:
            if stamp not in joints or stamp % 20_000_000:
                continue
            names, position = joints[stamp]
            frames = {**static, **tf[stamp]}
            poses = compose(
                [(parent, child) for child, (parent, _) in frames.items()],
                {child: T for child, (_, T) in frames.items()},
                "base",
            )
            assert urdf_links | {"object"} <= set(poses), (urdf_links | {"object"}) - set(poses)
            q = [position[names.index(n)] for n in arm.joint_names]
            fingers = [position[names.index(n)] for n in arm.hand.finger_joint_names]
            cell.place_joints(q, fingers)
            for link, T in cell.link_frames().items():
                got = poses[link]
                worst = max(
                    worst,
                    float(np.max(np.abs(got[:3, 3] - T[:3, 3]))),
                    float(np.max(np.abs(got[:3, :3] - T[:3, :3]))),
                )
            checked += 1
    finally:
        cell.close()
    assert checked >= 100, checked
    print(f"{checked} stamps checked; worst link pose difference {worst:.2e}")
    assert worst <= 1e-6, worst


def test_render_writes_a_gif_with_the_expected_frames_and_a_picture_in_the_first(
    recorded, tmp_path, capsys
):
    """Render writes a gif with the expected frames and a picture in the first.

    Pass: `geograsp render --fps 10 --width 320 --height 240 --end 1.0` writes a GIF of 11 frames
    (0 to 1 s at 10 fps) of 320x240 px, reports the count, shows a progress bar on stderr, and its
    first frame is not blank: it holds the overlay bar and the arm's grey among many distinct
    colours.
    """
    from PIL import Image

    out = tmp_path / "clip.gif"
    assert (
        geograsp(
            [
                "render",
                recorded["mcap"],
                "--out",
                str(out),
                "--fps",
                "10",
                "--width",
                "320",
                "--height",
                "240",
                "--end",
                "1.0",
            ]
        )
        == 0
    )
    captured = capsys.readouterr()
    assert "11 frames" in captured.out and "rendering [" in captured.err
    with Image.open(out) as clip:
        assert clip.size == (320, 240) and clip.n_frames == 11
        clip.seek(0)
        first = np.asarray(clip.convert("RGB"))
    assert len(np.unique(first.reshape(-1, 3), axis=0)) > 50
    assert first[:20].mean() < 80 and first[30:].std() > 10  # the dark overlay bar, then a scene


def test_render_writes_an_mp4_that_ffmpeg_reads_back(recorded, tmp_path):
    """Render writes an mp4 that ffmpeg reads back.

    Pass: an MP4 clip reads back (imageio-ffmpeg) with the requested size, frame rate and frame
    count.
    """
    import imageio_ffmpeg

    out = tmp_path / "clip.mp4"
    assert (
        geograsp(
            [
                "render",
                recorded["mcap"],
                "--out",
                str(out),
                "--fps",
                "20",
                "--width",
                "320",
                "--height",
                "240",
                "--start",
                "0.5",
                "--end",
                "1.0",
            ]
        )
        == 0
    )
    frames = imageio_ffmpeg.read_frames(str(out))
    meta = next(frames)
    assert tuple(meta["size"]) == (320, 240) and meta["fps"] == 20
    assert sum(1 for _ in frames) == 11


@pytest.mark.parametrize(
    "args, words",
    [
        (["--out", "clip.avi"], ".gif or .mp4"),
        (["--out", "clip.gif", "--fps", "0"], "fps"),
        (["--out", "clip.gif", "--start", "100"], "past the recording's end"),
    ],
)
def test_render_refuses_bad_options_naming_them(recorded, tmp_path, capsys, args, words):
    """Pass: a bad option exits 2 with a message naming it, and writes no clip."""
    args = [a if not a.startswith("clip") else str(tmp_path / a) for a in args]
    assert geograsp(["render", recorded["mcap"], *args]) == 2
    assert words in capsys.readouterr().err
    assert not list(tmp_path.iterdir())


def _walk(layout_node, out: list[str]) -> None:
    if isinstance(layout_node, str):
        out.append(layout_node)
    else:
        _walk(layout_node["first"], out)
        _walk(layout_node["second"], out)


def _field(msg, path: str):
    """Return the value at Foxglove message path ``path`` (``a.b[:].c[0]``) of ``msg``.

    ``[:]`` takes the first element; AttributeError / IndexError when the path does not exist.
    """
    for part in path.split("."):
        name, _, rest = part.partition("[")
        msg = getattr(msg, name)
        for index in (rest.rstrip("]").split("][") if rest else []):
            msg = msg[0 if index == ":" else int(index)]
    return msg


def test_the_foxglove_layout_shows_topics_and_fields_a_recording_has(recorded):
    """The foxglove layout shows topics and fields a recording has.

    Pass: docs/foxglove_layout.json is a Foxglove layout (every panel of its tree is configured; a
    3D panel following ``base``), and every topic it shows, and every message path its plots, state
    transitions and message panels read, exists in a recording of the default run, with a value.
    """
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    layout = json.loads((REPO / "docs" / "foxglove_layout.json").read_text())
    panels: list[str] = []
    _walk(layout["layout"], panels)
    assert set(panels) == set(layout["configById"]), set(panels) ^ set(layout["configById"])
    three_d = [layout["configById"][p] for p in panels if p.startswith("3D!")]
    assert three_d and three_d[0]["followTf"] == "base"
    paths = [
        entry["value"]
        for config in layout["configById"].values()
        for entry in config.get("paths", [])
    ]
    paths += [
        config["topicPath"] for config in layout["configById"].values() if "topicPath" in config
    ]
    topics = {path.split(".", 1)[0] for path in paths} | set(three_d[0]["topics"])
    first = {}
    with open(recorded["mcap"], "rb") as f:
        for _, channel, _, msg in make_reader(
            f, decoder_factories=[DecoderFactory()]
        ).iter_decoded_messages(topics=sorted(topics)):
            first.setdefault(channel.topic, msg)
    assert topics <= set(first), topics - set(first)
    for path in paths:
        topic, field = path.split(".", 1)
        value = _field(
            first[topic] if topic != "/ir/proximity" else next_with_samples(recorded, topic), field
        )
        assert value is not None, path


def next_with_samples(recorded, topic: str):
    """Return the first message on ``topic`` that carries samples (an IR frame can be empty)."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    with open(recorded["mcap"], "rb") as f:
        for _, _, _, msg in make_reader(
            f, decoder_factories=[DecoderFactory()]
        ).iter_decoded_messages(topics=[topic]):
            if msg.samples:
                return msg
    raise AssertionError(f"{topic}: no message with samples")


def test_view_serves_a_recording_that_foxglove_decodes(recorded):
    """View serves a recording that foxglove decodes.

    Pass: `geograsp view BAG --port P --loop` serves the recording; Foxglove's own WebSocket client
    lists its channels, decodes /tf, /controller/scene and the latched /robot_description and
    /sim/scene (sent to a client that subscribes late), and the server offers time and playback
    control, its time within the recording's simulated span.
    """
    import socket
    import sys

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    view = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "geograsp_bringup.cli",
            "view",
            recorded["mcap"],
            "--port",
            str(port),
            "--loop",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    try:
        lines = []
        while not lines or "serving" not in lines[-1]:
            lines.append(view.stdout.readline())
            assert lines[-1], "".join(lines)  # it ended without serving
        client = subprocess.run(
            [
                "node",
                str(REPO / "tools" / "foxglove_reader" / "live.mjs"),
                f"ws://localhost:{port}",
                "3",
                "/tf",
                "/controller/scene",
                "/robot_description",
                "/sim/scene",
            ],
            capture_output=True,
            text=True,
            timeout=60,
        )
    finally:
        view.terminate()
        view.wait(10)
    seen = json.loads(client.stdout.strip().splitlines()[-1])
    assert not seen["errors"], seen["errors"]
    for topic in ("/tf", "/controller/scene", "/robot_description", "/sim/scene"):
        assert seen["topics"][topic]["decoded"] >= 1, seen["topics"]
    assert {"time", "playbackControl"} <= set(seen["server"]["capabilities"])
    assert 0 <= seen["time"] <= 3_000_000_000, seen["time"]


def test_view_plays_pauses_and_seeks_as_foxglove_asks(recorded):
    """View plays pauses and seeks as foxglove asks.

    Pass: the player answers Foxglove's playback requests: pause holds the time, a seek to 1 s
    lands there (did_seek) with the messages before it counted as sent, play moves on at the
    requested speed (0.5 s of wall time at speed 2 advances 1 s), and at the end it stops and
    reports Ended.
    """
    from types import SimpleNamespace

    from foxglove.websocket import PlaybackCommand, PlaybackStatus

    from geograsp_recorder.bag_view import BagPlayer

    player = BagPlayer(recorded["mcap"], port=0)
    try:

        def ask(command, seek=None, speed=1.0):
            return player.on_playback_control_request(
                SimpleNamespace(
                    playback_command=command, playback_speed=speed, seek_time=seek, request_id="r"
                )
            )

        state = ask(PlaybackCommand.Pause)
        assert state.status == PlaybackStatus.Paused
        held = player.now
        player.step(0.5)
        assert player.now == held
        target = player.start + 1_000_000_000
        state = ask(PlaybackCommand.Pause, seek=target)
        assert state.did_seek and player.now == target and state.request_id == "r"
        assert all(m.log_time <= target for m in player.messages[: player.next])
        assert player.messages[player.next].log_time > target
        ask(PlaybackCommand.Play, speed=2.0)
        player.step(0.5)
        assert player.now == target + 1_000_000_000
        while player.step(1.0):
            pass
        assert player.now == player.end and player.next == len(player.messages)
        assert player._state().status == PlaybackStatus.Ended
    finally:
        player.stop()
