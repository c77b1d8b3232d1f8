"""What the simulated sensors read from the simulator: its set-up and its exact state at every step.

Both sensor nodes (OPTOTRAK bridge, IR proximity) follow the simulator's steps. :class:`GroundTruthReader`
takes ``/sim/lockstep`` (latched: the physics step and the run's seed, one source for every node) and the
``/sim/ground_truth`` frames (one per lockstep barrier), checks every sample
(:meth:`~geograsp_controller.input_validation.InputValidator.ground_truth`: finite joint positions and pose,
a unit quaternion; steps that advance, each stamped with its step's time) and hands out whole frames in order. A frame's samples that fail
the checks are dropped and counted; the frame itself is still handed out, so the node still answers
for its step. Frames wait until the set-up is known. A node that joins a running simulation (a restart)
starts at the newest frame, and a simulation that starts again from step 0 is reported as ``restarted``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from grasp_msgs.msg import GroundTruthFrame, LockstepConfig

from . import topics
from .input_validation import InputValidator
from .node_runtime import PolledInputs
from .qos import LATCHED, STREAM
from .sim_clock import StepClock
from .stamps import to_ns


@dataclass(frozen=True)
class TruthSample:
    step: int
    q: np.ndarray                # (n_joints,) rad
    position: np.ndarray         # (3,) m
    orientation: tuple[float, float, float, float]   # x, y, z, w


@dataclass(frozen=True)
class TruthFrame:
    stamp_ns: int                # the barrier step's time: the frame to answer for
    samples: list[TruthSample]
    restarted: bool              # the simulation started again (its steps went back)


class GroundTruthReader:
    def __init__(self, inputs: PolledInputs, n_joints: int) -> None:
        self._inputs = inputs
        self._n = n_joints
        inputs.add(LockstepConfig, topics.LOCKSTEP, LATCHED)
        inputs.add(GroundTruthFrame, topics.GROUND_TRUTH, STREAM)
        self.config: LockstepConfig | None = None
        self.clock: StepClock | None = None
        self.validator = InputValidator()
        self._last_step = -1
        self._pending: list[GroundTruthFrame] = []
        self._joined = False

    @property
    def seed(self) -> int | None:
        return None if self.config is None else int(self.config.seed)

    def frames(self) -> list[TruthFrame]:
        """The frames that came in since the last call (oldest first), checked; [] until the set-up is known."""
        for config in self._inputs.drain(topics.LOCKSTEP):
            if config.step_period_ns > 0:
                self.config = config
                self.clock = StepClock(int(config.step_period_ns))
        self._pending.extend(self._inputs.drain(topics.GROUND_TRUTH))
        if self.clock is None or not self._pending:
            return []
        pending, self._pending = self._pending, []
        if not self._joined:
            pending = pending[-1:]          # joining: the graph is at its newest frame
            self._joined = True
        out = []
        for msg in pending:
            restarted = False
            samples = []
            for s in msg.samples:
                p, o = s.object_pose.position, s.object_pose.orientation
                position, orientation = (p.x, p.y, p.z), (o.x, o.y, o.z, o.w)
                if self.validator.ground_truth(s.step, s.joint_position, position, orientation, self._n) is not None:
                    continue
                step = int(s.step)
                if to_ns(s.stamp) != self.clock.ns(step):
                    self.validator.count("ground_truth: stamp is not its step's time")
                    continue
                if step <= self._last_step:
                    if step == 0 and self._last_step > 0:
                        restarted = True            # a new simulation: start over
                    else:
                        self.validator.count("ground_truth: step does not advance")
                        continue
                self._last_step = step
                samples.append(TruthSample(step, np.array(s.joint_position, dtype=float), np.array(position),
                                           orientation))
            out.append(TruthFrame(to_ns(msg.header.stamp), samples, restarted))
        return out
