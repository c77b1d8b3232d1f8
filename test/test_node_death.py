"""Node death inside the graph.

In lockstep a dead or frozen participant stops the simulation, which names it and resumes when it
is back; in real time the controller's watchdog on the OPTOTRAK bridge and the simulator's watchdog
on the controller take over.
"""

from __future__ import annotations

import os
import signal
import threading
import time

import pytest
import yaml
from grasp_msgs.msg import ControllerDiagnostics, GraspStatus, SimStatus
from rclpy.qos import QoSProfile

from geograsp_controller.grasp_task import TaskConfig
from geograsp_ros.qos import LATCHED, STREAM
from geograsp_ros.stamps import to_seconds

pytestmark = pytest.mark.graph
CONTROL_PERIOD = 1 / 250.0
FRESH = TaskConfig().lost_timeout  # s: a sample younger than this counts as fresh
# every status kept (a deep reader queue: a probe slowed by a loaded machine must not drop the
# statuses a bound is computed from)
DEEP = QoSProfile(
    history=LATCHED.history,
    depth=2000,
    reliability=LATCHED.reliability,
    durability=LATCHED.durability,
)


@pytest.fixture(autouse=True)
def udp_transport_only(monkeypatch):
    """Make the nodes these tests start talk over UDPv4 only.

    After a kill -9, Fast DDS's shared-memory transport can stall a peer that next opens the dead
    process's port for up to its 1 s health check, and can miss the restarted process (Fast-DDS
    issues #6535, #5469, #5053). Both happened in full-suite runs here: TARGET_LOST 1.05-3.1 s
    after the kill, and a restarted bridge never heard. These tests are about the nodes' reaction
    to a death, not about that transport.
    """
    monkeypatch.setenv("FASTDDS_BUILTIN_TRANSPORTS", "UDPv4")


@pytest.fixture
def still_ball(tmp_path, scenario_dir):
    """Return the drop scenario with the ball held still throughout: the task waits at HOME.

    The ball is held beyond the arm's reach (1.95 m out), so that no grasp can start whatever the
    estimate shows: these tests are about the nodes' deaths, and the task must stay at HOME for
    them (a grasp started in real time on a loaded machine ended in IK_FAILURE, where a lost
    bridge no longer shows as TARGET_LOST).
    """
    data = yaml.safe_load((scenario_dir / "drop.yaml").read_text())
    data["object"]["motion"]["release_time"] = 1000.0
    data["object"]["motion"]["start"] = [1.95, 0.05, 0.75]
    data["duration"] = 1000.0
    path = tmp_path / "still.yaml"
    path.write_text(yaml.safe_dump(data))
    return str(path)


class _Arrivals:
    """Messages of one topic with their wall arrival time (time.monotonic())."""

    def __init__(self, probe, msg_type, topic: str, qos) -> None:
        self._lock = threading.Lock()
        self.items: list[tuple[float, object]] = []
        probe.node.create_subscription(msg_type, topic, self._keep, qos)

    def _keep(self, msg) -> None:
        with self._lock:
            self.items.append((time.monotonic(), msg))

    def first(self, where, after: float, timeout: float) -> tuple[float, object]:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            with self._lock:
                for arrived, msg in self.items:
                    if arrived >= after and where(msg):
                        return arrived, msg
            time.sleep(0.002)
        raise AssertionError(f"no matching message within {timeout} s")


def test_lockstep_waits_for_a_killed_bridge_names_it_and_resumes_with_a_new_one(
    probe, graph, still_ball
):
    """Lockstep waits for a killed bridge names it and resumes with a new one.

    Pass (lockstep): kill -9 of the OPTOTRAK bridge while the task waits at HOME: the simulator
    stops stepping, and /sim/status names the bridge as the participant it waits for; nothing moves
    while it waits. A new bridge joins the running simulation: the simulator steps again and the
    task is still at HOME, its samples valid (nothing was lost, since nothing moved).
    """
    sim_status = _Arrivals(probe, SimStatus, "/sim/status", DEEP)
    status = _Arrivals(probe, GraspStatus, "/grasp/status", DEEP)
    bridge = graph.start("optotrak_bridge", scenario_file=still_ball)
    graph.start("geograsp_controller", scenario_file=still_ball)
    graph.start("sarcos_sim", scenario_file=still_ball)
    status.first(lambda m: m.state_name == "HOME", 0.0, timeout=60)
    sim_status.first(lambda m: m.sim_time > 0.5, 0.0, timeout=60)
    killed = time.monotonic()
    os.kill(bridge.popen.pid, signal.SIGKILL)
    bridge.popen.wait(10)
    graph.procs.remove(bridge)
    _, waiting = sim_status.first(
        lambda m: "/optotrak_bridge" in m.waiting_for, killed, timeout=10
    )
    later_at, later = sim_status.first(lambda m: m.waiting_time > 1.0, killed, timeout=10)
    assert later.step == waiting.step, "the simulation stepped without the bridge"
    restarted = time.monotonic()
    graph.start("optotrak_bridge", scenario_file=still_ball)
    sim_status.first(
        lambda m: m.step > waiting.step + 500 and not m.waiting_for, restarted, timeout=60
    )
    assert status.items[-1][1].state_name == "HOME"


def test_lockstep_waits_for_a_frozen_controller_and_goes_on_after_it(probe, graph, still_ball):
    """Lockstep waits for a frozen controller and goes on after it.

    Pass (lockstep): SIGSTOP of the controller: /sim/status names it as the participant the
    simulator waits for, and the simulation does not step while it is frozen (no command is missed,
    none stale); after SIGCONT its commands are accepted again at every step and it exits 0.
    """
    sim_status = _Arrivals(probe, SimStatus, "/sim/status", DEEP)
    graph.start("optotrak_bridge", scenario_file=still_ball)
    controller = graph.start("geograsp_controller", scenario_file=still_ball)
    graph.start("sarcos_sim", scenario_file=still_ball)
    sim_status.first(lambda m: m.commands_accepted > 100, 0.0, timeout=60)
    frozen = time.monotonic()
    os.kill(controller.popen.pid, signal.SIGSTOP)
    try:
        _, waiting = sim_status.first(
            lambda m: "/geograsp_controller" in m.waiting_for, frozen, timeout=10
        )
        _, later = sim_status.first(lambda m: m.waiting_time > 1.0, frozen, timeout=10)
    finally:
        os.kill(controller.popen.pid, signal.SIGCONT)
    assert later.step == waiting.step and later.commands_accepted == waiting.commands_accepted
    _, resumed = sim_status.first(
        lambda m: m.step > waiting.step + 400, time.monotonic(), timeout=60
    )
    # one command per 4 ms control period, every one of them applied
    assert resumed.commands_accepted - waiting.commands_accepted == pytest.approx(
        (resumed.step - waiting.step) / 4, abs=2
    )
    assert not resumed.watchdog_holding


def test_killed_bridge_makes_the_controller_hold_and_a_restart_resumes_in_real_time(
    probe, graph, still_ball
):
    """Killed bridge makes the controller hold and a restart resumes in real time.

    Pass (real time): kill -9 of the OPTOTRAK bridge while the task waits at HOME: /grasp/status
    reports TARGET_LOST naming the lost bridge (its 200 ms liveliness lease expired, a wall-clock
    watchdog) within 5 s; the diagnostics report the tracker dead. A new bridge makes the task
    return to HOME once its samples are valid again, and the diagnostics report it alive.

    The reason must name the lost bridge (the liveliness watchdog, not the 250 ms sample timeout).
    Alone the lease reads 199-204 ms; on the shared-memory transport, full-suite runs read 1.05,
    1.27 and 3.1 s (see ``udp_transport_only``); the bound only says that the watchdog fired, with
    a wide margin for a loaded machine.
    """
    status = _Arrivals(probe, GraspStatus, "/grasp/status", DEEP)
    diagnostics = _Arrivals(probe, ControllerDiagnostics, "/controller/diagnostics", STREAM)
    bridge = graph.start("optotrak_bridge", scenario_file=still_ball)
    # max_overrun_fraction 1: a loaded machine makes a real-time controller overrun; this test is
    # about the tracker's watchdog, not about the overrun abort (which would end the task)
    graph.start(
        "geograsp_controller",
        scenario_file=still_ball,
        diagnostics_rate=50.0,
        max_overrun_fraction=1.0,
    )
    graph.start("sarcos_sim", scenario_file=still_ball, lockstep=False)
    status.first(lambda m: m.state_name == "HOME", 0.0, timeout=60)
    # fed: samples fresh by the controller's own measure (its 250 ms lost_timeout; a loaded
    # machine delays a real-time graph's samples by tens of ms, and 50 ms failed under load)
    diagnostics.first(
        lambda m: m.tracker_alive and m.time_since_measurement < FRESH, 0.0, timeout=30
    )
    time.sleep(0.5)

    killed = time.monotonic()
    os.kill(bridge.popen.pid, signal.SIGKILL)
    bridge.popen.wait(10)
    graph.procs.remove(bridge)
    arrived, lost = status.first(lambda m: m.state_name == "TARGET_LOST", killed, timeout=10)
    print(f"TARGET_LOST {1e3 * (arrived - killed):.1f} ms after the kill: {lost.reason}")
    assert "OPTOTRAK bridge lost" in lost.reason
    assert arrived - killed <= 5.0, f"TARGET_LOST {1e3 * (arrived - killed):.0f} ms after the kill"
    diagnostics.first(lambda m: not m.tracker_alive, killed, timeout=5)

    restarted = time.monotonic()
    graph.start("optotrak_bridge", scenario_file=still_ball)
    _, home = status.first(lambda m: m.state_name == "HOME", restarted, timeout=60)
    assert "tracker healthy again" in home.reason
    diagnostics.first(
        lambda m: m.tracker_alive and m.time_since_measurement < FRESH, restarted, timeout=10
    )


def test_a_frozen_controller_makes_the_simulator_hold_the_arm_within_100_ms_in_real_time(
    probe, graph, still_ball
):
    """A frozen controller makes the simulator hold the arm within 100 ms in real time.

    Pass (real time): SIGSTOP of the controller while it commands the arm: /sim/status reports
    watchdog_holding within the 100 ms command timeout plus one status period (simulated time from
    the last accepted command); after SIGCONT the controller's commands are accepted again and it
    exits 0.
    """
    sim_status = _Arrivals(probe, SimStatus, "/sim/status", DEEP)
    graph.start("optotrak_bridge", scenario_file=still_ball)
    controller = graph.start(
        "geograsp_controller", scenario_file=still_ball, max_overrun_fraction=1.0
    )  # a loaded machine makes it overrun: the watchdog is the point here, not the overrun abort
    graph.start("sarcos_sim", scenario_file=still_ball, status_rate=50.0, lockstep=False)
    sim_status.first(
        lambda m: m.commands_accepted > 100 and not m.watchdog_holding, 0.0, timeout=60
    )

    frozen = time.monotonic()
    os.kill(controller.popen.pid, signal.SIGSTOP)
    try:
        _, holding = sim_status.first(lambda m: m.watchdog_holding, frozen, timeout=10)
        _, later = sim_status.first(lambda m: True, time.monotonic() + 0.3, timeout=10)
    finally:
        os.kill(controller.popen.pid, signal.SIGCONT)
    assert later.commands_accepted == holding.commands_accepted  # nothing arrived while frozen
    # the last command arrived after the status before the one that first counted it
    statuses = [m for _, m in sim_status.items]
    first_with_all = next(
        k for k, m in enumerate(statuses) if m.commands_accepted == holding.commands_accepted
    )
    before_last = statuses[first_with_all - 1]
    gap = to_seconds(statuses[first_with_all].header.stamp) - to_seconds(before_last.header.stamp)
    assert (
        gap <= 1.5 / 50.0
    ), f"statuses missing around the last command ({1e3 * gap:.0f} ms apart): the bound is unknown"
    bound = to_seconds(holding.header.stamp) - to_seconds(before_last.header.stamp)
    print(f"watchdog holding at most {1e3 * bound:.0f} ms (simulated) after the last command")
    assert bound <= holding.watchdog_timeout + 2 / 50.0 + 0.01
    thawed = time.monotonic()
    sim_status.first(
        lambda m: m.commands_accepted > later.commands_accepted and not m.watchdog_holding,
        thawed,
        timeout=10,
    )
