"""The lockstep schedule of the simulation: who must answer at which physics step, without ROS.

The simulator owns time. It advances past a step only when every participant due at that step has
answered for it (PX4 SITL's lockstep, CARLA's synchronous mode, Webots' synchronization):

- a **periodic** participant (the controller, ``period_steps`` > 0) is due at every multiple of its
  period; its answer for step k is a message stamped with step k's time (the controller's joint
  command);
- a **follower** (``period_steps`` == 0: the sensor models, the recorder) is due at every *barrier
  step*, where the simulator publishes a ground-truth frame: the union of the periodic
  participants' due steps (or every ``default_period_steps`` when there are none);
- an answer may trail by ``lag_steps``: the answer for step k is needed before the simulator
  executes step k + lag_steps (the recorder's backpressure window, the command's actuation delay);
- a follower with a ``lead_steps`` (a sensor whose samples arrive that many steps after they are
  taken) gets the frame it answers barrier k with at step k - lead
  (:meth:`BarrierSchedule.frame_step`), and works while the physics runs on;
- a participant that waits at its steps for the answers of others (the controller for the sensors'
  frames, ``waits_for``) implies their answers with its own (:meth:`BarrierSchedule.implied`): the
  simulator need not read those.

The in-process trial follows the same :class:`BarrierSchedule`, so a trial and a run through the
graph step, sample and command at the same steps.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field


@dataclass(frozen=True)
class Participant:
    """One node in the lockstep (as it registers on ``/lockstep/participants``)."""

    name: str
    answer_topics: tuple[str, ...]
    period_steps: int = 0  # 0: a follower, due at every barrier step
    lag_steps: int = 0  # its answer for step k is needed before step k + lag_steps runs
    inputs: tuple[str, ...] = field(default=())
    outputs: tuple[str, ...] = field(default=())
    lead_steps: int = 0  # a follower: it may get the frame for barrier k at step k - lead_steps
    waits_for: tuple[str, ...] = field(
        default=()
    )  # topics whose message of each of its steps it waits for

    def __post_init__(self) -> None:
        if self.period_steps < 0 or self.lag_steps < 0 or self.lead_steps < 0:
            raise ValueError(f"participant {self.name}: period, lag and lead must be >= 0 steps")


class BarrierSchedule:
    """Barrier steps and the participants due at each (steps are physics steps from 0)."""

    MAX_HYPERPERIOD = (
        100_000  # steps: barrier gaps are checked over one hyperperiod up to this long
    )

    def __init__(
        self,
        participants: list[Participant] | tuple[Participant, ...],
        default_period_steps: int,
        frame_readers: tuple[str, ...] | None = None,
    ) -> None:
        """Lockstep schedule of the participants.

        ``frame_readers``: the names of the participants that read the ground-truth frames (their
        smallest lead sets :attr:`lead_steps`); None: the followers.
        """
        if default_period_steps < 1:
            raise ValueError("the default barrier period must be at least one step")
        self.participants = tuple(participants)
        periods = sorted({p.period_steps for p in self.participants if p.period_steps > 0})
        self.periods = tuple(periods) or (default_period_steps,)
        self.base_period = math.gcd(*self.periods)
        readers = [
            p
            for p in self.participants
            if (p.name in frame_readers if frame_readers is not None else p.period_steps == 0)
        ]
        lead = min((p.lead_steps for p in readers), default=0)
        self.lead_steps = min(lead, self._smallest_gap())

    def _smallest_gap(self) -> int:
        """Return the fewest steps between two consecutive barriers.

        0 when the hyperperiod is too long to check.
        """
        hyper = math.lcm(*self.periods)
        if hyper > self.MAX_HYPERPERIOD:
            return 0
        steps = sorted({k for period in self.periods for k in range(0, hyper + 1, period)})
        return min(b - a for a, b in zip(steps, steps[1:]))

    def frame_step(self, barrier: int) -> int:
        """Return the step at which the frame for ``barrier`` goes out: ``lead_steps`` before it.

        Never before step 0.
        """
        return max(0, barrier - self.lead_steps)

    def implied(self) -> dict[str, str]:
        """Participant -> the participant whose answers imply its own.

        One that waits, at every step the first is due and with no lag on either side, for a
        message on one of its answer topics.
        """
        out = {}
        for p in self.participants:
            if p.lag_steps:
                continue
            for q in self.participants:
                if q is p or q.lag_steps or not set(q.waits_for) & set(p.answer_topics):
                    continue
                if self._covers(q, p):
                    out[p.name] = q.name
                    break
        return out

    def _covers(self, q: Participant, p: Participant) -> bool:
        """``q`` is due at every step ``p`` is due."""
        if q.period_steps == 0:  # a follower is due at every barrier
            return True
        if p.period_steps:
            return p.period_steps % q.period_steps == 0
        return all(period % q.period_steps == 0 for period in self.periods)

    def is_barrier(self, step: int) -> bool:
        return any(step % period == 0 for period in self.periods)

    def next_barrier(self, step: int) -> int:
        """Return the first barrier step strictly after ``step``."""
        return min((step // period + 1) * period for period in self.periods)

    def due(self, step: int) -> list[Participant]:
        """Return the participants that answer for ``step`` (a barrier step)."""
        if not self.is_barrier(step):
            return []
        return [p for p in self.participants if p.period_steps == 0 or step % p.period_steps == 0]


class AnswerLedger:
    """The simulator's barrier bookkeeping: which participant owes an answer for which step.

    The simulator opens each barrier step (:meth:`open_barrier`: the participants due there owe
    their answers), records the answers as they come (:meth:`record_answer`, by their stamps in
    ns), and before executing a step asks which participants it still waits for
    (:meth:`missing`). ``command_topic`` is the topic of the arm's joint commands: a participant
    that answers on it is a controller. Participants whose answers another's imply
    (:meth:`BarrierSchedule.implied`) are not waited for, unless :attr:`observe_implied` is set
    (after a long wait, so that the wait names the participant that holds the others up).
    """

    def __init__(self, step_ns: int, command_topic: str, frame_steps: int) -> None:
        self.step_ns, self.command_topic, self.frame_steps = step_ns, command_topic, frame_steps
        self.participants: dict[str, Participant] = {}
        self.answered: dict[str, set[int]] = {}  # participant -> steps answered, not waited for
        self.pending: list[tuple[str, int, int]] = []  # (participant, step owed, needed by step)
        self.seen: dict[str, int] = {}  # participant -> newest step it answered for
        self.schedule = BarrierSchedule([], frame_steps)
        self.implied: dict[str, str] = {}  # participant -> the one whose answers imply its own
        self.observe_implied = False

    def join(self, name: str, participant: Participant) -> None:
        """Register ``participant`` under ``name`` (again, when it rejoins).

        ValueError when it answers with joint commands and another participant already does: a
        joint command carries no sender, so neither's answers could be told from the other's.
        """
        if self.command_topic in participant.answer_topics:
            others = [n for n in self.controllers() if n != name]
            if others:
                raise ValueError(
                    f"{name} answers with joint commands on {self.command_topic}, as"
                    f" {others[0]} does: a joint command carries no sender, so one controller"
                    " at a time"
                )
        self.participants[name] = participant
        self.answered.setdefault(name, set())

    def reschedule(self, frame_topic: str, lockstep: bool) -> BarrierSchedule:
        """Rebuild the schedule for the registered participants and return it.

        The participants that read ``frame_topic`` (the ground-truth frames) are its frame readers;
        in real time nobody's answers are implied and no frame is sent ahead.
        """
        readers = tuple(n for n, p in self.participants.items() if frame_topic in p.inputs)
        self.schedule = BarrierSchedule(
            list(self.participants.values()),
            self.frame_steps,
            frame_readers=readers if lockstep else (),
        )
        self.implied = self.schedule.implied() if lockstep else {}
        return self.schedule

    def read_directly(self, name: str) -> bool:
        """Return whether ``name``'s answers are read (not implied by another's, or observed)."""
        return name not in self.implied or self.observe_implied

    def record_answer(self, participant: str, stamp_ns: int, current_step: int) -> bool:
        """Note ``participant``'s answer stamped ``stamp_ns``; True if it answers a step.

        One due now or at the next barrier after ``current_step``: with frames sent ahead, an
        answer may come before its step. An answer answers exactly its step, except for a
        participant allowed to trail (the recorder), whose answer says it is done up to that step.
        """
        step, rest = divmod(stamp_ns, self.step_ns)
        if rest or step > self.schedule.next_barrier(current_step):
            return False
        self.seen[participant] = max(self.seen.get(participant, -1), step)
        self.answered[participant].add(step)
        return True

    def cumulative(self, participant: str) -> bool:
        """Return whether its answer for a step answers every earlier one.

        So it is for a participant that may trail and does not command the arm.
        """
        p = self.participants[participant]
        return p.lag_steps > 0 and self.command_topic not in p.answer_topics

    def controllers(self) -> list[str]:
        """Return the participants that answer with joint commands."""
        return [n for n, p in self.participants.items() if self.command_topic in p.answer_topics]

    def open_barrier(self, step: int) -> None:
        """Open barrier ``step``: the participants due there owe their answers for it.

        Answers for earlier steps that nobody waited for (duplicates) are dropped.
        """
        for name, steps in self.answered.items():
            if any(s < step for s in steps):
                self.answered[name] = {s for s in steps if s >= step}
        for p in self.schedule.due(step):
            if p.name not in self.implied:
                self.pending.append((p.name, step, step + p.lag_steps))

    def missing(self, step: int) -> list[str]:
        """Return the participants whose answer is needed before ``step`` runs and has not come.

        Drops the answered; the participants the others wait for come first.
        """
        still = []
        missing = []
        for name, answered_for, needed_by in self.pending:
            if answered_for in self.answered.get(name, ()):
                self.answered[name].discard(answered_for)
                continue
            if self.cumulative(name) and self.seen.get(name, -1) >= answered_for:
                continue
            still.append((name, answered_for, needed_by))
            if needed_by <= step and name not in missing:
                missing.append(name)
                if self.observe_implied:
                    missing += [
                        p
                        for p, q in self.implied.items()
                        if q == name and self.seen.get(p, -1) < answered_for and p not in missing
                    ]
        self.pending = still
        return self.roots_first(missing)

    def roots_first(self, missing: list[str]) -> list[str]:
        """Return ``missing`` with the participants the others wait for first.

        One whose inputs include an output of another missing participant waits because of it (the
        controller for a stalled sensor).
        """

        def waits_on_another(name: str) -> bool:
            mine = set(self.participants[name].inputs)
            return any(
                mine & set(self.participants[other].outputs) for other in missing if other != name
            )

        return sorted(missing, key=waits_on_another)


class StartState(enum.Enum):
    """What the simulator does about starting, now."""

    WAIT = "wait"
    START = "start"
    GIVE_UP = "give up"


@dataclass(frozen=True)
class StartVerdict:
    """A :class:`StartGate`'s answer: wait, start (with what to warn about), or give up."""

    state: StartState
    missing: tuple[str, ...] = ()  # expected participants not registered yet
    note: bool = False  # WAIT: time to say again who has not registered
    warnings: tuple[str, ...] = ()  # START: what is missing but not waited for any more


class StartGate:
    """When the simulation may start (real time and lockstep alike: the schedule needs periods).

    Once every ``expected`` participant has registered; with ``wait_for_start``, also once the
    start signal (``/sim/start``) came, and once ``min_subscribers`` read the joint states. After
    ``start_timeout`` s (wall, from ``created``) a missing participant gives up the run, a missing
    signal or subscriber does not. Says who is missing every ``note_every`` s.
    """

    def __init__(
        self,
        expected: list[str],
        start_timeout: float,
        created: float,
        wait_for_start: bool = False,
        min_subscribers: int = 0,
        note_every: float = 5.0,
    ) -> None:
        self.expected = list(expected)
        self.start_timeout, self.created = start_timeout, created
        self.wait_for_start, self.min_subscribers = wait_for_start, min_subscribers
        self.note_every = note_every
        self.registered: set[str] = set()
        self.signal = False  # the start signal came
        self._last_note = created

    def verdict(self, now: float, subscribers: int) -> StartVerdict:
        """Return what to do at ``now`` (s, the clock of ``created``) with ``subscribers``."""
        waited = now - self.created
        missing = tuple(n for n in self.expected if n not in self.registered)
        if missing:
            if waited > self.start_timeout:
                return StartVerdict(StartState.GIVE_UP, missing)
            note = now - self._last_note > self.note_every
            if note:
                self._last_note = now
            return StartVerdict(StartState.WAIT, missing, note=note)
        no_signal = self.wait_for_start and not self.signal
        few = subscribers < self.min_subscribers
        if (few or no_signal) and waited < self.start_timeout:
            return StartVerdict(StartState.WAIT)
        warnings = []
        if no_signal:
            warnings.append("no /sim/start within start_timeout: starting anyway")
        if few:
            warnings.append(
                f"starting with {subscribers} of {self.min_subscribers} expected subscribers"
            )
        return StartVerdict(StartState.START, warnings=tuple(warnings))


@dataclass
class AnswerWait:
    """How long the simulator has waited at a step, and for whom (wall s, any monotonic clock).

    A wait that lasts ``report_every`` s is reported, and again every ``report_every`` s;
    :attr:`waited` sums every wait of the run.
    """

    report_every: float
    since: float | None = None  # when the current wait began; None: not waiting
    waiting_for: list[str] = field(default_factory=list)
    waited: float = 0.0
    _last_report: float = 0.0

    def still_missing(self, missing: list[str], now: float) -> bool:
        """Note that ``missing`` have not answered at ``now``; return whether to report it."""
        if self.since is None:
            self.since = self._last_report = now
        self.waiting_for = list(missing)
        if now - self._last_report >= self.report_every:
            self._last_report = now
            return True
        return False

    def answered(self, now: float) -> float | None:
        """End the wait at ``now``; return its length if it was long enough to be reported."""
        since, self.since, self.waiting_for = self.since, None, []
        if since is None:
            return None
        self.waited += now - since
        return now - since if now - since > self.report_every else None

    def elapsed(self, now: float) -> float:
        """Return how long the current wait has lasted at ``now`` (0 when not waiting)."""
        return 0.0 if self.since is None else now - self.since
