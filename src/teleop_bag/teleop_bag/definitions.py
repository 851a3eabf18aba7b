"""ROS 2 message definitions and type hashes, found like rosbag2 finds them: the .msg files
(and their dependencies, concatenated as ros2msg schemas) and the type-description JSON files
of the installed interface packages. No ROS runtime is imported."""
from __future__ import annotations

import importlib.util
import json
import os
import re
import sys
from pathlib import Path

from .errors import MessageDefinitionNotFoundError

__all__ = ["message_definition", "package_share_directory", "type_hash"]

_SEPARATOR = "=" * 80 + "\n"

# Same regex as rosbag2's LocalMessageDefinitionSource: the first word of a
# line (optionally followed by an array suffix) is a field type.  Python's
# ``^`` without MULTILINE matches only at the start, like std::regex's.
_MSG_FIELD_TYPE_RE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")
_PRIMITIVE_TYPES = frozenset({
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16",
    "uint16", "int32", "uint32", "int64", "uint64", "string", "wstring",
})
_ROS_NAME = r"[a-zA-Z][a-zA-Z0-9_]*"
_TYPE_NAME_RE = re.compile(r"^(%s)/(?:(%s)/)?(%s)$" % (_ROS_NAME, _ROS_NAME, _ROS_NAME))

# --------------------------------------------------------------------------
# Finding interface files
# --------------------------------------------------------------------------

def _split_type_name(type_name: str) -> tuple[str, str, str]:
    match = _TYPE_NAME_RE.match(type_name)
    if not match:
        raise ValueError(
            "invalid ROS message type name %r (expected pkg/msg/Type or pkg/Type)" % type_name)
    package, namespace, name = match.group(1), match.group(2) or "msg", match.group(3)
    return package, namespace, name


def _prefix_candidates(package: str) -> list[Path]:
    """Install prefixes that may hold ``share/<package>`` without AMENT_PREFIX_PATH.

    The ROS 2 PyPI wheels install the ament index and ``share/<pkg>`` under the
    interpreter prefix but do not set AMENT_PREFIX_PATH; so look at
    ``sys.prefix`` and at the parents of the package's Python module.
    """
    out: list[Path] = []
    for prefix in (sys.prefix, sys.base_prefix, sys.exec_prefix):
        out.append(Path(prefix))
    try:
        spec = importlib.util.find_spec(package)
    except (ImportError, ValueError):
        spec = None
    if spec is not None:
        locations = list(spec.submodule_search_locations or [])
        if spec.origin and spec.origin not in ("built-in", "frozen"):
            locations.append(os.path.dirname(spec.origin))
        for loc in locations:
            out.extend(Path(loc).resolve().parents)
    seen = set()
    unique = []
    for p in out:
        if p not in seen:
            seen.add(p)
            unique.append(p)
    return unique


def package_share_directory(package: str) -> Path:
    """Return ``share/<package>``: via ament_index_python, else next to the install.

    Raises MessageDefinitionNotFoundError (with the places looked at) if none.
    """
    tried: list[str] = []
    try:
        from ament_index_python.packages import (  # noqa: PLC0415 (optional dependency)
            PackageNotFoundError, get_package_share_directory)
    except ImportError:
        tried.append("ament_index_python (not installed)")
    else:
        try:
            return Path(get_package_share_directory(package))
        except PackageNotFoundError:
            tried.append("ament index on AMENT_PREFIX_PATH=%r (package not found)"
                         % os.environ.get("AMENT_PREFIX_PATH", ""))
        except (OSError, ValueError) as exc:  # AMENT_PREFIX_PATH unset
            tried.append("ament index (%s)" % exc)
    for prefix in _prefix_candidates(package):
        marker = prefix / "share" / "ament_index" / "resource_index" / "packages" / package
        share = prefix / "share" / package
        if marker.is_file() and share.is_dir():
            return share
        tried.append(str(marker))
    raise MessageDefinitionNotFoundError(
        "ROS package %r not found; looked in: %s" % (package, "; ".join(tried)))


def _interface_file(type_name: str, extension: str) -> Path:
    package, namespace, name = _split_type_name(type_name)
    share = package_share_directory(package)
    path = share / namespace / (name + extension)
    if not path.is_file():
        raise MessageDefinitionNotFoundError(
            "no %s file for %r: %s does not exist" % (extension, type_name, path))
    return path


def _msg_dependencies(text: str, package: str) -> list[str]:
    deps = set()
    for match in _MSG_FIELD_TYPE_RE.finditer(text):
        field_type = match.group(1)
        if field_type in _PRIMITIVE_TYPES:
            continue
        deps.add(field_type if "/" in field_type else package + "/" + field_type)
    return sorted(deps)  # std::set order, as rosbag2


def message_definition(type_name: str) -> str:
    """Concatenated ``ros2msg`` definition of ``type_name`` as rosbag2 stores it.

    ``type_name`` is ``pkg/msg/Type`` (or ``pkg/Type``).  The .msg files are
    found through the ament index (see package_share_directory).  Raises
    MessageDefinitionNotFoundError if the type or one of its dependencies has
    no .msg file.
    """
    seen: set = set()
    cache: dict[str, str] = {}

    def load(name: str) -> str:
        if name not in cache:
            try:
                cache[name] = _interface_file(name, ".msg").read_text(encoding="utf-8")
            except MessageDefinitionNotFoundError as exc:
                if name == type_name:
                    raise
                raise MessageDefinitionNotFoundError(
                    "%s (dependency of %r)" % (exc, type_name)) from None
        return cache[name]

    def append(name: str, depth: int) -> str:
        if depth <= 0:
            raise MessageDefinitionNotFoundError(
                "max recursion depth reached resolving the definition of %r" % type_name)
        text = load(name)
        package = _split_type_name(name)[0]
        result = text
        for dep in _msg_dependencies(text, package):
            if dep in seen:
                continue
            seen.add(dep)
            result += "\n" + _SEPARATOR + "MSG: " + dep + "\n" + append(dep, depth - 1)
        return result

    _split_type_name(type_name)  # validate early, ValueError on nonsense
    return append(type_name, 50)


def type_hash(type_name: str) -> str:
    """``RIHS01_...`` type hash of ``type_name`` from the installed type description JSON.

    rosidl installs ``share/<pkg>/msg/<Type>.json`` next to the .msg; its
    ``type_hashes`` list holds the hash that publishers advertise.  Raises
    MessageDefinitionNotFoundError if the file or the entry is missing.
    """
    package, namespace, name = _split_type_name(type_name)
    full_name = "%s/%s/%s" % (package, namespace, name)
    path = _interface_file(type_name, ".json")
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise MessageDefinitionNotFoundError("cannot read %s: %s" % (path, exc)) from None
    for entry in doc.get("type_hashes", ()):
        if entry.get("type_name") == full_name and entry.get("hash_string"):
            return str(entry["hash_string"])
    raise MessageDefinitionNotFoundError("no type hash for %r in %s" % (full_name, path))


