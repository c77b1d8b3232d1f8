"""The simulator's side of the lockstep over ROS: registrations, answer topics, the set-up.

The books (who owes an answer for which step) are kept by
:class:`geograsp_core.lockstep.AnswerLedger`, without ROS; this module feeds it. Participants
register on ``/lockstep/participants`` (``grasp_msgs/LockstepParticipant``); a valid registration
joins the ledger, and the participant's answer topics are read raw (only their header stamps
matter), except the joint commands, which the simulator reads anyway. The set-up it announces on
``/sim/lockstep`` lists the registrations by name, so that every run sends the same bytes.
"""

from __future__ import annotations

from typing import Iterator

from grasp_msgs.msg import IrProximity, LockstepAck, LockstepConfig, ObjectPoseFrame
from trajectory_msgs.msg import JointTrajectory

from geograsp_core.lockstep import AnswerLedger
from geograsp_core.sim_clock import StepClock
from geograsp_ros import topics
from geograsp_ros.lockstep_node import config_message, header_stamp_ns, participant_of
from geograsp_ros.node_runtime import PolledInputs
from geograsp_ros.qos import STREAM

# The answer types the simulator knows, by topic type: all start with a std_msgs/Header.
ANSWER_TYPES = {
    "trajectory_msgs/msg/JointTrajectory": JointTrajectory,
    "grasp_msgs/msg/ObjectPoseFrame": ObjectPoseFrame,
    "grasp_msgs/msg/IrProximity": IrProximity,
    "grasp_msgs/msg/LockstepAck": LockstepAck,
}


class LockstepAnswers:
    """Registrations and answers of the lockstep participants, read through ``inputs``.

    ``frame_topic``: the resolved name of the ground-truth frames (its readers get them ahead);
    ``frame_steps``: the barrier period when nobody has one; ``logger``: the node's.
    """

    def __init__(
        self,
        inputs: PolledInputs,
        clock: StepClock,
        frame_topic: str,
        frame_steps: int,
        logger,
    ) -> None:
        self.inputs, self.clock, self.frame_topic, self.logger = inputs, clock, frame_topic, logger
        self.command_topic = inputs.resolved(topics.JOINT_COMMAND)
        self.ledger = AnswerLedger(clock.dt_ns, self.command_topic, frame_steps)
        self.registrations: dict[str, object] = {}  # name -> its LockstepParticipant message
        self.answer_topics: dict[str, str] = {}  # answer topic -> the input key it is drained by

    def take_registrations(self) -> Iterator[tuple[str, bool]]:
        """Join the registrations that came; yield (name, rejoined) after each one joins.

        A registration whose answers are of an unknown type, or that the ledger refuses (a second
        controller), is logged as an error and skipped.
        """
        for msg in self.inputs.drain(topics.LOCKSTEP_PARTICIPANTS):
            unknown = [t for t in msg.answer_types if t not in ANSWER_TYPES]
            if unknown or not msg.answer_topics or len(msg.answer_topics) != len(msg.answer_types):
                self.logger.error(
                    f"lockstep registration of {msg.name} refused: its answers must be on "
                    f"topics of the types {', '.join(ANSWER_TYPES)} (got {list(msg.answer_types)})"
                )
                continue
            try:
                self.ledger.join(msg.name, participant_of(msg, self.clock))
            except ValueError as exc:
                self.logger.error(f"lockstep registration refused: {exc}")
                continue
            rejoined = msg.name in self.registrations
            self.registrations[msg.name] = msg
            yield msg.name, rejoined

    def reschedule(
        self, lockstep: bool, seed: int, duration_steps: int
    ) -> LockstepConfig:
        """Rebuild the schedule, read the answers it needs, and return the set-up to announce."""
        self.ledger.reschedule(self.frame_topic, lockstep)
        for name in self.ledger.participants:
            if self.ledger.read_directly(name):
                self._subscribe_answers(name)
        return config_message(
            lockstep,
            self.clock,
            # by name, not in the order they came: the same bytes in every run
            [self.registrations[name] for name in sorted(self.registrations)],
            seed,
            duration_steps,
        )

    def _subscribe_answers(self, name: str) -> None:
        """Read ``name``'s answer topics (raw: only their header stamps matter)."""
        msg = self.registrations[name]
        for topic, kind in zip(msg.answer_topics, msg.answer_types):
            if topic in self.answer_topics:
                continue
            if topic == self.command_topic:
                self.answer_topics[topic] = topics.JOINT_COMMAND
            else:
                self.inputs.add(ANSWER_TYPES[kind], topic, STREAM, raw=True)
                self.answer_topics[topic] = topic

    def observe_implied(self) -> None:
        """On a long wait, read the implied participants' answers too.

        Their history comes with the subscription, so that the wait names the one that holds the
        others up.
        """
        if self.ledger.observe_implied or not self.ledger.implied:
            return
        self.ledger.observe_implied = True
        for name in self.ledger.implied:
            self._subscribe_answers(name)

    def read_answers(self, current_step: int) -> None:
        """Record the answers that came on every answer topic but the joint commands'."""
        for topic, key in self.answer_topics.items():
            if key == topics.JOINT_COMMAND:
                continue  # read with the commands
            names = [n for n, p in self.ledger.participants.items() if topic in p.answer_topics]
            for raw in self.inputs.drain(key):
                try:
                    stamp = header_stamp_ns(raw)
                except Exception:  # noqa: BLE001 - a message too short to hold a header
                    continue
                for name in names:
                    self.ledger.record_answer(name, stamp, current_step)
