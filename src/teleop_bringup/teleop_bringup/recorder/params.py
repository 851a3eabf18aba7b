"""The recorder's parameters checked, and its message types loaded (before any file exists).

Every bad value is a ValueError whose message names the parameter and the value; the
recorder node (recorder_node) raises them at start, so a bad parameter is a one-line error.
"""
from __future__ import annotations

import importlib

from teleop_bag.definitions import message_definition, type_hash
from teleop_bag.errors import MessageDefinitionNotFoundError
from teleop_bringup.view.builder import VIEW_MODES

DEFAULT_TYPE = "std_msgs/msg/Float64MultiArray"


def check_parameters(bag_path, topics: list[str], types: list[str], chunk_size,
                     flush_period, compression, durability, view_mode,
                     taps: list[str] = ()) -> list[str]:
    """ValueError on a bad recorder parameter; the topics' types (default filled in)."""
    if view_mode not in VIEW_MODES:
        raise ValueError("parameter 'view' must be one of %s, got %r"
                         % (", ".join(VIEW_MODES), view_mode))
    if durability not in ("volatile", "transient_local"):
        raise ValueError("parameter 'durability' must be volatile or transient_local, got %r"
                         % (durability,))
    if not isinstance(bag_path, str) or not bag_path.strip():
        raise ValueError("parameter 'bag_path' is required (a non-empty string)")
    if not topics:
        raise ValueError("parameter 'topics' must be a non-empty string array")
    if any(not t.strip() for t in topics):
        raise ValueError("parameter 'topics' contains an empty topic name: %r" % (topics,))
    if len(set(topics)) != len(topics):
        raise ValueError("parameter 'topics' has duplicates: %r" % (topics,))
    if types and len(types) != len(topics):
        raise ValueError("parameter 'types' must be empty or have one entry per topic "
                         "(%d topics, %d types)" % (len(topics), len(types)))
    if not isinstance(chunk_size, int) or chunk_size <= 0:
        raise ValueError("parameter 'chunk_size' must be a positive integer (bytes), got %r"
                         % (chunk_size,))
    if not isinstance(flush_period, (int, float)) or not flush_period > 0:
        raise ValueError("parameter 'flush_period' must be > 0 s, got %r"
                         % (flush_period,))
    if str(compression).lower() not in ("zstd", "lz4", "none", ""):
        raise ValueError("parameter 'compression' must be zstd, lz4 or none, got %r"
                         % (compression,))
    types = [t.strip() or DEFAULT_TYPE for t in types] or [DEFAULT_TYPE] * len(topics)
    strays = [t for t in taps if t not in topics]
    if strays:
        raise ValueError("parameter 'taps' names topic(s) not in 'topics': %r" % (strays,))
    if len(set(taps)) != len(taps):
        raise ValueError("parameter 'taps' has duplicates: %r" % (list(taps),))
    return types


def load_types(types: list[str]):
    """(message classes, definitions, type hashes) of the types; ValueError on a bad one."""
    classes, definitions, hashes = {}, {}, {}
    for type_name in set(types):
        classes[type_name] = _import_message_class(type_name)
        try:
            definitions[type_name] = message_definition(type_name)
        except MessageDefinitionNotFoundError as exc:
            raise ValueError("no message definition for %r: %s" % (type_name, exc)) from None
        try:
            hashes[type_name] = type_hash(type_name)
        except MessageDefinitionNotFoundError:
            hashes[type_name] = ""  # taken from the publishers at the first message
    return classes, definitions, hashes


def _import_message_class(type_name: str):
    parts = type_name.split("/")
    if len(parts) == 2:
        parts = [parts[0], "msg", parts[1]]
    if len(parts) != 3 or not all(parts):
        raise ValueError("invalid message type %r (expected pkg/msg/Type)" % type_name)
    package, namespace, name = parts
    try:
        module = importlib.import_module("%s.%s" % (package, namespace))
        return getattr(module, name)
    except (ImportError, AttributeError) as exc:
        raise ValueError("message type %r cannot be imported: %s" % (type_name, exc)) from None
