"""What the simulated sensors read from the simulator.

Its set-up and its exact state at every step.

Both sensor nodes (OPTOTRAK bridge, IR proximity) follow the simulator's steps.
:class:`GroundTruthReader` takes ``/sim/lockstep`` (latched: the physics step and the run's seed,
one source for every node) and the ``/sim/ground_truth`` frames (one per lockstep barrier), checks
every sample (:meth:`~geograsp_core.input_validation.InputValidator.ground_truth`: finite joint
positions and pose, a unit quaternion; steps that advance) and hands out whole frames in order. A
frame's samples that fail the checks are dropped and counted (a frame whose arrays do not match its
steps loses them all); the frame itself is still handed out, so the node still answers for its
step. :func:`frame_message` builds a frame (the simulator's side of the same format). Frames wait
until the set-up is known. A node that joins a running simulation (a restart) starts at the newest
frame, and a simulation that starts again from step 0 is reported as ``restarted``.
"""

from __future__ import annotations

import array
from dataclasses import dataclass
from typing import Sequence

import numpy as np
from grasp_msgs.msg import GroundTruthFrame, LockstepConfig

from geograsp_core.input_validation import InputValidator
from geograsp_core.sim_clock import StepClock

from . import topics
from .node_runtime import PolledInputs
from .qos import LATCHED, STREAM
from .stamps import from_ns

POSE_WIDTH = 7  # x, y, z, qx, qy, qz, qw per step in GroundTruthFrame.object_poses


@dataclass(frozen=True)
class TruthSample:
    step: int
    q: np.ndarray  # (n_joints,) rad
    position: np.ndarray  # (3,) m
    orientation: tuple[float, float, float, float]  # x, y, z, w


@dataclass(frozen=True)
class TruthFrame:
    stamp_ns: int  # the time of the barrier step the frame is for: answers carry it
    samples: list[TruthSample]
    restarted: bool  # the simulation started again (its steps went back)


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
        """Return the frames that came in since the last call (oldest first), checked.

        [] until the set-up is known.
        """
        for config in self._inputs.drain(topics.LOCKSTEP):
            if config.step_period_ns > 0:
                self.config = config
                self.clock = StepClock(int(config.step_period_ns))
        self._pending.extend(self._inputs.drain(topics.GROUND_TRUTH))
        if self.clock is None or not self._pending:
            return []
        pending, self._pending = self._pending, []
        if not self._joined:
            # joining: the history holds every frame sent; the graph waits on the newest two at
            # most (the current barrier's and the one sent ahead of it, which both go out at step
            # 0)
            pending = pending[-2:]
            self._joined = True
        out = []
        for msg in pending:
            restarted = False
            samples = []
            for step, q, pose in self._rows(msg):
                position, orientation = tuple(pose[:3]), tuple(pose[3:])
                if (
                    self.validator.ground_truth(step, q, position, orientation, self._n)
                    is not None
                ):
                    continue
                if step <= self._last_step:
                    if step == 0 and self._last_step > 0:
                        restarted = True  # a new simulation: start over
                    else:
                        self.validator.count("ground_truth: step does not advance")
                        continue
                self._last_step = step
                samples.append(TruthSample(step, q, pose[:3], orientation))
            out.append(TruthFrame(self.clock.ns(int(msg.barrier_step)), samples, restarted))
        return out

    def _rows(self, msg: GroundTruthFrame) -> list[tuple[int, np.ndarray, np.ndarray]]:
        """Return (step, joint positions, pose row) per step of ``msg``.

        [] (and counted) when its arrays do not hold joint_count and 7 values per step.
        """
        steps = (
            np.frombuffer(msg.steps, dtype=np.uint64) if len(msg.steps) else np.zeros(0, np.uint64)
        )
        n, width = len(steps), int(msg.joint_count)
        if n == 0:
            return []
        if len(msg.joint_positions) != n * width or len(msg.object_poses) != n * POSE_WIDTH:
            self.validator.count("ground_truth: arrays do not match the steps")
            return []
        # copied out of the message's buffer: a read-only array is another type to numba, whose
        # dispatcher then resolves every call of a compiled kernel anew (60 ms a call, measured)
        q = np.frombuffer(msg.joint_positions, dtype=np.float64).reshape(n, width).copy()
        poses = np.frombuffer(msg.object_poses, dtype=np.float64).reshape(n, POSE_WIDTH).copy()
        return [(int(steps[i]), q[i], poses[i]) for i in range(n)]


def frame_message(
    stamp_ns: int,
    steps: Sequence[int],
    joint_positions: np.ndarray,
    object_poses: np.ndarray,
    barrier_step: int,
    frame_id: str = "base",
) -> GroundTruthFrame:
    """Return the ``/sim/ground_truth`` frame of ``steps`` for ``barrier_step``.

    ``joint_positions`` (len(steps), n) rad and ``object_poses`` (len(steps), 7), position in m
    then quaternion x, y, z, w, in ``frame_id``.
    """
    q = np.ascontiguousarray(joint_positions, dtype=np.float64)
    poses = np.ascontiguousarray(object_poses, dtype=np.float64)
    msg = GroundTruthFrame()
    msg.header.stamp = from_ns(stamp_ns)
    msg.header.frame_id = frame_id
    msg.barrier_step = int(barrier_step)
    msg.steps = array.array("Q", steps)
    msg.joint_count = q.shape[1]
    msg.joint_positions = array.array("d", q.tobytes())
    msg.object_poses = array.array("d", poses.tobytes())
    return msg
