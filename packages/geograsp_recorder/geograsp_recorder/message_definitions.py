"""Complete ``ros2msg`` message definitions, as rosbag2 stores them in MCAP schemas.

The top-level ``.msg`` text comes first; every type it depends on (recursively, each once) follows after
a line of 80 ``=`` and a line ``MSG: pkg/msg/Type`` (rosbag2's docs/message_definition_encoding.md).
The ``.msg`` files are read from ``share/<pkg>/msg/`` under the AMENT_PREFIX_PATH entries (the venv for a
pip install).
"""
from __future__ import annotations

import functools
import os
import re
import sys
from pathlib import Path

SEPARATOR = "=" * 80
PRIMITIVES = {"bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32", "uint32",
              "int64", "uint64", "string", "wstring"}
_CONSTANT = re.compile(r"^\s*\S+\s+\w+\s*=")
_FIELD = re.compile(r"^\s*([A-Za-z_][\w/]*)(?:<=\d+)?(?:\[[^\]]*\])?\s+[A-Za-z_]\w*")


class MessageDefinitionError(LookupError):
    """A message type's .msg file cannot be found."""


def _prefixes() -> list[Path]:
    entries = [Path(p) for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    entries.append(Path(sys.prefix))
    return entries


@functools.lru_cache(maxsize=None)
def msg_text(type_name: str) -> str:
    """Text of ``pkg/msg/Type`` (also accepts ``pkg/Type``)."""
    pkg, _, name = _split(type_name)
    for prefix in _prefixes():
        path = prefix / "share" / pkg / "msg" / f"{name}.msg"
        if path.is_file():
            return path.read_text()
    raise MessageDefinitionError(f"no .msg file for {type_name} under {[str(p) for p in _prefixes()]}")


def _split(type_name: str) -> tuple[str, str, str]:
    parts = type_name.split("/")
    if len(parts) == 3:
        return parts[0], parts[1], parts[2]
    if len(parts) == 2:
        return parts[0], "msg", parts[1]
    raise MessageDefinitionError(f"not a message type name: {type_name!r}")


def dependencies(type_name: str) -> list[str]:
    """Field types of ``type_name`` that are messages, as ``pkg/msg/Type``, in order of appearance."""
    pkg = _split(type_name)[0]
    out = []
    for line in msg_text(type_name).splitlines():
        line = line.split("#", 1)[0]
        if _CONSTANT.match(line):
            continue
        match = _FIELD.match(line)
        if not match:
            continue
        base = match.group(1)
        if base in PRIMITIVES:
            continue
        if base == "Header":
            full = "std_msgs/msg/Header"
        elif "/" in base:
            p, _, n = _split(base)
            full = f"{p}/msg/{n}"
        else:
            full = f"{pkg}/msg/{base}"
        if full not in out:
            out.append(full)
    return out


@functools.lru_cache(maxsize=None)
def complete_definition(type_name: str) -> str:
    """The rosbag2 ``ros2msg`` schema text of ``type_name`` (``pkg/msg/Type``)."""
    pkg, _, name = _split(type_name)
    top = f"{pkg}/msg/{name}"
    seen, order, stack = {top}, [], list(reversed(dependencies(top)))
    while stack:
        dep = stack.pop()
        if dep in seen:
            continue
        seen.add(dep)
        order.append(dep)
        stack.extend(reversed(dependencies(dep)))
    parts = [msg_text(top).rstrip("\n")]
    for dep in order:
        parts.append(f"{SEPARATOR}\nMSG: {dep}\n{msg_text(dep).rstrip(chr(10))}")
    return "\n".join(parts) + "\n"


@functools.lru_cache(maxsize=None)
def stamp_first(type_name: str) -> bool:
    """True when the serialized message starts with a time: its first field is a std_msgs/Header (whose
    first field is the stamp) or a builtin_interfaces/Time (rosgraph_msgs/Clock)."""
    try:
        text = msg_text(type_name)
    except MessageDefinitionError:
        return False
    for line in text.splitlines():
        line = line.split("#", 1)[0]
        if _CONSTANT.match(line):
            continue
        match = _FIELD.match(line)
        if match:
            return match.group(1) in ("Header", "std_msgs/Header", "std_msgs/msg/Header", "builtin_interfaces/Time",
                                      "builtin_interfaces/msg/Time", "time")
    return False
