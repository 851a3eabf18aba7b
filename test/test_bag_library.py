"""teleop_bag on its own: bags written with the library and read back with rosbags and with the
mcap reader (mcap_ros2 decoder), what they parse back; the recovery of a bag cut inside a
chunk (as SIGKILL leaves it); the usage example of the package docstring."""
from __future__ import annotations

import doctest
import signal
import subprocess
import sys
import tempfile
import textwrap
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader

import teleop_bag
from teleop_bag import cdr
from teleop_bag.metadata import qos_profiles_yaml
from teleop_bag.recover import bag_health, recover
from teleop_bag.writer import Ros2McapWriter

T0 = 1_700_000_000_000_000_000          # ns
DT = 1_000_000
N = 20
QOS = qos_profiles_yaml([{"history": "keep_last", "depth": 10, "reliability": "reliable",
                          "durability": "volatile"}])
JOINT = cdr.joint_state_template("j1", "base")
WRENCH = cdr.wrench_template("tool")
CLOCK = cdr.clock_template()


def _stamps(n: int = N, t0: int = T0) -> np.ndarray:
    return t0 + DT * np.arange(n, dtype=np.int64)


def _write_tiny(path: Path) -> None:
    """/joint and /clock one message at a time (write), /wrench as one chunk (write_steps)."""
    stamps = _stamps()
    pos = 0.5 * np.arange(N)
    with Ros2McapWriter(path, chunk_size=4096) as bag:
        bag.add_topic("/joint", cdr.JOINT_STATE, QOS)
        bag.add_topic("/clock", cdr.CLOCK)
        bag.add_topic("/wrench", cdr.WRENCH_STAMPED, QOS)
        rows = JOINT.encode(stamps, position=pos, velocity=-pos, effort=2 * pos)
        clock = CLOCK.encode(stamps)
        for i, t in enumerate(stamps):
            bag.write("/joint", rows[i].tobytes(), int(t) + 7, int(t))
            bag.write("/clock", clock[i].tobytes(), int(t))
        bag.write_steps([(stamps, [("/wrench", WRENCH, {"force_x": pos, "torque_z": 1.5})])])


@pytest.fixture(scope="module")
def tiny(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("bag") / "tiny.mcap"
    _write_tiny(path)
    return path


def test_rosbags_reads_topics_types_counts_values_and_stamps(tiny):
    stamps, pos = _stamps(), 0.5 * np.arange(N)
    with AnyReader([tiny]) as reader:
        assert {c.topic: (c.msgtype, c.msgcount) for c in reader.connections} == {
            "/joint": (cdr.JOINT_STATE, N), "/clock": (cdr.CLOCK, N),
            "/wrench": (cdr.WRENCH_STAMPED, N)}
        got: dict[str, list] = {"/joint": [], "/clock": [], "/wrench": []}
        for conn, t, raw in reader.messages():
            got[conn.topic].append((t, reader.deserialize(raw, conn.msgtype)))
    for i, (t, msg) in enumerate(got["/joint"]):
        assert t == stamps[i] + 7                                   # the log time
        assert msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec == stamps[i]
        assert msg.header.frame_id == "base" and list(msg.name) == ["j1"]
        assert list(msg.position) == [pos[i]] and list(msg.velocity) == [-pos[i]]
        assert list(msg.effort) == [2 * pos[i]]
    for i, (t, msg) in enumerate(got["/clock"]):
        assert t == stamps[i] and msg.clock.sec * 10**9 + msg.clock.nanosec == stamps[i]
    for i, (t, msg) in enumerate(got["/wrench"]):
        assert t == stamps[i] and msg.header.frame_id == "tool"
        assert msg.wrench.force.x == pos[i] and msg.wrench.torque.z == 1.5
        assert msg.wrench.force.y == 0.0


def test_the_mcap_reader_decodes_the_same_with_mcap_ros2(tiny):
    stamps, pos = _stamps(), 0.5 * np.arange(N)
    with open(tiny, "rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        header = reader.get_header()
        summary = reader.get_summary()
        decoded = [(ch.topic, schema.name, m.log_time, m.publish_time, m.sequence, msg)
                   for schema, ch, m, msg in reader.iter_decoded_messages(log_time_order=True)]
        names = [m.name for m in reader.iter_metadata()]
    assert header.profile == "ros2"
    assert summary.statistics.message_count == 3 * N
    for ch in summary.channels.values():
        assert ch.message_encoding == "cdr" and ch.metadata["topic_type_hash"].startswith("RIHS01_")
        assert ch.metadata["offered_qos_profiles"] == (QOS if ch.topic != "/clock" else "[]")
    assert names == ["rosbag2"]
    joint = [d for d in decoded if d[0] == "/joint"]
    assert [d[1] for d in joint] == [cdr.JOINT_STATE] * N
    assert [(d[2], d[3], d[4]) for d in joint] == [(s + 7, s, i + 1) for i, s in enumerate(stamps)]
    assert [d[5].position for d in joint] == [[p] for p in pos]
    wrench = [d for d in decoded if d[0] == "/wrench"]
    assert [(d[2], d[3], d[4]) for d in wrench] == [(s, s, i + 1) for i, s in enumerate(stamps)]
    assert [d[5].wrench.force.x for d in wrench] == list(pos)


def test_the_rosbag2_metadata_record_describes_the_bag(tiny):
    import yaml
    with open(tiny, "rb") as fh:
        record = next(m for m in make_reader(fh).iter_metadata() if m.name == "rosbag2")
    doc = yaml.safe_load(record.metadata["serialized_metadata"])
    assert doc["version"] == 9 and doc["storage_identifier"] == "mcap"
    assert doc["message_count"] == 3 * N and doc["relative_file_paths"] == ["tiny.mcap"]
    assert doc["starting_time"]["nanoseconds_since_epoch"] == T0
    assert doc["duration"]["nanoseconds"] == (N - 1) * DT + 7
    per_topic = {t["topic_metadata"]["name"]: t for t in doc["topics_with_message_count"]}
    assert {k: v["message_count"] for k, v in per_topic.items()} == {
        "/joint": N, "/clock": N, "/wrench": N}
    assert per_topic["/joint"]["topic_metadata"]["offered_qos_profiles"][0]["depth"] == 10


def test_finish_is_idempotent_and_ends_writing(tmp_path):
    bag = Ros2McapWriter(tmp_path / "a.mcap")
    bag.add_topic("/clock", cdr.CLOCK)
    bag.write("/clock", CLOCK.encode(_stamps(1))[0].tobytes(), T0)
    bag.finish()
    bag.finish()
    assert bag.finished and bag.message_count == 1
    with pytest.raises(RuntimeError, match="finished"):
        bag.write("/clock", b"", T0)
    with pytest.raises(FileExistsError):
        Ros2McapWriter(tmp_path / "a.mcap")
    assert bag_health(tmp_path / "a.mcap").finished


def test_an_explicit_definition_needs_no_installed_interface(tmp_path):
    definition = "int32 data\n"
    with Ros2McapWriter(tmp_path / "b.mcap") as bag:
        bag.add_topic("/n", "nowhere_msgs/msg/Int", definition=definition)
        bag.write("/n", b"\x00\x01\x00\x00" + (42).to_bytes(4, "little"), T0)
    with open(tmp_path / "b.mcap", "rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        ((schema, ch, _, msg),) = list(reader.iter_decoded_messages())
    assert schema.data.decode() == definition and ch.metadata["topic_type_hash"] == ""
    assert msg.data == 42


# -- a bag cut inside a chunk ----------------------------------------------------------------

def _chunks(path: Path):
    with open(path, "rb") as fh:
        return sorted(make_reader(fh).get_summary().chunk_indexes,
                      key=lambda c: c.chunk_start_offset)


def test_a_bag_cut_inside_a_chunk_recovers_the_complete_chunks(tmp_path):
    src = tmp_path / "whole.mcap"
    stamps = _stamps(400)
    rows = JOINT.encode(stamps, position=np.arange(400.0))
    with Ros2McapWriter(src, chunk_size=2048) as bag:
        bag.add_topic("/joint", cdr.JOINT_STATE, QOS)
        for t, r in zip(stamps, rows):
            bag.write("/joint", r.tobytes(), int(t))
    chunks = _chunks(src)
    assert len(chunks) >= 4
    third = chunks[2]
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(src.read_bytes()[:third.chunk_start_offset + third.chunk_length // 2])
    kept = [int(t) for t in stamps if t <= chunks[1].message_end_time]

    health = bag_health(cut)
    assert health.truncated and health.messages == len(kept)
    stats = recover(cut, tmp_path / "copy.mcap")
    assert stats.messages == len(kept) and stats.topics == {"/joint": len(kept)}
    with AnyReader([tmp_path / "copy.mcap"]) as reader:
        got = [(t, reader.deserialize(raw, c.msgtype)) for c, t, raw in reader.messages()]
    assert [t for t, _ in got] == kept
    assert [m.position[0] for _, m in got] == list(np.arange(len(kept), dtype=float))


CHILD = textwrap.dedent("""
    import os, signal, sys
    import numpy as np
    from teleop_bag import cdr
    from teleop_bag.writer import Ros2McapWriter
    tpl = cdr.clock_template()
    stamps = {t0} + np.arange(35, dtype=np.int64)
    rows = tpl.encode(stamps)
    bag = Ros2McapWriter(sys.argv[1], chunk_size=1 << 20)
    bag.add_topic("/clock", cdr.CLOCK)
    for i, t in enumerate(stamps):
        bag.write("/clock", rows[i].tobytes(), int(t))
        if i % 10 == 9:
            bag.flush()                # chunks of 10 reach the file
    os.kill(os.getpid(), signal.SIGKILL)   # 5 messages in the chunk in progress
""")


def test_a_writer_killed_with_sigkill_leaves_its_flushed_chunks(tmp_path):
    path = tmp_path / "killed.mcap"
    proc = subprocess.run([sys.executable, "-c", CHILD.format(t0=T0), str(path)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == -signal.SIGKILL, proc.stderr
    health = bag_health(path)
    assert health.truncated and health.topics == {"/clock": 30}
    stats = recover(path, tmp_path / "copy.mcap")
    assert stats.messages == 30
    with AnyReader([tmp_path / "copy.mcap"]) as reader:
        assert [t for _, t, _ in reader.messages()] == [T0 + i for i in range(30)]


# -- the package docstring's example -------------------------------------------------------

def test_the_usage_example_of_the_package_docstring_runs(tmp_path, monkeypatch):
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))    # where the example writes
    result = doctest.testmod(teleop_bag, verbose=False, report=True)
    assert result.attempted >= 10 and result.failed == 0
    assert len(list(tmp_path.rglob("demo.mcap"))) == 1
