"""The recorder's subscription QoS and the QoS mapping it writes into a bag.

rosbag2 records each channel's ``offered_qos_profiles`` (the publishers' QoS) as YAML;
``qos_to_dict`` turns an rclpy ``QoSProfile`` into the mapping that
``teleop_bag.metadata.qos_profiles_yaml`` serializes.
"""

from __future__ import annotations

from typing import Any

from rclpy.qos import (DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile,
                       ReliabilityPolicy)

__all__ = ["SUBSCRIPTION_QOS", "qos_to_dict"]

# Compatible with the system's publishers (reliable, keep_all/keep_last,
# volatile) and does not drop anything on the reader side.
SUBSCRIPTION_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_ALL,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)


def _policy_str(enum_cls, value) -> str:
    try:
        return enum_cls(int(value)).short_key
    except (ValueError, AttributeError):
        return "unknown"


def _duration_ns(value) -> int:
    ns = getattr(value, "nanoseconds", value)
    return int(ns)


def qos_to_dict(qos: QoSProfile) -> dict[str, Any]:
    """rclpy QoSProfile -> the mapping teleop_bag.metadata.qos_profiles_yaml() serializes."""
    return {
        "history": _policy_str(HistoryPolicy, qos.history),
        "depth": int(qos.depth),
        "reliability": _policy_str(ReliabilityPolicy, qos.reliability),
        "durability": _policy_str(DurabilityPolicy, qos.durability),
        "deadline": _duration_ns(qos.deadline),
        "lifespan": _duration_ns(qos.lifespan),
        "liveliness": _policy_str(LivelinessPolicy, qos.liveliness),
        "liveliness_lease_duration": _duration_ns(qos.liveliness_lease_duration),
        "avoid_ros_namespace_conventions": bool(qos.avoid_ros_namespace_conventions),
    }
