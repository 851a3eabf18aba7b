"""The lock-step hot paths' shortcuts equal their plain definitions, bit for bit.

Every step of every run passes through these; each was rewritten for speed (issue 14) and
must give exactly what the straightforward code gives. The whole-run check is
test_bit_identity (the CSV hashes of all controllers and cases); these pin each piece alone.
"""
from __future__ import annotations

import math
from array import array

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from rclpy.serialization import deserialize_message, serialize_message
from std_msgs.msg import Float64MultiArray

from teleop_channel import codec
from teleop_channel.wire import _wire_header, wire_encode_rows
from teleop_channel.parameters import NODE_PARAMETERS, RCLPY_PARAMETERS, describe
from teleop_channel.guard import DeliveryGuard
from teleop_control import registry
from teleop_plants.layouts import Delivery
from teleop_plants.plant import (DIVERGENCE_LIMIT, PlantParams, PlantState, diverging,
                                  plant_derivative, rk4_step)
from teleop_scenario.config import describe_key, flat_keys

LAY = registry.get("smc").layouts
floats = st.one_of(st.floats(allow_nan=True, allow_infinity=True),
                   st.sampled_from([0.0, -0.0, 1e3, -1e3, 1e3 + 1e-9, 1e308, -1e308, math.nan]))
finite = st.floats(min_value=-1e3, max_value=1e3, allow_nan=False)


def test_diverging_at_the_limit():
    assert not diverging(DIVERGENCE_LIMIT, -DIVERGENCE_LIMIT, 0.0)
    assert diverging(math.nextafter(DIVERGENCE_LIMIT, math.inf))
    assert diverging(1e308, 1e308, 1e308)          # the sum overflows: still diverging
    assert diverging(math.inf, -math.inf)          # the sum is NaN
    assert not diverging()


@settings(max_examples=50)
@given(st.lists(st.lists(floats, min_size=len(LAY.master_sample.fields),
                         max_size=len(LAY.master_sample.fields)), max_size=60),
       st.sampled_from(["", "ab12"]))
def test_rows_pack_as_the_array_did(values, run_id):
    lay = LAY.master_sample
    rows = [lay.row(*v) for v in values]
    flat = array("d")
    for r in rows:
        flat.extend(r)
    assert wire_encode_rows(lay, rows, run_id) == _wire_header(lay, len(rows), run_id) + \
        flat.tobytes()


def test_rows_are_the_message_rclpy_would_send():
    """(Byte equality is not asked: rclpy's serializer leaves its padding bytes unset.)"""
    lay = LAY.master_telemetry
    rows = [lay.row(*[float(i * 100 + j) for j in range(lay.width)]) for i in range(7)]
    got = deserialize_message(wire_encode_rows(lay, rows, "r1"), Float64MultiArray)
    want = codec.encode(lay, rows, "r1")
    assert got == want and len(serialize_message(want)) == len(wire_encode_rows(lay, rows, "r1"))


def test_a_row_of_the_wrong_width_is_refused():
    lay = LAY.master_sample
    with pytest.raises(ValueError, match="values for 2 rows"):
        wire_encode_rows(lay, [lay.row(*[0.0] * lay.width), (1.0, 2.0)])


def _plain_rk4(params, state, t, dt, tau, f_ext):
    """RK4 through plant_derivative, as rk4_step was written before it was inlined."""
    x, v = state.x, state.v
    h = 0.5 * dt
    k1x, k1v = plant_derivative(params, t, x, v, tau, f_ext)
    k2x, k2v = plant_derivative(params, t + h, x + h * k1x, v + h * k1v, tau, f_ext)
    k3x, k3v = plant_derivative(params, t + h, x + h * k2x, v + h * k2v, tau, f_ext)
    k4x, k4v = plant_derivative(params, t + dt, x + dt * k3x, v + dt * k3v, tau, f_ext)
    s = dt / 6.0
    return PlantState(x + s * (k1x + 2.0 * k2x + 2.0 * k3x + k4x),
                      v + s * (k1v + 2.0 * k2v + 2.0 * k3v + k4v))


@given(finite, finite, finite, finite, st.floats(min_value=0.0, max_value=100.0))
def test_rk4_inlined_equals_the_stage_formulation(x, v, tau, k_spring, t):
    params = PlantParams(m=0.7, c=1.3)

    def f_ext(t, x, v):
        return -k_spring * x - 0.5 * v + math.sin(t)
    got = rk4_step(params, PlantState(x, v), t, 0.001, tau, f_ext)
    want = _plain_rk4(params, PlantState(x, v), t, 0.001, tau, f_ext)
    assert (got.x, got.v) == (want.x, want.v)


def test_every_parameter_keeps_its_description():
    """describe() looks the arm keys up only when a name is neither a 1-DOF key nor a node
    parameter; the result is what the scenario-first lookup over flat_keys() gave."""
    keys = set(flat_keys())
    names = keys | set(NODE_PARAMETERS) | set(RCLPY_PARAMETERS) | {"no.such.key"}
    for name in names:
        want = describe_key(name) if name in keys else NODE_PARAMETERS.get(name, "")
        assert describe(name) == want, name


def _plain_rows(layout, data, n):
    width, row = layout.width, layout.row
    if layout.delivered:
        return [Delivery(int(data[i * width]), data[i * width + 1] == 1.0,
                         row(*data[i * width + 2:(i + 1) * width])) for i in range(n)]
    return [row(*data[i * width:(i + 1) * width]) for i in range(n)]


@settings(max_examples=50)
@given(st.sampled_from([LAY.master_sample, LAY.slave_delivery, LAY.master_telemetry]),
       st.integers(0, 20), st.data())
def test_rows_from_flat_equals_row_by_row(layout, n, draw):
    values = draw.draw(st.lists(finite, min_size=n * layout.width, max_size=n * layout.width))
    data = array("d", values)
    got = codec.rows_from_flat(layout, data, n)
    assert got == _plain_rows(layout, data, n)
    assert [type(r) for r in got] == [type(r) for r in _plain_rows(layout, data, n)]


def test_a_huge_but_finite_message_is_not_refused():
    lay = LAY.master_sample
    row = lay.row(*([0.0] + [1e308] * (lay.width - 1)))
    raw = wire_encode_rows(lay, [row, row._replace(k=1.0)])
    assert len(codec.decode(lay, deserialize_message(raw, Float64MultiArray))) == 2
    bad = wire_encode_rows(lay, [row._replace(t=math.nan)])
    with pytest.raises(codec.DecodeError, match="NaN or Inf"):
        codec.decode(lay, deserialize_message(bad, Float64MultiArray))


def _guard_state(g):
    return (dict(g.counts), g.accepted, g.last_deliver, g.newest)


@settings(max_examples=300)
@given(st.integers(1, 5), st.integers(0, 3), st.integers(-3, 30), st.integers(-2, 30),
       st.integers(-2, 30), st.lists(st.tuples(st.integers(-2, 40), st.booleans(),
                                                st.integers(-1, 40)), max_size=6),
       st.booleans())
def test_admit_run_equals_admitting_row_by_row(delay, extra, k_now, last_deliver, newest,
                                               rows, consecutive):
    """Whenever admit_run takes a message, admitting its rows one by one takes every row and
    leaves the same state; when it does not, it changed nothing."""
    if consecutive and rows:       # the common shape, so that the True branch is exercised
        d0, k0 = rows[0][0], rows[0][0] - delay - (rows[0][2] % (extra + 1))
        rows = [(d0 + i, True, k0 + i) for i in range(len(rows))]
    sample = LAY.master_sample.row
    deliveries = [Delivery(d, v, sample(*([float(k)] + [0.0] * (len(sample._fields) - 1))))
                  for d, v, k in rows]
    fast, slow = DeliveryGuard(delay, max_ahead=8, max_extra_steps=extra), \
        DeliveryGuard(delay, max_ahead=8, max_extra_steps=extra)
    for g in (fast, slow):
        g._last_deliver, g._newest = last_deliver, float(newest)
    before = _guard_state(fast)
    took = fast.admit_run([float(d) for d, _, _ in rows], [1.0 if v else 0.0 for _, v, _ in rows],
                          [float(k) for _, _, k in rows], k_now)
    admitted = slow.filter(deliveries, k_now)
    if took:
        assert admitted == deliveries and _guard_state(fast) == _guard_state(slow)
    else:
        assert _guard_state(fast) == before


# ---- the reference simulator's per-step shortcuts (each against its plain form) ----------
def _plain_diverging(*values):
    return any(not math.isfinite(v) or abs(v) > DIVERGENCE_LIMIT for v in values)


@given(st.lists(floats, max_size=5))
def test_diverging_is_the_isfinite_and_limit_test(values):
    assert diverging(*values) == _plain_diverging(*values)


def _plain_desired(p, t):
    from teleop_plants.path import _min_jerk
    s_up, ds_up = _min_jerk((t - p.t_rise) / p.rise_time)
    s_dn, ds_dn = _min_jerk((t - p.t_fall) / p.fall_time)
    return p.level * (s_up - s_dn), p.level * (ds_up / p.rise_time - ds_dn / p.fall_time)


@given(st.one_of(st.floats(min_value=-5.0, max_value=60.0), floats))
def test_desired_with_its_clamps_inline_is_the_min_jerk_of_each_segment(t):
    from teleop_plants.path import PathParams, desired
    p = PathParams()
    got, want = desired(p, t), _plain_desired(p, t)
    assert [math.copysign(1.0, g) for g in got] == [math.copysign(1.0, w) for w in want]
    assert all(g == w or (math.isnan(g) and math.isnan(w)) for g, w in zip(got, want))


@settings(max_examples=200)
@given(st.integers(-1, 6), st.lists(st.one_of(st.integers(-2, 12), floats), max_size=6))
def test_admit_consecutive_equals_admitting_one_by_one(last, ks):
    from teleop_channel.guard import SampleGuard
    rows = [LAY.master_sample.row(*([k] + [0.0] * 5)) for k in ks]
    fast, slow = SampleGuard(sequential=True), SampleGuard(sequential=True)
    fast._last = slow._last = last
    before = (dict(fast.counts), fast.accepted, fast._last)
    took = fast.admit_consecutive([float(k) for k in ks])
    admitted = [slow.admit(r) for r in rows]
    if took:
        assert all(admitted) and (dict(fast.counts), fast.accepted, fast._last) == (
            dict(slow.counts), slow.accepted, slow._last)
    else:
        assert (dict(fast.counts), fast.accepted, fast._last) == before
        assert not (ks and all(admitted))      # refused only what one by one refuses


def _relay_state(core):
    return (core.stats(), core.last_k, core.line.counts.as_dict(), core.line._last_k,
            dict(core.guard.counts), core.guard.accepted, core.guard._last)


@settings(max_examples=100)
@given(st.lists(st.lists(st.integers(0, 30), max_size=5), max_size=6))
def test_relay_send_of_consecutive_samples_equals_row_by_row(batches):
    """RelayCore.send takes a batch of the next samples at once (every impairment off):
    the same deliveries, types and counters as the guard and the line row by row."""
    from teleop_channel.relay_core import RelayCore
    from teleop_scenario.config import load_scenario
    sc = load_scenario(duration=0.1)
    fast, slow = RelayCore(sc, 0, lockstep=True), RelayCore(sc, 0, lockstep=True)
    k = 0
    for i, batch in enumerate(batches):
        # every other batch the next samples (the fast path), the rest as drawn
        ks = list(range(k, k + len(batch))) if i % 2 == 0 else batch
        rows = [fast.rest._replace(k=float(j)) for j in ks]
        want = slow._stamped(slow._guarded(rows))
        got = fast.send(rows)
        assert got == want and [type(d) for d in got] == [type(d) for d in want]
        assert [type(d.deliver_k) for d in got] == [type(d.deliver_k) for d in want]
        assert _relay_state(fast) == _relay_state(slow)
        k = int(slow.last_k) + 1


@settings(max_examples=100)
@given(st.lists(st.tuples(st.integers(0, 40), st.booleans(), st.integers(-1, 40)),
                max_size=12), st.integers(0, 45))
def test_inbox_take_equals_offering_each_due_sample(rows, k):
    from teleop_channel.delay import Inbox
    rows = sorted(rows)
    rest = LAY.slave_sample.row(-1.0, 0.0, 0.0, 0.0, 0.0)
    deliveries = [Delivery(d, v, rest._replace(k=float(sk))) for d, v, sk in rows]
    fast, slow = Inbox(rest), Inbox(rest)
    fast.extend(deliveries)
    for d in deliveries:
        slow.add(d)
    held = slow.held
    for d in deliveries:        # take(), written with offer()
        if d.deliver_k <= k and d.valid:
            slow.offer(d.sample)
        held = slow.held
    assert fast.take(k) is held
    assert (fast.horizon, fast.accepted, fast.stale) == (slow.horizon, slow.accepted,
                                                          slow.stale)


def test_the_simulator_hands_sinks_chunks_of_chunk_rows_between_progress_calls():
    """The rows go into arrays 64 at a time; the sinks still get CHUNK rows a chunk (the
    last shorter), equal to the kept trajectory, each right after the row that fills it,
    between the progress calls of the steps around it."""
    import numpy as np
    from teleop_runs.sim import CHUNK, run_reference
    from teleop_scenario.config import load_scenario
    sc = load_scenario(controller="impedance", duration=9.0)
    events, chunks = [], []

    def sink(chunk):
        events.append(("chunk", len(chunk)))
        chunks.append(chunk)
    res = run_reference(sc, sinks=[sink], progress=lambda k, n: events.append(("at", k)))
    assert [e for e in events if e[0] == "chunk"] == [("chunk", CHUNK), ("chunk", CHUNK),
                                                      ("chunk", 9000 - 2 * CHUNK)]
    assert events.index(("chunk", CHUNK)) == events.index(("at", 4000)) + 1
    assert events[-1] == ("chunk", 9000 - 2 * CHUNK)
    for side in ("master", "slave"):
        for name, col in getattr(res.trajectory, side).items():
            joined = np.concatenate([getattr(c, side)[name] for c in chunks])
            assert joined.tobytes() == col.tobytes(), name
