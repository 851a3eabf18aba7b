"""Rows of a :mod:`layouts` layout to and from ``std_msgs/Float64MultiArray``.

A message holds ``n`` rows of one layout: ``layout.dim[0]`` is labelled with the layout's
name (size n, stride n * width) and ``layout.dim[1]`` with its comma-separated field names
(size width, stride width), so any MCAP/ROS tool shows what each number is. Decoding works
on any object shaped like the message (an rclpy message or one decoded from a bag) and
raises :class:`DecodeError`, whose message is the reason, for anything that does not fit;
it never raises anything else, whatever the input. It checks:

* the structure: two dimensions with string labels and integer sizes and strides, the
  layout's name and field names, ``len(data) == n * width``, numbers only;
* the values: no NaN or Inf (unless ``check_finite=False``, as for bags, whose telemetry
  holds NaN where nothing was measured yet);
* the step indices, always: every k and deliver_k an integer in [-1, 2**53) (exact as
  float64); a row's k >= 0 except the rest sample (k = -1) of a tick; ``valid`` 0 or 1;
  a valid delivery is delivered at least one step after its sample (deliver_k >= k + 1),
  or is a real-time one (deliver_k = -1); a tick (valid = 0) has a delivery step >= 0; one
  message holds lock-step or real-time rows, not both, and lock-step rows in nondecreasing
  deliver_k order (the order an Inbox needs).

What depends on the run (the channel delay, the peer's progress, what arrived before) is
checked by :mod:`guard`.

Run isolation: a message of a run with a run id (teleop-launch draws one per run) has a
third dimension labelled ``run=<id>`` (size 1, stride 1), so two runs sharing a ROS domain
tell their messages apart (:func:`run_of`) and nothing else changes: no field, no index,
old bags (two dimensions: no run id) decode as before.
"""
from __future__ import annotations

import math
import operator
from array import array
from typing import Any
from collections.abc import Sequence

from teleop_plants.layouts import Delivery, Layout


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


RUN_PREFIX = "run="          # the label of the third dimension: run=<run id>


def run_label(run_id: str) -> str:
    return f"{RUN_PREFIX}{run_id}"


def encode(layout: Layout, rows: Sequence[Any], run_id: str = ""):
    """A Float64MultiArray holding ``rows`` (NamedTuples, or Delivery for delivered layouts),
    tagged with ``run_id`` unless it is empty."""
    from std_msgs.msg import Float64MultiArray, MultiArrayDimension
    msg = Float64MultiArray()
    width, n = layout.width, len(rows)
    msg.layout.dim = [
        MultiArrayDimension(label=layout.name, size=n, stride=n * width),
        MultiArrayDimension(label=",".join(layout.fields), size=width, stride=width),
    ]
    if run_id:
        msg.layout.dim.append(MultiArrayDimension(label=run_label(run_id), size=1, stride=1))
    msg.data = flatten(layout, rows)
    return msg


_MAX_INDEX = float(2 ** 53)       # step indices are exact in float64 below this
_TEXT = (str, bytes, bytearray, memoryview)


def _int(value: Any, what: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        try:
            value = operator.index(value)      # numpy integers
        except Exception:
            raise DecodeError(f"{what} = {value!r:.40}: not an integer") from None
    return int(value)


def _dims(msg: Any) -> tuple[Any, Any]:
    try:
        dims = list(msg.layout.dim)
    except Exception as err:
        raise DecodeError(f"no layout dimensions ({type(err).__name__})") from None
    if len(dims) == 3:
        label = getattr(dims[2], "label", None)
        if not (isinstance(label, str) and label.startswith(RUN_PREFIX)):
            raise DecodeError(f"a third layout dimension {label!r:.40} that is not "
                              f"{RUN_PREFIX}<run id>")
    elif len(dims) != 2:
        raise DecodeError(f"expected 2 layout dimensions (3 with a run id), got {len(dims)}")
    return dims[0], dims[1]


def run_of(msg: Any) -> str:
    """The run id a message carries ('' for none); DecodeError if its dimensions are wrong."""
    _dims(msg)
    dims = msg.layout.dim
    return dims[2].label[len(RUN_PREFIX):] if len(dims) == 3 else ""


def _attr(obj: Any, name: str, what: str) -> Any:
    try:
        return getattr(obj, name)
    except Exception as err:
        raise DecodeError(f"{what} has no {name} ({type(err).__name__})") from None


def _label(dim: Any, which: str) -> str:
    label = _attr(dim, "label", which)
    if not isinstance(label, str):
        raise DecodeError(f"{which} label {label!r:.40}: not a string")
    return label


def layout_of(msg: Any) -> tuple[str, tuple[str, ...]]:
    """(layout name, field names) as written in a message's labels; DecodeError if none."""
    d0, d1 = _dims(msg)
    return _label(d0, "dim[0]"), tuple(_label(d1, "dim[1]").split(","))


def _data(msg: Any) -> Sequence[float]:
    data = _attr(msg, "data", "the message")
    if isinstance(data, array) and data.typecode == "d":
        return data
    if isinstance(data, _TEXT) or data is None:
        raise DecodeError(f"data is {type(data).__name__}, not a sequence of numbers")
    try:
        return array("d", data)
    except OverflowError:
        raise DecodeError("a value too large for float64 in the data") from None
    except Exception:
        raise DecodeError("data is not a sequence of numbers") from None


def decode(layout: Layout, msg: Any, *, check_finite: bool = True) -> list[Any]:
    """The rows of ``msg``; DecodeError if its labels, sizes or values do not fit ``layout``."""
    data, n = checked_data(layout, msg, check_finite=check_finite)
    return rows_from_flat(layout, data, n)


def checked_data(layout: Layout, msg: Any, *,
                 check_finite: bool = True) -> tuple[Sequence[float], int]:
    """(flat values, rows) of ``msg`` after every check of :func:`decode` (DecodeError if
    one fails), without building the rows: what a relay that forwards whole batches
    needs."""
    d0, d1 = _dims(msg)
    name, field_text = _label(d0, "dim[0]"), _label(d1, "dim[1]")
    if name != layout.name:
        raise DecodeError(f"layout {name!r:.60}, expected {layout.name!r}")
    if tuple(field_text.split(",")) != layout.fields:
        raise DecodeError(f"fields {field_text!r:.60} do not match {layout.name}")
    width = layout.width
    n = _int(_attr(d0, "size", "dim[0]"), "dim[0].size")
    if n < 0:
        raise DecodeError(f"dim[0].size = {n}: negative")
    if _int(_attr(d1, "size", "dim[1]"), "dim[1].size") != width:
        raise DecodeError(f"dim[1].size is not the width {width} of {layout.name}")
    if (_int(_attr(d0, "stride", "dim[0]"), "dim[0].stride") != n * width
            or _int(_attr(d1, "stride", "dim[1]"), "dim[1].stride") != width):
        raise DecodeError(f"strides do not fit {n} rows of {width} fields")
    data = _data(msg)
    if len(data) != n * width:
        raise DecodeError(f"{len(data)} values for {n} rows of {width} fields")
    return check_values(layout, data, check_finite=check_finite), n


def check_values(layout: Layout, data: Sequence[float], *,
                 check_finite: bool = True) -> Sequence[float]:
    """``data`` (the flat values of whole rows of ``layout``) after the value checks of
    :func:`decode`: finite (unless ``check_finite`` is False), integer step indices in
    range, delivery rows consistent; DecodeError if one fails. What a receiver whose
    layout, sizes and strides are known by construction still has to check."""
    # the sum of finite values is finite unless it overflows: only then look value by value
    if check_finite and not math.isfinite(sum(data)) and not all(map(math.isfinite, data)):
        raise DecodeError("NaN or Inf in the data")
    if layout.delivered:
        _check_deliveries(data, layout.width)
    else:
        _check_indices(data[0::layout.width], "k", lowest=0.0)
    return data


def _check_indices(values: Sequence[float], what: str, lowest: float) -> None:
    if not all(map(float.is_integer, values)):
        raise DecodeError(f"{what}: not an integer step index (or NaN/Inf)")
    if values and (min(values) < lowest or max(values) >= _MAX_INDEX):
        raise DecodeError(f"{what}: step index out of range [{lowest:g}, 2**53)")


def _deliveries_fine(deliver, valid, ks) -> bool:
    """The rules of _check_deliveries on the common shapes, fast; False: look closer."""
    n = len(deliver)
    if min(valid) == 1.0:                       # no tick
        if min(ks) < 0.0:
            return False
        if deliver[0] == -1.0:                  # real-time
            return deliver.count(-1.0) == n
        return (min(map(operator.sub, deliver, ks)) >= 1.0
                and all(map(operator.le, deliver, deliver[1:])))
    return False


def _check_deliveries(data: Sequence[float], width: int) -> None:
    deliver, valid, ks = data[0::width], data[1::width], data[2::width]
    if valid.count(0.0) + valid.count(1.0) != len(valid):
        raise DecodeError("valid: not 0 or 1")
    _check_indices(deliver, "deliver_k", lowest=-1.0)
    _check_indices(ks, "k", lowest=-1.0)
    if not deliver or _deliveries_fine(deliver, valid, ks):
        return
    realtime = deliver[0] == -1.0
    last = -1.0
    for dk, v, k in zip(deliver, valid, ks):
        if (dk == -1.0) != realtime:
            raise DecodeError("rows of lock-step (deliver_k >= 0) and real-time "
                              "(deliver_k = -1) deliveries in one message")
        if v == 1.0:
            if k < 0.0:
                raise DecodeError(f"a valid delivery of sample k = {k:g}")
            if not realtime and dk < k + 1.0:
                raise DecodeError(f"sample {k:g} delivered at step {dk:g}: not after it")
        elif realtime:
            raise DecodeError("a tick (valid = 0) without a delivery step")
        if dk < last:
            raise DecodeError(f"deliver_k {dk:g} after {last:g}: out of order")
        last = dk


def delivered_flat(data: Sequence[float], n: int, width: int, delay_steps: int) -> array:
    """The flat values of ``n`` samples (``data``: n rows of ``width`` values, k first)
    delivered D = ``delay_steps`` steps after they were sent: per row deliver_k = k + D,
    valid = 1, then the sample; what :func:`flatten` gives for
    ``Delivery(k + D, True, sample)`` rows, built column by column."""
    out_width = width + 2
    out = array("d", bytes(8 * n * out_width))
    out[0::out_width] = array("d", [k + delay_steps for k in data[0::width]])
    out[1::out_width] = array("d", [1.0]) * n
    for j in range(width):
        out[2 + j::out_width] = data[j::width]
    return out


def rows_from_flat(layout: Layout, data: Sequence[float], n: int) -> list[Any]:
    """The rows of n x width flat values (built column-wise: zip over the columns' slices
    and the row types' _make, a third faster than a slice and a call per row)."""
    width, row = layout.width, layout.row
    data = data[:n * width]
    if layout.delivered:
        samples = map(row._make, zip(*[data[i::width] for i in range(2, width)]))
        return list(map(Delivery._make, zip(map(int, data[0::width]),
                                            [v == 1.0 for v in data[1::width]], samples)))
    return list(map(row._make, zip(*[data[i::width] for i in range(width)])))

