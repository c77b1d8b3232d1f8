"""Sensing conditions: how the object is seen, as an axis of an evaluation campaign.

A condition is the tracker's sample rate and delay, and the estimator and task settings that go
with them. The same trial (family, seed, path, noise, start pose) runs under each condition, so
their success rates compare pair by pair.

- ``optotrak``: the thesis's OPTOTRAK as the families draw it (1 kHz, 1-4 ms of latency), with
  the nodes' default estimator.
- ``columbia-5hz``: the Columbia dynamic-grasping benchmark's perception (Akinola et al., IROS
  2021): the object's pose at 5 Hz, 0.14 s after it was taken. At 5 Hz the estimator's process
  noise is set for its slow objects (1-5 cm/s, 0.05 m/s^3 of white jerk in both filters, against
  5 and 2 for a thrown ball seen at 1 kHz: with those its velocity sigma settles at 0.055 m/s and
  no grasp starts), and the task waits 0.6 s without a sample before it calls the object lost
  (0.25 s is less than the age of the newest sample between two 5 Hz samples).

Every setting is a node parameter, so a trial under any condition also runs through the graph.
"""

from __future__ import annotations

from dataclasses import dataclass

DEFAULT_SENSING = "optotrak"


@dataclass(frozen=True)
class SensingCondition:
    """A tracker's rate and delay, and the estimator and task settings that go with them."""

    name: str
    description: str
    sample_rate: float | None = None  # Hz of tracker samples; None keeps the family's
    latency: float | None = None  # s from a sample to its arrival; None keeps the family's
    latency_jitter: float | None = None  # s; None keeps the family's
    estimator_params: tuple[tuple[str, float], ...] = ()  # EstimatorConfig fields
    task_params: tuple[tuple[str, float], ...] = ()  # TaskConfig fields

    def apply(self, config: dict) -> dict:
        """Return a trial's config mapping (TrialConfig fields) under this condition.

        The family's own task parameters stay unless this condition sets the same one.
        """
        out = dict(config)
        for key in ("sample_rate", "latency", "latency_jitter"):
            value = getattr(self, key)
            if value is not None:
                out[key] = value
        if self.estimator_params:
            out["estimator_params"] = [list(pair) for pair in self.estimator_params]
        if self.task_params:
            mine = {name for name, _ in self.task_params}
            kept = [list(p) for p in out.get("task_params") or [] if p[0] not in mine]
            out["task_params"] = kept + [list(pair) for pair in self.task_params]
        return out


SENSING = {
    c.name: c
    for c in (
        SensingCondition(
            DEFAULT_SENSING, "OPTOTRAK at 1 kHz, 1-4 ms latency (the families' own draw)"
        ),
        SensingCondition(
            "columbia-5hz",
            "Columbia's perception: 5 Hz, 0.14 s delay; estimator and loss timeout for it",
            sample_rate=5.0,
            latency=0.14,
            latency_jitter=0.0,
            estimator_params=(("jerk_sigma", 0.05), ("steady_jerk_sigma", 0.05)),
            task_params=(("lost_timeout", 0.6),),
        ),
    )
}


def sensing_condition(name: str) -> SensingCondition:
    """Return the condition called ``name``; ValueError naming the known ones otherwise."""
    if name not in SENSING:
        raise ValueError(f"unknown sensing condition {name!r}; choose from {', '.join(SENSING)}")
    return SENSING[name]


def family_label(family: str, sensing: str = DEFAULT_SENSING) -> str:
    """Return the name a family's trials are reported under: ``family@sensing`` off the default."""
    return family if sensing == DEFAULT_SENSING else f"{family}@{sensing}"


def spec_label(spec: dict) -> str:
    """Return the name a trial spec's mapping (``TrialSpec.to_dict``) is reported under.

    Stored trials from before the sensing axis have no ``sensing``: the default.
    """
    return family_label(spec["family"], spec.get("sensing", DEFAULT_SENSING))
