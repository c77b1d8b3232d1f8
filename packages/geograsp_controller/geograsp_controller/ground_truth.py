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
from .node_runtime import PolledInputs
from .qos import LATEST
from .stamps import to_seconds


class GroundTruthInputs:
    def __init__(self, inputs: PolledInputs, arm: ArmModel) -> None:
        self._inputs = inputs
        self._arm = arm
        inputs.add(ObjectState, "/sim/object_truth", LATEST)
        inputs.add(JointState, "/joint_states", LATEST)
        self.truth: ObjectState | None = None
        self.truth_time = -math.inf
        self.sim_time = -math.inf
        self.q: np.ndarray | None = None

    def update(self) -> None:
        for msg in self._inputs.drain("/joint_states"):
            names = list(msg.name)
            try:
                q = np.array([msg.position[names.index(n)] for n in self._arm.joint_names])
            except (ValueError, IndexError):
                continue
            if np.all(np.isfinite(q)):
                self.q = q
                self.sim_time = max(self.sim_time, to_seconds(msg.header.stamp))
        for msg in self._inputs.drain("/sim/object_truth"):
            self.truth = msg
            self.truth_time = to_seconds(msg.header.stamp)
            self.sim_time = max(self.sim_time, self.truth_time)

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
