"""The operator in the browser: the target's limits and hold (pure, against analytic answers),
the live server's client publishing (a foxglove.websocket.v1 client over `websockets`, as the
Foxglove app speaks it), and a real-time launch driven from such a client (docs/view.md)."""
from __future__ import annotations

import asyncio
import json
import math
import struct
import time

import pytest

from teleop_bringup.view.operator_inlet import (OPERATOR_TOPIC, TWIST, OperatorInlet,
                                                TwistDecodeError, decode_twist, encode_twist)
from teleop_plants.operator_target import OperatorTarget, TargetLimits, TargetState

DT = 1e-3
LIM = TargetLimits(rate_limit=1.0, low=-0.5, high=2.5, hold_after=0.5)


def drive(target: OperatorTarget, u, steps: int, k0: int = 0, every: int | None = 1):
    """``steps`` steps from k0, the command u given every ``every`` steps (None: never)."""
    for k in range(k0, k0 + steps):
        if every is not None and (k - k0) % every == 0:
            target.command(u, k * DT)
        target.step(k * DT)
    return k0 + steps


# ---- the target (teleop_plants.operator_target) ------------------------------------------
def test_target_waits_at_its_start_until_a_command():
    tg = OperatorTarget((0.3,), DT, LIM)
    assert tg.state is TargetState.WAITING
    drive(tg, None, 100, every=None)
    assert tg.position == (0.3,) and tg.velocity == (0.0,)


def test_target_integrates_the_rate():
    tg = OperatorTarget((0.0,), DT, LIM)
    drive(tg, (0.4,), 250)
    assert tg.state is TargetState.DRIVING
    assert tg.position[0] == pytest.approx(0.4 * 0.25, abs=1e-12)   # u t
    assert tg.velocity == (pytest.approx(0.4),)
    x, v = tg.at(249.5 * DT)                       # within the last step: linear in t
    assert x[0] == pytest.approx(0.4 * 0.2495, abs=1e-12) and v[0] == pytest.approx(0.4)


def test_target_rate_limited():
    tg = OperatorTarget((0.0,), DT, LIM)
    drive(tg, (-7.0,), 300)
    assert tg.position[0] == pytest.approx(-0.3, abs=1e-12)       # -rate_limit t
    assert tg.velocity == (pytest.approx(-1.0),)
    assert tg.clipped == 300


def test_target_range_limited():
    tg = OperatorTarget((2.4,), DT, LIM)
    drive(tg, (1.0,), 400)                          # 0.4 rad asked, 0.1 rad left
    assert tg.position == (2.5,) and tg.velocity == (0.0,)
    assert OperatorTarget((9.0,), DT, LIM).position == (2.5,)      # a start out of range


def test_target_holds_when_the_client_stops():
    tg = OperatorTarget((0.0,), DT, LIM)
    k = drive(tg, (0.5,), 100)                      # the last command at step 99 (t = 0.099)
    k = drive(tg, None, 1000, k0=k, every=None)
    # it moves until t - 0.099 > hold_after: steps 100 .. 599, then holds
    assert tg.state is TargetState.HOLDING
    assert tg.position[0] == pytest.approx(0.5 * 0.600, abs=1e-12)
    assert tg.velocity == (0.0,)
    drive(tg, (-0.5,), 10, k0=k)                    # a new command drives again
    assert tg.state is TargetState.DRIVING
    assert tg.position[0] == pytest.approx(0.3 - 0.005, abs=1e-12)


def test_target_holds_when_the_client_leaves():
    tg = OperatorTarget((0.0,), DT, LIM)
    k = drive(tg, (0.5,), 100)
    tg.release()
    drive(tg, None, 10, k0=k, every=None)
    assert tg.state is TargetState.HOLDING
    assert tg.position[0] == pytest.approx(0.05, abs=1e-12) and tg.velocity == (0.0,)


@pytest.mark.parametrize("u", [(math.nan,), (math.inf,), (0.1, 0.2)])
def test_target_refuses_a_bad_command(u):
    tg = OperatorTarget((0.0,), DT, LIM)
    assert not tg.command(u, 0.0)
    assert tg.refused == 1 and tg.state is TargetState.WAITING


def test_bad_limits_refused():
    with pytest.raises(ValueError):
        TargetLimits(low=1.0, high=0.0)


# ---- the inlet (teleop_bringup.view.operator_inlet) --------------------------------------
class Obj:
    def __init__(self, **kw):
        self.__dict__.update(kw)


def test_twist_round_trips_in_both_encodings():
    v = (0.5, -1.0, 0.0, 0.0, 0.0, 0.25)
    assert decode_twist(encode_twist(v), "cdr") == v
    text = json.dumps({"linear": {"x": 0.5, "y": -1.0, "z": 0}, "angular": {"z": 0.25}})
    assert decode_twist(text.encode(), "json") == v
    for bad, enc in ((b"\x00\x01\x00\x00" + b"\x00" * 8, "cdr"), (b"{", "json"),
                     (encode_twist((math.nan,) * 6), "cdr"), (encode_twist(v), "ros1")):
        with pytest.raises(TwistDecodeError):
            decode_twist(bad, enc)


def test_inlet_accepts_one_topic_and_schema_and_counts_the_rest():
    got, released = [], []
    inlet = OperatorInlet(got.append, lambda: released.append(1))
    a, b = Obj(id=1), Obj(id=2)
    inlet.on_client_advertise(a, Obj(id=5, topic=OPERATOR_TOPIC, schema_name=TWIST,
                                     encoding="cdr"))
    inlet.on_client_advertise(b, Obj(id=5, topic=OPERATOR_TOPIC, schema_name="std_msgs/msg/String",
                                     encoding="cdr"))
    inlet.on_client_advertise(b, Obj(id=6, topic="/cmd_vel", schema_name=TWIST, encoding="cdr"))
    inlet.on_client_advertise(b, Obj(id=7, topic=OPERATOR_TOPIC, schema_name=TWIST,
                                     encoding="protobuf"))
    inlet.on_message_data(a, 5, encode_twist((0.2, 0, 0, 0, 0, 0)))
    inlet.on_message_data(b, 5, encode_twist((0.2, 0, 0, 0, 0, 0)))     # b's 5: refused
    inlet.on_message_data(a, 5, b"junk")
    assert [decode_twist(g, "cdr")[0] for g in got] == [0.2]
    s = inlet.summary()
    assert s["messages"] == 1 and s["channels"] == 1
    assert s["refused"] == {"topic": 1, "schema": 1, "encoding": 1, "channel": 1,
                            "undecodable": 1}
    inlet.on_client_unadvertise(b, 5)
    assert released == []
    inlet.on_client_unadvertise(a, 5)
    assert released == [1]


# ---- the live server (teleop_bringup.view.live) ------------------------------------------
SUBPROTOCOLS = ["foxglove.websocket.v1", "foxglove.sdk.v1"]


async def connect(port: int):
    import websockets
    ws = await websockets.connect(f"ws://127.0.0.1:{port}", subprotocols=SUBPROTOCOLS,
                                  max_size=None)
    while True:
        op = json.loads(await asyncio.wait_for(ws.recv(), 5.0))
        if op["op"] == "serverInfo":
            return ws, op


def advertise(ws, channel_id: int, schema: str = TWIST, topic: str = OPERATOR_TOPIC,
              encoding: str = "cdr"):
    return ws.send(json.dumps({"op": "advertise", "channels": [{
        "id": channel_id, "topic": topic, "encoding": encoding, "schemaName": schema,
        "schemaEncoding": "ros2msg", "schema": ""}]}))


def publish(ws, channel_id: int, data: bytes):
    return ws.send(struct.pack("<BI", 1, channel_id) + data)


async def statuses(ws, wait: float = 1.0) -> list[str]:
    """The status messages the server sent within ``wait`` s."""
    found, end = [], time.monotonic() + wait
    while time.monotonic() < end:
        try:
            msg = await asyncio.wait_for(ws.recv(), max(0.01, end - time.monotonic()))
        except asyncio.TimeoutError:
            break
        if isinstance(msg, str) and json.loads(msg)["op"] == "status":
            found.append(json.loads(msg)["message"])
    return found


def wait_for(cond, timeout: float = 5.0) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end and not cond():
        time.sleep(0.01)
    return cond()


def test_live_server_takes_the_operators_twist_and_refuses_another_schema():
    from teleop_bringup.view.live import LiveView
    got, released = [], []
    inlet = OperatorInlet(got.append, lambda: released.append(1))
    view = LiveView("127.0.0.1", 0, topics=(), operator=inlet)

    async def run():
        ws, info = await connect(view.port)
        other, _ = await connect(view.port)
        async with ws, other:
            await advertise(ws, 1)
            await advertise(other, 1, schema="std_msgs/msg/String")
            await asyncio.sleep(0.2)
            for x in (0.1, 0.2, 0.3):
                await publish(ws, 1, encode_twist((x, 0, 0, 0, 0, 0)))
            await publish(other, 1, b"\x00\x01\x00\x00hello")
            warned = await statuses(other)
        return info, warned

    try:
        info, warned = asyncio.run(run())
        assert wait_for(lambda: released)           # the client left: the target holds
    finally:
        view.stop()
    assert "clientPublish" in info["capabilities"]
    assert set(info.get("supportedEncodings", [])) == {"cdr", "json"}
    assert [decode_twist(g, "cdr")[0] for g in got] == [0.1, 0.2, 0.3]
    s = inlet.summary()
    assert s["messages"] == 3
    assert s["refused"]["schema"] == 1 and s["refused"]["channel"] == 1
    assert any("std_msgs/msg/String" in w for w in warned)


def test_live_server_without_an_operator_offers_no_client_publishing():
    from teleop_bringup.view.live import LiveView
    view = LiveView("127.0.0.1", 0, topics=())

    async def run():
        ws, info = await connect(view.port)
        async with ws:
            await advertise(ws, 1)
            await publish(ws, 1, encode_twist((0.1, 0, 0, 0, 0, 0)))
            return info, await statuses(ws)

    try:
        info, warned = asyncio.run(run())
    finally:
        view.stop()
    assert "clientPublish" not in info["capabilities"]
    assert warned           # the SDK refuses the advertisement itself and says so
