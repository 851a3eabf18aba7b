"""What rosbag2 (Jazzy) writes about a bag besides the messages: the QoS YAML of a channel's
``offered_qos_profiles`` and the bag metadata document of the ``rosbag2`` metadata record
(metadata version 9)."""

from __future__ import annotations

import json
from typing import Any
from collections.abc import Mapping, Sequence

__all__ = ["MESSAGE_ENCODING", "ROSBAG2_METADATA_VERSION", "QosDict", "dump_yaml",
           "qos_profiles_yaml", "rosbag2_metadata"]

MESSAGE_ENCODING = "cdr"
# rosbag2 metadata format version written by Jazzy.
ROSBAG2_METADATA_VERSION = 9

# an infinite rmw duration (rosbag2 writes it so)
_INFINITE = {"sec": 9223372036, "nsec": 854775807}


# --------------------------------------------------------------------------
# QoS YAML (rosbag2_storage::serialize_rclcpp_qos_vector, metadata v9)
# --------------------------------------------------------------------------

QosDict = Mapping[str, Any]


def _time_dict(value: Any) -> dict[str, int]:
    if value is None:
        return dict(_INFINITE)
    if isinstance(value, Mapping):
        return {"sec": int(value["sec"]), "nsec": int(value["nsec"])}
    ns = int(value)  # nanoseconds
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def _normalise_qos(profile: QosDict) -> dict[str, Any]:
    return {
        "history": str(profile.get("history", "unknown")),
        "depth": int(profile.get("depth", 0)),
        "reliability": str(profile.get("reliability", "reliable")),
        "durability": str(profile.get("durability", "volatile")),
        "deadline": _time_dict(profile.get("deadline")),
        "lifespan": _time_dict(profile.get("lifespan")),
        "liveliness": str(profile.get("liveliness", "automatic")),
        "liveliness_lease_duration": _time_dict(profile.get("liveliness_lease_duration")),
        "avoid_ros_namespace_conventions": bool(
            profile.get("avoid_ros_namespace_conventions", False)),
    }


def qos_profiles_yaml(profiles: Sequence[QosDict]) -> str:
    """Serialize QoS profiles like rosbag2 (yaml-cpp block style, no final newline).

    Parameters
    ----------
    profiles : sequence of mapping
        Each with the rosbag2 keys: history, depth, reliability, durability, liveliness
        as rmw strings (``keep_all``, ``reliable``, ``volatile``, ``automatic``,
        ``unknown``...), deadline, lifespan, liveliness_lease_duration as
        ``{'sec', 'nsec'}`` or integer nanoseconds (None = infinite),
        avoid_ros_namespace_conventions as bool.

    Returns
    -------
    str
        The YAML text (``[]`` for no profile).
    """
    if not profiles:
        return "[]"
    lines: list[str] = []
    for profile in profiles:
        p = _normalise_qos(profile)
        first = True
        for key, value in p.items():
            lead = "- " if first else "  "
            first = False
            if isinstance(value, dict):
                lines.append("%s%s:" % (lead, key))
                lines.append("    sec: %d" % value["sec"])
                lines.append("    nsec: %d" % value["nsec"])
            elif isinstance(value, bool):
                lines.append("%s%s: %s" % (lead, key, "true" if value else "false"))
            else:
                lines.append("%s%s: %s" % (lead, key, value))
    return "\n".join(lines)


# --------------------------------------------------------------------------
# The bag metadata document (rosbag2_storage::MetadataIo, version 9)
# --------------------------------------------------------------------------

def rosbag2_metadata(name: str, first_ns: int | None, last_ns: int | None,
                     topics: Sequence[tuple[Mapping[str, Any], int]], *, ros_distro: str,
                     custom_data: Mapping[str, str] | None = None) -> dict[str, Any]:
    """The metadata document of a one-file bag, as rosbag2 writes it at the end.

    Parameters
    ----------
    name : str
        The file name (``relative_file_paths``).
    first_ns, last_ns : int or None
        Log times of the first and last message (None: no message).
    topics : sequence of (mapping, int)
        Per topic its ``topic_metadata`` (name, type, serialization_format,
        offered_qos_profiles, type_description_hash) and its message count.
    ros_distro : str
        The ``ros_distro`` entry.
    custom_data : mapping, optional
        The ``custom_data`` entry (default empty).

    Returns
    -------
    dict
        The document, in rosbag2's key order (dump it with :func:`dump_yaml`).
    """
    start = first_ns or 0
    duration = (last_ns - start) if last_ns is not None else 0
    count = sum(n for _, n in topics)
    return {
        "version": ROSBAG2_METADATA_VERSION,
        "storage_identifier": "mcap",
        "duration": {"nanoseconds": duration},
        "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": count,
        "topics_with_message_count": [
            {"topic_metadata": dict(meta), "message_count": n} for meta, n in topics],
        "compression_format": "",
        "compression_mode": "",
        "relative_file_paths": [name],
        "files": [{
            "path": name,
            "starting_time": {"nanoseconds_since_epoch": start},
            "duration": {"nanoseconds": duration},
            "message_count": count,
        }],
        "custom_data": dict(custom_data or {}),
        "ros_distro": ros_distro,
    }


def dump_yaml(doc: Any) -> str:
    """``doc`` as block-style YAML in its own key order (JSON, which is YAML, without PyYAML)."""
    try:
        import yaml  # noqa: PLC0415 (optional dependency)
    except ImportError:
        return json.dumps(doc, indent=2)  # JSON is valid YAML
    return yaml.safe_dump(doc, default_flow_style=False, sort_keys=False)
