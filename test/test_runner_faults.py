"""run.py under faults: a node killed, frozen or restarted, run.py itself killed, a torn recording.

Each kills, freezes or restarts one node in its own process (``--no-compose``), but killing run.py
itself, which is checked on the composed graph's processes.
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

from geograsp_bringup.launch import wait_for
from geograsp_testing.runner import RunPy, alive, children

REPO = Path(__file__).resolve().parent.parent
NODES = ("recorder", "geograsp_controller", "ir_proximity", "optotrak_bridge", "sarcos_sim")

pytestmark = pytest.mark.graph


def _run_and_kill(args: list[str], node: str, delay: float = 0.0, timeout: float = 60.0):
    """Start run.py, SIGKILL ``node`` ``delay`` s after the graph connected, wait.

    Returns (its exit status, its whole output, s from the kill to run.py's exit).
    """
    with RunPy(args) as run:
        run.read_until_connected()
        pid = run.pid_of(node)
        time.sleep(delay)
        os.kill(pid, signal.SIGKILL)
        killed = time.monotonic()
        output = run.finish(timeout)
        return run.returncode, output, time.monotonic() - killed


@pytest.mark.parametrize(
    "node, mode",
    [("recorder", "lockstep"), ("geograsp_controller", "lockstep"), ("sarcos_sim", "real time")],
)
def test_a_node_killed_mid_run_is_named_and_run_py_exits_2_quickly(tmp_path, node, mode):
    """A node killed mid run is named and run py exits 2 quickly.

    Pass: kill -9 of the node half a second into the run makes run.py stop the others and exit 2
    within 10 s of the kill, naming the node; the other nodes exit 0. In lockstep a participant
    that answers the barrier (the controller) and one that trails it (the recorder); in real time
    the owner of time. The runner watches every node's process the same way (the bridge's kill is
    the respawn test's, the IR node's freeze the stall test's; the killed container covers the
    composed cell).
    """
    report = tmp_path / "r.json"
    args = ["--duration", "30", "--report", str(report), "--record", str(tmp_path / "rec")]
    args += ["--no-compose"]  # one process per node: kill one alone
    code, output, after_kill = _run_and_kill(
        args + (["--real-time"] if mode == "real time" else []), node, delay=0.5
    )
    assert code == 2, output[-2000:]
    assert f"node {node} exited with code -9" in output
    assert after_kill <= 10.0, f"run.py exited {after_kill:.1f} s after the kill"
    data = json.loads(report.read_text())
    assert data["exit_codes"][node] == -9
    assert all(c == 0 for n, c in data["exit_codes"].items() if n != node), data["exit_codes"]


def test_a_killed_container_names_its_nodes_and_run_py_exits_2(tmp_path):
    """A killed container names its nodes and run py exits 2.

    Pass (composed, the default): kill -9 of the cell's process (the simulator, the OPTOTRAK and
    the IR node) makes run.py exit 2 within 10 s, naming the three nodes and their process; the
    controller and the recorder exit 0.
    """
    report = tmp_path / "r.json"
    code, output, after_kill = _run_and_kill(
        ["--duration", "30", "--report", str(report), "--no-record"], "cell", delay=0.5
    )
    assert code == 2, output[-2000:]
    cell = "nodes ir_proximity, optotrak_bridge, sarcos_sim (process cell)"
    assert f"{cell} exited with code -9" in output
    assert after_kill <= 10.0, f"run.py exited {after_kill:.1f} s after the kill"
    data = json.loads(report.read_text())
    assert {n: c for n, c in data["exit_codes"].items() if c != 0} == {
        "ir_proximity": -9,
        "optotrak_bridge": -9,
        "sarcos_sim": -9,
    }


def test_a_stalled_participant_is_named_and_run_py_exits_2(tmp_path):
    """A stalled participant is named and run py exits 2.

    Pass (lockstep): SIGSTOP of the IR node 0.5 s into the run: the simulator waits for it and says
    so; run.py names it as stalled, stops the graph (the frozen node included) and exits 2 within
    10 s of the stall; the report names it.
    """
    report = tmp_path / "r.json"
    args = ["--duration", "30", "--no-record", "--report", str(report), "--stall-timeout", "3"]
    with RunPy([*args, "--no-compose"]) as run:
        run.read_until_connected()
        pid = run.pid_of("ir_proximity")
        time.sleep(0.5)
        os.kill(pid, signal.SIGSTOP)
        stalled = time.monotonic()
        output = run.finish(60)
        took = time.monotonic() - stalled
        code = run.returncode
    assert code == 2, output[-2000:]
    assert "/ir_proximity stalled" in output and took <= 10.0, (took, output[-2000:])
    data = json.loads(report.read_text())
    assert data["stalled"] == "/ir_proximity"
    assert not children(run.pid)


def test_killing_run_py_leaves_no_node_running(tmp_path):
    """Killing run py leaves no node running.

    Pass: kill -9 of run.py itself mid-run (as a CI timeout does): no process of the composed
    graph it started is alive 10 s later (each dies with its parent: the kernel's parent-death
    SIGTERM at once, and its own watch ends it 1.5 s after it noticed; alone that takes well under
    2 s, the bound leaves room for a loaded machine). The time it took is printed.
    """
    args = ["--duration", "60", "--report", str(tmp_path / "r.json")]
    with RunPy([*args, "--record", str(tmp_path / "rec")]) as run:
        run.read_until_connected()
        pids = list(run.started().values())
        assert len(pids) == 2, run.lines  # composed: the cell and the controller with the recorder
        try:
            time.sleep(0.5)
            os.kill(run.pid, signal.SIGKILL)
            run.proc.wait(10)
            killed = time.monotonic()
            assert wait_for(
                lambda: not [p for p in pids if alive(p)], 10.0
            ), f"alive 10 s after run.py was killed: {[p for p in pids if alive(p)]}"
            print(f"every node gone {time.monotonic() - killed:.2f} s after run.py was killed")
        finally:
            for pid in pids:
                if alive(pid):
                    os.kill(pid, signal.SIGKILL)


def test_respawn_restarts_a_killed_node_and_the_run_goes_on(tmp_path):
    """Respawn restarts a killed node and the run goes on.

    Pass: with --respawn 1, kill -9 of the OPTOTRAK bridge mid-run is reported and the bridge
    restarted; the run ends normally (exit 0 or 1: the ball may have passed while the bridge was
    down, never 2), the report counts the restart and every node, the new bridge included, exits 0.
    """
    report = tmp_path / "r.json"
    # a generous stall timeout: under two busy loops a first step took over the default 5 s, and
    # this test is about the respawn, not about stalls
    args = ["--duration", "3", "--no-record", "--respawn", "1", "--stall-timeout", "60"]
    args += ["--no-compose"]  # one process per node: kill and restart the bridge alone
    code, output, _ = _run_and_kill([*args, "--report", str(report)], "optotrak_bridge", 0.0, 120)
    assert code in (0, 1), output[-2000:]
    assert "node optotrak_bridge exited with code -9: restarted it" in output
    data = json.loads(report.read_text())
    assert data["restarts"] == {"optotrak_bridge": 1}
    assert all(c == 0 for c in data["exit_codes"].values()), data["exit_codes"]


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
    with RunPy(["--duration", "30", "--record", str(rec), "--no-compose"]) as run:
        run.read_until_connected()
        pid = run.pid_of("recorder")
        run.read_until(
            lambda line: "of 30 s simulated" in line
            and float(line.split("t = ")[1].split()[0]) >= 1.0
        )
        os.kill(pid, signal.SIGKILL)
        out = run.finish(60)
        code = run.returncode
    assert code == 2 and "node recorder exited with code -9" in out, out[-2000:]
    mcap = next(rec.glob("*/*.mcap"))
    with pytest.raises(BagError, match="recover"):
        summarize(mcap)
    fixed = tmp_path / "fixed.mcap"
    recovered = subprocess.run(
        [sys.executable, "-m", "geograsp_bringup.cli", "recover", str(mcap), "--out", str(fixed)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert recovered.returncode == 0, recovered.stderr
    summary = summarize(fixed)
    js = next(t for t in summary.topics if t.topic == "/joint_states")
    assert js.first_ns == 0 and js.last_ns >= 500_000_000, js
    rate = yaml.safe_load((REPO / "config/sarcos_sim.yaml").read_text())["sarcos_sim"][
        "ros__parameters"
    ]
    period_ns = round(1e9 / rate["joint_state_rate"])
    assert js.count == js.last_ns // period_ns + 1, js  # none missing before the cut


def test_ctrl_c_before_the_graph_is_up_says_so_and_exits_130_without_a_traceback():
    """Ctrl-C before the graph is up says so and exits 130 without a traceback.

    Pass: SIGINT to run.py while it is still importing its modules (once numpy is loaded), and
    again right after it started the cell's process (the nodes still importing and building),
    ends it with exit status 130 and a line that says it was interrupted before any node started
    or before the graph came up; neither output holds a traceback, and no node process is left.
    """
    with RunPy(["--duration", "2", "--no-record"]) as early:
        assert wait_for(lambda: _has_loaded(early.pid, "/numpy/"), 30.0, interval=0.01)
        early.proc.send_signal(signal.SIGINT)
        out = early.finish(60)
    assert early.returncode == 130, out
    assert "interrupted before any node was started" in out and "Traceback" not in out, out
    with RunPy(["--duration", "2", "--no-record"]) as run:
        run.read_until(lambda line: "started cell" in line, 90)
        pids = list(run.started().values())
        assert pids and not run.connected, run.lines
        run.proc.send_signal(signal.SIGINT)
        out = run.finish(60)
    assert run.returncode == 130, out
    assert "received before the graph came up" in out and "Traceback" not in out, out
    assert wait_for(lambda: not [p for p in pids if alive(p)], 10.0)


def _has_loaded(pid: int, path_part: str) -> bool:
    """Return whether process ``pid`` has mapped a file whose path holds ``path_part``."""
    with open(f"/proc/{pid}/maps") as f:
        return any(path_part in line for line in f)
