"""Reading a teleop MCAP bag back into named rows and trajectories (no ROS runtime needed).

Messages are decoded with mcap-ros2-support from the schemas stored in the bag, and their
rows with :mod:`teleop_channel.codec` (which checks each message's layout labels).
"""
from __future__ import annotations

from collections import defaultdict
from pathlib import Path
from typing import Iterable

from teleop_channel import codec, topics
from teleop_channel.layouts import LAYOUTS, MASTER_TELEMETRY, SLAVE_TELEMETRY

from .trajectory import Trajectory


class BagError(Exception):
    """A file that is not a readable teleop bag (the message says why, in one line)."""


def _reader(path: str | Path):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    p = Path(path)
    if not p.exists():
        raise BagError(f"{p}: no such file")
    if p.is_dir():
        found = sorted(p.glob("*.mcap"))
        if not found:
            raise BagError(f"{p}: a folder with no .mcap file")
        p = found[0]
    if p.stat().st_size == 0:
        raise BagError(f"{p}: empty file")
    with open(p, "rb") as fh:
        magic = fh.read(8)
    if magic != b"\x89MCAP0\r\n":
        raise BagError(f"{p}: not an MCAP file")
    return p, make_reader, DecoderFactory


def read_messages(path: str | Path, topic_names: Iterable[str] | None = None):
    """Yield (topic, decoded message, log_time_ns) in log-time order."""
    p, make_reader, DecoderFactory = _reader(path)
    wanted = set(topic_names) if topic_names is not None else None
    with open(p, "rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        try:
            for schema, channel, message, decoded in reader.iter_decoded_messages(
                    topics=list(wanted) if wanted is not None else None, log_time_order=False):
                yield channel.topic, decoded, message.log_time
        except Exception as err:   # truncated or corrupt: say so in one line
            raise BagError(f"{p}: cannot read past a damaged part ({type(err).__name__}: "
                           f"{err})") from None


def read_rows(path: str | Path, topic_names: Iterable[str] | None = None) -> dict[str, list]:
    """Per topic, every row of every message, decoded with the layout its labels name."""
    rows: dict[str, list] = defaultdict(list)
    for topic, msg, _ in read_messages(path, topic_names):
        name, _fields = codec.layout_of(msg)
        layout = LAYOUTS.get(name)
        if layout is None:
            raise BagError(f"{topic}: unknown layout {name!r}")
        rows[topic].extend(codec.decode(layout, msg, check_finite=False))
    return dict(rows)


def read_trajectory(path: str | Path, master_topic: str = topics.MASTER_TELEMETRY,
                    slave_topic: str = topics.SLAVE_TELEMETRY) -> Trajectory:
    """The run's trajectory from the two telemetry topics, ordered by step index."""
    rows = read_rows(path, [master_topic, slave_topic])
    missing = [t for t in (master_topic, slave_topic) if not rows.get(t)]
    if missing:
        raise BagError(f"{path}: no telemetry on {', '.join(missing)}")
    m = sorted(rows[master_topic], key=lambda r: r.k)
    s = sorted(rows[slave_topic], key=lambda r: r.k)
    assert all(isinstance(r, MASTER_TELEMETRY.row) for r in m)
    assert all(isinstance(r, SLAVE_TELEMETRY.row) for r in s)
    return Trajectory.from_rows(m, s)


def message_counts(path: str | Path) -> dict[str, int]:
    """Messages per topic, from the bag's summary statistics when it has one."""
    p, make_reader, _ = _reader(path)
    with open(p, "rb") as fh:
        summary = make_reader(fh).get_summary()
    if summary is None or summary.statistics is None:
        counts: dict[str, int] = defaultdict(int)
        for topic, _msg, _t in read_messages(p):
            counts[topic] += 1
        return dict(counts)
    return {summary.channels[cid].topic: n
            for cid, n in summary.statistics.channel_message_counts.items()}
