"""The controller node's schedule on its own: which cycle runs, what it reads, the tracker."""

from __future__ import annotations

from geograsp_controller.controller_messages import CycleTimings, percentiles
from geograsp_controller.cycle_inputs import CycleInputs, TrackerWatch

MS = 1_000_000  # ns
POSE, IR, JS = "pose", "ir", "joint_states"


def _inputs(upstream=(POSE, IR)) -> CycleInputs:
    inputs = CycleInputs((POSE, IR), 4 * MS, joint_states_key=JS)
    inputs.upstream = {key: f"{key}_node" for key in upstream}
    return inputs


def _received(ns: int) -> dict:
    return {"received_timestamp": ns, "source_timestamp": ns}


def test_a_lockstep_cycle_waits_for_its_steps_joint_state_and_every_upstream_frame():
    """A lockstep cycle runs on its own step once every input of that step is there.

    Pass: the first cycle starts on the newest joint state on one of the node's steps (4 ms, not
    the 5 ms one); it waits while the IR frame of 4 ms is missing (and says so, the joint state
    first when that is missing too), runs once it came, takes the frames up to its step and leaves
    the later one, and the next cycle is due one period on.
    """
    inputs = _inputs()
    inputs.add_joint_state(4 * MS, "js4", arrival=0.0, received_ns=10)
    inputs.add_joint_state(5 * MS, "js5", arrival=0.0, received_ns=11)
    inputs.add_frame(POSE, 4 * MS, "pose4", _received(12))
    inputs.add_frame(POSE, 8 * MS, "pose8", _received(13))
    assert inputs.due(lockstep=True, on_steps=True, now=0.0, late_input_timeout=0.002) is None
    assert inputs.next_due_ns == 4 * MS
    assert inputs.missing_inputs(4 * MS) == [IR]
    assert inputs.missing_inputs(8 * MS) == [JS, IR]
    assert inputs.wake_keys(lockstep=True) == (IR,)
    inputs.add_frame(IR, 4 * MS, "ir4", _received(20))
    assert inputs.due(True, True, 0.0, 0.002) == (4 * MS, False)
    joint_state, taken = inputs.take(4 * MS, lockstep=True)
    assert joint_state == "js4" and inputs.last_input == IR  # the IR frame came last
    assert [f.message for f in taken[POSE]] == ["pose4"]
    assert [f.message for f in taken[IR]] == ["ir4"]
    assert [f.message for f in inputs.frames[POSE]] == ["pose8"]
    assert inputs.next_due_ns == 8 * MS and list(inputs.joint_states) == [5 * MS]
    assert inputs.due(True, True, 0.0, 0.002) is None


def test_a_real_time_cycle_runs_on_the_newest_joint_state_late_after_the_timeout():
    """In real time the newest joint state runs, and it runs late once the timeout passed.

    Pass: with the sensors' frames of its step missing it waits within ``late_input_timeout``
    after the joint state arrived and runs late after it; it takes every frame that came (a later
    step's too); with the frames there it runs at once, not late.
    """
    inputs = _inputs(upstream=(POSE,))
    inputs.add_joint_state(4 * MS, "js4", arrival=10.0, received_ns=1)
    inputs.add_joint_state(8 * MS, "js8", arrival=10.0, received_ns=2)
    assert inputs.due(False, True, now=10.001, late_input_timeout=0.002) is None
    assert inputs.due(False, True, now=10.003, late_input_timeout=0.002) == (8 * MS, True)
    inputs.add_frame(POSE, 12 * MS, "pose12", _received(3))
    assert inputs.due(False, True, now=10.001, late_input_timeout=0.002) == (8 * MS, False)
    _, taken = inputs.take(8 * MS, lockstep=False)
    assert [f.message for f in taken[POSE]] == ["pose12"] and not inputs.frames[POSE]
    assert inputs.wake_keys(lockstep=False) is None


def test_the_tracker_watch_reports_a_lost_bridge_in_real_time_only():
    """A lost liveliness counts once the newest sample is older than the deadline (real time).

    Pass: before the first liveliness nothing is lost; a change is reported once (alive, then
    lost); a lost bridge whose samples are still fresh is not lost; stale, it is, naming the lease;
    in lockstep never.
    """
    watch = TrackerWatch(lease=0.1, deadline=0.05)
    assert watch.lost(False, 1.0) is None
    assert watch.liveliness(1) is True and watch.liveliness(1) is None
    assert watch.liveliness(0) is False
    assert watch.lost(False, 0.01) is None
    assert "100 ms" in watch.lost(False, 0.06)
    assert watch.lost(True, 0.06) is None


def test_cycle_timings_count_overruns_and_give_percentiles():
    """Cycle times are counted per diagnostics window and for the run.

    Pass: a cycle longer than the period is an overrun; the window's median and max go out once
    and the window starts anew; the run's percentiles are in ms; none without values.
    """
    timings = CycleTimings(period=0.004)
    assert not timings.cycle_done(0.001) and timings.cycle_done(0.005)
    assert timings.overruns == 1 and timings.last == 0.005
    assert timings.take_window() == (0.003, 0.005)
    assert timings.take_window() == (0.0, 0.0)
    assert timings.summary()["cycle_ms"]["max"] == 5.0
    assert percentiles([]) == {}
