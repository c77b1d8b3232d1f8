"""The scenario file's schema: every key at every depth, its type, range and default (pydantic).

One source for what a scenario may hold: :func:`validate_scenario` checks a parsed file against
:class:`ScenarioModel` and :func:`validate_motion` an ``object.motion`` mapping against the
motions' models. A key the schema does not know is an error naming its path and the nearest valid
name; a value of the wrong type or out of range names its path too (:class:`ScenarioError`, one
line per problem). Lengths in m, times in s, angles in rad (``home_deg`` in degrees), the base
frame.
"""

from __future__ import annotations

import difflib
import math
from typing import Annotated, Any, Literal, Union

from pydantic import (
    AfterValidator,
    BaseModel,
    ConfigDict,
    Field,
    ValidationError,
)

from .errors import ScenarioError

CONTROLLERS = ("geometric-quintic", "geometric-cubic", "replan-cv", "replan-ca", "replan-ruckig")
SHAPES = ("ball", "box", "cylinder")
MOTION_KINDS = (
    "parabola",
    "sinusoid",
    "conveyor",
    "drop",
    "handover",
    "csv",
    "waypoints",
    "circle",
)


def _finite(value: float) -> float:
    if not math.isfinite(value):
        raise ValueError("must be finite")
    return value


Number = Annotated[float, AfterValidator(_finite)]
Positive = Annotated[float, Field(gt=0), AfterValidator(_finite)]
NonNegative = Annotated[float, Field(ge=0), AfterValidator(_finite)]
Vector = Annotated[list[Number], Field(min_length=3, max_length=3)]
PositiveVector = Annotated[list[Positive], Field(min_length=3, max_length=3)]


class _Strict(BaseModel):
    """A mapping of the schema: no key it does not name, no value coerced from another type.

    (A string is not a number, nor a bool an integer.)
    """

    model_config = ConfigDict(extra="forbid", strict=True, frozen=True)


class Turning(_Strict):
    """A rotation at a constant rate on top of a motion: R(t) = Exp(omega u) R0."""

    rotation: Vector = [0.0, 0.0, 0.0]  # rotation vector at t = 0, rad
    angular_velocity: Vector  # rad/s, base frame
    start_time: NonNegative = 0.0  # s
    duration: NonNegative | None = None  # s; None: forever


class _Motion(_Strict):
    end_time: Number | None = None  # s: the script lets go here (None: never, or the kind's own)


class Parabola(_Motion):
    kind: Literal["parabola"]
    start: Vector
    velocity: Vector
    acceleration: Vector = [0.0, 0.0, -9.81]
    turning: Turning | None = None


class Sinusoid(_Motion):
    kind: Literal["sinusoid"]
    start: Vector
    velocity: Vector = [0.0, 0.0, 0.0]
    amplitude: Vector
    frequency: Positive  # Hz
    phase: Number = 0.0  # rad
    turning: Turning | None = None


class Conveyor(_Motion):
    kind: Literal["conveyor"]
    start: Vector
    velocity: Vector
    turning: Turning | None = None


class Drop(_Strict):
    kind: Literal["drop"]
    start: Vector
    release_time: NonNegative = 0.0  # s: held still until then, then it falls
    turning: Turning | None = None


class Handover(_Motion):
    kind: Literal["handover"]
    start: Vector
    end: Vector
    duration: Positive  # s of the minimum-jerk reach
    start_time: NonNegative = 0.0
    tremor_amplitude: Vector = [0.0, 0.0, 0.0]  # m
    tremor_frequency: Positive = 10.0  # Hz
    tremor_phase: Vector = [0.0, 0.0, 0.0]  # rad
    turning: Turning | None = None


def _no_turning(value):
    if value is not None:
        raise ValueError("is not for a csv replay: it turns by its qx,qy,qz,qw columns")
    return value


class Csv(_Motion):
    kind: Literal["csv"]
    file: Annotated[str, Field(min_length=1)]  # relative to the scenario file
    turning: Annotated[Any, AfterValidator(_no_turning)] = None


class Waypoints(_Motion):
    """Along a path of straight pieces between ``points``, corners rounded to ``corner_radius``."""

    kind: Literal["waypoints"]
    points: Annotated[list[Vector], Field(min_length=2)]
    speed: Positive  # m/s at the start
    end_speed: Positive | None = None  # m/s at the end (None: the start's); linear in distance
    corner_radius: NonNegative = 0.0  # m
    start_time: NonNegative = 0.0  # s waiting at the first point
    turning: Turning | None = None


class Circle(_Motion):
    """Round a circle at a constant speed."""

    kind: Literal["circle"]
    centre: Vector
    radius: Positive
    speed: Annotated[float, AfterValidator(_finite)]  # m/s; the sign is the way round the normal
    normal: Vector = [0.0, 0.0, 1.0]
    start_angle: Number = 0.0  # rad
    start_time: NonNegative = 0.0
    turning: Turning | None = None


Motion = Annotated[
    Union[Parabola, Sinusoid, Conveyor, Drop, Handover, Csv, Waypoints, Circle],
    Field(discriminator="kind"),
]


def _symmetry(value):
    if value == "axial" or (isinstance(value, int) and not isinstance(value, bool) and value >= 1):
        return value
    raise ValueError("must be a positive integer (n-fold) or axial")


class GraspFrame(_Strict):
    """Where the hand holds a body: a point (object frame) and the hand's frame there."""

    xyz: Vector = [0.0, 0.0, 0.0]  # m
    rotation: Vector = [0.0, 0.0, 0.0]  # rotation vector, rad
    symmetry: Annotated[Any, AfterValidator(_symmetry)] = 1


class ObjectModel(_Strict):
    shape: Literal["ball", "box", "cylinder"] = "ball"
    radius: Positive = 0.0508  # m (ball, cylinder)
    size: PositiveVector = [0.08, 0.08, 0.08]  # m (box)
    length: Positive = 0.15  # m (cylinder)
    mass: Positive = 0.1  # kg
    albedo: Positive = 1.0  # IR reflectance relative to the calibration ball
    markers: list[Vector] = []  # OPTOTRAK markers besides the stick's, object frame, m
    grasp_frame: GraspFrame | None = None
    motion: Motion


class ApproachModel(_Strict):
    """The controller moves the grasp surface onto the object (:class:`surfaces.Approach`)."""

    speed: Annotated[float, Field(gt=0, le=5.0), AfterValidator(_finite)]  # m/s
    start: Literal["hand", "surface"] = "hand"
    slowdowns: Annotated[
        list[Annotated[float, Field(gt=0, le=1.0)]], Field(min_length=1)
    ] = [1.0, 0.7, 0.5]


class ScenarioModel(_Strict):
    name: str | None = None  # default: the file's name
    description: str = ""
    seed: Annotated[int, Field(ge=0)] = 0
    duration: Positive = 4.0  # simulated s
    real_time_factor: Positive = 1.0
    grasp_surface: str  # plane:NX,NY,NZ,OFFSET or sphere:CX,CY,CZ,R
    controller: Literal[CONTROLLERS] = "geometric-quintic"  # type: ignore[valid-type]
    object: ObjectModel
    approach: ApproachModel | None = None
    home_deg: Annotated[list[Number], Field(min_length=7, max_length=7)] | None = None


def validate_scenario(data: Any, where: str) -> ScenarioModel:
    """Check a parsed scenario file (``where``: its name); return the validated model.

    Raises ScenarioError.
    """
    if not isinstance(data, dict):
        raise ScenarioError(f"{where}: the top level must be a mapping of keys")
    return _validated(ScenarioModel, data, f"{where}: ", "", "")


def validate_motion(data: Any, where: str = "object.motion") -> BaseModel:
    """Check an ``object.motion`` mapping alone; return its model.

    ``where`` is its key path, after a context if any ("s.yaml: object.motion"). Raises
    ScenarioError.
    """
    prefix = where.rsplit(": ", 1)[-1]
    context = where[: len(where) - len(prefix)]
    if not isinstance(data, dict):
        raise ScenarioError(f"{context}'{prefix}' must be a mapping")
    return _validated(_MotionHolder, {"motion": data}, context, "motion", prefix).motion


class _MotionHolder(_Strict):
    motion: Motion


def _validated(model: type[BaseModel], data: dict, context: str, root: str, prefix: str):
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        problems = [_problem(model, error, root, prefix) for error in exc.errors()]
        raise ScenarioError(context + "; ".join(dict.fromkeys(problems))) from None


_EXPECTED = {
    "float_type": "must be a number",
    "float_parsing": "must be a number",
    "int_type": "must be an integer",
    "int_parsing": "must be an integer",
    "int_from_float": "must be an integer",
    "string_type": "must be a string",
    "list_type": "must be a list",
    "dict_type": "must be a mapping",
    "model_type": "must be a mapping",
    "model_attributes_type": "must be a mapping",
}


def _problem(model: type[BaseModel], error: dict, root: str, prefix: str) -> str:
    """Return one validation error as a sentence naming the key's path."""
    loc = list(error["loc"])
    current: Any = model
    if root and loc and loc[0] == root:  # the error's path starts below the root key
        loc = loc[1:]
        current = _model_of(model, root)
    path: list[str] = [prefix] if prefix else []
    names: list[str] = list(_fields(current))  # the keys valid where the error is
    for part in loc:
        if isinstance(part, int):  # a list's item
            path[-1] = f"{path[-1]}[{part}]"
            continue
        if current is _MOTIONS:  # a motion's kind, as pydantic names the union's member
            current = MOTION_MODELS.get(part)
            continue
        names = list(_fields(current))
        path.append(str(part))
        current = _model_of(current, part)
    key = ".".join(path)
    kind, ctx, value = error["type"], error.get("ctx", {}), error.get("input")
    if kind == "extra_forbidden":
        parent, name = ".".join(path[:-1]), path[-1]
        near = difflib.get_close_matches(name, names, n=1, cutoff=0.6)
        hint = f" (did you mean '{near[0]}'?)" if near else f" (known: {', '.join(names)})"
        return f"{parent + ': ' if parent else ''}unknown key '{name}'{hint}"
    if kind == "missing":
        return f"missing required key '{key}'"
    if kind == "union_tag_invalid":
        return f"'{key}': unknown kind {value.get('kind')!r} ({', '.join(MOTION_KINDS)})"
    if kind == "union_tag_not_found":
        return f"'{key}' needs a 'kind' ({', '.join(MOTION_KINDS)})"
    if kind == "literal_error":
        text = f"must be one of {ctx['expected']}"
    elif kind in ("greater_than", "greater_than_equal", "less_than", "less_than_equal"):
        op = {"greater_than": ">", "greater_than_equal": ">=", "less_than": "<"}.get(kind, "<=")
        bound = next(v for k, v in ctx.items() if k in ("gt", "ge", "lt", "le"))
        text = f"must be {op} {bound}"
    elif kind in ("too_short", "too_long"):
        low, high = ctx.get("min_length"), ctx.get("max_length")
        if low is not None and low == high:
            text = f"must hold {low} items"
        elif kind == "too_short":
            text = f"must hold at least {ctx.get('min_length')} items"
        else:
            text = f"must hold at most {ctx.get('max_length')} items"
    elif kind in _EXPECTED:
        text = _EXPECTED[kind]
    else:
        text = error["msg"].replace("Value error, ", "")
    return f"'{key}' {text}, got {value!r}"


MOTION_MODELS = {
    "parabola": Parabola,
    "sinusoid": Sinusoid,
    "conveyor": Conveyor,
    "drop": Drop,
    "handover": Handover,
    "csv": Csv,
    "waypoints": Waypoints,
    "circle": Circle,
}
_MOTIONS = object()  # where the path enters the motions' union


def _fields(model) -> dict:
    """Return a model's fields ({} for anything else)."""
    return model.model_fields if isinstance(model, type) and issubclass(model, BaseModel) else {}


def _model_of(model, key: str):
    """Return the model held under ``key`` of ``model``: a model, _MOTIONS, or None."""
    import typing

    field = _fields(model).get(key)
    if field is None:
        return None
    pending = [field.annotation]
    found = []
    while pending:
        annotation = pending.pop()
        if isinstance(annotation, type) and issubclass(annotation, BaseModel):
            found.append(annotation)
        else:
            pending.extend(typing.get_args(annotation))
    if len(found) > 1:
        return _MOTIONS
    return found[0] if found else None
