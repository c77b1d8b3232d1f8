"""The ROS side of the lockstep (:mod:`geograsp_core.lockstep`).

Registration, answers, the simulator's published set-up.

- A participant registers once, latched, on ``/lockstep/participants``
  (grasp_msgs/LockstepParticipant): its name, the topic it answers on, its period and the lag its
  answers may have, and the topics it reads and writes (resolved names).
- The simulator publishes its set-up, latched, on ``/sim/lockstep`` (grasp_msgs/LockstepConfig)
  when it starts stepping: lockstep or real time, the physics step, the participants it waits for,
  the seed.
- An answer for step k is any message on the participant's answer topic whose header.stamp is step
  k's time; the simulator reads only that stamp, from the serialized message
  (:func:`header_stamp_ns`).
"""

from __future__ import annotations

import struct

from grasp_msgs.msg import LockstepConfig, LockstepParticipant
from rclpy.node import Node

from geograsp_core.lockstep import Participant
from geograsp_core.sim_clock import StepClock

from . import topics
from .qos import LATCHED

_HEADER_STAMP = struct.Struct(
    "<iI"
)  # after the 4-byte CDR encapsulation: header.stamp.sec, .nanosec


def header_stamp_ns(serialized: bytes) -> int:
    """Return the header.stamp (ns) of a serialized message whose first field is a std_msgs/Header.

    Little-endian CDR, as every ROS 2 middleware writes it on one host.
    """
    sec, nanosec = _HEADER_STAMP.unpack_from(serialized, 4)
    return sec * 1_000_000_000 + nanosec


def type_name(msg_type) -> str:
    """``pkg/msg/Type`` of a message class."""
    return f"{msg_type.__module__.split('.')[0]}/msg/{msg_type.__name__}"


def register_participant(
    node: Node,
    answers,
    period_ns: int = 0,
    max_lag_ns: int = 0,
    inputs: list[str] | tuple[str, ...] = (),
    outputs: list[str] | tuple[str, ...] = (),
    lead_ns: int = 0,
    waits_for: list[str] | tuple[str, ...] = (),
):
    """Publish ``node``'s lockstep registration (latched); returns the publisher (keep it alive).

    ``answers``: the publisher of its answers, or a list of them. Topic names must be resolved ones
    (a publisher's or subscription's ``topic_name``). ``lead_ns`` and ``waits_for``: see
    grasp_msgs/LockstepParticipant.
    """
    answers = list(answers) if isinstance(answers, (list, tuple)) else [answers]
    pub = node.create_publisher(LockstepParticipant, topics.LOCKSTEP_PARTICIPANTS, LATCHED)
    msg = LockstepParticipant(
        name=node.get_fully_qualified_name(),
        answer_topics=[a.topic_name for a in answers],
        answer_types=[type_name(a.msg_type) for a in answers],
        period_ns=int(period_ns),
        max_lag_ns=int(max_lag_ns),
        inputs=list(inputs),
        outputs=list(outputs),
        lead_ns=int(lead_ns),
        waits_for=list(waits_for),
    )
    pub.publish(msg)
    return pub


def participant_of(msg: LockstepParticipant, clock: StepClock) -> Participant:
    """Return the schedule's record of a registration.

    ValueError when its period is not a whole number of steps.
    """
    period = 0
    if msg.period_ns:
        period, rest = divmod(int(msg.period_ns), clock.dt_ns)
        if rest or period < 1:
            raise ValueError(
                f"{msg.name}: its period {msg.period_ns / 1e6:g} ms is not a whole number of "
                f"{clock.dt_ns / 1e6:g} ms physics steps"
            )
    lag = -(-int(msg.max_lag_ns) // clock.dt_ns)  # a lag rounds up to whole steps
    lead = int(msg.lead_ns) // clock.dt_ns  # a lead rounds down
    return Participant(
        msg.name,
        tuple(msg.answer_topics),
        period,
        lag,
        tuple(msg.inputs),
        tuple(msg.outputs),
        lead,
        tuple(msg.waits_for),
    )


def config_message(
    lockstep: bool,
    clock: StepClock,
    participants: list[LockstepParticipant],
    seed: int,
    last_step: int = 0,
) -> LockstepConfig:
    return LockstepConfig(
        lockstep=lockstep,
        step_period_ns=clock.dt_ns,
        participants=list(participants),
        seed=int(seed),
        last_step=int(last_step),
    )
