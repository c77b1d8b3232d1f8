"""The approach the task schedules: how fast the grasp surface closes on the object, each cycle.

A scenario's ``approach`` moves the grasp surface along its normal onto the object once a grasp
starts (docs/controller.md). Each control cycle the task steers the surface's rate delta' towards

    delta'* = max(0, n . x_b' - d) + (v_c if the object is within the hand's reach else 0)

- ``n . x_b'``: the object's own rate along the surface normal (away from the surface when
  positive). Following it when it recedes keeps the surface closing on the object (at v_c - d):
  an object that rises as fast as the surface would otherwise never be met, or be met only once
  it has left the arm's reach. ``d`` (``RECEDING_DEADBAND`` of geograsp_core.surfaces, 0.03 m/s)
  keeps the noise in the estimate of an object moving in the surface's plane out of the rate.
- ``v_c``: the closing speed (the approach's speed times the start checks' slowdown). While the
  object's grasp pose is beyond the reach, the surface holds its distance instead: a contact
  there would find the hand waiting at the edge of its workspace, short of the object.

The rate moves towards its target at ``ramp`` (m/s^2) and then holds it: delta' is continuous and
delta'' bounded, so the map's desired hand velocity stays continuous. The map itself is unchanged
and memoryless in the object's state, with the surface's state (delta, delta', delta'') as its
second input: every term has s^2 or higher, so position, velocity and acceleration still match at
s = 0 whatever the schedule did on the way. Pure: no rclpy. Units: m, s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from geograsp_core.surfaces import SurfaceState, receding_rate

SURFACE_RAMP = 1.0  # m/s^2: how fast the surface's rate follows its target


@dataclass
class ApproachSchedule:
    """The grasp surface's state from a grasp's start on, steered each cycle (module docstring).

    ``closing_speed`` v_c (m/s); the surface was in state ``start`` at time ``start_time`` (s).
    """

    closing_speed: float
    start_time: float
    start: SurfaceState
    ramp: float = SURFACE_RAMP

    def __post_init__(self) -> None:
        if not (math.isfinite(self.closing_speed) and self.closing_speed > 0.0):
            raise ValueError(f"closing speed must be positive, got {self.closing_speed!r}")
        if not (math.isfinite(self.ramp) and self.ramp > 0.0):
            raise ValueError(f"ramp must be positive, got {self.ramp!r}")
        self._time = float(self.start_time)
        self._state = SurfaceState(self.start.displacement, self.start.rate, 0.0)
        self._target = self.start.rate
        self.held = False  # the last steer found the object beyond the reach

    @property
    def target_rate(self) -> float:
        """The rate (m/s) the surface is heading for."""
        return self._target

    def state(self, now: float) -> SurfaceState:
        """Return the surface's state at ``now`` (s, not before the last steer)."""
        tau = max(0.0, now - self._time)
        d0, r0 = self._state.displacement, self._state.rate
        gap = self._target - r0
        if gap == 0.0:
            return SurfaceState(d0 + r0 * tau, r0, 0.0)
        a = math.copysign(self.ramp, gap)
        t_ramp = abs(gap) / self.ramp
        if tau < t_ramp:
            return SurfaceState(d0 + r0 * tau + 0.5 * a * tau * tau, r0 + a * tau, a)
        ramped = d0 + r0 * t_ramp + 0.5 * a * t_ramp * t_ramp
        return SurfaceState(ramped + self._target * (tau - t_ramp), self._target, 0.0)

    def steer(self, now: float, object_rate: float, within_reach: bool) -> None:
        """From ``now`` on, head for max(0, ``object_rate``) plus v_c if ``within_reach``.

        ``object_rate``: the object's rate along the surface normal (m/s, n . x_b'), positive
        away from the surface; ``within_reach``: whether the hand can be where the object is.
        """
        self._state = self.state(now)
        self._time = now
        self.held = not within_reach
        closing = self.closing_speed if within_reach else 0.0
        self._target = receding_rate(object_rate) + closing
