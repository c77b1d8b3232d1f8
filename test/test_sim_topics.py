"""The simulator over topics: rates, command safety, the watchdog, the servo and the e-stop.

Tests start the node as a process. The tests that command the arm take part in the lockstep
(:class:`LockstepProbe`): the simulator waits for them at every 5 ms step, so each command and
e-stop acts at an exact simulated time.
"""

from __future__ import annotations

import math
import statistics

import pytest
from grasp_msgs.msg import SimStatus
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from geograsp_core.arm_model import load_arm_model
from geograsp_ros.qos import LATCHED, STREAM
from geograsp_ros.stamps import from_ns, to_seconds
from geograsp_testing.testing import LockstepProbe

pytestmark = pytest.mark.graph
ARM = load_arm_model()
PERIOD = 0.005


def _command(positions, velocities=None, stamp_ns: int = 0) -> JointTrajectory:
    msg = JointTrajectory()
    msg.header.stamp = from_ns(stamp_ns)
    msg.joint_names = list(ARM.joint_names)
    point = JointTrajectoryPoint()
    point.positions = [float(v) for v in positions]
    point.velocities = [float(v) for v in (velocities if velocities is not None else [0.0] * 7)]
    msg.points = [point]
    return msg


def test_joint_states_come_at_the_configured_rate(probe, graph, scenario_file):
    """Joint states come at the configured rate.

    Pass: with joint_state_rate 500 Hz, consecutive /joint_states stamps are 2 ms apart (median,
    sim time), positions, velocities and efforts have one entry per joint, all finite.
    """
    probe.subscribe(JointState, "/joint_states", STREAM)
    graph.start(
        "sarcos_sim", scenario_file=scenario_file, joint_state_rate=500.0, min_subscribers=1
    )
    msgs = probe.collect("/joint_states", 400, timeout=60)
    stamps = [to_seconds(m.header.stamp) for m in msgs]
    gaps = [b - a for a, b in zip(stamps, stamps[1:])]
    assert statistics.median(gaps) == pytest.approx(0.002, abs=1e-6)
    last = msgs[-1]
    assert list(last.name[:7]) == list(ARM.joint_names)
    assert len(last.position) == len(last.velocity) == len(last.effort) == len(last.name)
    assert all(
        math.isfinite(v) for v in list(last.position) + list(last.velocity) + list(last.effort)
    )


def test_nan_and_out_of_limit_commands_are_rejected(probe, graph, scenario_file):
    """Nan and out of limit commands are rejected.

    Pass: a NaN command and an out-of-limit command, sent at 0.1 s, are counted as rejected with a
    reason, none accepted, and the joint states stay finite and at home.
    """
    bad_nan = list(ARM.home)
    bad_nan[2] = float("nan")
    beyond = list(ARM.home)
    beyond[0] = ARM.upper[0] + 0.1
    probe.subscribe(SimStatus, "/sim/status", LATCHED)
    probe.subscribe(JointState, "/joint_states", STREAM)
    pubs = {}

    def on_step(step):
        if abs(step.t - 0.1) < 1e-9:
            return [
                (pubs["cmd"], _command(bad_nan, stamp_ns=step.stamp_ns)),
                (pubs["cmd"], _command(beyond, stamp_ns=step.stamp_ns)),
            ]
        return []

    stepper = LockstepProbe(probe, graph, PERIOD, on_step)
    pubs["cmd"] = stepper.commands
    graph.start("sarcos_sim", scenario_file=scenario_file, min_subscribers=1)
    status = probe.collect("/sim/status", 1, timeout=60, where=lambda s: s.commands_rejected >= 2)[
        -1
    ]
    stepper.check()
    assert status.commands_accepted == 0
    assert "outside" in status.last_rejection or "NaN" in status.last_rejection
    last = probe.collect(
        "/joint_states", 1, timeout=60, where=lambda m: to_seconds(m.header.stamp) > 0.3
    )[-1]
    assert all(math.isfinite(v) for v in last.position)
    assert max(abs(a - b) for a, b in zip(last.position[:7], ARM.home)) < 1e-3


def test_watchdog_holds_the_arm_when_commands_stop(probe, graph, scenario_file):
    """Watchdog holds the arm when commands stop.

    Pass: valid commands at home every 5 ms until 0.2 s, then none: /sim/status reports
    watchdog_holding within the 100 ms timeout plus one status period (20 ms) of the last command,
    in simulated time, and the arm stays still (joint speeds below 0.05 rad/s half a second later).
    """
    probe.subscribe(SimStatus, "/sim/status", LATCHED)
    probe.subscribe(JointState, "/joint_states", STREAM)
    last_command = 0.195
    pubs = {}

    def on_step(step):
        if step.t <= last_command + 1e-9:
            return [(pubs["cmd"], _command(ARM.home, stamp_ns=step.stamp_ns))]
        return []

    stepper = LockstepProbe(probe, graph, PERIOD, on_step)
    pubs["cmd"] = stepper.commands
    graph.start("sarcos_sim", scenario_file=scenario_file, min_subscribers=1, status_rate=50.0)
    holding = probe.collect(
        "/sim/status",
        1,
        timeout=60,
        where=lambda s: s.watchdog_holding and to_seconds(s.header.stamp) > last_command,
    )[0]
    stepper.check()
    assert to_seconds(holding.header.stamp) - last_command <= 0.1 + 1 / 50.0 + 1e-6
    assert holding.commands_accepted == round(last_command / PERIOD) + 1
    assert holding.watchdog_timeout == pytest.approx(0.1)
    later = probe.collect(
        "/joint_states",
        1,
        timeout=60,
        where=lambda m: to_seconds(m.header.stamp) > to_seconds(holding.header.stamp) + 0.5,
    )[0]
    assert max(abs(v) for v in later.velocity[:7]) < 0.05


def test_servo_tracks_a_step_and_a_sine_over_topics(probe, graph, scenario_file):
    """Servo tracks a step and a sine over topics.

    Pass (the README's servo numbers, over topics): a 0.2 rad step of joint 1 commanded every 5 ms
    from 0.1 s is within 0.005 rad after 0.5 s of simulated time; then (from 0.8 s) a 0.5 Hz, 0.15
    rad sine of joint 4 with velocity feed-forward is tracked within 0.03 rad (1 s, after a 0.2 s
    lead-in).
    """
    probe.subscribe(JointState, "/joint_states", STREAM)
    target = list(ARM.home)
    target[0] += 0.2
    w, amp, t_step, t_sine = 2 * math.pi * 0.5, 0.15, 0.1, 0.8
    pubs = {}

    def sine(t):
        q, qd = list(target), [0.0] * 7
        q[3] += amp * math.sin(w * (t - t_sine))
        qd[3] = amp * w * math.cos(w * (t - t_sine))
        return q, qd

    def on_step(step):
        if step.t < t_step - 1e-9:
            return []
        if step.t < t_sine - 1e-9:
            return [(pubs["cmd"], _command(target, stamp_ns=step.stamp_ns))]
        q, qd = sine(step.t)
        return [(pubs["cmd"], _command(q, qd, stamp_ns=step.stamp_ns))]

    stepper = LockstepProbe(probe, graph, PERIOD, on_step)
    pubs["cmd"] = stepper.commands
    graph.start("sarcos_sim", scenario_file=scenario_file, min_subscribers=1)
    probe.collect(
        "/joint_states", 1, timeout=90, where=lambda m: to_seconds(m.header.stamp) >= t_sine + 1.2
    )
    stepper.check()
    states = probe.messages("/joint_states")
    after = [m for m in states if to_seconds(m.header.stamp) >= t_step + 0.5]
    assert abs(after[0].position[0] - target[0]) < 0.005
    worst = max(
        abs(m.position[3] - sine(to_seconds(m.header.stamp))[0][3])
        for m in states
        if t_sine + 0.2 <= to_seconds(m.header.stamp) <= t_sine + 1.2
    )
    assert worst < 0.03, worst


def test_estop_brakes_holds_ignores_commands_and_a_reset_does_not_restart(probe, graph, tmp_path):
    """Estop brakes holds ignores commands and a reset does not restart.

    Pass (no controller running): joint 4 moving at about 0.45 rad/s on a commanded sine; a latched
    /estop true at 1.0 s: /sim/status reports it within 30 ms, the joint comes to rest (< 0.02
    rad/s) within v / (a_max / 2) + 0.15 s, and the commands that keep coming are ignored (counted;
    the arm stays within 2 mrad of where it stopped). A /estop false at 1.6 s resets it and the
    commands stop: the arm still holds (nothing restarts it); from 2.0 s a command at the current
    pose is accepted again.
    """
    scenario_file = (
        tmp_path / "ball_away.yaml"
    )  # the ball stays 2 m away: nothing but the e-stop acts
    scenario_file.write_text(
        "grasp_surface: plane:0,0,1,0.30\nduration: 30\nobject:\n  motion:\n"
        "    kind: conveyor\n    start: [2.0, 2.0, 0.5]\n    velocity: [0, 0, 0]\n"
    )
    probe.subscribe(JointState, "/joint_states", STREAM)
    probe.subscribe(SimStatus, "/sim/status", LATCHED)
    w, amp = 2 * math.pi * 0.5, 0.15
    engage, reset, resume = 1.0, 1.6, 2.0
    pubs = {}

    def on_step(step):
        sent = []
        if step.t < reset - 1e-9:  # the sine, on through the e-stop (ignored)
            q, qd = list(ARM.home), [0.0] * 7
            q[3] += amp * math.sin(w * step.t)
            qd[3] = amp * w * math.cos(w * step.t)
            sent.append((pubs["cmd"], _command(q, qd, stamp_ns=step.stamp_ns)))
        elif step.t >= resume - 1e-9:  # after the reset and a pause: hold where it is
            sent.append(
                (pubs["cmd"], _command(step.joint_state.position[:7], stamp_ns=step.stamp_ns))
            )
        if abs(step.t - engage) < 1e-9:
            sent.append((pubs["estop"], Bool(data=True)))
        if abs(step.t - reset) < 1e-9:
            sent.append((pubs["estop"], Bool(data=False)))
        return sent

    stepper = LockstepProbe(probe, graph, PERIOD, on_step)
    pubs["cmd"] = stepper.commands
    pubs["estop"] = stepper.publisher(Bool, "/estop", LATCHED)
    graph.start(
        "sarcos_sim", scenario_file=str(scenario_file), min_subscribers=1, status_rate=50.0
    )
    probe.collect(
        "/joint_states", 1, timeout=120, where=lambda m: to_seconds(m.header.stamp) >= resume + 0.3
    )
    stepper.check()
    states = probe.messages("/joint_states")
    speed = abs(next(m for m in states if to_seconds(m.header.stamp) >= engage).velocity[3])
    assert speed > 0.3
    statuses = probe.messages("/sim/status")
    engaged = next(s for s in statuses if s.estop_engaged)
    t_engaged = to_seconds(engaged.header.stamp)
    assert engage <= t_engaged <= engage + 0.03
    braking = [m for m in states if t_engaged <= to_seconds(m.header.stamp) < reset]
    rest = next(m for m in braking if abs(m.velocity[3]) < 0.02)
    assert (
        to_seconds(rest.header.stamp) - t_engaged <= speed / (0.5 * ARM.max_acceleration[3]) + 0.15
    )
    settled = [
        m for m in braking if to_seconds(m.header.stamp) >= to_seconds(rest.header.stamp) + 0.1
    ]
    assert max(abs(m.position[3] - settled[0].position[3]) for m in settled) < 2e-3
    assert (
        max(s.commands_ignored_estop for s in statuses if to_seconds(s.header.stamp) < reset) > 50
    )
    released = next(
        s for s in statuses if not s.estop_engaged and to_seconds(s.header.stamp) > t_engaged
    )
    t_reset = to_seconds(released.header.stamp)
    hold_at = settled[-1].position[3]
    held = [m for m in states if t_reset < to_seconds(m.header.stamp) < resume]
    assert held and max(abs(m.position[3] - hold_at) for m in held) < 2e-3
    accepted_before = released.commands_accepted
    later = probe.collect(
        "/sim/status", 1, timeout=60, where=lambda s: to_seconds(s.header.stamp) >= resume + 0.2
    )[0]
    assert later.commands_accepted > accepted_before and not later.estop_engaged
