"""Configuration fields that are also node parameters: declared once, on the config dataclass.

A field made with :func:`parameter` carries, besides its default, what a ROS node needs to declare
it: a description, the unit, the range and whether it may change at runtime. The node builds its
parameter declarations from the dataclass (``geograsp_ros.parameters.specs_of``) and the config
back from the values, so a parameter has one source; code without ROS (the in-process trials) reads
the same fields.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

PARAMETER_KEY = "geograsp.parameter"


@dataclass(frozen=True)
class ParameterInfo:
    """How a config field is declared as a node parameter."""

    description: str
    unit: str = ""
    min_value: float | None = None
    max_value: float | None = None
    read_only: bool = True  # False: the node applies a change at runtime


def parameter(
    default: Any,
    description: str,
    unit: str = "",
    min_value: float | None = None,
    max_value: float | None = None,
    read_only: bool = True,
) -> Any:
    """Return a dataclass field with ``default`` that a node declares as a parameter.

    ``unit``, inclusive range.
    """
    info = ParameterInfo(description, unit, min_value, max_value, read_only)
    return dataclasses.field(default=default, metadata={PARAMETER_KEY: info})


def parameter_fields(cls) -> list[tuple[str, Any, ParameterInfo]]:
    """Name, default and info of every parameter field of the dataclass ``cls``.

    The fields made with :func:`parameter`, as (name, default, info) in their order.
    """
    return [
        (f.name, f.default, f.metadata[PARAMETER_KEY])
        for f in dataclasses.fields(cls)
        if PARAMETER_KEY in f.metadata
    ]
