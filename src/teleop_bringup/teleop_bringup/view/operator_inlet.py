"""The operator in the browser: what the live view's server accepts from a client.

With ``teleop-launch --operator foxglove`` the live view's server (teleop_bringup.view.live)
offers the Foxglove WebSocket protocol's ``clientPublish`` capability, and this listener
decides what a client may publish: one topic, :data:`OPERATOR_TOPIC`, of one schema,
``geometry_msgs/msg/Twist`` (what Foxglove's Teleop panel publishes), in message encoding
``cdr`` or ``json`` (the encodings the server advertises). Any other client channel is
refused, and so is every message on it; each refusal is counted by reason (:meth:`summary`)
and each refused channel is reported to the clients as a warning status. An accepted
Twist goes to ``sink`` as CDR bytes (little endian, re-encoded): the recorder publishes it
to the master station and records it. When the accepting channel goes (the client
unadvertises it or disconnects), ``release`` is called: the target holds.

:class:`OperatorInlet` is ROS-free; :class:`OperatorRelay` is the recorder's wiring of it (a
publisher on the recorder's node). Several clients may publish at once: the master takes
the newest Twist. The server calls these methods from its own threads; the counters are
guarded by a lock.
"""
from __future__ import annotations

import threading
from collections.abc import Callable

from teleop_channel.topics import OPERATOR_TOPIC
from teleop_channel.twist_wire import (TWIST, TWIST_FIELDS, TwistDecodeError, decode_twist,
                                      encode_twist)

__all__ = ["ENCODINGS", "OPERATOR_TOPIC", "REFUSALS", "TWIST", "OperatorInlet", "OperatorRelay"]
ENCODINGS = ("cdr", "json")
REFUSALS = ("topic", "schema", "encoding", "channel", "undecodable", "closed")


class OperatorInlet:
    """The server's listener for client publishing (module doc).

    Parameters
    ----------
    sink : callable
        ``sink(cdr_bytes)``: an accepted Twist.
    release : callable
        ``release()``: the accepting channel went away.
    notify : callable, optional
        ``notify(text)``: a refusal, told to the clients (the server's status message).
    """

    def __init__(self, sink: Callable[[bytes], None], release: Callable[[], None],
                 notify: Callable[[str], None] | None = None):
        self.sink, self.release, self.notify = sink, release, notify
        self._lock = threading.Lock()
        self._accepted: dict[tuple[int, int], str] = {}     # (client, channel) -> encoding
        self.refusals = {r: 0 for r in REFUSALS}
        self.messages = 0               # Twists accepted
        self.channels = 0               # client channels accepted

    def _refuse(self, reason: str, text: str | None = None) -> None:
        with self._lock:
            self.refusals[reason] += 1
        if text is not None and self.notify is not None:
            self.notify(text)

    # -- the ServerListener protocol (foxglove.websocket) ------------------------------------
    def on_client_advertise(self, client, channel) -> None:
        key = (client.id, channel.id)
        reason = ("topic" if channel.topic != OPERATOR_TOPIC else
                  "schema" if channel.schema_name != TWIST else
                  "encoding" if channel.encoding not in ENCODINGS else None)
        if reason is None:
            with self._lock:
                self._accepted[key] = channel.encoding
                self.channels += 1
            return
        self._refuse(reason, f"refused client channel {channel.topic!r} ({channel.schema_name}, "
                             f"{channel.encoding}): only {OPERATOR_TOPIC} {TWIST} in "
                             f"{' or '.join(ENCODINGS)} is accepted")

    def on_client_unadvertise(self, client, client_channel_id: int) -> None:
        key = (client.id, client_channel_id)
        with self._lock:
            gone = self._accepted.pop(key, None) is not None
        if gone:
            self.release()

    def on_message_data(self, client, client_channel_id: int, data: bytes) -> None:
        with self._lock:
            encoding = self._accepted.get((client.id, client_channel_id))
        if encoding is None:
            self._refuse("channel")
            return
        try:
            values = decode_twist(data, encoding)
        except TwistDecodeError:
            self._refuse("undecodable")
            return
        with self._lock:
            self.messages += 1
        self.sink(encode_twist(values))

    def summary(self) -> dict:
        """What was accepted and refused (counts)."""
        with self._lock:
            return {"topic": OPERATOR_TOPIC, "schema": TWIST, "channels": self.channels,
                    "messages": self.messages, "refused": dict(self.refusals)}


class OperatorRelay:
    """The recorder's side of the operator in the browser: an :class:`OperatorInlet` whose
    accepted Twists go out on :data:`OPERATOR_TOPIC` (to the master station; the recorder
    records the topic like any other), and, when the accepting client leaves, one zero
    Twist: the hold (counted apart, as ``released``).

    Parameters
    ----------
    node : rclpy.node.Node
        The recorder's node.
    """

    def __init__(self, node):
        from geometry_msgs.msg import Twist
        from teleop_channel.topics import teleop_qos
        self.pub = node.create_publisher(Twist, OPERATOR_TOPIC, teleop_qos(100))
        self.inlet = OperatorInlet(self._send, self._release)
        self.sent = 0
        self.released = 0
        self.closed = False
        self._lock = threading.Lock()

    @classmethod
    def of_parameter(cls, node, operator: str, foxglove: str) -> OperatorRelay | None:
        """The recorder's relay for its ``operator`` parameter ('' none, 'foxglove' with
        its ``foxglove`` server set); ValueError otherwise."""
        if operator not in ("", "foxglove") or (operator and not foxglove):
            raise ValueError(f"parameter 'operator' = {operator!r}: '' or 'foxglove' (with "
                             f"'foxglove' set)")
        return cls(node) if operator else None

    def _send(self, data: bytes) -> None:
        with self._lock:
            if self.closed:
                self.inlet._refuse("closed")
                return
            self.pub.publish(data)
            self.sent += 1

    def close(self) -> dict[str, int]:
        """The run is over: nothing more goes out (a later Twist is refused as ``closed``);
        {topic: messages sent}, for the recorder's drain."""
        with self._lock:
            self.closed = True
            return {OPERATOR_TOPIC: self.sent}

    def _release(self) -> None:
        with self._lock:
            self.released += 1
        self._send(encode_twist((0.0,) * len(TWIST_FIELDS)))

    def summary(self) -> dict:
        """The inlet's counts, and what went out (``sent``, the holds among them)."""
        with self._lock:
            return {**self.inlet.summary(), "sent": {OPERATOR_TOPIC: self.sent},
                    "released": self.released}
