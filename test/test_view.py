"""The per-sample view (teleop_bringup.view.builder, teleop_bag.cdr and .batch, view_recording) and
``teleop-bag view`` on bags written here from a reference run: bytes against rclpy's
serializer, one message per step, stamps, values bit-equal to the telemetry rows, readable
by rosbags (standard definitions), mcap-ros2 and a linear scan."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from teleop_analysis.bag import cli as bag_cli
from teleop_bag import cdr
from teleop_bag.definitions import message_definition
from teleop_bag.writer import Ros2McapWriter
from teleop_runs.sim import run_reference
from teleop_bringup.view.builder import (CLOCK_TOPIC, VIEW_TOPICS, ViewBuilder, sim_stamps,
                                 view_rows, view_topic)
from teleop_bringup.view.recording import METADATA_NAME, ViewRecorder
from teleop_channel import topics
from teleop_control import registry
from teleop_plants import layouts

PAPER = registry.get("smc").layouts
from teleop_channel.wire import wire_encode
from teleop_scenario.config import load_scenario

MULTIARRAY = "std_msgs/msg/Float64MultiArray"
EPOCH = 1_797_000_000_123_456_789
DT_NS = 1_000_000
STEPS = 1300


def bits(a) -> np.ndarray:
    """float64 values as their bit patterns (NaN == NaN, -0.0 != 0.0)."""
    return np.ascontiguousarray(a, dtype=np.float64).view(np.uint64)


# -- the CDR encoder against rclpy ----------------------------------------------------
def _same_as_rclpy(template: cdr.CdrTemplate, ours: np.ndarray, msg) -> None:
    from rclpy.serialization import deserialize_message, serialize_message
    theirs = np.frombuffer(serialize_message(msg), dtype=np.uint8)
    assert theirs.size == template.size == ours.size
    keep = np.ones(template.size, dtype=bool)
    keep[list(template.padding)] = False        # rclpy leaves padding as it finds it
    np.testing.assert_array_equal(ours[keep], theirs[keep])
    assert not ours[~keep].any()
    back = deserialize_message(ours.tobytes(), type(msg))
    assert serialize_message(back)[:4] == serialize_message(msg)[:4]
    return back


def test_joint_state_bytes_are_rclpys():
    from sensor_msgs.msg import JointState
    stamps = np.array([EPOCH, 5, 2**31 * 10**9 - 1], dtype=np.int64)
    pos, vel, eff = np.array([1.5, -0.0, 1e-300]), np.array([0.25, 3.0, -7.0]), \
        np.array([np.nan, np.inf, 2.0])
    tpl = cdr.joint_state_template("master_joint")
    out = tpl.encode(stamps, position=pos, velocity=vel, effort=eff)
    for i, ns in enumerate(stamps.tolist()):
        m = JointState(name=["master_joint"], position=[pos[i]], velocity=[vel[i]],
                       effort=[eff[i]])
        m.header.stamp.sec, m.header.stamp.nanosec = divmod(ns, 10**9)
        back = _same_as_rclpy(tpl, out[i], m)
        assert back.name == ["master_joint"]
        assert bits(back.position[0]) == bits(pos[i]) and bits(back.effort[0]) == bits(eff[i])
    # an empty array (no effort) and a frame id
    tpl = cdr.joint_state_template("slave_joint", "base", effort=None)
    out = tpl.encode(stamps[:1], position=2.0, velocity=-1.0)
    m = JointState(name=["slave_joint"], position=[2.0], velocity=[-1.0])
    m.header.frame_id = "base"
    m.header.stamp.sec, m.header.stamp.nanosec = divmod(EPOCH, 10**9)
    _same_as_rclpy(tpl, out[0], m)


def test_wrench_and_clock_bytes_are_rclpys():
    from geometry_msgs.msg import WrenchStamped
    from rosgraph_msgs.msg import Clock
    tpl = cdr.wrench_template("slave_joint")
    out = tpl.encode(np.array([EPOCH]), torque_z=np.array([-4.25]), force_x=1.0)
    m = WrenchStamped()
    m.header.frame_id = "slave_joint"
    m.header.stamp.sec, m.header.stamp.nanosec = divmod(EPOCH, 10**9)
    m.wrench.torque.z, m.wrench.force.x = -4.25, 1.0
    _same_as_rclpy(tpl, out[0], m)
    tpl = cdr.clock_template()
    out = tpl.encode(np.array([EPOCH]))
    m = Clock()
    m.clock.sec, m.clock.nanosec = divmod(EPOCH, 10**9)
    _same_as_rclpy(tpl, out[0], m)


def test_stamps_outside_builtin_time_are_refused():
    with pytest.raises(ValueError, match="int32"):
        cdr.split_stamps(np.array([2**31 * 10**9], dtype=np.int64))
    with pytest.raises(ValueError, match="no slot"):
        cdr.clock_template().encode(np.array([0]), torque_z=1.0)


# -- a bag written from a reference run -------------------------------------------------
@pytest.fixture(scope="module")
def run():
    """Telemetry rows of a short reference run that reaches the wall (forces non-zero)."""
    sc = load_scenario(duration=STEPS / 1000, overrides=[
        "path.t_rise=0.05", "path.rise_time=0.4", "wall.x_w=0.3"])
    tr = run_reference(sc).trajectory
    m = np.stack([tr.master[f] for f in PAPER.master_telemetry.fields], axis=1)
    s = np.stack([tr.slave[f] for f in PAPER.slave_telemetry.fields], axis=1)
    return m, s


def raw_messages(run, batch=500, stamped=False):
    """The recorder's input: (topic, bytes, log time) in a plausible order; lock-step-like
    (stamp 0) or real-time-like samples (stamp = a wall clock)."""
    m, s = run
    out, log = [], EPOCH
    for k0 in range(0, len(m), batch):
        for k in range(k0, min(k0 + batch, len(m))):
            for lay, topic, rows in ((layouts.MASTER_SAMPLE, topics.MASTER_TO_CHANNEL, m),
                                     (layouts.SLAVE_SAMPLE, topics.SLAVE_TO_CHANNEL, s)):
                sample = np.zeros(lay.width)
                sample[:2] = rows[k, :2]
                if stamped:
                    sample[-1] = wall_stamp(k, lay is layouts.SLAVE_SAMPLE)
                out.append((topic, wire_encode(lay, sample, 1), log))
                log += 1000
        for lay, topic, rows in ((PAPER.master_telemetry, topics.MASTER_TELEMETRY, m),
                                 (PAPER.slave_telemetry, topics.SLAVE_TELEMETRY, s)):
            part = rows[k0:k0 + batch]
            out.append((topic, wire_encode(lay, part.reshape(-1), len(part)), log))
            log += 1000
    return out


def wall_stamp(k: int, slave: bool) -> float:
    return 1.797e9 + k * 1e-3 + (0.0002 if slave else 0.0) + 1e-5 * (k % 7)


def record(path: Path, messages, mode="auto", fast=True) -> dict:
    with Ros2McapWriter(path) as w:
        for topic in {t for t, _, _ in messages}:
            w.add_topic(topic, MULTIARRAY, "[]")
        if not fast:
            w._sink.fast = False
        view = ViewRecorder(w, mode, chunk_bytes=200_000)
        for topic, raw, log in messages:
            w.write(topic, raw, log)
            view.offer(topic, raw, log)
        return view.finish()


def read_bag(path: Path) -> dict:
    """topic -> list of (log time, publish time, bytes), in log-time order."""
    from mcap.reader import make_reader
    out: dict = {}
    with open(path, "rb") as fh:
        for _s, ch, msg in make_reader(fh).iter_messages(log_time_order=True):
            out.setdefault(ch.topic, []).append((msg.log_time, msg.publish_time, msg.data))
    return out


@pytest.fixture(scope="module")
def sim_bag(run, tmp_path_factory):
    path = tmp_path_factory.mktemp("view") / "sim.mcap"
    counts = record(path, raw_messages(run))
    return path, counts


def test_one_message_per_step_stamped_with_simulated_time(sim_bag, run):
    path, counts = sim_bag
    assert counts == {vt.topic: STEPS for vt in VIEW_TOPICS}
    bag = read_bag(path)
    expected = EPOCH + DT_NS * np.arange(STEPS, dtype=np.int64)   # epoch = first log time
    for vt in VIEW_TOPICS:
        msgs = bag[vt.topic]
        assert len(msgs) == STEPS, vt.topic
        log = np.array([m[0] for m in msgs], dtype=np.int64)
        np.testing.assert_array_equal(log, expected)
        assert np.all(np.diff(log) == DT_NS)
        assert all(m[0] == m[1] for m in msgs)


def test_values_are_the_telemetry_rows_bit_for_bit(sim_bag, run):
    from rosbags.typesys import Stores, get_typestore
    store = get_typestore(Stores.ROS2_JAZZY)        # the standard definitions, not the bag's
    path, _ = sim_bag
    bag = read_bag(path)
    tel = {"master": dict(zip(PAPER.master_telemetry.fields, run[0].T)),
           "slave": dict(zip(PAPER.slave_telemetry.fields, run[1].T))}
    for vt in VIEW_TOPICS:
        msgs = [store.deserialize_cdr(data, vt.type_name) for _, _, data in bag[vt.topic]]
        stamps = [(m.clock if vt.topic == CLOCK_TOPIC else m.header.stamp) for m in msgs]
        ns = np.array([s.sec * 10**9 + s.nanosec for s in stamps], dtype=np.int64)
        np.testing.assert_array_equal(ns, [log for log, _, _ in bag[vt.topic]])
        cols = tel[vt.side]
        if vt.type_name == cdr.JOINT_STATE:
            assert all(list(m.name) == [vt.frame] and m.header.frame_id == "" for m in msgs)
            for arr, field in zip(("position", "velocity", "effort"), vt.fields):
                got = np.array([getattr(m, arr)[0] for m in msgs])
                want = cols[field] if field else np.full(STEPS, np.nan)
                np.testing.assert_array_equal(bits(got), bits(want), err_msg=vt.topic)
        elif vt.type_name == cdr.WRENCH_STAMPED:
            got = np.array([m.wrench.torque.z for m in msgs])
            np.testing.assert_array_equal(bits(got), bits(cols[vt.fields[0]]))
            assert all(m.header.frame_id == vt.frame for m in msgs)
            assert not any(m.wrench.force.x or m.wrench.force.y or m.wrench.force.z
                           or m.wrench.torque.x or m.wrench.torque.y for m in msgs)
    forces = [view_topic(f"/teleop/view/slave/{n}") for n in ("environment_force",)]
    assert np.abs(tel["slave"]["f_e"]).max() > 1.0 and forces[0].fields == ("f_e",)


def test_readable_by_rosbags_mcap_ros2_and_a_linear_scan(sim_bag):
    from mcap import records as rec
    from mcap.reader import make_reader
    from mcap.stream_reader import StreamReader
    from mcap_ros2.decoder import DecoderFactory
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore
    path, _ = sim_bag
    with AnyReader([path], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        conns = [c for c in reader.connections if view_topic(c.topic)]
        assert {c.topic for c in conns} == {vt.topic for vt in VIEW_TOPICS}
        n = sum(1 for c, _t, raw in reader.messages(connections=conns)
                if reader.deserialize(raw, c.msgtype) is not None)
    assert n == STEPS * len(VIEW_TOPICS)
    with open(path, "rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        for sch in summary.schemas.values():     # rosbag2's ros2msg text, dependencies included
            assert sch.encoding == "ros2msg"
            assert sch.data.decode() == message_definition(sch.name)
        js = [s for s in summary.schemas.values() if s.name == cdr.JOINT_STATE][0]
        assert "\nMSG: std_msgs/Header\n" in js.data.decode()
        assert "\nMSG: builtin_interfaces/Time\n" in js.data.decode()
        decoded = sum(1 for _ in reader.iter_decoded_messages(
            topics=[vt.topic for vt in VIEW_TOPICS]))
        assert decoded == STEPS * len(VIEW_TOPICS)
        assert summary.statistics.message_count == decoded + len(raw_messages_count(path))
    seen, before = set(), 0
    with open(path, "rb") as fh:
        for r in StreamReader(fh).records:
            if isinstance(r, rec.Channel):
                seen.add(r.id)
            elif isinstance(r, rec.Message) and r.channel_id not in seen:
                before += 1
    assert before == 0


def raw_messages_count(path):
    bag = read_bag(path)
    return [m for t, msgs in bag.items() if not view_topic(t) for m in msgs]


def test_the_metadata_record_states_the_time_axis(sim_bag):
    from mcap.reader import make_reader
    path, _ = sim_bag
    with open(path, "rb") as fh:
        meta = {m.name: m.metadata for m in make_reader(fh).iter_metadata()}
    assert meta[METADATA_NAME]["time"] == "sim"
    assert int(meta[METADATA_NAME]["epoch_ns"]) == EPOCH
    assert "rosbag2" in meta


def test_without_the_writers_internals_the_same_messages(run, sim_bag, tmp_path):
    slow = tmp_path / "slow.mcap"
    record(slow, raw_messages(run), fast=False)
    a, b = read_bag(sim_bag[0]), read_bag(slow)
    assert a.keys() == b.keys()
    for topic in a:
        assert a[topic] == b[topic], topic


def test_wall_time_takes_each_steps_sample_stamp(run, tmp_path):
    msgs = raw_messages(run, batch=50, stamped=True)
    # the first telemetry batch arrives before its samples: held until they come
    first_tel = next(i for i, (t, _, _) in enumerate(msgs) if t == topics.MASTER_TELEMETRY)
    msgs.insert(0, msgs.pop(first_tel))
    path = tmp_path / "wall.mcap"
    assert record(path, msgs)[CLOCK_TOPIC] == STEPS
    bag = read_bag(path)
    for vt in VIEW_TOPICS:
        want = np.rint(np.array([wall_stamp(k, vt.side == "slave") for k in range(STEPS)])
                       * 1e9).astype(np.int64)
        np.testing.assert_array_equal([m[0] for m in bag[vt.topic]], want, err_msg=vt.topic)


def test_rows_whose_sample_never_came_extrapolate_the_last_stamp(run):
    m, _ = run
    b = ViewBuilder("wall")
    sample = np.zeros(layouts.MASTER_SAMPLE.width)
    for k in range(10):
        sample[0], sample[-1] = k, 100.0 + k * 1e-3
        assert b.feed(wire_encode(layouts.MASTER_SAMPLE, sample, 1), 0) == []
    rows = m[:20]
    got = b.feed(wire_encode(PAPER.master_telemetry, rows.reshape(-1), 20), 0)
    assert sum(map(len, got)) == 10                  # the rows with a sample
    rest = b.flush()
    assert sum(map(len, rest)) == 10
    ns = np.concatenate([x.stamps_ns for x in got + rest])
    np.testing.assert_array_equal(ns, np.rint((100.0 + np.arange(20) * 1e-3) * 1e9))


def test_auto_is_sim_for_unstamped_samples_and_a_missing_column_is_an_error(run):
    m, _ = run
    b = ViewBuilder("auto", epoch_ns=0)
    assert b.feed(wire_encode(PAPER.master_telemetry, m[:5].reshape(-1), 5)) == []
    sample = np.zeros(layouts.MASTER_SAMPLE.width)
    out = b.feed(wire_encode(layouts.MASTER_SAMPLE, sample, 1))
    assert b.mode == "sim" and len(out) == 1 and len(out[0]) == 5
    np.testing.assert_array_equal(out[0].stamps_ns, sim_stamps(0, m[:5, 1]))
    narrow = layouts.Layout("master_telemetry", layouts.SlaveSample)
    with pytest.raises(ValueError, match="without the column"):
        b.feed(wire_encode(narrow, np.zeros(6), 1))
    with pytest.raises(ValueError, match="no column"):
        view_rows("master", m[:1, :3], ("k", "t", "x_d"), np.zeros(1, dtype=np.int64))


# -- teleop-bag view --------------------------------------------------------------------
def _views(path: Path) -> dict:
    return {t: v for t, v in read_bag(path).items() if view_topic(t)}


def test_bag_view_of_a_bag_without_the_view_is_the_recorders_view(run, sim_bag, tmp_path,
                                                                 capsys):
    raw = tmp_path / "raw.mcap"
    with Ros2McapWriter(raw) as w:             # a bag recorded without the view
        for topic, data, log in raw_messages(run):
            if not w.has_topic(topic):
                w.add_topic(topic, MULTIARRAY, "[]")
            w.write(topic, data, log, log + 7)
    out = tmp_path / "out.mcap"
    assert bag_cli.main(["view", str(raw), "-o", str(out)]) == 0
    assert "13 topics of 1300 message(s) (sim time)" in capsys.readouterr().out
    assert _views(out) == _views(sim_bag[0])
    a, b = read_bag(raw), read_bag(out)
    assert {t: v for t, v in b.items() if not view_topic(t)} == a   # the raw part unchanged
    again = tmp_path / "again.mcap"                                  # and from a bag with it
    assert bag_cli.main(["view", str(out), "-o", str(again)]) == 0
    assert read_bag(again) == b
    rc = bag_cli.main(["view", str(raw), "-o", str(out)])           # no overwrite
    err = capsys.readouterr().err
    assert rc == 2 and "exists (--force overwrites)" in err and err.count("\n") == 1
    assert bag_cli.main(["view", str(raw), "-o", str(raw), "--force"]) == 2
    assert "is OLD_BAG" in capsys.readouterr().err


def test_info_lists_the_view_topics(sim_bag, capsys):
    assert bag_cli.main(["info", str(sim_bag[0])]) == 0
    out = capsys.readouterr().out
    assert "View:              13 topics with messages (simulated time: stamp = epoch + t" in out
    for vt in VIEW_TOPICS:
        assert f"Topic: {vt.topic}\n    Type: {vt.type_name} | Count: {STEPS} |" in out
        assert f"    View: {vt.what}" in out
