"""The view of real runs (teleop-launch, separate processes): a lock-step bag's view topics
(one message per step, stamps epoch + k dt, values bit-equal to the telemetry rows,
rosbags), ``--no-view`` + ``teleop-bag view`` giving the same view, and the live Foxglove
server (a WebSocket client subscribes during a run and decodes what it receives)."""
from __future__ import annotations

import asyncio
import json
import socket
import struct
import subprocess
import sys
import time

import numpy as np
import pytest

from teleop_analysis.bag import cli as bag_cli
from teleop_runs.bag.reader import read_rows
from teleop_bringup.view.builder import VIEW_TOPICS, view_topic
from teleop_channel import topics

PY = sys.executable
DURATION = 3.0
STEPS = 3000
DT_NS = 1_000_000
JOINT_STATES = "/teleop/view/master/joint_states"


def launch(*args):
    return subprocess.run([PY, "-m", "teleop_bringup.launch.cli", "--quiet", "--duration",
                           str(DURATION), *args], capture_output=True, text=True,
                          timeout=180)


def read_bag(path) -> dict:
    from mcap.reader import make_reader
    out: dict = {}
    with open(path, "rb") as fh:
        reader = make_reader(fh)
        start = reader.get_summary().statistics.message_start_time
        for _s, ch, msg in reader.iter_messages(log_time_order=True):
            out.setdefault(ch.topic, []).append((msg.log_time, msg.data))
    return start, out


def relative_view(path) -> dict:
    """Per view topic: (stamps - epoch, the messages decoded to plain values)."""
    from rosbags.typesys import Stores, get_typestore
    store = get_typestore(Stores.ROS2_JAZZY)
    start, bag = read_bag(path)
    out = {}
    for topic, msgs in bag.items():
        vt = view_topic(topic)
        if vt is None:
            continue
        values = []
        for _, data in msgs:
            m = store.deserialize_cdr(data, vt.type_name)
            if vt.topic == "/clock":
                values.append(())
            elif hasattr(m, "position"):
                values.append((tuple(m.name), m.position.tobytes(), m.velocity.tobytes(),
                               m.effort.tobytes()))
            else:
                values.append((m.header.frame_id, m.wrench.torque.z))
        out[topic] = ([t - start for t, _ in msgs], values)
    return out


@pytest.fixture(scope="module")
def lockstep_bag(tmp_path_factory):
    bag = tmp_path_factory.mktemp("viewlaunch") / "run.mcap"
    r = launch("--bag", str(bag))
    assert r.returncode == 0, r.stderr[-3000:]
    assert f"view: 13 topics (/teleop/view/..., /clock), {STEPS}..{STEPS} messages each" \
        in r.stdout
    return bag


@pytest.mark.slow
def test_lockstep_view_one_message_per_step_on_the_simulated_time_axis(lockstep_bag):
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore
    start, bag = read_bag(lockstep_bag)
    rows = read_rows(lockstep_bag, [topics.MASTER_TELEMETRY, topics.SLAVE_TELEMETRY])
    tel = {"master": rows[topics.MASTER_TELEMETRY], "slave": rows[topics.SLAVE_TELEMETRY]}
    # the epoch is the bag's first log time: the recording's start, a raw message's
    assert min(t for msgs in bag.values() for t, _ in msgs) == start
    with AnyReader([lockstep_bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as r:
        for vt in VIEW_TOPICS:
            if vt.type_name != "sensor_msgs/msg/JointState":
                continue
            conns = [c for c in r.connections if c.topic == vt.topic]
            msgs = [(t, r.deserialize(raw, c.msgtype)) for c, t, raw in r.messages(conns)]
            assert len(msgs) == STEPS, vt.topic           # exactly one per step
            stamps = np.array([m.header.stamp.sec * 10**9 + m.header.stamp.nanosec
                               for _, m in msgs], dtype=np.int64)
            np.testing.assert_array_equal(stamps, [t for t, _ in msgs])
            np.testing.assert_array_equal(stamps - start, DT_NS * np.arange(STEPS))
            ordered = sorted(tel[vt.side], key=lambda row: row.k)
            assert [row.k for row in ordered] == list(range(STEPS))
            for arr, field in zip(("position", "velocity", "effort"), vt.fields):
                got = np.array([getattr(m, arr)[0] for _, m in msgs])
                want = (np.array([getattr(row, field) for row in ordered]) if field
                        else np.full(STEPS, np.nan))
                np.testing.assert_array_equal(got.view(np.uint64), want.view(np.uint64),
                                              err_msg=f"{vt.topic} {arr}")
            assert all(list(m.name) == [vt.frame] for _, m in msgs)


@pytest.mark.slow
def test_bag_view_of_a_run_without_it_gives_the_same_view(lockstep_bag, tmp_path, capsys):
    plain = tmp_path / "plain.mcap"
    r = launch("--bag", str(plain), "--no-view")
    assert r.returncode == 0, r.stderr[-3000:]
    _, bag = read_bag(plain)
    assert not [t for t in bag if view_topic(t)]
    made = tmp_path / "made.mcap"
    assert bag_cli.main(["view", str(plain), "-o", str(made)]) == 0
    # another run, another epoch: the same view relative to it (lock-step is bit-exact)
    assert relative_view(made) == relative_view(lockstep_bag)
    again = tmp_path / "again.mcap"      # the same bag's view made anew: identical bytes
    assert bag_cli.main(["view", str(lockstep_bag), "-o", str(again)]) == 0
    a, b = read_bag(lockstep_bag)[1], read_bag(again)[1]
    for vt in VIEW_TOPICS:
        assert a[vt.topic] == b[vt.topic], vt.topic
    capsys.readouterr()


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


async def foxglove_client(port: int, proc, timeout: float = 90.0):
    """Connect as soon as the server listens, subscribe to the master JointState channel,
    collect the messageData frames until the server closes (the run ends)."""
    import websockets
    deadline = time.monotonic() + timeout
    while True:
        try:
            ws = await websockets.connect(
                f"ws://127.0.0.1:{port}", max_size=None,
                subprotocols=["foxglove.websocket.v1", "foxglove.sdk.v1"])
            break
        except (OSError, websockets.InvalidHandshake):
            if proc.poll() is not None or time.monotonic() > deadline:
                raise
            await asyncio.sleep(0.02)
    frames, info, channels = [], None, {}
    async with ws:
        while time.monotonic() < deadline:
            try:
                msg = await asyncio.wait_for(ws.recv(), timeout=5.0)
            except asyncio.TimeoutError:
                continue
            except websockets.ConnectionClosed:
                break
            if isinstance(msg, str):
                op = json.loads(msg)
                if op["op"] == "serverInfo":
                    info = op
                elif op["op"] == "advertise":
                    for ch in op["channels"]:
                        channels[ch["topic"]] = ch
                    if JOINT_STATES in channels:
                        await ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                            {"id": 7, "channelId": channels[JOINT_STATES]["id"]}]}))
            else:
                frames.append(msg)
    return ws.subprotocol, info, channels, frames


def live_run(tmp_path, mode: str, duration: str):
    """A launch with --foxglove and a client subscribed during it."""
    bag, port = tmp_path / f"live_{mode}.mcap", free_port()
    proc = subprocess.Popen([PY, "-m", "teleop_bringup.launch.cli", "--quiet", "--duration",
                             duration, "--mode", mode, "--bag", str(bag),
                             "--foxglove", f"127.0.0.1:{port}"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        proto, info, channels, frames = asyncio.run(foxglove_client(port, proc))
        out, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0, err[-3000:]
    assert f"live view on ws://127.0.0.1:{port}" in err
    return bag, proto, info, channels, frames


def check_frames(bag, frames) -> None:
    """Every frame: subscription 7, a log time of the bag's master JointState topic, that
    message's bytes, decoding to the telemetry row of its step; in time order."""
    from rosbags.typesys import Stores, get_typestore
    assert frames, "no message received during the run"
    recorded = dict(read_bag(bag)[1][JOINT_STATES])          # log time -> bytes
    rows = {int(r.k): r for r in read_rows(bag, [topics.MASTER_TELEMETRY])[
        topics.MASTER_TELEMETRY]}
    by_stamp = dict(zip((t for t, _ in read_bag(bag)[1][JOINT_STATES]), sorted(rows)))
    store = get_typestore(Stores.ROS2_JAZZY)
    for frame in frames:
        op, sub, stamp = struct.unpack_from("<BIQ", frame)
        payload = frame[13:]
        assert (op, sub) == (1, 7)
        assert recorded[stamp] == payload                   # the bag's message, bytes and time
        m = store.deserialize_cdr(payload, "sensor_msgs/msg/JointState")
        row = rows[by_stamp[stamp]]
        assert (m.position[0], m.velocity[0], m.effort[0]) == (row.x_m, row.v_m, row.tau_m)
    stamps = [struct.unpack_from("<Q", f, 5)[0] for f in frames]
    assert stamps == sorted(stamps)


@pytest.mark.slow
def test_live_foxglove_server_streams_the_recorded_messages(tmp_path):
    from teleop_bag.definitions import message_definition
    bag, proto, info, channels, frames = live_run(tmp_path, "lockstep", "5")
    assert proto in ("foxglove.websocket.v1", "foxglove.sdk.v1")  # same protocol, 2 names
    assert info is not None and info["name"] == "teleop"
    assert "clientPublish" not in info["capabilities"]     # no --operator foxglove
    assert set(channels) == {vt.topic for vt in VIEW_TOPICS}
    js = channels[JOINT_STATES]
    assert (js["encoding"], js["schemaEncoding"], js["schemaName"]) == \
        ("cdr", "ros2msg", "sensor_msgs/msg/JointState")
    assert js["schema"] == message_definition("sensor_msgs/msg/JointState")
    check_frames(bag, frames)
    start, recorded = read_bag(bag)
    assert {t - start for t, _ in recorded[JOINT_STATES]} == set(range(0, 5000 * DT_NS, DT_NS))


@pytest.mark.slow
def test_realtime_view_is_on_the_wall_clock_and_streams_live(tmp_path):
    """Real time: each step's stamp is the one its node put into the step's sample."""
    bag, _proto, _info, _channels, frames = live_run(tmp_path, "realtime", "2")
    check_frames(bag, frames)
    samples = {int(r.k): r.stamp for r in read_rows(bag, [topics.MASTER_TO_CHANNEL])[
        topics.MASTER_TO_CHANNEL]}
    _, recorded = read_bag(bag)
    stamps = [t for t, _ in recorded[JOINT_STATES]]
    assert len(stamps) == 2000 and stamps == sorted(stamps)
    assert stamps == [round(samples[k] * 1e9) for k in range(2000)]


def test_bad_foxglove_addresses_are_refused_before_anything_runs(tmp_path):
    r = launch("--bag", str(tmp_path / "x.mcap"), "--foxglove", "localhost:http")
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "[HOST:]PORT" in r.stderr
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        r = launch("--bag", str(tmp_path / "x.mcap"), "--foxglove", str(port))
    assert r.returncode == 2 and f"cannot listen on 127.0.0.1:{port}" in r.stderr
    assert not (tmp_path / "x.mcap").exists()
