"""The lock-step hot paths' shortcuts equal their plain definitions, bit for bit.

Every step of every run passes through these; each was rewritten for speed (issue 14) and
must give exactly what the straightforward code gives. The whole-run check is
test_bit_identity (the CSV hashes of all controllers and cases); these pin each piece alone.
"""
from __future__ import annotations

import math
from array import array

from hypothesis import given, settings
from hypothesis import strategies as st
from rclpy.serialization import deserialize_message, serialize_message
from std_msgs.msg import Float64MultiArray

from teleop_channel import codec
from teleop_channel.node_tools import _wire_header, wire_encode_rows
from teleop_channel.parameters import NODE_PARAMETERS, RCLPY_PARAMETERS, describe
from teleop_control import registry
from teleop_plants.plant import DIVERGENCE_LIMIT, PlantParams, PlantState, diverging, rk4_step
from teleop_scenario.config import describe_key, flat_keys

LAY = registry.get("smc").layouts
floats = st.one_of(st.floats(allow_nan=True, allow_infinity=True),
                   st.sampled_from([0.0, -0.0, 1e3, -1e3, 1e3 + 1e-9, 1e308, -1e308, math.nan]))
finite = st.floats(min_value=-1e3, max_value=1e3, allow_nan=False)


def _plain_diverging(*values: float) -> bool:
    return any(not math.isfinite(v) or abs(v) > DIVERGENCE_LIMIT for v in values)


@given(st.lists(floats, max_size=6))
def test_diverging_equals_its_definition(values):
    assert diverging(*values) == _plain_diverging(*values)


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
    try:
        wire_encode_rows(lay, [lay.row(*[0.0] * lay.width), (1.0, 2.0)])
    except ValueError as err:
        assert "values for 2 rows" in str(err)
    else:
        raise AssertionError("a short row was packed")


def _plain_rk4(params, state, t, dt, tau, f_ext):
    def deriv(t, x, v):
        return v, (tau + f_ext(t, x, v) - params.c * v) / params.m
    x, v = state.x, state.v
    h = 0.5 * dt
    k1x, k1v = deriv(t, x, v)
    k2x, k2v = deriv(t + h, x + h * k1x, v + h * k1v)
    k3x, k3v = deriv(t + h, x + h * k2x, v + h * k2v)
    k4x, k4v = deriv(t + dt, x + dt * k3x, v + dt * k3v)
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
