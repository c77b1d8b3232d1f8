#!/usr/bin/env python3
"""Recorder throughput at 1x, 2x and 5x the graph's message rates (a benchmark, not a test).

    .venv/bin/python bench/recorder_bench.py [--duration 6] [--factors 1,2,5]

For each factor, in a fresh ROS domain: starts the recorder node as its own process, and from this
process publishes the default graph's heaviest streams at factor x their rates (``/joint_states``
500 Hz, ``/optotrak/object_pose`` 500 frames/s of 2 samples, ``/sarcos/joint_command`` 250 Hz,
``/ir/proximity`` 200 frames/s) for ``--duration`` s, then stops the recorder (SIGINT) and
compares: messages published (counted here), messages in the file, drops the recorder found in the
publication sequence numbers, the recorder's CPU (% of one core), the file's growth (MB/s, zstd
chunks) and the publisher's achieved rate (this Python publisher is itself limited to a few
thousand messages per second per core).
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import rclpy
from grasp_msgs.msg import IrProximity, IrSample, ObjectPoseFrame, ObjectPoseSample
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from geograsp_bringup.launch import GRAPH, start_node, wait_for
from geograsp_recorder.bag_tools import summarize
from geograsp_ros.qos import STREAM
from geograsp_ros.ros_domain import lease_free_domain

STREAMS = (
    ("/joint_states", 500.0),
    ("/optotrak/object_pose", 500.0),
    ("/sarcos/joint_command", 250.0),
    ("/ir/proximity", 200.0),
)


def _messages():
    js = JointState()
    js.name = [f"j{i}" for i in range(10)]
    js.position = js.velocity = js.effort = [0.1] * 10
    frame = ObjectPoseFrame()
    frame.samples = [
        ObjectPoseSample(valid=True, visible_markers=2, position_covariance=[1e-8] * 9)
    ] * 2
    cmd = JointTrajectory()
    cmd.joint_names = [f"j{i}" for i in range(7)]
    cmd.points = [
        JointTrajectoryPoint(positions=[0.1] * 7, velocities=[0.0] * 7, accelerations=[0.0] * 7)
    ]
    ir = IrProximity()
    ir.samples = [IrSample(voltage=[1.0, 1.0, 1.0], in_range=[True] * 3)] * 5
    return {
        "/joint_states": (JointState, js),
        "/optotrak/object_pose": (ObjectPoseFrame, frame),
        "/sarcos/joint_command": (JointTrajectory, cmd),
        "/ir/proximity": (IrProximity, ir),
    }


def _cpu_seconds(pid: int) -> float:
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def run(factor: float, duration: float) -> dict:
    lease = lease_free_domain()
    os.environ["ROS_DOMAIN_ID"] = str(lease.domain_id)
    out = Path(tempfile.mkdtemp(prefix="recorder_bench_"))
    spec = next(s for s in GRAPH if s.name == "recorder")
    proc = start_node(
        spec, lease.domain_id, {"output_dir": str(out), "bag_name": "bench"}, log=lambda _l: None
    )
    rclpy.init()
    node = rclpy.create_node("recorder_bench")
    msgs = _messages()
    pubs = {topic: node.create_publisher(msgs[topic][0], topic, STREAM) for topic, _ in STREAMS}
    try:
        if not wait_for(lambda: all(node.count_subscribers(t) >= 1 for t in pubs), 30):
            raise RuntimeError("the recorder never subscribed")
        time.sleep(1.0)
        sent = {t: 0 for t in pubs}
        periods = {t: 1.0 / (rate * factor) for t, rate in STREAMS}
        due = {t: time.monotonic() for t in pubs}
        cpu0, start = _cpu_seconds(proc.popen.pid), time.monotonic()
        while time.monotonic() - start < duration:
            now = time.monotonic()
            for topic in pubs:
                while due[topic] <= now:
                    pubs[topic].publish(msgs[topic][1])
                    sent[topic] += 1
                    due[topic] += periods[topic]
            time.sleep(0.0005)
        elapsed = time.monotonic() - start
        cpu = (_cpu_seconds(proc.popen.pid) - cpu0) / elapsed * 100.0
        time.sleep(0.5)
    finally:
        code = proc.stop()
        node.destroy_node()
        rclpy.shutdown()
        lease.release()
    mcap = next(out.glob("bench/*.mcap"))
    summary = summarize(mcap)
    in_file = {t.topic: t.count for t in summary.topics}
    drops = summary.metadata.get("geograsp_drops", {})
    return {
        "factor": factor,
        "sent": sum(sent.values()),
        "recorded": sum(in_file.get(t, 0) for t in sent),
        "missing": sum(max(0, n - in_file.get(t, 0)) for t, n in sent.items()),
        "drops": drops.get("dropped"),
        "cpu": cpu,
        "rate": sum(sent.values()) / elapsed,
        "target": sum(r * factor for _, r in STREAMS),
        "mb_s": mcap.stat().st_size / 1e6 / elapsed,
        "exit": code,
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=6.0)
    parser.add_argument("--factors", default="1,2,5")
    args = parser.parse_args()
    print(
        f"{'factor':>6}{'target msg/s':>14}{'sent msg/s':>12}{'sent':>8}{'in file':>9}"
        f"{'missing':>9}{'MB/s':>7}{'recorder CPU %':>16}  drops found"
    )
    for factor in (float(f) for f in args.factors.split(",")):
        r = run(factor, args.duration)
        print(
            f"{r['factor']:>6g}{r['target']:>14.0f}{r['rate']:>12.0f}{r['sent']:>8}"
            f"{r['recorded']:>9}{r['missing']:>9}{r['mb_s']:>7.2f}{r['cpu']:>16.0f}"
            f"  {r['drops']} (recorder exit {r['exit']})",
            flush=True,
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
