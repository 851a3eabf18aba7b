"""Topic names and the QoS of every teleop topic (one place; nodes take names as parameters).

Lock-step determinism needs every sample delivered, once, in order: reliable, deep history.
Samples travel in batches (up to D steps per message, the lookahead), so a depth of a few
thousand messages covers far more than anything in flight.
"""
from __future__ import annotations

MASTER_TO_CHANNEL = "/teleop/master/to_channel"
CHANNEL_TO_SLAVE = "/teleop/channel/to_slave"
SLAVE_TO_CHANNEL = "/teleop/slave/to_channel"
CHANNEL_TO_MASTER = "/teleop/channel/to_master"
MASTER_TELEMETRY = "/teleop/master/telemetry"
SLAVE_TELEMETRY = "/teleop/slave/telemetry"
CHANNEL_TELEMETRY = "/teleop/channel/telemetry"

ALL_TOPICS = (MASTER_TO_CHANNEL, CHANNEL_TO_SLAVE, SLAVE_TO_CHANNEL, CHANNEL_TO_MASTER,
              MASTER_TELEMETRY, SLAVE_TELEMETRY, CHANNEL_TELEMETRY)

QOS_DEPTH = 5000


def teleop_qos(depth: int = QOS_DEPTH):
    """Reliable, keep-last ``depth``, volatile: nothing dropped or reordered in practice."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)
