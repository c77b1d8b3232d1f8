"""The scaffold of a sensor-model node in the cell: :class:`SensorNode`.

The OPTOTRAK bridge and the IR proximity node play one role: each answers every ground-truth frame
of the simulator (``GROUND_TRUTH``: the true joint angles and object pose of each physics step)
with what its sensor model saw, as a lockstep participant whose answers may lag by the sensor's
latency. :class:`SensorNode` holds what they share: the frame reader and the lockstep registration
(:meth:`~SensorNode.answer_frames`), the work loop that remakes the sensor's sampler for each
simulation (its clock and seed come with the frames), feeds it every truth sample and publishes
what it releases, and the throttle of the sensor's scene topic for Foxglove
(:meth:`~SensorNode.scene_due`). A subclass provides ``_make_sampler(clock, seed)`` and
``_publish(stamp_ns, released)``.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any

from rclpy.publisher import Publisher

from geograsp_core.sim_clock import StepClock

from . import topics
from .ground_truth import GroundTruthReader
from .lockstep_node import register_participant
from .node_runtime import LoopNode, WorkLoop

WAIT_SLICE = 0.1  # s: a wait for the next frame wakes this often to check for a stop


class SensorNode(LoopNode, ABC):
    """A lockstep participant that answers each ground-truth frame with its sensor's samples."""

    sampler: Any = None  # the sensor model's sampler, made once the simulation's clock is known
    model_phase = "sensor model"  # the name its CPU time is counted under
    scene_period_ns = 0  # ns of simulated time between scene messages (0: every release)
    _next_scene_ns = 0

    def answer_frames(
        self, answer: Publisher, outputs: list[str], latency: float, loop_name: str
    ) -> WorkLoop:
        """Read the simulator's frames and register in the lockstep; return the work loop.

        ``answer`` publishes the message that answers each frame; ``outputs`` are the topics
        it publishes (their names as resolved); ``latency`` (s) is how long after they are taken
        its samples arrive, so the frames may come that early.
        """
        self.truth = GroundTruthReader(self.inputs, len(self.arm.joint_names))
        self._registration = register_participant(
            self,
            answer,
            inputs=[self.inputs.resolved(topics.GROUND_TRUTH)],
            outputs=outputs,
            lead_ns=round(latency * 1e9),
        )
        return WorkLoop(self._work, loop_name, self.inputs.wake)

    @abstractmethod
    def _make_sampler(self, clock: StepClock, seed: int):
        """Return the sensor model's sampler for a simulation on ``clock`` seeded ``seed``."""

    @abstractmethod
    def _publish(self, stamp_ns: int, released) -> None:
        """Publish what the sampler released for the frame stamped ``stamp_ns`` (its answer)."""

    def _sampler_made(self) -> None:
        """Reset what the node keeps across frames when a new simulation starts (none here)."""

    def _work(self) -> None:
        with self.stats.phase("wait"):
            self.inputs.wait(WAIT_SLICE)
        with self.stats.phase("take frames"):
            frames = self.truth.frames()
        for frame in frames:
            if frame.restarted or self.sampler is None:
                self.sampler = self._make_sampler(self.truth.clock, self.truth.seed)
                self._sampler_made()
            with self.stats.phase(self.model_phase):
                for s in frame.samples:
                    self.sampler.observe(s.step, s.q, s.position, s.orientation)
                released = self.sampler.release(frame.stamp_ns)
            self._publish(frame.stamp_ns, released)

    def scene_due(self, stamp_ns: int) -> bool:
        """Return whether a scene message is due at ``stamp_ns``; if so, the next is scheduled."""
        if stamp_ns < self._next_scene_ns:
            return False
        period = self.scene_period_ns
        self._next_scene_ns = stamp_ns - stamp_ns % period + period if period else stamp_ns
        return True
