"""The OPTOTRAK bridge's sampling without ROS.

Markers sampled at the sample rate of simulated time, delivered after the modelled latency, in
order.

The node (:mod:`optotrak_bridge.bridge_node`) and the in-process trial feed a
:class:`OptotrakSampler` the simulator's exact state at every physics step
(:meth:`OptotrakSampler.observe`) and take, at each lockstep step, the samples whose delivery time
has come (:meth:`OptotrakSampler.release`).

Per sample at step j (time t_j):

- the markers' visibility is tested against the arm at ``occlusion_rate`` (every
  ``occlusion_every`` samples; the samples in between reuse it), and everything is hidden inside a
  forced dropout window;
- the marker noise, the optional drop of the whole sample and the optional delivery jitter are
  drawn from (seed, "optotrak_bridge", j) (:class:`~geograsp_core.sim_clock.StepNoise`);
- the sample is delivered at t_j + ``latency`` + jitter, first in, first out (a late sample holds
  back the ones behind it, as on a reliable link).

Times are integer ns; lengths m.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from geograsp_core.arm_model import ArmModel
from geograsp_core.sim_clock import NS_PER_S, StepClock, StepNoise

from .tracker_model import OptotrakModel, TrackerConfig, TrackerSample

NOISE_STREAM = "optotrak_bridge"


@dataclass(frozen=True)
class SamplingConfig:
    """When the OPTOTRAK samples and how its samples reach the controller (simulated time)."""

    sample_rate: float = 1000.0  # Hz (thesis 3.3: over 1000 Hz)
    latency: float = 0.002  # s from a sample's measurement to its delivery
    latency_jitter: float = 0.0  # s: uniform extra delay per sample, 0 to this
    occlusion_rate: float = 250.0  # Hz of the line-of-sight tests against the arm
    dropout_start: float = 0.0  # s: every marker hidden from here ...
    dropout_duration: float = 0.0  # s: ... for this long (0: no forced dropout)
    sample_drop_probability: float = 0.0  # chance that a whole sample is lost

    def __post_init__(self) -> None:
        for name in ("latency", "latency_jitter", "dropout_start", "dropout_duration"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"{name} must be a finite time >= 0 s, got {value!r}")
        if not 0.0 <= self.sample_drop_probability <= 1.0:
            raise ValueError(
                "sample_drop_probability must be within [0, 1], got"
                f" {self.sample_drop_probability!r}"
            )


@dataclass(frozen=True)
class DeliveredSample:
    """One OPTOTRAK sample as the controller receives it."""

    stamp_ns: int  # measurement time
    sample: TrackerSample


class OptotrakSampler:
    def __init__(
        self, model: OptotrakModel, clock: StepClock, config: SamplingConfig, seed: int
    ) -> None:
        self.model = model
        self.clock = clock
        self.config = config
        self.sample_every = clock.steps_in(1.0 / config.sample_rate, "sample_rate")
        self.occlusion_every = max(1, round(config.sample_rate / config.occlusion_rate))
        self.noise = StepNoise(seed, NOISE_STREAM)
        self._latency_ns = round(config.latency * NS_PER_S)
        self._dropout = (
            round(config.dropout_start * NS_PER_S),
            round((config.dropout_start + config.dropout_duration) * NS_PER_S),
        )
        self._visible: np.ndarray | None = None
        self._samples_taken = 0
        self._in_flight: deque[tuple[int, DeliveredSample]] = deque()  # (delivery ns, sample)
        self.sampled = 0
        self.dropped = 0

    @classmethod
    def create(
        cls,
        arm: ArmModel,
        clock: StepClock,
        tracker: TrackerConfig,
        sampling: SamplingConfig,
        seed: int,
    ) -> "OptotrakSampler":
        return cls(OptotrakModel(tracker, arm, np.random.default_rng(0)), clock, sampling, seed)

    def observe(self, step: int, q: np.ndarray | None, position: np.ndarray, orientation) -> None:
        """Observe the simulator's state at ``step`` (called for every physics step, in order).

        Sample if due.
        """
        if step % self.sample_every:
            return
        ns = self.clock.ns(step)
        if self._visible is None or self._samples_taken % self.occlusion_every == 0:
            self._visible = self.model.visibility(position, orientation, q)
        self._samples_taken += 1
        mask = self._visible
        if self._dropout[0] <= ns < self._dropout[1]:
            mask = np.zeros_like(mask)
        rng = self.noise.at(step)
        sample = self.model.sample(position, orientation, q, mask, rng=rng)
        self.sampled += 1
        c = self.config
        if c.sample_drop_probability and rng.random() < c.sample_drop_probability:
            self.dropped += 1
            return
        delay = self._latency_ns + (
            round(rng.uniform(0.0, c.latency_jitter) * NS_PER_S) if c.latency_jitter else 0
        )
        self._in_flight.append((ns + delay, DeliveredSample(ns, sample)))

    def release(self, now_ns: int) -> list[DeliveredSample]:
        """Return the samples delivered by ``now_ns`` (oldest first), each once."""
        out = []
        flight = self._in_flight
        while flight and flight[0][0] <= now_ns:
            out.append(flight.popleft()[1])
        return out
