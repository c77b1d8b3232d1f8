"""The simulator over topics: rates, command safety and the watchdog (tests start the node as a process)."""
from __future__ import annotations

import math
import statistics

import pytest
from grasp_msgs.msg import SimStatus
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from geograsp_controller.arm_model import load_arm_model
from geograsp_controller.qos import LATCHED, STREAM
from geograsp_controller.stamps import to_seconds

pytestmark = pytest.mark.graph
ARM = load_arm_model()


def _command(positions, velocities=None) -> JointTrajectory:
    msg = JointTrajectory()
    msg.joint_names = list(ARM.joint_names)
    point = JointTrajectoryPoint()
    point.positions = [float(v) for v in positions]
    point.velocities = [float(v) for v in (velocities if velocities is not None else [0.0] * 7)]
    msg.points = [point]
    return msg


def test_joint_states_come_at_the_configured_rate(probe, graph, scenario_file):
    """Pass: with joint_state_rate 500 Hz, consecutive /joint_states stamps are 2 ms apart (median, sim time),
    positions, velocities and efforts have one entry per joint, all finite."""
    probe.subscribe(JointState, "/joint_states", STREAM)
    graph.start("sarcos_sim", scenario_file=scenario_file, joint_state_rate=500.0, min_subscribers=1)
    msgs = probe.collect("/joint_states", 400, timeout=30)
    stamps = [to_seconds(m.header.stamp) for m in msgs]
    gaps = [b - a for a, b in zip(stamps, stamps[1:])]
    assert statistics.median(gaps) == pytest.approx(0.002, abs=1e-6)
    last = msgs[-1]
    assert list(last.name[:7]) == list(ARM.joint_names)
    assert len(last.position) == len(last.velocity) == len(last.effort) == len(last.name)
    assert all(math.isfinite(v) for v in list(last.position) + list(last.velocity) + list(last.effort))


def test_nan_and_out_of_limit_commands_are_rejected(probe, graph, scenario_file):
    """Pass: a NaN command and an out-of-limit command are counted as rejected with a reason, none accepted,
    and the joint states stay finite and at home."""
    probe.subscribe(SimStatus, "/sim/status", LATCHED)
    probe.subscribe(JointState, "/joint_states", STREAM)
    graph.start("sarcos_sim", scenario_file=scenario_file, min_subscribers=1)
    pub = probe.publisher(JointTrajectory, "/sarcos/joint_command", STREAM)
    probe.wait_for_subscribers("/sarcos/joint_command", 1, timeout=30)
    probe.collect("/joint_states", 10, timeout=30)
    bad_nan = list(ARM.home)
    bad_nan[2] = float("nan")
    beyond = list(ARM.home)
    beyond[0] = ARM.upper[0] + 0.1
    for msg in (_command(bad_nan), _command(beyond)):
        pub.publish(msg)
    status = probe.collect("/sim/status", 1, timeout=10, where=lambda s: s.commands_rejected >= 2)[-1]
    assert status.commands_accepted == 0
    assert "outside" in status.last_rejection or "NaN" in status.last_rejection
    last = probe.messages("/joint_states")[-1]
    assert all(math.isfinite(v) for v in last.position)
    assert max(abs(a - b) for a, b in zip(last.position[:7], ARM.home)) < 1e-3


def test_watchdog_holds_the_arm_when_commands_stop(probe, graph, scenario_file):
    """Pass: after valid commands stop, /sim/status reports watchdog_holding within 100 ms + one status period,
    and the arm stays still (joint speeds below 0.05 rad/s half a second later)."""
    probe.subscribe(SimStatus, "/sim/status", LATCHED)
    probe.subscribe(JointState, "/joint_states", STREAM)
    graph.start("sarcos_sim", scenario_file=scenario_file, min_subscribers=1, status_rate=50.0)
    pub = probe.publisher(JointTrajectory, "/sarcos/joint_command", STREAM)
    probe.wait_for_subscribers("/sarcos/joint_command", 1, timeout=30)
    probe.collect("/joint_states", 10, timeout=30)
    import time

    for _ in range(200):                      # 0.2 s of valid commands at home
        pub.publish(_command(ARM.home))
        time.sleep(0.001)
    last_sent = to_seconds(probe.messages("/joint_states")[-1].header.stamp)
    holding = probe.collect("/sim/status", 1, timeout=10,
                            where=lambda s: s.watchdog_holding and to_seconds(s.header.stamp) > last_sent)[0]
    assert to_seconds(holding.header.stamp) - last_sent <= 0.1 + 1 / 50.0 + 0.02
    assert holding.commands_accepted > 0
    assert holding.watchdog_timeout == pytest.approx(0.1)
    later = probe.collect("/joint_states", 1, timeout=10,
                          where=lambda m: to_seconds(m.header.stamp) > to_seconds(holding.header.stamp) + 0.5)[0]
    assert max(abs(v) for v in later.velocity[:7]) < 0.05


def test_servo_tracks_a_step_and_a_sine_over_topics(probe, graph, scenario_file):
    """Pass (the README's servo numbers, over topics): a 0.2 rad step of joint 1 commanded at 200 Hz is
    within 0.005 rad after 0.5 s of simulated time; then a 0.5 Hz, 0.15 rad sine of joint 4 with velocity
    feed-forward is tracked within 0.03 rad (1 s, after a 0.2 s lead-in)."""
    import math
    import time

    probe.subscribe(JointState, "/joint_states", STREAM)
    graph.start("sarcos_sim", scenario_file=scenario_file, min_subscribers=1)
    pub = probe.publisher(JointTrajectory, "/sarcos/joint_command", STREAM)
    probe.wait_for_subscribers("/sarcos/joint_command", 1, timeout=30)
    probe.collect("/joint_states", 10, timeout=30)

    def sim_now() -> float:
        return to_seconds(probe.messages("/joint_states")[-1].header.stamp)

    target = list(ARM.home)
    target[0] += 0.2
    t_step = sim_now()
    while sim_now() - t_step < 0.6:
        pub.publish(_command(target))
        time.sleep(0.005)
    after = [m for m in probe.messages("/joint_states") if to_seconds(m.header.stamp) - t_step >= 0.5]
    assert after and abs(after[0].position[0] - target[0]) < 0.005
    w, amp = 2 * math.pi * 0.5, 0.15
    t0 = sim_now()
    worst = 0.0
    while sim_now() - t0 < 1.2:
        t = sim_now() - t0
        q = list(target)
        q[3] += amp * math.sin(w * t)
        qd = [0.0] * 7
        qd[3] = amp * w * math.cos(w * t)
        pub.publish(_command(q, qd))
        time.sleep(0.005)
    for m in probe.messages("/joint_states"):
        t = to_seconds(m.header.stamp) - t0
        if 0.2 <= t <= 1.2:
            worst = max(worst, abs(m.position[3] - (target[3] + amp * math.sin(w * t))))
    assert worst < 0.03, worst


def test_estop_brakes_holds_ignores_commands_and_a_reset_does_not_restart(probe, graph, tmp_path):
    """Pass (#10 item 5, no controller running): joint 4 moving at about 0.45 rad/s; a latched /estop true:
    /sim/status reports it, the joint comes to rest (< 0.02 rad/s) within v / (a_max / 2) + 0.15 s, and the
    commands that keep coming are ignored (counted; the arm stays within 2 mrad of where it stopped). A
    /estop false resets it: the arm still holds (nothing restarts it); a new command at the current pose is
    accepted again."""
    import math
    import time

    from std_msgs.msg import Bool

    scenario_file = tmp_path / "ball_away.yaml"      # the ball stays 2 m away: nothing but the e-stop acts
    scenario_file.write_text("grasp_surface: plane:0,0,1,0.30\nduration: 30\nobject:\n  motion:\n"
                             "    kind: conveyor\n    start: [2.0, 2.0, 0.5]\n    velocity: [0, 0, 0]\n")
    probe.subscribe(JointState, "/joint_states", STREAM)
    probe.subscribe(SimStatus, "/sim/status", LATCHED)
    graph.start("sarcos_sim", scenario_file=str(scenario_file), min_subscribers=1, status_rate=50.0)
    pub = probe.publisher(JointTrajectory, "/sarcos/joint_command", STREAM)
    estop = probe.publisher(Bool, "/estop", LATCHED)
    probe.wait_for_subscribers("/sarcos/joint_command", 1, timeout=30)
    probe.wait_for_subscribers("/estop", 1, timeout=30)
    probe.collect("/joint_states", 10, timeout=30)

    def sim_now() -> float:
        return to_seconds(probe.messages("/joint_states")[-1].header.stamp)

    w, amp = 2 * math.pi * 0.5, 0.15
    t0 = sim_now()

    def sine_command():
        t = sim_now() - t0
        q = list(ARM.home)
        q[3] += amp * math.sin(w * t)
        qd = [0.0] * 7
        qd[3] = amp * w * math.cos(w * t)
        return _command(q, qd)

    while sim_now() - t0 < 1.0:                 # ends near the fastest point of the sine
        pub.publish(sine_command())
        time.sleep(0.005)
    speed = abs(probe.messages("/joint_states")[-1].velocity[3])
    assert speed > 0.3
    estop.publish(Bool(data=True))
    engaged = probe.collect("/sim/status", 1, timeout=10, where=lambda s: s.estop_engaged)[0]
    t_engaged = to_seconds(engaged.header.stamp)
    while sim_now() - t_engaged < 0.6:          # commands keep coming: ignored
        pub.publish(sine_command())
        time.sleep(0.005)
    states = [m for m in probe.messages("/joint_states") if to_seconds(m.header.stamp) >= t_engaged]
    rest = next(m for m in states if abs(m.velocity[3]) < 0.02)
    assert to_seconds(rest.header.stamp) - t_engaged <= speed / (0.5 * ARM.max_acceleration[3]) + 0.15
    settled = [m for m in states if to_seconds(m.header.stamp) >= to_seconds(rest.header.stamp) + 0.1]
    assert max(abs(m.position[3] - settled[0].position[3]) for m in settled) < 2e-3
    status = probe.collect("/sim/status", 1, timeout=10, where=lambda s: s.commands_ignored_estop > 50)[-1]
    assert status.estop_engaged
    hold_at = list(probe.messages("/joint_states")[-1].position[:7])
    estop.publish(Bool(data=False))
    released = probe.collect("/sim/status", 1, timeout=10,
                             where=lambda s: not s.estop_engaged and to_seconds(s.header.stamp) > t_engaged)[0]
    t_reset = to_seconds(released.header.stamp)
    probe.collect("/joint_states", 1, timeout=10, where=lambda m: to_seconds(m.header.stamp) > t_reset + 0.3)
    after_reset = [m for m in probe.messages("/joint_states") if to_seconds(m.header.stamp) > t_reset]
    assert max(abs(m.position[3] - hold_at[3]) for m in after_reset) < 2e-3
    accepted_before = released.commands_accepted
    current = list(probe.messages("/joint_states")[-1].position[:7])
    for _ in range(20):
        pub.publish(_command(current))
        time.sleep(0.005)
    probe.collect("/sim/status", 1, timeout=10, where=lambda s: s.commands_accepted > accepted_before)
