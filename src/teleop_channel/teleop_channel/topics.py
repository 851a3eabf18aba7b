"""Topic names and the QoS of every teleop topic (one place; nodes take names as parameters).

Lock-step determinism needs every sample delivered, once, in order: reliable, deep history,
and transient-local durability so that a reader matching late still gets the first messages.
Samples travel in batches (up to D steps per message, the lookahead), so a depth of a few
thousand messages covers far more than anything in flight; a publisher of large messages
(telemetry batches) keeps at most HISTORY_BYTES of them (:func:`history_depth`).
"""
from __future__ import annotations

MASTER_TO_CHANNEL = "/teleop/master/to_channel"
CHANNEL_TO_SLAVE = "/teleop/channel/to_slave"
SLAVE_TO_CHANNEL = "/teleop/slave/to_channel"
CHANNEL_TO_MASTER = "/teleop/channel/to_master"
MASTER_TELEMETRY = "/teleop/master/telemetry"
SLAVE_TELEMETRY = "/teleop/slave/telemetry"
CHANNEL_TELEMETRY = "/teleop/channel/telemetry"

SAMPLE_TOPICS = (MASTER_TO_CHANNEL, CHANNEL_TO_SLAVE, SLAVE_TO_CHANNEL, CHANNEL_TO_MASTER)
ALL_TOPICS = SAMPLE_TOPICS + (MASTER_TELEMETRY, SLAVE_TELEMETRY, CHANNEL_TELEMETRY)
# the operator's input from the browser (geometry_msgs/msg/Twist; teleop-launch --operator
# foxglove only): the live view's server publishes it, the master station takes it
OPERATOR_TOPIC = "/teleop/operator/twist"

QOS_DEPTH = 5000
# A transient-local writer keeps its last `depth` messages for as long as it lives: with
# 1000-row telemetry batches (about 170 kB each) a depth of 5000 grew a lock-step node by
# 170 MB per 1000 s of scenario. A publisher's depth is therefore capped so that its
# history holds at most HISTORY_BYTES (history_depth): memory stays flat with the run's
# length, and the history still covers far more than a matched reader can fall behind.
HISTORY_BYTES = 16 * 2 ** 20
MIN_DEPTH = 64
# Real time: a writer keeps this many seconds of its messages for a reader that fell behind
# (the recorder, starved by the real-time work above it): 5000 messages are 5 s at 1 kHz.
RECORDER_SLACK_S = 30.0


def history_depth(message_bytes: int) -> int:
    """The depth of a publisher whose messages are about ``message_bytes`` long: QOS_DEPTH,
    or fewer so that the history holds at most HISTORY_BYTES (never below MIN_DEPTH)."""
    return max(MIN_DEPTH, min(QOS_DEPTH, HISTORY_BYTES // max(1, int(message_bytes))))


def realtime_depth(messages_per_s: float, message_bytes: int,
                   slack_s: float = RECORDER_SLACK_S) -> int:
    """A real-time writer's history depth (messages): ``slack_s`` of its messages at
    ``messages_per_s`` (1/s), never less than QOS_DEPTH, and never more than HISTORY_BYTES
    of messages of about ``message_bytes`` (B) hold (nor below MIN_DEPTH): 30,000 messages
    of about 0.4 kB for a 1 kHz sample topic, 12 MB."""
    wanted = max(QOS_DEPTH, int(messages_per_s * slack_s + 0.5))
    return max(MIN_DEPTH, min(wanted, HISTORY_BYTES // max(1, int(message_bytes))))


def message_bytes(rows: int, width: int) -> int:
    """About the serialized size of a message of ``rows`` rows of ``width`` fields."""
    return 8 * rows * width + 16 * width + 128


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
