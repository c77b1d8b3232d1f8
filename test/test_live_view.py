"""The running graph served to Foxglove (run.py --live), read by Foxglove's own client."""

from __future__ import annotations

import json
import signal
import subprocess
from pathlib import Path

import pytest

from geograsp_testing.runner import RunPy, free_port

REPO = Path(__file__).resolve().parent.parent
pytestmark = pytest.mark.graph


def test_foxglove_client_sees_the_live_graph_and_decodes_its_scene(tmp_path):
    """Foxglove client sees the live graph and decodes its scene.

    Pass (lockstep): with `run.py --live PORT`, a Node process using Foxglove's own WebSocket
    client (@foxglove/ws-protocol) connects while the graph runs, lists the channels (the robot,
    the frames, the four scenes), subscribes and decodes with Foxglove's ROS 2 parser /tf (the
    object's frame among the transforms), /controller/scene, /ir/scene and the latched
    /robot_description without an error, each within 30 s (the live view subscribes on the ROS side
    when the client asks; matching may take seconds on a loaded machine); the server offers the
    time capability and its time is simulated time (past 0, before the run's end); the run still
    grasps, and stopped with SIGTERM once the ball is home (and the client done), exits 0, its
    output naming the live view once per line (`[live_view] served N topics`, not doubled).
    """
    port = free_port()
    args = ["--live", str(port), "--duration", "60", "--no-record"]
    with RunPy([*args, "--report", str(tmp_path / "r.json")]) as run:
        lines = run.read_until_connected()
        assert run.connected, lines[-20:]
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
        lines += run.read_until(lambda line: "-> END" in line, timeout=240)
        run.proc.send_signal(signal.SIGTERM)
        rest = run.finish(120)[len("".join(lines)):]
        code = run.returncode
    assert code == 0, rest[-3000:]
    output = "".join(lines) + rest
    assert "[live_view] served " in output, rest[-2000:]
    assert "[live_view] [live_view]" not in output, rest[-2000:]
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
    assert "time" in seen["server"]["capabilities"] and 0 < seen["time"] <= 60_000_000_000, seen[
        "time"
    ]
