"""bag_tools.recover on files torn at any byte: the complete records are kept, nothing raises."""

from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer

from geograsp_recorder.bag_tools import recover


def test_a_file_torn_at_any_byte_recovers_its_complete_messages(tmp_path):
    """A file torn at any byte recovers its complete messages.

    Pass: an MCAP of 60 messages in small chunks (each followed by its message-index records), cut
    at every 3rd byte of its second half, recovers without an exception: the copy reads back, holds
    at most the 60 messages, never fewer as the cut moves later, and all 60 once only the summary
    is lost. (A cut inside a message-index record used to escape as struct.error.)
    """
    full = tmp_path / "full.mcap"
    with full.open("wb") as f:
        writer = Writer(f, chunk_size=400, compression=CompressionType.NONE)
        writer.start(profile="ros2", library="test")
        schema = writer.register_schema("std_msgs/msg/Float64", "ros2msg", b"float64 data")
        channel = writer.register_channel("/x", "cdr", schema)
        for i in range(60):
            writer.add_message(
                channel, log_time=i * 1000, data=bytes(16), publish_time=i * 1000, sequence=i
            )
        writer.finish()
    data = full.read_bytes()
    previous = 0
    for cut in range(len(data) // 2, len(data), 3):
        torn = tmp_path / "torn.mcap"
        torn.write_bytes(data[:cut])
        copied, _ = recover(torn, tmp_path / "fixed.mcap")
        with (tmp_path / "fixed.mcap").open("rb") as f:
            assert sum(1 for _ in make_reader(f).iter_messages()) == copied
        assert previous <= copied <= 60
        previous = copied
    assert previous == 60


def test_a_burst_has_no_rate_and_a_stream_has_its_own():
    """A burst has no rate and a stream has its own.

    Pass: 50 messages within 10 ms (the nodes' /parameter_events at start-up) show no rate in
    `inspect` ("-", NaN), not 4900 Hz; 101 messages over 1 s show 100 Hz.
    """
    import math

    from geograsp_recorder.bag_tools import TopicSummary, _rate

    burst = TopicSummary("/parameter_events", "rcl_interfaces/msg/ParameterEvent", 50, 0, 10**7)
    assert math.isnan(burst.rate_hz) and _rate(burst.rate_hz) == "-"
    stream = TopicSummary("/joint_states", "sensor_msgs/msg/JointState", 101, 0, 10**9)
    assert stream.rate_hz == 100.0 and _rate(stream.rate_hz) == "100.0"


def test_an_error_without_a_message_is_described():
    """An error without a message is described.

    Pass: mcap's EndOfFile (no message) reads "EndOfFile: the file ends inside a record ...", not
    "EndOfFile: " or "()"; an error with a message keeps it.
    """
    from mcap.exceptions import EndOfFile

    from geograsp_recorder.bag_tools import describe_error

    assert describe_error(EndOfFile()).startswith("EndOfFile: the file ends inside a record")
    assert describe_error(ValueError("bad magic")) == "ValueError: bad magic"
