"""Tests of the MCAP recorder (teleop_bag.writer + teleop_bringup.recorder.node)."""

import os

# Before rclpy is imported (conftest.py may do the same; do not rely on it).
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("ROS_DOMAIN_ID", "57")

import io  # noqa: E402
import json  # noqa: E402
import signal  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402
from pathlib import Path  # noqa: E402

import pytest  # noqa: E402
from mcap.reader import make_reader  # noqa: E402
from mcap_ros2.decoder import DecoderFactory  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from rosbags.highlevel import AnyReader  # noqa: E402
from rosbags.typesys import Stores, get_types_from_msg, get_typestore  # noqa: E402
from std_msgs.msg import Float64MultiArray, MultiArrayDimension  # noqa: E402

from teleop_bag.definitions import message_definition, type_hash  # noqa: E402
from teleop_bag.errors import MessageDefinitionNotFoundError  # noqa: E402
from teleop_bag.writer import Ros2McapWriter  # noqa: E402
from teleop_bringup.recorder.node import RecorderNode  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
TYPE = "std_msgs/msg/Float64MultiArray"
QOS = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE,
                 durability=DurabilityPolicy.VOLATILE)
N = 500
WIDTH = 30


def wait_for(predicate, timeout, spin=None, step=0.05):
    """Poll ``predicate`` (spinning ``spin(step)`` in between) until true or the deadline."""
    deadline = time.monotonic() + timeout
    while True:
        if predicate():
            return True
        if time.monotonic() >= deadline:
            return False
        if spin is not None:
            spin(step)
        else:
            time.sleep(step)


def make_msg(topic_index, i):
    msg = Float64MultiArray()
    msg.layout.dim = [MultiArrayDimension(label="t%d_sample" % topic_index, size=WIDTH,
                                          stride=WIDTH)]
    msg.layout.data_offset = i % 7
    msg.data = [topic_index * 1e6 + i + k / 100.0 for k in range(WIDTH)]
    return msg


def expected_data(topic_index, i):
    return [topic_index * 1e6 + i + k / 100.0 for k in range(WIDTH)]


def read_mcap(path):
    """(summary, [(schema, channel, message, decoded)]) via the mcap / mcap_ros2 readers."""
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        header = reader.get_header()
        summary = reader.get_summary()
        rows = list(reader.iter_decoded_messages(log_time_order=False))
    return header, summary, rows


def check_rosbag2_layout(path, topics):
    header, summary, rows = read_mcap(path)
    assert header.profile == "ros2"
    assert summary is not None and summary.statistics is not None
    schemas = list(summary.schemas.values())
    assert [s.name for s in schemas] == [TYPE]
    assert schemas[0].encoding == "ros2msg"
    assert schemas[0].data.decode() == message_definition(TYPE)
    by_topic = {c.topic: c for c in summary.channels.values()}
    assert set(by_topic) == set(topics)
    for channel in by_topic.values():
        assert channel.message_encoding == "cdr"
        assert set(channel.metadata) == {"offered_qos_profiles", "topic_type_hash"}
        assert channel.metadata["topic_type_hash"] == type_hash(TYPE)
        qos_text = channel.metadata["offered_qos_profiles"]
        assert qos_text.startswith("- history: ")
        assert "reliability: reliable" in qos_text and "durability: volatile" in qos_text
    assert "rosbag2" in [m.name for m in summary.metadata_indexes]
    return header, summary, rows, by_topic


# ---------------------------------------------------------------------------
# ROS-free writer
# ---------------------------------------------------------------------------

def test_message_definition_matches_rosbag2_format():
    text = message_definition(TYPE)
    parts = text.split("\n" + "=" * 80 + "\n")
    assert [p.splitlines()[0] for p in parts[1:]] == [
        "MSG: std_msgs/MultiArrayLayout", "MSG: std_msgs/MultiArrayDimension"]
    assert "float64[]         data" in parts[0]
    # The hash rosbags computes from our text equals the installed one.
    store = get_typestore(Stores.EMPTY)
    store.register(get_types_from_msg(text, TYPE))
    assert store.hash_rihs01(TYPE) == type_hash(TYPE)
    assert type_hash(TYPE).startswith("RIHS01_")
    with pytest.raises(MessageDefinitionNotFoundError, match="no_such_pkg"):
        message_definition("no_such_pkg/msg/Thing")
    with pytest.raises(MessageDefinitionNotFoundError, match="Nope.msg"):
        message_definition("std_msgs/msg/Nope")


def test_writer_roundtrip_and_idempotent_finish(tmp_path):
    from rclpy.serialization import serialize_message

    path = tmp_path / "w.mcap"
    with Ros2McapWriter(path, chunk_size=4096) as w:
        w.add_topic("/a", TYPE, "- history: keep_all\n  depth: 0", type_hash(TYPE))
        for i in range(200):
            w.write("/a", serialize_message(make_msg(1, i)), 1000 + i, 500 + i)
        with pytest.raises(KeyError):
            w.write("/nope", b"", 1, 1)
    w.finish()  # second time: no-op
    with pytest.raises(RuntimeError):
        w.write("/a", b"", 1, 1)
    with pytest.raises(FileExistsError):
        Ros2McapWriter(path)
    _, summary, rows = read_mcap(path)
    assert summary.statistics.message_count == 200
    assert summary.statistics.chunk_count > 1  # bounded chunks
    assert [m.sequence for _, _, m, _ in rows] == list(range(1, 201))
    assert [(m.log_time, m.publish_time) for _, _, m, _ in rows][:2] == [(1000, 500), (1001, 501)]
    assert list(rows[5][3].data) == expected_data(1, 5)


def test_writer_chunks_survive_kill(tmp_path):
    """Every chunk but the one in progress is already on disk (flushed) before finish()."""
    import io

    from mcap.records import Message
    from mcap.stream_reader import StreamReader
    from rclpy.serialization import serialize_message

    path = tmp_path / "k.mcap"
    chunk_size = 8192
    total = 300
    w = Ros2McapWriter(path, chunk_size=chunk_size, compression=None)
    w.add_topic("/a", TYPE, None, None)
    record_size = 0
    for i in range(total):
        cdr = serialize_message(make_msg(1, i))
        record_size = 1 + 8 + 2 + 4 + 8 + 8 + len(cdr)
        w.write("/a", cdr, 1000 + i, 1000 + i)
    data = path.read_bytes()  # what a SIGKILL now would leave behind
    w.finish()
    sequences = []
    try:
        for record in StreamReader(io.BytesIO(data)).records:
            if isinstance(record, Message):
                sequences.append(record.sequence)
    except Exception:
        pass  # the unfinished end (no footer)
    per_chunk = chunk_size // record_size + 1
    assert sequences == list(range(1, len(sequences) + 1))
    assert len(sequences) >= total - per_chunk, (len(sequences), per_chunk)


# ---------------------------------------------------------------------------
# (a) in-process: own Context, publisher node and recorder on one executor
# ---------------------------------------------------------------------------

def test_in_process_recording(tmp_path, ros_context):
    topics = ["/test_rec/master/to_channel", "/test_rec/slave/telemetry"]
    bag = tmp_path / "inproc.mcap"
    summary_path = tmp_path / "summary.json"
    executor = SingleThreadedExecutor(context=ros_context)
    pub_node = Node("test_rec_pub", context=ros_context)
    recorder = RecorderNode(context=ros_context, parameter_overrides=[
        Parameter("bag_path", value=str(bag)),
        Parameter("topics", value=topics),
        Parameter("summary_path", value=str(summary_path)),
        Parameter("chunk_size", value=64 * 1024),
    ])
    publishers = [pub_node.create_publisher(Float64MultiArray, t, QOS) for t in topics]
    executor.add_node(pub_node)
    executor.add_node(recorder)

    def spin(step):
        executor.spin_once(timeout_sec=step)

    try:
        assert wait_for(lambda: all(p.get_subscription_count() >= 1 for p in publishers),
                        10.0, spin), "recorder subscriptions never matched"
        for i in range(N):
            for k, pub in enumerate(publishers):
                pub.publish(make_msg(k, i))
            if i % 50 == 0:
                spin(0.0)
        assert wait_for(lambda: all(c == N for c in recorder.received_counts().values()),
                        30.0, spin), recorder.received_counts()
        assert recorder.received_counts() == {t: N for t in topics}
        summary = recorder.finish()
        assert recorder.finish() is None  # idempotent
    finally:
        executor.remove_node(recorder)
        executor.remove_node(pub_node)
        recorder.destroy_node()
        pub_node.destroy_node()
        executor.shutdown()

    # Summary JSON.
    on_disk = json.loads(summary_path.read_text())
    assert on_disk == summary
    assert on_disk["bag"] == str(bag)
    assert on_disk["received"] == {t: N for t in topics}
    assert on_disk["bytes"] == bag.stat().st_size

    # rosbag2 layout, mcap_ros2 decoding.
    _, mcap_summary, rows, by_topic = check_rosbag2_layout(bag, topics)
    assert {by_topic[t].id: N for t in topics} == dict(
        mcap_summary.statistics.channel_message_counts)
    mcap_data = {t: [] for t in topics}
    for _, channel, message, decoded in rows:
        mcap_data[channel.topic].append(decoded)
        assert message.publish_time <= message.log_time  # source stamp precedes receipt
        assert message.publish_time > 1_000_000_000 * 1_000_000_000  # a real epoch stamp
    for k, t in enumerate(topics):
        assert len(mcap_data[t]) == N
        for i, msg in enumerate(mcap_data[t]):  # one publisher per topic: in order
            assert list(msg.data) == expected_data(k, i)
            assert msg.layout.dim[0].label == "t%d_sample" % k
            assert msg.layout.data_offset == i % 7
    # Per-channel sequence numbers.
    for t in topics:
        seqs = [m.sequence for _, c, m, _ in rows if c.topic == t]
        assert seqs == list(range(1, N + 1))
    # The (deprecated but still shipped) high-level mcap_ros2.reader agrees.
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        from mcap_ros2.reader import read_ros2_messages
    for t in topics:
        legacy = [list(m.ros_msg.data)
                  for m in read_ros2_messages(str(bag), topics=[t], log_time_order=False)]
        assert legacy == [list(m.data) for m in mcap_data[t]]

    # rosbags: opens the .mcap directly, every message deserializes, same data.
    with AnyReader([bag]) as reader:
        assert {c.topic: c.msgcount for c in reader.connections} == {t: N for t in topics}
        for c in reader.connections:
            assert c.msgtype == TYPE
            assert c.ext.serialization_format == "cdr"
            assert c.ext.offered_qos_profiles, "QoS not parsed"
            assert c.ext.offered_qos_profiles[0].reliability.name == "RELIABLE"
        rosbags_data = {t: [] for t in topics}
        for connection, _timestamp, raw in reader.messages():
            msg = reader.deserialize(raw, connection.msgtype)
            rosbags_data[connection.topic].append(list(msg.data))
    for t in topics:
        assert rosbags_data[t] == [list(m.data) for m in mcap_data[t]]


def test_type_hash_matches_publisher(ros_context):
    node = Node("test_rec_hash", context=ros_context)
    try:
        node.create_publisher(Float64MultiArray, "/test_rec/hash", QOS)
        infos = node.get_publishers_info_by_topic("/test_rec/hash")
        assert [str(i.topic_type_hash) for i in infos] == [type_hash(TYPE)]
    finally:
        node.destroy_node()


def test_bad_parameters(tmp_path, ros_context):
    with pytest.raises(ValueError, match="bag_path"):
        RecorderNode(context=ros_context, parameter_overrides=[
            Parameter("topics", value=["/x"])])
    with pytest.raises(ValueError, match="topics"):
        RecorderNode(context=ros_context, parameter_overrides=[
            Parameter("bag_path", value=str(tmp_path / "b.mcap"))])
    with pytest.raises(ValueError, match="types"):
        RecorderNode(context=ros_context, parameter_overrides=[
            Parameter("bag_path", value=str(tmp_path / "b.mcap")),
            Parameter("topics", value=["/x", "/y"]),
            Parameter("types", value=[TYPE])])
    with pytest.raises(ValueError, match="no_such_pkg"):
        RecorderNode(context=ros_context, parameter_overrides=[
            Parameter("bag_path", value=str(tmp_path / "b.mcap")),
            Parameter("topics", value=["/x"]),
            Parameter("types", value=["no_such_pkg/msg/X"])])
    with pytest.raises(ValueError, match="'view' must be one of auto, sim, wall, none"):
        RecorderNode(context=ros_context, parameter_overrides=[
            Parameter("bag_path", value=str(tmp_path / "b.mcap")),
            Parameter("topics", value=["/x"]), Parameter("view", value="sometimes")])
    with pytest.raises(ValueError, match="'foxglove'"):
        RecorderNode(context=ros_context, parameter_overrides=[
            Parameter("bag_path", value=str(tmp_path / "b.mcap")),
            Parameter("topics", value=["/x"]), Parameter("foxglove", value="host:port")])
    assert not (tmp_path / "b.mcap").exists()


# ---------------------------------------------------------------------------
# (b) subprocess: python -m teleop_bringup.recorder.node, stopped by a signal
# ---------------------------------------------------------------------------

def _subprocess_env():
    env = dict(os.environ)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    try:
        import teleop_bringup
        installed = Path(teleop_bringup.__file__).resolve().parent.parent
    except ImportError:  # pragma: no cover
        installed = None
    src = REPO / "src" / "teleop_bringup"
    # Make the subprocess import the same teleop_bringup as this test.
    paths = [str(installed or src)] + [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p]
    env["PYTHONPATH"] = os.pathsep.join(paths)
    return env


def _stop(proc, timeout=5.0):
    if proc.poll() is None:
        proc.kill()
        try:
            proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:  # pragma: no cover
            pass


def topics_in_partial_bag(path):
    """Topics with at least one message in the flushed chunks of an unfinished bag."""
    from mcap.records import Channel, Message
    from mcap.stream_reader import StreamReader

    try:
        data = path.read_bytes()
    except FileNotFoundError:
        return set()
    channels, seen = {}, set()
    try:
        for record in StreamReader(io.BytesIO(data)).records:
            if isinstance(record, Channel):
                channels[record.id] = record.topic
            elif isinstance(record, Message):
                seen.add(channels.get(record.channel_id))
    except Exception:
        pass  # the end of an unfinished file
    return seen


@pytest.mark.slow
@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT], ids=["SIGTERM", "SIGINT"])
def test_subprocess_signal_finishes_bag(tmp_path, ros_context, signum):
    name = signal.Signals(signum).name.lower()
    topics = ["/test_rec_%s/a" % name, "/test_rec_%s/b" % name]
    bag = tmp_path / "sub.mcap"
    summary_path = tmp_path / "sub.json"
    count = 200
    cmd = [sys.executable, "-m", "teleop_bringup.recorder.node", "--ros-args",
           "-p", "bag_path:=%s" % bag,
           "-p", "topics:=[%s]" % ",".join(topics),
           "-p", "summary_path:=%s" % summary_path,
           # Tiny chunks: each flushed chunk shows (from outside) what arrived.
           "-p", "chunk_size:=1024",
           "-r", "__node:=test_recorder_%s" % name]
    log_path = tmp_path / "recorder.log"
    log = log_path.open("wb")
    proc = subprocess.Popen(cmd, env=_subprocess_env(), stdout=log, stderr=subprocess.STDOUT,
                            cwd=str(tmp_path))
    node = Node("test_rec_sub_pub_%s" % name, context=ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    warmups = [0 for _ in topics]
    try:
        pubs = [node.create_publisher(Float64MultiArray, t, QOS) for t in topics]

        def spin(step):
            executor.spin_once(timeout_sec=step)

        ready = wait_for(lambda: proc.poll() is not None
                         or all(p.get_subscription_count() >= 1 for p in pubs), 30.0, spin)
        assert ready and proc.poll() is None, log_path.read_text()

        # Our writers see the recorder's readers, but its readers may not have
        # matched our writers yet (volatile: samples sent before that are not
        # for them).  Warm up until the recorder provably receives each topic.
        def recorder_receives():
            for k, pub in enumerate(pubs):
                msg = make_msg(k, warmups[k])
                msg.layout.dim[0].label = "warmup"
                pub.publish(msg)
                warmups[k] += 1
            return proc.poll() is not None or topics_in_partial_bag(bag) >= set(topics)

        assert wait_for(recorder_receives, 30.0, spin, step=0.1), log_path.read_text()
        assert proc.poll() is None, log_path.read_text()
        for i in range(count):
            for k, pub in enumerate(pubs):
                pub.publish(make_msg(k, i))
        # Reliable + keep_all: the samples are delivered even while we signal;
        # the recorder drains before finishing.
        proc.send_signal(signum)
        assert wait_for(lambda: proc.poll() is not None, 20.0, spin), "recorder did not exit"
        log.close()
        output = log_path.read_text()
        assert proc.returncode == 0, output
    finally:
        _stop(proc)
        log.close()
        executor.remove_node(node)
        node.destroy_node()
        executor.shutdown()

    summary = json.loads(summary_path.read_text())
    assert summary["bag"] == str(bag)
    assert summary["bytes"] == bag.stat().st_size
    header, mcap_summary, rows, by_topic = check_rosbag2_layout(bag, topics)
    stats = mcap_summary.statistics  # the file is finished: summary + statistics exist
    assert stats.chunk_count > 1
    assert dict(stats.channel_message_counts) == {
        by_topic[t].id: summary["received"][t] for t in topics}
    assert stats.message_count == len(rows) == sum(summary["received"].values())
    for k, t in enumerate(topics):
        real = [list(m.data) for _, c, _, m in rows
                if c.topic == t and m.layout.dim[0].label != "warmup"]
        assert real == [expected_data(k, i) for i in range(count)], output
        n_warm = summary["received"][t] - count
        assert 1 <= n_warm <= warmups[k]
    with AnyReader([bag]) as reader:
        n = sum(1 for c, _, raw in reader.messages() if reader.deserialize(raw, c.msgtype))
    assert n == stats.message_count
