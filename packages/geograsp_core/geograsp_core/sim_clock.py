"""Simulated time as the simulator owns it: an integer physics step, stamps in integer nanoseconds.

Every node and the in-process trial convert between steps, nanoseconds and seconds with these
functions only, so that a time computed in one process is bit-for-bit the time computed in another:

- step k of a simulation with physics period ``dt_ns`` is at ``k * dt_ns`` ns;
- seconds are ``ns / 1e9`` (one correctly rounded division), never accumulated sums of a period.

:class:`StepNoise` draws the random numbers of one node for one step from (seed, stream, step)
alone, so a run's noise never depends on how many callbacks ran or in which order messages arrived.
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass

import numpy as np

from .errors import GeograspError

NS_PER_S = 1_000_000_000


def seconds(ns: int) -> float:
    """Seconds of an integer nanosecond time (the one conversion every node uses)."""
    return ns / 1e9


def stamp_ns(sec: int, nanosec: int) -> int:
    """Integer nanoseconds of a builtin_interfaces/Time (sec, nanosec)."""
    return int(sec) * NS_PER_S + int(nanosec)


def split_ns(ns: int) -> tuple[int, int]:
    """(sec, nanosec) of a non-negative integer nanosecond time."""
    sec, nanosec = divmod(int(ns), NS_PER_S)
    return sec, nanosec


class StepClockError(GeograspError):
    """A rate or period that does not fit the physics step."""


@dataclass(frozen=True)
class StepClock:
    """The simulator's clock: physics step k is at ``k * dt_ns`` nanoseconds of simulated time."""

    dt_ns: int

    def __post_init__(self) -> None:
        if not isinstance(self.dt_ns, int) or self.dt_ns <= 0:
            raise StepClockError(
                f"the physics step must be a positive whole number of ns, got {self.dt_ns!r}"
            )

    @classmethod
    def from_rate(cls, physics_rate: float) -> "StepClock":
        """Return the clock of a physics rate (Hz) whose period is a whole number of ns."""
        if not (physics_rate > 0):
            raise StepClockError(f"physics rate must be positive, got {physics_rate}")
        dt_ns = round(NS_PER_S / physics_rate)
        if abs(dt_ns * physics_rate - NS_PER_S) > 1e-6 * NS_PER_S:
            raise StepClockError(f"physics rate {physics_rate} Hz has no whole-nanosecond period")
        return cls(dt_ns)

    @property
    def dt(self) -> float:
        """Physics period in s."""
        return seconds(self.dt_ns)

    def ns(self, step: int) -> int:
        return step * self.dt_ns

    def time(self, step: int) -> float:
        """Return simulated time of ``step`` in s."""
        return seconds(step * self.dt_ns)

    def step_at(self, ns: int) -> int:
        """Return the step whose time is ``ns``; StepClockError if ``ns`` falls between steps."""
        step, rest = divmod(int(ns), self.dt_ns)
        if rest:
            raise StepClockError(f"{ns} ns is not on a physics step (period {self.dt_ns} ns)")
        return step

    def steps_in(self, period_s: float, what: str) -> int:
        """Return a period in s as a whole, positive number of steps.

        StepClockError naming ``what`` otherwise.
        """
        steps = round(period_s * NS_PER_S / self.dt_ns)
        if steps < 1 or abs(steps * self.dt_ns - period_s * NS_PER_S) > 1e-3 * self.dt_ns:
            raise StepClockError(
                f"{what}: {period_s * 1e3:g} ms is not a whole number of {self.dt_ns / 1e6:g} ms "
                "physics steps"
            )
        return steps

    def delay_steps(self, delay_s: float, what: str) -> int:
        """Return a delay in s (>= 0) as a whole number of steps (0 allowed), or StepClockError."""
        if delay_s == 0:
            return 0
        return self.steps_in(delay_s, what)


class StepNoise:
    """Random numbers of one stream (a node) keyed by (seed, stream, step).

    Philox is a counter-based generator: the generator for step k starts at the counter (0, k, 0,
    0) under a key derived from (seed, stream), so step k's draws are the same whichever steps were
    drawn before and however often. About 6 us per step to reposition.
    """

    def __init__(self, seed: int, stream: str) -> None:
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
        self.seed, self.stream = int(seed), stream
        self._key = np.random.SeedSequence(
            [self.seed, zlib.crc32(stream.encode())]
        ).generate_state(2, np.uint64)
        self._bits = np.random.Philox(key=self._key)
        self._generator = np.random.Generator(self._bits)

    def at(self, step: int) -> np.random.Generator:
        """Return the generator positioned at the start of ``step``'s numbers.

        The same object each call.
        """
        self._bits.state = {
            "bit_generator": "Philox",
            "state": {"counter": np.array([0, step, 0, 0], dtype=np.uint64), "key": self._key},
            "buffer": np.zeros(4, dtype=np.uint64),
            "buffer_pos": 4,
            "has_uint32": 0,
            "uinteger": 0,
        }
        return self._generator


class SimPace:
    """Simulated time against the wall clock: the achieved real-time factor and a cap on it.

    ``cap``: the most simulated s per wall s (0: no cap). Times are s: ``wall`` of any monotonic
    clock, ``sim`` simulated.
    """

    RATE_WINDOW = 0.05  # s of wall time, at least, over which the achieved factor is measured

    def __init__(self, cap: float, wall: float, sim: float = 0.0) -> None:
        self.cap = cap
        self.achieved = 0.0  # simulated s per wall s over the last window
        self.restart(wall, sim)

    def restart(self, wall: float, sim: float = 0.0) -> None:
        """Measure and cap from (``wall``, ``sim``) on."""
        self._window = self._anchor = (wall, sim)

    def measure(self, wall: float, sim: float) -> float:
        """Return the achieved factor, updated when a window has passed since the last update."""
        wall0, sim0 = self._window
        if wall - wall0 > self.RATE_WINDOW:
            self.achieved = (sim - sim0) / (wall - wall0)
            self._window = (wall, sim)
        return self.achieved

    def ahead(self, wall: float, sim: float) -> float:
        """Return how many wall s the simulation is ahead of its cap (0 when not, or no cap)."""
        if not self.cap:
            return 0.0
        wall0, sim0 = self._anchor
        return max(0.0, (sim - sim0) / self.cap - (wall - wall0))
