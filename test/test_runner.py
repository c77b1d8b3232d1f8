"""run.py end to end: every node starts, the topics carry messages, everything stops with exit 0.

Bad input gives a clear error before any node starts; parallel runs never hear each other. The
default run, the same with one process per node and a namespaced one are each made once and
shared by the tests of this module (faults: test_runner_faults.py; the live view:
test_live_view.py).
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from geograsp_bringup.launch import run_runner, wait_for
from geograsp_core.arm_model import load_arm_model
from geograsp_core.scenario import load_scenario
from geograsp_evaluation.trial import TrialConfig, run_trial
from geograsp_testing.runner import RunPy, children

REPO = Path(__file__).resolve().parent.parent
REQUIRED_TOPICS = (
    "/clock",
    "/joint_states",
    "/sarcos/joint_command",
    "/optotrak/markers",
    "/optotrak/object_pose",
    "/ir/proximity",
    "/ir/object_pose",
    "/grasp/status",
    "/controller/desired_pose",
    "/controller/diagnostics",
    "/sim/object_truth",
    "/sim/ground_truth",
    "/recorder/progress",
)
NODES = ("recorder", "geograsp_controller", "ir_proximity", "optotrak_bridge", "sarcos_sim")

pytestmark = pytest.mark.graph


def _recorded_run(folder: Path, *args: str) -> dict:
    """Run run.py on the default scenario with recording on; return its report."""
    report = folder / "report.json"
    result = run_runner(
        ["--record", str(folder / "rec"), "--report", str(report), "--quiet", *args],
        timeout=300,
    )
    assert result.returncode == 0, result.output[-3000:]
    data = json.loads(report.read_text())
    data["output"] = result.output
    return data


@pytest.fixture(scope="module")
def composed_run(tmp_path_factory) -> dict:
    """Run the default scenario composed (the default layout), 3 s, recorded and rendered."""
    return _recorded_run(tmp_path_factory.mktemp("composed"), "--duration", "3", "--render")


@pytest.fixture(scope="module")
def separate_run(tmp_path_factory) -> dict:
    """Run the same with one process per node."""
    return _recorded_run(tmp_path_factory.mktemp("separate"), "--duration", "3", "--no-compose")


@pytest.fixture(scope="module")
def namespaced_run(tmp_path_factory) -> dict:
    """Run under /cell1 with a remapped e-stop, another seed and the controller at 1 kHz."""
    return _recorded_run(
        tmp_path_factory.mktemp("namespaced"),
        "--duration",
        "2.5",
        "--namespace",
        "/cell1",
        "--remap",
        "estop:=/operator/estop",
        "--seed",
        "8",
        "--param",
        "geograsp_controller:control_rate=1000",
    )


def _payloads(mcap: str, topic: str, until_ns: int) -> list[bytes]:
    """Return the serialized payloads on ``topic`` logged up to ``until_ns``, in file order."""
    from mcap.reader import make_reader

    with open(mcap, "rb") as f:
        return [
            message.data
            for _schema, _channel, message in make_reader(f).iter_messages(
                topics=[topic], log_time_order=False
            )
            if message.log_time <= until_ns
        ]


def _tracker_samples(mcap: str, topic: str, until_ns: int) -> dict[int, tuple]:
    """Return the valid OPTOTRAK samples on ``topic`` up to ``until_ns``: stamp -> position."""
    from grasp_msgs.msg import ObjectPoseFrame
    from rclpy.serialization import deserialize_message

    from geograsp_ros.stamps import to_ns

    samples = {}
    for payload in _payloads(mcap, topic, until_ns):
        for sample in deserialize_message(payload, ObjectPoseFrame).samples:
            if sample.valid:
                p = sample.position
                samples[to_ns(sample.stamp)] = (p.x, p.y, p.z)
    return samples


def test_full_graph_grasps_records_and_stops_cleanly(composed_run):
    """Full graph grasps records and stops cleanly.

    Pass: `run.py --duration 3 --render` on the default scenario (composed: the cell and the
    controller with the recorder in two processes) grasps the ball (exit 0, result SUCCESS,
    contact position error under 2 cm, as in the scenario tests: the 5 mm goal is the benchmark's;
    through a loaded graph it ranges 4-12 mm), every node exits 0, every documented topic carried
    messages (counted by its publisher and found in the MCAP recording), the report names the
    recording, and a clip of the run (25 frames per simulated second) lies next to it. The
    in-process trial of the scenario and seed has the same transitions at the same simulated times
    and the same contact errors to 1e-9 (lockstep: the graph differs from it only in transport),
    and the report names the controller that drove the grasp as the trial does.
    """
    data = composed_run
    assert data["success"] and data["result"] == "SUCCESS"
    trial = run_trial(
        load_scenario(REPO / "config/scenarios/parabola.yaml"),
        seed=1,
        config=TrialConfig(duration=3.0),
        arm=load_arm_model(),
    )
    assert [tuple(t) for t in data["transitions"]] == [tuple(t) for t in trial.transitions]
    assert data["controller"] == "geometric-quintic"
    assert data["controller_used"] == trial.controller_used  # e.g. "(tangential cubic)" noted
    for key, value in (
        ("position_error_m", trial.position_error),
        ("velocity_error_mps", trial.velocity_error),
        ("acceleration_error_mps2", trial.acceleration_error),
    ):
        assert data[key] == pytest.approx(value, rel=1e-9, abs=1e-9), key
    from PIL import Image

    from geograsp_recorder.bag_render import read_recording

    stamps = read_recording(data["mcap"]).joint_stamps  # --render: the recorded span at 25 fps
    with Image.open(data["clip"]) as clip:
        assert Path(data["clip"]).parent == Path(data["mcap"]).parent
        assert clip.n_frames == (stamps[-1] - stamps[0]) // 40_000_000 + 1 >= 74
    assert data["position_error_m"] < 0.02
    assert data["states"][-4:] == ["DYNAMIC_GRASP", "CLOSING_HAND", "CARRY_HOME", "END"]
    assert set(data["exit_codes"]) == set(NODES)
    assert all(code == 0 for code in data["exit_codes"].values()), data["exit_codes"]
    for topic in REQUIRED_TOPICS:
        assert (
            data["topic_counts"].get(topic, 0) > 0
        ), f"{topic} carried no messages: {data['topic_counts']}"
    assert data["mcap"] and Path(data["mcap"]).is_file()
    from mcap.reader import make_reader

    with open(data["mcap"], "rb") as f:
        summary = make_reader(f).get_summary()
    recorded = {ch.topic for ch in summary.channels.values()}
    assert set(REQUIRED_TOPICS) <= recorded, set(REQUIRED_TOPICS) - recorded
    for stats in data["nodes"].values():
        assert stats["cpu_percent"] >= 0 and stats["rates_hz"]


def test_the_same_seed_gives_the_same_run_in_either_layout_and_another_seed_another(
    composed_run, separate_run, namespaced_run
):
    """The same seed gives the same run in either layout, and another seed another.

    Pass (lockstep): the default run composed (two processes) and with one process per node
    record byte-identical payloads on /sarcos/joint_command, /optotrak/object_pose, /ir/proximity
    and /grasp/status and report the same transitions (composition changes the processes, nothing
    the graph says); in the first simulated second a run with --seed 8 has other OPTOTRAK samples
    at nearly every stamp (the noise comes from the seed); the reports and the recordings'
    metadata carry the seed.
    """
    import importlib.util

    from geograsp_recorder.bag_tools import summarize

    spec = importlib.util.spec_from_file_location("repeat_runs", REPO / "bench" / "repeat_runs.py")
    repeat = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(repeat)
    assert "started cell" in composed_run["output"]
    assert all(f"started {node} " in separate_run["output"] for node in NODES)
    for data, seed in ((composed_run, 1), (separate_run, 1), (namespaced_run, 8)):
        assert data["seed"] == seed
        assert summarize(data["mcap"]).metadata["geograsp_run"]["seed"] == str(seed)
    composed = repeat.payload_hashes(Path(composed_run["mcap"]))
    assert composed == repeat.payload_hashes(Path(separate_run["mcap"])), "layouts differ"
    assert composed_run["transitions"] == separate_run["transitions"]
    # the tracker's 1 kHz samples by their stamps (the frames that carry them follow the control
    # rate: the namespaced run's is 1 kHz)
    second = 1_000_000_000
    seed_1 = _tracker_samples(composed_run["mcap"], "/optotrak/object_pose", second)
    seed_8 = _tracker_samples(namespaced_run["mcap"], "/cell1/optotrak/object_pose", second)
    common = seed_1.keys() & seed_8.keys()
    assert len(common) > 500
    assert sum(seed_1[t] != seed_8[t] for t in common) > 0.9 * len(common)


def test_a_namespaced_graph_grasps_with_every_topic_under_its_namespace(namespaced_run):
    """A namespaced graph grasps with every topic under its namespace.

    Pass (lockstep): `run.py --namespace /cell1 --remap estop:=/operator/estop` with the controller
    at 1 kHz grasps and carries the ball home (exit 0, SUCCESS, one controller cycle per simulated
    millisecond): the runner finds the graph through the nodes' own registrations and endpoints in
    that namespace; the recording holds every documented topic under /cell1 (but /clock, global
    as ROS tools expect) and no graph topic outside it.
    """
    data = namespaced_run
    assert data["result"] == "SUCCESS" and data["states"][-1] == "END", data["states"]
    # at control_rate 1000 Hz, a cycle, a barrier and a command at every physics step
    cycles = data["nodes"]["geograsp_controller"]["cycles"]
    assert abs(cycles - 2500) <= 1, cycles
    from mcap.reader import make_reader

    with open(data["mcap"], "rb") as f:
        recorded = {ch.topic for ch in make_reader(f).get_summary().channels.values()}
    expected = {t if t == "/clock" else "/cell1" + t for t in REQUIRED_TOPICS}
    assert expected <= recorded, expected - recorded
    outside = {
        t
        for t in recorded - {"/clock", "/rosout", "/parameter_events"}
        if not t.startswith("/cell1/")
    }
    assert not outside, outside


def test_inspect_plot_and_render_read_a_namespaced_recording(namespaced_run, tmp_path, capsys):
    """Inspect, plot and render read a namespaced recording.

    Pass: on the /cell1 recording, `geograsp inspect` gives the grasp's SUCCESS from
    /cell1/grasp/status, `geograsp plot` writes its six figures from the namespaced series, and
    `geograsp render` a 320x240 GIF of its first 0.5 s at 4 fps (3 frames) with the arm in it.
    """
    from PIL import Image

    from geograsp_bringup.cli import main as geograsp
    from geograsp_recorder.bag_tools import summarize

    assert summarize(namespaced_run["mcap"]).grasp["result"] == 1  # SUCCESS
    assert geograsp(["plot", namespaced_run["mcap"], "--out", str(tmp_path)]) == 0
    assert len(list(tmp_path.glob("*.png"))) == 6
    clip = tmp_path / "clip.gif"
    args = ["--fps", "4", "--width", "320", "--height", "240", "--end", "0.5"]
    assert geograsp(["render", namespaced_run["mcap"], "--out", str(clip), *args]) == 0
    with Image.open(clip) as gif:
        assert gif.n_frames == 3 and gif.size == (320, 240)
        assert len(gif.convert("RGB").getcolors(1 << 16) or ()) > 8
    capsys.readouterr()


def test_a_malformed_namespace_or_remapping_is_refused_before_any_node_starts():
    """A malformed namespace or remapping is refused before any node starts.

    Pass: `--namespace 1cell` and `--remap estop` exit 2 with a usage error naming the rule, and
    start no node.
    """
    for argv, words in (
        (["--namespace", "1cell"], "not a ROS namespace"),
        (["--remap", "estop"], "FROM:=TO"),
    ):
        result = run_runner(argv, timeout=60)
        assert result.returncode == 2, result.output
        assert words in result.output and "started" not in result.output, result.output


def test_missing_scenario_fails_before_any_node_starts(tmp_path):
    """Pass: exit 2, the message names the file and the shipped scenarios, no node was started."""
    result = run_runner(["--scenario", str(tmp_path / "nope.yaml")], timeout=60)
    assert result.returncode == 2
    assert "nope.yaml" in result.output and "started" not in result.output
    assert "box_conveyor" in result.output and "planar_walk" in result.output


def test_a_graph_that_does_not_connect_in_the_connect_timeout_stops_the_run_with_exit_2():
    """A graph that does not connect in the connect timeout stops the run with exit 2.

    Pass: the controller alone, with no simulator on its domain and ``--connect-timeout 2``: run.py
    exits 2 within 60 s, saying what it waited 2 s for (the graph, or the simulator); the
    controller is stopped, not named as a node that died.
    """
    result = run_runner(
        ["--only", "geograsp_controller", "--no-record", "--connect-timeout", "2"], timeout=60
    )
    assert result.returncode == 2, result.output[-2000:]
    assert (
        "did not connect within 2 s (--connect-timeout)" in result.output
        or "no /sim/status within 2 s" in result.output
    ), result.output[-2000:]
    assert "exited with code" not in result.output, result.output[-2000:]


def test_a_shipped_scenario_is_taken_by_its_name(tmp_path, monkeypatch):
    """A shipped scenario is taken by its name.

    Pass: --scenario box_conveyor and box_conveyor.yaml name config/scenarios/box_conveyor.yaml; a
    file of that name in the working directory comes first; a path is taken as it is.
    """
    from geograsp_bringup.run_options import resolve_scenario

    shipped = REPO / "config" / "scenarios" / "box_conveyor.yaml"
    monkeypatch.chdir(tmp_path)
    assert resolve_scenario("box_conveyor", REPO) == shipped
    assert resolve_scenario("box_conveyor.yaml", REPO) == shipped
    assert resolve_scenario("config/scenarios/box_conveyor.yaml", REPO) == shipped
    (tmp_path / "box_conveyor.yaml").write_text("name: mine\n")
    assert resolve_scenario("box_conveyor.yaml", REPO) == tmp_path / "box_conveyor.yaml"
    assert resolve_scenario(str(tmp_path / "x.yaml"), REPO) == tmp_path / "x.yaml"


def test_malformed_scenario_names_the_key(tmp_path):
    """Malformed scenario names the key.

    Pass: a scenario with a bad grasp surface exits 2 naming the surface, before any node starts.
    """
    bad = tmp_path / "bad.yaml"
    bad.write_text(
        (REPO / "config/scenarios/parabola.yaml")
        .read_text()
        .replace("plane:0,0,1,0.30", "plane:0,0,0,1")
    )
    result = run_runner(["--scenario", str(bad)], timeout=60)
    assert result.returncode == 2
    assert "normal is zero" in result.output and "started" not in result.output


def test_unknown_option_prints_usage_and_exits_2():
    """Pass: argparse's usage line and exit status 2."""
    result = run_runner(["--frobnicate"], timeout=60)
    assert result.returncode == 2 and "usage:" in result.output


def test_parallel_runs_do_not_cross_talk(tmp_path):
    """Parallel runs do not cross talk.

    Pass: a simulator alone (no controller) started next to a full graph receives no joint command,
    and the two runs report different ROS domains.
    """
    full = subprocess.Popen(
        [
            sys.executable,
            str(REPO / "run.py"),
            "--duration",
            "2",
            "--no-record",
            "--quiet",
            "--report",
            str(tmp_path / "full.json"),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    alone = run_runner(
        ["--duration", "2", "--only", "sarcos_sim", "--report", str(tmp_path / "alone.json")],
        timeout=120,
    )
    full_out, _ = full.communicate(timeout=120)
    assert alone.returncode == 0, alone.output[-2000:]
    # two graphs share the 2 cores here, so the full run's grasp may fail (exit 1); it must not
    # error (2)
    assert full.returncode in (0, 1), full_out[-2000:]
    a = json.loads((tmp_path / "alone.json").read_text())
    f = json.loads((tmp_path / "full.json").read_text())
    assert a["ros_domain_id"] != f["ros_domain_id"]
    assert f["topic_counts"]["/sarcos/joint_command"] > 0
    assert "accepted" in alone.output and " 0 commands accepted" in alone.output, alone.output[
        -1500:
    ]


def test_sigterm_stops_the_graph_cleanly(tmp_path):
    """Sigterm stops the graph cleanly.

    Pass: SIGTERM to run.py mid-run stops every node with exit 0 and run.py exits 0 with a report.
    """
    report = tmp_path / "r.json"
    with RunPy(["--duration", "60", "--no-record", "--quiet", "--report", str(report)]) as run:
        run.read_until_connected()
        run.proc.send_signal(signal.SIGTERM)
        output = run.finish(60)
        assert run.returncode == 0, output
    data = json.loads(report.read_text())
    assert all(c == 0 for c in data["exit_codes"].values()), data["exit_codes"]
    assert wait_for(lambda: not children(run.pid), 5.0)


def test_a_bad_node_parameter_stops_the_run_naming_the_node():
    """A bad node parameter stops the run naming the node.

    Pass: --param sarcos_sim:joint_state_rate=nan: the simulator refuses it at start-up, run.py
    exits 2 and names the node; a malformed --param is a usage error before anything starts.
    """
    result = run_runner(
        ["--param", "sarcos_sim:joint_state_rate=nan", "--no-record", "--quiet"], timeout=120
    )
    assert result.returncode == 2, result.output[-2000:]
    assert "sarcos_sim" in result.output and "joint_state_rate" in result.output
    bad = run_runner(["--param", "joint_state_rate=5"], timeout=60)
    assert bad.returncode == 2 and "NODE:NAME=VALUE" in bad.output
