"""``sensor_msgs/JointState`` as raw CDR bytes (ROS-free), for the external robots' 1 kHz
topics: rclpy's deserialization of one JointState costs about 120 us and its
serialization about 45 us, these a few.

XCDR1 little endian, as teleop_channel.wire: a 4-byte encapsulation header, then (alignment
relative to its end) header.stamp (int32 sec, uint32 nanosec), header.frame_id (string:
uint32 length with the NUL, bytes, NUL), name (uint32 count, each a string aligned to 4),
then position, velocity and effort (each: uint32 count aligned to 4, then, if any, pad to 8
and float64 values). Anything else (another encoding) goes through rclpy.
"""
from __future__ import annotations

import struct as _struct
from collections.abc import Sequence

_CDR_LE = b"\x00\x01\x00\x00"
_blocks: dict = {}          # names -> their encoded block (with the empty frame_id)
_names_of: dict = {}        # an encoded names block -> the names


class JointStateDecodeError(ValueError):
    """The bytes are not a JointState."""


def _pad(buf: bytearray, align: int) -> None:
    buf.extend(b"\x00" * (-(len(buf) - 4) % align))


def _names_block(names: tuple[str, ...]) -> bytes:
    """frame_id '' and the names, encoded from a 4-aligned position (cached)."""
    block = _blocks.get(names)
    if block is None:
        buf = bytearray(_CDR_LE)
        buf += _struct.pack("<I", 1) + b"\x00"          # frame_id: '' (its NUL)
        _pad(buf, 4)
        buf += _struct.pack("<I", len(names))
        for name in names:
            raw = name.encode()
            buf += _struct.pack("<I", len(raw) + 1) + raw + b"\x00"
            _pad(buf, 4)
        if len(_blocks) > 256:
            _blocks.clear()
        block = _blocks[names] = bytes(buf[4:])
    return block


def encode_joint_state(sec: int, nanosec: int, names: Sequence[str],
                       position: Sequence[float], velocity: Sequence[float],
                       effort: Sequence[float]) -> bytes:
    """The serialized JointState (empty frame_id), as rclpy would serialize it."""
    buf = bytearray(_CDR_LE)
    buf += _struct.pack("<iI", sec, nanosec)
    buf += _names_block(tuple(names))
    for values in (position, velocity, effort):
        _pad(buf, 4)
        buf += _struct.pack("<I", len(values))
        if values:
            _pad(buf, 8)
            buf += _struct.pack(f"<{len(values)}d", *values)
    return bytes(buf)


def decode_joint_state(raw) -> tuple[tuple[str, ...], tuple[float, ...], tuple[float, ...]]:
    """(names, position, velocity) of a serialized JointState; JointStateDecodeError if
    the bytes are not one."""
    if len(raw) < 4 or raw[:2] != b"\x00\x01":
        return _decode_slow(raw)
    try:
        mv = memoryview(raw)
        unpack = _struct.unpack_from
        pos = 12                                # encapsulation, stamp
        (ln,) = unpack("<I", mv, pos)
        pos += 4 + ln
        pos += -(pos - 4) % 4
        start = pos
        (count,) = unpack("<I", mv, pos)
        pos += 4
        for _ in range(count):
            pos += -(pos - 4) % 4
            (ln,) = unpack("<I", mv, pos)
            pos += 4 + ln
        block = bytes(mv[start:pos])
        names = _names_of.get(block)
        if names is None:
            names = tuple(_names(mv, start, count))
            if len(_names_of) > 256:
                _names_of.clear()
            _names_of[block] = names
        fields = []
        for _ in range(2):                      # position, velocity (effort is not read)
            pos += -(pos - 4) % 4
            (n,) = unpack("<I", mv, pos)
            pos += 4
            if n:
                pos += -(pos - 4) % 8
            if n > len(mv):
                raise JointStateDecodeError(f"{n} values announced")
            fields.append(unpack(f"<{n}d", mv, pos))
            pos += 8 * n
    except (_struct.error, UnicodeDecodeError) as err:
        raise JointStateDecodeError(f"not a JointState ({type(err).__name__})") from None
    return names, fields[0], fields[1]


def _names(mv, pos: int, count: int):
    pos += 4
    for _ in range(count):
        pos += -(pos - 4) % 4
        (ln,) = _struct.unpack_from("<I", mv, pos)
        if ln == 0:
            raise JointStateDecodeError("a name without its NUL")
        yield bytes(mv[pos + 4:pos + 3 + ln]).decode()
        pos += 4 + ln


def _decode_slow(raw):
    """Anything but little-endian XCDR1: via rclpy."""
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState
    try:
        msg = deserialize_message(bytes(raw), JointState)
    except Exception as err:
        raise JointStateDecodeError(f"not a JointState ({type(err).__name__})") from None
    return tuple(msg.name), tuple(msg.position), tuple(msg.velocity)
