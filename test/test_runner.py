"""run.py end to end: every node starts, the topics carry messages, everything stops with exit 0.

Bad input gives a clear error before any node starts; parallel runs never hear each other.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from geograsp_bringup.launch import run_runner, wait_for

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
# the tests of the shared runs on one worker, so that each run is made once (--dist loadgroup)
SHARED_RUNS = pytest.mark.xdist_group("runner-shared-runs")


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
    """Run under /cell1 with a remapped e-stop and another seed."""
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


@SHARED_RUNS
def test_full_graph_grasps_records_and_stops_cleanly(composed_run):
    """Full graph grasps records and stops cleanly.

    Pass: `run.py --duration 3 --render` on the default scenario (composed: the cell and the
    controller with the recorder in two processes) grasps the ball (exit 0, result SUCCESS,
    contact position error under 2 cm, as in the scenario tests: the 5 mm goal is the benchmark's;
    through a loaded graph it ranges 4-12 mm), every node exits 0, every documented topic carried
    messages (counted by its publisher and found in the MCAP recording), the report names the
    recording, and a clip of the run (25 frames per simulated second) lies next to it.
    """
    data = composed_run
    assert data["success"] and data["result"] == "SUCCESS"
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


@SHARED_RUNS
def test_the_same_seed_gives_the_same_run_in_either_layout_and_another_seed_another(
    composed_run, separate_run, namespaced_run
):
    """The same seed gives the same run in either layout, and another seed another.

    Pass (lockstep): the default run composed (two processes) and with one process per node
    record byte-identical payloads on /sarcos/joint_command, /optotrak/object_pose, /ir/proximity
    and /grasp/status and report the same transitions (composition changes the processes, nothing
    the graph says); the first simulated second of a run with --seed 8 has other OPTOTRAK samples
    (the noise comes from the seed); the reports and the recordings' metadata carry the seed.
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
    first_second = 1_000_000_000
    seed_1 = _payloads(composed_run["mcap"], "/optotrak/object_pose", first_second)
    seed_8 = _payloads(namespaced_run["mcap"], "/cell1/optotrak/object_pose", first_second)
    assert len(seed_1) == len(seed_8) > 100 and seed_1 != seed_8


@SHARED_RUNS
def test_a_namespaced_graph_grasps_with_every_topic_under_its_namespace(namespaced_run):
    """A namespaced graph grasps with every topic under its namespace.

    Pass (lockstep): `run.py --namespace /cell1 --remap estop:=/operator/estop` grasps (exit 0,
    SUCCESS): the runner finds the graph through the nodes' own registrations and endpoints in that
    namespace; the recording holds every documented topic under /cell1 (but /clock, global as ROS
    tools expect) and no graph topic outside it.
    """
    data = namespaced_run
    assert data["result"] == "SUCCESS", data["states"]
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


def test_the_default_scenario_grasps_with_1khz_control(tmp_path):
    """The default scenario grasps with 1khz control.

    Pass (lockstep): with the controller at control_rate 1000 Hz (a cycle, a barrier and a command
    at every physics step) the default scenario is grasped and carried home: run.py exits 0 with
    result SUCCESS, and the controller ran one cycle per simulated millisecond.
    """
    report = tmp_path / "report.json"
    result = run_runner(
        [
            "--duration",
            "2.2",
            "--no-record",
            "--report",
            str(report),
            "--quiet",
            "--param",
            "geograsp_controller:control_rate=1000",
        ]
    )
    assert result.returncode == 0, result.output[-3000:]
    data = json.loads(report.read_text())
    assert data["result"] == "SUCCESS" and data["states"][-1] == "END", data["states"]
    cycles = data["nodes"]["geograsp_controller"]["cycles"]
    assert abs(cycles - 2200) <= 1, cycles


def test_missing_scenario_fails_before_any_node_starts(tmp_path):
    """Pass: exit 2, the message names the file, and no node was started."""
    result = run_runner(["--scenario", str(tmp_path / "nope.yaml")], timeout=60)
    assert result.returncode == 2
    assert "nope.yaml" in result.output and "started" not in result.output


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


@pytest.mark.parametrize(
    "node, mode",
    [(node, "lockstep") for node in NODES]
    + [("sarcos_sim", "real time"), ("geograsp_controller", "real time")],
)
def test_a_node_killed_mid_run_is_named_and_run_py_exits_2_quickly(tmp_path, node, mode):
    """A node killed mid run is named and run py exits 2 quickly.

    Pass: kill -9 of the node half a second into the run makes run.py stop the others and exit 2
    within 10 s of the kill, naming the node; the other nodes exit 0. Every node in lockstep (where
    a dead participant would also stall the barrier); in real time the owner of time and the
    controller (the runner watches processes the same way in both modes).
    """
    report = tmp_path / "r.json"
    args = ["--duration", "30", "--report", str(report), "--record", str(tmp_path / "rec")]
    args += ["--no-compose"]  # one process per node: kill one alone
    proc, output, after_kill = _run_and_kill(
        args + (["--real-time"] if mode == "real time" else []), node, delay=0.5
    )
    assert proc.returncode == 2, output[-2000:]
    assert f"node {node} exited with code -9" in output
    assert after_kill <= 10.0, f"run.py exited {after_kill:.1f} s after the kill"
    data = json.loads(report.read_text())
    assert data["exit_codes"][node] == -9
    assert all(c == 0 for n, c in data["exit_codes"].items() if n != node), data["exit_codes"]


def test_a_stalled_participant_is_named_and_run_py_exits_2(tmp_path):
    """A stalled participant is named and run py exits 2.

    Pass (lockstep): SIGSTOP of the IR node 0.5 s into the run: the simulator waits for it and says
    so; run.py names it as stalled, stops the graph (the frozen node included) and exits 2 within
    10 s of the stall; the report names it.
    """
    report = tmp_path / "r.json"
    proc = subprocess.Popen(
        [
            sys.executable,
            str(REPO / "run.py"),
            "--duration",
            "30",
            "--no-record",
            "--report",
            str(report),
            "--stall-timeout",
            "3",
            "--no-compose",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    try:
        lines = _read_until_connected(proc)
        pid = _started_pid(lines, "ir_proximity")
        time.sleep(0.5)
        os.kill(pid, signal.SIGSTOP)
        stalled = time.monotonic()
        out, _ = proc.communicate(timeout=60)
        took = time.monotonic() - stalled
    finally:
        if proc.poll() is None:
            proc.kill()
    output = "".join(lines) + out
    assert proc.returncode == 2, output[-2000:]
    assert "/ir_proximity stalled" in output and took <= 10.0, (took, output[-2000:])
    data = json.loads(report.read_text())
    assert data["stalled"] == "/ir_proximity"
    assert not _geograsp_children(proc.pid)


def test_killing_run_py_leaves_no_node_running(tmp_path):
    """Killing run py leaves no node running.

    Pass: kill -9 of run.py itself mid-run (as a CI timeout does): no process of the composed
    graph it started is alive 10 s later (each dies with its parent: the kernel's parent-death
    SIGTERM at once, and its own watch ends it 1.5 s after it noticed; alone that takes well under
    2 s, the bound leaves room for a loaded machine). The time it took is printed.
    """
    proc = subprocess.Popen(
        [
            sys.executable,
            str(REPO / "run.py"),
            "--duration",
            "60",
            "--report",
            str(tmp_path / "r.json"),
            "--record",
            str(tmp_path / "rec"),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    try:
        lines = _read_until_connected(proc)
        pids = _started_pids(lines)
        assert len(pids) == 2, lines  # composed: the cell and the controller with the recorder
        time.sleep(0.5)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(10)
        killed = time.monotonic()
        assert wait_for(
            lambda: not [p for p in pids if _alive(p)], 10.0
        ), f"alive 10 s after run.py was killed: {[p for p in pids if _alive(p)]}"
        print(f"every node gone {time.monotonic() - killed:.2f} s after run.py was killed")
    finally:
        for pid in pids if "pids" in locals() else []:
            if _alive(pid):
                os.kill(pid, signal.SIGKILL)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    with open(f"/proc/{pid}/stat") as f:  # a zombie waiting for its (dead) parent's reaper is gone
        return f.read().split(") ")[1].split()[0] != "Z"


def test_respawn_restarts_a_killed_node_and_the_run_goes_on(tmp_path):
    """Respawn restarts a killed node and the run goes on.

    Pass: with --respawn 1, kill -9 of the OPTOTRAK bridge mid-run is reported and the bridge
    restarted; the run ends normally (exit 0 or 1: the ball may have passed while the bridge was
    down, never 2), the report counts the restart and every node, the new bridge included, exits 0.
    """
    report = tmp_path / "r.json"
    # a generous stall timeout: under two busy loops a first step took over the default 5 s, and
    # this test is about the respawn, not about stalls
    args = ["--duration", "6", "--no-record", "--respawn", "1", "--stall-timeout", "60"]
    args += ["--no-compose"]  # one process per node: kill and restart the bridge alone
    proc, output, _ = _run_and_kill(
        [*args, "--report", str(report)],
        "optotrak_bridge",
        timeout=120,
    )
    assert proc.returncode in (0, 1), output[-2000:]
    assert "node optotrak_bridge exited with code -9: restarted it" in output
    data = json.loads(report.read_text())
    assert data["restarts"] == {"optotrak_bridge": 1}
    assert all(c == 0 for c in data["exit_codes"].values()), data["exit_codes"]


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
            "4",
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
        ["--duration", "4", "--only", "sarcos_sim", "--report", str(tmp_path / "alone.json")],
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
    proc = subprocess.Popen(
        [
            sys.executable,
            str(REPO / "run.py"),
            "--duration",
            "60",
            "--no-record",
            "--quiet",
            "--report",
            str(report),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    lines = _read_until_connected(proc)
    proc.send_signal(signal.SIGTERM)
    out, _ = proc.communicate(timeout=60)
    assert proc.returncode == 0, "".join(lines) + out
    data = json.loads(report.read_text())
    assert all(c == 0 for c in data["exit_codes"].values()), data["exit_codes"]
    assert wait_for(lambda: not _geograsp_children(proc.pid), 5.0)


def _run_and_kill(args: list[str], node: str, delay: float = 0.0, timeout: float = 60.0):
    """Start run.py, SIGKILL ``node`` ``delay`` s after the graph connected, wait.

    Returns (the finished process, its whole output, s from the kill to run.py's exit).
    """
    proc = subprocess.Popen(
        [sys.executable, str(REPO / "run.py"), *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    try:
        lines = _read_until_connected(proc)
        pid = _started_pid(lines, node)
        time.sleep(delay)
        os.kill(pid, signal.SIGKILL)
        killed = time.monotonic()
        out, _ = proc.communicate(timeout=timeout)
        took = time.monotonic() - killed
    finally:
        if proc.poll() is None:
            proc.kill()
    return proc, "".join(lines) + out, took


def _started_pid(lines: list[str], node: str) -> int:
    started = [ln for ln in lines if f"started {node} " in ln]
    assert started, "".join(lines)
    return int(started[0].split("pid ")[1].split(")")[0].split(":")[0])


def _started_pids(lines: list[str]) -> list[int]:
    """Every process run.py said it started ("started NAME (pid N" lines)."""
    return [
        int(ln.split("pid ")[1].split(")")[0].split(":")[0])
        for ln in lines
        if "] started " in ln and "(pid " in ln
    ]


def _read_until_connected(proc: subprocess.Popen, timeout: float = 90.0) -> list[str]:
    """run.py's output lines up to and including 'graph connected' (or its end)."""
    return _read_until(proc, lambda line: "graph connected" in line, timeout)


def _geograsp_children(parent_pid: int) -> list[str]:
    out = subprocess.run(
        ["ps", "-eo", "ppid,pid,args"], capture_output=True, text=True
    ).stdout.splitlines()
    return [line for line in out if line.split()[0] == str(parent_pid)]


def test_a_killed_recorder_leaves_a_file_that_recover_finalises(tmp_path):
    """A killed recorder leaves a file that recover finalises.

    Pass (crash safety): kill -9 of the recorder once the simulation is past 1 s: run.py names it
    and exits 2; the torn .mcap is refused by the seeking reader with a pointer to recover;
    `geograsp recover` writes a finalised copy that reads back and holds every /joint_states
    message, one per period of the configured joint_state_rate, from the start to its last complete
    chunk (past 0.5 s of simulated time).
    """
    from geograsp_recorder.bag_tools import BagError, summarize

    rec = tmp_path / "rec"
    proc = subprocess.Popen(
        [
            sys.executable,
            str(REPO / "run.py"),
            "--duration",
            "30",
            "--record",
            str(rec),
            "--no-compose",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    try:
        lines = _read_until_connected(proc)
        pid = _started_pid(lines, "recorder")
        lines += _read_until(
            proc,
            lambda line: "of 30 s simulated" in line
            and float(line.split("t = ")[1].split()[0]) >= 1.0,
        )
        os.kill(pid, signal.SIGKILL)
        out, _ = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    out = "".join(lines) + out
    assert proc.returncode == 2 and "node recorder exited with code -9" in out, out[-2000:]
    mcap = next(rec.glob("*/*.mcap"))
    with pytest.raises(BagError, match="recover"):
        summarize(mcap)
    fixed = tmp_path / "fixed.mcap"
    run = subprocess.run(
        [sys.executable, "-m", "geograsp_bringup.cli", "recover", str(mcap), "--out", str(fixed)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert run.returncode == 0, run.stderr
    summary = summarize(fixed)
    js = next(t for t in summary.topics if t.topic == "/joint_states")
    assert js.first_ns == 0 and js.last_ns >= 500_000_000, js
    rate = yaml.safe_load((REPO / "config/sarcos_sim.yaml").read_text())["sarcos_sim"][
        "ros__parameters"
    ]
    period_ns = round(1e9 / rate["joint_state_rate"])
    assert js.count == js.last_ns // period_ns + 1, js  # none missing before the cut


def _read_until(proc: subprocess.Popen, predicate, timeout: float = 120.0) -> list[str]:
    """run.py's output lines up to and including the first for which ``predicate`` holds.

    Or its end.
    """
    lines: list[str] = []
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        if not line:
            break
        lines.append(line)
        if predicate(line):
            break
    return lines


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


def _free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_foxglove_client_sees_the_live_graph_and_decodes_its_scene(tmp_path):
    """Foxglove client sees the live graph and decodes its scene.

    Pass (lockstep): with `run.py --live PORT`, a Node process using Foxglove's own WebSocket
    client (@foxglove/ws-protocol) connects while the graph runs, lists the channels (the robot,
    the frames, the four scenes), subscribes and decodes with Foxglove's ROS 2 parser /tf (the
    object's frame among the transforms), /controller/scene, /ir/scene and the latched
    /robot_description without an error, each within 30 s (the live view subscribes on the ROS side
    when the client asks; matching may take seconds on a loaded machine); the server offers the
    time capability and its time is simulated time (past 0, before the run's end); the run still
    grasps and exits 0.
    """
    port = _free_port()
    proc = subprocess.Popen(
        [
            sys.executable,
            str(REPO / "run.py"),
            "--live",
            str(port),
            "--duration",
            "10",
            "--no-record",
            "--report",
            str(tmp_path / "r.json"),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    try:
        lines = _read_until_connected(proc)
        assert any("graph connected" in line for line in lines), lines[-20:]
        client = subprocess.run(
            [
                "node",
                str(REPO / "tools" / "foxglove_reader" / "live.mjs"),
                f"ws://localhost:{port}",
                "30",
                "--until-each",
                "/tf",
                "/controller/scene",
                "/ir/scene",
                "/robot_description",
            ],
            capture_output=True,
            text=True,
            timeout=60,
        )
        rest, _ = proc.communicate(timeout=300)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, rest[-3000:]
    assert json.loads((tmp_path / "r.json").read_text())["result"] == "SUCCESS"
    seen = json.loads(client.stdout.strip().splitlines()[-1])
    assert not seen["errors"], seen["errors"]
    assert {
        "/tf",
        "/tf_static",
        "/robot_description",
        "/sim/scene",
        "/controller/scene",
        "/ir/scene",
        "/optotrak/scene",
        "/joint_states",
    } <= set(seen["channels"]), seen["channels"]
    for topic in ("/tf", "/controller/scene", "/ir/scene", "/robot_description"):
        assert seen["topics"][topic]["decoded"] > 0 and seen["topics"][topic]["errors"] == 0, (
            f"{seen['topics']}\n{client.stderr[-1000:]}\n"
            + "".join(line for line in lines + rest.splitlines(True) if "live_view" in line)[
                -3000:
            ]
        )
    assert ["base", "object"] in seen["first"]["/tf"]["transforms"]
    assert "time" in seen["server"]["capabilities"] and 0 < seen["time"] <= 10_000_000_000, seen[
        "time"
    ]
