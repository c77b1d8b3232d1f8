"""The lockstep schedule and the simulator's answer bookkeeping, without ROS."""

from __future__ import annotations

import pytest

from geograsp_core.lockstep import AnswerLedger, BarrierSchedule, Participant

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
