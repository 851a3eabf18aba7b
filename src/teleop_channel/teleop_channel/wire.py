"""The wire: ``std_msgs/Float64MultiArray`` as raw CDR bytes (ROS-free).

The nodes publish serialized bytes (rclpy publishes a ``bytes`` message as it is) and take
raw bytes from their subscriptions: building and converting a Python Float64MultiArray
(codec.encode, rclpy's serialization, deserialization, codec.decode) costs 15-60 us per
message, these a few. The bytes are exactly what rclpy would serialize for
``codec.encode(layout, rows)`` (the same labels, sizes and values; checked by the
benchmarks' self-check), so bags, recorders and every ROS tool see the same messages.

XCDR1 little endian: 4-byte encapsulation header, then (alignment relative to its end)
layout.dim: uint32 count, per dimension: string label (uint32 length with the NUL, bytes,
NUL), pad to 4, uint32 size, uint32 stride; uint32 data_offset; data: uint32 count, pad to
8, float64 values.
"""
from __future__ import annotations

import struct as _struct
from array import array as _array
from collections.abc import Callable
from itertools import chain as _chain

from . import codec

_CDR_LE = b"\x00\x01\x00\x00"
_header_cache: dict = {}
_head_sizes: dict = {}      # (layout name, fields, run id): header bytes for n >= 1 rows


def _pad(buf: bytearray, align: int) -> None:
    buf.extend(b"\x00" * (-(len(buf) - 4) % align))


def _wire_header(layout, n: int, run_id: str = "") -> bytes:
    key = (layout.name, layout.fields, n, run_id)
    head = _header_cache.get(key)
    if head is None:
        if len(_header_cache) > 4096:        # a few (layout, n) pairs per run in practice
            _header_cache.clear()
        width = layout.width
        dims = [(layout.name, n, n * width), (",".join(layout.fields), width, width)]
        if run_id:
            dims.append((codec.run_label(run_id), 1, 1))
        buf = bytearray(_CDR_LE)
        buf += _struct.pack("<I", len(dims))
        for label, size, stride in dims:
            raw = label.encode()
            buf += _struct.pack("<I", len(raw) + 1) + raw + b"\x00"
            _pad(buf, 4)
            buf += _struct.pack("<II", size, stride)
        buf += _struct.pack("<II", 0, n * width)      # data_offset, data length
        if n * width:
            _pad(buf, 8)
        head = _header_cache[key] = bytes(buf)
    return head


def wire_encode(layout, flat, n: int, run_id: str = "") -> bytes:
    """The serialized Float64MultiArray of ``n`` rows of ``layout`` (``flat``: their values,
    an array('d') or anything array('d') takes), as codec.encode(layout, rows, run_id)
    would make it."""
    if not isinstance(flat, _array) or flat.typecode != "d":
        flat = _array("d", flat)
    if len(flat) != n * layout.width:
        raise ValueError(f"{len(flat)} values for {n} rows of {layout.width} fields")
    return _wire_header(layout, n, run_id) + flat.tobytes()


def wire_encode_rows(layout, rows, run_id: str = "") -> bytes:
    """wire_encode of NamedTuple rows (Delivery rows for delivered layouts). Plain rows are
    packed with one struct call (little-endian float64, the CDR's byte order): the same
    bytes as array('d') on this little-endian machine, at 2.5 times the speed (every
    sample batch and telemetry batch of every run passes here)."""
    if layout.delivered:
            return wire_encode(layout, codec.flatten(layout, rows), len(rows), run_id)
    values = list(_chain.from_iterable(rows))
    n = len(rows)
    if len(values) != n * layout.width:
        raise ValueError(f"{len(values)} values for {n} rows of {layout.width} fields")
    return _wire_header(layout, n, run_id) + _struct.pack(f"<{len(values)}d", *values)


def wire_own(raw, run_id: str, on_foreign: Callable[[str], None]):
    """The parsed message if it carries ``run_id`` (codec.DecodeError if it is not a
    Float64MultiArray), else None after ``on_foreign(its run id)``: every receiver's first
    check, so that a run never consumes another run's messages on a shared ROS domain."""
    msg = wire_parse(raw)
    theirs = codec.run_of(msg)
    if theirs != run_id:
        on_foreign(theirs)
        return None
    return msg


def wire_checked(layout, raw, run_id: str, on_foreign: Callable[[str], None]):
    """(flat values as array('d'), rows) of a serialized message of ``layout``, after every
    check of codec.checked_data, or None after ``on_foreign(its run id)`` for another
    run's message: what wire_own followed by codec.checked_data gives, with the same
    errors (codec.DecodeError).

    Every receiver's hot path. A message whose header is byte for byte the one
    wire_encode writes for ``layout``, ``run_id`` and its row count (what every teleop
    node sends) has that layout, those sizes and strides and that run id by construction:
    only its values are checked (codec.check_values), with no parse; anything else takes
    the general path. A fifth of the cost of the general path per message of one row."""
    width8 = 8 * layout.width
    key = (layout.name, layout.fields, run_id)
    size = _head_sizes.get(key)
    if size is None:
        size = _head_sizes[key] = len(_wire_header(layout, 1, run_id))
    body = len(raw) - size
    if body > 0 and body % width8 == 0:
        n = body // width8
        if raw[:size] == _wire_header(layout, n, run_id):
            data = _array("d")
            data.frombytes(memoryview(raw)[size:])
            return codec.check_values(layout, data), n
    parsed = wire_own(raw, run_id, on_foreign)
    if parsed is None:
        return None
    return codec.checked_data(layout, parsed)


def wire_run_id(raw) -> str | None:
    """The run id of a serialized Float64MultiArray ('' for none), read from its layout
    dimensions alone (the recorder asks this of every message: a few microseconds); None if
    the bytes are not a little-endian Float64MultiArray layout."""
    try:
        if raw[:2] != b"\x00\x01":
            return None
        unpack = _struct.unpack_from
        (ndim,) = unpack("<I", raw, 4)
        if ndim == 2:
            return ""
        if ndim != 3:
            return None
        pos = 8
        for _ in range(2):                       # skip the layout's and the fields' labels
            (ln,) = unpack("<I", raw, pos)
            pos += 4 + ln
            pos += -(pos - 4) % 4 + 8            # pad, then size and stride
        (ln,) = unpack("<I", raw, pos)
        label = bytes(raw[pos + 4:pos + 3 + ln])
        if not label.startswith(b"run="):
            return None
        return label[4:].decode()
    except (_struct.error, UnicodeDecodeError, TypeError):
        return None


class _Dim:
    __slots__ = ("label", "size", "stride")

    def __init__(self, label, size, stride):
        self.label, self.size, self.stride = label, size, stride


class _Layout:
    __slots__ = ("dim", "data_offset")

    def __init__(self, dim, data_offset):
        self.dim, self.data_offset = dim, data_offset


class WireMessage:
    """A serialized Float64MultiArray parsed into the shape codec.decode reads
    (``msg.layout.dim[i].label/size/stride``, ``msg.data`` an array('d'))."""

    __slots__ = ("layout", "data")

    def __init__(self, layout, data):
        self.layout, self.data = layout, data


def wire_header(raw) -> tuple[list, int, int, int] | None:
    """(dimensions, data_offset, byte position of the data, number of values) of a
    little-endian XCDR1 Float64MultiArray; None for another encoding (codec.DecodeError if
    the bytes are not one). What readers of many messages (bags) view the values through,
    e.g. ``numpy.frombuffer(raw, "<f8", count, pos)``."""
    if len(raw) < 4 or raw[:2] != b"\x00\x01":          # not little-endian XCDR1
        return None
    try:
        mv = memoryview(raw)
        unpack = _struct.unpack_from
        pos = 4
        (ndim,) = unpack("<I", mv, pos)
        pos += 4
        if ndim > 64:
            raise codec.DecodeError(f"{ndim} layout dimensions")
        dims = []
        for _ in range(ndim):
            (ln,) = unpack("<I", mv, pos)
            pos += 4
            if ln == 0 or pos + ln > len(mv):
                raise codec.DecodeError("a layout label runs past the message")
            label = bytes(mv[pos:pos + ln - 1]).decode()
            pos += ln
            pos += -(pos - 4) % 4
            size, stride = unpack("<II", mv, pos)
            pos += 8
            dims.append(_Dim(label, size, stride))
        offset, count = unpack("<II", mv, pos)
        pos += 8
        if count:
            pos += -(pos - 4) % 8
        if pos + 8 * count > len(mv):
            raise codec.DecodeError(f"message truncated: {count} values announced")
    except (_struct.error, UnicodeDecodeError) as err:
        raise codec.DecodeError(f"not a Float64MultiArray ({type(err).__name__})") from None
    return dims, offset, pos, count


def wire_parse(raw, labels_only: bool = False) -> WireMessage:
    """Parse serialized bytes; codec.DecodeError if they are not a Float64MultiArray.
    ``labels_only``: the layout alone (``data`` left empty)."""
    head = wire_header(raw)
    if head is None:
        return _parse_slow(raw)
    dims, offset, pos, count = head
    data = _array("d")
    if not labels_only:
        data.frombytes(memoryview(raw)[pos:pos + 8 * count])
    return WireMessage(_Layout(dims, offset), data)


def wire_decode(layout, raw, *, check_finite: bool = True) -> list:
    """codec.decode of a serialized message: its rows, or codec.DecodeError (every check of
    codec.decode applies)."""
    return codec.decode(layout, wire_parse(raw), check_finite=check_finite)


def _parse_slow(raw):
    """Anything but little-endian XCDR1 (never sent by these nodes): via rclpy."""
    from rclpy.serialization import deserialize_message
    from std_msgs.msg import Float64MultiArray
    try:
        return deserialize_message(bytes(raw), Float64MultiArray)
    except Exception as err:
        raise codec.DecodeError(f"not a Float64MultiArray ({type(err).__name__})") from None
