"""Which control cycle runs next, from the inputs that came: the controller's schedule, no ROS.

The node hands every valid joint state and every sensor frame to :class:`CycleInputs` as it drains
them; :meth:`CycleInputs.due` says which step's cycle may run now:

- **lockstep**: the cycle of the next due step, once its joint state and the frame of that step
  from every upstream sensor node are here (never on arrival order or a clock);
- **real time**: the newest joint state at or after the due step, once the upstream frames of that
  step came or ``late_input_timeout`` s (wall) passed since the joint state arrived (then late);
- **no simulator**: like real time, with no upstream to wait for.

Stamps are ns of the robot's clock (the simulator's steps); arrival times are ``time.monotonic``
s; reception times are the middleware's ``received_timestamp`` ns.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any


@dataclass(frozen=True)
class Frame:
    """One sensor message as drained: its stamp, the message, the middleware's info dict."""

    stamp_ns: int
    message: Any
    info: dict


@dataclass
class CycleInputs:
    """The joint states and sensor frames not yet used by a cycle, and the next cycle's step.

    ``frame_keys``: the sensor input keys (the object's pose topic, the IR fixes); ``period_ns``:
    the control period. :attr:`upstream` maps the keys whose frames a lockstep cycle waits for to
    the participant that publishes them (set from the simulator's set-up).
    """

    frame_keys: tuple[str, ...]
    period_ns: int
    joint_states_key: str = "joint_states"
    joint_states: dict[int, Any] = field(default_factory=dict)  # stamp ns -> newest valid state
    upstream: dict[str, str] = field(default_factory=dict)  # input key -> its participant
    next_due_ns: int | None = None
    last_input: str | None = None  # the input that completed the previous cycle
    frames: dict[str, list[Frame]] = field(init=False)
    _arrival: dict[int, float] = field(default_factory=dict)  # stamp ns -> monotonic s
    _received: dict[int, int] = field(default_factory=dict)  # stamp ns -> reception ns

    def __post_init__(self) -> None:
        self.frames = {key: [] for key in self.frame_keys}

    # ------------------------------------------------------------------ taking inputs
    def add_joint_state(self, stamp_ns: int, message, arrival: float, received_ns: int) -> None:
        """Keep a valid joint state of step ``stamp_ns`` (a repeat of a step replaces it)."""
        if stamp_ns not in self.joint_states:
            self._arrival[stamp_ns] = arrival
            self._received[stamp_ns] = received_ns
        self.joint_states[stamp_ns] = message

    def add_frame(self, key: str, stamp_ns: int, message, info: dict) -> None:
        """Keep a sensor frame of input ``key``."""
        self.frames[key].append(Frame(stamp_ns, message, info))

    def forget_joint_states_before(self, stamp_ns: int) -> None:
        """Drop the joint states of steps before ``stamp_ns``."""
        for old in [s for s in self.joint_states if s < stamp_ns]:
            del self.joint_states[old]
            self._arrival.pop(old, None)
            self._received.pop(old, None)

    # ------------------------------------------------------------------ the schedule
    def _has_frame(self, key: str, stamp_ns: int) -> bool:
        return any(frame.stamp_ns == stamp_ns for frame in self.frames[key])

    def due(
        self, lockstep: bool, on_steps: bool, now: float, late_input_timeout: float
    ) -> tuple[int, bool] | None:
        """(stamp ns, late) of the cycle to run now, or None to wait.

        ``on_steps``: a simulator's set-up is known, so the first cycle starts on one of this
        node's steps (a node that joins a running simulation starts where it is); ``now``: the
        monotonic clock, s. ``late``: real time only, the upstream frames of that step did not
        come within ``late_input_timeout`` s.
        """
        if not self.joint_states:
            return None
        stamps = sorted(self.joint_states)
        if self.next_due_ns is None:
            candidates = [s for s in stamps if s % self.period_ns == 0] if on_steps else stamps
            if not candidates:
                self.forget_joint_states_before(stamps[-1])
                return None
            self.next_due_ns = candidates[-1]
        if lockstep:
            due = self.next_due_ns
            if due not in self.joint_states or self.missing_frames(due):
                return None
            return due, False
        ready = [s for s in stamps if s >= self.next_due_ns]
        if not ready:
            return None
        due = ready[-1]
        missing = [
            key
            for key in self.upstream
            if not any(frame.stamp_ns >= due for frame in self.frames[key])
        ]
        if missing and now - self._arrival.get(due, 0.0) < late_input_timeout:
            return None
        return due, bool(missing)

    def missing_frames(self, due: int) -> list[str]:
        """Return the upstream keys without their frame of step ``due``."""
        return [key for key in self.upstream if not self._has_frame(key, due)]

    def missing_inputs(self, due: int) -> list[str]:
        """Lockstep: the input keys (joint states first) without their message of step ``due``."""
        missing = [] if due in self.joint_states else [self.joint_states_key]
        return missing + self.missing_frames(due)

    def wake_keys(self, lockstep: bool) -> tuple[str, ...] | None:
        """Return the input topics a lockstep cycle waits for.

        Chosen so that a cycle wakes about once however its inputs interleave: the input that came
        last to the previous cycle when it is still missing, else every missing one. None (every
        topic) in real time or before the first cycle.
        """
        if not lockstep or self.next_due_ns is None:
            return None
        missing = self.missing_inputs(self.next_due_ns)
        if not missing:
            return None
        return (self.last_input,) if self.last_input in missing else tuple(missing)

    def newest_input(self, due: int) -> str | None:
        """Return the input of step ``due`` that arrived last (by the middleware's reception)."""
        arrivals = {self.joint_states_key: self._received.get(due, 0)}
        for key in self.upstream:
            arrivals[key] = max(
                (
                    frame.info.get("received_timestamp") or 0
                    for frame in self.frames[key]
                    if frame.stamp_ns == due
                ),
                default=0,
            )
        return max(arrivals, key=arrivals.get) if arrivals else None

    # ------------------------------------------------------------------ a cycle's inputs
    def take(self, due_ns: int, lockstep: bool) -> tuple[Any, dict[str, list[Frame]]]:
        """Return the joint state of step ``due_ns`` and the frames its cycle reads; forget them.

        The frames: in lockstep those stamped at or before ``due_ns`` (a later step's stay for its
        own cycle), in real time every one that came. Sets the next due step one period on.
        """
        joint_state = self.joint_states[due_ns]
        self.last_input = self.newest_input(due_ns)
        self.forget_joint_states_before(due_ns + 1)
        taken = {}
        for key, frames in self.frames.items():
            taken[key] = [f for f in frames if f.stamp_ns <= due_ns or not lockstep]
            self.frames[key] = [f for f in frames if not (f.stamp_ns <= due_ns or not lockstep)]
        self.next_due_ns = due_ns + self.period_ns
        return joint_state, taken


@dataclass
class TrackerWatch:
    """The middleware's watchdogs on the tracker's stream, as the task sees them (real time only).

    Liveliness tells a dead bridge within one ``lease`` (s); missed deadlines are counted. The
    task's own freshness timer (``lost_timeout``) backs them up. In lockstep a dead bridge stops
    the simulation instead, so :meth:`lost` says nothing there.
    """

    lease: float  # s, the liveliness lease of the tracker's publisher
    deadline: float  # s, the stream's deadline
    alive: bool = False  # a live publisher of the tracker's stream is known
    ever_alive: bool = False
    deadline_misses: int = 0

    def liveliness(self, alive_count: int) -> bool | None:
        """Note the count of live publishers; return the new liveliness, or None if unchanged."""
        alive = alive_count > 0
        if alive == self.alive:
            return None
        self.alive = alive
        self.ever_alive |= alive
        return alive

    def lost(self, lockstep: bool, since_measurement: float) -> str | None:
        """Why the task must treat the tracker as gone, or None.

        Before its first liveliness the task's own freshness timer decides (nothing is tracked
        yet); a lost liveliness counts once the newest sample is also older than the deadline
        (``since_measurement`` s: samples still arriving prove the bridge alive).
        """
        if lockstep or not (self.ever_alive and not self.alive):
            return None
        if since_measurement > self.deadline:
            return f"OPTOTRAK bridge lost (liveliness lease {self.lease * 1e3:.0f} ms expired)"
        return None
