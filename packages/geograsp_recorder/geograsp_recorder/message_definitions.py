"""Complete ``ros2msg`` message definitions, as rosbag2 stores them in MCAP schemas.

The text is what rosbag2's ``LocalMessageDefinitionSource`` writes
(docs/message_definition_encoding.md): the top-level ``.msg`` file as it is, then each type it
depends on, once, depth first and in sorted order of the names, each after a newline, a line of 80
``=`` and a line ``MSG: <name>``, where the name is spelled as the field spells it
(``std_msgs/Header``; ``grasp_msgs/MarkerSample`` for a field ``MarkerSample`` of a grasp_msgs
type). Readers match those names against the fields' types, so the spelling matters (Foxglove's
parser rejects ``MSG: std_msgs/msg/Header`` for a field ``std_msgs/Header``). The ``.msg`` files
are read from ``share/<pkg>/msg/`` under the AMENT_PREFIX_PATH entries (the venv for a pip
install).
"""

from __future__ import annotations

import functools
import importlib
import os
import re
import sys
from pathlib import Path

SEPARATOR = "=" * 80
PRIMITIVES = {
    "bool",
    "byte",
    "char",
    "float32",
    "float64",
    "int8",
    "uint8",
    "int16",
    "uint16",
    "int32",
    "uint32",
    "int64",
    "uint64",
    "string",
    "wstring",
}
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
    raise MessageDefinitionError(
        f"no .msg file for {type_name} under {[str(p) for p in _prefixes()]}"
    )


def _split(type_name: str) -> tuple[str, str, str]:
    parts = type_name.split("/")
    if len(parts) == 3:
        return parts[0], parts[1], parts[2]
    if len(parts) == 2:
        return parts[0], "msg", parts[1]
    raise MessageDefinitionError(f"not a message type name: {type_name!r}")


def dependencies(type_name: str) -> list[str]:
    """Return the message types the fields of ``type_name`` use, as rosbag2 names them.

    Sorted; ``pkg/Type`` as the field writes it, and a package-relative ``Type`` as ``pkg/Type`` of
    ``type_name``'s package.
    """
    pkg = _split(type_name)[0]
    out = set()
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
            out.add("std_msgs/Header")
        elif "/" in base:
            out.add(base)
        else:
            out.add(f"{pkg}/{base}")
    return sorted(out)


@functools.lru_cache(maxsize=None)
def complete_definition(type_name: str) -> str:
    """Return the rosbag2 ``ros2msg`` schema text of ``type_name`` (``pkg/msg/Type``)."""
    seen: set[str] = set()

    def text_with_dependencies(name: str) -> str:
        text = msg_text(name)
        for dep in dependencies(name):
            if dep not in seen:
                seen.add(dep)
                text += f"\n{SEPARATOR}\nMSG: {dep}\n" + text_with_dependencies(dep)
        return text

    return text_with_dependencies(type_name)


_OLD_DELIMITER = re.compile(
    r"^MSG: ([A-Za-z][A-Za-z0-9_]*)/msg/([A-Za-z][A-Za-z0-9_]*)[ \t]*$", re.M
)


def repair_definition(text: str) -> str:
    """Rename the old ``MSG: pkg/msg/Type`` delimiters of a schema text as rosbag2 spells them.

    A ``ros2msg`` schema text with ``MSG: pkg/msg/Type`` delimiters (as geograsp wrote them before
    it followed rosbag2) renamed ``MSG: pkg/Type``, the spelling the fields use; other text
    unchanged.
    """
    return _OLD_DELIMITER.sub(r"MSG: \1/\2", text)


@functools.lru_cache(maxsize=None)
def stamp_first(type_name: str) -> bool:
    """Return True when the serialized message starts with a time.

    Its first field is a std_msgs/Header (whose first field is the stamp) or a
    builtin_interfaces/Time (rosgraph_msgs/Clock).
    """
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
            return match.group(1) in (
                "Header",
                "std_msgs/Header",
                "std_msgs/msg/Header",
                "builtin_interfaces/Time",
                "builtin_interfaces/msg/Time",
                "time",
            )
    return False


def message_class(type_name: str):
    """Return the Python class of ``pkg/msg/Type`` (rosidl_runtime_py has no pip wheel)."""
    pkg, kind, name = type_name.split("/")
    return getattr(importlib.import_module(f"{pkg}.{kind}"), name)


def message_type(type_name: str) -> tuple[type, str]:
    """Return the Python class of ``pkg/msg/Type`` and its rosbag2 schema text.

    MessageDefinitionError when either cannot be had: no such package, module or type, a name
    not of the form ``pkg/msg/Type``, or no definition.
    """
    try:
        return message_class(type_name), complete_definition(type_name)
    except (AttributeError, ModuleNotFoundError, ValueError) as exc:
        raise MessageDefinitionError(str(exc)) from exc
