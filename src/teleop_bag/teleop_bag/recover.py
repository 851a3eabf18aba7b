"""Crash-safe bags, the reading side: how much of a (possibly truncated) MCAP bag is readable,
and a finished copy of that part.

A recorder killed with SIGKILL leaves an MCAP file without its summary and footer, cut
somewhere in the chunk it was writing (teleop_bag.writer flushes each finished
chunk, so everything before that chunk is on disk). :func:`bag_health` reads such a file
front to back with mcap's non-seeking :class:`~mcap.stream_reader.StreamReader`, CRCs
checked, until the first damaged or incomplete record, and says what it holds;
:func:`recover` writes a finished copy of that readable part: the same header profile, the
same schemas, the same channels with their metadata (QoS profiles, type hashes), every
readable message with its log time, publish time and sequence number, the metadata records
and attachments that were complete, and a new ``rosbag2`` metadata record describing the
copy (as rosbag2 writes at the end of a bag), so rosbag2 tools, rosbags and mcap read it.
"""
from __future__ import annotations

import os
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any
from collections.abc import Callable, Iterator

from .errors import BagRecoverError
from .metadata import dump_yaml, rosbag2_metadata

__all__ = ["BagHealth", "RecoverStats", "bag_health", "recover"]

MAGIC = b"\x89MCAP0\r\n"
LIBRARY = "teleop_bag.recover"


class _Short(Exception):
    pass


class _SinkError(Exception):
    """An error of the consumer (the copy being written), not of the bag being read."""


class _ExactReader:
    """A read-only stream whose short reads raise: a record cut off by the end of the file
    is an error, never a silently shorter record."""

    def __init__(self, raw):
        self._raw = raw
        self.offset = 0

    def read(self, n: int = -1) -> bytes:
        data = self._raw.read(n)
        if n is not None and n >= 0 and len(data) != n:
            if not data:
                raise _Short(f"the file ends at byte {self.offset}, before its footer")
            raise _Short(f"the file ends inside a record ({len(data)} of {n} bytes)")
        self.offset += len(data)
        return data

    def readable(self) -> bool:
        return True


@dataclass
class BagHealth:
    """What a bag holds, as far as it can be read from the start."""

    path: Path
    finished: bool                 # footer and closing magic read: a complete file
    messages: int                  # messages readable
    topics: dict[str, int]         # per topic, messages readable (every channel listed)
    last_log_time: int | None      # ns, of the last readable message
    reason: str                    # why reading stopped ("" when finished)
    first_log_time: int | None = None
    size: int = 0                  # bytes in the file
    readable_bytes: int = 0        # up to the end of the last complete record
    profile: str = ""
    has_summary: bool = False

    @property
    def truncated(self) -> bool:
        return not self.finished

    def describe(self) -> str:
        """One paragraph for `teleop-bag info`."""
        state = "finished" if self.finished else f"TRUNCATED ({self.reason})"
        lines = [f"{self.path}: {state}",
                 f"  {self.messages} readable message(s) in {self.readable_bytes} of "
                 f"{self.size} bytes"]
        if self.last_log_time is not None:
            span = (self.last_log_time - (self.first_log_time or 0)) / 1e9
            lines.append(f"  log time {self.first_log_time} .. {self.last_log_time} ns "
                         f"({span:.3f} s)")
        for topic, n in sorted(self.topics.items()):
            lines.append(f"  {topic}: {n}")
        if self.truncated:
            lines.append("  recover a finished copy with: teleop-bag recover SRC DST")
        return "\n".join(lines)


@dataclass
class RecoverStats:
    """What :func:`recover` wrote."""

    source: BagHealth
    dst: Path
    messages: int
    topics: dict[str, int] = field(default_factory=dict)
    schemas: int = 0
    channels: int = 0
    metadata: int = 0
    attachments: int = 0


def _records(path: Path, on_offset: Callable[[int], None]) -> Iterator[Any]:
    """Every readable record (chunks opened), then raises at the first damaged one;
    ``on_offset`` gets the file offset after each complete top-level record."""
    from mcap.stream_reader import StreamReader
    with open(path, "rb") as raw:
        if raw.read(len(MAGIC)) != MAGIC:
            raise BagRecoverError(f"{path}: not an MCAP file (no MCAP magic)")
        raw.seek(0)
        stream = _ExactReader(raw)
        reader = StreamReader(stream, validate_crcs=True, record_size_limit=1 << 31)
        for record in reader.records:
            on_offset(stream.offset)
            yield record


def _scan(path: Path, sink=None) -> BagHealth:
    """Read ``path`` as far as possible; give each record to ``sink`` (if any)."""
    from mcap.records import Channel, Footer, Header, Message
    path = Path(path)
    try:
        size = path.stat().st_size
    except OSError as err:
        raise BagRecoverError(f"{path}: cannot read ({err.strerror})") from None
    channels: dict[int, str] = {}
    counts: dict[int, int] = defaultdict(int)
    first = last = None
    finished = False
    profile = ""
    has_summary = False
    readable = [0]
    reason = ""
    n = 0

    def mark(offset: int) -> None:
        readable[0] = offset

    try:
        for record in _records(path, mark):
            if isinstance(record, Message):
                if record.channel_id not in channels:
                    raise ValueError(f"a message on channel {record.channel_id}, which was "
                                     f"never defined")
                counts[record.channel_id] += 1
                n += 1
                t = record.log_time
                first = t if first is None else min(first, t)
                last = t if last is None else max(last, t)
            elif isinstance(record, Channel):
                channels.setdefault(record.id, record.topic)
            elif isinstance(record, Header):
                profile = record.profile
            elif isinstance(record, Footer):
                finished = True
                has_summary = record.summary_start != 0
            if sink is not None:
                try:
                    sink(record)
                except Exception as err:
                    raise _SinkError(f"{type(err).__name__}: {err}") from err
    except (BagRecoverError, _SinkError):
        raise
    except Exception as err:     # the first damaged or incomplete record ends the reading
        what = type(err).__name__
        text = str(err) or what
        if readable[0] <= len(MAGIC) and not channels and n == 0 and profile == "":
            reason = f"unreadable after the magic: {text}"
        else:
            reason = f"stops at byte {readable[0]}: {text}" + (
                "" if isinstance(err, _Short) else f" ({what})")
        finished = False
    if finished:
        readable[0] = size
    merged: dict[str, int] = defaultdict(int)
    for cid, topic in channels.items():
        merged[topic] += counts.get(cid, 0)
    return BagHealth(path=path, finished=finished, messages=n, topics=dict(merged),
                     last_log_time=last, reason=reason, first_log_time=first, size=size,
                     readable_bytes=readable[0], profile=profile, has_summary=has_summary)


def bag_health(path: str | os.PathLike) -> BagHealth:
    """Whether the bag is finished, and what can be read of it (see :class:`BagHealth`)."""
    return _scan(Path(path))


def recover(src: str | os.PathLike, dst: str | os.PathLike, *,
            overwrite: bool = False) -> RecoverStats:
    """Write a finished copy of everything readable in ``src`` to ``dst`` (see module doc).

    ``dst`` is written under a temporary name and renamed when complete; an existing
    ``dst`` is refused unless ``overwrite``. Works on finished bags too (a plain re-write).
    """
    from mcap.records import Attachment, Channel, Header, Message, Metadata, Schema
    from mcap.writer import CompressionType, Writer

    src, dst = Path(src), Path(dst)
    if dst.exists() and not overwrite:
        raise BagRecoverError(f"{dst}: exists (pass overwrite=True to replace it)")
    if src.resolve() == dst.resolve():
        raise BagRecoverError(f"{dst}: the copy must not replace its source")
    tmp = dst.with_name(dst.name + ".recovering")
    dst.parent.mkdir(parents=True, exist_ok=True)
    fh = open(tmp, "wb")
    writer = Writer(fh, compression=CompressionType.ZSTD)
    state: dict[str, Any] = {"started": False, "schemas": {}, "channels": {},
                             "schema_info": {}, "channel_info": {}, "metadata": [],
                             "attachments": 0, "counts": defaultdict(int),
                             "first": None, "last": None}

    def start(profile: str) -> None:
        if not state["started"]:
            writer.start(profile=profile, library=LIBRARY)
            state["started"] = True

    def sink(record) -> None:
        if isinstance(record, Header):
            start(record.profile)
            return
        start("ros2")
        if isinstance(record, Schema):
            if record.id not in state["schemas"]:
                state["schemas"][record.id] = writer.register_schema(
                    name=record.name, encoding=record.encoding, data=record.data)
                state["schema_info"][record.id] = record.name
        elif isinstance(record, Channel):
            if record.id not in state["channels"]:
                schema = state["schemas"].get(record.schema_id, 0)
                state["channels"][record.id] = writer.register_channel(
                    topic=record.topic, message_encoding=record.message_encoding,
                    schema_id=schema, metadata=dict(record.metadata))
                state["channel_info"][record.id] = record
        elif isinstance(record, Message):
            writer.add_message(channel_id=state["channels"][record.channel_id],
                               log_time=record.log_time, data=record.data,
                               publish_time=record.publish_time, sequence=record.sequence)
            state["counts"][record.channel_id] += 1
            t = record.log_time
            state["first"] = t if state["first"] is None else min(state["first"], t)
            state["last"] = t if state["last"] is None else max(state["last"], t)
        elif isinstance(record, Metadata):
            if record.name != "rosbag2":          # rewritten below for the copy
                writer.add_metadata(record.name, dict(record.metadata))
                state["metadata"].append(record.name)
        elif isinstance(record, Attachment):
            writer.add_attachment(create_time=record.create_time, log_time=record.log_time,
                                  name=record.name, media_type=record.media_type,
                                  data=record.data)
            state["attachments"] += 1

    try:
        try:
            health = _scan(src, sink)
        except _SinkError as err:
            raise BagRecoverError(f"{dst}: cannot write the copy ({err})") from None
        start(health.profile or "ros2")
        if (health.profile or "ros2") == "ros2":
            writer.add_metadata("rosbag2", {"serialized_metadata": _rosbag2_metadata(
                dst.name, state)})
        writer.finish()
        fh.close()
        os.replace(tmp, dst)
    except BaseException:
        fh.close()
        try:
            tmp.unlink()
        except OSError:
            pass
        raise
    topics: dict[str, int] = defaultdict(int)
    for cid, ch in state["channel_info"].items():
        topics[ch.topic] += state["counts"].get(cid, 0)
    return RecoverStats(source=health, dst=dst, messages=sum(state["counts"].values()),
                        topics=dict(topics), schemas=len(state["schemas"]),
                        channels=len(state["channels"]),
                        metadata=len(state["metadata"]) + 1, attachments=state["attachments"])


def _rosbag2_metadata(name: str, state: dict) -> str:
    """The ``rosbag2`` metadata record's YAML for the copy (rosbag2 metadata version 9)."""
    import yaml
    per_topic: dict[str, tuple[dict, list[int]]] = {}
    for cid, ch in state["channel_info"].items():
        entry = per_topic.get(ch.topic)
        if entry is None:
            qos_text = ch.metadata.get("offered_qos_profiles", "")
            try:
                qos = yaml.safe_load(qos_text) if qos_text else []
            except yaml.YAMLError:
                qos = qos_text
            type_name = state["schema_info"].get(ch.schema_id, "")
            entry = per_topic[ch.topic] = ({
                "name": ch.topic, "type": type_name,
                "serialization_format": ch.message_encoding,
                "offered_qos_profiles": qos if qos is not None else [],
                "type_description_hash": ch.metadata.get("topic_type_hash", ""),
            }, [0])
        entry[1][0] += state["counts"].get(cid, 0)
    topics = [(meta, count[0]) for meta, count in per_topic.values()]
    return dump_yaml(rosbag2_metadata(name, state["first"], state["last"], topics,
                                      ros_distro=os.environ.get("ROS_DISTRO") or "jazzy",
                                      custom_data={"recovered_by": LIBRARY}))
