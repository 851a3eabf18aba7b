"""Record taps (teleop_channel.record_tap): the format against rclpy's own serializer, the
batching, and a recorder that records a topic from its tap (what a real-time launch does)."""

import os

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("ROS_DOMAIN_ID", "57")

import json  # noqa: E402

import pytest  # noqa: E402
from hypothesis import given, settings, strategies as st  # noqa: E402
from mcap.reader import make_reader  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.serialization import deserialize_message  # noqa: E402
from std_msgs.msg import UInt8MultiArray  # noqa: E402

from teleop_channel import record_tap  # noqa: E402
from teleop_channel.wire import wire_encode_rows  # noqa: E402
from teleop_channel.topics import teleop_qos  # noqa: E402
from teleop_plants import layouts  # noqa: E402

entries_st = st.lists(st.tuples(st.integers(0, 2 ** 62), st.binary(max_size=64)), max_size=8)


@settings(max_examples=60, deadline=None)
@given(entries_st, st.sampled_from(["", "0123abcd", "f" * 16]))
def test_roundtrip_and_rclpy_reads_it(entries, run_id):
    raw = record_tap.encode(entries, run_id)
    assert record_tap.decode(raw) == (run_id, [(t, bytes(b)) for t, b in entries])
    msg = deserialize_message(raw, UInt8MultiArray)        # a real UInt8MultiArray
    assert msg.layout.dim[0].label == record_tap.LABEL
    assert msg.layout.dim[0].size == len(entries)
    assert [d.label for d in msg.layout.dim[1:]] == (["run=" + run_id] if run_id else [])
    assert bytes(msg.data) == raw[len(raw) - len(msg.data):]


@pytest.mark.parametrize("cut", [1, 5, 12])
def test_truncated_is_an_error(cut):
    raw = record_tap.encode([(1, b"abcdefgh"), (2, b"xyz")], "ab")
    with pytest.raises(record_tap.TapDecodeError):
        record_tap.decode(raw[:-cut])


def test_other_layout_is_an_error():
    other = wire_encode_rows(layouts.MASTER_SAMPLE, [], "ab")   # a Float64MultiArray
    with pytest.raises(record_tap.TapDecodeError):
        record_tap.decode(other)


def test_writer_batches_every_n_and_on_flush():
    sent, clock = [], iter(range(100, 200))
    tap = record_tap.TapWriter(sent.append, "r1", flush_every=3, clock=lambda: next(clock))
    for i in range(7):
        tap.add(bytes([i]))
    assert len(sent) == 2 and len(tap) == 1
    tap.flush()
    tap.flush()                                   # nothing kept: nothing sent
    assert [record_tap.decode(m) for m in sent] == [
        ("r1", [(100, b"\x00"), (101, b"\x01"), (102, b"\x02")]),
        ("r1", [(103, b"\x03"), (104, b"\x04"), (105, b"\x05")]),
        ("r1", [(106, b"\x06")])]
    assert (tap.messages, tap.batches) == (7, 3)
    with pytest.raises(ValueError):
        record_tap.TapWriter(sent.append, flush_every=0)


def test_recorder_records_a_topic_from_its_tap(tmp_path, ros_context, wait_for):
    """The bag holds each copy under its own topic, byte for byte, with its publish time;
    another run's tap batches are dropped and counted; a malformed one is counted."""
    from teleop_bringup.recorder.node import RecorderNode
    topic, bag = "/test_tap/master/to_channel", tmp_path / "tap.mcap"
    rows = [[layouts.MasterSample(k, 0.001 * k, 0.1, 0.2, 0.3, 0.4, 1.7e9)] for k in range(120)]
    wire = [wire_encode_rows(layouts.MASTER_SAMPLE, r, "run1") for r in rows]
    executor = SingleThreadedExecutor(context=ros_context)
    pub_node = Node("test_tap_pub", context=ros_context)
    recorder = RecorderNode(context=ros_context, parameter_overrides=[
        Parameter("bag_path", value=str(bag)), Parameter("topics", value=[topic]),
        Parameter("taps", value=[topic]), Parameter("run_id", value="run1"),
        Parameter("view", value="none"), Parameter("durability", value="transient_local"),
        Parameter("summary_path", value=str(tmp_path / "rec.json"))])
    pub = pub_node.create_publisher(UInt8MultiArray, record_tap.record_topic(topic),
                                    teleop_qos(100))
    tap = record_tap.TapWriter(pub.publish, "run1", flush_every=50,
                               clock=iter(range(10 ** 18, 10 ** 18 + 1000)).__next__)
    executor.add_node(pub_node)
    executor.add_node(recorder)
    spin = lambda: executor.spin_once(timeout_sec=0.01)   # noqa: E731
    try:
        assert wait_for(lambda: pub.get_subscription_count() >= 1, 10.0, spin=spin)
        pub.publish(record_tap.encode([(5, wire[0])], "another"))     # another run's
        pub.publish(b"\x00\x01\x00\x00\x07\x00\x00\x00")             # not a tap
        for data in wire:
            tap.add(data)
        tap.flush()
        assert wait_for(lambda: recorder.received_counts()[topic] == len(wire), 20.0,
                        spin=spin), recorder.received_counts()
        summary = recorder.finish()
    finally:
        executor.remove_node(recorder)
        executor.remove_node(pub_node)
        recorder.destroy_node()
        pub_node.destroy_node()
        executor.shutdown()
    assert summary["received"] == {topic: 120}
    assert summary["foreign"] == {topic: 1}
    assert summary["taps"] == {"batches": {topic: 3}, "errors": 1}
    assert json.loads((tmp_path / "rec.json").read_text())["taps"] == summary["taps"]
    with open(bag, "rb") as fh:
        got = [(c.topic, m.data, m.publish_time, m.log_time)
               for _, c, m in make_reader(fh).iter_messages(log_time_order=False)]
    assert [g[0] for g in got] == [topic] * 120               # not the tap topic
    assert [g[1] for g in got] == wire                        # byte for byte, in order
    assert [g[2] for g in got] == list(range(10 ** 18, 10 ** 18 + 120))
    assert all(g[3] > 10 ** 18 + 1000 for g in got)           # log time: the arrival
    assert len({g[3] for g in got}) == 3                      # one per batch


def test_taps_must_be_recorded_topics(tmp_path, ros_context):
    from teleop_bringup.recorder.node import RecorderNode
    with pytest.raises(ValueError, match="'taps' names topic"):
        RecorderNode(context=ros_context, parameter_overrides=[
            Parameter("bag_path", value=str(tmp_path / "b.mcap")),
            Parameter("topics", value=["/x"]), Parameter("taps", value=["/y"])])
    assert not (tmp_path / "b.mcap").exists()
