"""Scenario files (``config/scenarios/*.yaml``).

What the object does, where it is grasped, with which controller, at which rates and seeds.

Schema (lengths in m, times in s, base frame):

.. code-block:: yaml

    name: parabola                    # defaults to the file name
    description: free text
    seed: 1                           # seeds every random source of the run (noise, ...)
    duration: 4.0                     # simulated seconds the run lasts
    real_time_factor: 1.0             # simulated s per wall s (lower on slow machines)
    grasp_surface: plane:0,0,1,0.35   # as in `geograsp plan --surface`
    approach:                         # optional: the controller moves the grasp surface onto the
      speed: 0.25                     # object once a grasp starts, at this speed (m/s) along its
      start: hand                     # normal, from the hand's grasp point (hand) or where
      slowdowns: [1.0, 0.7, 0.5]      # grasp_surface puts it (surface); the start checks take
                                      # the fastest of speed x slowdowns whose path is feasible
    home_deg: [45, -92, -89, -62, 91, 92, 92]  # optional: the pose the arm starts and waits in,
                                      # and carries the object home to (deg; default the arm's)
    controller: geometric-quintic     # geometric-quintic | geometric-cubic | replan-cv |
                                      # replan-ca | replan-ruckig
    object:
      shape: ball                     # ball | box | cylinder
      radius: 0.0508                  # ball, cylinder
      size: [0.08, 0.08, 0.08]        # box edge lengths
      length: 0.15                    # cylinder
      mass: 0.1                       # kg
      albedo: 1.0                     # IR reflectance relative to the white calibration ball
      markers: [[0.03, 0, 0.1]]       # OPTOTRAK markers besides the stick's (object frame): with
                                      # three or more not on one line, its orientation is seen
      grasp_frame:                    # where the hand holds it (needs markers): the grasp
        xyz: [0, 0, -0.06]            # point (object frame, m; default the centre) and the
        rotation: [0, 0, 0]           # hand's grasp-point frame there (rotation vector, rad)
        symmetry: axial               # the body's symmetry about that frame's z: an integer n
                                      # (n-fold, default 1: none) or axial (any angle); the
                                      # hand takes the copy nearest its own rotation
      motion: {kind: parabola, ...}   # see geograsp_core.object_motion

The motion section is described in :mod:`geograsp_core.object_motion`. :func:`load_scenario` checks
every key at every depth against the schema (:mod:`geograsp_core.scenario_schema`): an unknown one
is an error naming its path and the nearest valid name. Errors are :class:`ScenarioError` naming
the file and the key.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from . import rotations
from .errors import ScenarioError
from .object_motion import Motion, motion_of
from .scenario_schema import CONTROLLERS, SHAPES, validate_scenario
from .surfaces import Approach, GraspSurface, SurfaceError, parse_surface

__all__ = [
    "CONTROLLERS",
    "SHAPES",
    "ScenarioError",
    "Scenario",
    "ObjectSpec",
    "load_scenario",
    "parse_scenario",
]


@dataclass(frozen=True)
class ObjectSpec:
    shape: str
    radius: float
    size: tuple[float, float, float]
    length: float
    mass: float
    albedo: float
    motion: dict
    # markers on the body besides the stick's (object frame, m): with them the OPTOTRAK sees a
    # rigid body and reports its orientation
    markers: tuple[tuple[float, float, float], ...] = ()
    # where the hand holds the body, object frame -> the hand's grasp-point frame at contact (4x4);
    # None: the hand meets the centre and turns onto the grasp surface's normal (a ball)
    grasp_frame: np.ndarray | None = field(default=None, compare=False)
    # the body's symmetry about the grasp frame's z: n-fold (1: none), 0: any angle (axial)
    grasp_symmetry: int = 1

    def grasp_offset(self, rotation) -> np.ndarray:
        """Return the grasp point minus the centre (m, base frame) for the body's ``rotation``.

        Zero without a grasp frame.
        """
        if self.grasp_frame is None:
            return np.zeros(3)
        return np.asarray(rotation, dtype=float) @ self.grasp_frame[:3, 3]


@dataclass(frozen=True)
class Scenario:
    name: str
    path: Path
    description: str
    seed: int
    duration: float
    real_time_factor: float
    surface: GraspSurface
    controller: str
    object: ObjectSpec
    motion: Motion = field(repr=False, default=None)
    raw: dict = field(repr=False, default_factory=dict)
    # the controller moves the grasp surface onto the object (None: it rests, as in the thesis)
    approach: Approach | None = None
    # the arm's start and home pose (rad; None: the arm model's home)
    home: np.ndarray | None = field(default=None, compare=False)

    @property
    def base_dir(self) -> Path:
        """Folder that relative paths in the scenario (e.g. a CSV motion) are resolved against."""
        return self.path.parent


def parse_scenario(data, path: Path) -> Scenario:
    """Validate a parsed scenario file (:mod:`.scenario_schema`) and build the scenario.

    Raises :class:`ScenarioError` naming the file and the key.
    """
    where = str(path)
    model = validate_scenario(data, where)
    try:
        surface = parse_surface(model.grasp_surface)
    except SurfaceError as exc:
        raise ScenarioError(f"{where}: {exc}") from exc
    obj = model.object
    grasp_frame, symmetry = _grasp_frame(
        obj.grasp_frame, bool(obj.markers), f"{where}: object.grasp_frame"
    )
    spec = ObjectSpec(
        shape=obj.shape,
        radius=obj.radius,
        size=tuple(obj.size),
        length=obj.length,
        mass=obj.mass,
        albedo=obj.albedo,
        motion=data["object"]["motion"],
        markers=tuple(tuple(m) for m in obj.markers),
        grasp_frame=grasp_frame,
        grasp_symmetry=symmetry,
    )
    approach = None
    if model.approach is not None:
        a = model.approach
        approach = Approach(a.speed, a.start, tuple(a.slowdowns))
    return Scenario(
        name=model.name if model.name is not None else path.stem,
        path=path,
        description=model.description,
        seed=model.seed,
        duration=model.duration,
        real_time_factor=model.real_time_factor,
        surface=surface,
        controller=model.controller,
        object=spec,
        motion=motion_of(obj.motion, path.parent, f"{where}: object.motion"),
        raw=data,
        approach=approach,
        home=None if model.home_deg is None else np.radians(model.home_deg),
    )


def _grasp_frame(cfg, has_markers: bool, where: str) -> tuple[np.ndarray | None, int]:
    """Return the 4x4 grasp frame of ``object.grasp_frame`` (or None) and its symmetry order."""
    if cfg is None:
        return None, 1
    if not has_markers:
        raise ScenarioError(
            f"{where}: needs object.markers: the hand can match the body's orientation only when"
            " the OPTOTRAK sees it"
        )
    T = np.eye(4)
    T[:3, :3] = rotations.exp(np.array(cfg.rotation))
    T[:3, 3] = cfg.xyz
    return T, 0 if cfg.symmetry == "axial" else cfg.symmetry


def load_scenario(path: Path | str) -> Scenario:
    """Read and validate a scenario file.

    Raises :class:`ScenarioError`.
    """
    path = Path(path).resolve()
    try:
        text = path.read_text()
    except OSError as exc:
        raise ScenarioError(f"cannot read scenario {path}: {exc.strerror or exc}") from exc
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ScenarioError(f"{path}: not valid YAML: {exc}") from exc
    return parse_scenario(data, path)
