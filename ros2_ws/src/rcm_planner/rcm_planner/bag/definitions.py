"""Message definitions and type hashes of installed interfaces as rosbag2 stores them; their
classes.

rosbag2 (Jazzy, LocalMessageDefinitionSource) puts in an MCAP schema of encoding `ros2msg` the
type's .msg file verbatim, then for every dependency not yet included (depth first, in sorted
order) a newline, a line of 80 '=', `MSG: pkg/Type` and that type's .msg file. Readers such as
Foxglove and mcap-ros2-support split the text on those lines.
"""

from __future__ import annotations

import importlib
import json
import re
from functools import cache
from pathlib import Path

from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

SEPARATOR = "=" * 80
# The field type at the start of a .msg line ("foo_msgs/Bar" in "foo_msgs/Bar[] bar"), as rosbag2
# matches it; comment lines start with '#' and never match.
_FIELD_TYPE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")
_PRIMITIVES = {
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
_TYPE_NAME = re.compile(r"^([a-zA-Z]\w*)/(?:msg/)?([a-zA-Z]\w*)$")


class DefinitionError(LookupError):
    """The definition of a message type is not installed (or its name is not `pkg/msg/Type`)."""


def _split(msgtype: str) -> tuple[str, str]:
    match = _TYPE_NAME.match(msgtype)
    if match is None:
        raise DefinitionError(f"not a message type name (pkg/msg/Type): {msgtype!r}")
    return match.group(1), match.group(2)


def _interface_file(msgtype: str, suffix: str) -> Path:
    package, name = _split(msgtype)
    try:
        share = Path(get_package_share_directory(package))
    except PackageNotFoundError:
        raise DefinitionError(f"{msgtype}: package {package!r} is not installed") from None
    path = share / "msg" / f"{name}{suffix}"
    if not path.is_file():
        raise DefinitionError(f"{msgtype}: no {path}")
    return path


@cache
def _msg_text(msgtype: str) -> str:
    return _interface_file(msgtype, ".msg").read_text()


def _dependencies(text: str, package: str) -> list[str]:
    names = {match.group(1) for match in _FIELD_TYPE.finditer(text)} - _PRIMITIVES
    return sorted(name if "/" in name else f"{package}/{name}" for name in names)


@cache
def message_definition(msgtype: str) -> str:
    """The full `ros2msg` text of `msgtype` ('pkg/msg/Type') with all its dependencies."""
    seen: set[str] = set()

    def expand(name: str) -> str:
        text = _msg_text(name)
        for dependency in _dependencies(text, _split(name)[0]):
            if dependency not in seen:
                seen.add(dependency)
                text += f"\n{SEPARATOR}\nMSG: {dependency}\n" + expand(dependency)
        return text

    return expand(msgtype)


@cache
def type_hash(msgtype: str) -> str:
    """The RIHS01 type hash of `msgtype` that rosidl generated (share/<pkg>/msg/<Type>.json)."""
    package, name = _split(msgtype)
    full_name = f"{package}/msg/{name}"
    path = _interface_file(msgtype, ".json")
    try:
        hashes = json.loads(path.read_text())["type_hashes"]
        return next(entry["hash_string"] for entry in hashes if entry["type_name"] == full_name)
    except (ValueError, KeyError, TypeError, StopIteration):
        raise DefinitionError(f"{msgtype}: no type hash in {path}") from None


def message_class(msgtype: str):
    """The generated Python class of `msgtype`."""
    package, name = _split(msgtype)
    try:
        return getattr(importlib.import_module(f"{package}.msg"), name)
    except ImportError as error:
        raise DefinitionError(f"{msgtype}: cannot import {package}.msg ({error})") from None
    except AttributeError:
        raise DefinitionError(f"{msgtype}: package {package} has no message {name}") from None
