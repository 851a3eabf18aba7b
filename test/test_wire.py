"""wire.wire_checked, every receiver's hot path, gives what wire_own + codec.checked_data give.

Its fast path (a header byte for byte the one wire_encode writes) skips the parse; anything
else takes the general path. Both must accept, refuse and count exactly alike.
"""
from __future__ import annotations

import math

from hypothesis import given, settings
from hypothesis import strategies as st
from rclpy.serialization import serialize_message

from teleop_channel import codec, wire
from teleop_control import registry
from teleop_plants.layouts import Delivery

LAY = registry.get("smc").layouts
values = st.one_of(st.floats(-1e3, 1e3), st.sampled_from([math.nan, math.inf, 0.5, -1.0]))


def _general(layout, raw, run_id):
    """The plain definition: parse, check the run, check everything."""
    foreign = []
    try:
        msg = wire.wire_own(raw, run_id, foreign.append)
        return ("ok", None if msg is None else codec.checked_data(layout, msg)), foreign
    except codec.DecodeError as err:
        return ("error", str(err)), foreign


def _fast(layout, raw, run_id):
    foreign = []
    try:
        return ("ok", wire.wire_checked(layout, raw, run_id, foreign.append)), foreign
    except codec.DecodeError as err:
        return ("error", str(err)), foreign


def _same(layout, raw, run_id):
    got, want = _fast(layout, raw, run_id), _general(layout, raw, run_id)
    if got[0][0] == "ok" and got[0][1] is not None:
        (data, n), (wdata, wn) = got[0][1], want[0][1]
        assert (list(data), n) == (list(wdata), wn) and type(data) is type(wdata)
        assert got[1] == want[1]
    else:
        assert got == want
    return got


@settings(max_examples=200)
@given(st.integers(0, 12), st.data(), st.sampled_from(["", "r1", "ab12"]))
def test_samples_as_the_general_path(n, draw, run_id):
    lay = LAY.master_sample
    rows = [lay.row(*([float(k)] + draw.draw(st.lists(values, min_size=lay.width - 1,
                                                         max_size=lay.width - 1))))
            for k in range(n)]
    if n and draw.draw(st.booleans()):               # a non-integer or negative step index
        rows[-1] = rows[-1]._replace(k=draw.draw(st.sampled_from([0.5, -1.0, math.nan])))
    _same(lay, wire.wire_encode_rows(lay, rows, run_id), run_id)


@settings(max_examples=200)
@given(st.lists(st.tuples(st.integers(-2, 30), st.sampled_from([0.0, 1.0, 0.5]),
                          st.integers(-2, 30)), max_size=8))
def test_deliveries_as_the_general_path(cells):
    lay = LAY.slave_delivery
    inner = lay.width - 3
    rows = [(float(dk), valid, float(k)) + (0.25,) * inner for dk, valid, k in cells]
    raw = wire.wire_encode(lay, [v for r in rows for v in r], len(rows), "r1")
    _same(lay, raw, "r1")


def test_a_canonical_message_skips_the_parse(monkeypatch):
    lay = LAY.master_sample
    rows = [lay.row(*([float(k)] + [0.5] * (lay.width - 1))) for k in range(3)]
    raw = wire.wire_encode_rows(lay, rows, "r1")

    def no_parse(*args):
        raise AssertionError("parsed")
    monkeypatch.setattr(wire, "wire_own", no_parse)
    data, n = wire.wire_checked(lay, raw, "r1", no_parse)
    assert n == 3 and codec.rows_from_flat(lay, data, n) == rows


def test_another_runs_message_is_reported_and_dropped():
    lay = LAY.master_sample
    raw = wire.wire_encode_rows(lay, [lay.row(*[1.0] * lay.width)], "theirs")
    (status, result), foreign = _same(lay, raw, "mine")
    assert (status, result, foreign) == ("ok", None, ["theirs"])


def test_rclpy_bytes_and_empty_messages_take_the_general_path():
    lay = LAY.master_sample
    rows = [lay.row(*([float(k)] + [2.0] * (lay.width - 1))) for k in range(4)]
    (status, (data, n)), _ = _same(lay, serialize_message(codec.encode(lay, rows, "r1")), "r1")
    assert status == "ok" and codec.rows_from_flat(lay, data, n) == rows
    (status, (data, n)), _ = _same(lay, wire.wire_encode_rows(lay, [], "r1"), "r1")
    assert (status, len(data), n) == ("ok", 0, 0)


def test_a_header_that_does_not_fit_its_body_is_read_as_the_general_path_reads_it():
    lay = LAY.master_sample
    rows = [lay.row(*([float(k)] + [2.0] * (lay.width - 1))) for k in range(3)]
    raw = wire.wire_encode_rows(lay, rows, "r1")
    head = len(wire._wire_header(lay, 3, "r1"))
    extra = raw + raw[head:head + 8 * lay.width]       # a fourth row the header does not count
    (status, (data, n)), _ = _same(lay, extra, "r1")
    assert (status, n) == ("ok", 3)            # as the general path: the bytes past it unread
    other = LAY.slave_sample
    (status, message), _ = _same(other, raw, "r1")      # the wrong layout
    assert status == "error" and "expected" in message


def test_delivery_rows_survive_the_fast_path():
    lay = LAY.slave_delivery
    sample = LAY.slave_sample.row(*([4.0] + [0.5] * (LAY.slave_sample.width - 1)))
    rows = [Delivery(5, True, sample)]
    data, n = wire.wire_checked(lay, wire.wire_encode_rows(lay, rows, "r1"), "r1", print)
    assert codec.rows_from_flat(lay, data, n) == rows
