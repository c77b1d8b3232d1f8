"""What the simulated sensors read from the simulator: the newest arm configuration and object state.

Both sensor nodes (OPTOTRAK bridge, IR proximity) sample on the simulated clock. :class:`GroundTruthInputs`
drains ``/joint_states`` and ``/sim/object_truth`` (depth-1 queues: only the newest matters), keeps the
newest simulated time seen on either, and carries the object state forward to any sample time with its
velocity and acceleration. :class:`SampleClock` yields the sample times that have come due.
"""
from __future__ import annotations

import math

import numpy as np
from grasp_msgs.msg import ObjectState
from sensor_msgs.msg import JointState

from .arm_model import ArmModel
from .input_validation import InputValidator
from .node_runtime import PolledInputs
from .qos import LATEST
from .stamps import to_seconds


class GroundTruthInputs:
    REANCHOR = 20          # consecutive clock jumps after which the clock follows (simulator restarted)

    def __init__(self, inputs: PolledInputs, arm: ArmModel) -> None:
        self._inputs = inputs
        self._arm = arm
        inputs.add(ObjectState, "/sim/object_truth", LATEST)
        inputs.add(JointState, "/joint_states", LATEST)
        self.truth: ObjectState | None = None
        self.truth_time = -math.inf
        self.sim_time = -math.inf
        self.q: np.ndarray | None = None
        self.validator = InputValidator()
        self._jumps = 0

    def update(self) -> None:
        """Read the newest joint state and object truth; malformed ones (checked by
        :class:`~geograsp_controller.input_validation.InputValidator`, counted in ``self.validator``) are skipped."""
        v = self.validator
        for msg in self._inputs.drain("/joint_states"):
            checked = v.joint_state(msg.name, msg.position, msg.velocity, self._arm.joint_names)
            stamp = to_seconds(msg.header.stamp)
            if isinstance(checked, str) or not self._clock_ok(stamp, "joint_state"):
                continue
            self.q = checked[0]
            self.sim_time = max(self.sim_time, stamp)
        for msg in self._inputs.drain("/sim/object_truth"):
            p, vel, a, o = msg.position, msg.velocity, msg.acceleration, msg.orientation
            stamp = to_seconds(msg.header.stamp)
            if v.object_state((p.x, p.y, p.z), (vel.x, vel.y, vel.z), (a.x, a.y, a.z), (o.x, o.y, o.z, o.w)) \
                    is not None or not self._clock_ok(stamp, "object_truth"):
                continue
            self.truth = msg
            self.truth_time = stamp
            self.sim_time = max(self.sim_time, self.truth_time)

    def _clock_ok(self, stamp: float, what: str) -> bool:
        """The stamp fits the simulated clock; after ``REANCHOR`` consistent jumps in a row (a restarted
        simulator starts again from 0) the clock follows them."""
        if self.validator.clock_stamp(stamp, self.sim_time, what) is None:
            self._jumps = 0
            return True
        if math.isfinite(stamp):
            self._jumps += 1
            if self._jumps >= self.REANCHOR:
                self._jumps = 0
                self.sim_time = stamp
                self.truth_time = stamp if self.truth is not None else self.truth_time
                return True
        return False

    @property
    def ready(self) -> bool:
        return self.truth is not None

    def object_at(self, t: float) -> tuple[np.ndarray, tuple[float, float, float, float]]:
        """Object centre (m) at simulated time t, carried forward from the newest truth, and its orientation."""
        msg = self.truth
        dt = t - self.truth_time
        p, v, a = msg.position, msg.velocity, msg.acceleration
        centre = np.array([p.x + v.x * dt + 0.5 * a.x * dt * dt,
                           p.y + v.y * dt + 0.5 * a.y * dt * dt,
                           p.z + v.z * dt + 0.5 * a.z * dt * dt])
        o = msg.orientation
        return centre, (o.x, o.y, o.z, o.w)


class SampleClock:
    """Sample times k * period (simulated s) that are due by ``now``, each returned once."""

    def __init__(self, period: float) -> None:
        self.period = period
        self._next: float | None = None

    def due(self, now: float) -> list[float]:
        if not math.isfinite(now):
            return []
        if self._next is None:
            self._next = math.ceil(now / self.period) * self.period
        times = []
        while self._next <= now + 1e-9:
            times.append(self._next)
            self._next += self.period
        return times
