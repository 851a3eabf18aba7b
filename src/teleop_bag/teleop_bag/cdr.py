"""Batch CDR encoding of four standard ROS 2 messages, without ROS: numpy only.

``sensor_msgs/msg/JointState`` (one joint, or n named joints), ``geometry_msgs/msg/
WrenchStamped``, ``geometry_msgs/msg/PointStamped`` and ``rosgraph_msgs/msg/Clock``
messages whose strings are fixed (joint names, frame id) all have
the same size and the same bytes but for the stamp and the float64 values. A
:class:`CdrTemplate` holds those bytes once, with the offsets of the varying fields
("slots"); :meth:`CdrTemplate.encode` writes ``n`` messages at once as an ``(n, size)``
uint8 array through a numpy structured view: about 50 ns a message, against some 20 us for
building and serializing a Python message with rclpy.

The bytes are those ``rclpy.serialization.serialize_message`` writes for the same message
(test/test_view.py checks it): XCDR1 little endian (encapsulation ``00 01 00 00``), each
primitive aligned to its size relative to the end of the 4-byte encapsulation header,
strings as uint32 length (with the NUL) + bytes + NUL, sequences as uint32 count + elements
(padded to the elements' alignment even when there are none, as Fast CDR does). The padding bytes
are zero here; rclpy leaves them as they were in its buffer (not deterministic), so the
comparison is of every other byte (:attr:`CdrTemplate.padding` lists them).
"""
from __future__ import annotations

import struct
from dataclasses import dataclass, field

import numpy as np

__all__ = ["CLOCK", "JOINT_STATE", "POINT_STAMPED", "WRENCH_STAMPED", "CdrTemplate",
           "clock_template", "joint_state_template", "joint_states_template",
           "point_template", "split_stamps", "wrench_template"]

JOINT_STATE = "sensor_msgs/msg/JointState"
WRENCH_STAMPED = "geometry_msgs/msg/WrenchStamped"
POINT_STAMPED = "geometry_msgs/msg/PointStamped"
CLOCK = "rosgraph_msgs/msg/Clock"

_ENCAPSULATION = b"\x00\x01\x00\x00"      # CDR_LE, XCDR1
_NS_PER_S = 1_000_000_000


@dataclass
class _Builder:
    """Appends CDR fields to a template, recording where the varying ones are."""

    buf: bytearray = field(default_factory=lambda: bytearray(_ENCAPSULATION))
    slots: dict[str, tuple[int, str]] = field(default_factory=dict)
    padding: list[int] = field(default_factory=list)

    def align(self, size: int) -> None:
        pad = -(len(self.buf) - 4) % size
        self.padding.extend(range(len(self.buf), len(self.buf) + pad))
        self.buf += b"\x00" * pad

    def slot(self, name: str, fmt: str) -> None:
        size = np.dtype(fmt).itemsize
        self.align(size)
        self.slots[name] = (len(self.buf), fmt)
        self.buf += b"\x00" * size

    def uint32(self, value: int) -> None:
        self.align(4)
        self.buf += struct.pack("<I", value)

    def float64(self, value: float) -> None:
        self.align(8)
        self.buf += struct.pack("<d", value)

    def string(self, text: str) -> None:
        raw = text.encode()
        self.uint32(len(raw) + 1)
        self.buf += raw + b"\x00"

    def stamp(self) -> None:
        """builtin_interfaces/Time: int32 sec, uint32 nanosec."""
        self.slot("sec", "<i4")
        self.slot("nanosec", "<u4")

    def float64_sequence(self, name: str | None) -> None:
        """A float64[] of one element (slot ``name``), or empty for None."""
        self.uint32(0 if name is None else 1)
        self.align(8)          # Fast CDR aligns an empty float64 sequence's elements too
        if name is not None:
            self.slot(name, "<f8")


class CdrTemplate:
    """Messages of one fixed size: constant bytes plus slots (name -> offset, dtype).

    Parameters
    ----------
    type_name : str
        The ROS type (``pkg/msg/Type``) the bytes serialize.
    data : bytes
        One serialized message, slots zeroed.
    slots : dict
        Slot name -> (byte offset in the message, numpy dtype string).
    padding : list of int
        Offsets of the alignment padding bytes (zero).
    """

    def __init__(self, type_name: str, data: bytes, slots: dict[str, tuple[int, str]],
                 padding: list[int] = ()):
        self.type_name = type_name
        self.data = bytes(data)
        self.slots = dict(slots)
        self.padding = tuple(padding)
        self._row = np.frombuffer(self.data, dtype=np.uint8)
        self._dtype = np.dtype({"names": list(self.slots),
                                "formats": [fmt for _, fmt in self.slots.values()],
                                "offsets": [off for off, _ in self.slots.values()],
                                "itemsize": len(self.data)})

    @property
    def size(self) -> int:
        """Bytes per message."""
        return len(self.data)

    def encode(self, stamps_ns: np.ndarray, **values: np.ndarray) -> np.ndarray:
        """``n`` serialized messages as an ``(n, size)`` uint8 array (row i = message i).

        Parameters
        ----------
        stamps_ns : numpy.ndarray
            int64 header stamps (ns since the epoch), shape (n,).
        **values : numpy.ndarray
            float64 values (shape (n,) or scalars) of the template's value slots; a slot
            not given stays 0.
        """
        n = len(stamps_ns)
        out = np.empty((n, self.size), dtype=np.uint8)
        out[:] = self._row
        rec = out.reshape(-1).view(self._dtype)
        sec, nanosec = split_stamps(stamps_ns)
        rec["sec"] = sec
        rec["nanosec"] = nanosec
        unknown = set(values) - set(self.slots)
        if unknown:
            raise ValueError(f"{self.type_name}: no slot {', '.join(sorted(unknown))}")
        for name, value in values.items():
            rec[name] = value
        return out


def split_stamps(stamps_ns: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """builtin_interfaces/Time fields (int32 sec, uint32 nanosec) of int64 ns stamps.

    Raises ValueError for stamps outside the int32 seconds range (1901-2038)."""
    ns = np.asarray(stamps_ns, dtype=np.int64)
    sec, nanosec = np.divmod(ns, _NS_PER_S)
    if ns.size and (sec.min() < -2**31 or sec.max() >= 2**31):
        raise ValueError("a stamp outside builtin_interfaces/Time's int32 seconds")
    return sec.astype(np.int32), nanosec.astype(np.uint32)


def joint_state_template(joint: str, frame_id: str = "", *, position: str = "position",
                         velocity: str | None = "velocity",
                         effort: str | None = "effort") -> CdrTemplate:
    """sensor_msgs/msg/JointState of one joint named ``joint``: slots ``position``,
    ``velocity``, ``effort`` (None: that array empty)."""
    b = _Builder()
    b.stamp()
    b.string(frame_id)
    b.uint32(1)            # name: string[1]
    b.string(joint)
    b.float64_sequence(position)
    b.float64_sequence(velocity)
    b.float64_sequence(effort)
    return CdrTemplate(JOINT_STATE, b.buf, b.slots, b.padding)


def joint_states_template(joints: tuple[str, ...], frame_id: str = "") -> CdrTemplate:
    """sensor_msgs/msg/JointState of the named ``joints`` (n): slots ``position_0`` ..
    ``position_{n-1}``, ``velocity_i``, ``effort_i``. Every array has n values (a signal
    a topic does not carry is NaN, as in the 1-DOF view): an empty float64 array before
    another one is serialized without alignment padding by Fast CDR but not by every
    decoder, so none is made."""
    b = _Builder()
    b.stamp()
    b.string(frame_id)
    b.uint32(len(joints))          # name: string[n]
    for joint in joints:
        b.string(joint)
    for kind in ("position", "velocity", "effort"):
        b.uint32(len(joints))
        for i in range(len(joints)):
            b.slot(f"{kind}_{i}", "<f8")
    return CdrTemplate(JOINT_STATE, b.buf, b.slots, b.padding)


def point_template(frame_id: str) -> CdrTemplate:
    """geometry_msgs/msg/PointStamped in ``frame_id``: slots ``x``, ``y``, ``z``."""
    b = _Builder()
    b.stamp()
    b.string(frame_id)
    for axis in "xyz":
        b.slot(axis, "<f8")
    return CdrTemplate(POINT_STAMPED, b.buf, b.slots, b.padding)


def wrench_template(frame_id: str) -> CdrTemplate:
    """geometry_msgs/msg/WrenchStamped in ``frame_id``: slots ``force_x`` .. ``torque_z``."""
    b = _Builder()
    b.stamp()
    b.string(frame_id)
    for part in ("force", "torque"):
        for axis in "xyz":
            b.slot(f"{part}_{axis}", "<f8")
    return CdrTemplate(WRENCH_STAMPED, b.buf, b.slots, b.padding)


def clock_template() -> CdrTemplate:
    """rosgraph_msgs/msg/Clock: the stamp is the clock."""
    b = _Builder()
    b.stamp()
    return CdrTemplate(CLOCK, b.buf, b.slots, b.padding)
