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
import zlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from geograsp_core.scenario import CONTROLLERS, Scenario, parse_scenario

from .benchmark_paths import (
    COLUMBIA_KINDS,
    COLUMBIA_SPEEDS,
    WALK_SEGMENT,
    WALK_TURNS,
    columbia_path,
    planar_walk,
)
from .sensing import DEFAULT_SENSING, family_label, sensing_condition
from .trial import TrialConfig

FAMILIES = (
    "parabola",
    "sinusoid-low",
    "sinusoid-high",
    "handover",
    "conveyor",
    "drop",
    "spinning-bar",
    "turning-box",
    "tumbling-bottle",
)
# the field's benchmark protocols (benchmark_paths): objects that never cross a fixed surface,
# met by an approach the controller schedules (the surface brought onto the object)
WALK_SPEEDS_MM = (100, 150, 200)
BENCHMARK_FAMILIES = tuple(
    f"planar-walk{shape}-{v}" for shape in ("", "-cube") for v in WALK_SPEEDS_MM
) + tuple(f"columbia-{kind}{fast}" for kind in COLUMBIA_KINDS for fast in ("", "-3x"))
ALL_FAMILIES = FAMILIES + BENCHMARK_FAMILIES  # appended: the older families keep their seeds
BODY_FAMILIES = ("spinning-bar", "turning-box", "tumbling-bottle")  # grasped at a grasp frame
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
    # how the object is seen (geograsp_evaluation.sensing), applied on top of ``config``
    sensing: str = DEFAULT_SENSING

    @property
    def label(self) -> str:
        """Return the name its results are reported under: the family, with a sensing condition."""
        return family_label(self.family, self.sensing)

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: dict) -> "TrialSpec":
        return cls(**data)

    def build(self, where: Path = Path("trial.yaml")) -> tuple[Scenario, TrialConfig]:
        config = sensing_condition(self.sensing).apply(self.config)
        for key in ("dropout", "initial_q"):
            if config.get(key) is not None:
                config[key] = tuple(config[key])
        for key in ("task_params", "estimator_params"):
            if config.get(key) is not None:
                config[key] = tuple((str(name), value) for name, value in config[key])
        return parse_scenario(self.scenario, where), TrialConfig(
            controller=self.controller, **config
        )


def _u(rng: np.random.Generator, lo: float, hi: float) -> float:
    return float(rng.uniform(lo, hi))


def _vec(rng: np.random.Generator, centre, spread) -> list[float]:
    return [float(c + rng.uniform(-s, s)) for c, s in zip(centre, spread)]


# the bodies of the shipped scenarios (config/scenarios/bar_spinning.yaml, box_conveyor.yaml,
# bottle_tumbling.yaml): shape, markers and grasp frame
BAR = {
    "shape": "cylinder",
    "radius": 0.02,
    "length": 0.25,
    "mass": 0.15,
    "albedo": 1.0,
    "markers": [[0.02, 0.0, 0.1], [0.0, 0.02, 0.1]],
    "grasp_frame": {"xyz": [0.0, 0.0, -0.06], "rotation": [0.0, 0.0, 0.0], "symmetry": "axial"},
}
BOX = {
    "shape": "box",
    "size": [0.07, 0.07, 0.07],
    "mass": 0.1,
    "albedo": 1.0,
    "markers": [[0.025, 0.025, 0.035], [-0.025, 0.025, 0.035], [0.025, -0.025, 0.035]]
    + [[-0.025, -0.025, 0.035]],
    # the hand's axis along the body diagonal (-1, 1, 1) / sqrt 3: the cube's three-fold axis
    "grasp_frame": {
        "xyz": [0.0, 0.0, 0.0],
        "rotation": [-1.083116, 0.142595, 1.674353],
        "symmetry": 3,
    },
}
BOTTLE = {
    "shape": "cylinder",
    "radius": 0.025,
    "length": 0.2,
    "mass": 0.2,
    "albedo": 1.0,
    "markers": [[0.025, 0.0, 0.07], [0.0, 0.025, 0.07], [-0.025, 0.0, 0.07]],
    "grasp_frame": {"xyz": [0.0, 0.0, -0.05], "rotation": [0.0, 0.0, 0.0], "symmetry": "axial"},
}
BOX_DIAGONAL = np.array([-1.0, 1.0, 1.0]) / math.sqrt(3.0)


def _diagonal_up() -> list[float]:
    """Return the rotation vector that turns the box's diagonal (its grasp axis) to point up."""
    up = np.array([0.0, 0.0, 1.0])
    axis = np.cross(BOX_DIAGONAL, up)
    return (axis / np.linalg.norm(axis) * math.acos(float(BOX_DIAGONAL @ up))).tolist()


def _cube_30mm() -> dict:
    """Return DGBench's 30 mm cube, held by a corner (BOX's grasp frame) that points down.

    Its four markers stand on a small tree 60-80 mm above it (base frame, the cube as it rides):
    markers on a 30 mm cube are hidden by the hand beneath it.
    """
    from scipy.spatial.transform import Rotation

    R0 = Rotation.from_rotvec(_diagonal_up()).as_matrix()
    tree = [(0.025, 0.0, 0.06), (-0.025, 0.0, 0.06), (0.0, 0.025, 0.07), (0.0, -0.025, 0.08)]
    return {
        **BOX,
        "size": [0.03, 0.03, 0.03],
        "markers": [[float(v) for v in R0.T @ np.array(m)] for m in tree],
    }


# the benchmarks' objects ride in a horizontal plane 0.15 m above the upturned hand at home, on a
# stick (as the thesis's ball is held) rather than on a platform: this arm reaches most of such a
# plane's +-140 mm from below (its far corner, +x +y, lies up to 11 % beyond the reach from the
# shoulder), and barely from above. The approach brings the grasp plane up from the hand
BENCHMARK_PLANE_Z = 0.45  # m
BENCHMARK_CENTRE = (0.55, 0.10, BENCHMARK_PLANE_Z)
APPROACH_SPEED = 0.15  # m/s the grasp plane rises at (slowed to 0.7 and 0.5 of it if needed)


def _benchmark_motion(family: str, rng: np.random.Generator):
    """Draw a benchmark family's (surface, motion, duration s, body or None, approach)."""
    surface = "plane:0,0,1,0.30"
    approach = {"speed": APPROACH_SPEED}
    if family.startswith("planar-walk"):
        speed = int(family.rsplit("-", 1)[1]) / 1000.0
        motion = planar_walk(rng, BENCHMARK_CENTRE, speed, start_time=_u(rng, 0.2, 0.5))
        body = None
        if "-cube-" in family:
            body = _cube_30mm()
            motion["turning"] = {"rotation": _diagonal_up(), "angular_velocity": [0.0, 0.0, 0.0]}
        length = WALK_SEGMENT * (WALK_TURNS + 1)
        return surface, motion, motion["start_time"] + length / speed + 1.0, body, approach
    kind = family[len("columbia-"):].removesuffix("-3x")
    speed = _u(rng, *COLUMBIA_SPEEDS) * (3.0 if family.endswith("-3x") else 1.0)
    # the path begins within 60 mm of the plane's centre (the chord's 0.3-0.7 m from the base
    # becomes this arm's reach), so that the object is in reach while it moves
    start = _vec(rng, BENCHMARK_CENTRE, (0.06, 0.06, 0.0))
    motion = columbia_path(kind, rng, start, speed, start_time=_u(rng, 0.2, 0.5))
    return surface, motion, 8.0, None, approach


def _scenario(
    name: str,
    surface: str,
    motion: dict,
    duration: float,
    seed: int,
    body: dict | None = None,
    approach: dict | None = None,
) -> dict:
    scenario = {
        "name": name,
        "seed": seed,
        "duration": duration,
        "real_time_factor": 1.0,
        "grasp_surface": surface,
        "controller": "geometric-quintic",
        "object": {**(body or BALL), "motion": motion},
    }
    if approach is not None:
        scenario["approach"] = approach
    return scenario


def _body_motion(family: str, rng: np.random.Generator) -> tuple[str, dict, float, dict]:
    """(grasp surface, motion mapping, duration s, body) of one member of a body family."""
    if family == "spinning-bar":
        # lowered at 0.3-0.45 m/s into the upturned hand while it spins about the vertical at
        # 1-2 rad/s either way; its grasp point (60 mm below the centre) crosses z = 0.35 m
        spin = _u(rng, 1.0, 2.0) * (1.0 if rng.random() < 0.5 else -1.0)
        start = _vec(rng, (0.55, 0.15, 0.68), (0.02, 0.02, 0.02))
        return (
            "plane:0,0,1,0.35",
            {
                "kind": "conveyor",
                "start": start,
                "velocity": [0.0, 0.0, -_u(rng, 0.3, 0.45)],
                "end_time": 3.0,
                "turning": {
                    "rotation": [0.0, 0.0, _u(rng, -math.pi, math.pi)],
                    "angular_velocity": [0.0, 0.0, spin],
                },
            },
            3.0,
            BAR,
        )
    if family == "turning-box":
        # on the belt at 0.18-0.22 m/s along -y, turning 90 deg about the vertical at 0.5-0.7
        # rad/s from 0.5 s, square (within 5 deg) when its centre crosses the plane normal to the
        # box's grasp diagonal through (0.53, 0.05, 0.35)
        speed, rate = _u(rng, 0.18, 0.22), _u(rng, 0.5, 0.7)
        contact = np.array([0.53, 0.05, 0.35]) + np.array(_vec(rng, (0, 0, 0), (0.02, 0.0, 0.02)))
        t_c = 0.40 / speed
        duration = 0.5 * math.pi / rate
        start_angle = -rate * (t_c - 0.5) + _u(rng, -math.radians(5), math.radians(5))
        d = float(BOX_DIAGONAL @ contact)
        return (
            "plane:{:.6f},{:.6f},{:.6f},{:.6f}".format(*BOX_DIAGONAL, d),
            {
                "kind": "conveyor",
                "start": [float(contact[0]), float(contact[1] + 0.40), float(contact[2])],
                "velocity": [0.0, -speed, 0.0],
                "end_time": t_c + 2.5,
                "turning": {
                    "rotation": [0.0, 0.0, start_angle],
                    "angular_velocity": [0.0, 0.0, rate],
                    "start_time": 0.5,
                    "duration": duration,
                },
            },
            t_c + 2.5,
            BOX,
        )
    if family == "tumbling-bottle":
        # tossed up in front of the arm (reduced gravity, as a hand would move it), tumbling end
        # over end at 0.4-0.8 rad/s (under 0.13 rev/s) about a horizontal axis; near upright
        # (within 20 deg) when it comes down through z = 0.32 m
        z0, vz, az = _u(rng, 0.58, 0.66), _u(rng, 0.25, 0.35), _u(rng, -1.1, -0.9)
        t_c = (-vz - math.sqrt(vz * vz - 2.0 * az * (z0 - 0.37))) / az
        rate, heading = _u(rng, 0.4, 0.8), _u(rng, 0.0, 2.0 * math.pi)
        axis = np.array([math.cos(heading), math.sin(heading), 0.0])
        tilt0 = -rate * t_c + _u(rng, -math.radians(20), math.radians(20))
        return (
            "plane:0,0,1,0.32",
            {
                "kind": "parabola",
                "start": _vec(rng, (0.52, 0.15, z0), (0.03, 0.03, 0.0)),
                "velocity": [_u(rng, -0.02, 0.04), _u(rng, -0.02, 0.02), vz],
                "acceleration": [0.0, 0.0, az],
                "end_time": 4.0,
                "turning": {
                    "rotation": (axis * tilt0).tolist(),
                    "angular_velocity": (axis * rate).tolist(),
                },
            },
            t_c + 2.0,
            BOTTLE,
        )
    raise ValueError(f"unknown family {family!r}; choose from {', '.join(ALL_FAMILIES)}")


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
    raise ValueError(f"unknown family {family!r}; choose from {', '.join(ALL_FAMILIES)}")


def trial_seed(base_seed: int, family: str, index: int) -> int:
    """Return the seed of trial ``index`` of ``family``: the same for every controller.

    Paired comparison.
    """
    # a user's own family (evaluate --scenarios) by its name's CRC, past the built-in indices
    key = (
        ALL_FAMILIES.index(family)
        if family in ALL_FAMILIES
        else 1000 + zlib.crc32(family.encode())
    )
    return int(np.random.SeedSequence([base_seed, key, index]).generate_state(1)[0])


def sample_trial(family: str, controller: str, seed: int, home=None) -> TrialSpec:
    """One randomized trial of ``family`` driven by ``controller``; deterministic in ``seed``."""
    if controller not in CONTROLLERS:
        raise ValueError(
            f"unknown controller {controller!r}; choose from {', '.join(CONTROLLERS)}"
        )
    rng = np.random.default_rng(seed)
    body = approach = None
    if family in BENCHMARK_FAMILIES:
        surface, motion, duration, body, approach = _benchmark_motion(family, rng)
    elif family in BODY_FAMILIES:
        surface, motion, duration, body = _body_motion(family, rng)
    else:
        surface, motion, duration = _motion(family, rng)
    conditions = _conditions(rng, home)
    if family in BENCHMARK_FAMILIES:
        # the peers' success beside ours: lift the object 8 cm (their criterion: at least 7 cm)
        # instead of carrying it home, and hold it 2 s
        conditions["task_params"] = [["lift_height", 0.08]]
        conditions["hold_time"] = 2.0
    return TrialSpec(
        family,
        controller,
        seed,
        _scenario(f"{family}-{seed}", surface, motion, duration, seed % 2**31, body, approach),
        conditions,
    )


def scenario_trial(family: str, scenario: dict, controller: str, seed: int, home=None):
    """One trial of a user's own ``scenario`` (a scenario file's mapping) as family ``family``.

    The path is the scenario's; the trial's conditions (sensor noise, latency, an occlusion, the
    start pose around ``home``) are drawn from ``seed`` as every family's are. The scenario's
    ``home_deg``, when it names one, is the start pose drawn around.
    """
    if controller not in CONTROLLERS:
        raise ValueError(
            f"unknown controller {controller!r}; choose from {', '.join(CONTROLLERS)}"
        )
    if scenario.get("home_deg") is not None:
        home = np.radians(np.asarray(scenario["home_deg"], dtype=float))
    mapping = {**scenario, "seed": seed % 2**31, "name": f"{family}-{seed}"}
    conditions = _conditions(np.random.default_rng(seed), home)
    return TrialSpec(family, controller, seed, mapping, conditions)


def _conditions(rng: np.random.Generator, home) -> dict:
    """Draw a trial's conditions: sensor noise and latency, an occlusion episode, a start pose."""
    config = {
        "noise_sigma": _u(rng, 0.5e-4, 2e-4),
        "latency": _u(rng, 0.001, 0.004),
        "latency_jitter": _u(rng, 0.0, 0.001),
    }
    if rng.random() < 0.3:
        config["dropout"] = [_u(rng, 0.3, 1.0), _u(rng, 0.02, 0.08)]
    if home is not None:
        spread = math.radians(5)
        config["initial_q"] = [
            float(v) for v in np.asarray(home) + rng.uniform(-spread, spread, len(home))
        ]
    return config
