"""The operator in the browser: the target's limits and hold (pure, against analytic answers),
the live server's client publishing (a foxglove.websocket.v1 client over `websockets`, as the
Foxglove app speaks it), and a real-time launch driven from such a client (docs/view.md)."""
from __future__ import annotations

import asyncio
import json
import math
import struct
import time
from pathlib import Path

import pytest

from teleop_bringup.view.operator_inlet import OPERATOR_TOPIC, OperatorInlet
from teleop_channel.twist_wire import TWIST, TwistDecodeError, decode_twist, encode_twist
from teleop_plants.operator_target import OperatorTarget, TargetLimits, TargetState

CONFIG = Path(__file__).resolve().parents[1] / "config"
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


def test_target_stops_at_once_on_the_zero_twist_of_a_leaving_client():
    tg = OperatorTarget((0.0,), DT, LIM)
    k = drive(tg, (0.5,), 100)
    k = drive(tg, (0.0,), 1, k0=k)                 # what the server sends when a client leaves
    drive(tg, None, 10, k0=k, every=None)
    assert tg.position[0] == pytest.approx(0.05, abs=1e-12) and tg.velocity == (0.0,)
    drive(tg, None, 600, k0=k + 10, every=None)      # past hold_after: stale, holding
    assert tg.state is TargetState.HOLDING and tg.position[0] == pytest.approx(0.05, abs=1e-12)


@pytest.mark.parametrize("u", [(math.nan,), (math.inf,), (0.1, 0.2)])
def test_target_refuses_a_bad_command(u):
    tg = OperatorTarget((0.0,), DT, LIM)
    assert not tg.command(u, 0.0)
    assert tg.refused == 1 and tg.state is TargetState.WAITING


def test_bad_limits_refused():
    with pytest.raises(ValueError):
        TargetLimits(low=1.0, high=0.0)


# ---- the stations driven by a target (ROS-free) ------------------------------------------
def driven(config: str | None, commands, steps: int):
    """A real-time master StationCore of ``config`` whose hand follows a browser target,
    ``commands(k)`` the rate command at step k (or None); its telemetry rows."""
    from teleop_channel.station_core import StationCore
    from teleop_master.arm_station import make_master_station
    from teleop_master.hand_target import browser_target
    from teleop_scenario.config import load_scenario
    sc = load_scenario(CONFIG / config) if config else load_scenario()
    station = make_master_station(sc)
    target, _ = browser_target(station, sc.dt)
    k_now = [0]
    station.drive_by(target, lambda: commands(k_now[0]))
    core = StationCore(station, sc, "master", mode="realtime")
    core.start(0.0)
    rows = []
    for k in range(steps):
        k_now[0] = k
        rows.append(core.tick(k, k * sc.dt, 0.0)[1])
    return rows, target


def test_the_one_dof_hand_follows_the_browser_target():
    rows, target = driven(None, lambda k: (0.5,) if k < 400 else None, 1500)
    x_d = [r.x_d for r in rows]
    assert x_d[0] == 0.0
    # 0.5 rad/s from step 0 to the last command (399) plus hold_after (0.5 s): steps 0..899
    assert x_d[-1] == pytest.approx(0.5 * 0.900, abs=1e-12)
    assert all(r.v_d == 0.0 for r in rows[901:])
    assert target.state is TargetState.HOLDING
    assert rows[-1].x_m > 0.3       # the hand pulls the master after its target


def test_an_arms_task_space_target_follows_the_browser():
    rows, target = driven("planar2.yaml", lambda k: (0.05, -0.02) if k < 300 else None, 900)
    x0, y0 = rows[0].p_d_x, rows[0].p_d_y
    assert (x0, y0) == (0.25, 0.15)             # the scripted path's start
    # 300 commands, then held for hold_after: 800 steps of motion at (0.05, -0.02) m/s
    assert rows[-1].p_d_x == pytest.approx(0.25 + 0.05 * 0.8, abs=1e-12)
    assert rows[-1].p_d_y == pytest.approx(0.15 - 0.02 * 0.8, abs=1e-12)
    assert target.state is TargetState.HOLDING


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
                            "undecodable": 1, "closed": 0}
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


# ---- a real-time launch driven from the browser ------------------------------------------
def free_port() -> int:
    import socket
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


async def operator_session(port: int, proc, rate: float, seconds: float):
    """As a person at the Teleop panel: connect once the server listens, wait for the run's
    first message, publish ``rate`` on linear.x at 20 Hz for ``seconds``, leave; a second
    client meanwhile advertises another schema and publishes on it."""
    import websockets
    deadline = time.monotonic() + 120.0
    while True:
        try:
            ws, info = await connect(port)
            other, _ = await connect(port)
            break
        except (OSError, websockets.InvalidHandshake, asyncio.TimeoutError):
            if proc.poll() is not None or time.monotonic() > deadline:
                raise
            await asyncio.sleep(0.05)
    async with ws, other:
        subscribed = False
        while True:                     # the run has started once a view message comes
            msg = await asyncio.wait_for(ws.recv(), 60.0)
            if isinstance(msg, bytes):
                break
            op = json.loads(msg)
            if op["op"] == "advertise" and not subscribed:
                await ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                    {"id": 1, "channelId": op["channels"][0]["id"]}]}))
                subscribed = True
        await ws.send(json.dumps({"op": "unsubscribe", "subscriptionIds": [1]}))
        await advertise(other, 1, schema="std_msgs/msg/String")
        await advertise(ws, 3)
        await asyncio.sleep(0.1)
        await publish(other, 1, b"\x00\x01\x00\x00\x06\x00\x00\x00hello\x00")
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            await publish(ws, 3, encode_twist((rate, 0, 0, 0, 0, 0)))
            await asyncio.sleep(0.05)
    return info


@pytest.mark.slow
def test_a_person_in_the_browser_drives_the_hands_target(tmp_path):
    import subprocess
    import sys

    import numpy as np
    from teleop_channel.topics import OPERATOR_TOPIC as TOPIC
    from teleop_runs.bag.reader import message_counts, read_trajectory
    bag, port = tmp_path / "browser.mcap", free_port()
    proc = subprocess.Popen([sys.executable, "-m", "teleop_bringup.launch.cli", "--quiet",
                             "--mode", "realtime", "--duration", "8", "--bag", str(bag),
                             "--foxglove", f"127.0.0.1:{port}", "--operator", "foxglove"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        try:
            info = asyncio.run(operator_session(port, proc, 0.5, 1.0))
        except OSError as exc:      # the launch ended first: say why
            proc.kill()
            out, err = proc.communicate()
            raise AssertionError(f"{exc!r}; rc {proc.returncode}: {err[-3000:]}") from None
        out, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0, out[-2000:] + err[-3000:]
    assert "clientPublish" in info["capabilities"]
    line = next(x for x in out.splitlines() if x.startswith("operator (browser)"))
    assert "1 (schema)" in line and "1 (channel)" in line and "1 hold(s)" in line, line
    m = read_trajectory(bag).master
    x_d, v_d, x_m = m["x_d"], m["v_d"], m["x_m"]
    assert x_d[0] == 0.0 and np.all(np.diff(x_d) >= -1e-12)      # only forward, as driven
    assert np.max(v_d) <= 0.5 + 1e-9                              # the rate it was given
    # about 1 s at 0.5 rad/s (the client's pace on a loaded machine: loosely), then held
    assert 0.3 < x_d[-1] < 0.65, x_d[-1]
    held = m["t"] >= m["t"][-1] - 2.0
    assert np.ptp(x_d[held]) == 0.0
    assert abs(x_m[-1] - x_d[-1]) < 0.1          # the hand pulled the master to its target
    # the operator's input is in the bag: every Twist the server accepted, and the hold
    counts = message_counts(bag)
    accepted = int(line.split(" Twist(s)")[0].split()[-1])
    assert counts[TOPIC] == accepted + 1 and accepted >= 10


@pytest.mark.parametrize("args, why", [
    (["--mode", "lockstep", "--foxglove", "127.0.0.1:0"], "needs --mode realtime"),
    (["--mode", "realtime"], "needs --foxglove"),
    (["--mode", "realtime", "--foxglove", "127.0.0.1:0", "--robots", "external"],
     "the master here is external"),
])
def test_operator_foxglove_refused_where_it_cannot_drive_the_hand(args, why, tmp_path,
                                                                   capsys):
    from teleop_bringup.launch import cli
    rc = cli.main([*args, "--operator", "foxglove", "--bag", str(tmp_path / "x.mcap")])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and why in err[0], err
    assert not (tmp_path / "x.mcap").exists()


@pytest.mark.parametrize("operator, foxglove", [("browser", "127.0.0.1:8765"),
                                                 ("foxglove", "")])
def test_the_recorders_operator_parameter_is_checked(operator, foxglove):
    from teleop_bringup.view.operator_inlet import OperatorRelay
    assert OperatorRelay.of_parameter(None, "", "") is None
    with pytest.raises(ValueError, match="parameter 'operator'"):
        OperatorRelay.of_parameter(None, operator, foxglove)
