"""The simulator's stepping without ROS.

The cell on the integer step clock, its commands and watchdog.

The node (:mod:`sarcos_sim.sim_node`) and the in-process trial (:mod:`geograsp_evaluation.trial`)
both step a :class:`SimCore`, so that a command applied at a given step has the same effect in
both.

- **Commands** are queued with the step at which they apply (``apply_step``): a controller's
  command computed for step k applies at k + ``actuation_delay_steps`` (the command's modelled
  actuation delay). At each step every queued command due is checked by the
  :class:`~sarcos_sim.command_guard.CommandGuard` against the state *at that step* and, if valid,
  becomes the servo's setpoint; a refused command is counted with its reason and never applied. So
  the outcome does not depend on when a command arrived, only on the step it names.
- **Watchdog:** no valid joint command for ``watchdog_timeout`` s of simulated time: the arm holds
  where it is (the setpoint is replaced by the current state at rest) until the next valid command.
- **The state** the simulated sensors read at a step is a :class:`StepState` (arm joint positions
  and the object's pose), exact, before the step's physics.

Times are integer ns (:class:`~geograsp_core.sim_clock.StepClock`); units SI.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from geograsp_core.sim_clock import StepClock

from .cell import ArmState, ObjectTruth, SarcosCell
from .command_guard import CommandGuard, CommandRejected, JointSetpoint

PHYSICS_RATE = 1000.0  # Hz: the default rate of the physics and the joint servo


@dataclass(frozen=True)
class StepState:
    """The simulated state at one physics step, as the sensor models read it.

    ``/sim/ground_truth``.
    """

    step: int
    q: np.ndarray  # (7,) arm joint positions, rad
    object_position: np.ndarray  # (3,) m, base frame
    object_orientation: np.ndarray  # (4,) unit quaternion x, y, z, w


@dataclass(frozen=True)
class JointCommand:
    """One joint command as it came in (not yet checked).

    Names and per-joint lists as in the message. The names are the arm's joints and optionally the
    finger joints (their positions the finger targets, their efforts the grip force limit).
    """

    names: tuple[str, ...]
    positions: tuple[float, ...]
    velocities: tuple[float, ...]
    accelerations: tuple[float, ...]
    efforts: tuple[float, ...] = ()


@dataclass(frozen=True)
class HandCommand:
    close: bool
    max_force: float  # N; 0: the hand's default


@dataclass
class CommandCounters:
    accepted: int = 0
    rejected: int = 0
    last_rejection: str = ""
    rejections: list[str] = field(
        default_factory=list
    )  # reasons not yet taken by the node (for its log)


class SimCore:
    """One simulated cell stepped on an integer clock, with queued commands and watchdog."""

    def __init__(
        self,
        cell: SarcosCell,
        clock: StepClock,
        guard: CommandGuard,
        watchdog_timeout: float,
        finger_rating: float,
    ) -> None:
        if cell.steps != 0:
            raise ValueError("SimCore needs a cell that has not been stepped yet")
        if round(cell.dt * 1e9) != clock.dt_ns:
            raise ValueError(
                f"the cell's physics period {cell.dt} s differs from the clock's {clock.dt} s"
            )
        self.cell = cell
        self.clock = clock
        self.guard = guard
        self.watchdog_ns = round(watchdog_timeout * 1e9)
        self.finger_rating = finger_rating
        self.counters = CommandCounters()
        self.watchdog_holding = False
        self.watchdog_events = 0
        self._last_valid_ns = 0
        self._queue: list[tuple[int, int, JointCommand | HandCommand]] = (
            []
        )  # (apply step, order, command)
        self._order = 0

    # ------------------------------------------------------------------ state
    @property
    def step(self) -> int:
        """Physics steps done: the current state is that of this step."""
        return self.cell.steps

    @property
    def ns(self) -> int:
        return self.clock.ns(self.cell.steps)

    @property
    def time(self) -> float:
        return self.cell.time

    def state(self) -> StepState:
        arm = self.cell.arm_state()
        truth = self.cell.object_truth()
        return StepState(self.step, arm.position.copy(), truth.position, truth.orientation)

    def arm_state(self) -> ArmState:
        return self.cell.arm_state()

    def object_truth(self) -> ObjectTruth:
        return self.cell.object_truth()

    # ------------------------------------------------------------------ commands
    def queue(self, command: JointCommand | HandCommand, apply_step: int) -> None:
        """Apply ``command`` before the physics of ``apply_step``.

        Now, if that step is already past.
        """
        self._queue.append((max(int(apply_step), self.step), self._order, command))
        self._order += 1

    def reject(self, reason: str) -> None:
        """Count a command refused before it was queued (e.g. a trajectory with several points)."""
        c = self.counters
        c.rejected += 1
        c.last_rejection = reason
        c.rejections.append(reason)

    def take_rejections(self) -> list[str]:
        reasons, self.counters.rejections = self.counters.rejections, []
        return reasons

    def _apply_due(self) -> bool:
        """Apply the queued commands due at this step, in queue order.

        True if a joint command was accepted.
        """
        if not self._queue:
            return False
        due = [item for item in self._queue if item[0] <= self.step]
        if not due:
            return False
        self._queue = [item for item in self._queue if item[0] > self.step]
        due.sort(key=lambda item: (item[0], item[1]))
        accepted = False
        for _, _, command in due:
            if isinstance(command, HandCommand):
                try:
                    force = CommandGuard.check_hand_force(command.max_force, self.finger_rating)
                except CommandRejected as exc:
                    self.reject(str(exc))
                    continue
                self.cell.set_hand(command.close, force)
                continue
            if self.cell.estop_engaged:
                continue  # counted by the node: ignored while the e-stop holds
            try:
                names = list(command.names)
                setpoint = self.guard.check(
                    names,
                    command.positions,
                    command.velocities,
                    command.accelerations,
                    self.cell.arm_state().position,
                )
                fingers, force = self.guard.fingers(names, command.positions, command.efforts)
            except CommandRejected as exc:
                self.reject(str(exc))
                continue
            self.counters.accepted += 1
            self.cell.set_setpoint(setpoint)
            if fingers is not None:
                self.cell.set_fingers(fingers, force)
            accepted = True
        return accepted

    # ------------------------------------------------------------------ stepping
    def advance(self) -> None:
        """One physics step: due commands, the watchdog, then servo and integration."""
        if self._apply_due():
            self._last_valid_ns = self.ns
            self.watchdog_holding = False
        if not self.watchdog_holding and self.ns - self._last_valid_ns > self.watchdog_ns:
            self.watchdog_holding = True
            self.watchdog_events += 1
            self.cell.hold_current()
        self.cell.step()

    def set_setpoint(self, setpoint: JointSetpoint) -> None:
        """Set a setpoint that needs no check (the simulator's own: e-stop reset, tests)."""
        self.cell.set_setpoint(setpoint)
