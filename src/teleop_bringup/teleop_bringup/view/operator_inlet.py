"""The operator in the browser: what the live view's server accepts from a client (ROS-free).

With ``teleop-launch --operator foxglove`` the live view's server (teleop_bringup.view.live)
offers the Foxglove WebSocket protocol's ``clientPublish`` capability, and this listener
decides what a client may publish: one topic, :data:`OPERATOR_TOPIC`, of one schema,
``geometry_msgs/msg/Twist`` (what Foxglove's Teleop panel publishes), in message encoding
``cdr`` or ``json`` (the encodings the server advertises). Any other client channel is
refused, and so is every message on it; each refusal is counted by reason (:meth:`summary`)
and the first of each channel is reported to the clients as a warning status. An accepted
Twist goes to ``sink`` as CDR bytes (little endian, re-encoded): the recorder publishes it
to the master station and records it. When the accepting channel goes (the client
unadvertises it or disconnects), ``release`` is called: the target holds.

The server calls these methods from its own threads; the counters are guarded by a lock.
"""
from __future__ import annotations

import json
import math
import struct
import threading
from collections.abc import Callable

OPERATOR_TOPIC = "/teleop/operator/twist"
TWIST = "geometry_msgs/msg/Twist"
ENCODINGS = ("cdr", "json")
TWIST_FIELDS = ("linear.x", "linear.y", "linear.z", "angular.x", "angular.y", "angular.z")
REFUSALS = ("topic", "schema", "encoding", "channel", "undecodable")

_CDR_LE = b"\x00\x01\x00\x00"       # the encapsulation header: plain CDR, little endian
_CDR_BE = b"\x00\x00\x00\x00"
_TWIST_CDR = struct.Struct("<6d")


class TwistDecodeError(ValueError):
    """Not a geometry_msgs/msg/Twist of the channel's encoding (or not finite)."""


def encode_twist(values: tuple[float, ...]) -> bytes:
    """A Twist's CDR bytes (little endian) from its six values in :data:`TWIST_FIELDS`
    order (m/s and rad/s)."""
    return _CDR_LE + _TWIST_CDR.pack(*values)


def decode_twist(data: bytes, encoding: str) -> tuple[float, ...]:
    """The six values of a Twist message in :data:`TWIST_FIELDS` order; TwistDecodeError
    if the bytes are not one, or a value is not finite."""
    if encoding == "cdr":
        head = bytes(data[:4])
        if len(data) < 4 + _TWIST_CDR.size or head not in (_CDR_LE, _CDR_BE):
            raise TwistDecodeError(f"not a CDR Twist ({len(data)} bytes)")
        fmt = "<6d" if head == _CDR_LE else ">6d"
        values = struct.unpack_from(fmt, data, 4)
    elif encoding == "json":
        try:
            msg = json.loads(bytes(data))
            values = tuple(float(msg.get(part, {}).get(axis, 0.0))
                           for part, axis in (f.split(".") for f in TWIST_FIELDS))
        except (ValueError, TypeError, AttributeError) as err:
            raise TwistDecodeError(f"not a JSON Twist: {err}") from None
    else:
        raise TwistDecodeError(f"encoding {encoding!r}")
    if not all(map(math.isfinite, values)):
        raise TwistDecodeError("a value is not finite")
    return values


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
        self._refused: set[tuple[int, int]] = set()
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
        with self._lock:
            self._refused.add(key)
        self._refuse(reason, f"refused client channel {channel.topic!r} ({channel.schema_name}, "
                             f"{channel.encoding}): only {OPERATOR_TOPIC} {TWIST} in "
                             f"{' or '.join(ENCODINGS)} is accepted")

    def on_client_unadvertise(self, client, client_channel_id: int) -> None:
        key = (client.id, client_channel_id)
        with self._lock:
            self._refused.discard(key)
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
