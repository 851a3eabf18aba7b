"""A bag's Float64MultiArray messages as numpy arrays, fast and in bounded memory.

The layouts are known, so a message is not decoded with the generic ROS 2 CDR decoder
(mcap-ros2-support builds Python objects field by field): its layout dimensions are read
from the CDR header (:func:`teleop_channel.wire.wire_header`) and its values are a
numpy view of the payload (``numpy.frombuffer``). :func:`iter_arrays` yields one message's
rows at a time, in the file's order; :func:`iter_trajectory` pairs the two telemetry topics
into :class:`~teleop_runs.trajectory.Trajectory` pieces in step order, so that a reader
(the launcher's read-back, ``teleop-bag metrics``) needs memory for one chunk of the bag, not
for the run; :func:`read_trajectory` gathers the pieces (the whole run, about 8 bytes per
field a step).

Every channel read must be a ``std_msgs/msg/Float64MultiArray`` in ``cdr``: another
encoding (a JSON channel on a teleop topic) is a :class:`~teleop_runs.bag.files.BagError`
that says so, not a "damaged" bag. A message carrying another run's id (``run_id`` given)
is skipped and counted.
"""
from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path
from collections.abc import Iterable, Iterator

import numpy as np

from teleop_channel import codec, topics
from teleop_channel.wire import wire_header, wire_parse

from teleop_runs.bag.files import BagError, check_channel, resolve as _reader
from teleop_runs.trajectory import Trajectory, guess_controller

@dataclass
class Rows:
    """One message's rows: ``data`` (n, len(fields)) float64 (a view of the message)."""

    topic: str
    layout: str
    fields: tuple[str, ...]
    run_id: str
    data: np.ndarray
    log_time: int


def _labels(dims) -> tuple[str, tuple[str, ...], str, int]:
    if len(dims) not in (2, 3) or (len(dims) == 3 and
                                   not dims[2].label.startswith(codec.RUN_PREFIX)):
        raise codec.DecodeError(f"{len(dims)} layout dimensions")
    run = dims[2].label[len(codec.RUN_PREFIX):] if len(dims) == 3 else ""
    return dims[0].label, tuple(dims[1].label.split(",")), run, int(dims[0].size)


def message_rows(topic: str, raw: bytes, log_time: int) -> Rows:
    """The rows of one serialized message (codec.DecodeError if it is not labelled)."""
    head = wire_header(raw)
    if head is None:                        # big-endian or XCDR2: the slow, general way
        msg = wire_parse(raw)
        name, fields, run, n = _labels(msg.layout.dim)
        values = np.asarray(msg.data, dtype=float)
    else:
        dims, _offset, pos, count = head
        name, fields, run, n = _labels(dims)
        values = np.frombuffer(raw, dtype="<f8", count=count, offset=pos)
    if values.size != n * len(fields):
        raise codec.DecodeError(f"{values.size} values for {n} rows of {len(fields)} fields")
    return Rows(topic, name, fields, run, values.reshape(n, len(fields)), log_time)


def iter_arrays(path: str | Path, topic_names: Iterable[str] | None = None) -> Iterator[Rows]:
    """Each message of the topics (all: None) as :class:`Rows`, in log-time order (the
    order the recorder received them: each topic's in publishing order)."""
    from mcap.reader import make_reader
    p, _make, _dec = _reader(path)
    wanted = list(topic_names) if topic_names is not None else None
    checked: set[int] = set()
    with open(p, "rb") as fh:
        reader = make_reader(fh)
        try:
            # log-time order: mcap's file-order mode reads every chunk before it yields a
            # message (all of the bag in memory); in log-time order it holds one chunk, as
            # the recorder's chunks follow each other in time
            for schema, channel, message in reader.iter_messages(topics=wanted,
                                                                 log_time_order=True):
                if channel.id not in checked:
                    check_channel(channel.topic, channel.message_encoding,
                                  schema.name if schema is not None else "")
                    checked.add(channel.id)
                try:
                    yield message_rows(channel.topic, message.data, message.log_time)
                except codec.DecodeError as err:
                    raise BagError(f"{p}: {channel.topic}: not a labelled Float64MultiArray "
                                   f"({err})") from None
        except BagError:
            raise
        except Exception as err:   # truncated or corrupt: say so in one line
            raise BagError(f"{p}: cannot read past a damaged part ({type(err).__name__}: "
                           f"{' '.join(str(err).split())})") from None


class _Side:
    """The rows of one telemetry topic not yet paired with the other side's."""

    def __init__(self):
        self.parts: list[np.ndarray] = []
        self.n = 0
        self.next_k: float | None = None
        self.fields: tuple[str, ...] | None = None
        self.ordered = True

    def add(self, rows: Rows) -> None:
        if self.fields is None:
            self.fields = rows.fields
        elif rows.fields != self.fields:
            raise BagError(f"{rows.topic}: the telemetry fields change within the bag")
        if not len(rows.data):
            return
        k = rows.data[:, rows.fields.index("k")]
        if (self.next_k is not None and k[0] != self.next_k) or (
                len(k) > 1 and not np.all(np.diff(k) == 1.0)):
            self.ordered = False
        self.next_k = float(k[-1]) + 1.0
        self.parts.append(rows.data)
        self.n += len(rows.data)

    def take(self, n: int) -> np.ndarray:
        joined = self.parts[0] if len(self.parts) == 1 else np.concatenate(self.parts)
        self.parts = [joined[n:]] if n < len(joined) else []
        self.n = len(joined) - n
        return joined[:n]


@dataclass
class TrajectoryStream:
    """What :func:`iter_trajectory` found besides the pieces (complete once exhausted)."""

    controller: str | None = None
    joints: tuple[str, ...] = ()   # n-joint arms: found from the field names
    steps: int = 0
    foreign: dict[str, int] = field(default_factory=lambda: defaultdict(int))
    ordered: bool = True        # each telemetry topic's steps came as 0, 1, 2, ...


def iter_trajectory(path: str | Path, *, run_id: str | None = None,
                    stream: TrajectoryStream | None = None,
                    master_topic: str = topics.MASTER_TELEMETRY,
                    slave_topic: str = topics.SLAVE_TELEMETRY) -> Iterator[Trajectory]:
    """The run's telemetry as Trajectory pieces in step order (memory: about one chunk of
    the bag). ``run_id``: skip (and count in ``stream.foreign``) messages of other runs.
    Steps must come in order on each topic (as the stations publish them); if they do not,
    ``stream.ordered`` turns False and the pieces stop: use :func:`read_trajectory`."""
    st = stream if stream is not None else TrajectoryStream()
    sides = {master_topic: _Side(), slave_topic: _Side()}
    m, s = sides[master_topic], sides[slave_topic]
    for rows in iter_arrays(path, [master_topic, slave_topic]):
        if run_id is not None and rows.run_id != run_id:
            st.foreign[rows.topic] += 1
            continue
        sides[rows.topic].add(rows)
        if not (m.ordered and s.ordered):
            st.ordered = False
            return
        n = min(m.n, s.n)
        if n:
            if st.controller is None:
                st.controller, st.joints = _controller(path, m.fields, s.fields)
            st.steps += n
            yield Trajectory.from_arrays(m.take(n), s.take(n), st.controller, st.joints)
    missing = [t for t, side in sides.items() if side.fields is None]
    if missing:
        other = sum(st.foreign.values())
        raise BagError(f"{path}: no telemetry on {', '.join(missing)}"
                       + (f" of run {run_id} ({other} message(s) of other runs)" if other
                          else ""))
    if st.controller is None:
        st.controller, st.joints = _controller(path, m.fields, s.fields)


def _controller(path, master_fields, slave_fields) -> tuple[str, tuple[str, ...]]:
    """(controller, joints) of the telemetry fields (joints () for the 1-DOF system)."""
    try:
        return guess_controller(master_fields, slave_fields)
    except ValueError as err:
        raise BagError(f"{path}: {err}") from None


def read_trajectory(path: str | Path, master_topic: str = topics.MASTER_TELEMETRY,
                    slave_topic: str = topics.SLAVE_TELEMETRY) -> Trajectory:
    """The run's trajectory from the two telemetry topics, ordered by step index."""
    parts: dict[str, list[np.ndarray]] = {master_topic: [], slave_topic: []}
    fields: dict[str, tuple[str, ...]] = {}
    for rows in iter_arrays(path, [master_topic, slave_topic]):
        if fields.setdefault(rows.topic, rows.fields) != rows.fields:
            raise BagError(f"{rows.topic}: the telemetry fields change within the bag")
        parts[rows.topic].append(rows.data)
    missing = [t for t, p in parts.items() if not p or not sum(len(x) for x in p)]
    if missing:
        raise BagError(f"{path}: no telemetry on {', '.join(missing)}")
    arrays = []
    for topic in (master_topic, slave_topic):
        a = np.concatenate(parts[topic])
        order = np.argsort(a[:, fields[topic].index("k")], kind="stable")
        arrays.append(a if np.all(order == np.arange(len(a))) else a[order])
    controller, joints = _controller(path, fields[master_topic], fields[slave_topic])
    return Trajectory.from_arrays(arrays[0], arrays[1], controller, joints)
