"""Crash-safe bags: a bag cut anywhere (as SIGKILL leaves it) says it is truncated and what it
still holds; recover() writes a finished copy that mcap, rosbags and our reader open."""
from __future__ import annotations

import os

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")

from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from mcap.reader import make_reader  # noqa: E402
from rclpy.serialization import serialize_message  # noqa: E402
from rosbags.highlevel import AnyReader  # noqa: E402

from teleop_runs.bag.reader import read_rows  # noqa: E402
from teleop_bag.errors import BagRecoverError  # noqa: E402
from teleop_bag.metadata import qos_profiles_yaml  # noqa: E402
from teleop_bag.recover import bag_health, recover  # noqa: E402
from teleop_bag.writer import Ros2McapWriter  # noqa: E402
from teleop_channel import codec, topics  # noqa: E402
from teleop_control import registry  # noqa: E402
from teleop_plants import layouts  # noqa: E402

TYPE = "std_msgs/msg/Float64MultiArray"
QOS = qos_profiles_yaml([{"history": "keep_last", "depth": 5000, "reliability": "reliable",
                         "durability": "volatile"}])
N = 240
PAPER = registry.get("smc").layouts
TOPICS = {topics.MASTER_TELEMETRY: PAPER.master_telemetry,
          topics.SLAVE_TELEMETRY: PAPER.slave_telemetry,
          topics.CHANNEL_TO_SLAVE: layouts.MASTER_DELIVERY}


def row(lay, i):
    if lay.delivered:
        s = layouts.MasterSample(float(i), i * 1e-3, 0.1 * i, 0.2, 0.3, 0.4)
        return layouts.Delivery(i + 5, True, s)
    vals = [float(i)] + [0.5 * i + j for j in range(1, lay.width)]
    return lay.row(*vals)


def write_bag(path: Path, *, finish: bool = True, chunk_size: int = 4096):
    """A bag of N messages per topic, interleaved; returns (writer, [(topic, cdr, t)])."""
    w = Ros2McapWriter(path, chunk_size=chunk_size)
    for t in TOPICS:
        w.add_topic(t, TYPE, QOS)
    written = []
    for i in range(N):
        for topic, lay in TOPICS.items():
            cdr = serialize_message(codec.encode(lay, [row(lay, i)]))
            t = 1_000_000_000 + 1_000_000 * i + len(written)
            w.write(topic, cdr, t, t - 10)
            written.append((topic, cdr, t))
    if finish:
        w.finish()
    return w, written


@pytest.fixture(scope="module")
def bag(tmp_path_factory):
    path = tmp_path_factory.mktemp("bags") / "run.mcap"
    _, written = write_bag(path)
    return path, written


def cut(src: Path, n: int, dst: Path) -> Path:
    dst.write_bytes(src.read_bytes()[:n])
    return dst


def mcap_messages(path: Path):
    with open(path, "rb") as fh:
        reader = make_reader(fh)
        summary = reader.get_summary()
        msgs = [(ch.topic, bytes(m.data), m.log_time, m.publish_time, m.sequence)
                for _, ch, m in reader.iter_messages(log_time_order=False)]
    return summary, msgs


def test_a_finished_bag_is_healthy(bag):
    path, written = bag
    h = bag_health(path)
    assert h.finished and not h.truncated and h.reason == ""
    assert h.messages == len(written) and h.topics == {t: N for t in TOPICS}
    assert h.last_log_time == written[-1][2] and h.first_log_time == written[0][2]
    assert h.profile == "ros2" and h.has_summary and h.readable_bytes == h.size
    assert "finished" in h.describe()


def check_copy(dst: Path, expected):
    """A finished bag holding exactly ``expected`` (topic, cdr, log time), in order."""
    h = bag_health(dst)
    assert h.finished, h.reason
    summary, msgs = mcap_messages(dst)
    assert summary is not None and summary.statistics.message_count == len(expected)
    assert [(t, d, lt) for t, d, lt, _, _ in msgs] == expected
    assert all(pt == lt - 10 for _, _, lt, pt, _ in msgs)             # publish times kept
    # the channels are defined in the first chunk: a bag cut inside it has none left
    assert {ch.topic for ch in summary.channels.values()} == (set(TOPICS) if expected else set())
    for ch in summary.channels.values():                                # metadata kept
        assert ch.metadata["offered_qos_profiles"] == QOS
        assert ch.metadata["topic_type_hash"].startswith("RIHS01_")
        assert summary.schemas[ch.schema_id].name == TYPE
    names = [m.name for m in _metadata(dst)]
    assert names == ["rosbag2"]
    with AnyReader([dst]) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
        assert counts == ({t: sum(1 for x in expected if x[0] == t) for t in TOPICS}
                          if expected else {})
        got = [(c.topic, bytes(raw)) for c, _, raw in reader.messages()]
        for c in reader.connections:
            assert c.msgtype == TYPE and c.ext.offered_qos_profiles
    assert sorted(got) == sorted((t, d) for t, d, _ in expected)
    if expected:
        rows = read_rows(dst)
        for topic, lay in TOPICS.items():
            n = sum(1 for x in expected if x[0] == topic)
            assert rows.get(topic, []) == [row(lay, i) for i in range(n)]


def _metadata(path):
    with open(path, "rb") as fh:
        return list(make_reader(fh).iter_metadata())


@pytest.mark.parametrize("fraction", [0.001, 0.02, 0.25, 0.5, 0.75, 0.9, 0.97, 0.999])
def test_a_cut_bag_says_truncated_and_recovers(bag, tmp_path, fraction):
    path, written = bag
    size = path.stat().st_size
    n = max(9, int(size * fraction))
    src = cut(path, n, tmp_path / "cut.mcap")
    h = bag_health(src)
    assert not h.finished and h.truncated and h.reason
    assert h.size == n and h.readable_bytes <= n
    assert h.messages <= len(written)
    assert sum(h.topics.values()) == h.messages
    if h.messages:
        assert h.last_log_time == written[h.messages - 1][2]
    assert "TRUNCATED" in h.describe() and "recover" in h.describe()
    stats = recover(src, tmp_path / "fixed.mcap")
    assert stats.messages == h.messages and stats.source.messages == h.messages
    check_copy(tmp_path / "fixed.mcap", written[:h.messages])


def test_what_is_readable_grows_with_the_cut(bag, tmp_path):
    path, written = bag
    size = path.stat().st_size
    seen = []
    for n in range(9, size, max(1, size // 97)):
        seen.append(bag_health(cut(path, n, tmp_path / "c.mcap")).messages)
    assert seen == sorted(seen)
    assert seen[0] == 0 and seen[-1] > 0.9 * len(written)
    # cut in the summary section: every message is there, the bag is still unfinished
    h = bag_health(cut(path, size - 20, tmp_path / "c.mcap"))
    assert h.messages == len(written) and not h.finished


def test_an_unfinished_writer_loses_at_most_the_chunk_in_progress(tmp_path):
    """What SIGKILL leaves: the writer's file as it is on disk before finish()."""
    path = tmp_path / "live.mcap"
    chunk = 4096
    w, written = write_bag(path, finish=False, chunk_size=chunk)
    data = path.read_bytes()
    w.finish()
    killed = tmp_path / "killed.mcap"
    killed.write_bytes(data)
    h = bag_health(killed)
    assert not h.finished
    per_chunk = chunk // min(len(cdr) for _, cdr, _ in written) + 1
    assert len(written) - per_chunk <= h.messages < len(written)
    stats = recover(killed, tmp_path / "fixed.mcap")
    check_copy(tmp_path / "fixed.mcap", written[:stats.messages])


def test_recovering_a_finished_bag_copies_it(bag, tmp_path):
    path, written = bag
    stats = recover(path, tmp_path / "copy.mcap")
    assert stats.messages == len(written) and stats.source.finished
    check_copy(tmp_path / "copy.mcap", written)


def test_refusals(bag, tmp_path):
    path, _ = bag
    not_mcap = tmp_path / "x.mcap"
    not_mcap.write_bytes(b"hello world, not a bag")
    with pytest.raises(BagRecoverError, match="not an MCAP file"):
        bag_health(not_mcap)
    with pytest.raises(BagRecoverError, match="not an MCAP file"):
        recover(not_mcap, tmp_path / "y.mcap")
    assert not (tmp_path / "y.mcap").exists() and not list(tmp_path.glob("*.recovering"))
    (tmp_path / "exists.mcap").write_bytes(b"")
    with pytest.raises(BagRecoverError, match="exists"):
        recover(path, tmp_path / "exists.mcap")
    with pytest.raises(BagRecoverError, match="cannot read"):
        bag_health(tmp_path / "missing.mcap")
    empty = cut(path, 8, tmp_path / "magic_only.mcap")
    h = bag_health(empty)
    assert h.messages == 0 and not h.finished and h.reason
    recover(empty, tmp_path / "empty_copy.mcap")
    check_copy(tmp_path / "empty_copy.mcap", [])


def test_a_real_run_cut_in_half_recovers_the_first_half_exactly(tmp_path):
    from teleop_runs.bag.reader import read_trajectory
    from teleop_bringup.launch.inprocess import run_inprocess
    from teleop_runs.sim import run_reference
    from teleop_scenario.config import load_scenario
    # 3 s: a few of the recorder's 512 KiB chunks
    sc = load_scenario(duration=3.0, overrides=["channel.T1=0.004", "channel.T2=0.007"])
    run = run_inprocess(sc, tmp_path / "run.mcap")
    size = run.bag.stat().st_size
    src = cut(run.bag, size // 2, tmp_path / "half.mcap")
    h = bag_health(src)
    from teleop_runs.bag.reader import message_counts     # the view's messages included
    assert not h.finished and 0 < h.messages < sum(message_counts(run.bag).values())
    recover(src, tmp_path / "fixed.mcap")
    got = read_trajectory(tmp_path / "fixed.mcap")
    ref = run_reference(sc).trajectory
    n = len(got)
    assert 0 < n < sc.steps
    for side in ("master", "slave"):
        for name, col in getattr(got, side).items():
            np.testing.assert_array_equal(col, getattr(ref, side)[name][:n], err_msg=name)
