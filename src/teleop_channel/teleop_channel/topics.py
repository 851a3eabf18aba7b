"""Topic names and the QoS of every teleop topic (one place; nodes take names as parameters).

Lock-step determinism needs every sample delivered, once, in order: reliable, deep history,
and transient-local durability so that a reader matching late still gets the first messages.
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
# Real time: a writer keeps this many seconds of its messages for a reader that fell behind
# (the recorder, starved by the real-time work above it): 5000 messages are 5 s at 1 kHz.
RECORDER_SLACK_S = 30.0


def realtime_depth(messages_per_s: float, slack_s: float = RECORDER_SLACK_S) -> int:
    """A writer's history depth (messages) that holds ``slack_s`` of its messages, and
    never less than QOS_DEPTH: memory bounded by the rate (30,000 messages of about
    0.7 kB each for a 1 kHz topic)."""
    return max(QOS_DEPTH, int(messages_per_s * slack_s + 0.5))


def teleop_qos(depth: int = QOS_DEPTH):
    """Reliable, keep-last ``depth``, transient-local: nothing dropped or reordered.

    Transient-local because discovery is not symmetric: a writer can see a reader matched
    (the start gate's check) before the reader has matched the writer, and a volatile reader
    then drops what came first (the channel's opening tick, a recorder's first messages).
    A transient-local writer keeps its last ``depth`` messages for readers that match late.
    """
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)
