"""``geometry_msgs/msg/Twist`` as bytes: the operator's input from the browser (no ROS).

The one place of the Twist's layout: six float64 in :data:`TWIST_FIELDS` order (m/s and
rad/s), after CDR's 4-byte encapsulation header, or the same fields as JSON (what a
Foxglove client sends when the server accepts ``json``). The live view's server decodes a
client's message with :func:`decode_twist` and passes it on as :func:`encode_twist`'s
bytes; the master station decodes those (teleop_master.operator_input).
"""
from __future__ import annotations

import json
import math
import struct

TWIST = "geometry_msgs/msg/Twist"
TWIST_FIELDS = ("linear.x", "linear.y", "linear.z", "angular.x", "angular.y", "angular.z")

_CDR_LE = b"\x00\x01\x00\x00"       # the encapsulation header: plain CDR, little endian
_CDR_BE = b"\x00\x00\x00\x00"
_VALUES = struct.Struct("<6d")


class TwistDecodeError(ValueError):
    """Not a Twist of the given encoding (or a value not finite)."""


def encode_twist(values: tuple[float, ...]) -> bytes:
    """A Twist's CDR bytes (little endian) from its six values in :data:`TWIST_FIELDS`
    order (m/s, rad/s)."""
    return _CDR_LE + _VALUES.pack(*values)


def decode_twist(data: bytes, encoding: str = "cdr") -> tuple[float, ...]:
    """The six values of a Twist in :data:`TWIST_FIELDS` order from its ``cdr`` or
    ``json`` bytes; TwistDecodeError if they are not one, or a value is not finite."""
    if encoding == "cdr":
        head = bytes(data[:4])
        if len(data) < 4 + _VALUES.size or head not in (_CDR_LE, _CDR_BE):
            raise TwistDecodeError(f"not a CDR Twist ({len(data)} bytes)")
        values = struct.unpack_from("<6d" if head == _CDR_LE else ">6d", data, 4)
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
