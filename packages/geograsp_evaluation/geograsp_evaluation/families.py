"""Randomized trial families.

Each draws, from one seed, a scenario (object path, speed and start) and the trial's conditions
(robot start pose, sensor noise and latency, a marker-occlusion episode).

A :class:`TrialSpec` is plain data (JSON): the scenario mapping as a scenario file would hold it
plus the :class:`~geograsp_evaluation.trial.TrialConfig` fields, so any trial replays alone and can
be run through the node graph as an ordinary scenario file. Ranges centre on the shipped scenarios
of ``config/scenarios``. Units: m, s, rad.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from geograsp_core.scenario import Scenario, parse_scenario

from .trial import TrialConfig

FAMILIES = ("parabola", "sinusoid-low", "sinusoid-high", "handover", "conveyor", "drop")
CONTROLLERS = ("geometric-quintic", "geometric-cubic", "replan-ca", "replan-cv", "replan-ruckig")
BALL = {"shape": "ball", "radius": 0.0508, "mass": 0.1, "albedo": 1.0}


@dataclass
class TrialSpec:
    family: str
    controller: str
    seed: int
    scenario: dict  # a scenario file's mapping
    config: dict = field(
        default_factory=dict
    )  # TrialConfig fields (initial_q: the start pose, rad)

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: dict) -> "TrialSpec":
        return cls(**data)

    def build(self, where: Path = Path("trial.yaml")) -> tuple[Scenario, TrialConfig]:
        config = dict(self.config)
        for key in ("dropout", "initial_q"):
            if config.get(key) is not None:
                config[key] = tuple(config[key])
        if config.get("task_params") is not None:
            config["task_params"] = tuple(
                (str(name), value) for name, value in config["task_params"]
            )
        return parse_scenario(self.scenario, where), TrialConfig(
            controller=self.controller, **config
        )


def _u(rng: np.random.Generator, lo: float, hi: float) -> float:
    return float(rng.uniform(lo, hi))


def _vec(rng: np.random.Generator, centre, spread) -> list[float]:
    return [float(c + rng.uniform(-s, s)) for c, s in zip(centre, spread)]


def _scenario(name: str, surface: str, motion: dict, duration: float, seed: int) -> dict:
    return {
        "name": name,
        "seed": seed,
        "duration": duration,
        "real_time_factor": 1.0,
        "grasp_surface": surface,
        "controller": "geometric-quintic",
        "object": {**BALL, "motion": motion},
    }


def _motion(family: str, rng: np.random.Generator) -> tuple[str, dict, float]:
    """(grasp surface, motion mapping, duration s) of one family member."""
    if family == "parabola":
        # drawn backwards from the contact point, so that every throw comes down inside the hand-up
        # workspace
        contact = _vec(rng, (0.54, 0.10, 0.30), (0.04, 0.07, 0.0))
        z0, vz, az = _u(rng, 0.70, 0.80), _u(rng, 0.22, 0.38), _u(rng, -1.2, -0.85)
        t_c = (-vz - math.sqrt(vz * vz - 2.0 * az * (z0 - 0.30))) / az
        vxy = [_u(rng, -0.05, 0.06), _u(rng, -0.03, 0.06)]
        start = [contact[0] - vxy[0] * t_c, contact[1] - vxy[1] * t_c, z0]
        return (
            "plane:0,0,1,0.30",
            {
                "kind": "parabola",
                "start": start,
                "velocity": [*vxy, vz],
                "acceleration": [0.0, 0.0, az],
                "end_time": 3.0,
            },
            3.2,
        )
    if family in ("sinusoid-low", "sinusoid-high"):
        low = family == "sinusoid-low"
        amplitude = _u(rng, 0.03, 0.06) if low else _u(rng, 0.008, 0.02)
        angle = _u(rng, 0.0, math.pi)
        return (
            "plane:0,0,1,0.30",
            {
                "kind": "sinusoid",
                "start": _vec(rng, (0.55, 0.15, 0.75), (0.02, 0.02, 0.03)),
                "velocity": [0.0, 0.0, _u(rng, -0.36, -0.26)],
                "amplitude": [amplitude * math.cos(angle), amplitude * math.sin(angle), 0.0],
                "frequency": _u(rng, 0.7, 1.3) if low else _u(rng, 3.0, 5.0),
                "phase": _u(rng, 0.0, 2 * math.pi),
                "end_time": 3.0,
            },
            3.2,
        )
    if family == "handover":
        end = _vec(
            rng, (0.55, 0.15, 0.22), (0.03, 0.03, 0.02)
        )  # 6-10 cm past the surface: into the hand
        return (
            "plane:0,0,1,0.30",
            {
                "kind": "handover",
                "start": _vec(rng, (0.62, 0.30, 0.72), (0.06, 0.06, 0.04)),
                "end": end,
                "duration": _u(rng, 1.3, 1.9),
                "start_time": _u(rng, 0.1, 0.4),
                "tremor_amplitude": [_u(rng, 3e-4, 1.2e-3) for _ in range(3)],
                "tremor_frequency": _u(rng, 8.0, 12.0),
                "tremor_phase": [_u(rng, 0.0, 2 * math.pi) for _ in range(3)],
                "end_time": 3.0,
            },
            3.2,
        )
    if family == "conveyor":
        # a belt in front of the arm carries the ball along -y across the vertical plane y = 0.05 m
        return (
            "plane:0,1,0,0.05",
            {
                "kind": "conveyor",
                "start": _vec(rng, (0.53, 0.45, 0.35), (0.03, 0.0, 0.04)),
                "velocity": [0.0, -_u(rng, 0.12, 0.20), 0.0],
                "end_time": 5.0,
            },
            5.5,
        )
    if family == "drop":
        # long enough after the release for the fall (~0.25 s), the close (0.4 s) and the carry
        # home (up to ~0.9 s): a fixed 2.2 s cut late releases off in CARRY_HOME with the ball in
        # the hand
        start, release = _vec(rng, (0.56, 0.14, 0.60), (0.02, 0.02, 0.04)), _u(rng, 0.4, 0.8)
        return (
            "plane:0,0,1,0.30",
            {"kind": "drop", "start": start, "release_time": release},
            release + 1.9,
        )
    raise ValueError(f"unknown family {family!r}; choose from {', '.join(FAMILIES)}")


def trial_seed(base_seed: int, family: str, index: int) -> int:
    """Return the seed of trial ``index`` of ``family``: the same for every controller.

    Paired comparison.
    """
    return int(
        np.random.SeedSequence([base_seed, FAMILIES.index(family), index]).generate_state(1)[0]
    )


def sample_trial(family: str, controller: str, seed: int, home=None) -> TrialSpec:
    """One randomized trial of ``family`` driven by ``controller``; deterministic in ``seed``."""
    if controller not in CONTROLLERS:
        raise ValueError(
            f"unknown controller {controller!r}; choose from {', '.join(CONTROLLERS)}"
        )
    rng = np.random.default_rng(seed)
    surface, motion, duration = _motion(family, rng)
    config = {
        "noise_sigma": _u(rng, 0.5e-4, 2e-4),
        "latency": _u(rng, 0.001, 0.004),
        "latency_jitter": _u(rng, 0.0, 0.001),
    }
    if rng.random() < 0.3:
        config["dropout"] = [_u(rng, 0.3, 1.0), _u(rng, 0.02, 0.08)]
    if home is not None:
        config["initial_q"] = [
            float(v) for v in np.asarray(home) + rng.uniform(-math.radians(5), math.radians(5), 7)
        ]
    return TrialSpec(
        family,
        controller,
        seed,
        _scenario(f"{family}-{seed}", surface, motion, duration, seed % 2**31),
        config,
    )
