"""Declare ROS parameters once, with descriptions, units and ranges, and refuse bad values.

A node lists its parameters as :class:`ParamSpec` and calls :func:`declare_parameters`; values from
``config/*.yaml`` (``ros__parameters``) or ``--ros-args -p`` are validated at start-up (a bad value
raises :class:`ParameterError` naming it) and at runtime (the change is refused with a reason and
the old value kept). Non-finite floats are always refused.
"""

from __future__ import annotations

import difflib

import math
from dataclasses import dataclass
from typing import Any, Callable

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.exceptions import InvalidParameterTypeException
from rclpy.node import Node
from rclpy.parameter import Parameter

from geograsp_core.config_fields import parameter_fields
from geograsp_core.errors import GeograspError

_EMPTY_ARRAY_TYPES = {
    str: Parameter.Type.STRING_ARRAY,
    float: Parameter.Type.DOUBLE_ARRAY,
    int: Parameter.Type.INTEGER_ARRAY,
}


class ParameterError(GeograspError):
    """A parameter value is invalid; the message names the parameter and the rule it breaks."""


@dataclass(frozen=True)
class ParamSpec:
    name: str
    default: Any
    description: str
    unit: str = ""
    min_value: float | None = None
    max_value: float | None = None
    read_only: bool = True  # most parameters shape the node at start-up
    choices: tuple[str, ...] = ()
    item_type: type | None = (
        None  # element type of a list parameter whose default is empty (str or float)
    )

    def descriptor(self) -> ParameterDescriptor:
        text = self.description + (f" [{self.unit}]" if self.unit else "")
        if self.choices:
            text += f" (one of: {', '.join(self.choices)})"
        desc = ParameterDescriptor(name=self.name, description=text, read_only=self.read_only)
        if self.min_value is not None and self.max_value is not None:
            if isinstance(self.default, bool):
                pass
            elif isinstance(self.default, int):
                desc.integer_range = [
                    IntegerRange(
                        from_value=int(self.min_value), to_value=int(self.max_value), step=0
                    )
                ]
            elif isinstance(self.default, float):
                desc.floating_point_range = [
                    FloatingPointRange(
                        from_value=float(self.min_value), to_value=float(self.max_value), step=0.0
                    )
                ]
        return desc

    def check(self, value: Any) -> str | None:
        """Return the reason ``value`` is invalid, or None."""
        expected = type(self.default)
        if expected is float and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        if expected is bool and not isinstance(value, bool):
            return f"{self.name}: expected a boolean, got {value!r}"
        if expected in (int, float) and (
            isinstance(value, bool) or not isinstance(value, (int, float))
        ):
            return f"{self.name}: expected a number, got {value!r}"
        if expected is str and not isinstance(value, str):
            return f"{self.name}: expected a string, got {value!r}"
        if isinstance(self.default, (list, tuple)):
            if not isinstance(value, (list, tuple)):
                return f"{self.name}: expected a list, got {value!r}"
            items = list(value)
            if self.item_type is not None and not all(
                isinstance(v, self.item_type)
                or (self.item_type is float and isinstance(v, int) and not isinstance(v, bool))
                for v in items
            ):
                return f"{self.name}: expected a list of {self.item_type.__name__}, got {value!r}"
        elif isinstance(value, (int, float)) and not isinstance(value, bool):
            items = [value]
        else:
            items = []
        for item in items:
            if isinstance(item, float) and not math.isfinite(item):
                return f"{self.name}: value must be finite, got {item}"
            if (
                self.min_value is not None
                and isinstance(item, (int, float))
                and item < self.min_value
            ):
                limit = f"{self.min_value} {self.unit}".rstrip()
                return f"{self.name}: {item} is below the minimum {limit}"
            if (
                self.max_value is not None
                and isinstance(item, (int, float))
                and item > self.max_value
            ):
                limit = f"{self.max_value} {self.unit}".rstrip()
                return f"{self.name}: {item} is above the maximum {limit}"
        if self.choices and value not in self.choices:
            return f"{self.name}: {value!r} is not one of {', '.join(self.choices)}"
        return None


def specs_of(config_class) -> list[ParamSpec]:
    """Return the parameter declarations of the fields of ``config_class``.

    The fields made with :func:`geograsp_core.config_fields.parameter`, with their defaults,
    units, ranges and runtime flags.
    """
    return [
        ParamSpec(
            name,
            default,
            info.description,
            info.unit,
            info.min_value,
            info.max_value,
            read_only=info.read_only,
        )
        for name, default, info in parameter_fields(config_class)
    ]


# parameters every rclpy node takes from ROS itself (not a node's own)
ROS_PARAMETER_PREFIXES = ("use_sim_time", "qos_overrides.", "start_type_description_service")


def declare_parameters(
    node: Node, specs: list[ParamSpec], on_change: Callable[[dict[str, Any]], None] | None = None
) -> dict[str, Any]:
    """Declare ``specs`` on ``node``, validate the start-up values and install the runtime check.

    Returns ``{name: value}``. ``on_change`` receives accepted runtime changes. Raises
    ParameterError.
    """
    by_name = {spec.name: spec for spec in specs}
    unknown = sorted(
        name
        for name in getattr(node, "_parameter_overrides", {})
        if name not in by_name and not name.startswith(ROS_PARAMETER_PREFIXES)
    )
    if unknown:
        hints = []
        for name in unknown:
            close = difflib.get_close_matches(name, list(by_name), n=1)
            hints.append(f"{name!r}" + (f" (did you mean {close[0]!r}?)" if close else ""))
        raise ParameterError(
            f"node '{node.get_name()}' has no parameter {', '.join(hints)}; its parameters:"
            f" {', '.join(sorted(by_name))}"
        )
    values: dict[str, Any] = {}
    for spec in specs:
        default = list(spec.default) if isinstance(spec.default, tuple) else spec.default
        if isinstance(default, list) and not default and spec.item_type is not None:
            # an empty list has no ROS type of its own: declare the array type, unset unless
            # overridden
            default = _EMPTY_ARRAY_TYPES[spec.item_type]
        try:
            param = node.declare_parameter(
                spec.name, default, spec.descriptor(), ignore_override=False
            )
        except InvalidParameterTypeException as exc:
            param = _declare_with_coerced_override(node, spec, default, exc)
        value = param.value
        if value is None and isinstance(spec.default, (list, tuple)):
            value = []
        if (
            isinstance(spec.default, float)
            and isinstance(value, int)
            and not isinstance(value, bool)
        ):
            value = float(value)
        reason = spec.check(value)
        if reason is not None:
            raise ParameterError(
                f"invalid start-up parameter of node '{node.get_name()}': {reason}"
            )
        values[spec.name] = value

    def validate(params: list[Parameter]) -> SetParametersResult:
        accepted = {}
        for param in params:
            spec = by_name.get(param.name)
            if spec is None:
                continue
            reason = spec.check(param.value)
            if reason is not None:
                return SetParametersResult(successful=False, reason=reason)
            accepted[param.name] = param.value
        values.update(accepted)
        if on_change is not None and accepted:
            on_change(accepted)
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(validate)
    return values


def _declare_with_coerced_override(
    node: Node, spec: ParamSpec, default: Any, error: InvalidParameterTypeException
) -> Parameter:
    """Declare a parameter whose override has the wrong type.

    An integer for a float parameter (``control_rate:=1000``) is taken as that float; anything else
    is refused naming the parameter. The overrides live in rclpy's Node (``_parameter_overrides``,
    no public accessor in Jazzy); without it the type error is reported.
    """
    overrides = getattr(node, "_parameter_overrides", None)
    given = overrides.get(spec.name) if isinstance(overrides, dict) else None
    if (
        isinstance(spec.default, float)
        and given is not None
        and given.type_ == Parameter.Type.INTEGER
    ):
        overrides[spec.name] = Parameter(spec.name, Parameter.Type.DOUBLE, float(given.value))
        return node.declare_parameter(spec.name, default, spec.descriptor(), ignore_override=False)
    value = given.value if given is not None else "?"
    raise ParameterError(
        f"invalid start-up parameter of node '{node.get_name()}': {spec.name}: expected "
        f"{type(spec.default).__name__}, got {value!r}"
    ) from error
