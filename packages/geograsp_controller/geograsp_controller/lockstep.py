"""The lockstep schedule of the simulation: who must answer at which physics step, without ROS.

The simulator owns time. It advances past a step only when every participant due at that step has
answered for it (PX4 SITL's lockstep, CARLA's synchronous mode, Webots' synchronization):

- a **periodic** participant (the controller, ``period_steps`` > 0) is due at every multiple of its
  period; its answer for step k is a message stamped with step k's time (the controller's joint
  command);
- a **follower** (``period_steps`` == 0: the sensor models, the recorder) is due at every *barrier step*,
  where the simulator publishes a ground-truth frame: the union of the periodic participants' due steps
  (or every ``default_period_steps`` when there are none);
- an answer may trail by ``lag_steps``: the answer for step k is needed before the simulator executes
  step k + lag_steps (the recorder's backpressure window, the command's actuation delay).

The in-process trial follows the same :class:`BarrierSchedule`, so a trial and a run through the graph
step, sample and command at the same steps.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field


@dataclass(frozen=True)
class Participant:
    """One node in the lockstep (as it registers on ``/lockstep/participants``)."""

    name: str
    answer_topics: tuple[str, ...]
    period_steps: int = 0            # 0: a follower, due at every barrier step
    lag_steps: int = 0               # its answer for step k is needed before step k + lag_steps runs
    inputs: tuple[str, ...] = field(default=())
    outputs: tuple[str, ...] = field(default=())

    def __post_init__(self) -> None:
        if self.period_steps < 0 or self.lag_steps < 0:
            raise ValueError(f"participant {self.name}: period and lag must be >= 0 steps")


class BarrierSchedule:
    """Barrier steps and the participants due at each (steps are physics steps from 0)."""

    def __init__(self, participants: list[Participant] | tuple[Participant, ...], default_period_steps: int) -> None:
        if default_period_steps < 1:
            raise ValueError("the default barrier period must be at least one step")
        self.participants = tuple(participants)
        periods = sorted({p.period_steps for p in self.participants if p.period_steps > 0})
        self.periods = tuple(periods) or (default_period_steps,)
        self.base_period = math.gcd(*self.periods)

    def is_barrier(self, step: int) -> bool:
        return any(step % period == 0 for period in self.periods)

    def next_barrier(self, step: int) -> int:
        """The first barrier step strictly after ``step``."""
        return min((step // period + 1) * period for period in self.periods)

    def due(self, step: int) -> list[Participant]:
        """The participants that answer for ``step`` (a barrier step)."""
        if not self.is_barrier(step):
            return []
        return [p for p in self.participants if p.period_steps == 0 or step % p.period_steps == 0]
