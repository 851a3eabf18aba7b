"""Rows of a :mod:`layouts` layout to and from ``std_msgs/Float64MultiArray``.

A message holds ``n`` rows of one layout: ``layout.dim[0]`` is labelled with the layout's
name (size n, stride n * width) and ``layout.dim[1]`` with its comma-separated field names
(size width, stride width), so any MCAP/ROS tool shows what each number is. Decoding checks
both labels and the length and raises :class:`DecodeError` with the reason; it works on any
object shaped like the message (an rclpy message or one decoded from a bag).
"""
from __future__ import annotations

import math
from array import array
from typing import Any, Iterable, Sequence

from .layouts import Delivery, Layout


class DecodeError(ValueError):
    """A message that does not match the expected layout (the reason is the message)."""


def flatten(layout: Layout, rows: Sequence[Any]) -> array:
    data = array("d")
    if layout.delivered:
        for d in rows:
            data.append(float(d.deliver_k))
            data.append(1.0 if d.valid else 0.0)
            data.extend(d.sample)
    else:
        for r in rows:
            data.extend(r)
    return data


def encode(layout: Layout, rows: Sequence[Any]):
    """A Float64MultiArray holding ``rows`` (NamedTuples, or Delivery for delivered layouts)."""
    from std_msgs.msg import Float64MultiArray, MultiArrayDimension
    msg = Float64MultiArray()
    width, n = layout.width, len(rows)
    msg.layout.dim = [
        MultiArrayDimension(label=layout.name, size=n, stride=n * width),
        MultiArrayDimension(label=",".join(layout.fields), size=width, stride=width),
    ]
    msg.data = flatten(layout, rows)
    return msg


def layout_of(msg: Any) -> tuple[str, tuple[str, ...]]:
    """(layout name, field names) as written in a message's labels."""
    dims = msg.layout.dim
    if len(dims) != 2:
        raise DecodeError(f"expected 2 layout dimensions, got {len(dims)}")
    return dims[0].label, tuple(dims[1].label.split(","))


def decode(layout: Layout, msg: Any, *, check_finite: bool = True) -> list[Any]:
    """The rows of ``msg``; DecodeError if its labels, sizes or values do not fit ``layout``."""
    name, fields = layout_of(msg)
    if name != layout.name:
        raise DecodeError(f"layout {name!r}, expected {layout.name!r}")
    if fields != layout.fields:
        raise DecodeError(f"fields {','.join(fields)!r} do not match {layout.name}")
    data = msg.data
    width = layout.width
    n = msg.layout.dim[0].size
    if len(data) != n * width or msg.layout.dim[1].size != width:
        raise DecodeError(f"{len(data)} values for {n} rows of {width} fields")
    if check_finite and not all(map(math.isfinite, data)):
        raise DecodeError("NaN or Inf in the data")
    return rows_from_flat(layout, data, n)


def rows_from_flat(layout: Layout, data: Sequence[float], n: int) -> list[Any]:
    width, row = layout.width, layout.row
    out = []
    if layout.delivered:
        for i in range(n):
            base = i * width
            out.append(Delivery(int(data[base]), data[base + 1] != 0.0,
                                row(*data[base + 2:base + width])))
    else:
        for i in range(n):
            out.append(row(*data[i * width:(i + 1) * width]))
    return out


def iter_rows(layout: Layout, messages: Iterable[Any]) -> Iterable[Any]:
    for msg in messages:
        yield from decode(layout, msg, check_finite=False)
