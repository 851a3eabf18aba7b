"""Record taps: a node's published messages, batched for the recorder (no ROS).

In real time every 1 kHz sample topic had two readers: its peer (the relay or a station,
over shared memory) and the recorder (over UDP). A publish to the second reader is a
``sendto`` on the loopback that runs the whole receive path of the recorder's socket in
the publishing SCHED_FIFO thread, and wakes the recorder's reception thread, at every step
of every loop. With a record tap, the publisher keeps a copy of each message it sent
(``TapWriter.add``: the serialized bytes and the wall time of the publish) and publishes
the copies in one batch every ``flush_every`` messages on ``<topic>/record``
(:func:`record_topic`); the recorder writes each copy under its own topic, byte for byte,
with the publish time as the message's ``publish_time``. The sample topic then has one
reader, and the recorder one message per 50 instead of one per sample. Measured
(interleaved A/B, bench/ab/realtime_record_taps.json): the real-time threads' share of
the CPUs 0.56 against 0.65 alone and 0.505 against 0.635 under a CPU hog per core, a tenth
of the UDP datagrams, the loops' jitter p99 453 against 835 us alone.

A tap message is a ``std_msgs/msg/UInt8MultiArray`` in little-endian CDR (what rclpy
publishes as serialized bytes), its layout's dimensions ``[("record_tap", n, len(data))]``
plus ``("run=<id>", 1, 1)`` when the run has an id (the label teleop_channel.codec uses),
``data_offset`` 0, and ``data`` the ``n`` entries, each ``<q I`` (publish time in ns since
the epoch, length in bytes) followed by that many bytes of the serialized message.
"""
from __future__ import annotations

import struct
import threading
import time
from collections.abc import Callable

SUFFIX = "/record"
TYPE = "std_msgs/msg/UInt8MultiArray"
LABEL = "record_tap"
FLUSH_EVERY = 50          # messages per tap batch: 20 batches a second at 1 kHz
_CDR_LE = b"\x00\x01\x00\x00"
_ENTRY = struct.Struct("<qI")


class TapDecodeError(ValueError):
    """The bytes are not a record tap message."""


def record_topic(topic: str) -> str:
    """The tap topic of ``topic``: ``/teleop/master/to_channel`` -> ``.../to_channel/record``."""
    return topic.rstrip("/") + SUFFIX


def _pad(buf: bytearray, align: int) -> None:
    # CDR alignment counts from the end of the 4-byte encapsulation header
    buf += b"\x00" * (-(len(buf) - 4) % align)


def _dim(buf: bytearray, label: str, size: int, stride: int) -> None:
    raw = label.encode()
    buf += struct.pack("<I", len(raw) + 1) + raw + b"\x00"
    _pad(buf, 4)
    buf += struct.pack("<II", size, stride)


def encode(entries: list[tuple[int, bytes]], run_id: str = "") -> bytes:
    """The serialized tap message of ``entries`` [(publish time ns, serialized message)]."""
    payload = b"".join(_ENTRY.pack(int(t), len(data)) + bytes(data) for t, data in entries)
    buf = bytearray(_CDR_LE)
    buf += struct.pack("<I", 2 if run_id else 1)
    _dim(buf, LABEL, len(entries), len(payload))
    if run_id:
        _dim(buf, "run=" + run_id, 1, 1)
    buf += struct.pack("<II", 0, len(payload))      # data_offset, data length
    return bytes(buf) + payload


def decode(raw) -> tuple[str, list[tuple[int, bytes]]]:
    """(run id, '' for none; [(publish time ns, serialized message)]) of a tap message;
    TapDecodeError if ``raw`` is not one (any other layout, a truncated entry, bytes
    left over, an entry count that does not match)."""
    raw = bytes(raw)
    try:
        if raw[:4] != _CDR_LE:
            raise TapDecodeError("not little-endian CDR")
        (ndim,) = struct.unpack_from("<I", raw, 4)
        if ndim not in (1, 2):
            raise TapDecodeError(f"{ndim} layout dimensions, not 1 or 2")
        pos, labels = 8, []
        for _ in range(ndim):
            (ln,) = struct.unpack_from("<I", raw, pos)
            if ln < 1 or pos + 4 + ln > len(raw):
                raise TapDecodeError("a dimension label runs past the message")
            label = raw[pos + 4:pos + 3 + ln].decode()
            pos += 4 + ln
            pos += -(pos - 4) % 4
            size, _stride = struct.unpack_from("<II", raw, pos)
            pos += 8
            labels.append((label, size))
        if labels[0][0] != LABEL:
            raise TapDecodeError(f"layout {labels[0][0]!r}, not {LABEL!r}")
        run_id = ""
        if ndim == 2:
            if not labels[1][0].startswith("run="):
                raise TapDecodeError(f"second dimension {labels[1][0]!r}, not run=<id>")
            run_id = labels[1][0][4:]
        _offset, length = struct.unpack_from("<II", raw, pos)
        pos += 8
        if pos + length != len(raw):
            raise TapDecodeError(f"{length} data bytes announced, {len(raw) - pos} present")
        entries = []
        while pos < len(raw):
            t, n = _ENTRY.unpack_from(raw, pos)
            pos += _ENTRY.size
            if pos + n > len(raw):
                raise TapDecodeError("an entry runs past the message")
            entries.append((t, raw[pos:pos + n]))
            pos += n
    except (struct.error, UnicodeDecodeError) as err:
        raise TapDecodeError(f"truncated or malformed ({err})") from None
    if len(entries) != labels[0][1]:
        raise TapDecodeError(f"{len(entries)} entries, the layout says {labels[0][1]}")
    return run_id, entries


class TapWriter:
    """The copies of what a node published on one topic, until they go out in a batch.

    ``publish(bytes)`` sends a serialized tap message (a rclpy publisher's ``publish``).
    ``add`` is called right after each publish of the tapped topic, from any thread (a
    lock: the real-time thread, the gate's timer and ``finish`` take turns); every
    ``flush_every`` copies, and at ``flush()``, one batch goes out. Counters: ``messages``
    (copies published) and ``batches``.
    """

    def __init__(self, publish: Callable[[bytes], None], run_id: str = "",
                 flush_every: int = FLUSH_EVERY, clock: Callable[[], int] = time.time_ns):
        if flush_every < 1:
            raise ValueError(f"flush_every must be >= 1, got {flush_every}")
        self._publish, self.run_id = publish, run_id
        self.flush_every, self._clock = int(flush_every), clock
        self._entries: list[tuple[int, bytes]] = []
        self._lock = threading.Lock()
        self.messages = self.batches = 0

    def __len__(self) -> int:
        return len(self._entries)

    def add(self, data: bytes) -> None:
        """Keep a copy of ``data``, published now; a batch goes out every flush_every."""
        with self._lock:
            self._entries.append((self._clock(), data))
            if len(self._entries) >= self.flush_every:
                self._flush_locked()

    def flush(self) -> None:
        """Publish what is kept (nothing if nothing is)."""
        with self._lock:
            self._flush_locked()

    def _flush_locked(self) -> None:
        if not self._entries:
            return
        entries, self._entries = self._entries, []
        self._publish(encode(entries, self.run_id))
        self.messages += len(entries)
        self.batches += 1
