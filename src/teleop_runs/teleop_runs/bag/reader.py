"""Reading a teleop MCAP bag back into named rows and trajectories (no ROS runtime needed).

Messages are decoded with mcap-ros2-support from the schemas stored in the bag, and their
rows with :mod:`teleop_channel.codec` (which checks each message's layout labels); the
trajectory, which every run's read-back needs, comes through :mod:`bag_arrays` (the CDR
payload as a numpy view: several times faster, a fraction of the memory).
"""
from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path
from collections.abc import Iterable

from teleop_channel import codec, topics

from teleop_runs.bag.arrays import read_trajectory as _read_arrays
from teleop_runs.bag.files import MCAP_MAGIC, BagError, check_channel, resolve as _reader
from teleop_plants.layouts import LAYOUT_NAMES, layout_from_labels

from teleop_runs.trajectory import Trajectory

__all__ = ["BagError", "inspect_bag", "message_counts", "read_messages", "read_rows",
           "read_tables", "read_trajectory", "require_finished"]


def read_messages(path: str | Path, topic_names: Iterable[str] | None = None):
    """Yield (topic, decoded message, log_time_ns) in log-time order."""
    p, make_reader, DecoderFactory = _reader(path)
    wanted = set(topic_names) if topic_names is not None else None
    with open(p, "rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        _check_encodings(reader, wanted)
        try:
            for schema, channel, message, decoded in reader.iter_decoded_messages(
                    topics=list(wanted) if wanted is not None else None, log_time_order=False):
                yield channel.topic, decoded, message.log_time
        except Exception as err:   # truncated or corrupt: say so in one line
            raise BagError(f"{p}: cannot read past a damaged part ({type(err).__name__}: "
                           f"{err})") from None


def _check_encodings(reader, wanted: set[str] | None) -> None:
    """BagError for a channel (of the wanted topics) that is not cdr Float64MultiArray,
    before the decoder fails on it as if the bag were damaged (finished bags)."""
    try:
        summary = reader.get_summary()
    except Exception:        # no usable summary: the decoder will say what is wrong
        return
    if summary is None:
        return
    for ch in summary.channels.values():
        if wanted is None or ch.topic in wanted:
            schema = summary.schemas.get(ch.schema_id)
            check_channel(ch.topic, ch.message_encoding, schema.name if schema else "")


def read_rows(path: str | Path, topic_names: Iterable[str] | None = None) -> dict[str, list]:
    """Per topic, every row of every message, decoded with the layout its labels name
    (``topic_names`` None: every Float64MultiArray topic, not the view's)."""
    if topic_names is None:
        topic_names = multiarray_topics(path)
    rows: dict[str, list] = defaultdict(list)
    for topic, msg, _ in read_messages(path, topic_names):
        name, fields = codec.layout_of(msg)
        if name not in LAYOUT_NAMES:
            raise BagError(f"{topic}: unknown layout {name!r}")
        rows[topic].extend(codec.decode(layout_from_labels(name, fields), msg,
                                        check_finite=False))
    return dict(rows)


MULTIARRAY = "std_msgs/msg/Float64MultiArray"


def multiarray_topics(path: str | Path) -> list[str]:
    """The bag's std_msgs/Float64MultiArray topics (the teleop layouts) and every raw teleop
    topic whatever its type (a wrong encoding on one is then named by the reader)."""
    return [t.topic for t in inspect_bag(path, layouts=False).topics
            if t.type == MULTIARRAY or t.topic in topics.ALL_TOPICS]


def read_trajectory(path: str | Path, master_topic: str = topics.MASTER_TELEMETRY,
                    slave_topic: str = topics.SLAVE_TELEMETRY) -> Trajectory:
    """The run's trajectory from the two telemetry topics, ordered by step index
    (:func:`teleop_runs.bag.arrays.read_trajectory`)."""
    return _read_arrays(path, master_topic, slave_topic)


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


# ---- inspection: finished or truncated, what each topic holds (teleop-bag info) -----------


@dataclass
class TopicInfo:
    """One channel of a bag: its type, message count, time span, QoS and layout labels."""

    topic: str
    type: str
    encoding: str
    count: int
    qos: list = field(default_factory=list)     # offered_qos_profiles, parsed (list of dicts)
    qos_text: str = ""
    type_hash: str = ""
    layout: str | None = None                   # dim[0].label of the first message
    fields: tuple[str, ...] = ()                # dim[1].label of the first message


@dataclass
class BagInfo:
    """What ``inspect_bag`` found. ``status`` is ``finished`` (footer and summary present),
    ``unindexed`` (footer but no summary: readable by a linear scan) or ``truncated`` (no
    footer: the recording did not finish; counts are those of the complete records)."""

    path: Path
    size: int
    status: str
    profile: str = ""
    library: str = ""
    start_ns: int | None = None
    end_ns: int | None = None
    message_count: int = 0
    chunk_count: int = 0
    compression: tuple[str, ...] = ()
    topics: list[TopicInfo] = field(default_factory=list)
    metadata: dict[str, dict] = field(default_factory=dict)
    detail: str = ""                            # why it is not finished, when it is not

    @property
    def finished(self) -> bool:
        return self.status == "finished"

    @property
    def duration_ns(self) -> int:
        if self.start_ns is None or self.end_ns is None:
            return 0
        return self.end_ns - self.start_ns


def _parse_qos(text: str) -> list:
    if not text:
        return []
    try:
        import yaml
        data = yaml.safe_load(text)
    except Exception:
        return []
    return data if isinstance(data, list) else []


def _has_footer(p: Path) -> bool:
    size = p.stat().st_size
    if size < 2 * len(MCAP_MAGIC):
        return False
    with open(p, "rb") as fh:
        fh.seek(-len(MCAP_MAGIC), 2)
        return fh.read(len(MCAP_MAGIC)) == MCAP_MAGIC


def _scan(p: Path, info: BagInfo) -> None:
    """Linear scan of the complete records (for a bag without a usable summary)."""
    from mcap import records as rec
    from mcap.stream_reader import StreamReader
    channels: dict[int, rec.Channel] = {}
    schemas: dict[int, rec.Schema] = {}
    counts: dict[int, int] = defaultdict(int)
    compression: set[str] = set()
    with open(p, "rb") as fh:
        reader = StreamReader(fh, emit_chunks=False)
        try:
            for r in reader.records:
                if isinstance(r, rec.Header):
                    info.profile, info.library = r.profile, r.library
                elif isinstance(r, rec.Schema):
                    schemas[r.id] = r
                elif isinstance(r, rec.Channel):
                    channels[r.id] = r
                elif isinstance(r, rec.Message):
                    counts[r.channel_id] += 1
                    info.start_ns = r.log_time if info.start_ns is None else min(
                        info.start_ns, r.log_time)
                    info.end_ns = r.log_time if info.end_ns is None else max(
                        info.end_ns, r.log_time)
                elif isinstance(r, rec.Metadata):
                    info.metadata[r.name] = dict(r.metadata)
                elif isinstance(r, rec.ChunkIndex):
                    compression.add(r.compression or "none")
        except Exception:      # the end of what was written: an incomplete record
            pass
    info.message_count = sum(counts.values())
    info.compression = tuple(sorted(compression))
    for cid, ch in sorted(channels.items(), key=lambda kv: kv[1].topic):
        schema = schemas.get(ch.schema_id)
        qos_text = ch.metadata.get("offered_qos_profiles", "")
        info.topics.append(TopicInfo(
            ch.topic, schema.name if schema else "", ch.message_encoding, counts.get(cid, 0),
            _parse_qos(qos_text), qos_text, ch.metadata.get("topic_type_hash", "")))


def inspect_bag(path: str | Path, layouts: bool = True) -> BagInfo:
    """Header, status, time span and per-topic facts of a bag; BagError if it is missing,
    empty or not MCAP. A truncated bag is described (status ``truncated``), not refused:
    callers that need a whole run use :func:`require_finished`. With ``layouts``, each
    topic's first message is decoded for its layout labels (finished bags only)."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    p, _make_reader, _ = _reader(path)
    info = BagInfo(path=p, size=p.stat().st_size, status="truncated")
    if not _has_footer(p):
        info.detail = "no footer (the recording did not finish)"
        _scan(p, info)
        return info
    with open(p, "rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        try:
            header = reader.get_header()
            summary = reader.get_summary()
        except Exception as err:
            info.detail = f"damaged summary ({type(err).__name__})"
            _scan(p, info)
            return info
        info.profile, info.library = header.profile, header.library
        if summary is None or summary.statistics is None:
            info.status = "unindexed"
            info.detail = "footer but no summary section"
            _scan(p, info)
            return info
        info.status = "finished"
        st = summary.statistics
        info.message_count = st.message_count
        info.chunk_count = st.chunk_count
        if st.message_count:
            info.start_ns, info.end_ns = st.message_start_time, st.message_end_time
        info.compression = tuple(sorted({ci.compression or "none"
                                         for ci in summary.chunk_indexes}))
        try:
            info.metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
        except Exception:
            info.metadata = {}
        for cid, ch in sorted(summary.channels.items(), key=lambda kv: kv[1].topic):
            schema = summary.schemas.get(ch.schema_id)
            qos_text = ch.metadata.get("offered_qos_profiles", "")
            t = TopicInfo(ch.topic, schema.name if schema else "", ch.message_encoding,
                          st.channel_message_counts.get(cid, 0), _parse_qos(qos_text),
                          qos_text, ch.metadata.get("topic_type_hash", ""))
            if layouts and t.count and t.type == MULTIARRAY:   # labels: the teleop layouts
                try:
                    # log-time order: the first chunk is decoded, not all of them
                    for _s, _c, _m, msg in reader.iter_decoded_messages(topics=[ch.topic]):
                        t.layout, t.fields = codec.layout_of(msg)
                        break
                except Exception:   # a message that is not a labelled Float64MultiArray
                    pass
            info.topics.append(t)
    return info


def require_finished(path: str | Path) -> BagInfo:
    """The bag's :class:`BagInfo` if it is finished; BagError (one line) if it is truncated
    or has no summary, saying how much of it is readable."""
    info = inspect_bag(path, layouts=False)
    if not info.finished:
        span = (f" spanning {info.duration_ns / 1e9:.3f} s" if info.message_count else "")
        raise BagError(f"{info.path}: {info.status} bag: {info.detail}; "
                       f"{info.message_count} complete message(s) on {len(info.topics)} "
                       f"topic(s){span} are readable")
    return info


def first_and_last(path: str | Path, topic: str) -> tuple[object, object] | None:
    """The first and the last decoded message of ``topic`` (finished bags), or None."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    p, _m, _d = _reader(path)
    with open(p, "rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        try:
            first = next(iter(reader.iter_decoded_messages(topics=[topic])), None)
            last = next(iter(reader.iter_decoded_messages(topics=[topic], reverse=True)),
                        None)
        except Exception as err:
            raise BagError(f"{p}: cannot read {topic} ({type(err).__name__}: {err})") \
                from None
    if first is None or last is None:
        return None
    return first.decoded_message, last.decoded_message


# ---- per-topic tables (teleop-bag export --csv DIR / --npz FILE) -------------------------
@dataclass
class TopicTable:
    """Every row of a topic's messages as named columns, in the bag's order. ``log_time``
    is each row's message log time (ns); the fields come from the messages' labels."""

    topic: str
    layout: str
    fields: tuple[str, ...]
    data: object              # numpy array (rows, len(fields))
    log_time: object          # numpy int64 array (rows,)

    def columns(self) -> dict:
        return {f: self.data[:, i] for i, f in enumerate(self.fields)}


def read_tables(path: str | Path, topic_names: Iterable[str] | None = None) -> dict[str,
                                                                                 TopicTable]:
    """Per topic, the rows of all its messages with the field names of their labels (a
    topic whose messages change layout, or whose sizes do not add up, is a BagError).
    ``topic_names`` None: every Float64MultiArray topic (not the view's, see view.py)."""
    import numpy as np
    if topic_names is None:
        topic_names = multiarray_topics(path)
    chunks: dict[str, list] = defaultdict(list)
    times: dict[str, list] = defaultdict(list)
    shape: dict[str, tuple[str, tuple[str, ...]]] = {}
    for topic, msg, log_time in read_messages(path, topic_names):
        try:
            name, fields = codec.layout_of(msg)
        except (codec.DecodeError, AttributeError) as err:
            raise BagError(f"{topic}: not a labelled Float64MultiArray ({err})") from None
        if shape.setdefault(topic, (name, fields)) != (name, fields):
            raise BagError(f"{topic}: layout changes from {shape[topic][0]!r} to {name!r}")
        width, n = len(fields), msg.layout.dim[0].size
        data = np.asarray(msg.data, dtype=float)
        if data.size != n * width:
            raise BagError(f"{topic}: a message holds {data.size} values for {n} rows of "
                           f"{width} fields")
        chunks[topic].append(data.reshape(n, width))
        times[topic].append(np.full(n, log_time, dtype=np.int64))
    return {t: TopicTable(t, shape[t][0], shape[t][1], np.concatenate(chunks[t]),
                          np.concatenate(times[t])) for t in chunks}
