"""The lockstep schedule and the simulator's answer bookkeeping, without ROS."""

from __future__ import annotations

import pytest

from geograsp_core.lockstep import (
    AnswerLedger,
    AnswerWait,
    BarrierSchedule,
    Participant,
    StartGate,
    StartState,
    StartVerdict,
)

STEP_NS = 1_000_000  # 1 ms physics steps
COMMAND = "/sarcos/joint_command"
FRAME = "/sim/ground_truth"

CONTROLLER = Participant(
    "/controller", (COMMAND,), period_steps=4, inputs=("/tracker/pose",), outputs=(COMMAND,)
)
TRACKER = Participant("/tracker", ("/tracker/pose",), inputs=(FRAME,), outputs=("/tracker/pose",))
RECORDER = Participant("/recorder", ("/recorder/progress",), lag_steps=20, inputs=(FRAME,))


def _ledger(*participants: Participant) -> AnswerLedger:
    ledger = AnswerLedger(STEP_NS, COMMAND, frame_steps=10)
    for p in participants:
        ledger.join(p.name, p)
    ledger.reschedule(FRAME, lockstep=True)
    return ledger


def test_barriers_fall_on_the_periodic_participants_steps_and_followers_are_due_at_each():
    """Barriers fall on the periodic participants' steps, and followers are due at each.

    Pass: with a controller every 4 steps, the barriers are the multiples of 4, the next after 5 is
    8, and at step 8 the controller and the tracker (a follower) are due; without a periodic
    participant the frame period (10 steps) sets them.
    """
    schedule = BarrierSchedule([CONTROLLER, TRACKER], 10)
    assert [k for k in range(13) if schedule.is_barrier(k)] == [0, 4, 8, 12]
    assert schedule.next_barrier(5) == 8
    assert {p.name for p in schedule.due(8)} == {"/controller", "/tracker"}
    assert schedule.due(6) == []
    followers = BarrierSchedule([TRACKER], 10)
    assert followers.next_barrier(0) == 10


def test_a_barrier_waits_for_its_due_answers_the_sensor_first_and_releases_when_they_come():
    """A barrier waits for its due answers, the sensor first, and releases when they come.

    Pass: at barrier 4 the controller and the tracker owe answers; before step 4 runs both are
    missing, the tracker first (the controller reads its output); an answer stamped between steps
    or beyond the next barrier answers nothing; once both answered for step 4 nothing is missing,
    and a second answer for a past step is dropped at the next barrier.
    """
    ledger = _ledger(CONTROLLER, TRACKER)
    ledger.open_barrier(4)
    assert ledger.missing(4) == ["/tracker", "/controller"]
    assert not ledger.record_answer("/tracker", 4 * STEP_NS + 1, current_step=4)
    assert not ledger.record_answer("/tracker", 12 * STEP_NS, current_step=4)
    assert ledger.record_answer("/tracker", 4 * STEP_NS, current_step=4)
    assert ledger.missing(4) == ["/controller"]
    assert ledger.record_answer("/controller", 4 * STEP_NS, current_step=4)
    assert ledger.missing(4) == []
    ledger.record_answer("/tracker", 4 * STEP_NS, current_step=5)  # a duplicate
    ledger.open_barrier(8)
    assert ledger.answered["/tracker"] == set()
    assert ledger.controllers() == ["/controller"]


def test_a_trailing_recorder_is_needed_only_after_its_lag_and_its_answer_covers_earlier_steps():
    """A trailing recorder is needed only after its lag, and its answer covers earlier steps.

    Pass: the recorder (lag 20 steps) owes answers for barriers 0 and 10 but is missing only from
    step 20 on; one answer for step 10 answers both (it is cumulative), and the missing list
    empties.
    """
    ledger = _ledger(RECORDER)
    ledger.open_barrier(0)
    ledger.open_barrier(10)
    assert ledger.missing(19) == []
    assert ledger.missing(20) == ["/recorder"]
    assert ledger.cumulative("/recorder")
    assert ledger.record_answer("/recorder", 10 * STEP_NS, current_step=20)
    assert ledger.missing(30) == [] and ledger.pending == []


def test_answers_that_another_participants_imply_are_not_waited_for_unless_observed():
    """Answers that another participant's imply are not waited for, unless observed.

    Pass: a controller that waits for the tracker's pose at each of its steps implies the
    tracker's answers (the tracker is not read directly, nor owed at barriers); after a long wait
    (``observe_implied``) a missing controller names the tracker that has not answered beside it.
    """
    waiting = Participant(
        "/controller",
        (COMMAND,),
        period_steps=4,
        inputs=("/tracker/pose",),
        outputs=(COMMAND,),
        waits_for=("/tracker/pose",),
    )
    ledger = _ledger(waiting, TRACKER)
    assert ledger.implied == {"/tracker": "/controller"}
    assert not ledger.read_directly("/tracker") and ledger.read_directly("/controller")
    ledger.open_barrier(4)
    assert ledger.missing(4) == ["/controller"]
    ledger.observe_implied = True
    assert ledger.read_directly("/tracker")
    assert ledger.missing(4) == ["/tracker", "/controller"]


def test_a_second_controller_is_refused_by_name_and_a_rejoining_one_is_not():
    """A second controller is refused by name, and a rejoining one is not.

    Pass: a participant that also answers on the joint-command topic while another controller is
    registered raises ValueError naming both (its commands could not be told from the other's)
    and is not registered; the controller itself rejoining under its name, and participants that
    answer elsewhere, are taken.
    """
    ledger = _ledger(CONTROLLER, TRACKER)
    stepper = Participant("/test_stepper", ("/test_stepper/ack", COMMAND), period_steps=4)
    with pytest.raises(ValueError, match="/test_stepper answers with joint commands.*/controller"):
        ledger.join(stepper.name, stepper)
    assert "/test_stepper" not in ledger.participants
    ledger.join(CONTROLLER.name, CONTROLLER)
    ledger.join(RECORDER.name, RECORDER)
    assert ledger.controllers() == ["/controller"] and "/recorder" in ledger.participants


def test_the_start_waits_for_every_expected_participant_and_gives_up_after_the_timeout():
    """The start gate waits for the expected registrations, notes who is missing, then gives up.

    Pass: with one of two registered it waits, noting the missing one once per note period; past
    the timeout it gives up naming that one; with both registered it starts at once.
    """
    gate = StartGate(["/a", "/b"], start_timeout=10.0, created=100.0, note_every=5.0)
    gate.registered.add("/a")
    first = gate.verdict(101.0, subscribers=0)
    assert first.state is StartState.WAIT and first.missing == ("/b",) and not first.note
    assert gate.verdict(105.5, 0).note and not gate.verdict(106.0, 0).note
    assert gate.verdict(110.5, 0) == StartVerdict(StartState.GIVE_UP, ("/b",))
    gate.registered.add("/b")
    assert gate.verdict(110.5, 0) == StartVerdict(StartState.START)


def test_the_start_signal_and_subscribers_are_waited_for_only_until_the_timeout():
    """A missing /sim/start or subscriber delays the start until the timeout, then is warned of.

    Pass: without the signal it waits; with it and too few subscribers it waits; past the timeout
    it starts, warning of the subscribers; with the signal and enough subscribers it starts
    without a warning.
    """
    gate = StartGate([], start_timeout=10.0, created=0.0, wait_for_start=True, min_subscribers=2)
    assert gate.verdict(1.0, subscribers=2).state is StartState.WAIT
    gate.signal = True
    assert gate.verdict(1.0, subscribers=1).state is StartState.WAIT
    late = gate.verdict(11.0, subscribers=1)
    assert late.state is StartState.START and late.warnings == (
        "starting with 1 of 2 expected subscribers",
    )
    assert gate.verdict(1.0, subscribers=2) == StartVerdict(StartState.START)


def test_a_wait_for_answers_is_reported_each_period_and_summed():
    """A barrier's wait is timed, reported every period and summed over the run.

    Pass: a wait of 0.5 s is not reported and ends unreported; a second wait is reported at 1 s and
    again at 2 s (not between), ends reported with its length, and the run's total is both.
    """
    wait = AnswerWait(report_every=1.0)
    assert not wait.still_missing(["/c"], 0.0) and not wait.still_missing(["/c"], 0.5)
    assert wait.waiting_for == ["/c"] and wait.elapsed(0.5) == 0.5
    assert wait.answered(0.5) is None and wait.waiting_for == [] and wait.elapsed(0.6) == 0.0
    assert not wait.still_missing(["/c"], 10.0)
    assert wait.still_missing(["/c"], 11.0) and not wait.still_missing(["/c"], 11.5)
    assert wait.still_missing(["/c", "/d"], 12.0) and wait.waiting_for == ["/c", "/d"]
    assert wait.answered(12.5) == 2.5
    assert wait.waited == 3.0
    assert wait.answered(13.0) is None
