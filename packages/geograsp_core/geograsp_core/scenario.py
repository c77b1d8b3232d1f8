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
every section, the motion included. Errors are :class:`ScenarioError` naming the file and key.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from . import rotations
from .errors import ScenarioError
from .object_motion import Motion, motion_from_config
from .surfaces import GraspSurface, SurfaceError, parse_surface

__all__ = ["ScenarioError", "Scenario", "ObjectSpec", "load_scenario", "parse_scenario"]

CONTROLLERS = ("geometric-quintic", "geometric-cubic", "replan-cv", "replan-ca", "replan-ruckig")
SHAPES = ("ball", "box", "cylinder")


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

    @property
    def base_dir(self) -> Path:
        """Folder that relative paths in the scenario (e.g. a CSV motion) are resolved against."""
        return self.path.parent


def _number(
    data: dict,
    key: str,
    default: float,
    where: str,
    minimum: float | None = None,
    exclusive_min: bool = False,
) -> float:
    value = data.get(key, default)
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ScenarioError(f"{where}: '{key}' must be a number, got {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise ScenarioError(f"{where}: '{key}' must be finite, got {value}")
    if minimum is not None and (value <= minimum if exclusive_min else value < minimum):
        raise ScenarioError(
            f"{where}: '{key}' must be {'>' if exclusive_min else '>='} {minimum}, got {value}"
        )
    return value


def parse_scenario(data, path: Path) -> Scenario:
    where = str(path)
    if not isinstance(data, dict):
        raise ScenarioError(f"{where}: the top level must be a mapping of keys")
    known = {
        "name",
        "description",
        "seed",
        "duration",
        "real_time_factor",
        "grasp_surface",
        "controller",
        "object",
        "rates",
        "home_deg",
    }
    unknown = sorted(set(data) - known)
    if unknown:
        raise ScenarioError(f"{where}: unknown keys {unknown} (known: {sorted(known)})")
    for required in ("grasp_surface", "object"):
        if required not in data:
            raise ScenarioError(f"{where}: missing required key '{required}'")
    try:
        surface = parse_surface(data["grasp_surface"])
    except SurfaceError as exc:
        raise ScenarioError(f"{where}: {exc}") from exc
    controller = data.get("controller", "geometric-quintic")
    if controller not in CONTROLLERS:
        raise ScenarioError(
            f"{where}: controller {controller!r} is not one of {', '.join(CONTROLLERS)}"
        )
    seed = data.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ScenarioError(f"{where}: 'seed' must be a non-negative integer, got {seed!r}")
    obj = data["object"]
    if not isinstance(obj, dict):
        raise ScenarioError(f"{where}: 'object' must be a mapping")
    owhere = f"{where}: object"
    shape = obj.get("shape", "ball")
    if shape not in SHAPES:
        raise ScenarioError(f"{owhere}: shape {shape!r} is not one of {', '.join(SHAPES)}")
    size = obj.get("size", [0.08, 0.08, 0.08])
    if not (
        isinstance(size, list)
        and len(size) == 3
        and all(
            isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v > 0
            for v in size
        )
    ):
        raise ScenarioError(f"{owhere}: 'size' must be three positive lengths in m, got {size!r}")
    motion = obj.get("motion")
    if not isinstance(motion, dict) or "kind" not in motion:
        raise ScenarioError(f"{owhere}: 'motion' must be a mapping with a 'kind'")
    markers = obj.get("markers", [])
    if not (isinstance(markers, list) and all(_is_point(m) for m in markers)):
        raise ScenarioError(
            f"{owhere}: 'markers' must be a list of [x, y, z] positions in m, got {markers!r}"
        )
    grasp_frame, symmetry = _grasp_frame(
        obj.get("grasp_frame"), bool(markers), f"{owhere}.grasp_frame"
    )
    spec = ObjectSpec(
        shape=shape,
        radius=_number(obj, "radius", 0.0508, owhere, 0.0, exclusive_min=True),
        size=tuple(float(v) for v in size),
        length=_number(obj, "length", 0.15, owhere, 0.0, exclusive_min=True),
        mass=_number(obj, "mass", 0.1, owhere, 0.0, exclusive_min=True),
        albedo=_number(obj, "albedo", 1.0, owhere, 0.0, exclusive_min=True),
        motion=motion,
        markers=tuple(tuple(float(v) for v in m) for m in markers),
        grasp_frame=grasp_frame,
        grasp_symmetry=symmetry,
    )
    return Scenario(
        name=str(data.get("name", path.stem)),
        path=path,
        description=str(data.get("description", "")),
        seed=seed,
        duration=_number(data, "duration", 4.0, where, 0.0, exclusive_min=True),
        real_time_factor=_number(data, "real_time_factor", 1.0, where, 0.0, exclusive_min=True),
        surface=surface,
        controller=controller,
        object=spec,
        motion=motion_from_config(motion, path.parent, f"{owhere}.motion"),
        raw=data,
    )


def _is_point(value) -> bool:
    """Return whether ``value`` is a list of three finite numbers (not booleans)."""
    return (
        isinstance(value, list)
        and len(value) == 3
        and all(
            isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
            for v in value
        )
    )


def _grasp_frame(cfg, has_markers: bool, where: str) -> tuple[np.ndarray | None, int]:
    """Return the 4x4 grasp frame of ``object.grasp_frame`` (or None) and its symmetry order."""
    if cfg is None:
        return None, 1
    if not isinstance(cfg, dict) or set(cfg) - {"xyz", "rotation", "symmetry"}:
        raise ScenarioError(
            f"{where}: must be a mapping of 'xyz' (m), 'rotation' (rad) and 'symmetry'"
        )
    symmetry = cfg.get("symmetry", 1)
    if symmetry == "axial":
        symmetry = 0
    elif isinstance(symmetry, bool) or not isinstance(symmetry, int) or symmetry < 1:
        raise ScenarioError(
            f"{where}: 'symmetry' must be a positive integer (n-fold) or axial, got {symmetry!r}"
        )
    if not has_markers:
        raise ScenarioError(
            f"{where}: needs object.markers: the hand can match the body's orientation only when"
            " the OPTOTRAK sees it"
        )
    values = {}
    for key in ("xyz", "rotation"):
        v = cfg.get(key, [0.0, 0.0, 0.0])
        if not _is_point(v):
            raise ScenarioError(f"{where}: '{key}' must be three finite numbers, got {v!r}")
        values[key] = np.array(v, dtype=float)
    T = np.eye(4)
    T[:3, :3] = rotations.exp(values["rotation"])
    T[:3, 3] = values["xyz"]
    return T, symmetry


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
