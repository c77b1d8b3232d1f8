"""Recordings: every published message is in the file, inspect reports it, a killed recording is recovered."""
from __future__ import annotations

import json
import re
import subprocess
from pathlib import Path

import pytest

from geograsp_bringup.cli import main as geograsp
from geograsp_bringup.launch import run_runner
from geograsp_recorder.bag_tools import BagError, recover, summarize

pytestmark = pytest.mark.graph


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    out = tmp_path_factory.mktemp("bag")
    report = out / "report.json"
    result = run_runner(["--duration", "2.5", "--record", str(out / "rec"), "--report", str(report), "--quiet"])
    assert result.returncode in (0, 1), result.output[-2000:]
    return json.loads(report.read_text())


def test_every_published_message_is_recorded(recorded):
    """Pass: for every topic our nodes publish, the file holds exactly as many messages as the publishers
    counted (the recorder is matched before the simulator starts and drains its queues before closing)."""
    summary = summarize(recorded["mcap"])
    in_file = {t.topic: t.count for t in summary.topics}
    for topic, sent in recorded["topic_counts"].items():
        assert in_file.get(topic) == sent, f"{topic}: {in_file.get(topic)} recorded, {sent} published"
    # and the recorder's own accounting (publication sequence numbers) agrees: nothing lost, nothing missed
    drops = summary.metadata["geograsp_drops"]
    assert drops["dropped"] == "none" and drops["sent_before_recording"] == "none", drops


def test_inspect_prints_topics_and_the_grasp_outcome(recorded, capsys):
    assert geograsp(["inspect", str(Path(recorded["mcap"]).parent)]) == 0
    text = capsys.readouterr().out
    assert "/joint_states" in text and "sensor_msgs/msg/JointState" in text
    assert "grasp:" in text and "metadata geograsp" in text


def test_a_torn_recording_is_recovered(recorded, tmp_path):
    """Pass: a file cut at two thirds (a recorder killed mid-write) is refused by the seeking reader with a
    pointer to recover; recover copies every complete chunk into a finalised file that reads back."""
    data = Path(recorded["mcap"]).read_bytes()
    torn = tmp_path / "torn.mcap"
    torn.write_bytes(data[: len(data) * 2 // 3])
    with pytest.raises(BagError, match="recover"):
        summarize(torn)
    copied, stopped = recover(torn, tmp_path / "fixed.mcap")
    assert stopped is not None and copied > 1000
    fixed = summarize(tmp_path / "fixed.mcap")
    assert fixed.message_count == copied


def test_both_independent_readers_decode_every_message_alike(recorded):
    """Pass: the rosbags library (reading the bag folder and its metadata.yaml) and the mcap reader with the
    mcap-ros2-support decoder both decode every message; per topic they see the same number of messages,
    and the joint states and grasp status carry the same values in both."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    bag = Path(recorded["mcap"]).parent
    ours: dict[str, list] = {}
    with open(recorded["mcap"], "rb") as f:
        for _schema, channel, _message, decoded in make_reader(f, decoder_factories=[DecoderFactory()]) \
                .iter_decoded_messages():
            ours.setdefault(channel.topic, []).append(decoded)
    theirs: dict[str, list] = {}
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        for connection, _t, raw in reader.messages():
            theirs.setdefault(connection.topic, []).append(reader.deserialize(raw, connection.msgtype))
    assert {t: len(v) for t, v in ours.items()} == {t: len(v) for t, v in theirs.items()}
    for a, b in zip(ours["/joint_states"], theirs["/joint_states"]):
        assert list(a.name) == list(b.name) and list(a.position) == list(b.position)
    for a, b in zip(ours["/grasp/status"], theirs["/grasp/status"]):
        assert a.state_name == b.state_name and a.result == b.result


FOXGLOVE_READER = Path(__file__).resolve().parent.parent / "tools" / "foxglove_reader" / "read.mjs"


def _read_as_foxglove(path) -> tuple[int, dict]:
    result = subprocess.run(["node", str(FOXGLOVE_READER), str(path)], capture_output=True, text=True, timeout=120)
    assert result.stdout, result.stderr
    return result.returncode, json.loads(result.stdout)


def test_foxglove_parses_every_schema_and_decodes_every_message(recorded):
    """Pass: Foxglove's own reader (@mcap/core, @foxglove/rosmsg with ros2: true,
    @foxglove/rosmsg2-serialization) parses every schema of a real recording and decodes every message, as
    many per topic as the mcap reader finds."""
    code, report = _read_as_foxglove(recorded["mcap"])
    broken = {name: why for name, why in report["schemas"].items() if why != "ok"}
    errors = {topic: entry for topic, entry in report["topics"].items() if entry["errors"]}
    assert code == 0 and not broken and not errors, (broken, errors)
    summary = summarize(recorded["mcap"])
    # (a channel may exist without messages, e.g. /parameter_events: compare the topics that have some)
    assert ({t.topic: t.count for t in summary.topics if t.count}
            == {t: e["decoded"] for t, e in report["topics"].items() if e["decoded"]})


def test_recover_repairs_the_schemas_of_recordings_made_before_rosbag2_spelling(recorded, tmp_path):
    """Pass: a recording whose schemas name their dependencies 'MSG: pkg/msg/Type' (as geograsp wrote them
    before) is refused by Foxglove's parser; geograsp recover writes a copy that it reads whole."""
    from mcap.reader import make_reader
    from mcap.writer import Writer

    old = tmp_path / "old.mcap"
    with open(recorded["mcap"], "rb") as src, old.open("wb") as dst:
        writer = Writer(dst)
        writer.start(profile="ros2", library="old geograsp")
        schemas, channels = {}, {}
        for schema, channel, message in make_reader(src).iter_messages():
            if schema.id not in schemas:
                text = re.sub(r"^MSG: (\w+)/(\w+)$", r"MSG: \1/msg/\2", schema.data.decode(), flags=re.M)
                schemas[schema.id] = writer.register_schema(schema.name, schema.encoding, text.encode())
            if channel.id not in channels:
                channels[channel.id] = writer.register_channel(channel.topic, channel.message_encoding,
                                                               schemas[schema.id], channel.metadata)
            writer.add_message(channels[channel.id], message.log_time, message.data, message.publish_time,
                               message.sequence)
        writer.finish()
    code, report = _read_as_foxglove(old)
    assert code == 1 and "Expected 1 top level type definition" in report["schemas"]["sensor_msgs/msg/JointState"]
    assert geograsp(["recover", str(old), "--out", str(tmp_path / "fixed.mcap")]) == 0
    code, report = _read_as_foxglove(tmp_path / "fixed.mcap")
    assert code == 0 and set(report["schemas"].values()) == {"ok"}


def test_plot_writes_the_figures(recorded, tmp_path, capsys):
    """Pass: `geograsp plot` writes the six PNGs (each a real image) and reports its progress."""
    assert geograsp(["plot", str(Path(recorded["mcap"]).parent), "--out", str(tmp_path)]) == 0
    names = {p.name for p in tmp_path.glob("*.png")}
    assert names == {"grasp_z.png", "grasp_xy.png", "joints.png", "ir.png", "estimator_error.png", "cycle_times.png"}
    assert all((tmp_path / n).stat().st_size > 5000 for n in names)
    assert "read" in capsys.readouterr().err
